# SPDX-License-Identifier: MIT
"""A tvid lab server in a background thread for the lab's tests: a real uvicorn on a free
localhost port, the session and its records in a temporary folder."""
import asyncio
import json
import threading
import time
import urllib.request

from tvid.cli.common import bank_configs, make_pipeline
from tvid.lab.protocol import session_plan
from tvid.lab.server import build_app, make_server
from tvid.lab.session import LabSession
from tvid.lib.pipeline import Config

KEY = "test-key"


class LabServer:
    def __init__(self, out_dir, plan=None, config=None, rest=0.0, make_bank=None):
        """``make_bank``: each run's estimator (default: in-process pipelines of ``config``)."""
        self.config = config or Config()
        cfgs = bank_configs(self.config)
        self.logs = []
        self.session = LabSession(plan or session_plan(1, ["TI"], 0, 1), str(out_dir),
                                  make_bank or (lambda: [make_pipeline(c, "double") for c in cfgs]),
                                  {"test": True}, rest=rest, log=self.logs.append)
        self.server, sock = make_server(build_app(self.session, KEY), "127.0.0.1", 0)
        self.port = sock.getsockname()[1]
        self.thread = threading.Thread(target=lambda: asyncio.run(self.server.serve(sockets=[sock])),
                                       daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            assert time.monotonic() < deadline, "the lab server did not start in 30 s"
            time.sleep(0.02)

    def url(self, path, ws=False):
        return f"{'ws' if ws else 'http'}://127.0.0.1:{self.port}{path}"

    def status(self):
        with urllib.request.urlopen(self.url("/status"), timeout=10) as r:
            return json.load(r)

    def wait(self, cond, timeout=60.0, what="condition"):
        """Poll /status until ``cond(status)``; wide limits: these are backstops, not verdicts."""
        deadline = time.monotonic() + timeout
        while True:
            st = self.status()
            if cond(st):
                return st
            assert time.monotonic() < deadline, f"timed out waiting for {what}: {st}"
            time.sleep(0.05)

    def stop(self):
        self.server.should_exit = True
        self.thread.join(30)
