# SPDX-License-Identifier: MIT
"""The paper's experiment on synthetic participants: protocol runs, identification, detection.

``run_experiment(Cohort(seed))`` simulates the protocol of :mod:`tvid.cohort` (per participant
``n_reference`` time-invariant reference runs, then TV12F and TV12S at run-in 5/10/15 s, 3
repetitions each), identifies every run with *one* libtvid pipeline configuration
(:func:`identification_config`: the paper's RLS settings), and keeps the identified ``Ke`` and
``Kedot`` traces. The protocol runs carry the paper's four detectors in the pipeline itself
(MA and TICA on Ke and Kedot, paper hyperparameters, TICA centred on the participant's reference
runs); the reference runs carry the two MA detectors (TICA has no centre there yet).

Every detector setting (the paper's, the CUSUM defaults, a tuned one) is then evaluated with
:func:`evaluate`, which re-runs the libtvid detector on each stored trace
(:class:`tvid.TraceDetector`: the same C code the pipeline runs, fed the same samples); the
in-pipeline detections are checked to be reproduced exactly (:func:`check_pipeline_detections`).

**Start-up transient.** The estimator starts at t = 3 s from ``theta0`` and ``P0 = 1e4 I``; its
first seconds are a transient, not pilot behaviour. Protocol default: the detectors watch from
``detect_from = 5 s`` after the start of the recording in *every* run (the start of the earliest
measurement window, 2 s after estimation starts), one ``Config`` for all runs. A detection
during the run-in (15 s and 10 s run-ins) is before M and so scores as an FP. The alternative
``detect_from=None`` ("window") starts watching at the run's own measurement window
(``detect_from = run_in``: the config then differs between the run-in levels in that one field).

**TICA centres** (paper section 2.4): the mean of the valid identified Ke and Kedot over the
measurement windows of the participant's reference runs, from t = 10 s on (the start-up
transient excluded), never the true values (the identification is biased by the remnant: Kedot ~10 % low).

**Estimators.** :func:`run_experiments` simulates each run once and identifies it with every
estimator asked for (the paper's RLS-ARX, the bias-free IV of docs/ESTIMATORS.md, which is
given the forcing function), one :class:`ExperimentResult` per estimator, each with the TICA
centres of its own reference-run estimates.

Runs are spread in chunks (each chunk simulated, then identified) over ``jobs`` worker processes
(fork where available) or the workers of a Dask cluster (``executor``:
:mod:`tvid.experiment.executor`), with a tqdm progress bar on stderr.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid.experiment.executor import Executor, make_executor, pool_context
from tvid.sim.cohort import CONDITIONS, Cohort, RunSpec
from tvid.lib.pipeline import ESTIMATORS as LIB_ESTIMATORS
from tvid.lib.innov import DIRS_MAX as INNOV_DIRS_MAX
from tvid.lib.innov import Innovation, InnovationDetector
from tvid.lib.pipeline import PAPER_DETECTOR, Config, Detection, Detector, DetectorKind, Pipeline, TvidError
from tvid.lib.trace import TraceDetector, gate_mask
from tvid.experiment.scoring import Confusion, LagStats, Outcome, confusion, lag_stats, score_run
from tvid.sim.plant import SimResult, simulate, simulate_many

__all__ = ["METHODS", "SF_METHODS", "ALL_METHODS", "FIXED_CENTRE", "ESTIMATORS", "PARAMS",
           "DEFAULT_DETECT_FROM", "Setting", "paper_setting", "default_setting",
           "identification_config", "run_experiments", "RunRecord", "ExperimentResult", "Evaluation",
           "run_experiment", "identify_runs", "tica_centres", "evaluate", "watch_mask", "detector_mask",
           "check_pipeline_detections", "EXPECTED_SIDE", "DETECT_PARAMS", "DETECTOR_KEYS",
           "TL_METHODS", "detect_outcome"]

METHODS = ("TICA", "MA", "CUSUM")                    # the paper's kinds and CUSUM (reports, figures)
SF_METHODS = ("TICA-REL", "MA-REL", "MA-SIGMA", "CUSUM-SIGMA")   # scale-free kinds (tvid_detect.h)
ALL_METHODS = METHODS + SF_METHODS                   # what a setting and the tuning may hold
FIXED_CENTRE = tuple(k.label for k in DetectorKind if k.fixed_centre)   # centred on the reference runs
ESTIMATORS = tuple(LIB_ESTIMATORS)                   # Config.estimator: "arx", "iv"
# Zaal (2016) pre-change means, the cohort's centre (docs/PARTICIPANTS.md): the relative defaults
# are the paper's absolute bands over them.
NOMINAL = {"Ke": 0.095, "Kedot": 0.095 * 0.43, "TL": 0.43}
PARAMS = ("Ke", "Kedot")
# The lead time constant TL = Kedot / Ke [s] (libtvid TVID_PARAM_TL): rises when Ke falls and/or
# Kedot rises (the adaptation multiplies it by about 2.7). Free of the gain by construction, so
# it is watched by MA and TICA (an absolute band in seconds) and by CUSUM-SIGMA (the kind that
# transfers best on Kedot), not by the relative kinds (a band relative to a gain-free level adds
# nothing) nor, to bound the grid (tvid tune <= 3 min), by CUSUM and MA-SIGMA (TL_METHODS).
TL_METHODS = ("TICA", "MA", "CUSUM-SIGMA")
DETECT_PARAMS = PARAMS + ("TL",)
DETECTOR_KEYS = tuple((m, p) for m in ALL_METHODS for p in DETECT_PARAMS
                      if p != "TL" or m in TL_METHODS)
EXPECTED_SIDE = {"Ke": "below", "Kedot": "above", "TL": "above"}   # the expected adaptation (paper 2.4)
DEFAULT_DETECT_FROM = 5.0
DECIMATE = 10                                        # 10 Hz copies for the average-trace figure
PAPER_DELTA = PAPER_DETECTOR["delta"]
REF_FROM = 10.0                                      # [s] reference averages start (transient)
CHUNK = 48                                           # at most this many runs simulated together


# --- detector settings ------------------------------------------------------------------------

@dataclass
class Setting:
    """One detector per (method, parameter): the hyperparameters under test.

    TICA centres are not part of a setting: they are participant data (reference runs).
    ``innov``: the innovation detector of the bank (tvid_innov.h), None without one."""
    name: str
    detectors: Dict[Tuple[str, str], Detector]
    innov: Optional[Innovation] = None

    def detector(self, method: str, param: str, centre: float = 0.0) -> Detector:
        d = self.detectors[(method, param)]
        return replace(d, centre=centre) if method in FIXED_CENTRE else replace(d, centre=0.0)

    def keys(self) -> List[Tuple[str, str]]:
        return [k for k in DETECTOR_KEYS if k in self.detectors]

    def to_json(self) -> dict:
        out = {"name": self.name,
               "detectors": [{k: v for k, v in asdict(d).items() if k != "centre"}
                             for _, d in sorted(self.detectors.items())]}
        if self.innov is not None:   # the estimator's nk and start: the pipeline's (None)
            out["innov"] = {k: (list(map(list, v)) if k == "directions" else v)
                            for k, v in asdict(self.innov).items() if v is not None}
        return out

    @classmethod
    def from_json(cls, obj: dict) -> "Setting":
        dets = {}
        for d in obj["detectors"]:
            det = Detector(**{k: v for k, v in d.items() if k in Detector.__dataclass_fields__})
            dets[(det.method, det.param)] = det
        innov = obj.get("innov")
        if innov is not None:
            unknown = set(innov) - set(Innovation.__dataclass_fields__)
            if unknown:
                raise ValueError(f"innov: unknown field(s) {sorted(unknown)}")
            innov = Innovation(**{**innov, "directions": tuple(tuple(float(x) for x in d)
                                                               for d in innov["directions"])})
        return cls(obj.get("name", "loaded"), dets, innov)

    def describe(self, method: str, param: str) -> str:
        d = self.detectors[(method, param)]
        kind = d.kind
        unit = " σ" if kind.sigma else "·|c|" if kind.relative else ""
        parts = [f"δ {d.delta:g}{unit}"]
        if kind.cusum:
            parts.append(f"h {d.h:g}{unit}")
        parts.append(f"ΔT {d.dT:g} s")
        if not kind.fixed_centre:
            parts.append(f"n_s {d.n_s}")
        parts.append({"both": "two-sided", "above": "above", "below": "below"}[d.side])
        if d.gate:
            parts.append(f"gate σ ≤ {d.gate:g}·|p|")
        return ", ".join(parts)


def paper_setting() -> Setting:
    """The paper's hyperparameters (Table 1) for MA and TICA; CUSUM defaults derived a priori
    from them: slack = half the paper's band (the smallest shift worth detecting is the band),
    decision interval h = 50 x band, i.e. a sustained shift of one band width alarms after
    ~1 s (h / (band - slack) = 100 samples), no dwell, the paper's n_s, two-sided."""
    dets = {}
    for p in PARAMS:
        dl = PAPER_DELTA[p]
        dets[("TICA", p)] = Detector(p, "TICA", delta=dl)
        dets[("MA", p)] = Detector(p, "MA", delta=dl)
        dets[("CUSUM", p)] = Detector(p, "CUSUM", delta=dl / 2.0, dT=0.0, h=50.0 * dl)
    return Setting("default", dets)


def default_setting() -> Setting:
    """:func:`paper_setting` and a priori defaults of the scale-free kinds, each the paper's
    setting carried into its units: REL bands = the paper's band over the nominal pre-change
    gain (:data:`NOMINAL`: Ke 0.63, Kedot 0.49); MA-SIGMA a 3 sigma band; CUSUM-SIGMA derived
    from it as the CUSUM default is from the band (slack 1.5 sigma, h 50 x 3 sigma); the
    paper's dT and n_s, two-sided. TL (:data:`TL_METHODS`): a 0.2 s band for MA and TICA (the
    relative Kedot band times the nominal TL), CUSUM-SIGMA as above."""
    s = paper_setting()
    for p in PARAMS:
        rel = round(PAPER_DELTA[p] / NOMINAL[p], 2)
        s.detectors[("TICA-REL", p)] = Detector(p, "TICA-REL", delta=rel)
        s.detectors[("MA-REL", p)] = Detector(p, "MA-REL", delta=rel)
        s.detectors[("MA-SIGMA", p)] = Detector(p, "MA-SIGMA", delta=3.0)
        s.detectors[("CUSUM-SIGMA", p)] = Detector(p, "CUSUM-SIGMA", delta=1.5, dT=0.0, h=150.0)
    # TL: no paper value; a band of 0.2 s = the paper's relative Kedot band (0.49) times the
    # nominal TL (0.43 s), for MA and TICA with the paper's dT and n_s
    tl = round(0.49 * NOMINAL["TL"], 2)
    s.detectors[("TICA", "TL")] = Detector("TL", "TICA", delta=tl)
    s.detectors[("MA", "TL")] = Detector("TL", "MA", delta=tl)
    s.detectors[("CUSUM-SIGMA", "TL")] = Detector("TL", "CUSUM-SIGMA", delta=1.5, dT=0.0, h=150.0)
    return s


def identification_config(detect_from: Optional[float] = DEFAULT_DETECT_FROM,
                          estimator: str = "arx") -> Config:
    """The one pipeline configuration of the experiment: the paper's RLS-ARX settings
    (lambda 0.99609, theta0, P0 1e4 I, nk 28, start 3 s) and the detection start; with
    ``estimator="iv"`` the bias-free IV estimate beside it (docs/ESTIMATORS.md). The
    uncertainty is on (it changes no estimate and no ungated detection): its sigma of Ke and
    Kedot is kept with each run for the gated detectors (:attr:`Detector.gate`)."""
    return Config(detect_from=0.0 if detect_from is None else float(detect_from), detectors=[],
                  estimator=estimator, sigma=True)


def run_detect_from(detect_from: Optional[float], run_in: float) -> float:
    """When the detectors of a run start watching [s]: ``detect_from``, or the run-in (None)."""
    return float(run_in) if detect_from is None else float(detect_from)


# --- one run ----------------------------------------------------------------------------------

@dataclass
class RunRecord:
    """What the experiment keeps of one identified run (times: recording seconds)."""
    spec: RunSpec
    run_in: float
    t_change: float
    t_button: float
    T: float
    Ke: np.ndarray
    Kedot: np.ndarray
    valid: np.ndarray                  # Ke/Kedot valid (bool)
    pipeline: Dict[str, Optional[Tuple[int, int]]]   # in-pipeline detector -> (onset, confirmation)
    remnant_ratio: float
    rejected: int
    check: int                         # tvid_pipeline_check() at the end (0 = invariants hold)
    dec: Dict[str, np.ndarray]         # 10 Hz copies over the measurement window (Fig. 5)
    sigma: Optional[np.ndarray] = None  # N x 2: sd of Ke, Kedot (NaN where none; Config.sigma)

    @property
    def condition(self) -> str:
        return self.spec.condition

    @property
    def subjective_lag(self) -> float:
        return self.t_button - self.t_change

    @property
    def n(self) -> int:
        return self.Ke.size

    @property
    def TL(self) -> np.ndarray:
        """Lead time constant Kedot / Ke [s] as libtvid's TVID_PARAM_TL gives it: NaN where the
        gains are invalid or Ke <= 0 (the same IEEE division of the same doubles)."""
        tl = self.__dict__.get("_tl")
        if tl is None:
            ok = self.valid & (self.Ke > 0.0)
            tl = np.full(self.Ke.shape, np.nan)
            tl[ok] = self.Kedot[ok] / self.Ke[ok]
            self.__dict__["_tl"] = tl
        return tl

    def gate(self, param: str, gate: float, precision: str = "double") -> np.ndarray:
        """The samples a detector on ``param`` with ``gate`` sees (tvid.gate_mask of this run's
        sigma; all True for gate 0), memoised per parameter, gate and precision."""
        cache = self.__dict__.setdefault("_gate_cache", {})
        key = (param, float(gate), precision)
        hit = cache.get(key)
        if hit is None:
            if gate and self.sigma is None:
                raise ValueError("a gated detector needs runs identified with Config(sigma=True)")
            sig = {} if self.sigma is None else {"Ke": self.sigma[:, 0], "Kedot": self.sigma[:, 1]}
            hit = cache[key] = gate_mask(gate, param, {"Ke": self.Ke, "Kedot": self.Kedot}, sig,
                                         precision)
        return hit


def _identify(job, simr: Optional[SimResult] = None) -> Tuple[int, List[RunRecord]]:
    """Worker: simulate one run once (unless ``simr`` is its simulation) and identify it with
    each of the given pipeline configs (an estimator more on the same run is nearly free)."""
    idx, spec, configs, precision = job
    if simr is None:
        simr = simulate(spec.scenario(), spec.pilot())
    recs = []
    for config in configs:
        pl = Pipeline(config, precision)
        res = pl.run(simr.e, simr.u, ft=simr.ft if config.estimator == "iv" else None)
        dets = {d.detector.name: ((d.onset, d.confirmation) if d.confirmed else None)
                for d in res.detections}
        m0 = int(round(spec.run_in / config.T))
        sl = slice(m0, None, DECIMATE)
        v, vnm = res.valid, res.valid_nm
        dec = {"t": simr.t[sl] - spec.run_in, "ft": simr.ft[sl], "y": simr.y[sl], "u": simr.u[sl],
               "e": simr.e[sl],
               "Ke": np.where(v, res.Ke, np.nan)[sl], "Kedot": np.where(v, res.Kedot, np.nan)[sl],
               "zeta": np.where(vnm, res.zeta, np.nan)[sl], "omega": np.where(vnm, res.omega, np.nan)[sl],
               "ke_true": simr.ke[sl], "kedot_true": simr.kedot[sl],
               "zeta_true": simr.zeta[sl], "omega_true": simr.omega[sl]}
        recs.append(RunRecord(spec=spec, run_in=spec.run_in, t_change=simr.t_change,
                              t_button=simr.t_button, T=config.T, Ke=res.Ke.copy(),
                              Kedot=res.Kedot.copy(), valid=res.valid.copy(), pipeline=dets,
                              remnant_ratio=simr.remnant_ratio, rejected=pl.rejected,
                              check=pl.check(), dec=dec,
                              sigma=res.sigma[:, :2].copy() if config.sigma else None))
    return idx, recs


_IDENTIFY = _identify


def _identify_chunk(chunk) -> List[Tuple[int, List[RunRecord]]]:
    """Worker: a chunk of jobs, simulated (``simulate_many``), then identified one by one. A replaced
    ``_identify`` (scripts patch it with a one-job function) is called per job, as before."""
    if _identify is not _IDENTIFY:
        return [_identify(job) for job in chunk]
    sims = simulate_many([(spec.scenario(), spec.pilot()) for _, spec, _, _ in chunk])
    return [_identify(job, simr) for job, simr in zip(chunk, sims)]


_pool_context = pool_context     # the studies' own pools (tools/detectability.py, fa_per_hour.py)


def identify_runs(jobs_list: Sequence[Tuple[RunSpec, Sequence[Config]]], jobs: int = 2,
                  progress: bool = True, desc: str = "runs", precision: str = "double", pool=None,
                  bar=None, executor: Optional[Executor] = None) -> List[List[RunRecord]]:
    """Simulate and identify runs (in order), each once per config of its job: per run the list
    of records, one per config; ``jobs`` worker processes (1 = in-process), each given chunks
    of runs to simulate together (:func:`_identify_chunk`), through ``executor`` (its workers
    set the chunking) or a ``multiprocessing`` ``pool``."""
    work = [(i, spec, tuple(cfgs), precision) for i, (spec, cfgs) in enumerate(jobs_list)]
    out: List[Optional[List[RunRecord]]] = [None] * len(work)
    own_bar = bar is None
    if own_bar:
        from tqdm import tqdm
        bar = tqdm(total=len(work), desc=desc, unit="run", file=sys.stderr, disable=not progress,
                   dynamic_ncols=True, leave=False)
    # equal chunks of at most CHUNK runs, a multiple of the workers: none is left alone at the end
    workers = max(1, executor.workers if executor is not None else jobs)
    n = -(-len(work) // (workers * CHUNK)) * workers if work else 0
    chunks = [work[i * len(work) // n:(i + 1) * len(work) // n] for i in range(n)]
    try:
        if executor is not None:
            it = executor.imap_unordered(_identify_chunk, chunks)
        elif pool is None and jobs <= 1:
            it = map(_identify_chunk, chunks)
        elif pool is None:
            raise ValueError("jobs > 1 needs a pool or an executor (use run_experiment or pass one)")
        else:
            it = pool.imap_unordered(_identify_chunk, chunks)
        for done in it:
            for i, rec in done:
                out[i] = rec
            bar.update(len(done))
    finally:
        if own_bar:
            bar.close()
    return out  # type: ignore[return-value]


# --- TICA reference, watch mask ---------------------------------------------------------------

def watch_mask(rec: RunRecord, detect_from: Optional[float]) -> np.ndarray:
    """Samples the detectors see: valid retrieval and at or after the detection start."""
    k0 = int(round(run_detect_from(detect_from, rec.run_in) / rec.T))
    w = rec.valid.copy()
    w[:k0] = False
    return w


def tica_centres(refs: Sequence[RunRecord], detect_from: Optional[float]) -> Dict[int, Dict[str, float]]:
    """Per participant: mean (and sd) of the valid identified Ke, Kedot over the measurement
    windows of its reference runs (samples the detectors would watch there)."""
    by: Dict[int, Dict[str, List[np.ndarray]]] = {}
    for r in refs:
        w = watch_mask(r, detect_from)
        w[:int(round(max(r.run_in, REF_FROM) / r.T))] = False   # measurement window, t >= 10 s
        d = by.setdefault(r.spec.participant.pid, {p: [] for p in DETECT_PARAMS})
        for p in DETECT_PARAMS:
            x = getattr(r, p)
            d[p].append(x[w & np.isfinite(x)])
    out = {}
    for pid, d in by.items():
        out[pid] = {}
        for p in DETECT_PARAMS:
            x = np.concatenate(d[p])
            if x.size == 0:
                raise ValueError(f"participant {pid}: no valid reference samples for {p}")
            out[pid][p] = float(np.mean(x))
            out[pid][p + "_sd"] = float(np.std(x))
    return out


# --- evaluation -------------------------------------------------------------------------------

@dataclass
class Evaluation:
    """Outcomes of one setting on the protocol runs: ``outcomes[(cond, method, param)]`` is a
    list aligned with ``records`` of that condition."""
    setting: Setting
    on: str
    outcomes: Dict[Tuple[str, str, str], List[Outcome]]
    subjective: Dict[str, List[float]]

    def table(self) -> Dict[Tuple[str, str, str], Confusion]:
        return {k: confusion(v) for k, v in self.outcomes.items()}

    def lags(self) -> Dict[Tuple[str, str, str], LagStats]:
        return {k: lag_stats([o.lag for o in v if o.kind == "TP"], self.subjective[k[0]])
                for k, v in self.outcomes.items()}

    def keys(self) -> List[Tuple[str, str, str]]:
        return list(self.outcomes.keys())


def detector_mask(rec: RunRecord, det: Detector, detect_from: Optional[float],
                  precision: str = "double") -> np.ndarray:
    """The samples ``det`` sees on ``rec``: :func:`watch_mask`, less those its gate shuts."""
    w = watch_mask(rec, detect_from)
    return (w & rec.gate(det.param, det.gate, precision)) if det.gate else w


def run_detector(rec: RunRecord, det: Detector, detect_from: Optional[float], precision: str = "double"):
    return TraceDetector(det, rec.T, precision).run(getattr(rec, det.param),
                                                    detector_mask(rec, det, detect_from, precision))


def detect_outcome(rec: RunRecord, det: Detector, detect_from: Optional[float],
                   precision: str = "double") -> Detection:
    """:func:`run_detector`'s outcome (confirmed, onset, confirmation; no per-sample centre
    and raw arrays), memoised on the record: the same detector on the same stored trace
    recurs across the settings and test sets of one command (the default setting in every
    matrix, a tuned family that several folds choose alike), and the libtvid detector is
    deterministic, so it runs once per record, detector and watch start."""
    cache = rec.__dict__.setdefault("_detect_cache", {})
    key = (tuple(getattr(det, f.name) for f in fields(det)),
           int(round(run_detect_from(detect_from, rec.run_in) / rec.T)), precision)
    hit = cache.get(key)
    if hit is None:
        hit = cache[key] = TraceDetector(det, rec.T, precision).first(
            getattr(rec, det.param), detector_mask(rec, det, detect_from, precision))
    return hit


def evaluate(records: Sequence[RunRecord], centres: Dict[int, Dict[str, float]], setting: Setting,
             detect_from: Optional[float] = DEFAULT_DETECT_FROM, on: str = "confirmation",
             precision: str = "double") -> Evaluation:
    """Score ``setting`` on every record with the libtvid detectors (TraceDetector)."""
    outcomes: Dict[Tuple[str, str, str], List[Outcome]] = {}
    subj: Dict[str, List[float]] = {}
    conds = [c for c in CONDITIONS if any(r.condition == c for r in records)]
    for c in conds:
        recs = [r for r in records if r.condition == c]
        subj[c] = [r.subjective_lag for r in recs]
        for (m, p) in setting.keys():
            lst = []
            for r in recs:
                centre = centres[r.spec.participant.pid][p] if m in FIXED_CENTRE else 0.0
                d = detect_outcome(r, setting.detector(m, p, centre), detect_from, precision)
                lst.append(score_run(d.onset_time, d.confirmation_time, r.run_in, on,
                                     r.subjective_lag))
            outcomes[(c, m, p)] = lst
    return Evaluation(setting, on, outcomes, subj)


def check_pipeline_detections(records: Sequence[RunRecord], centres, setting: Setting,
                              detect_from: Optional[float], precision: str = "double") -> Tuple[int, int]:
    """Re-run each in-pipeline detector with TraceDetector: (compared, mismatches)."""
    n = bad = 0
    for r in records:
        for name, got in r.pipeline.items():
            m, p = name.rsplit("-", 1)
            centre = centres[r.spec.participant.pid][p] if m in FIXED_CENTRE else 0.0
            d = detect_outcome(r, setting.detector(m, p, centre), detect_from, precision)
            want = (d.onset, d.confirmation) if d.confirmed else None
            n += 1
            bad += int(want != got)
    return n, bad


# --- the whole experiment ---------------------------------------------------------------------

@dataclass
class ExperimentResult:
    cohort: Cohort
    detect_from: Optional[float]
    config: Config
    centres: Dict[int, Dict[str, float]]
    refs: List[RunRecord]
    records: List[RunRecord]
    evaluations: Dict[str, Evaluation] = field(default_factory=dict)
    timings: Dict[str, float] = field(default_factory=dict)
    pipeline_check: Tuple[int, int] = (0, 0)
    on: str = "confirmation"
    precision: str = "double"
    jobs: int = 1
    estimator: str = "arx"

    @property
    def n_runs(self) -> int:
        return len(self.records) + len(self.refs)

    def evaluate(self, setting: Setting, on: Optional[str] = None) -> Evaluation:
        ev = evaluate(self.records, self.centres, setting, self.detect_from, on or self.on,
                      self.precision)
        self.evaluations[setting.name] = ev
        return ev

    def ti_false_alarms(self, setting: Setting) -> Dict[Tuple[str, str], int]:
        """Detections on the reference (no-change) runs by the methods that need no reference
        (all but TICA, TICA-REL): each is a false alarm by construction."""
        out = {}
        for (m, p) in setting.keys():
            if m in FIXED_CENTRE:
                continue
            out[(m, p)] = sum(int(detect_outcome(r, setting.detector(m, p), self.detect_from,
                                               self.precision).confirmed) for r in self.refs)
        return out


def run_experiment(cohort: Cohort, settings: Sequence[Setting] = (), jobs: int = 2,
                   detect_from: Optional[float] = DEFAULT_DETECT_FROM, on: str = "confirmation",
                   progress: bool = True, precision: str = "double",
                   estimator: str = "arx", executor: Optional[Executor] = None) -> ExperimentResult:
    """Reference runs -> TICA centres -> protocol runs (paper detectors in the pipeline) ->
    evaluation of the paper setting and of each of ``settings``."""
    return run_experiments(cohort, (estimator,), settings, jobs, detect_from, on, progress,
                           precision, executor)[estimator]


def run_experiments(cohort: Cohort, estimators: Sequence[str] = ("arx",),
                    settings: Sequence[Setting] = (), jobs: int = 2,
                    detect_from: Optional[float] = DEFAULT_DETECT_FROM, on: str = "confirmation",
                    progress: bool = True, precision: str = "double",
                    executor: Optional[Executor] = None) -> Dict[str, ExperimentResult]:
    """:func:`run_experiment` once per estimator on the same simulated runs (each run is
    simulated once and identified by every estimator; the TICA centres of each estimator come
    from its own identification of the reference runs). The runs go to ``executor`` when given
    (a Dask cluster, a pool the caller keeps), else to ``jobs`` local processes."""
    t0 = time.perf_counter()
    estimators = list(dict.fromkeys(estimators))
    bad = [e for e in estimators if e not in ESTIMATORS]
    if bad or not estimators:
        raise ValueError(f"estimators must be among {ESTIMATORS}, got {estimators}")
    bases = [identification_config(detect_from, e) for e in estimators]
    paper = paper_setting()
    refs_specs = cohort.references()
    specs = cohort.runs()
    jobs = max(1, int(jobs))

    def cfgs_for(spec: RunSpec, centres: Optional[List[Dict[int, Dict[str, float]]]]) -> List[Config]:
        df = run_detect_from(detect_from, spec.run_in)
        out = []
        for i, base in enumerate(bases):
            if centres is None:
                dets = [paper.detector("MA", p) for p in PARAMS]
            else:
                c = centres[i][spec.participant.pid]
                dets = [paper.detector(m, p, c[p] if m in FIXED_CENTRE else 0.0)
                        for m in ("MA", "TICA") for p in PARAMS]
            out.append(replace(base, detect_from=df, detectors=dets))
        return out

    from tqdm import tqdm
    bar = tqdm(total=len(refs_specs) + len(specs), desc=f"experiment (seed {cohort.seed})",
               unit="run", file=sys.stderr, disable=not progress, dynamic_ncols=True)
    ex = make_executor(jobs) if executor is None else executor
    jobs = ex.workers
    try:
        refs = identify_runs([(s, cfgs_for(s, None)) for s in refs_specs], jobs, progress,
                             precision=precision, bar=bar, executor=ex)
        centres = [tica_centres([r[i] for r in refs], detect_from) for i in range(len(bases))]
        t1 = time.perf_counter()
        records = identify_runs([(s, cfgs_for(s, centres)) for s in specs], jobs,
                                progress, precision=precision, bar=bar, executor=ex)
    finally:
        bar.close()
        if executor is None:
            ex.close()
    t2 = time.perf_counter()
    out = {}
    for i, (est, base) in enumerate(zip(estimators, bases)):
        rf, rc = [r[i] for r in refs], [r[i] for r in records]
        res = ExperimentResult(cohort, detect_from, base, centres[i], rf, rc, on=on,
                               precision=precision, jobs=jobs, estimator=est)
        res.pipeline_check = check_pipeline_detections(rc + rf, centres[i], paper, detect_from,
                                                       precision)
        res.evaluate(paper)
        for s in settings:
            res.evaluate(s)
        out[est] = res
    t3 = time.perf_counter()
    for res in out.values():
        res.timings = {"references": t1 - t0, "protocol": t2 - t1, "evaluation": t3 - t2,
                       "identify_total": t2 - t0}
    return out


# --- command line: tvid experiment --------------------------------------------------------------

def parse_detect_from(text: str) -> Optional[float]:
    """``--detect-from``: seconds from the start of every recording, or "window" (run-in)."""
    if text.strip().lower() == "window":
        return None
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"--detect-from must be seconds or 'window', got {text!r}") from None
    if not (v >= 0 and math.isfinite(v)):
        raise ValueError(f"--detect-from must be a non-negative number of seconds, got {text!r}")
    return v


def load_setting(path: str, name: Optional[str] = None) -> Setting:
    """A setting from JSON: ``tvid tune``'s tuned.json or a bare ``Setting.to_json()``."""
    import json

    with open(path, "r", encoding="utf-8") as fh:
        obj = json.load(fh)
    if isinstance(obj, dict) and "setting" in obj:
        obj = obj["setting"]
    s = Setting.from_json(obj)
    for (m, p), d in s.detectors.items():
        if (m, p) not in DETECTOR_KEYS:
            raise ValueError(f"{path}: detector {m}-{p} is not one of the experiment's "
                             f"{ALL_METHODS} x {PARAMS} or {TL_METHODS} x TL")
        # libtvid validates the hyperparameters (raises TvidError); a fixed centre is the
        # user's reference data, not part of the setting (TICA-REL refuses a zero one)
        TraceDetector(s.detector(m, p, 1.0))
    if s.innov is not None:
        try:
            InnovationDetector(s.innov)                  # libtvid validates it
        except TvidError:
            raise ValueError(f"innov: libtvid refuses it (tvid_innov_config_check: 1..{INNOV_DIRS_MAX} "
                             "directions, each finite and not zero; lambda_s, lambda_v in (0, 1); threshold "
                             "> 0; bin_len, delay_bins, v_warm and dwell >= 1, delay_bins at most "
                             "TVID_INNOV_DELAY_MAX)") from None
    if name:
        s.name = name
    if s.name == "default":
        s.name = "loaded"
    return s
