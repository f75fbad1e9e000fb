# SPDX-License-Identifier: MIT
"""``tvid lab --realtime``: the scheduling a real lab gives its sample clock.

The clock, the sockets and the live pipeline share one asyncio thread (:mod:`tvid.lab.server`),
so that thread is what has to wake on time. Under load the kernel's fair scheduler lets a
busy neighbour finish its slice first (several ms); a SCHED_FIFO thread preempts every normal
one as soon as its timer fires. What :func:`enter_realtime` does, each step on its own so one
refusal does not cost the others:

- ``SCHED_FIFO`` at ``priority`` for the calling thread (call it before the server starts:
  every thread started later, uvicorn's, the save worker's, and ``tvid-fw`` spawned with
  ``--bus``, inherits it);
- ``mlockall(MCL_CURRENT | MCL_FUTURE)``: no page fault on the clock's path waits for the disk;
- optionally the CPUs it may run on (``sched_setaffinity``);
- ``gc.freeze()``: the objects of start-up are left out of later collections, which keeps the
  collector's pauses short; and while a run flies the cyclic collector is paused altogether
  (:func:`collector_paused`, collected between runs): a full collection over a run's objects
  takes tens of ms (measured 37-57 ms with ``--bus``, whose stream keeps every frame), a CPU
  stall no scheduling can hide. Reference counting still frees everything acyclic.

Without the privilege (root, CAP_SYS_NICE or an RLIMIT_RTPRIO) the step is skipped and said so
in one line; nothing else changes. The kernel's RT throttling (``sched_rt_runtime_us``) stays
as the system has it. The clock still counts every late and missed sample (:mod:`tvid.lab.clock`).
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import os
from typing import Iterator, List, Optional, Sequence, Tuple

__all__ = ["enter_realtime", "collector_paused", "DEFAULT_PRIORITY"]

DEFAULT_PRIORITY = 50       # mid-range: the level of the kernel's threaded IRQ handlers, below its watchdogs (99)
_MCL_CURRENT, _MCL_FUTURE = 1, 2


def _mlockall() -> Optional[str]:
    """None when locked, else why not."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError as exc:
        return f"no libc to call mlockall: {exc}"
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
        return os.strerror(ctypes.get_errno())
    return None


def enter_realtime(priority: int = DEFAULT_PRIORITY, cpus: Optional[Sequence[int]] = None,
                   lock_memory: bool = True) -> Tuple[bool, List[str]]:
    """Real-time scheduling for this thread (and the threads and processes it starts); returns
    (SCHED_FIFO granted, one line per step: what was done or why not)."""
    notes: List[str] = []
    fifo = False
    if not hasattr(os, "sched_setscheduler"):
        return False, ["real-time scheduling: not available on this system"]
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not lo <= priority <= hi:
        raise ValueError(f"SCHED_FIFO priority must be {lo}..{hi}, got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        fifo = True
        notes.append(f"SCHED_FIFO priority {priority}")
    except PermissionError:
        notes.append("SCHED_FIFO not permitted (needs root, CAP_SYS_NICE or an rtprio limit): "
                     "normal scheduling")
    except OSError as exc:
        notes.append(f"SCHED_FIFO refused ({exc.strerror or exc}): normal scheduling")
    if lock_memory:
        why = _mlockall()
        notes.append("memory locked (mlockall)" if why is None else f"memory not locked ({why})")
    if cpus:
        try:
            os.sched_setaffinity(0, set(int(c) for c in cpus))
            notes.append(f"CPUs {','.join(str(c) for c in sorted(set(cpus)))}")
        except OSError as exc:
            notes.append(f"CPU affinity {list(cpus)} refused ({exc.strerror or exc})")
    gc.freeze()
    return fifo, notes


@contextlib.contextmanager
def collector_paused(pause: bool = True) -> Iterator[None]:
    """No cyclic garbage collection inside (``pause`` False: nothing changes); a collection
    after, so the cycles of a run go with it."""
    was = gc.isenabled()
    if pause and was:
        gc.disable()
    try:
        yield
    finally:
        if pause and was:
            gc.enable()
            gc.collect()
