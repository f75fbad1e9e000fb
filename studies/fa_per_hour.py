#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""False alarms per hour of no-change tracking for the tuned detectors of ``tvid tune``.

    .venv/bin/python studies/fa_per_hour.py [--settings out/tune/tuned.json] [--seed 21]
        [--runs-per-participant 15] [--cohorts high-drift mixed] [--jobs 2]

For each cohort spec: 8 participants (cohort seed ``--seed``, disjoint from tune's seeds 1, 3,
4), each with ``--runs-per-participant`` time-invariant (TI: no CE change) runs of the paper's
length (run-in 5/10/15 s + 81.92 s), identified by the paper's RLS-ARX. The first three TI runs
of a participant give its TICA centres (as the reference runs do in the experiment); the others
are the no-change tracking on which alarms are counted, from ``--detect-from`` (5 s, as tuned)
to the end of each run. After a confirmed alarm the detector restarts on the next sample (a
fresh detector: its moving-average window fills again), as a support system that resets after
acting would, so a run can hold several alarms. FA/h = alarms / watched hours.

The detectors: of the ARX settings ``tvid tune`` chose when tuned on the stationary cohort (the
``setting`` of tuned.json) and on the mixed cohort (its generalisation entry), per training
cohort and parameter (Ke, Kedot, TL) the detector with the best worst-case held-out score of
its generalisation matrix (the held-out sets of drift correlation 1, both conditions, (TP - 2
FP) per 72 runs; ties: the larger mean), as ``tvid tune``'s "best pairing" table picks among
ARX pairings; ``--all``: every detector of both settings. ``--gate-twins``: each counted
detector that tvid tune may gate (the windowed kinds on Kedot and TL) also with its gate on the
uncertainty toggled (off, or sigma <= 0.2 |p|), everything else the same, in the row below it. Deterministic from the seed.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np

from tvid.experiment.runner import (DEFAULT_DETECT_FROM, FIXED_CENTRE, Setting, _pool_context,
                                    detector_mask, identification_config, identify_runs, tica_centres)
from tvid.experiment.tune import GATES, GRID
from tvid.lib.trace import TraceDetector
from tvid.sim.cohort import Cohort
from tvid.tables import text_table

N_CENTRE_RUNS = 3      # TI runs per participant that give the TICA centres (not counted)


def alarms(rec, det, detect_from: float) -> int:
    """Confirmed alarms on one run, the detector restarted after each."""
    p = getattr(rec, det.param)
    w = detector_mask(rec, det, detect_from)
    n, k0 = 0, 0
    while k0 < p.size:
        d = TraceDetector(det, rec.T).first(p[k0:], w[k0:])   # the confirmation is all it needs
        if not d.confirmed:
            break
        n += 1
        k0 += int(d.confirmation) + 1
    return n


def settings_of(obj: dict, best_only: bool = True):
    """(label, Setting, keys) of the ARX settings tuned on each training cohort; ``keys``: the
    detectors to count (the best per parameter, or all)."""
    out = []
    for g in obj["generalisation"]:
        if g["estimator"] != "arx":
            continue
        s = Setting.from_json(g["sets"][0]["tuned_setting"])
        keys = s.keys()
        if best_only:
            score = {}
            for k in keys:
                sc = [(cf["TP"] - g["fp_weight"] * cf["FP"]) * 72.0 / t["runs"][c]
                      for t in g["sets"] if t["kind"] not in ("train", "corr")
                      for c in t["runs"] if t["runs"][c]
                      for cf in (t["tuned"][f"{c}/{k[0]}/{k[1]}"],)]
                score[k] = (min(sc), float(np.mean(sc)))
            keys = [max((k for k in keys if k[1] == p), key=lambda k: score[k])
                    for p in dict.fromkeys(q for _, q in keys)]
        out.append((f"{g['cohort']}-tuned", s, keys))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--settings", default="out/tune/tuned.json", metavar="FILE",
                    help="tuned.json of a tvid tune run (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=21,
                    help="cohort seed, disjoint from tune's 1, 3, 4 (default: %(default)s)")
    ap.add_argument("--runs-per-participant", type=int, default=15, metavar="N",
                    help=f"TI runs per participant, {N_CENTRE_RUNS} of them for the TICA centres (default: %(default)s)")
    ap.add_argument("--cohorts", nargs="+", default=["high-drift", "mixed"], metavar="SPEC",
                    help="cohort specs to count on (default: %(default)s)")
    ap.add_argument("--detect-from", type=float, default=DEFAULT_DETECT_FROM, metavar="S",
                    help="watch from this time of each run [s] (default: %(default)s)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default: %(default)s)")
    ap.add_argument("--all", action="store_true", help="every detector of the tuned settings")
    ap.add_argument("--gate-twins", action="store_true",
                    help="also count each detector tvid tune may gate with its gate toggled (off / 0.2)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with open(args.settings, encoding="utf-8") as fh:
        sets = settings_of(json.load(fh), not args.all)
    config = identification_config(args.detect_from)
    rows = []
    pool = _pool_context().Pool(args.jobs) if args.jobs > 1 else None
    try:
        for spec in args.cohorts:
            co = Cohort(args.seed, n_reference=args.runs_per_participant, spec=spec)
            refs = co.references()
            recs = [r[0] for r in identify_runs([(s, [config]) for s in refs], args.jobs, False,
                                                pool=pool)]
            cen = [r for r in recs if r.spec.rep < N_CENTRE_RUNS]
            ti = [r for r in recs if r.spec.rep >= N_CENTRE_RUNS]
            centres = tica_centres(cen, args.detect_from)
            hours = sum((r.n * r.T - args.detect_from) for r in ti) / 3600.0
            for label, s, keys in sets:
                for (m, p) in keys:
                    variants = [s]
                    if args.gate_twins and p in GRID[m].get("gate", {}):
                        d = s.detectors[(m, p)]
                        variants.append(Setting(s.name, {(m, p): replace(d, gate=0.0 if d.gate else GATES[1])}))
                    for v in variants:
                        n = 0
                        runs_hit = 0
                        for r in ti:
                            c = centres[r.spec.participant.pid][p] if m in FIXED_CENTRE else 0.0
                            a = alarms(r, v.detector(m, p, c), args.detect_from)
                            n += a
                            runs_hit += int(a > 0)
                        rows.append([spec, label, m, p, v.describe(m, p), f"{len(ti)}", f"{hours:.2f}",
                                     str(n), f"{n / hours:.1f}", f"{runs_hit}/{len(ti)}"])
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    hdr = ["FA/h: cohort", "setting", "method", "param", "chosen", "TI runs", "hours", "alarms",
           "FA/h", "runs with an alarm"]
    print(text_table(rows, hdr, right_from=5))
    print(f"fa_per_hour: seed {args.seed}, {args.runs_per_participant} TI runs per participant "
          f"({N_CENTRE_RUNS} for the TICA centres), {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
