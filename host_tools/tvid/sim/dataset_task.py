# SPDX-License-Identifier: MIT
"""The published data set's disturbance task, simulated with the cohorts' synthetic pilots.

Issue 21, section 1 measured the human figure the human-like cohort is calibrated on from 70
trials of a published tracking data set with this task (the data set is not in this
repository; its task is as the issue states it):

* vehicle ``q'' = u + d - q'``, i.e. ``1/(s (s + 1))`` (the paper's family ``Kc/(s (s + wc))``
  at ``Kc = wc = 1``), sampled at 60 Hz, 45 s per trial;
* reference zero (the pilot sees ``e = -q``), the disturbance ``d`` added to the stick input;
* ``d`` a sum of sines at ``p x 0.05`` Hz for the primes ``p = 2 .. 19``, amplitudes ``1/p``
  (the overall scale is arbitrary: the loop is linear and every statistic is relative), phases
  random per trial, faded in by a 5 s quadratic ramp, then two 20 s periods.

The loop is the plant's own (``plant.simulate_task``: same pilot, effects, remnant scaling and
C kernel). The vehicle is linear and time-invariant and starts at rest, so a disturbance at its
input is the same as a reference ``-Hc d``: ``e = -(Hc u + Hc d) = ft - Hc u`` with
``ft = -Hc d``, ``Hc d`` the vehicle's exact ZOH response to ``d`` alone (the kernel with a
zero pilot). ``SimResult.ft`` is that equivalent reference, ``SimResult.y`` the vehicle's
response to the pilot's stick, the vehicle's output ``q = -e``.

The pilot (**assumption**, not measured: the data set's pilot gains are not given): each
participant adapts to this vehicle as the crossover model has pilots adapt to a controlled
element (McRuer): its open loop keeps the crossover frequency and the phase margin it has after
the paper's CE change (vehicle ``30/(s (s + 0.2))``, the participant's after-change Ke, TL,
delay and neuromuscular system). At the same crossover the delay and the neuromuscular phase
are the same, so the lead makes up the vehicle's phase difference, ``atan(wc/0.2) -
atan(wc/1)``, and the gain restores ``|L(j wc)| = 1`` (``task_gains``: rational arithmetic and
square roots only, no libm). The pilot is time-invariant apart from the spec's drift and
lapses, with its delay, remnant and effects; the delay stays the participant's ``tau``
(0.27-0.29 s: 17-18 samples with the ZOH's) while the identification uses the issue's ``nk``
15.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import List, Optional, Tuple

import numpy as np

from tvid.sim import numerics
from tvid.sim.cohort import Cohort, Participant
from tvid.sim.plant import PilotParams, Scenario, SimResult, simulate_task
from tvid.sim.task import KC_AFTER, WC_AFTER

__all__ = ["FS", "TRIAL", "RAMP", "PERIOD", "PRIMES", "BASE_HZ", "VEHICLE_KC", "VEHICLE_WC",
           "disturbance", "vehicle_response", "crossover", "task_gains", "task_pilot", "TaskTrial", "simulate_trial",
           "cohort_trials"]

FS = 60.0                     # [Hz]
TRIAL = 45.0                  # [s]: 5 s ramp + two 20 s periods
RAMP = 5.0                    # [s], quadratic fade-in
PERIOD = 20.0                 # [s]
PRIMES = (2, 3, 5, 7, 11, 13, 17, 19)
BASE_HZ = 0.05                # [Hz]: the disturbance's lines are p x 0.05 Hz, up to 0.95 Hz
VEHICLE_KC, VEHICLE_WC = 1.0, 1.0

_STREAM_PHASE = 0xD157        # the phases' own stream: default_rng(SeedSequence([seed, tag]))


def disturbance(n: int, fs: float, rng: np.random.Generator) -> np.ndarray:
    """``min(1, (t/RAMP)^2) sum_p sin(2 pi p BASE_HZ t + phi_p) / p`` on ``n`` samples, the
    phases ``phi_p`` uniform on [0, 2 pi) from ``rng``."""
    t = np.arange(n, dtype=np.float64) / fs
    p = np.asarray(PRIMES, dtype=np.float64)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=len(PRIMES))
    s = numerics.sum_of_sines(t, 1.0 / p, 2.0 * math.pi * BASE_HZ * p, phase)
    r = np.minimum(1.0, t / RAMP)
    return r * r * s


def vehicle_response(d: np.ndarray, fs: float, kc: float = VEHICLE_KC,
                     wc: float = VEHICLE_WC) -> np.ndarray:
    """``Hc d``: the vehicle ``kc/(s (s + wc))`` from rest, ``d`` held over each sample (the
    closed-loop kernel with a zero pilot: its stick is ``d`` itself)."""
    n = len(d)
    ce = numerics.ce_coefficients(np.full(n, kc), np.full(n, wc), 1.0 / fs)
    y, _, _ = numerics.closed_loop(None, d, np.zeros((n, 4)), ce, np.ones(n, dtype=np.int64))
    return y


def _loop_gain2(w: float, ke: float, tl: float, kc: float, pole: float, zeta: float,
                omega: float) -> float:
    """``|L(j w)|^2`` of ``ke (1 + tl s) omega^2/(s^2 + 2 zeta omega s + omega^2)
    kc/(s (s + pole))`` (the delay has unit modulus)."""
    w2, o2 = w * w, omega * omega
    nm = o2 * o2 / ((o2 - w2) * (o2 - w2) + 4.0 * zeta * zeta * o2 * w2)
    return ke * ke * (1.0 + tl * tl * w2) * nm * kc * kc / (w2 * (w2 + pole * pole))


def crossover(ke: float, tl: float, kc: float, pole: float, zeta: float, omega: float) -> float:
    """The frequency [rad/s] where ``|L(j w)| = 1`` (bisection on 0.05-30 rad/s, where the
    loops here cross once: |L| falls monotonically there)."""
    lo, hi = 0.05, 30.0
    if not _loop_gain2(lo, ke, tl, kc, pole, zeta, omega) > 1.0 > \
            _loop_gain2(hi, ke, tl, kc, pole, zeta, omega):
        raise ValueError("the loop does not cross over between 0.05 and 30 rad/s")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if _loop_gain2(mid, ke, tl, kc, pole, zeta, omega) > 1.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def task_gains(participant: Participant, kc: float = VEHICLE_KC,
               pole: float = VEHICLE_WC) -> Tuple[float, float]:
    """``(Ke, Kedot)`` of the participant on ``kc/(s (s + pole))``: the crossover frequency
    and phase margin of its after-change loop kept (module docstring)."""
    ke0, tl0 = participant.ke_after, participant.kedot_after / participant.ke_after
    z, o = participant.zeta_nm, participant.omega_nm
    wc = crossover(ke0, tl0, KC_AFTER, WC_AFTER, z, o)
    # tan of the lead's phase, less the vehicles' phase difference: tan(a - b) from the tans
    ta, tb = wc * tl0, (wc / WC_AFTER - wc / pole) / (1.0 + wc * wc / (WC_AFTER * pole))
    tl = (ta - tb) / (1.0 + ta * tb) / wc
    if not tl > 0.0:
        raise ValueError("the vehicle needs no lead at this crossover")
    ke = math.sqrt(1.0 / _loop_gain2(wc, 1.0, tl, kc, pole, z, o))
    return ke, ke * tl


def task_pilot(participant: Participant, rng: Optional[np.random.Generator] = None,
               kc: float = VEHICLE_KC) -> PilotParams:
    """The participant's time-invariant pilot on the vehicle ``kc/(s (s + 1))``
    (``task_gains``), with its delay, neuromuscular system, effects and remnant."""
    ke, kedot = task_gains(participant, kc)
    return replace(participant.pilot("TI", rng), ke_before=ke, ke_after=ke, kedot_before=kedot,
                   kedot_after=kedot)


@dataclass(frozen=True)
class TaskTrial:
    """One simulated trial: ``result`` (``e``, ``u`` what the identifier sees; ``ft`` the
    equivalent reference ``-Hc d``) and the disturbance ``d`` added to the stick."""
    result: SimResult
    d: np.ndarray
    pid: int
    seed: int


def simulate_trial(pilot: PilotParams, seed: int, fs: float = FS,
                   trial: float = TRIAL) -> TaskTrial:
    """One trial of the data set's task; ``seed`` sets the disturbance's phases and the pilot's
    noise and effects (each from its own stream)."""
    sc = Scenario("TI", run_in=0.0, tm=trial, m=trial / 2.0, fs=fs, seed=int(seed))
    d = disturbance(sc.n_samples, fs,
                    np.random.default_rng(np.random.SeedSequence([int(seed), _STREAM_PHASE])))
    res = simulate_task(sc, pilot, -vehicle_response(d, fs), VEHICLE_KC, VEHICLE_WC)
    return TaskTrial(result=res, d=d, pid=0, seed=int(seed))


def cohort_trials(cohort: Cohort, trials: int) -> List[TaskTrial]:
    """``trials`` trials per participant of ``cohort`` (participant-major), each with its own
    seed from the cohort's seed, the participant and the trial index."""
    out = []
    for p in cohort.participants:
        for k in range(trials):
            ss = np.random.SeedSequence([cohort.seed, p.pid, k, 0xDA7A])
            seed = int(ss.generate_state(2, dtype=np.uint64)[0] >> np.uint64(1))   # 63-bit
            pilot = task_pilot(p, np.random.default_rng(np.random.SeedSequence([seed, 7])))
            out.append(replace(simulate_trial(pilot, seed), pid=p.pid))
    return out
