#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Print the spread of identified Ke/Kedot in the time-invariant runs of synthetic cohorts
(tvid.sim.cohort.spread_report): the figure docs/PARTICIPANTS.md calibrates against.

    .venv/bin/python studies/participant_spread.py [--seed 1] [--participants 8] [--reference 8]
                                                 [--spec stationary --spec high-drift | spec.json]
                                                 [--override '{"drift_sd": [0.3, 1.2]}']
    .venv/bin/python studies/participant_spread.py --reconcile [--seeds 60]

``--override`` replaces fields of every spec (JSON, CohortSpec field names): the calibration
trials of docs/PARTICIPANTS.md. ``--reconcile`` prints, for candidate windowings of the
statistic, the default pilot's TI runs at remnant 0.05/0.15/0.25 (seeds 0..N-1) beside the
issue's figures for the same simulator: the table that chose the statistic.
"""
import argparse
import json
import os
from dataclasses import replace

import numpy as np

from tvid.sim.cohort import (HUMAN_SPREAD, SPREAD_MODES, cohort_spec, format_spread_report,
                             moving_deviation_spread, spread_report)

REMNANTS = (0.05, 0.15, 0.25)
# The issue's figures for the project's simulator (TI runs, per remnant): Ke spread, IQR/median.
ISSUE = {0.05: (0.05, 0.08), 0.15: (0.09, 0.15), 0.25: (0.13, 0.21)}
W = 1000                                          # 10 s at 100 Hz


def _blocks(x, ok):
    """sd within non-overlapping 10 s windows (about each window's own mean), mean over the
    windows, over the median."""
    sds = [np.std(x[i:i + W][ok[i:i + W]]) for i in range(0, len(x) - W + 1, W)
           if ok[i:i + W].sum() > W // 2]
    return float(np.mean(sds) / np.median(x[ok]))


def _trailing(x, ok, lo, min_valid):
    """Trailing 10 s mean over all of x, deviations counted from sample lo on, a sample counting
    once min_valid samples of its window are valid."""
    cs = np.concatenate([[0.0], np.cumsum(np.where(ok, x, 0.0))])
    cn = np.concatenate([[0], np.cumsum(ok)])
    k = np.arange(max(lo, W - 1), len(x))
    s, c = cs[k + 1] - cs[k + 1 - W], cn[k + 1] - cn[k + 1 - W]
    use = ok[k] & (c >= min_valid)
    return float(np.std(x[k[use]] - s[use] / c[use]) / np.median(x[lo:][ok[lo:]]))


def _about_centre(res, out):
    """sd of Ke minus the MA detector's own centre trace (tvid identify's MA-Ke_centre)."""
    m = res.measurement()
    x, ok, c = out.Ke[m], out.valid[m], out.detections[0].centre[m]
    use = ok & np.isfinite(c)
    return float(np.std(x[use] - c[use]) / np.median(x[ok]))


def _meas(f):
    return lambda res, out: f(out.Ke[res.measurement()], out.valid[res.measurement()])


mds = moving_deviation_spread
# (label, run-in [s], n_s of the pipeline's MA-Ke detector, Ke spread of one run)
CANDIDATES = [
    ("centred, measurement window (the statistic before)", 10.0, 1500,
     _meas(lambda x, v: mds(x, W, v, "centred"))),
    ("centred, run-in 0 (tvid simulate's default)", 0.0, 1500,
     _meas(lambda x, v: mds(x, W, v, "centred"))),
    ("centred, whole run (run-in included)", 10.0, 1500,
     lambda res, out: mds(out.Ke, W, out.valid, "centred")),
    ("centred, invalid samples included, run-in 0", 0.0, 1500,
     _meas(lambda x, v: mds(x, W, None, "centred"))),
    ("sd per 10 s block, mean over blocks", 10.0, 1500, _meas(_blocks)),
    ("**trailing, measurement window (adopted)**", 10.0, 1500, _meas(lambda x, v: mds(x, W, v))),
    ("trailing, run-in 0 (tvid simulate's default)", 0.0, 1500, _meas(lambda x, v: mds(x, W, v))),
    ("trailing, mean taken over the run-in too", 10.0, 1500,
     lambda res, out: _trailing(out.Ke, out.valid, res.measurement().start, W)),
    ("trailing, windows >= half valid count, run-in 0", 0.0, 1500,
     _meas(lambda x, v: _trailing(x, v, 0, W // 2))),
    ("tvid identify's MA-Ke_centre (n_s 1500: 15 s)", 10.0, 1500, _about_centre),
    ("tvid identify's MA-Ke_centre, n_s 1000", 10.0, 1000, _about_centre),
]


def reconcile(n_seeds: int) -> str:
    """The table of CANDIDATES against ISSUE (markdown)."""
    import tvid  # noqa: PLC0415
    from tvid.sim.plant import PilotParams, Scenario, simulate  # noqa: PLC0415
    sims, outs = {}, {}
    head = " | ".join(f"r = {r:.2f}: median (IQR/median), / issue" for r in REMNANTS)
    lines = [f"| windowing (10 s unless named) | run-in [s] | {head} |",
             "|---|---|" + "---|" * len(REMNANTS)]
    for lab, ri, n_s, fn in CANDIDATES:
        cells = []
        for r in REMNANTS:
            if (r, ri) not in sims:
                sims[(r, ri)] = [simulate(Scenario("TI", run_in=ri, seed=s),
                                          PilotParams.default("TI", remnant_ratio=r))
                                 for s in range(n_seeds)]
            cfg = tvid.Config(detectors=[tvid.Detector("Ke", "MA", 0.06, n_s=n_s)])
            a = []
            for i, res in enumerate(sims[(r, ri)]):
                key = (r, ri, n_s, i)
                if key not in outs:
                    outs[key] = tvid.Pipeline(cfg).run(res.e, res.u)
                a.append(fn(res, outs[key]))
            med = float(np.median(a))
            q1, q3 = np.percentile(a, [25, 75])
            cells.append(f"{med:.3f} ({(q3 - q1) / med:.2f}), {med / ISSUE[r][0]:.2f}")
        lines.append(f"| {lab} | {ri:g} | " + " | ".join(cells) + " |")
    lines.append("| the issue's figures (same simulator) | ? | "
                 + " | ".join(f"{ISSUE[r][0]:.2f} ({ISSUE[r][1]:.2f})" for r in REMNANTS) + " |")
    return (f"Identified-Ke spread of the default pilot's TI runs (seeds 0..{n_seeds - 1} per "
            "remnant ratio r; median over runs, IQR/median, ratio to the issue's median):\n"
            + "\n".join(lines))


def drift_factor(spec, seed: int, n_participants: int, n_reference: int) -> str:
    """How the drift moves the pilot's gain in the TI runs: percentiles of Ke(t)/Ke over the
    measurement window's attentive samples, and the share of time at the cap."""
    from tvid.sim.cohort import Cohort  # noqa: PLC0415
    from tvid.sim.plant import simulate  # noqa: PLC0415
    fac, at_cap = [], []
    for rs in Cohort(seed, n_participants=n_participants, n_reference=n_reference,
                     spec=spec).references():
        p = rs.pilot()
        res = simulate(rs.scenario(), p)
        m = res.measurement()
        f = (res.ke[m] / p.ke_before)[~res.lapse[m]]
        fac.append(f)
        at_cap.append(float(np.mean(f >= p.drift_cap * (1.0 - 1e-12))))
    q = np.percentile(np.concatenate(fac), [5, 25, 50, 75, 95])
    return ("  drift: Ke(t)/Ke percentiles 5/25/50/75/95 " + " ".join(f"{v:.2f}" for v in q)
            + f"; at the cap {np.median(at_cap):.0%} of the time (median over runs, "
            f"largest {max(at_cap):.0%})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--participants", type=int, default=8)
    ap.add_argument("--reference", type=int, default=8, help="TI runs per participant")
    ap.add_argument("--spec", action="append",
                    help="cohort spec name or JSON file (repeatable; default both named specs)")
    ap.add_argument("--override", metavar="JSON", help="CohortSpec fields to replace in every spec")
    ap.add_argument("--mode", choices=SPREAD_MODES, default="trailing",
                    help="moving mean of the statistic (default: the reconciled trailing one)")
    ap.add_argument("--reconcile", action="store_true",
                    help="print the windowing candidates against the issue's figures instead")
    ap.add_argument("--seeds", type=int, default=60, help="--reconcile: seeds per remnant level")
    a = ap.parse_args()
    if a.reconcile:
        print(reconcile(a.seeds))
        return 0
    for spec in a.spec or ["stationary", "high-drift"]:
        if os.path.exists(spec):
            with open(spec, encoding="utf-8") as fh:
                spec = json.load(fh)
        spec = cohort_spec(spec)
        if a.override:
            spec = replace(spec, **json.loads(a.override))
        print(format_spread_report(spread_report(spec, a.seed, a.participants, a.reference,
                                                 mode=a.mode)))
        if spec.drift_sd[1] > 0:
            print(drift_factor(spec, a.seed, a.participants, a.reference))
    print(f"the high-drift cohort's target (an earlier issue's measurement on 60 human trials of "
          f"mixed vehicles; the human-like cohort's is issue 21's, studies/task_spread.py): Ke median "
          f"{HUMAN_SPREAD['ke_median']:.2f}, IQR/median {HUMAN_SPREAD['ke_iqr_over_median']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
