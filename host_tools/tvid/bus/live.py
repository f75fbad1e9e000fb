# SPDX-License-Identifier: MIT
"""A live stream to ``tvid-fw``: the samples are not known up front (a person makes them), so
they are handed over one at a time, each as it is taken, and the firmware's frames are
collected as they come.

It is :func:`tvid.bus.runner.run_stream`'s runner in its real-time mode, fed sample by sample
instead of from a prepared slot list: the same link (:func:`tvid.bus.links.open_link`, the pipe
or SocketCAN with ``tvid-fw`` spawned on it), the same frames (``PlantE``, ``PlantU``,
``PlantFt``: the firmware runs with ``--ft``), the same host-side node predicting every frame
the firmware must send, the same candump ``-L`` record and the same end of stream (both nodes
finish, the firmware's counters collected). So a live run checks like a ``tvid hil`` run:
:class:`tvid.bus.runner.StreamResult`'s ``mismatches()`` and ``counter_mismatches()``.

    stream = LiveStream("pipe", config)          # spawns tvid-fw (blocking: call off the clock)
    stream.send(k, e, u, ft)                     # sample k on the bus, never waits for the reply
    frames = stream.poll()                       # whatever the firmware sent since, no waiting
    result = stream.finish()                     # end of stream (blocking, bounded)

Sending and polling never block on the firmware (the pipe's write is non-blocking with a
bounded drain, SocketCAN's send retries a full queue for at most a few ms), so they can run on
a sample clock; opening and finishing wait for the process and belong off it.
"""
from __future__ import annotations

import io
from typing import List, Optional

import numpy as np

from tvid.bus.firmware import fw_args_from_config
from tvid.bus.links import RxFrame, open_link
from tvid.bus.protocol import Protocol
from tvid.bus.runner import StreamResult, StreamRunner
from tvid.bus.stream import TxFrame
from tvid.lib.pipeline import Config

__all__ = ["LiveStream"]


class LiveStream:
    """``tvid-fw`` on ``bus`` ("pipe" or a SocketCAN interface) configured as ``config``, fed
    live. ``log``: keep the candump ``-L`` record of every frame both ways (:attr:`log_text`)."""

    def __init__(self, bus: str, config: Config, *, fw: Optional[str] = None, log: bool = True,
                 timeout: float = 5.0, gap_timeout: float = 1.0, max_hold: int = 2):
        self.bus, self.config = bus, config
        self.proto = Protocol()
        fw_args = fw_args_from_config(config, max_hold=max_hold, gap_timeout=gap_timeout, ft=True)
        self.link = open_link(bus, fw, fw_args)
        self.fw_path = str(getattr(self.link, "fw_path", "") or "")
        self._log = io.StringIO() if log else None
        # run_stream's runner in real-time mode (wall-clock stamps; the lab's clock paces it)
        self._runner = StreamRunner(self.link, self.proto, [], config, 0, max_hold, gap_timeout, "realtime",
                               16, (), self._log, config.T, timeout, None, ft=True)
        self._seen = 0
        self.result: Optional[StreamResult] = None
        # The pipe's recv(0) hands out only lines already read (it returns before reading when
        # no time is left), so what the firmware wrote since is read first, without waiting
        # (PipeBus.poll); SocketCAN's recv(0) reads the socket itself.
        self._read_pipe = getattr(getattr(self.link, "bus", None), "poll", None)

    @property
    def sent(self) -> int:
        return len(self._runner.slots)

    @property
    def rx(self) -> List[RxFrame]:
        """Every frame received so far, in order (``sample``: the host sample it answers)."""
        return self._runner.rx

    def send(self, k: int, e: float, u: float, ft: float) -> None:
        """Sample ``k`` (the next one) as float32 frames on the bus, as ``tvid hil`` sends it."""
        if k != self.sent:
            raise ValueError(f"samples go out in order: expected {self.sent}, got {k}")
        fe, fu = self.proto.sample_frames(k, float(np.float32(e)), float(np.float32(u)))
        fft = self.proto.ft_frame(k, float(np.float32(ft)))
        r = self._runner
        r.slots.append([TxFrame(k, self.proto.e_id, fe, "e", k), TxFrame(k, self.proto.u_id, fu, "u", k),
                        TxFrame(k, self.proto.ft_id, fft, "ft", k)])
        r.send([k])

    def poll(self) -> List[RxFrame]:
        """The frames received since the last call, without waiting."""
        r = self._runner
        if self._read_pipe is not None and not r.dead:
            self._read_pipe()
        while not r.dead:
            f = r.recv(0.0)
            if f is None:
                break
            r.on_rx(f)
        new = r.rx[self._seen:]
        self._seen = len(r.rx)
        return new

    def finish(self) -> StreamResult:
        """End of stream: wait (bounded) for every expected output, let both nodes finish,
        collect the firmware's counters and close the link; the run's :class:`StreamResult`."""
        r = self._runner
        try:
            r.pump(len(r.expected), r.timeout)
            r.expect(r.node.finish(), -1)
            fc, rest = self.link.finish()
            for f in rest:
                r.on_rx(f)
            r.fw_counters.append(fc)
        finally:
            self.link.close()
        self._seen = len(r.rx)
        self.result = res = StreamResult(r.rx, r.expected, r.tx_times, r.tx_frames, [m.counters for m in r.nodes],
                                   r.fw_counters, r.health.totals, 0.0, len(r.slots),
                                   list(self.link.stderr_lines), r.notes, r.stalled or r.dead)
        if not res.mismatches():
            # every frame is the one the host-side node emitted for a known input frame: its
            # sample is that frame's, exactly (the message code alone wraps after 256 samples,
            # and a firmware that answered late would be mapped by it to a later sample)
            for f, (_i, _d, trig, _end) in zip(r.rx, r.expected):
                if trig >= 0:
                    f.sample = r.tx_frames[trig].sample
        return res

    def close(self) -> None:
        """Give up the firmware without finishing (idempotent)."""
        self.link.close()

    @property
    def log_text(self) -> str:
        return "" if self._log is None else self._log.getvalue()
