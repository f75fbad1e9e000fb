# SPDX-License-Identifier: MIT
"""The server's sample clock: sample k is due at ``t0 + k T`` (absolute deadlines, so a late
wake-up does not shift the samples after it), and how late each sample was taken.

A sample taken late is still taken: the vehicle and the identifier advance by sample count,
never by wall time, so no sample is lost and the record stays on its grid; the lateness is
measured and reported instead. ``late``: taken more than :data:`LATE_S` after its deadline (the
issue's p99 jitter target); ``missed``: taken one period or more after it, i.e. after the next
sample was already due (the participant's display skipped a beat).
"""
from __future__ import annotations

import asyncio
import time
from typing import AsyncIterator, Callable, Dict, Optional, Sequence

import numpy as np

__all__ = ["SampleClock", "LATE_S", "quantiles_ms", "lateness_stats"]

LATE_S = 0.002      # [s] a sample later than this is counted late
# asyncio's sleep wakes up to a millisecond late (epoll's timeout is in whole ms) and more under
# load, so the clock sleeps until SPIN_S before the deadline and then polls the loop (serving the
# sockets in between) until it is due: about SPIN_S / T of one core for a p99 near 0.1 ms.
SPIN_S = 0.002


def quantiles_ms(x_s: Sequence[float]) -> Dict[str, Optional[float]]:
    """p50, p99, max (and n) of times in seconds, in milliseconds; None when empty."""
    a = np.asarray(x_s, dtype=np.float64)
    if a.size == 0:
        return {"n": 0, "p50": None, "p99": None, "max": None}
    return {"n": int(a.size), "p50": float(np.percentile(a, 50) * 1e3),
            "p99": float(np.percentile(a, 99) * 1e3), "max": float(a.max() * 1e3)}


def lateness_stats(lateness_s: Sequence[float], T: float) -> dict:
    """The clock's figures of a run: jitter quantiles [ms], late and missed sample counts."""
    a = np.asarray(lateness_s, dtype=np.float64)
    return {"jitter_ms": quantiles_ms(a), "late": int(np.count_nonzero(a > LATE_S)),
            "missed": int(np.count_nonzero(a >= T)), "late_threshold_ms": LATE_S * 1e3}


class SampleClock:
    """Ticks at period ``T`` on the running asyncio loop; ``lateness[k]`` [s] is how long after
    its deadline sample k was handed out."""

    def __init__(self, T: float = 0.01, now: Callable[[], float] = time.perf_counter,
                 spin: float = SPIN_S):
        if not T > 0:
            raise ValueError(f"T must be positive, got {T!r}")
        if not 0 <= spin < T:
            raise ValueError(f"spin must be in [0, T), got {spin!r}")
        self.T, self._now, self.spin = float(T), now, float(spin)
        self.lateness = []

    async def ticks(self, n: int, lead: float = 0.05) -> AsyncIterator[int]:
        """Yield k = 0 .. n-1, each at (or after) its deadline; the first ``lead`` s from now."""
        t0 = self._now() + lead
        T, now, sleep, spin = self.T, self._now, asyncio.sleep, self.spin
        for k in range(n):
            due = t0 + k * T
            wait = due - now() - spin
            # behind schedule: no sleep to catch up, but yield once so the sockets are served
            await sleep(wait if wait > 0 else 0)
            while now() < due:
                await sleep(0)
            self.lateness.append(now() - due)
            yield k

    def stats(self) -> dict:
        return lateness_stats(self.lateness, self.T)
