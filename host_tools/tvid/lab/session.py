# SPDX-License-Identifier: MIT
"""The session: the plan, the run being flown, the clients, and what each may do.

Transport-free (the server hands it :class:`Client` objects that send text): one participant
page at a time (a second one is refused with a reason, the first keeps flying), any number of
experimenter pages. Only an experimenter starts or aborts a run; the participant's socket
carries input (:mod:`tvid.lab.messages`), and every message that is refused is counted by reason
and answered with the reason. A run ends when its last sample is taken, or early when the
participant's page goes away, an experimenter aborts or the server stops: then it is recorded
as it stands, marked incomplete, and the same run (condition, run-in) is flown again next
(except when the server stops). A run that cannot be written (a full disk, no permission) is
kept in memory, marked not saved, and written again after every later run and at shutdown;
the session goes on either way. Sending never holds up the clock: each client has a short
queue, and a client that falls behind loses its oldest display updates (counted), never a
recorded sample.
"""
from __future__ import annotations

import asyncio
import collections
import json
import os
import time
from typing import Callable, Dict, List, Optional, Sequence

from tvid.lab.clock import SampleClock
from tvid.lab.liverun import LiveRun
from tvid.lab.messages import MessageError, parse_experimenter, parse_participant
from tvid.lab.protocol import RunPlan
from tvid.lab.realtime import collector_paused
from tvid.lab.record import record_paths, write_run

__all__ = ["Client", "LabSession", "LIVE_EVERY"]

LIVE_EVERY = 10         # the experimenter's page gets every 10th sample (10 Hz)
QUEUE = 64              # display updates held per client before the oldest is dropped


class Client:
    """One page's socket: ``send`` is the transport's ``async send_text``; messages wait in a
    bounded queue drained by :meth:`pump` (the server runs it as a task per socket)."""

    def __init__(self, send: Callable[[str], "asyncio.Future"], name: str):
        self._send, self.name = send, name
        self._q: asyncio.Queue = asyncio.Queue(QUEUE)
        self.dropped = 0
        self.closed = False

    def post(self, msg: dict) -> None:
        if self.closed:
            return
        if self._q.full():
            self._q.get_nowait()
            self.dropped += 1
        self._q.put_nowait(json.dumps(msg, allow_nan=False))

    async def pump(self) -> None:
        while not self.closed:
            text = await self._q.get()
            await self._send(text)


class LabSession:
    """A session of ``plan``, runs recorded into ``out_dir``, each with a fresh estimator bank
    from ``make_bank`` (:mod:`tvid.lab.estimators`, or a list of pipelines: the bank of the
    command's options; ``config_info`` describes it). ``clock``: makes each run's sample clock
    (default :class:`SampleClock` of period T); ``pause_gc``: no cyclic garbage collection while
    a run flies (``--realtime``, :func:`tvid.lab.realtime.collector_paused`)."""

    def __init__(self, plan: Sequence[RunPlan], out_dir: str, make_bank: Callable[[], object],
                 config_info: dict, T: float = 0.01, rest: float = 0.0, log: Callable[[str], None] = print,
                 now: Callable[[], float] = time.monotonic, clock: Optional[Callable[[], SampleClock]] = None,
                 pause_gc: bool = False):
        if not plan:
            raise ValueError("the session has no runs")
        self.plan, self.out_dir, self.T, self.rest = list(plan), out_dir, float(T), float(rest)
        self.make_bank, self.config_info, self.log, self.now = make_bank, config_info, log, now
        self.make_clock = clock or (lambda: SampleClock(self.T))
        self.pause_gc = bool(pause_gc)
        self.unsaved: List[LiveRun] = []        # runs not written yet (kept in memory, retried)
        self.participant: Optional[Client] = None
        self.experimenters: List[Client] = []
        self.refused = collections.Counter()    # refused messages and clients, by reason
        self.next_index = 0
        self.current: Optional[LiveRun] = None
        self.task: Optional[asyncio.Task] = None
        self.rest_until = 0.0
        self.finished: List[dict] = []
        self.device: Dict[str, str] = {"kind": "mouse", "id": ""}    # as the page last reported it

    # --- status ------------------------------------------------------------------------------
    @property
    def phase(self) -> str:
        if self.current is not None:
            return "running"
        if self.next_index >= len(self.plan):
            return "done"
        return "rest" if self.now() < self.rest_until else "ready"

    def status(self) -> dict:
        nxt = self.plan[self.next_index].as_dict() if self.next_index < len(self.plan) else None
        return {"type": "status", "phase": self.phase, "runs": len(self.plan), "next": nxt,
                "current": None if self.current is None else self.current.plan.as_dict(),
                "t_change": None if self.current is None else self.current.vehicle.t_change,
                "rest_left": max(0.0, self.rest_until - self.now()),
                "participant": self.participant is not None, "refused": dict(self.refused),
                "detectors": [] if self.current is None else
                [{"name": d.name, "param": d.param, "delta": d.delta} for d in self.current.detectors],
                "finished": self.finished, "unsaved": [r.plan.label for r in self.unsaved],
                "config": self.config_info}

    def _broadcast(self, msg: dict) -> None:
        for c in self.experimenters:
            c.post(msg)

    def _tell_participant(self) -> None:
        if self.participant is not None:
            self.participant.post({"type": "phase", "phase": self.phase,
                                   "run": len(self.finished) + (self.current is not None),
                                   "runs": len(self.plan)})

    def _changed(self) -> None:
        self._broadcast(self.status())
        self._tell_participant()

    # --- the participant -----------------------------------------------------------------------
    def participant_connected(self, client: Client) -> Optional[str]:
        """None when ``client`` is now the participant, else why it is refused."""
        if self.participant is not None:
            self.refused["second_participant"] += 1
            self._changed()
            return "another participant page is connected: one participant at a time"
        self.participant = client
        client.post({"type": "config", "stick_gain": self._stick_gain(), "T": self.T})
        self._changed()
        return None

    @staticmethod
    def _stick_gain() -> float:
        from tvid.lab.liverun import STICK_GAIN
        return STICK_GAIN

    def participant_disconnected(self, client: Client, server_stopping: bool = False) -> None:
        """The page went; ``server_stopping``: because the server closed it on its way down."""
        if client is not self.participant:
            return
        self.participant = None
        if self.current is not None and self.current.end_reason is None:
            self.current.end_reason = "server stopped" if server_stopping else "participant page disconnected"
        self._changed()

    def participant_message(self, client: Client, raw) -> None:
        if client is not self.participant:
            return
        try:
            msg = parse_participant(raw)
        except MessageError as exc:
            self.refused[exc.reason] += 1
            if self.refused[exc.reason] <= 20:      # the first ones answered, all counted
                client.post({"type": "error", "reason": exc.reason, "message": str(exc)})
            return
        run = self.current
        kind = msg["type"]
        if kind == "device":
            self.device = {"kind": msg["kind"], "id": msg["id"]}
        if run is None:
            return                                  # between runs input has nothing to drive
        if kind == "stick":
            run.stick(msg["x"], msg["seq"], msg["t"])
        elif kind == "press":
            t = run.press()
            self._broadcast({"type": "press", "t": t})
        elif kind == "device":
            run.device = dict(self.device)
        elif kind == "timing":
            run.timing(msg["frames"], msg["delays"])

    # --- the experimenter ------------------------------------------------------------------------
    def experimenter_connected(self, client: Client) -> None:
        self.experimenters.append(client)
        client.post(self.status())

    def experimenter_disconnected(self, client: Client) -> None:
        if client in self.experimenters:
            self.experimenters.remove(client)

    def experimenter_message(self, client: Client, raw) -> None:
        try:
            msg = parse_experimenter(raw)
            err = self.start_next() if msg["type"] == "start" else self.abort("aborted by the experimenter")
        except MessageError as exc:
            self.refused[f"experimenter_{exc.reason}"] += 1
            err = str(exc)
        if err:
            client.post({"type": "error", "message": err})

    # --- runs ---------------------------------------------------------------------------------------
    def start_next(self) -> Optional[str]:
        """Start the next run of the plan; the reason when it cannot start now."""
        phase = self.phase
        if phase == "running":
            return f"{self.current.plan.label} is running"
        if phase == "done":
            return "the session is complete"
        if phase == "rest":
            return f"rest: {self.rest_until - self.now():.0f} s left"
        if self.participant is None:
            return "no participant page is connected"
        plan = self.plan[self.next_index]
        run = LiveRun(plan, self.make_bank(), self.T)
        run.device = dict(self.device)
        self.current = run
        self.task = asyncio.get_running_loop().create_task(self._fly(run))
        self.log(f"{plan.label}: {plan.condition}, run-in {plan.run_in:g} s{', training' if plan.training else ''}"
                 f", change at {run.vehicle.t_change:.2f} s")
        self._changed()
        return None

    def abort(self, reason: str) -> Optional[str]:
        if self.current is None:
            return "no run is running"
        self.current.end_reason = reason
        return None

    async def _fly(self, run: LiveRun) -> None:
        clock = self.make_clock()
        try:
            try:
                await run.bank.start()          # tvid-fw: spawned, off the clock
            except Exception as exc:            # no firmware binary, no SocketCAN: say so, go on
                run.end_reason = f"{run.bank.source} could not start: {exc}"
                self.log(f"{run.plan.label}: {run.end_reason}")
                return
            with collector_paused(self.pause_gc):
                async for k in clock.ticks(run.n):
                    if run.end_reason is not None:
                        break
                    state = run.sample(clock.lateness[k])
                    if self.participant is not None:
                        self.participant.post(state)
                    if run.k % LIVE_EVERY == 0 or run.done:
                        self._broadcast(run.live_view())
        finally:
            await self._finish(run)

    async def _finish(self, run: LiveRun) -> None:
        try:
            await run.bank.finish(run)          # tvid-fw: the rest of its frames, the checks
        except Exception as exc:                # the firmware died: the run keeps what came
            run.bank.close()
            run.notes.append(f"{run.bank.source}: the end of the stream failed: {exc}")
            self.log(f"{run.plan.label}: {run.notes[-1]}")
        self.log(run.summary_line())
        err = await self._save(run)
        for old in list(self.unsaved):          # written late: once space is freed
            if old is not run and await self._save(old) is None:
                self.log(f"{old.plan.label}: written now into {self.out_dir}")
                for f in self.finished:
                    if f["label"] == old.plan.label:
                        f.update(saved=True, error=None, files=self._paths(old))
        complete = run.k == run.n and run.end_reason is None
        again = None
        if not complete and run.end_reason != "server stopped":
            again = run.plan.again()            # the next run is this one once more
            self.plan.insert(self.next_index + 1, again)
            self.log(f"{run.plan.label} is incomplete: {again.label} ({again.condition}, run-in "
                     f"{again.run_in:g} s) is next")
        self.finished.append({"label": run.plan.label, "condition": run.plan.condition,
                              "run_in": run.plan.run_in, "training": run.plan.training, "complete": complete,
                              "end_reason": run.end_reason, "again": None if again is None else again.label,
                              "samples": run.k, "saved": err is None, "files": self._paths(run) if err is None else [],
                              "error": err, "timing": run.timing_stats(), "estimates": run.bank.info(),
                              "detections": run.detections(), "t_press": run.presses[:1]})
        self.current = None
        self.next_index += 1
        self.rest_until = self.now() + self.rest
        self._broadcast({"type": "finished", **self.finished[-1]})
        self._changed()

    def _paths(self, run: LiveRun) -> List[str]:
        return [p for p in record_paths(self.out_dir, run) if os.path.exists(p)]

    async def _save(self, run: LiveRun) -> Optional[str]:
        """Write ``run``; None when it is on disk, else why not (it is then kept in memory)."""
        try:
            await asyncio.to_thread(write_run, self.out_dir, run, self.config_info, {"runs": len(self.plan)})
        except OSError as exc:              # a full disk, no permission: say so, keep the session
            if run not in self.unsaved:
                self.unsaved.append(run)
            err = (f"cannot write {run.plan.label} into {self.out_dir}: {exc.strerror or exc}; not saved, "
                   f"kept in memory and written again after the next run and at shutdown")
            self.log(err)
            return err
        if run in self.unsaved:
            self.unsaved.remove(run)
        return None

    async def close(self) -> None:
        """The server stops: a run in flight ends here and is recorded as incomplete."""
        if self.current is not None and self.task is not None:
            self.current.end_reason = "server stopped"
            await self.task
        for run in list(self.unsaved):          # a last try; what stays unwritten is said
            if await self._save(run) is None:
                self.log(f"{run.plan.label}: written now into {self.out_dir}")
        for run in self.unsaved:
            self.log(f"{run.plan.label}: NOT SAVED (the disk refused it to the end)")
