# SPDX-License-Identifier: MIT
"""Detector hyperparameter tuning (the paper's stated future work), train/test.

``tune_setting(train)`` searches a **fixed grid** (:data:`GRID`: delta, dT, n_s for MA; delta, dT
for TICA; slack delta, decision interval h, n_s, dT for CUSUM; the same for the scale-free kinds
of tvid_detect.h in their own units: TICA-REL, MA-REL delta a fraction of the centre, MA-SIGMA
delta in sigmas of the MA window, CUSUM-SIGMA slack and h in sigmas; each two-sided or one-sided
on the expected side, Ke below / Kedot above; the windowed Kedot and TL detectors ungated or
gated on the estimate's uncertainty, :data:`GATES`) on the identified traces of a *training* cohort and
picks, per method x parameter, the setting that maximises

    J = sum over TV12F and TV12S of (TP - fp_weight * FP)          (default fp_weight = 2)

subject, for the Kedot detectors, to a timeliness constraint: the median TP detection lag on
TV12F must be at least ``lag_margin`` (default 1 s) earlier than the training cohort's median
subjective (button-press) lag -- an adaptive support system that reacts after the pilot has
noticed the change is of little use, and the margin absorbs cohort-to-cohort variation.
Kedot carries the adaptation (about +100 %) and is the parameter the targets detect on; Ke
changes by about -25 %, below the slow fluctuation of its identified trace, so its detectors need
seconds of integration and are tuned on the counts alone (``lag_constraint``: "Kedot" default,
"all" families, "none"). Ties are broken by the smaller median TP detection lag, then by grid
order. One setting per method x
parameter serves both conditions: an online system does not know whether a degradation is sudden
or gradual. The search is exhaustive over the grid, so it is reproducible (no randomness) and
its cost is bounded by the grid size times the number of runs; the time is printed. The chosen
setting is then scored on a *test* cohort drawn from another seed (disjoint participants and
noise), which is never used for selection.

Fast path. The identification is done once per run (libtvid pipeline); the candidate detectors
are then evaluated on the stored traces. Every statistic a decision compares with its threshold
is libtvid's own, computed once per run by the C detector (:class:`tvid.TraceDetector`,
``stats``): the band centre of a moving-average family (MA and CUSUM with window n_s; it does
not depend on delta, h, dT or side), the sigma kinds' s with libtvid's verdict on it (no band
below its floor: a non-detection, no CUSUM update), and the CUSUM sums with their change-time
estimates, one C run per slack. What numpy adds is element-wise and correctly rounded on every
CPU (p - centre, delta times the band's unit, the comparisons) and done in the C's order, so the
decisions are libtvid's bit for bit whatever vector extensions numpy dispatches to; the rest is
integer logic (the first run of raw samples lasting dT, dwell counted in samples, for all
candidates at once). The selected settings are re-scored
with the C detectors (:func:`tvid.experiment.evaluate`) on both cohorts, and every reported
number comes from that; :func:`crosscheck` compares the fast path with the C detector candidate
by candidate, for every kind (the test suite runs it).
"""
from __future__ import annotations

import itertools
import time
import warnings
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid.sim.cohort import CONDITIONS
from tvid.lib.pipeline import MA_LEN_MAX, Detector, DetectorKind
from tvid.lib.trace import TraceDetector
from tvid.experiment.runner import (DETECTOR_KEYS, EXPECTED_SIDE, FIXED_CENTRE, ExperimentResult,
                                    RunRecord, Setting, run_detector, watch_mask)
from tvid.experiment.scoring import M, tp_mask

__all__ = ["GRID", "candidates", "FastEvaluator", "TuneChoice", "TuneResult", "tune_setting",
           "crosscheck", "LAG_CONSTRAINTS", "first_confirmations", "first_confirmations_2d", "grid_size",
           "grid_keys"]

# The search space (fixed: reproducible and bounded).
_DT = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 7.0, 10.0)
_DELTA_KE = (0.005, 0.0075, 0.01, 0.0125, 0.015, 0.0175, 0.02, 0.025, 0.03, 0.04, 0.06)
_DELTA_KEDOT = (0.004, 0.006, 0.008, 0.01, 0.012, 0.014, 0.016, 0.02, 0.025, 0.03)
GRID = {
    "TICA": {"delta": {"Ke": _DELTA_KE, "Kedot": _DELTA_KEDOT}, "dT": _DT},
    "MA": {"delta": {"Ke": _DELTA_KE, "Kedot": _DELTA_KEDOT}, "dT": _DT,
           "n_s": (250, 500, 750, 1000, 1250, 1500)},       # n_s <= TVID_MA_LEN_MAX (checked below)
    "CUSUM": {
        "delta": {"Ke": (0.005, 0.0075, 0.01, 0.015, 0.02, 0.03),
                  "Kedot": (0.0025, 0.004, 0.005, 0.0075, 0.01, 0.015)},
        "h": {"Ke": (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0, 20.0),
              "Kedot": (0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)},
        "dT": (0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 5.0),
        "n_s": (500, 1000, 1500),
    },
}
# The scale-free kinds, each in its own units. REL: delta a fraction of the centre; the
# adaptation is about -25 % on Ke and +100 % on Kedot, the identified traces of calm participants
# spread by 5-13 % of their level and human ones by about 40 % (docs/PARTICIPANTS.md), so the
# bands span 5-63 % (Ke: 0.63 is the paper's 0.06 over the nominal Ke) and 10-100 % (Kedot).
_REL_KE = (0.05, 0.075, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.63)
_REL_KEDOT = (0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.49, 0.6, 0.75, 1.0)
# SIGMA: delta in units of the window's standard deviation, from 1 (fires on noise) to 8.
_SIGMA = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)
GRID.update({
    "TICA-REL": {"delta": {"Ke": _REL_KE, "Kedot": _REL_KEDOT}, "dT": _DT},
    "MA-REL": {"delta": {"Ke": _REL_KE, "Kedot": _REL_KEDOT}, "dT": _DT,
               "n_s": GRID["MA"]["n_s"]},
    "MA-SIGMA": {"delta": {"Ke": _SIGMA, "Kedot": _SIGMA}, "dT": _DT, "n_s": GRID["MA"]["n_s"]},
    # CUSUM of z = deviation / sigma: slack 0.25-2 sigma; the identified trace is correlated
    # over the estimator's memory (2.56 s = 256 samples), so a sustained shift of one sigma
    # builds about 100 sigma per second above a slack of 0 and h spans 2-400.
    "CUSUM-SIGMA": {
        "delta": {"Ke": (0.25, 0.5, 1.0, 1.5, 2.0), "Kedot": (0.25, 0.5, 1.0, 1.5, 2.0)},
        "h": {"Ke": (2.0, 5.0, 10.0, 20.0, 35.0, 50.0, 75.0, 100.0, 150.0, 200.0, 400.0),
              "Kedot": (2.0, 5.0, 10.0, 20.0, 35.0, 50.0, 75.0, 100.0, 150.0, 200.0, 400.0)},
        "dT": GRID["CUSUM"]["dT"],
        "n_s": GRID["CUSUM"]["n_s"],
    },
})
# TL = Kedot / Ke [s] (runner.TL_METHODS): about 0.43 s before the change and x 2.7 after, so an
# absolute band in seconds is meaningful: MA/TICA bands 0.05-0.6 s; CUSUM-SIGMA in sigmas as
# for Ke and Kedot.
GRID["TICA"]["delta"]["TL"] = (0.05, 0.075, 0.1, 0.125, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6)
GRID["MA"]["delta"]["TL"] = GRID["TICA"]["delta"]["TL"]
GRID["CUSUM-SIGMA"]["delta"]["TL"] = GRID["CUSUM-SIGMA"]["delta"]["Kedot"]
GRID["CUSUM-SIGMA"]["h"]["TL"] = GRID["CUSUM-SIGMA"]["h"]["Kedot"]
# The gate on the estimate's uncertainty (Detector.gate, tvid_pipeline.h's det_gate): off, or at
# the uncertainty's default converging level, sigma <= 0.2 |p| (tvid_sigma.h), not tuned
# further. For the Kedot and TL families, which carry the targets (Ke's are not gated, to bound
# the grid: tvid tune <= 3 min), of the windowed kinds only: a gate keeps loose estimates out
# of the moving window and the CUSUM sums, while a fixed-centre kind has no window and a shut
# sample does not end its raw run, so there it only lengthens runs (EXPERIMENT.md, "Gating on
# the uncertainty", gives the leave-one-model-out result that showed it).
# every window fits libtvid's (tvid_common.h's TVID_MA_LEN_MAX, read through the binding)
if max(max(g.get("n_s", (1,))) for g in GRID.values()) > MA_LEN_MAX:
    raise ImportError(f"tvid.experiment.tune: a grid n_s exceeds libtvid's TVID_MA_LEN_MAX {MA_LEN_MAX}")
GATES = (0.0, 0.2)
for _m in GRID:
    if _m not in FIXED_CENTRE:
        GRID[_m]["gate"] = {p: GATES for p in ("Kedot", "TL") if p in GRID[_m]["delta"]}


def grid_keys(grid=GRID) -> List[Tuple[str, str]]:
    """The (method, parameter) families of ``grid``, in runner.DETECTOR_KEYS order."""
    return [(m, p) for m, p in DETECTOR_KEYS if m in grid and p in grid[m]["delta"]]


def _sides(param: str) -> Tuple[str, str]:
    return ("both", EXPECTED_SIDE[param])


def candidates(method: str, param: str, grid=GRID) -> List[Detector]:
    """The grid's candidates for one method x parameter, in a fixed order."""
    g = grid[method]
    out = []
    n_s = g.get("n_s", (1500,))
    hs = g["h"][param] if "h" in g else (0.0,)
    gates = g.get("gate", {}).get(param, (0.0,))    # ungated first: it wins the ties
    for gate, ns, side, dl, h, dT in itertools.product(gates, n_s, _sides(param), g["delta"][param], hs,
                                                       g["dT"]):
        out.append(Detector(param, method, delta=float(dl), dT=float(dT), n_s=int(ns), side=side,
                            h=float(h), gate=float(gate)))
    return out


def grid_size(grid=GRID) -> int:
    return sum(len(candidates(m, p, grid)) for m, p in grid_keys(grid))


# --- the decision logic of tvid_detect.c, vectorised over candidates --------------------------

# The threshold of the detectors run for their CUSUM sums alone (TraceDetector.stats): never
# reached, so they never confirm (the sums do not depend on it).
_H_NEVER = 1e300

def first_confirmations(kv: np.ndarray, raw: np.ndarray, onset_val: np.ndarray,
                        dwells: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """First confirmed run of ``raw`` (over the watched samples ``kv``) for each dwell.

    A run is a maximal stretch of consecutive watched samples with raw set; it confirms at its
    first sample ``k`` with ``k - k_start >= dwell``. Returns (onset, confirmation) sample
    indices per dwell, -1 where none; the onset is ``onset_val`` at the run's first sample."""
    nd = dwells.size
    onset = np.full(nd, -1, dtype=np.int64)
    conf = np.full(nd, -1, dtype=np.int64)
    if raw.size == 0 or not raw.any():
        return onset, conf
    r = raw.view(np.int8) if raw.dtype == np.bool_ else raw.astype(np.int8)
    d = np.diff(r, prepend=np.int8(0), append=np.int8(0))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    ks = kv[starts]
    cm = np.maximum.accumulate(kv[ends] - ks)
    i = np.searchsorted(cm, dwells, side="left")
    ok = i < cm.size
    ii = i[ok]
    j = np.searchsorted(kv, ks[ii] + dwells[ok], side="left")
    conf[ok] = kv[j]
    onset[ok] = onset_val[starts[ii]]
    return onset, conf


def first_confirmations_2d(kv: np.ndarray, raw: np.ndarray, onset_val: np.ndarray,
                           dwells: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """:func:`first_confirmations` for every row of ``raw`` (rows x watched samples) at once:
    (onset, confirmation) arrays of shape (rows, dwells). ``onset_val`` is 1-D (shared) or 2-D."""
    nr = raw.shape[0]
    nd = dwells.size
    onset = np.full((nr, nd), -1, dtype=np.int64)
    conf = np.full((nr, nd), -1, dtype=np.int64)
    if raw.size == 0:
        return onset, conf
    n = raw.shape[1]
    pad = np.zeros((nr, n + 2), dtype=np.bool_)
    pad[:, 1:-1] = raw
    # Transitions alternate start, end within each row (the padding closes every run), and
    # flatnonzero lists them row by row: even entries are starts, odd entries the ends.
    tr = np.flatnonzero(pad[:, 1:] != pad[:, :-1])
    if tr.size == 0:
        return onset, conf
    rs, cs = np.divmod(tr[0::2], n + 1)
    ce = tr[1::2] - rs * (n + 1)
    ks = kv[cs]
    span = kv[ce - 1] - ks
    big = int(kv[-1]) + 2                 # > any span: rows occupy disjoint key ranges
    cm = np.maximum.accumulate(rs.astype(np.int64) * big + span)
    rows = np.repeat(np.arange(nr, dtype=np.int64), nd)
    dw = np.tile(dwells.astype(np.int64), nr)
    i = np.searchsorted(cm, rows * big + dw, side="left")
    ok = i < cm.size
    ok[ok] = rs[i[ok]] == rows[ok]
    ii = i[ok]
    j = np.searchsorted(kv, ks[ii] + dw[ok], side="left")
    flat_c = conf.reshape(-1)
    flat_o = onset.reshape(-1)
    flat_c[ok] = kv[j]
    flat_o[ok] = onset_val[cs[ii]] if onset_val.ndim == 1 else onset_val[rs[ii], cs[ii]]
    return onset, conf


class FastEvaluator:
    """Onset/confirmation indices of many candidate detectors on stored traces."""

    def __init__(self, records: Sequence[RunRecord], centres: Dict[int, Dict[str, float]],
                 detect_from: Optional[float]):
        self.records = list(records)
        self.centres = centres
        self.detect_from = detect_from
        self._watch = [watch_mask(r, detect_from) for r in self.records]

    def _watch_of(self, i: int, param: str, gate: float) -> np.ndarray:
        w = self._watch[i]
        return (w & self.records[i].gate(param, gate)) if gate else w

    def _band(self, i: int, method: str, param: str, n_s: int, memo: Optional[dict] = None,
              gate: float = 0.0):
        """(kv, dev, scale) of one run, for detectors with ``gate`` (RunRecord.gate: the samples
        it shuts are not watched): the band-valid watched sample indices, p - centre there,
        and the band's unit: None (absolute kinds), |centre| (REL), the window's sigma
        (SIGMA kinds: NaN where libtvid has no band, below its floor). ``memo``: a dict for
        this run only, in which the moving average (and sigma) of each parameter and n_s is
        kept for the other moving-average kinds (MA, MA-REL, MA-SIGMA, CUSUM, CUSUM-SIGMA
        share it)."""
        r = self.records[i]
        p = getattr(r, param)
        w = self._watch_of(i, param, gate)
        if method in FIXED_CENTRE:
            kv = np.flatnonzero(w & np.isfinite(p))
            c = self.centres[r.spec.participant.pid][param]
            return kv, p[kv] - c, (abs(c) if method == "TICA-REL" else None)
        memo = {} if memo is None else memo
        hit = memo.get(("ma", param, n_s, gate))
        if hit is None:
            det = TraceDetector(Detector(param, "MA", delta=1e300, dT=0.0, n_s=int(n_s)), r.T).run(p, w)
            kv = np.flatnonzero(np.isfinite(det.centre))
            c = det.centre[kv]
            hit = memo[("ma", param, n_s, gate)] = (kv, c, p[kv] - c)
        kv, c, dev = hit
        if method == "MA-REL":
            return kv, dev, np.abs(c)
        if DetectorKind.from_method(method).sigma:
            sc = memo.get(("sigma", param, n_s, gate))
            if sc is None:
                # libtvid's own s, and its own verdict on it (band_valid: s finite, > 0 and above
                # the floor), sample by sample: nothing recomputed here in another order
                st = TraceDetector(Detector(param, "MA-SIGMA", delta=1.0, dT=0.0, n_s=int(n_s)),
                                   r.T).stats(p, w, scale=True)
                sc = memo[("sigma", param, n_s, gate)] = np.where(st.band_valid[kv], st.scale[kv], np.nan)
            return kv, dev, sc
        return kv, dev, None

    def run(self, method: str, param: str, cands: Sequence[Detector]):
        """(onset, confirmation) arrays of shape (len(cands), len(records)), -1 = none."""
        return self.run_families([(method, param, cands)])[0]

    def _plan(self, method: str, param: str, cands: Sequence[Detector]):
        """Families of one method x parameter's candidates sharing a band and a decision
        statistic: (n_s, gate, side[, slack]); rows are delta (bands) or h (CUSUM kinds), columns
        the dwell. Returns (fam, members, by_ns), by_ns keyed by (n_s, gate)."""
        T = self.records[0].T if self.records else 0.01
        cusum = DetectorKind.from_method(method).cusum
        fam: Dict[tuple, Dict[str, list]] = {}
        where: List[tuple] = []
        for ci, d in enumerate(cands):
            if d.method != method or d.param != param:
                raise ValueError(f"candidate {ci} is {d.name}, expected {method}-{param}")
            ns = d.n_s if method not in FIXED_CENTRE else 0
            key = (ns, float(d.gate), d.side, d.delta) if cusum else (ns, float(d.gate), d.side)
            f = fam.setdefault(key, {"rows": [], "dw": []})
            row = d.h if cusum else d.delta
            dw = int(round(d.dT / T))
            if row not in f["rows"]:
                f["rows"].append(row)
            if dw not in f["dw"]:
                f["dw"].append(dw)
            where.append((key, row, dw))
        idx = {key: ({r: i for i, r in enumerate(f["rows"])}, {w: i for i, w in enumerate(f["dw"])})
               for key, f in fam.items()}
        by_ns: Dict[int, List[tuple]] = {}
        for key in fam:
            by_ns.setdefault(key[:2], []).append(key)
        members: Dict[tuple, Tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        by_key: Dict[tuple, List[int]] = {}
        for c, w in enumerate(where):
            by_key.setdefault(w[0], []).append(c)
        for key in fam:
            ci = np.array(by_key[key], dtype=np.int64)
            ri = np.array([idx[key][0][where[c][1]] for c in ci], dtype=np.int64)
            di = np.array([idx[key][1][where[c][2]] for c in ci], dtype=np.int64)
            members[key] = (ci, ri, di)
        for f in fam.values():
            f["rows_a"] = np.asarray(f["rows"], dtype=np.float64)[:, None]
            f["dw_a"] = np.asarray(f["dw"], dtype=np.int64)
        return fam, members, by_ns

    def _cusum_raw(self, i: int, method: str, param: str, n_s: int, gate: float, slack: float, side: str,
                   rows: np.ndarray, kv: np.ndarray, memo: dict):
        """Page's two sums of one run with slack ``slack``, as libtvid's detector computes them
        (TraceDetector.stats: the sums after each step and their change-time estimates), at the
        band-valid samples ``kv``; the raw decisions against each row's h (cusum_update's
        g > h, side as there) and the onset (change-time estimate) per sample. ``memo`` (the
        run's dict) keeps the sums for the other sides with the same slack."""
        key = ("cusum", method, param, n_s, gate, slack)
        hit = memo.get(key)
        if hit is None:
            r = self.records[i]
            st = TraceDetector(Detector(param, method, delta=slack, dT=0.0, n_s=int(n_s), h=_H_NEVER),
                               r.T).stats(getattr(r, param), self._watch_of(i, param, gate), cusum=True)
            hit = memo[key] = (st.g_up[kv], st.g_down[kv], st.change_up[kv].astype(np.int64),
                               st.change_down[kv].astype(np.int64))
        gu, gd, cu, cd = hit
        if side == "above":
            return gu[None, :] > rows, cu
        if side == "below":
            return gd[None, :] > rows, cd
        up = gu[None, :] > rows
        raw = up | (gd[None, :] > rows)
        return raw, np.where(up, cu[None, :], cd[None, :])

    def run_families(self, families: Sequence[Tuple[str, str, Sequence[Detector]]]):
        """:meth:`run` for several method x parameter families in one pass over the runs: each
        run's moving averages, window sigmas and CUSUM sums are computed once and shared by
        every family that uses them (the same arrays :meth:`run` computes one family at a
        time, so the results are identical)."""
        nr = len(self.records)
        plans = [self._plan(m, p, cands) for m, p, cands in families]
        outs = [(np.full((len(c), nr), -1, dtype=np.int64), np.full((len(c), nr), -1, dtype=np.int64))
                for _, _, c in families]
        for run in range(nr):
            memo: dict = {}
            for (method, param, _), (fam, members, by_ns), (onset, conf) in zip(families, plans, outs):
                cusum = DetectorKind.from_method(method).cusum
                for (ns, gate), keys in by_ns.items():
                    kv, dev, scale = self._band(run, method, param, ns, memo, gate)
                    # a valid sample without a usable sigma is a non-detection (ends a raw run)
                    # and leaves the CUSUM sums as they were (tvid_detect.h)
                    usable = np.isfinite(scale) if DetectorKind.from_method(method).sigma else None
                    for key in keys:
                        side = key[2]
                        rows = fam[key]["rows_a"]
                        dws = fam[key]["dw_a"]
                        if cusum:
                            raw, ov = self._cusum_raw(run, method, param, ns, gate, key[3], side,
                                                      rows, kv, memo)
                        else:
                            s = np.abs(dev) if side == "both" else (dev if side == "above" else -dev)
                            if scale is None:
                                raw = s[None, :] > rows
                            else:
                                with np.errstate(invalid="ignore"):
                                    raw = s[None, :] > rows * np.atleast_1d(scale)[None, :]  # NaN: False
                            ov = kv
                        if usable is not None:
                            raw &= usable[None, :]
                        o, c = first_confirmations_2d(kv, raw, ov, dws)
                        ci, ri, di = members[key]
                        onset[ci, run] = o[ri, di]
                        conf[ci, run] = c[ri, di]
        return outs


# --- scoring of index arrays ------------------------------------------------------------------

def _scores(idx: np.ndarray, records: Sequence[RunRecord]):
    """Per candidate and condition: TP, FP counts and the median TP lag."""
    T = records[0].T
    run_in = np.array([r.run_in for r in records])
    tw = np.where(idx >= 0, idx * T - run_in[None, :], np.nan)
    tp = tp_mask(tw)
    fp = (idx >= 0) & ~tp
    out = {}
    for c in CONDITIONS:
        sel = np.array([r.condition == c for r in records])
        if not sel.any():
            continue
        lag = np.where(tp[:, sel], tw[:, sel] - M, np.nan)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)      # all-NaN rows: no TP at all
            med = np.nanmedian(lag, axis=1)
        out[c] = (tp[:, sel].sum(axis=1), fp[:, sel].sum(axis=1), med)
    return out


@dataclass
class TuneChoice:
    method: str
    param: str
    detector: Detector
    objective: float
    train: Dict[str, Tuple[int, int, float]]     # condition -> (TP, FP, median lag) on train
    n_candidates: int
    feasible: bool = True                        # the lag constraint could be met
    n_feasible: int = 0
    objective_mean: float = 0.0                  # mean of the fold scores
    fold_objectives: Dict[str, float] = field(default_factory=dict)


@dataclass
class TuneResult:
    setting: Setting
    choices: Dict[Tuple[str, str], TuneChoice]
    fp_weight: float
    on: str
    seconds: float
    n_candidates: int
    n_runs: int
    lag_constraint: str = "Kedot"
    subjective_median: Dict[str, float] = field(default_factory=dict)   # training cohort
    lag_margin: float = 1.0
    folds: List[str] = field(default_factory=list)       # the training folds (models)
    leave_out: Optional[str] = None                      # the model left out of training


LAG_CONSTRAINTS = ("Kedot", "all", "none")


def _folds(records: Sequence[RunRecord]) -> Dict[str, np.ndarray]:
    """Training folds: the runs of each pilot/remnant model (``Participant.model``), in order of
    first appearance."""
    models = list(dict.fromkeys(r.spec.participant.model for r in records))
    return {f: np.array([r.spec.participant.model == f for r in records]) for f in models}


def tune_setting(train: ExperimentResult, grid=GRID, fp_weight: float = 2.0, on: str = "confirmation",
                 lag_constraint: str = "Kedot", lag_margin: float = 1.0, name: str = "tuned",
                 progress: bool = False, leave_out: Optional[str] = None,
                 cache: Optional[dict] = None) -> TuneResult:
    """Exhaustive grid search on the training cohort's stored traces, worst case over folds.

    The training runs are split into folds by pilot/remnant model (``Participant.model``; a
    cohort of one model is one fold). Per method x parameter: maximise

        J = min over folds f of  (N / N_f) sum_c (TP_fc - fp_weight FP_fc)

    (N_f runs in fold f, N in all folds: each fold's score scaled to the whole training set, so
    with one fold J = sum_c (TP_c - fp_weight FP_c) exactly). With the lag constraint, only over
    the candidates whose median TP lag on TV12F is, **in every fold**, at least ``lag_margin``
    seconds earlier than that fold's median subjective TV12F lag. ``lag_constraint``: "Kedot"
    (the Kedot families only, default), "all" (every family), "none". Ties: the larger mean of
    the fold scores, then the smaller summed median lag (all training runs), then grid order. A
    family with no feasible candidate falls back to the unconstrained optimum
    (``TuneChoice.feasible`` False).

    ``leave_out``: a model whose participants are dropped from training (leave-one-model-out).
    ``cache``: a dict shared between calls on the same ``train`` (the candidates' detections are
    computed once per family and reused by every fold selection).
    """
    if lag_constraint not in LAG_CONSTRAINTS:
        raise ValueError(f"lag_constraint must be one of {LAG_CONSTRAINTS}, got {lag_constraint!r}")
    t0 = time.perf_counter()
    cache = {} if cache is None else cache
    fe = cache.get("fe")
    if fe is None or fe.records != list(train.records):
        cache.clear()
        fe = cache["fe"] = FastEvaluator(train.records, train.centres, train.detect_from)
    use = np.array([r.spec.participant.model != leave_out for r in train.records], dtype=bool)
    if not use.any():
        raise ValueError(f"leaving out {leave_out!r} leaves no training runs")
    recs = [r for r, u in zip(train.records, use) if u]
    folds = _folds(recs)
    frecs = {f: [r for r, s in zip(recs, sel) if s] for f, sel in folds.items()}
    subj_of = lambda rs: {c: float(np.median([r.subjective_lag for r in rs if r.condition == c]))  # noqa: E731
                          for c in CONDITIONS if any(r.condition == c for r in rs)}
    subj = subj_of(recs)
    fsubj = {f: subj_of(rs) for f, rs in frecs.items()}
    sudden = [c for c in ("TV12F",) if c in subj]
    choices: Dict[Tuple[str, str], TuneChoice] = {}
    dets: Dict[Tuple[str, str], Detector] = {}
    total = 0
    keys = grid_keys(grid)
    bar = None
    if progress:
        import sys

        from tqdm import tqdm
        bar = tqdm(total=len(keys), desc="tune", unit="family", file=sys.stderr, dynamic_ncols=True,
                   leave=False)
    fams = [(m, p, candidates(m, p, grid)) for m, p in keys]
    fam_keys = [(m, p, tuple(map(repr, c))) for m, p, c in fams]
    # every family's detections not yet in the cache, in one pass over the training runs
    todo = [(f, k) for f, k in zip(fams, fam_keys) if k not in cache]
    if todo:
        for (_, k), res in zip(todo, fe.run_families([f for f, _ in todo])):
            cache[k] = res
    for (m, p, cands), ck in zip(fams, fam_keys):
        total += len(cands)
        onset, conf = cache[ck]
        idx = (conf if on == "confirmation" else onset)[:, use]
        sc = _scores(idx, recs)
        lag = np.zeros(len(cands))
        for c, (_, _, med) in sc.items():
            lag += np.where(np.isnan(med), 1e3, med)
        feas = np.ones(len(cands), dtype=bool)
        # "Kedot": the detectors of the adaptation's main signal, Kedot and TL = Kedot / Ke
        constrained = lag_constraint == "all" or (lag_constraint == "Kedot" and p in ("Kedot", "TL"))
        Jf = []
        for f, sel in folds.items():
            J = np.zeros(len(cands))
            for c, (tp, fp, med) in _scores(idx[:, sel], frecs[f]).items():
                J += tp - fp_weight * fp
                if c in sudden and constrained:
                    feas &= ~np.isnan(med) & (med <= fsubj[f][c] - lag_margin)
            Jf.append(J * (len(recs) / len(frecs[f])) if len(folds) > 1 else J)
        Jf = np.vstack(Jf)
        Jmin, Jmean = Jf.min(axis=0), Jf.mean(axis=0)
        ok = bool(feas.any())
        Jc = np.where(feas, Jmin, -np.inf) if ok else Jmin
        Jm = np.where(feas, Jmean, -np.inf) if ok else Jmean
        order = np.lexsort((np.arange(len(cands)), lag, -Jm, -Jc))   # J desc, mean desc, lag asc, grid
        best = int(order[0])
        dets[(m, p)] = cands[best]
        choices[(m, p)] = TuneChoice(m, p, cands[best], float(Jmin[best]),
                                     {c: (int(v[0][best]), int(v[1][best]), float(v[2][best]))
                                      for c, v in sc.items()}, len(cands), ok, int(feas.sum()),
                                     float(Jmean[best]),
                                     {f: float(Jf[i, best]) for i, f in enumerate(folds)})
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return TuneResult(Setting(name, dets), choices, fp_weight, on, time.perf_counter() - t0, total,
                      len(recs), lag_constraint, subj, float(lag_margin), list(folds), leave_out)


def crosscheck(result: ExperimentResult, method: str, param: str, cands: Sequence[Detector],
               records: Optional[Sequence[RunRecord]] = None) -> Tuple[int, int]:
    """Fast path against the C detector (TraceDetector) per candidate and run:
    (compared, mismatches in onset or confirmation)."""
    recs = list(result.records if records is None else records)
    fe = FastEvaluator(recs, result.centres, result.detect_from)
    onset, conf = fe.run(method, param, cands)
    n = bad = 0
    for ci, d in enumerate(cands):
        for ri, r in enumerate(recs):
            centre = result.centres[r.spec.participant.pid][param] if method in FIXED_CENTRE else 0.0
            det = run_detector(r, replace(d, centre=centre), result.detect_from)
            want = (det.onset, det.confirmation) if det.confirmed else (-1, -1)
            n += 1
            bad += int(want != (int(onset[ci, ri]), int(conf[ci, ri])))
    return n, bad


# --- train/test tables and the command line: tvid tune ------------------------------------------

def fast_path_agrees(tres: TuneResult, train: ExperimentResult) -> Tuple[int, int]:
    """Selected settings: fast-path (TP, FP) on train against the C re-score: (compared, differing)."""
    tab = train.evaluations[tres.setting.name].table()
    n = bad = 0
    for (m, p), ch in tres.choices.items():
        for c, (tp, fp, _) in ch.train.items():
            cf = tab[(c, m, p)]
            n += 1
            bad += int((cf.TP, cf.FP) != (tp, fp))
    return n, bad
