# SPDX-License-Identifier: MIT
"""``tvid lab --bench S``: the server's half of the loop timed without a browser. The sample
clock runs for S seconds of back-to-back TV12F runs, each sample doing what a live run does
(vehicle, the live estimator bank -- in-process pipelines, or tvid-fw over the bus with
``--bus`` --, the display update encoded as JSON), the stick held by the simulator's pilot
(:mod:`tvid.lab.pilot`); prints the clock's jitter and late/missed samples (and, with
``--realtime``, under the scheduling it asked for).
The page's frame times and input-to-display delay need a browser: the lab's browser test
prints them (tests/python/test_lab_browser.py)."""
from __future__ import annotations

import asyncio
import json
import os
import time
from typing import Callable, List, Sequence

import numpy as np

from tvid.lab.clock import SampleClock, lateness_stats, quantiles_ms
from tvid.lab.liverun import STICK_GAIN, LiveRun
from tvid.lab.pilot import SyntheticPilot
from tvid.lab.protocol import RunPlan
from tvid.lab.realtime import collector_paused

__all__ = ["bench"]


async def _fly(seconds: float, make_bank: Callable[[], object], T: float, work: List[float],
               pause_gc: bool = False) -> List[float]:
    lateness: List[float] = []
    end = time.perf_counter() + seconds
    i = 0
    while time.perf_counter() < end:
        i += 1
        run = LiveRun(RunPlan(i, "TV12F", 5.0, False), make_bank(), T)
        await run.bank.start()
        pilot = SyntheticPilot("TV12F", run.vehicle.t_change, T)
        clock = SampleClock(T)
        with collector_paused(pause_gc):
            async for k in clock.ticks(run.n):
                x = max(-1.0, min(1.0, pilot.step(run.vehicle.error()) / STICK_GAIN))
                run.stick(x, k, 0.0)
                t0 = time.perf_counter()
                json.dumps(run.sample(clock.lateness[k]))
                work.append(time.perf_counter() - t0)
                if time.perf_counter() >= end:
                    break
        await run.bank.finish(run)
        lateness += clock.lateness
    return lateness


def bench(seconds: float, make_bank: Callable[[], object], T: float = 0.01, scheduling: Sequence[str] = (),
          pause_gc: bool = False) -> dict:
    work: List[float] = []
    lat = asyncio.run(_fly(seconds, make_bank, T, work, pause_gc))
    w = quantiles_ms(work)
    st = lateness_stats(lat, T)
    la = os.getloadavg()
    j = st["jitter_ms"]
    print(f"lab clock benchmark: {j['n']} samples ({j['n'] * T:.1f} s at {1 / T:g} Hz), jitter p50 "
          f"{j['p50']:.3f} ms, p99 {j['p99']:.3f} ms, max {j['max']:.3f} ms; late (> "
          f"{st['late_threshold_ms']:g} ms) {st['late']}, missed (>= one period) {st['missed']}; "
          f"per-sample work (vehicle, estimator, JSON) p50 {w['p50']:.3f} ms, p99 {w['p99']:.3f} ms; "
          f"load average {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}, {os.cpu_count()} CPUs; scheduling: "
          f"{'; '.join(scheduling) or 'normal'}")
    return {**st, "work_ms": w, "load": la, "lateness": np.asarray(lat)}
