#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Print the identified Ke/Kedot spread of a cohort on the published data set's task
(tvid.experiment.task_spread) beside the human figures of issue 21: the calibration of the
human-like cohort in docs/PARTICIPANTS.md.

    .venv/bin/python studies/task_spread.py [--spec human-like] [--seeds 1 2 3 4 5]
                                            [--override '{"drift_sd": [0.0, 1.0]}']
    .venv/bin/python studies/task_spread.py --candidates
    .venv/bin/python studies/task_spread.py --paper-task

Default: the spec as specified and without drift and lapses (beside the human stationary-pilot
bootstrap), pooled over the seeds' cohorts (8 participants x 9 trials each), then each seed's
72 trials alone, how often the drifting gain sits at its cap, and the margins of the first
seed's loops on the task. ``--override`` replaces
CohortSpec fields (JSON). ``--candidates``: the calibration trials, one line per override of
the spec, pooled. ``--paper-task``: the tracking error of the cohorts' runs after the paper's
CE change (what the drift does to the loop there).
"""
import argparse
import json
import math
from dataclasses import replace

import numpy as np

from tvid.experiment.task_spread import (CALIBRATION_SEEDS, HUMAN_BOOTSTRAP, HUMAN_TASK_SPREAD,
                                         IDENTIFY_ARGS, format_task_spread, task_spread)
from tvid.cli.identify import config_for
from tvid.sim.cohort import Cohort, cohort_spec
from tvid.sim.dataset_task import FS, VEHICLE_KC, VEHICLE_WC, cohort_trials, task_gains

# The calibration trials of docs/PARTICIPANTS.md: overrides of the chosen spec.
CANDIDATES = [
    {},
    {"drift_sd": [0.0, 0.0], "lapse_rate": [0.0, 0.0]},
    {"remnant_ratio": [0.20, 0.45], "drift_sd": [0.0, 0.0], "lapse_rate": [0.0, 0.0]},
    {"remnant_ratio": [0.60, 0.90], "drift_sd": [0.0, 0.0], "lapse_rate": [0.0, 0.0]},
    {"drift_sd": [0.0, 0.9]},
    {"drift_sd": [0.0, 1.3]},
    {"drift_corr": 1.0},
    {"drift_corr": 0.0},
    {"drift_corr": 0.0, "drift_cap": 1.2},
    {"drift_cap": 1.5},
    {"lapse_rate": [0.5, 6.0]},
    {"remnant_at": ["stick"], "remnant_filter": ["lp3"]},
    {"drift_sd": [0.35, 1.35], "drift_corr": 1.0, "drift_cap": 1.5,
     "remnant_ratio": [0.20, 0.45]},
]


def _cells(rep) -> str:
    return " | ".join(f"{rep[k]['median']:.3f} | {rep[k]['q1']:.3f}-{rep[k]['q3']:.3f}"
                      for k in ("Ke", "Kedot"))


def candidates(spec, seeds, cfg) -> str:
    """The table of CANDIDATES (markdown), a row per override, and the human figures."""
    h = HUMAN_TASK_SPREAD
    lines = ["| override of the spec | Ke median | Ke IQR | Kedot median | Kedot IQR | "
             "largest e/d RMS |", "|---|---|---|---|---|---|"]
    for ov in CANDIDATES:
        rep = task_spread(replace(spec, **ov), cfg, seeds)
        lines.append(f"| `{json.dumps(ov)}` | {_cells(rep)} | {rep['e_over_d_rms_max']:.2f} |")
    lines.append("| human (issue 21, 70 trials) | " + " | ".join(
        f"{h[k]['median']:.3f} | {h[k]['q1']:.3f}-{h[k]['q3']:.3f}" for k in ("Ke", "Kedot"))
        + " | -- |")
    return "\n".join(lines)


def at_cap(spec, seeds) -> str:
    """How the drift moves the pilot's gain: percentiles of Ke(t)/Ke over the attentive samples
    of the trials with drift, and the median share of time at the cap."""
    fac, share = [], []
    for seed in seeds:
        for tr in cohort_trials(Cohort(seed, spec=spec), 9):
            p, res = tr.result.pilot, tr.result
            if p.drift_sd == 0.0:
                continue
            f = (res.ke / p.ke_before)[~res.lapse]
            fac.append(f)
            share.append(float(np.mean(f >= p.drift_cap * (1.0 - 1e-12))))
    if not fac:
        return "  drift: none"
    q = np.percentile(np.concatenate(fac), [5, 25, 50, 75, 95])
    return ("  drift: Ke(t)/Ke percentiles 5/25/50/75/95 " + " ".join(f"{v:.2f}" for v in q)
            + f"; at the cap {np.median(share):.0%} of the time (median over {len(share)} "
            f"drifting trials, largest {max(share):.0%})")


def margins(seed: int) -> str:
    """Crossover, lead, phase and gain margin of the participants' loops on the task (delay
    plus half a sample for the ZOH; numpy frequency response on a fine grid: a report)."""
    w = np.linspace(0.3, 20.0, 200001)
    s = 1j * w
    rows = []
    for p in Cohort(seed).participants:
        ke, kedot = task_gains(p)
        o, z = p.omega_nm, p.zeta_nm
        lo = (ke * (1 + kedot / ke * s) * o * o / (s * s + 2 * z * o * s + o * o)
              / (s * (s + VEHICLE_WC)) * VEHICLE_KC * np.exp(-s * (p.tau + 0.5 / FS)))
        ph = np.unwrap(np.angle(lo))
        i, j = np.argmin(np.abs(np.abs(lo) - 1.0)), np.argmin(np.abs(ph + np.pi))
        rows.append((w[i], kedot / ke, np.degrees(ph[i]) + 180.0, 1.0 / np.abs(lo[j])))
    r = np.asarray(rows)
    return (f"  loops of seed {seed}'s participants on the task: crossover {r[:, 0].min():.2f}-"
            f"{r[:, 0].max():.2f} rad/s, TL {r[:, 1].min():.2f}-{r[:, 1].max():.2f} s, phase "
            f"margin {r[:, 2].min():.0f}-{r[:, 2].max():.0f} deg, gain margin x{r[:, 3].min():.2f}"
            f"-{r[:, 3].max():.2f}")


def paper_task_errors(specs, seeds=(1, 3)) -> str:
    """The tracking error of the cohorts' protocol runs on the paper's task from 10 s after the
    CE change on (the vehicle then near a double integrator): e RMS percentiles over runs."""
    from tvid.sim.plant import simulate   # noqa: PLC0415
    lines = [f"paper's task, protocol runs of seeds {list(seeds)}, e RMS [deg] from 10 s after "
             "the CE change (ft RMS 1.5 deg): median / 95th percentile / largest, runs > 1.5"]
    for name in specs:
        w = []
        for seed in seeds:
            for rs in Cohort(seed, spec=name).runs():
                res = simulate(rs.scenario(), rs.pilot())
                k = int(round((res.t_change + 10.0) * rs.scenario().fs))
                w.append(float(np.sqrt(np.mean(res.e[k:] ** 2))))
        a = np.asarray(w)
        lines.append(f"  {name:11s} {np.median(a):.2f} / {np.percentile(a, 95):.2f} / "
                     f"{a.max():.2f}, {int((a > 1.5).sum())}/{len(a)}")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="human-like", help="cohort spec name (default: %(default)s)")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(CALIBRATION_SEEDS),
                    help="cohort seeds pooled (default: %(default)s)")
    ap.add_argument("--override", metavar="JSON", help="CohortSpec fields to replace")
    ap.add_argument("--candidates", action="store_true",
                    help="print the calibration trials (overrides of the spec) instead")
    ap.add_argument("--paper-task", action="store_true",
                    help="print the tracking error of the stationary, human-like and high-drift "
                         "cohorts' protocol runs after the paper's CE change instead")
    a = ap.parse_args()
    spec = cohort_spec(a.spec)
    if a.override:
        spec = replace(spec, **json.loads(a.override))
    if a.paper_task:
        print(paper_task_errors(("stationary", "human-like", "high-drift")))
        return 0
    cfg = config_for(IDENTIFY_ARGS)
    if a.candidates:
        print(f"spec {spec.name!r}, seeds {a.seeds} pooled (8 participants x 9 trials each):")
        print(candidates(spec, a.seeds, cfg))
        return 0
    full = task_spread(spec, cfg, a.seeds)
    still = task_spread(spec, cfg, a.seeds, stationary=True)
    print(format_task_spread(full, HUMAN_TASK_SPREAD))
    print(format_task_spread(still, HUMAN_BOOTSTRAP))
    for k in ("Ke", "Kedot"):
        share = 1.0 - (still[k]["median"] / full[k]["median"]) ** 2
        human = 1.0 - (HUMAN_BOOTSTRAP[k] / HUMAN_TASK_SPREAD[k]["median"]) ** 2
        print(f"  {k}: share of the median's variance left for drift and lapses "
              f"{share:.2f} (human, from the medians: {human:.2f})")
    print("each seed alone (72 trials):")
    for s in a.seeds:
        rep = task_spread(spec, cfg, (s,))
        print(f"  seed {s}: " + "   ".join(
            f"{k} {rep[k]['median']:.3f} ({rep[k]['q1']:.3f}-{rep[k]['q3']:.3f})"
            for k in ("Ke", "Kedot")))
    print(at_cap(spec, a.seeds))
    print(margins(a.seeds[0]))
    return 0 if all(math.isfinite(full[k]["median"]) for k in ("Ke", "Kedot")) else 1


if __name__ == "__main__":
    raise SystemExit(main())
