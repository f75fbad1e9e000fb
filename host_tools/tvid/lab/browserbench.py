# SPDX-License-Identifier: MIT
"""``tvid lab --bench-browser CHROMIUM``: the whole loop timed, page included. A ``tvid lab``
server in its own process (so the browser's driver shares no interpreter with its clock) serves
one TV12F run; headless chromium (Playwright, the given executable) opens both pages, the
simulator's pilot (static/pilot.js) flies the participant's page through its input events, the
experimenter's page starts the run. Prints the server's timing line of the run: clock jitter,
late and missed samples, the page's frame times and input-to-display delay. ``server_args``
go to the server (``--realtime``, ``--bus pipe``: the server is scheduled or fed as asked; the
browser is not)."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

from tvid.lab.pilot import SyntheticPilot
from tvid.lab.vehicle import M

__all__ = ["browser_bench"]

_KEY = "bench"
_MAIN = "import sys; from tvid.cli import main; sys.exit(main(sys.argv[1:]))"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _status(port: int) -> dict:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=10) as r:
        return json.load(r)


def _wait(port: int, cond, timeout: float, what: str) -> dict:
    end = time.monotonic() + timeout
    while True:
        try:
            st = _status(port)
            if cond(st):
                return st
        except OSError:
            pass
        if time.monotonic() > end:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.1)


def browser_bench(chromium: str, run_in: float = 5.0, server_args=()) -> dict:
    """Fly one TV12F run in ``chromium`` against a fresh ``tvid lab`` process; returns its record."""
    from playwright.sync_api import sync_playwright

    from tvid.lab.server import STATIC

    port = _free_port()
    out = tempfile.mkdtemp(prefix="tvid-lab-bench-")
    cmd = [sys.executable, "-c", _MAIN, "lab", "--port", str(port), "--experimenter-key", _KEY, "--out-dir", out,
           "--conditions", "TV12F", "--runs-per-condition", "1", "--training", "0", "--rest", "0",
           *server_args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait(port, lambda s: True, 60, "the lab server to start")
        pilot = SyntheticPilot("TV12F", run_in + M)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, headless=True)
            part = browser.new_context().new_page()
            part.add_init_script(f"window.__tvidPilot = {json.dumps(pilot.js_params())};")
            part.add_init_script(path=os.path.join(STATIC, "pilot.js"))
            part.goto(f"http://127.0.0.1:{port}/")
            _wait(port, lambda s: s["participant"], 60, "the participant's page")
            exp = browser.new_context().new_page()
            exp.goto(f"http://127.0.0.1:{port}/experimenter?key={_KEY}")
            exp.wait_for_selector("text=participant page connected", timeout=60000)
            exp.click("#start")
            st = _wait(port, lambda s: s["finished"], 600, "the run to end")
            browser.close()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            text, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            text, _ = proc.communicate()
    line = next((ln for ln in text.splitlines() if "clock jitter" in ln), None)
    rt = next((ln for ln in text.splitlines() if ln.startswith("tvid lab: real-time:")), None)
    la = os.getloadavg()
    print(f"{rt + chr(10) if rt else ''}{line}\n(chromium headless {chromium}; load average {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}, "
          f"{os.cpu_count()} CPUs; record in {out})")
    return st["finished"][0]
