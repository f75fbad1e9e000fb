#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""How libtvid's innovation detector (tvid_innov.h) scores on a cohort it was not tuned on.

Learned on a training cohort (``--train-seed``): the direction, the mean change of the
identified theta (the paper's RLS-ARX) from the 15 s before the CE change to 5-15 s after it,
over its TV12F and TV12S runs, as a unit vector; the threshold, a quantile (``--quantile``) of
the detector's largest statistic on the training cohort's no-change (TI) runs after
``--detect-from`` seconds of the measurement window. Judged on another seed (``--seed``): the
paper's scoring (tvid.experiment.scoring: TP for a confirmation in (M, 60 s)) of the TV12F and
TV12S runs, the median lag against the median button lag, and false alarms per hour of the
test cohort's TI runs (the detector restarted 15 s after each alarm). Every cohort named by
``--cohort`` (default: human-like, high-drift, mixed and stationary) is judged with its own training seed.

    python studies/innovation_lead.py [--cohort human-like stationary] [--seed 1] [--train-seed 2]
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np

from tvid import Config, Innovation, InnovationDetector, Pipeline
from tvid.experiment.scoring import M, confusion, score_run
from tvid.sim.cohort import Cohort
from tvid.sim.plant import simulate

T = 0.01
RESTART = 15.0   # [s] after a false alarm on a no-change run, as the prototype


def simulated(runs):
    return [(spec, simulate(spec.scenario(), spec.pilot())) for spec in runs]


def direction(train) -> tuple:
    d = []
    for spec, sim in train:
        th = Pipeline(Config()).run(sim.e, sim.u).theta
        k0 = int(round(sim.t_change / T))
        d.append(th[k0 + 500:k0 + 1500].mean(0) - th[k0 - 1500:k0].mean(0))
    v = np.mean(d, axis=0)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def first_detection(cfg: Innovation, e, u, start: int):
    return InnovationDetector(replace(cfg, detect_start=start)).run(e, u)


def max_stat(cfg: Innovation, spec, sim, detect_from: float) -> float:
    r = InnovationDetector(cfg).run(sim.e, sim.u)
    k0 = int(round((spec.run_in + detect_from) / T))
    return float(r.stat[k0:].max())


def false_alarms(cfg: Innovation, runs, detect_from: float):
    n, hours = 0, 0.0
    for spec, sim in runs:
        k = int(round((spec.run_in + detect_from) / T))
        hours += (sim.e.size - k) * T / 3600
        while k < sim.e.size:
            r = first_detection(cfg, sim.e, sim.u, k)
            if r.confirmation is None:
                break
            n += 1
            k = r.confirmation + int(RESTART / T)
    return n, hours


def judge(name: str, seed: int, train_seed: int, quantile: float, detect_from: float, n_ref: int) -> None:
    t0 = time.perf_counter()
    train = Cohort(seed=train_seed, spec=name, n_reference=n_ref)
    test = Cohort(seed=seed, spec=name, n_reference=n_ref)
    d = direction(simulated(train.runs()))
    base = Innovation(directions=(d,))
    maxima = np.array([max_stat(base, spec, sim, detect_from) for spec, sim in simulated(train.references())])
    cfg = Innovation(directions=(d,), threshold=float(np.quantile(maxima, quantile)))
    print(f"\n{name} cohort: trained on seed {train_seed}, judged on seed {seed}")
    print(f"direction (a1 a2 b0 b1): {', '.join(f'{x:+.3f}' for x in d)}; threshold {cfg.threshold:.2f} "
          f"(quantile {quantile:g} of {maxima.size} no-change maxima)")
    print("| condition | TP | FP | FN | median lag [s] | median button lag [s] |")
    print("|---|---:|---:|---:|---:|---:|")
    for cond in ("TV12F", "TV12S"):
        outs, lags, button = [], [], []
        for spec, sim in simulated(test.runs(cond)):
            r = first_detection(cfg, sim.e, sim.u, int(round((spec.run_in + detect_from) / T)))
            on = None if r.onset is None else r.onset * T
            cf = None if r.confirmation is None else r.confirmation * T
            o = score_run(on, cf, spec.run_in)
            outs.append(o)
            button.append(sim.t_button - sim.t_change)
            if o.kind == "TP":
                lags.append(o.t_d - M)
        c = confusion(outs)
        lag = f"{np.median(lags):.1f}" if lags else "--"
        print(f"| {cond} | {c.TP} | {c.FP} | {c.FN} | {lag} | {np.median(button):.1f} |")
    n, hours = false_alarms(cfg, simulated(test.references()), detect_from)
    print(f"false alarms on no-change runs: {n} in {hours:.2f} h ({n / hours:.2f} per hour)")
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--cohort", nargs="+", default=["human-like", "high-drift", "mixed", "stationary"], help="cohort specs to judge")
    ap.add_argument("--seed", type=int, default=1, help="the judged cohort's seed (default 1)")
    ap.add_argument("--train-seed", type=int, default=2, help="the training cohort's seed (default 2)")
    ap.add_argument("--quantile", type=float, default=0.97, help="threshold quantile (default 0.97)")
    ap.add_argument("--detect-from", type=float, default=5.0, help="[s] of the measurement window (5)")
    ap.add_argument("--references", type=int, default=15, help="TI runs per participant (default 15)")
    a = ap.parse_args(argv)
    for name in a.cohort:
        judge(name, a.seed, a.train_seed, a.quantile, a.detect_from, a.references)
    return 0


if __name__ == "__main__":
    sys.exit(main())
