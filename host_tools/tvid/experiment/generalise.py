# SPDX-License-Identifier: MIT
"""Generalisation matrix: a tuned setting judged on runs it was not tuned on.

``generalisation(train, tests, tres)`` scores the paper's default setting and the tuned one
(``tvid.experiment.tune.tune_setting`` on ``train``) on

* the training cohort itself (in-sample, for reference: not counted in worst case or mean),
* test cohorts of the same spec drawn from other seeds (other participants, other noise),
* cohorts of other specs (``cross``: e.g. the stationary cohort for a setting tuned on the mixed
  one, and the other way round),
* leave-one-model-out folds, when the training cohort mixes pilot/remnant models
  (``Participant.model``): per model, the setting is re-tuned on the participants of all other
  models (same procedure, same grid) and scored on the left-out model's participants.

Per test set: TP/FP/FN per condition and detector (libtvid's TraceDetector on the stored
traces, :func:`tvid.experiment.runner.evaluate`), and the false alarms on its no-change
reference runs for the detectors that need no reference (MA, CUSUM; the TICA centres are
computed from those very runs). The worst case and the mean over the held-out test sets are of
the score (TP - w FP) per 72 runs of the condition, the training objective's unit.
:func:`pairing_rows` condenses the matrices of every estimator and training cohort to one row
per detector: the worst and mean held-out score over both conditions and the held-out false
alarms on no-change runs; :func:`best_rows` names the best pairing per parameter.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid.experiment.runner import (ALL_METHODS, DETECT_PARAMS, DETECTOR_KEYS, FIXED_CENTRE,
                                    ExperimentResult, RunRecord, Setting, default_setting,
                                    detect_outcome, evaluate)
from tvid.experiment.scoring import Confusion
from tvid.experiment.tune import TuneResult, tune_setting
from tvid.sim.cohort import CONDITIONS

__all__ = ["TestSet", "Generalisation", "generalisation", "matrix_rows", "matrix_header",
           "choice_rows", "choice_header",
           "reference_rows", "reference_header", "REF_DETECTORS", "generalisation_json",
           "lomo_rows", "lomo_header", "pairing_rows", "PAIRING_HEADER", "best_rows", "BEST_HEADER",
           "pairing_header", "best_header"]

# The detectors scored on no-change runs: all but the fixed-centre kinds (whose centres are
# computed from those very runs).
REF_DETECTORS = tuple((m, p) for m, p in DETECTOR_KEYS if m not in FIXED_CENTRE)
PER = 72                          # scores are per 72 runs of a condition (the paper's count)


@dataclass
class TestSet:
    label: str                    # "train s1", "s3", "stationary s3", "LOMO e/lp1/drift+lapse"
    kind: str                     # "train" (in-sample), "seed", "cohort", "model", "corr"
    #                               ("corr": a cohort whose Ke and Kedot drift with drift_corr < 1)
    n: Dict[str, int]             # protocol runs per condition
    n_refs: int
    tables: Dict[str, Dict[Tuple[str, str, str], Confusion]]   # "default"/"tuned" -> table
    ref_fa: Dict[str, Dict[Tuple[str, str], int]]              # "default"/"tuned" -> FAs
    tuned: Setting

    @property
    def held_out(self) -> bool:
        return self.kind != "train"


@dataclass
class Generalisation:
    cohort: str
    train_seed: int
    fp_weight: float
    sets: List[TestSet]
    tres: Optional[TuneResult] = None
    lomo: Dict[str, TuneResult] = field(default_factory=dict)
    estimator: str = "arx"

    @property
    def tag(self) -> str:
        """Label suffix of a table: none for the paper's estimator, " (IV)" otherwise."""
        return "" if self.estimator == "arx" else f" ({self.estimator.upper()})"


def _ref_fa(refs: Sequence[RunRecord], setting: Setting, detect_from, precision) -> Dict[Tuple[str, str], int]:
    return {(m, p): sum(int(detect_outcome(r, setting.detector(m, p), detect_from, precision).confirmed)
                        for r in refs)
            for (m, p) in REF_DETECTORS if (m, p) in setting.detectors}


def _test_set(label: str, kind: str, exp: ExperimentResult, records: Sequence[RunRecord],
              refs: Sequence[RunRecord], tuned: Setting, default: Setting,
              memo: Optional[dict] = None) -> TestSet:
    tables, fa = {}, {}
    memo = {} if memo is None else memo
    for k, s in (("default", default), ("tuned", tuned)):
        full = len(records) == len(exp.records)
        ev = exp.evaluations.get(s.name) if full else None
        # a setting on a whole cohort recurs in every matrix that holds the cohort out (the
        # default always): scored once per command
        mk = (id(exp), repr(sorted(s.detectors.items()))) if full else None
        hit = memo.get(mk) if full else None
        if hit is None:
            if ev is None or ev.setting.detectors != s.detectors:
                ev = evaluate(records, exp.centres, s, exp.detect_from, exp.on, exp.precision)
            hit = (ev.table(), _ref_fa(refs, s, exp.detect_from, exp.precision))
            if full:
                memo[mk] = hit
        tables[k], fa[k] = hit
    n = {c: sum(r.condition == c for r in records) for c in CONDITIONS}
    return TestSet(label, kind, n, len(refs), tables, fa, tuned)


def generalisation(train: ExperimentResult, tests: Sequence[ExperimentResult], tres: TuneResult,
                   cross: Sequence[ExperimentResult] = (), cache: Optional[dict] = None,
                   memo: Optional[dict] = None, corr: Sequence[ExperimentResult] = (),
                   **tune_kw) -> Generalisation:
    """The matrix of :mod:`tvid.experiment.generalise` for the setting ``tres`` tuned on
    ``train``; ``tune_kw`` (fp_weight, on, lag_constraint, lag_margin) re-tune the
    leave-one-model-out folds with the same procedure. ``memo``: a dict shared between the
    matrices of one command (the default setting's scores on each whole cohort). ``corr``:
    held-out cohorts whose gains drift with a correlation below the training cohorts' 1
    (kind "corr"; :func:`pairing_rows` reports their worst case apart)."""
    default = default_setting()
    tuned = tres.setting
    memo = {} if memo is None else memo
    sets = [_test_set(f"train s{train.cohort.seed}", "train", train, train.records, train.refs,
                      tuned, default, memo)]
    for t in tests:
        sets.append(_test_set(f"s{t.cohort.seed}", "seed", t, t.records, t.refs, tuned, default, memo))
    for t in cross:
        sets.append(_test_set(f"{t.cohort.spec.name} s{t.cohort.seed}", "cohort", t, t.records,
                              t.refs, tuned, default, memo))
    for t in corr:
        sets.append(_test_set(f"{t.cohort.spec.name} s{t.cohort.seed}", "corr", t, t.records,
                              t.refs, tuned, default, memo))
    models = list(dict.fromkeys(r.spec.participant.model for r in train.records))
    lomo: Dict[str, TuneResult] = {}
    if len(models) > 1:
        cache = {} if cache is None else cache
        for mdl in models:
            tr = tune_setting(train, leave_out=mdl, cache=cache, name=f"tuned-without-{mdl}",
                              **tune_kw)
            lomo[mdl] = tr
            recs = [r for r in train.records if r.spec.participant.model == mdl]
            refs = [r for r in train.refs if r.spec.participant.model == mdl]
            sets.append(_test_set(f"LOMO {mdl}", "model", train, recs, refs, tr.setting, default, memo))
    return Generalisation(train.cohort.spec.name, train.cohort.seed, tres.fp_weight, sets, tres, lomo,
                          train.estimator)


def _score(cf: Confusion, n: int, w: float) -> float:
    return (cf.TP - w * cf.FP) * PER / n if n else float("nan")


def matrix_header(g: Generalisation) -> List[str]:
    return ([f"tuned on {g.cohort} s{g.train_seed}{g.tag}", "condition", "method", "param"]
            + [f"{s.label} ({s.n[CONDITIONS[0]]})" for s in g.sets]
            + [f"worst (TP−{g.fp_weight:g}FP)/{PER}", "mean"])


def matrix_rows(g: Generalisation) -> List[list]:
    """One row per setting (default, tuned) x condition x detector: TP/FP/FN per test set,
    then the worst held-out score (and where) and the mean held-out score."""
    rows = []
    keys = list(g.sets[0].tables["tuned"].keys())
    for kind in ("default", "tuned"):
        for k in keys:
            row = [kind, k[0], k[1], k[2]]
            sc = []
            for s in g.sets:
                cf = s.tables[kind][k]
                row.append(f"{cf.TP}/{cf.FP}/{cf.FN}")
                if s.held_out and s.kind != "corr":      # the corr < 1 sets: pairing_rows
                    sc.append((_score(cf, s.n[k[0]], g.fp_weight), s.label))
            if sc:
                worst = min(sc, key=lambda x: x[0])
                row += [f"{worst[0]:.1f} ({worst[1]})", f"{np.mean([x[0] for x in sc]):.1f}"]
            else:
                row += ["-", "-"]
            rows.append(row)
    return rows


def choice_rows(g: Generalisation) -> List[list]:
    """The setting tuned on the whole training cohort: per family the choice, the worst and mean
    fold score, and whether the lag constraint held."""
    t = g.tres
    return [[m, p, t.setting.describe(m, p), f"{ch.objective:g}", f"{ch.objective_mean:g}",
             "yes" if ch.feasible else "**no**"] for (m, p), ch in t.choices.items()]


def choice_header(g: Generalisation) -> List[str]:
    return [f"method (tuned on {g.cohort} s{g.train_seed}{g.tag})", "param", "chosen",
            "J = worst fold", "mean fold", "lag constraint met"]


def reference_header(g: Generalisation) -> List[str]:
    return ([f"reference runs (tuned on {g.cohort} s{g.train_seed}{g.tag})", "runs"]
            + [f"{m}-{p} default/tuned" for m, p in REF_DETECTORS])


def reference_rows(g: Generalisation) -> List[list]:
    """False alarms on each test set's no-change reference runs (MA and CUSUM)."""
    return [[s.label, str(s.n_refs)] + [f"{s.ref_fa['default'].get(k, 0)}/{s.ref_fa['tuned'].get(k, 0)}"
                                        for k in REF_DETECTORS]
            for s in g.sets]


def generalisation_json(g: Generalisation) -> dict:
    def tab(t):
        return {f"{c}/{m}/{p}": {"TP": cf.TP, "FP": cf.FP, "FN": cf.FN} for (c, m, p), cf in t.items()}
    return {"cohort": g.cohort, "train_seed": g.train_seed, "fp_weight": g.fp_weight,
            "estimator": g.estimator,
            "sets": [{"label": s.label, "kind": s.kind, "runs": s.n, "reference_runs": s.n_refs,
                      "default": tab(s.tables["default"]), "tuned": tab(s.tables["tuned"]),
                      "reference_false_alarms": {k: {f"{m}-{p}": v for (m, p), v in fa.items()}
                                                 for k, fa in s.ref_fa.items()},
                      "tuned_setting": s.tuned.to_json()} for s in g.sets]}


def lomo_header(g: Generalisation) -> List[str]:
    return [f"LOMO fold ({g.cohort}{g.tag})"] + [f"{m} Kedot" for m in ALL_METHODS]


def lomo_rows(g: Generalisation) -> List[list]:
    """The Kedot settings chosen with each model left out of training."""
    return [[f"without {mdl}"] + [tr.setting.describe(m, "Kedot") for m in ALL_METHODS]
            for mdl, tr in g.lomo.items()]


def _held_out(g: Generalisation, kind: str, m: str, p: str, corr: Optional[bool] = False
              ) -> Tuple[float, str, float, str]:
    """One detector's (TP - w FP) per 72 runs over the held-out sets and conditions: the worst,
    where, the mean; and its false alarms / runs on the held-out no-change runs ("-" for the
    fixed-centre kinds). ``corr``: False the sets of drift correlation 1 (every kind but
    "corr"), True the "corr" sets only, None all of them."""
    sc, fa, nref = [], 0, 0
    for s in g.sets:
        if not s.held_out or (corr is not None and (s.kind == "corr") != corr):
            continue
        for c in CONDITIONS:
            cf = s.tables[kind].get((c, m, p))
            if cf is not None and s.n[c]:
                sc.append((_score(cf, s.n[c], g.fp_weight), f"{s.label} {c}"))
        fa += s.ref_fa[kind].get((m, p), 0)
        nref += s.n_refs
    if not sc:
        return (float("nan"), "-", float("nan"), "-")
    worst = min(sc, key=lambda x: x[0])
    return (worst[0], worst[1], float(np.mean([x[0] for x in sc])),
            f"{fa}/{nref}" if (m, p) in REF_DETECTORS else "-")


PAIRING_HEADER = ["pairing: estimator", "tuned on", "method", "param", "tuned: worst held-out",
                  "tuned: mean", "default: worst", "default: mean", "tuned: FA on held-out no-change runs"]


def _corr_labels(gens: Sequence[Generalisation]) -> List[str]:
    return list(dict.fromkeys(s.label for g in gens for s in g.sets if s.kind == "corr"))


def _corr_worst(g: Generalisation, kind: str, m: str, p: str, label: str) -> str:
    """Worst (TP - w FP) per 72 runs over the conditions of one "corr" set, "-" if absent."""
    sc = [_score(s.tables[kind][(c, m, p)], s.n[c], g.fp_weight) for s in g.sets
          if s.kind == "corr" and s.label == label for c in CONDITIONS
          if (c, m, p) in s.tables[kind] and s.n[c]]
    return f"{min(sc):.1f}" if sc else "-"


def pairing_header(gens: Sequence[Generalisation]) -> List[str]:
    """:data:`PAIRING_HEADER` and, per drift-correlation cohort, the tuned setting's worst case
    there; then its false alarms on their no-change runs."""
    return PAIRING_HEADER + [f"tuned: worst on {lb}" for lb in _corr_labels(gens)] + (
        ["tuned: FA on their no-change runs"] if _corr_labels(gens) else [])


def pairing_rows(gens: Sequence[Generalisation]) -> List[list]:
    """Per estimator, training cohort and detector: :func:`_held_out` of the tuned setting and
    of the default over the held-out sets but the drift-correlation cohorts, the tuned
    setting's held-out false alarms; then the tuned setting's worst case on each
    drift-correlation cohort ("corr" sets: the high-drift cohort at the test seed with its Ke
    and Kedot drifts correlated 1, 0.5, 0) and its false alarms on their no-change runs."""
    rows = []
    labels = _corr_labels(gens)
    for g in gens:
        for (m, p) in g.tres.setting.keys():
            tw, tat, tm, fa = _held_out(g, "tuned", m, p)
            dw, dat, dm, _ = _held_out(g, "default", m, p)
            row = [g.estimator.upper(), f"{g.cohort} s{g.train_seed}", m, p,
                   f"{tw:.1f} ({tat})", f"{tm:.1f}", f"{dw:.1f} ({dat})", f"{dm:.1f}", fa]
            if labels:
                row += [_corr_worst(g, "tuned", m, p, lb) for lb in labels]
                row.append(_held_out(g, "tuned", m, p, corr=True)[3])
            rows.append(row)
    return rows


BEST_HEADER = ["best pairing: tuned on", "param", "estimator", "method", "worst held-out", "mean",
               "FA on held-out no-change runs"]


def best_header(gens: Sequence[Generalisation]) -> List[str]:
    """:data:`BEST_HEADER` and, per drift-correlation cohort, the chosen pairing's worst case
    there and the best worst case any pairing of the parameter reaches there."""
    out = list(BEST_HEADER)
    for lb in _corr_labels(gens):
        out += [f"its worst on {lb}", f"best on {lb}"]
    return out


def best_rows(gens: Sequence[Generalisation]) -> List[list]:
    """Per training cohort and parameter, the tuned estimator x detector pairing with the
    largest worst-case held-out score over the held-out sets but the drift-correlation cohorts
    (ties: larger mean), every estimator competing; then per drift-correlation cohort that
    pairing's worst case there, and the best any pairing of the parameter reaches there (name)."""
    rows = []
    labels = _corr_labels(gens)
    for co, seed in dict.fromkeys((g.cohort, g.train_seed) for g in gens):
        for p in DETECT_PARAMS:
            cands = [(_held_out(g, "tuned", m, p), g, m) for g in gens
                     if (g.cohort, g.train_seed) == (co, seed) for (m, q) in g.tres.setting.keys() if q == p]
            if not cands:
                continue
            (w, _, mean, fa), gb, m = max(cands, key=lambda x: (x[0][0], x[0][2]))
            row = [f"{co} s{seed}", p, gb.estimator.upper(), m, f"{w:.1f}", f"{mean:.1f}", fa]
            for lb in labels:
                row.append(_corr_worst(gb, "tuned", m, p, lb))
                sc = [(float(v), f"{x[1].estimator.upper()} {x[2]}") for x in cands
                      for v in (_corr_worst(x[1], "tuned", x[2], p, lb),) if v != "-"]
                b = max(sc, key=lambda t: t[0]) if sc else None       # ties: the first in order
                row.append(f"{b[0]:.1f} ({b[1]})" if b else "-")
            rows.append(row)
    return rows
