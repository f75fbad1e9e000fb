# SPDX-License-Identifier: MIT
"""``tvid score RUNS/``: a folder of recorded lab runs scored with the experiment's rule.

Each complete, measured (not training) run of a changing condition (TV12F, TV12S) is identified
offline from its CSV with the detector bank of the command's options (``identify``: a callable
from the CLI, the same one ``tvid identify`` runs) and every detection is scored by
:func:`tvid.experiment.scoring.score_run` (TP when M < t_d < 60 s, measurement-window time),
the subjective lag being the participant's first press after the true change time. The outcomes
go into :class:`tvid.experiment.runner.Evaluation`, so the Table-1 matrix and the lag statistics
are the experiment's own (:mod:`tvid.experiment.report`). Runs left out are listed with why.
"""
from __future__ import annotations

import math
import os

import numpy as np
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Tuple

from tvid.csvio import read_run_file
from tvid.experiment.report import lag_rows, text_tables
from tvid.experiment.runner import Evaluation, Setting
from tvid.experiment.scoring import Outcome, score_run
from tvid.lab.record import list_runs, read_meta
from tvid.sim.cohort import CONDITIONS
from tvid.tables import text_table

__all__ = ["FolderScore", "score_folder", "folder_centres"]


@dataclass
class FolderScore:
    evaluation: Evaluation
    scored: List[str] = field(default_factory=list)
    left_out: List[Tuple[str, str]] = field(default_factory=list)    # (label, why)

    def text(self, title: str) -> str:
        ev = self.evaluation
        out = [text_tables(ev, title) if ev.outcomes else f"{title}\n(no run scored)"]
        if ev.outcomes:
            out.append(text_table(lag_rows(ev), ["condition", "method", "param", "n TP", "lag mean ± sd",
                                                 "lag median", "subj mean ± sd", "subj median", "Welch t",
                                                 "paper"]))
        if self.left_out:
            out.append("left out: " + "; ".join(f"{lab} ({why})" for lab, why in self.left_out))
        return "\n".join(out)


def score_folder(folder: str, identify: Callable, T: float = 0.01, on: str = "confirmation") -> FolderScore:
    """Score the runs of ``folder``; ``identify(e, u, ft)`` returns (pipeline, RunResult) with
    the bank's detections (identify's ``run_bank`` with the command's configuration)."""
    outcomes: Dict[Tuple[str, str, str], List[Outcome]] = {}
    subjective: Dict[str, List[float]] = {}
    detectors = {}
    res = FolderScore(Evaluation(Setting("lab", detectors), on, outcomes, subjective))
    for path in list_runs(folder):
        meta = read_meta(path)
        label, cond = meta["label"], meta["condition"]
        why = ("training run" if meta["training"] else
               f"incomplete: {meta.get('end_reason') or 'cut short'}" if not meta["complete"] else
               f"{cond}: no change to detect" if cond not in CONDITIONS else None)
        if why:
            res.left_out.append((label, why))
            continue
        cols = read_run_file(os.path.splitext(path)[0] + ".csv", ("t", "e", "u"), T=T, optional=("ft",))
        _, r = identify(cols["e"], cols["u"], cols.get("ft"))
        presses = [p for p in meta.get("presses", []) if p >= meta["t_change"]]
        subj = presses[0] - meta["t_change"] if presses else math.nan
        subjective.setdefault(cond, []).append(subj)
        for d in r.detections:
            det = d.detector
            detectors[(det.method, det.param)] = det
            outcomes.setdefault((cond, det.method, det.param), []).append(
                score_run(d.onset_time, d.confirmation_time, float(meta["run_in"]), on, subj))
        res.scored.append(label)
    return res


def folder_centres(folder: str, identify: Callable, t_from: float = 10.0, T: float = 0.01) -> Dict[str, float]:
    """TICA centres from the folder's own time-invariant runs, as the experiment takes them from
    a participant's reference runs: the mean of the valid identified Ke and Kedot at
    ``t >= t_from`` over all complete, measured TI runs (``identify(e, u, ft)`` -> (pipeline,
    RunResult), the bank's estimator). Raises ValueError when the folder has none."""
    ke, kedot, used = [], [], []
    for path in list_runs(folder):
        meta = read_meta(path)
        if meta["condition"] != "TI" or meta["training"] or not meta["complete"]:
            continue
        cols = read_run_file(os.path.splitext(path)[0] + ".csv", ("t", "e", "u"), T=T, optional=("ft",))
        _, r = identify(cols["e"], cols["u"], cols.get("ft"))
        m = r.valid & (cols["t"] >= t_from)
        ke.append(r.Ke[m])
        kedot.append(r.Kedot[m])
        used.append(meta["label"])
    if not used or not sum(a.size for a in ke):
        raise ValueError(f"{folder}: no complete measured TI run with valid estimates after "
                         f"t = {t_from:g} s to centre TICA on")
    k, kd = np.concatenate(ke), np.concatenate(kedot)
    return {"Ke": float(np.mean(k)), "Kedot": float(np.mean(kd)), "runs": used}
