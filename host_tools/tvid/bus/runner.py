# SPDX-License-Identifier: MIT
"""The stream runner: a frame stream over a link to tvid-fw, recorded, with the firmware's
own C node (:class:`tvid.lib.node.Node`) run alongside on the host.

Every frame that reaches the firmware's node (:meth:`tvid.bus.links.Link.reaches_node`) goes
into a host-side ``tvid_node`` too; the frames it emits are the frames the firmware must send,
in order. At the end of the stream both run ``tvid_node_finish`` (the firmware at EOF or on
SIGTERM, the host here), so the samples still pending in the reorder window are predicted too.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid.bus.candump import write_log_line
from tvid.bus.firmware import FirmwareExited
from tvid.bus.links import Link, RxFrame
from tvid.bus.protocol import HealthCounts, Protocol
from tvid.bus.stream import Fault, TxFrame
from tvid.lib.node import Node
from tvid.lib.pipeline import Config

__all__ = ["StreamResult", "StreamRunner", "run_stream", "counters_add", "T_DEFAULT"]

T_DEFAULT = 0.01


def counters_add(a: Dict[str, int], b: Optional[Dict[str, int]]) -> None:
    """``a += b`` key by key (``b`` None: nothing)."""
    if b:
        for k, v in b.items():
            a[k] = a.get(k, 0) + v


@dataclass
class StreamResult:
    """Everything one stream run produced.

    ``expected``: the host-side node's output frames ``(id, payload, index of the triggering
    tx frame or -1 for tvid_node_finish, ends a burst)``. Counters are per firmware lifetime
    (a kill starts a new one); ``fw_counters[i]`` is None for a lifetime that ended by SIGKILL
    (it printed nothing)."""
    rx: List[RxFrame]
    expected: List[Tuple[int, bytes, int, bool]]
    tx_times: List[Optional[float]]          # perf_counter per tx frame (None: not sent)
    tx_frames: List[TxFrame]
    node_counters: List[Dict[str, int]]      # the host-side node's, per lifetime
    fw_counters: List[Optional[Dict[str, int]]]
    health_counts: Dict[str, int]            # unwrapped from the health frames, all lifetimes
    wall: float
    n_samples: int
    stderr: List[str]
    events: List[str] = field(default_factory=list)
    stalled: bool = False                    # an expected output did not come within the timeout

    @property
    def lifetimes(self) -> int:
        return len(self.node_counters)

    def node_total(self) -> Dict[str, int]:
        out: Dict[str, int] = {}
        for c in self.node_counters:
            counters_add(out, c)
        return out

    def counter_mismatches(self) -> List[str]:
        """Every counter where a lifetime's firmware report differs from the host-side node."""
        bad = []
        for i, (m, f) in enumerate(zip(self.node_counters, self.fw_counters)):
            if f is None:
                continue
            for k, v in m.items():
                if f.get(k) != v:
                    bad.append(f"lifetime {i}: {k} node {v} tvid-fw {f.get(k)}")
        return bad

    def mismatches(self) -> List[int]:
        """Indices where the received frames differ from the expected ones (length difference
        included)."""
        got = [(r.arbitration_id, r.data) for r in self.rx]
        want = [(i, d) for i, d, _t, _b in self.expected]
        bad = [i for i, (a, b) in enumerate(zip(got, want)) if a != b]
        n = min(len(got), len(want))
        bad += list(range(n, max(len(got), len(want))))
        return bad

    def latencies(self) -> np.ndarray:
        """Seconds from sending the frame that completed a sample to receiving the last frame of
        its output burst (host clock), per burst; needs the stream to match the expectation."""
        out = []
        for r, (_i, _d, trig, end) in zip(self.rx, self.expected):
            if end and trig >= 0 and self.tx_times[trig] is not None:
                out.append(r.t_host - self.tx_times[trig])
        return np.array(out)


class _Runner:
    """The state of one :func:`run_stream` call; one method per step."""

    def __init__(self, link: Link, proto: Protocol, slots: List[List[TxFrame]], config: Config,
                 reorder: int, max_hold: int, gap_timeout: float, mode: str, window: int,
                 events: Sequence[Fault], log, T: float, timeout: float,
                 progress: Optional[Callable[[int, int], None]], ft: bool = False):
        self.link, self.proto, self.slots = link, proto, slots
        self.node_args = dict(config=config, reorder=reorder, max_hold=max_hold,
                              gap_timeout_us=int(round(gap_timeout * 1e6)), id_base=proto.id_base,
                              plant_node=proto.plant_node, node_id=proto.sc_node, ft=ft)
        self.mode, self.window, self.log, self.T, self.timeout = mode, window, log, T, timeout
        self.progress = progress
        self.node = Node(**self.node_args)
        self.nodes = [self.node]
        self.fw_counters: List[Optional[Dict[str, int]]] = []
        self.expected: List[Tuple[int, bytes, int, bool]] = []
        self.exp_upto: List[int] = []            # len(expected) after slot k
        self.rx: List[RxFrame] = []
        self.tx_frames: List[TxFrame] = []
        self.tx_times: List[Optional[float]] = []
        self.health = HealthCounts()
        self.notes: List[str] = []
        self.ev: Dict[int, List[Fault]] = {}
        for f in events:
            self.ev.setdefault(int(f.value), []).append(f)
        self.health_id, self.det_id = proto.ids["AscHealth"], proto.ids["AscDetection"]
        self.last = -1                           # last slot sent
        self.stalled = False
        self.dead = False
        self.virtual = link.virtual_time and mode == "lockstep"
        self.t0_us = int(time.time() * 1e6)
        self.t0 = time.perf_counter()
        self.skew_us = 0                         # virtual clock shift from silences
        self.down_until = -1

    # --- receiving -----------------------------------------------------------------------

    def on_rx(self, r: RxFrame) -> None:
        ls = self.last
        code = r.data[3] if len(r.data) >= 4 else 0
        r.sample = ls - ((ls - code) & 0xFF) if ls >= 0 else -1
        self.rx.append(r)
        if self.log is not None:
            write_log_line(self.log, r.timestamp, self.link.channel, r.arbitration_id, r.data, r.extended)
        if r.arbitration_id == self.health_id and len(r.data) == 8:
            self.health.update(int.from_bytes(r.data[4:8], "big"))

    def recv(self, budget: float) -> Optional[RxFrame]:
        try:
            return self.link.recv(budget)
        except FirmwareExited as exc:
            if not self.dead:
                self.notes.append(f"tvid-fw exited unexpectedly: {exc}")
            self.dead = True
            return None

    def pump(self, target: int, budget: float) -> bool:
        """Receive until len(rx) >= target or the budget is spent."""
        if self.stalled or self.dead:
            budget = 0.0
        deadline = time.monotonic() + budget
        while len(self.rx) < target:
            left = deadline - time.monotonic()
            r = self.recv(max(0.0, min(left, 0.2)))
            if r is not None:
                self.on_rx(r)
                continue
            if self.dead or left <= 0:
                if not self.stalled and not self.dead:
                    self.notes.append(f"stalled: {target - len(self.rx)} expected output frames missing "
                                      f"after {budget:g} s (slot {self.last})")
                self.stalled = True
                return False
        return True

    # --- the host-side node --------------------------------------------------------------

    def expect(self, frames, trigger: int) -> None:
        prev = None
        for ident, data in frames:
            self.expected.append((ident, data, trigger, ident == self.health_id and prev == self.det_id))
            prev = ident

    # --- events --------------------------------------------------------------------------

    def do_events(self, k: int) -> None:
        link = self.link
        for f in self.ev.get(k, ()):
            self.pump(len(self.expected), self.timeout)
            if f.name == "kill":
                self.fw_counters.append(link.kill())     # None: SIGKILL, no report
                link.start()
                self.node = Node(**self.node_args)
                self.nodes.append(self.node)
                self.health.restart()
                self.notes.append(f"slot {k}: tvid-fw killed (SIGKILL) and restarted")
            elif f.name == "down":
                link.down()
                self.down_until = k + int(f.arg)
                self.notes.append(f"slot {k}: {link.name} down for {int(f.arg)} slots")
            elif f.name == "silence":
                ns = int(f.arg)
                self.notes.append(f"slot {k}: {ns} slots of silence")
                if self.virtual:
                    self.skew_us += int(round(ns * self.T * 1e6))
                else:
                    time.sleep(ns * self.T)
                    self.t0 += ns * self.T
        if self.down_until >= 0 and k == self.down_until:
            link.up()
            self.notes.append(f"slot {k}: {link.name} up")
            self.down_until = -1

    # --- sending -------------------------------------------------------------------------

    def next_batch(self, k: int) -> List[int]:
        """The slots to send now, from k: realtime one at its time; lock-step every slot the
        window allows."""
        n = len(self.slots)
        if self.mode == "realtime":
            target = self.t0 + k * self.T
            while True:
                left = target - time.perf_counter()
                if left <= 0:
                    break
                r = self.recv(left)
                if r is not None:
                    self.on_rx(r)
            for _ in range(64):           # behind schedule: still empty the socket each slot
                r = self.recv(0.0)
                if r is None:
                    break
                self.on_rx(r)
            return [k]
        w, exp_upto = self.window, self.exp_upto
        if k >= w:
            self.pump(exp_upto[k - w], self.timeout)
        j = k + 1
        while (j < n and j < k + w and j not in self.ev and j != self.down_until
               and (j < w or exp_upto[j - w] <= len(self.rx))):
            j += 1
        return list(range(k, j))

    def send(self, batch: List[int]) -> None:
        link, slots = self.link, self.slots
        if self.virtual:
            stamps = [self.t0_us + self.skew_us + int(round(j * self.T * 1e6)) for j in batch]
        else:
            stamps = [int(time.time() * 1e6)] * len(batch)
        try:
            times = link.send_batch([(slots[j], t) for j, t in zip(batch, stamps)])
        except FirmwareExited as exc:
            self.notes.append(f"slot {batch[0]}: tvid-fw gone while sending: {exc}")
            self.dead = True
            times = [None] * sum(len(slots[j]) for j in batch)
        self.last = batch[-1]
        mono = int(time.monotonic() * 1e6)
        ti = 0
        for j, t_us in zip(batch, stamps):
            node_us = t_us if link.virtual_time else mono
            for fr in slots[j]:
                tt = times[ti]
                ti += 1
                idx = len(self.tx_frames)
                self.tx_frames.append(fr)
                self.tx_times.append(tt)
                if tt is None:
                    continue
                if self.log is not None:
                    write_log_line(self.log, t_us / 1e6 if link.virtual_time else time.time(), link.channel,
                                   fr.arbitration_id, fr.data, fr.extended)
                if link.reaches_node(fr, self.proto):
                    self.expect(self.node.rx(fr.arbitration_id, fr.data, node_us, fr.extended, fr.remote), idx)
            self.exp_upto.append(len(self.expected))

    # --- the whole run -------------------------------------------------------------------

    def run(self, close: bool) -> StreamResult:
        n = len(self.slots)
        wall0 = time.perf_counter()
        k = 0
        while k < n and not self.dead:
            self.do_events(k)
            batch = self.next_batch(k)
            self.send(batch)
            k = batch[-1] + 1
            if self.progress is not None:
                self.progress(k, n)
        if self.down_until >= 0:
            self.link.up()
        self.pump(len(self.expected), self.timeout)
        wall = time.perf_counter() - wall0
        if close:
            # end of input on both sides: the firmware finishes at EOF / SIGTERM, so does the node
            self.expect(self.node.finish(), -1)
            fc, rest = self.link.finish()
            for r in rest:
                self.on_rx(r)
            self.fw_counters.append(fc)
        else:
            self.fw_counters.append(None)
        return StreamResult(self.rx, self.expected, self.tx_times, self.tx_frames,
                            [m.counters for m in self.nodes], self.fw_counters, self.health.totals,
                            wall, n, list(self.link.stderr_lines), self.notes, self.stalled or self.dead)


def run_stream(link: Link, proto: Protocol, slots: List[List[TxFrame]], *, config: Optional[Config] = None,
               reorder: int = 0, max_hold: int = 2, gap_timeout: float = 1.0, mode: str = "lockstep",
               window: int = 16, events: Sequence[Fault] = (), log=None, T: float = T_DEFAULT,
               timeout: float = 5.0, progress: Optional[Callable[[int, int], None]] = None,
               close: bool = True, ft: bool = False) -> StreamResult:
    """Send ``slots`` over ``link``, receive and record everything, run the firmware's node
    (:class:`tvid.lib.node.Node`, the same C) alongside on the host to predict every frame.

    ``mode`` "lockstep": slot k is sent once every output expected from slots up to
    k - window has arrived; "realtime": slot k is sent at t0 + k T. Every wait is bounded by
    ``timeout``; after the first wait that runs out the run finishes without waiting (and
    ``stalled`` is set). ``events``: kill, down, silence faults (see ``FAULTS``); before each
    the host waits for every expected output, so the run stays deterministic. ``log``: an open
    text file that gets every frame both ways as candump ``-L`` lines. ``close``: end the
    stream (both nodes finish, the firmware's counters are collected, the link is closed).
    ``ft``: the firmware runs with ``--ft``; the host's node expects PlantFt too.
    """
    if window < 1 or window > 100:
        raise ValueError("window must be 1..100 samples (codes wrap at 256)")
    config = config if config is not None else Config()
    return _Runner(link, proto, slots, config, reorder, max_hold, gap_timeout, mode, window, events, log,
                   T, timeout, progress, ft).run(close)


# The runner fed one slot at a time as the samples are made (tvid.bus.live.LiveStream): the
# same state and steps as run_stream's.
StreamRunner = _Runner
