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

from tvid.experiment.innov import describe, false_alarm_line, innovation_header, innovation_rows, judge, learn
from tvid.sim.cohort import Cohort
from tvid.tables import md_table


def judge_cohort(name: str, seed: int, train_seed: int, quantile: float, detect_from: float, n_ref: int) -> None:
    t0 = time.perf_counter()
    train = Cohort(seed=train_seed, spec=name, n_reference=n_ref)
    test = Cohort(seed=seed, spec=name, n_reference=n_ref)
    cfg = learn(train, detect_from, quantile)
    res = judge(cfg, train_seed, test, detect_from)
    print(f"\n{name} cohort: trained on seed {train_seed}, judged on seed {seed}")
    print(f"{describe(cfg)}; quantile {quantile:g}")
    print(md_table(innovation_rows(res), innovation_header(res), align="l" + "r" * 5))
    print(false_alarm_line(res))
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
        judge_cohort(name, a.seed, a.train_seed, a.quantile, a.detect_from, a.references)
    return 0


if __name__ == "__main__":
    sys.exit(main())
