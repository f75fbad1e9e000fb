# SPDX-License-Identifier: MIT
"""What ``tvid tune`` writes: tune.md (chosen settings, default vs tuned on train and test, lags,
targets, the generalisation matrices) and tuned.json. The search is :mod:`tvid.experiment.tune`,
the held-out evaluation :mod:`tvid.experiment.generalise`."""
from __future__ import annotations

import math
import re
from typing import List, Sequence, Tuple

import numpy as np

from tvid.experiment.generalise import (best_header, best_rows, choice_header, pairing_header,
                                        choice_rows, generalisation_json, lomo_header, lomo_rows,
                                        matrix_header, matrix_rows, pairing_rows,
                                        reference_header, reference_rows)
from tvid.experiment.report import PAPER_TABLE1, eval_dict, targets_markdown
from tvid.experiment.runner import METHODS, PARAMS, ExperimentResult
from tvid.experiment.tune import GRID, TuneResult
from tvid.sim.cohort import CONDITIONS
from tvid.tables import fmt, md_table


def _cell(cf) -> str:
    return f"{cf.TP}/{cf.FP}/{cf.FN}"


def combined_rows(train: ExperimentResult, test: ExperimentResult, tuned: str) -> List[list]:

    dtr, dte = train.evaluations["default"].table(), test.evaluations["default"].table()
    ttr, tte = train.evaluations[tuned].table(), test.evaluations[tuned].table()
    ltr, lte = train.evaluations[tuned].lags(), test.evaluations[tuned].lags()
    rows = []
    for k in ttr:
        pt = PAPER_TABLE1.get(k)
        rows.append([k[0], k[1], k[2], "/".join(str(pt[i]) for i in (0, 1, 3)) if pt else "-",
                     _cell(dtr[k]) if k in dtr else "-", _cell(dte[k]) if k in dte else "-",
                     _cell(ttr[k]), _cell(tte[k]), fmt(ltr[k].median), fmt(lte[k].median),
                     fmt(lte[k].median_subj)])
    return rows


def lag_rows(test: ExperimentResult, tuned: str) -> List[list]:
    """Lag statistics on the test cohort: per condition the subjective lags (all runs), then
    per setting (default, tuned) and detector the TP lags and the Welch test of detection -
    subjective (earlier / later at p < 0.05, else equivalent)."""
    rows = []
    evs = [("default", test.evaluations["default"]), ("tuned", test.evaluations[tuned])]
    for c in CONDITIONS:
        subj = np.asarray(evs[0][1].subjective.get(c, []), dtype=float)
        if subj.size == 0:
            continue
        rows.append([c, "subjective (button press)", str(subj.size),
                     f"{subj.mean():.2f} ± {subj.std(ddof=1):.2f}", f"{np.median(subj):.2f}", "-"])
        for name, ev in evs:
            lags = ev.lags()
            for m in METHODS:
                for p in PARAMS:
                    ls = lags.get((c, m, p))
                    if ls is None:
                        continue
                    if math.isnan(ls.t):
                        w = "-"
                    else:
                        verdict = ("equivalent" if not ls.p < 0.05 else
                                   "earlier" if ls.t < 0 else "later")
                        w = f"t({ls.df:.1f}) = {ls.t:.2f}, p = {ls.p:.2g} ({verdict})"
                    rows.append([c, f"{m} {p}, {name}", str(ls.n), f"{fmt(ls.mean)} ± {fmt(ls.sd)}",
                                 fmt(ls.median), w])
    return rows


LAG_HEADER = ["lags: condition", "detector", "n", "lag mean ± sd [s]", "median [s]",
              "Welch (detection − subjective)"]


COMBINED_HEADER = ["condition", "method", "param", "paper TP/FP/FN", "default train",
                   "default test", "tuned train", "tuned test", "tuned med lag train",
                   "tuned med lag test", "test med subj"]


def tune_markdown(tres: TuneResult, train: ExperimentResult, test: ExperimentResult,
                  command: str, wall: float, agree: Tuple[int, int], gens: Sequence = ()) -> str:

    ev = test.evaluations[tres.setting.name]
    L = [f"# Detector tuning: train cohort seed {train.cohort.seed}, test cohort seed {test.cohort.seed}\n",
         f"Regenerate: `{command}`\n",
         "## Method\n",
         f"- Exhaustive search of a fixed grid ({tres.n_candidates} candidates over the "
         f"{len(tres.choices)} method × parameter families) on the {tres.n_runs} protocol runs of the training cohort; "
         f"objective J = min over the training cohort's pilot/remnant-model folds of Σ over "
         f"TV12F, TV12S of (TP − {tres.fp_weight:g} FP) (each fold scaled to the whole "
         f"training set; {len(tres.folds)} fold{'s' if len(tres.folds) != 1 else ''}: "
         f"{', '.join(tres.folds)}), t_d = {tres.on}; "
         f"lag constraint `{tres.lag_constraint}` (Kedot: the Kedot families; all; none): median "
         f"TP lag on TV12F ≤ the training cohort's median subjective TV12F lag − "
         f"{tres.lag_margin:g} s ("
         + ", ".join(f"{c} {v:.2f} s" for c, v in tres.subjective_median.items()) + " over the "
         "training cohort), in every fold; ties: larger mean fold score, smaller median lag, then "
         "grid order. One setting per family serves both conditions.",
         f"- The test cohort (seed {test.cohort.seed}: other participants, other noise) is never "
         f"used for selection. Search time {tres.seconds:.2f} s; whole command {wall:.1f} s.",
         f"- Fast path vs the C detector: the selected settings' train counts re-scored by libtvid "
         f"(TraceDetector): {agree[0]} compared, {agree[1]} differing.",
         f"- In-pipeline detections of the train and test cohorts re-run with TraceDetector: "
         f"{train.pipeline_check[0] + test.pipeline_check[0]} compared, "
         f"{train.pipeline_check[1] + test.pipeline_check[1]} mismatches.\n",
         "## Chosen hyperparameters\n"]
    rows = []
    for (m, p), ch in tres.choices.items():
        rows.append([m, p, tres.setting.describe(m, p), f"{ch.objective:g}",
                     "yes" if ch.feasible else "**no** (unconstrained optimum)",
                     f"{ch.n_feasible}/{ch.n_candidates}"])
    L.append(md_table(rows, ["Method", "Parameter", "chosen", "J (train)", "lag constraint met",
                             "feasible candidates"]) + "\n")
    L.append("## Default vs tuned, train vs test (TP/FP/FN of 72 runs per condition; TN = 0)\n")
    L.append(md_table(combined_rows(train, test, tres.setting.name), COMBINED_HEADER,
                      "lllrrrrrrrr") + "\n")
    L.append(f"## Lags on the test cohort (seed {test.cohort.seed}; TP lags, subjective: all runs; s after the CE change)\n")
    L.append(md_table(lag_rows(test, tres.setting.name), LAG_HEADER, "llrrrl") + "\n")
    L.append("## Targets on the test cohort\n")
    L.append(targets_markdown(ev) + "\n")
    for g in gens:
        L.append(f"## Generalisation matrix: tuned on {g.cohort} seed {g.train_seed}"
                 f"{g.tag or ' (ARX)'}\n")
        L.append(f"Folds of the objective: {', '.join(g.tres.folds)}.\n")
        L.append(md_table(choice_rows(g), choice_header(g)) + "\n")
        L.append(f"TP/FP/FN per condition (runs per condition in brackets); `train` is in-sample, "
                 f"every other column is held out; worst and mean: (TP − {g.fp_weight:g} FP) per "
                 f"72 runs over the held-out columns. "
                 + ("`LOMO m`: re-tuned without the participants of model m, scored on them.\n"
                    if g.lomo else "One pilot/remnant model: no leave-one-model-out folds.\n"))
        L.append(md_table(matrix_rows(g), matrix_header(g), "llll" + "r" * (len(g.sets) + 2)) + "\n")
        L.append("False alarms on the no-change reference runs, default/tuned (TICA: its centres "
                 "come from these runs):\n")
        L.append(md_table(reference_rows(g), reference_header(g),
                          "lr" + "r" * (len(reference_header(g)) - 2)) + "\n")
        if g.lomo:
            L.append("Leave-one-model-out settings (Kedot):\n")
            L.append(md_table(lomo_rows(g), lomo_header(g)) + "\n")
    if gens:
        L.append("## Estimator × detector on what it did not see\n")
        L.append(f"Per estimator, training cohort and detector, the tuned setting's (and the "
                 f"default's) worst and mean (TP − {gens[0].fp_weight:g} FP) per 72 runs over "
                 f"every held-out column and both conditions of its matrix, and the tuned "
                 f"setting's false alarms on the held-out no-change runs (TICA kinds: their "
                 f"centres come from those runs). Then, per training cohort and parameter, the "
                 f"pairing with the best worst case (ties: mean).\n")
        ph, bh = pairing_header(gens), best_header(gens)
        L.append(md_table(pairing_rows(gens), ph, "llll" + "r" * (len(ph) - 4)) + "\n")
        L.append(md_table(best_rows(gens), bh, "llll" + "r" * (len(bh) - 4)) + "\n")
    L.append("Full reports (Table 1 layout beside the paper, lag statistics, figures): `train/` and "
             "`test/` beside this file.\n")
    return "\n".join(L)


def tune_json(tres: TuneResult, train: ExperimentResult, test: ExperimentResult,
              gens: Sequence = ()) -> dict:

    grid = {m: {k: (dict(v) if isinstance(v, dict) else list(v)) for k, v in g.items()}
            for m, g in GRID.items()}
    return {
        "setting": tres.setting.to_json(),
        "tuning": {"train_seed": train.cohort.seed, "test_seed": test.cohort.seed,
                   "fp_weight": tres.fp_weight, "score_on": tres.on,
                   "lag_constraint": tres.lag_constraint, "lag_margin": tres.lag_margin,
                   "subjective_median_train": tres.subjective_median,
                   "detect_from": "window" if train.detect_from is None else train.detect_from,
                   "folds": tres.folds,
                   "n_candidates": tres.n_candidates, "seconds": tres.seconds, "grid": grid,
                   "choices": [{"method": m, "param": p, "objective": ch.objective,
                                "objective_mean": ch.objective_mean,
                                "fold_objectives": ch.fold_objectives,
                                "feasible": ch.feasible, "n_feasible": ch.n_feasible,
                                "train": {c: {"TP": v[0], "FP": v[1], "median_lag": v[2]}
                                          for c, v in ch.train.items()}}
                               for (m, p), ch in tres.choices.items()]},
        "train": {n: eval_dict(e) for n, e in train.evaluations.items()},
        "test": {n: eval_dict(e) for n, e in test.evaluations.items()},
        "generalisation": [generalisation_json(g) for g in gens],
    }



# --- EXPERIMENT.md from tune.md -----------------------------------------------------------------

# Tables of EXPERIMENT.md that hold a selection of the printed rows (matched on their first two
# cells, kept in printed order); every other results table is printed whole.
SELECTED_TABLES = ("lags: condition",)
_PIPELINE_CHECK = r"(\d+) compared, (\d+) mismatches"


def _table_blocks(lines: List[str]):
    """(start, end, first header cell) of every Markdown table in ``lines`` (end exclusive)."""
    out, i = [], 0
    while i < len(lines):
        if (lines[i].startswith("|") and i + 1 < len(lines)
                and re.match(r"^\|[\s:|-]+\|$", lines[i + 1])):
            j = i + 2
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            first = re.sub(r"\*\*(.*?)\*\*", r"\1", lines[i].strip("|").split("|")[0].strip())
            out.append((i, j, first))
            i = j
        else:
            i += 1
    return out


def _key(line: str) -> Tuple[str, str]:
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    return cells[0], cells[1]


def sync_document(doc: str, printed: str) -> Tuple[str, List[str]]:
    """``doc`` with each of its tables that ``printed`` (tune.md) also holds, by first header
    cell, replaced by the printed one (tables in :data:`SELECTED_TABLES`: the printed rows whose
    first two cells the document's rows name), and the in-pipeline check count replaced.
    Tables ``printed`` lacks (hand-written ones) stay. Returns (text, names of the replaced)."""
    plines = printed.splitlines()
    ptabs = {name: plines[a:b] for a, b, name in _table_blocks(plines)}
    lines = doc.splitlines()
    out, done, pos = [], [], 0
    for a, b, name in _table_blocks(lines):
        out += lines[pos:a]
        pos = b
        if name not in ptabs:
            out += lines[a:b]
            continue
        new = ptabs[name]
        if name in SELECTED_TABLES:
            want = {_key(r) for r in lines[a + 2:b]}
            new = new[:2] + [r for r in new[2:] if _key(r) in want]
        out += new
        done.append(name)
    out += lines[pos:]
    text = "\n".join(out) + ("\n" if doc.endswith("\n") else "")
    m = re.search(r"re-run with TraceDetector: " + _PIPELINE_CHECK, printed)
    if m:
        text = re.sub(_PIPELINE_CHECK, f"{m.group(1)} compared, {m.group(2)} mismatches", text)
    return text, done
