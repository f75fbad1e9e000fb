# SPDX-License-Identifier: MIT
"""libtvid's innovation detector (tvid_innov.h) learned on one cohort and judged on another.

Learned on the training cohort: the direction, the mean change of the identified theta (the
paper's RLS-ARX) from the 15 s before the CE change to 5-15 s after it over its TV12F and TV12S
runs, as a unit vector; the threshold, a quantile of the detector's largest statistic after
``detect_from`` seconds of the measurement window on its no-change (TI) runs. Judged on the
test cohort with the paper's scoring (:func:`tvid.experiment.scoring.score_run`: TP for a
confirmation in (M, 60 s)), the median lag beside the median button lag, and false alarms per
hour of its TI runs (the detector restarted 15 s after each alarm).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Dict, List, Sequence, Tuple

import numpy as np

from tvid.experiment.scoring import M, confusion, score_run
from tvid.lib.innov import Innovation, InnovationDetector
from tvid.lib.pipeline import Config, Pipeline
from tvid.sim.cohort import Cohort
from tvid.sim.plant import simulate

T = 0.01
RESTART = 15.0       # [s] after a false alarm on a no-change run
QUANTILE = 0.97      # of the training cohort's no-change maxima: the threshold
CONDITIONS = ("TV12F", "TV12S")

__all__ = ["InnovationTuning", "learn", "learn_direction", "judge", "describe", "innovation_header",
           "innovation_rows", "false_alarm_line"]


def _simulated(runs):
    return [(spec, simulate(spec.scenario(), spec.pilot())) for spec in runs]


def _start(spec, detect_from: float) -> int:
    return int(round((spec.run_in + detect_from) / T))


def learn_direction(train) -> Tuple[float, float, float, float]:
    """The mean identified change of theta across the CE change, as a unit vector."""
    d = []
    for spec, sim in train:
        th = Pipeline(Config()).run(sim.e, sim.u).theta
        k0 = int(round(sim.t_change / T))
        d.append(th[k0 + 500:k0 + 1500].mean(0) - th[k0 - 1500:k0].mean(0))
    v = np.mean(d, axis=0)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def learn(cohort: Cohort, detect_from: float, quantile: float = QUANTILE) -> Innovation:
    """Direction and threshold from ``cohort`` (its TV runs and its no-change runs)."""
    base = Innovation(directions=(learn_direction(_simulated(cohort.runs())),))
    maxima = [float(InnovationDetector(base).run(sim.e, sim.u).stat[_start(spec, detect_from):].max())
              for spec, sim in _simulated(cohort.references())]
    return replace(base, threshold=float(np.quantile(maxima, quantile)))


@dataclass(frozen=True)
class InnovationTuning:
    """What :func:`judge` measured: per condition TP, FP, FN, the median lag and the median
    button lag [s]; the false alarms in ``hours`` of no-change tracking."""
    config: Innovation
    cohort_name: str
    train_seed: int
    test_seed: int
    conditions: Dict[str, Tuple[int, int, int, float, float]]
    false_alarms: int
    hours: float

    @property
    def per_hour(self) -> float:
        return self.false_alarms / self.hours if self.hours else float("nan")


def _false_alarms(cfg: Innovation, runs, detect_from: float) -> Tuple[int, float]:
    n, hours = 0, 0.0
    for spec, sim in runs:
        k = _start(spec, detect_from)
        hours += (sim.e.size - k) * T / 3600
        while k < sim.e.size:
            r = InnovationDetector(replace(cfg, detect_start=k)).run(sim.e, sim.u)
            if r.confirmation is None:
                break
            n += 1
            k = r.confirmation + int(RESTART / T)
    return n, hours


def judge(cfg: Innovation, train_seed: int, test: Cohort, detect_from: float) -> InnovationTuning:
    """``cfg`` on ``test``: the paper's scoring per condition and the no-change false alarms."""
    rows = {}
    for cond in CONDITIONS:
        outs, lags, button = [], [], []
        for spec, sim in _simulated(test.runs(cond)):
            r = InnovationDetector(replace(cfg, detect_start=_start(spec, detect_from))).run(sim.e, sim.u)
            o = score_run(None if r.onset is None else r.onset * T,
                          None if r.confirmation is None else r.confirmation * T, spec.run_in)
            outs.append(o)
            button.append(sim.t_button - sim.t_change)
            if o.kind == "TP":
                lags.append(o.t_d - M)
        c = confusion(outs)
        rows[cond] = (c.TP, c.FP, c.FN, float(np.median(lags)) if lags else float("nan"), float(np.median(button)))
    n, hours = _false_alarms(cfg, _simulated(test.references()), detect_from)
    return InnovationTuning(cfg, test.spec.name, train_seed, test.seed, rows, n, hours)


def innovation_header(res: InnovationTuning, cohort: str = "") -> List[str]:
    on = f"{cohort} s{res.test_seed}" if cohort else f"s{res.test_seed}"
    return [f"innovation detector: condition (learned on s{res.train_seed}, judged on {on})",
            "TP", "FP", "FN", "median lag [s]", "median button lag [s]"]


def innovation_rows(res: InnovationTuning) -> List[List[str]]:
    def lag(x: float) -> str:
        return "--" if x != x else f"{x:.1f}"
    return [[c, str(tp), str(fp), str(fn), lag(ml), lag(bl)] for c, (tp, fp, fn, ml, bl) in res.conditions.items()]


def false_alarm_line(res: InnovationTuning) -> str:
    return (f"false alarms on no-change runs: {res.false_alarms} in {res.hours:.2f} h "
            f"({res.per_hour:.2f} per hour)")


def describe(cfg: Innovation) -> str:
    d: Sequence[float] = cfg.directions[0]
    return (f"direction (a1 a2 b0 b1) {', '.join(f'{x:+.3f}' for x in d)}; threshold {cfg.threshold:.2f} "
            f"(a quantile of the training cohort's no-change maxima), dwell {cfg.dwell * T:g} s")
