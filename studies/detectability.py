#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""How much of the detection problem is the estimator's: the detectors on the true gains.

    .venv/bin/python studies/detectability.py [--cohort high-drift] [--seed 3] [--lam L]
        [--estimator arx|iv|iv-t] [--jobs 2]

For one cohort (the protocol runs: 72 per condition, and its 24 reference runs for the TICA
centres), every run is simulated once and scored twice with the same detector grid as
``tvid tune`` (Ke and Kedot, every kind): once on the gains the paper's RLS-ARX identifies, and
once on the simulator's *true* Ke(t), Kedot(t) (drift and lapses included, sample by sample,
valid everywhere). Each is tuned **in sample** (the setting is chosen on the very runs it is
scored on, no lag constraint), so each figure is an upper bound of what a tuned setting of
that kind can reach on that cohort, not a result to compare with the held-out matrices of
EXPERIMENT.md. The gap between the two rows is what the identification costs the detector;
the "truth" row is what the cohort's participants themselves allow. ``--lam``: the RLS
forgetting factor of the identification (default the paper's), to see how far the estimator's
memory moves the gap; ``--estimator``: the paper's RLS-ARX (default), the bias-free IV, or the IV
with its tracking options (iv-t: boost 0.98, hold; docs/ESTIMATORS.md), to see how far a
bias-free estimate closes it. The grid is ``tvid tune``'s without the gate on the uncertainty
(the true gains have no sigma, and both rows must search the same grid).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from tvid.experiment.identify_eval import TRACKING
from tvid.experiment.runner import (DEFAULT_DETECT_FROM, ExperimentResult, RunRecord,
                                    _pool_context, identification_config, identify_runs,
                                    tica_centres)
from tvid.experiment.tune import GRID, tune_setting
from tvid.sim import simulate
from tvid.sim.cohort import COHORT_SPECS, Cohort
from tvid.tables import text_table

UNGATED = {m: {k: v for k, v in g.items() if k != "gate"} for m, g in GRID.items()}

PARAMS = ("Ke", "Kedot")
PAPER_LAM = identification_config().lam


def _truth(job):
    """Worker: the simulator's true gains of one run, as a record the detectors read."""
    i, spec = job
    simr = simulate(spec.scenario(), spec.pilot())
    n = simr.ke.size
    return i, RunRecord(spec=spec, run_in=spec.run_in, t_change=simr.t_change,
                        t_button=simr.t_button, T=1.0 / spec.scenario().fs, Ke=np.asarray(simr.ke, float),
                        Kedot=np.asarray(simr.kedot, float), valid=np.ones(n, dtype=bool),
                        pipeline={}, remnant_ratio=simr.remnant_ratio, rejected=0, check=0, dec={})


ESTIMATORS = {"arx": {"estimator": "arx"}, "iv": {"estimator": "iv"},
              "iv-t": {"estimator": "iv", **TRACKING}}     # iv-t: identify-eval's IV-T


def _records(specs, traces: str, jobs: int, pool, cfg):
    if traces == "truth":
        it = pool.imap(_truth, list(enumerate(specs))) if pool else map(_truth, enumerate(specs))
        return [r for _, r in sorted(it, key=lambda x: x[0])]
    return [r[0] for r in identify_runs([(s, [cfg]) for s in specs], jobs, progress=False,
                                        pool=pool)]


def bound(cohort: Cohort, traces: str, jobs: int = 2, lam: float = PAPER_LAM, estimator: str = "arx") -> dict:
    """In-sample tuned (TP, FP, FN) per (condition, method, param) on ``traces``."""
    cfg = dataclasses.replace(identification_config(DEFAULT_DETECT_FROM), lam=lam, **ESTIMATORS[estimator])
    pool = _pool_context().Pool(jobs) if jobs > 1 else None
    try:
        refs = _records(cohort.references(), traces, jobs, pool, cfg)
        recs = _records(cohort.runs(), traces, jobs, pool, cfg)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    centres = tica_centres(refs, DEFAULT_DETECT_FROM)
    exp = ExperimentResult(cohort, DEFAULT_DETECT_FROM, cfg, centres, refs, recs)
    tres = tune_setting(exp, grid=UNGATED, lag_constraint="none")
    table = exp.evaluate(tres.setting).table()
    return {k: (c.TP, c.FP, c.FN, tres.setting.describe(k[1], k[2]))
            for k, c in table.items() if k[2] in PARAMS}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="detectability.py", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 2)[2])
    ap.add_argument("--cohort", default="high-drift", choices=sorted(COHORT_SPECS),
                    help="cohort spec (default: high-drift)")
    ap.add_argument("--seed", type=int, default=3, help="cohort seed (default: 3, a test seed of tvid tune)")
    ap.add_argument("--lam", type=float, default=PAPER_LAM,
                    help=f"RLS forgetting factor of the identification (default: the paper's {PAPER_LAM:g})")
    ap.add_argument("--estimator", choices=sorted(ESTIMATORS), default="arx",
                    help="identification: the paper's RLS-ARX (default), the IV, or the IV with its tracking "
                         "options (iv-t)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default: 2)")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    cohort = Cohort(seed=a.seed, spec=a.cohort)
    res = {tr: bound(cohort, tr, a.jobs, a.lam, a.estimator) for tr in ("identified", "truth")}
    rows = []
    for param in PARAMS:
        for method in sorted({k[1] for k in res["truth"]}):
            cells = []
            for cond in ("TV12F", "TV12S"):
                for tr in ("identified", "truth"):
                    tp, fp, fn, _ = res[tr][(cond, method, param)]
                    cells.append(f"{tp}/{fp}/{fn}")
            rows.append([param, method] + cells)
    n = len(cohort.runs()) // 2
    lam = "" if a.lam == PAPER_LAM else f", RLS lambda {a.lam:g}"
    name = {"arx": "RLS-ARX", "iv": "IV", "iv-t": "IV-T"}[a.estimator]
    print(f"detectability: cohort {a.cohort} seed {a.seed}{lam}; TP/FP/FN of {n} runs per condition, "
          f"each kind tuned in sample on the {name}-identified and on the true gains")
    print(text_table(rows, ["param", "method", "TV12F identified", "TV12F truth", "TV12S identified",
                            "TV12S truth"]))
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
