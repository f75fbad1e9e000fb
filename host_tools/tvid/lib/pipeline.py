# SPDX-License-Identifier: MIT
"""Pythonic layer over the libtvid cffi binding.

>>> import tvid
>>> r = tvid.d2c((-1.91211305, 0.92427096, 0.04427659, -0.04318238))
>>> round(r.Ke, 4), round(r.omega, 2), r.ok
(0.09, 11.25, True)
>>> res = tvid.Pipeline(tvid.Config()).run(e, u)       # numpy arrays at 100 Hz
>>> res.Kedot[res.valid], res.detections[1].confirmation_time

``precision="float"`` runs the same code built with ``tvid_real_t = float``.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import List, Optional, Sequence

import numpy as np

from tvid.lib.backend import backend
from tvid.lib.kinds import DetectorKind

PARAMS = ("Ke", "Kedot", "zeta", "omega")
ESTIMATORS = {"arx": "TVID_ESTIMATOR_ARX", "iv": "TVID_ESTIMATOR_IV"}   # Config.estimator -> C
PARAM_ENUMS = {"Ke": "TVID_PARAM_KE", "Kedot": "TVID_PARAM_KEDOT",
               "zeta": "TVID_PARAM_ZETA", "omega": "TVID_PARAM_OMEGA",
               # derived for the detectors: lead time constant TL = Kedot / Ke [s], valid where
               # the gains are and Ke > 0 (no uncertainty of its own)
               "TL": "TVID_PARAM_TL"}
DETECT_PARAMS = tuple(PARAM_ENUMS)   # what a Detector may watch: PARAMS and TL
# tvid_rls.h: the paper's update of P, or Bierman's U D U' factors (positive definite by construction)
_RLS_FORMS = {"conventional": "TVID_RLS_FORM_CONVENTIONAL", "ud": "TVID_RLS_FORM_UD"}
RLS_FORMS = tuple(_RLS_FORMS)   # what Config.rls_form may name (None: libtvid's default)
_SIDES = {"both": "TVID_SIDE_BOTH", "above": "TVID_SIDE_ABOVE", "below": "TVID_SIDE_BELOW"}
# Detector.method -> the C kind (tvid_detect.h; scale-free kinds: band delta |c|, band delta s,
# CUSUM of (p - c)/s): DetectorKind's labels
_METHODS = {k.label: k for k in DetectorKind}


def _count(value, what: str) -> int:
    v = int(value)
    if v < 0 or v > 0xFFFFFFFF:
        raise ValueError(f"{what} out of range: {value!r}")
    return v


def fill_detect_config(lib, cdet, d: "Detector", T: float) -> None:
    if d.method not in _METHODS or d.side not in _SIDES:
        raise ValueError(f"detector {d.name}: method must be one of {tuple(_METHODS)} and side one of "
                         f"{tuple(_SIDES)}, got {d.method!r}, {d.side!r}")
    cdet.kind = int(_METHODS[d.method])
    cdet.side = getattr(lib, _SIDES[d.side])
    cdet.delta = d.delta
    cdet.centre = d.centre
    cdet.threshold = d.h
    cdet.dwell = _count(int(round(d.dT / T)), "dT")
    cdet.ma_len = _count(d.n_s, "n_s")


class TvidError(ValueError):
    """A libtvid call failed; ``status`` holds the (negative) status code."""

    def __init__(self, status: int, what: str, name: str):
        super().__init__(f"{what}: {name} (status {status})")
        self.status = status


def status_name(status: int, precision: str = "double") -> str:
    ffi, lib = backend(precision)
    return ffi.string(lib.tvid_status_name(status)).decode()


@dataclass(frozen=True)
class D2C:
    """Continuous model (b0c s + b1c)/(s^2 + a1c s + a2c) and pilot parameters."""
    a1c: float
    a2c: float
    b0c: float
    b1c: float
    Ke: float
    Kedot: float
    zeta: float
    omega: float
    valid: int      # TVID_D2C_VALID_* bits: 1 model, 2 gains, 4 neuromuscular
    status: int     # 0 or the negative status code
    status_name: str

    @property
    def ok(self) -> bool:
        return self.status == 0

    @property
    def gains_valid(self) -> bool:
        """Ke and Kedot hold values (TVID_D2C_VALID_GAINS)."""
        return (self.valid & _D2C_VALID_GAINS) != 0

    @property
    def nm_valid(self) -> bool:
        """zeta and omega hold values (TVID_D2C_VALID_NM): a stable pair, a1c > 0 and a2c > 0."""
        return (self.valid & _D2C_VALID_NM) != 0

    @property
    def nm_unstable(self) -> bool:
        """The identified pair has a pole at |z| >= 1 (a2c < 0 or a1c <= 0, zeta_nm would be <= 0):
        TVID_ERR_UNSTABLE_NM. zeta and omega are then 0 and invalid; the model and Ke, Kedot
        stay valid."""
        return self.status == _ERR_UNSTABLE_NM


# The C constants (the same in both precisions), for D2C's properties.
_D2C_VALID_GAINS = backend("double")[1].TVID_D2C_VALID_GAINS
_D2C_VALID_NM = backend("double")[1].TVID_D2C_VALID_NM
_ERR_UNSTABLE_NM = backend("double")[1].TVID_ERR_UNSTABLE_NM


def d2c(theta: Sequence[float], T: float = 0.01, precision: str = "double") -> D2C:
    """Inverse ZOH of one ARX estimate theta = (a1 a2 b0 b1) at sample time T."""
    ffi, lib = backend(precision)
    th = ffi.new("tvid_real_t[4]", [float(x) for x in theta])
    out = ffi.new("tvid_d2c_t *")
    s = lib.tvid_d2c(th, T, out)
    return D2C(out.a1c, out.a2c, out.b0c, out.b1c, out.ke, out.kedot, out.zeta, out.omega,
               out.valid, s, ffi.string(lib.tvid_status_name(s)).decode())


def _enum_name(lib, table: dict, value) -> str:
    """The Python name of C enumerator ``value`` in ``table`` (Python name -> C name)."""
    return next(name for name, enum in table.items() if getattr(lib, enum) == value)


def _c_defaults():
    """The paper's settings as libtvid's tvid_pipeline_config_default() gives them: the one
    place they are written down (the Python defaults, the CLI and the benchmark read them here)."""
    ffi, lib = backend("double")
    c = ffi.new("tvid_pipeline_config_t *")
    lib.tvid_pipeline_config_default(c)
    r, T = c.rls, float(c.t_s)
    rls = {"lam": float(getattr(r, "lambda")), "theta0": tuple(float(x) for x in r.theta0),
           "p0": float(r.p0), "nk": int(r.nk), "T": T, "input_limit": float(r.input_limit),
           "t_start": round(r.start_sample * T, 9), "start_sample": int(r.start_sample)}
    pipe = {"detect_from": round(c.detect_start * T, 9), "estimator": _enum_name(lib, ESTIMATORS, c.estimator),
            "iv_boost": float(c.iv.boost_lambda), "iv_boost_samples": int(c.iv.boost_samples),
            "iv_hold": bool(c.iv.hold), "sigma": bool(c.sigma.enabled)}
    names = {lib.TVID_PARAM_KE: "Ke", lib.TVID_PARAM_KEDOT: "Kedot"}
    last = c.n_detectors - 1            # the Detector() default: the last default detector (Kedot)
    dl = c.det[last]
    det = {"delta": {names[c.det_param[i]]: float(c.det[i].delta) for i in range(c.n_detectors)},
           "dT": round(c.det[0].dwell * T, 9), "n_s": int(c.det[0].ma_len),
           "param": _enum_name(lib, PARAM_ENUMS, c.det_param[last]), "method": DetectorKind(dl.kind).label,
           "centre": float(dl.centre), "side": _enum_name(lib, _SIDES, dl.side), "h": float(dl.threshold),
           "gate": float(c.det_gate[last]),
           "params": tuple(names[c.det_param[i]] for i in range(c.n_detectors)),
           "methods": tuple(DetectorKind(c.det[i].kind).label for i in range(c.n_detectors))}
    return rls, det, pipe


# the estimator's, the Detector()'s (and the default bank's), the rest of the Config's
PAPER_RLS, PAPER_DETECTOR, PAPER_PIPELINE = _c_defaults()


def _rls_form_name(lib, form) -> str:
    return _enum_name(lib, _RLS_FORMS, form)


def default_rls_form(precision: str = "double") -> str:
    """The covariance form libtvid's default configuration selects in ``precision``
    (tvid_rls_config_default, TVID_RLS_FORM_DEFAULT in tvid_rls.h): "conventional", the paper's
    update, in double; "ud" (Bierman's factors, P positive definite by construction) in float,
    where the conventional update can leave P indefinite. What ``Config(rls_form=None)`` gets."""
    ffi, lib = backend(precision)
    c = ffi.new("tvid_rls_config_t *")
    lib.tvid_rls_config_default(c)
    return _rls_form_name(lib, c.form)


def _c_sigma_defaults():
    ffi, lib = backend("double")
    c = ffi.new("tvid_sigma_config_t *")
    lib.tvid_sigma_config_default(c)
    return {"level": float(c.level[0]),
            "watch": tuple(p for i, p in enumerate(PARAMS) if c.watch & (1 << i))}


PAPER_SIGMA = _c_sigma_defaults()
DETECTORS_MAX = int(backend("double")[1].TVID_DETECTORS_MAX)   # detectors per pipeline
MA_LEN_MAX = int(backend("double")[1].TVID_MA_LEN_MAX)       # largest Detector.n_s (ma_len)


@dataclass
class Detector:
    """One detector of the bank: a band on one parameter (paper §2.4).

    method "MA" (moving average of the trace's previous n_s valid samples),
    "TICA" (fixed centre) or "CUSUM" (Page's CUSUM of the deviation from the moving
    average: slack ``delta``, decision interval ``h``); side "both", "above" or
    "below"; dT in seconds. ``param``: "Ke", "Kedot", "zeta", "omega" or "TL" (the lead
    time constant Kedot / Ke in s, valid where Ke > 0).

    Scale-free methods (libtvid's tvid_detect.h has the equations): "MA-REL" and
    "TICA-REL" (band ``delta * |c|``: delta a fraction of the moving average, or of the
    non-zero ``centre``), "MA-SIGMA" (band ``delta * s``, s the population standard
    deviation of the same n_s samples, n_s >= 2) and "CUSUM-SIGMA" (Page's CUSUM of
    ``z = (p - c) / s``: slack ``delta`` and interval ``h`` in sigmas). Without a usable
    spread (s = 0 or at rounding level) the sigma methods have no band.

    ``gate`` (tvid_pipeline.h, ``det_gate``; 0 = off): in a :class:`Pipeline` with
    ``Config(sigma=True)``, a sample is missing for this detector unless the estimator's
    sigma of its parameter is at most ``gate`` times the parameter (TL: Ke's and Kedot's
    both). :class:`TraceDetector` takes its watch mask as given (:func:`gate_mask` builds it).
    """
    param: str = PAPER_DETECTOR["param"]
    method: str = PAPER_DETECTOR["method"]
    delta: float = PAPER_DETECTOR["delta"][PAPER_DETECTOR["param"]]
    dT: float = PAPER_DETECTOR["dT"]
    n_s: int = PAPER_DETECTOR["n_s"]
    centre: float = PAPER_DETECTOR["centre"]
    side: str = PAPER_DETECTOR["side"]
    h: float = PAPER_DETECTOR["h"]
    gate: float = PAPER_DETECTOR["gate"]

    @property
    def name(self) -> str:
        return f"{self.method}-{self.param}"

    @property
    def kind(self) -> DetectorKind:
        """``method`` as libtvid's kind (ValueError for an unknown method)."""
        return DetectorKind.from_method(self.method)


def _default_detectors() -> List[Detector]:
    return [Detector(p, m, PAPER_DETECTOR["delta"][p])
            for p, m in zip(PAPER_DETECTOR["params"], PAPER_DETECTOR["methods"])]


@dataclass
class Config:
    """Every hyperparameter of the pipeline, with the paper's defaults."""
    lam: float = PAPER_RLS["lam"]             # forgetting factor (memory 2.56 s)
    theta0: tuple = PAPER_RLS["theta0"]
    p0: float = PAPER_RLS["p0"]               # P0 = p0 I
    nk: int = PAPER_RLS["nk"]                 # input delay in samples
    t_start: float = PAPER_RLS["t_start"]     # estimation starts at this time [s]
    T: float = PAPER_RLS["T"]                 # sample time [s]
    trace_max: Optional[float] = None         # windup cap on trace(P); None: tvid_rls_trace_max_default(p0) = 4 p0
    input_limit: float = PAPER_RLS["input_limit"]  # largest accepted |e|, |u|
    # covariance update: "conventional" (the paper's) or "ud" (Bierman); None: libtvid's default for
    # the Pipeline's precision (default_rls_form: "conventional" in double, "ud" in float)
    rls_form: Optional[str] = None
    detect_from: float = PAPER_PIPELINE["detect_from"]  # detectors ignore samples before [s]
    estimator: str = PAPER_PIPELINE["estimator"]   # "arx" (the paper's RLS-ARX) | "iv" (closed-loop IV, needs ft)
    # IV tracking options (tvid_iv.h, off by default): iv_boost > 0 forgets b0, b1 with that lambda
    # while the identified vehicle changes and iv_boost_samples after; iv_hold outputs the last
    # plausible IV theta where an update leaves an implausible one (docs/ESTIMATORS.md, "IV-T").
    iv_boost: float = PAPER_PIPELINE["iv_boost"]
    iv_boost_samples: int = PAPER_PIPELINE["iv_boost_samples"]
    iv_hold: bool = PAPER_PIPELINE["iv_hold"]
    # Uncertainty (tvid_sigma.h): first-order sigma of Ke Kedot zeta omega and the converging flag,
    # off by default (the paper's path). sigma_level: converging while sigma_i > level_i |p_i|, one
    # float for all four or a dict by name; sigma_watch: the parameters that decide converging.
    sigma: bool = PAPER_PIPELINE["sigma"]
    sigma_level: object = PAPER_SIGMA["level"]
    sigma_watch: tuple = PAPER_SIGMA["watch"]
    detectors: List[Detector] = field(default_factory=_default_detectors)
    # The innovation detector (tvid_innov.h; a tvid.Innovation, None: off), and the retrieval on
    # every retrieve_every-th estimating sample only (> 1: no parameter detectors, no sigma).
    innov: Optional[object] = None
    retrieve_every: int = 1

    def with_detectors(self, *detectors: Detector) -> "Config":
        return replace(self, detectors=list(detectors))

    def samples(self, seconds: float) -> int:
        return int(round(seconds / self.T))


@dataclass
class Detection:
    """One detector's result over a run. ``onset`` and ``confirmation`` are input rows
    (counted from the pipeline's construction or reset, rejected samples included), so
    ``row * T`` is on the input's time base; times in seconds."""
    detector: Detector
    centre: np.ndarray        # band centre per sample (NaN where no band)
    raw: np.ndarray           # raw detection per sample
    confirmed: bool
    onset: Optional[int]
    confirmation: Optional[int]
    T: float

    @property
    def onset_time(self) -> Optional[float]:
        return None if self.onset is None else self.onset * self.T

    @property
    def confirmation_time(self) -> Optional[float]:
        return None if self.confirmation is None else self.confirmation * self.T


@dataclass(frozen=True)
class Verdict:
    """A confirmation of the pipeline's bank: ``source`` the stage that gave it (a detector's
    name, or "innov" for the innovation detector); rows and times as in :class:`Detection`."""
    source: str
    onset: int
    confirmation: int
    T: float

    @property
    def onset_time(self) -> float:
        return self.onset * self.T

    @property
    def confirmation_time(self) -> float:
        return self.confirmation * self.T


def detection_of(cdet, d: Detector, centre, raw, T: float) -> Detection:
    if cdet.confirmed:
        return Detection(d, centre, raw, True, int(cdet.onset), int(cdet.confirmation), T)
    return Detection(d, centre, raw, False, None, None, T)


@dataclass
class RunResult:
    """Per-sample outputs of Pipeline.run (arrays of length N)."""
    t: np.ndarray
    theta: np.ndarray          # N x 4, (a1 a2 b0 b1)
    ct: np.ndarray             # N x 4, (a1c a2c b0c b1c)
    Ke: np.ndarray
    Kedot: np.ndarray
    zeta: np.ndarray
    omega: np.ndarray
    valid: np.ndarray          # Ke/Kedot valid (estimating and retrieval gave gains)
    valid_nm: np.ndarray       # zeta/omega valid
    status: np.ndarray         # per-sample status of the step (0 or rejected code)
    detections: List[Detection]
    iv_event: np.ndarray       # "iv" estimator: tvid_iv_event_t per sample (1 = theta is the IV's); 0 with "arx"
    sigma: np.ndarray = None   # N x 4, sd of (Ke Kedot zeta omega), NaN where not computed (Config.sigma)
    converging: np.ndarray = None  # Config.sigma: not to be trusted yet (a watched sigma missing or above level)
    retrieved: np.ndarray = None   # params retrieved at this sample (else held: Config.retrieve_every > 1)
    innov_stat: np.ndarray = None  # Config.innov: the statistic T, NaN where not valid
    innov_raw: np.ndarray = None   # Config.innov: T above the threshold
    innov_detection: Optional[Verdict] = None  # Config.innov: its confirmation (source "innov")
    verdict: Optional[Verdict] = None   # the bank's first confirmation, None while there is none

    def detection(self, name: str) -> Detection:
        for d in self.detections:
            if d.detector.name == name:
                return d
        raise KeyError(name)


@dataclass(frozen=True)
class Step:
    """What one Pipeline.step returns."""
    status: int
    k: int
    estimating: bool
    theta: tuple
    params: D2C
    raw: tuple
    confirmed: tuple
    sigma: tuple = (float("nan"),) * 4   # Config.sigma: sd of Ke Kedot zeta omega, NaN where not computed
    converging: bool = False
    centre: tuple = ()                   # each detector's band centre at this sample, NaN where no band
    retrieved: bool = False              # params retrieved at this sample (else held or invalid)
    innov_stat: float = float("nan")     # Config.innov: T, NaN where not valid
    innov_raw: bool = False
    verdict: Optional[Verdict] = None    # the bank's first confirmation so far


def _fill_sigma_config(lib, cs, c: "Config") -> None:
    cs.enabled = bool(c.sigma)
    levels = c.sigma_level if isinstance(c.sigma_level, dict) else {p: c.sigma_level for p in PARAMS}
    unknown = set(levels) - set(PARAMS) or set(c.sigma_watch) - set(PARAMS)
    if unknown:
        raise ValueError(f"sigma_level / sigma_watch: unknown parameter {sorted(unknown)}, expected {PARAMS}")
    for i, p in enumerate(PARAMS):
        cs.level[i] = float(levels.get(p, PAPER_SIGMA["level"]))
    cs.watch = sum(1 << PARAMS.index(p) for p in set(c.sigma_watch))


def c_config(config: "Config", precision: str = "double"):
    """``config`` as a C ``tvid_pipeline_config_t *`` of the ``precision`` binding (what
    :class:`Pipeline` and :class:`tvid.lib.node.Node` initialise libtvid with)."""
    ffi, lib = backend(precision)
    c = config
    cfg = ffi.new("tvid_pipeline_config_t *")
    lib.tvid_pipeline_config_default(cfg)
    setattr(cfg.rls, "lambda", c.lam)  # a Python keyword, hence setattr
    for i, v in enumerate(c.theta0):
        cfg.rls.theta0[i] = v
    cfg.rls.p0 = c.p0
    # None: libtvid's cap for this p0 (as tvid_rls_config_default() pairs them)
    cfg.rls.trace_max = lib.tvid_rls_trace_max_default(c.p0) if c.trace_max is None else c.trace_max
    cfg.rls.input_limit = c.input_limit
    cfg.rls.nk = _count(c.nk, "nk")
    cfg.rls.start_sample = _count(c.samples(c.t_start), "t_start")
    if c.rls_form is not None:          # None: the form tvid_pipeline_config_default() chose
        if c.rls_form not in _RLS_FORMS:
            raise ValueError(f"rls_form must be None or one of {RLS_FORMS}, got {c.rls_form!r}")
        cfg.rls.form = getattr(lib, _RLS_FORMS[c.rls_form])
    if c.estimator not in ESTIMATORS:
        raise ValueError(f"unknown estimator {c.estimator!r}, expected one of {', '.join(ESTIMATORS)}")
    cfg.estimator = getattr(lib, ESTIMATORS[c.estimator])
    # The IV takes the model and the sample bookkeeping from cfg.rls (tvid_iv_init()); its
    # forgetting and start estimate are the RLS's here.
    setattr(cfg.iv, "lambda", c.lam)
    for i, v in enumerate(c.theta0):
        cfg.iv.theta0[i] = v
    cfg.iv.boost_lambda = float(c.iv_boost)
    cfg.iv.boost_samples = _count(c.iv_boost_samples, "iv_boost_samples")
    cfg.iv.hold = bool(c.iv_hold)
    cfg.t_s = c.T
    cfg.detect_start = _count(c.samples(c.detect_from), "detect_from")
    _fill_sigma_config(lib, cfg.sigma, c)
    if len(c.detectors) > lib.TVID_DETECTORS_MAX:
        raise ValueError(f"at most {lib.TVID_DETECTORS_MAX} detectors, got {len(c.detectors)}")
    cfg.n_detectors = len(c.detectors)
    for i, d in enumerate(c.detectors):
        if d.param not in PARAM_ENUMS:
            raise ValueError(f"detector {i}: unknown parameter {d.param!r}, expected one of {DETECT_PARAMS}")
        cfg.det_param[i] = getattr(lib, PARAM_ENUMS[d.param])
        fill_detect_config(lib, cfg.det[i], d, c.T)
        if d.gate and not c.sigma:
            raise ValueError(f"detector {i} ({d.name}): gate {d.gate:g} needs Config(sigma=True)")
        cfg.det_gate[i] = d.gate
    cfg.innov_enabled = c.innov is not None
    if c.innov is not None:   # the reference's model, start and input limit: the estimator's
        c.innov.fill(cfg.innov, cfg.rls.nk, cfg.rls.start_sample)
        cfg.innov.ref.input_limit = cfg.rls.input_limit
    cfg.retrieve_every = _count(c.retrieve_every, "retrieve_every")
    return cfg


class Pipeline:
    """The libtvid per-sample pipeline (estimator -> d2c -> detector bank)."""

    def __init__(self, config: Optional[Config] = None, precision: str = "double"):
        # A snapshot: the caller may go on changing its Config; this pipeline keeps the one
        # it was built with (the C instance holds it too).
        self._config = copy.deepcopy(config if config is not None else Config())
        self.precision = precision
        self._ffi, self._lib = backend(precision)
        self._pl = self._ffi.new("tvid_pipeline_t *")
        s = self._lib.tvid_pipeline_init(self._pl, self._c_config())
        if s != 0:
            raise TvidError(s, "invalid pipeline configuration", status_name(s, precision))
        self._start_rows()

    @property
    def config(self) -> Config:
        """A copy of the configuration this pipeline was built with."""
        return copy.deepcopy(self._config)

    def _start_rows(self) -> None:
        # The detectors count accepted samples; the caller counts input rows. Rejected rows are
        # rare, so only they are kept: detection indices come back as rows from them.
        self._rows = 0
        self._rejected: List[int] = []

    def _note_rows(self, status: np.ndarray) -> None:
        self._rejected.extend((self._rows + np.flatnonzero(status < 0)).tolist())
        self._rows += int(status.size)

    def _row(self, k: int) -> int:
        """Input row of the accepted sample with index ``k``: k plus the rejected rows before it
        (rejected row i has R[i] - i accepted samples before it, a non-decreasing sequence)."""
        r = np.asarray(self._rejected, dtype=np.int64)
        return int(k + np.searchsorted(r - np.arange(r.size), k, side="right"))

    def detection_of(self, i: int, centre, raw) -> "Detection":
        cdet, d = self._pl.det[i], self._config.detectors[i]
        if cdet.confirmed:
            return Detection(d, centre, raw, True, self._row(int(cdet.onset)),
                             self._row(int(cdet.confirmation)), self._config.T)
        return Detection(d, centre, raw, False, None, None, self._config.T)

    def _source(self, source: int) -> str:
        return "innov" if source == self._lib.TVID_VERDICT_INNOV else self._config.detectors[source].name

    def verdict(self) -> Optional[Verdict]:
        """The bank's first confirmation so far (tvid_pipeline.h, the verdict), None before it."""
        v = self._ffi.new("tvid_verdict_t *")
        self._lib.tvid_pipeline_verdict(self._pl, v)
        if not v.detected:
            return None
        return Verdict(self._source(int(v.source)), self._row(int(v.onset)), self._row(int(v.confirmation)),
                       self._config.T)

    def _innov_output(self):
        """The innovation detector's output at the last accepted sample (None without one)."""
        if self._config.innov is None:
            return None
        io = self._ffi.new("tvid_innov_output_t *")
        self._lib.tvid_pipeline_innov(self._pl, io)
        return io

    def _innov_now(self, status: int) -> tuple:
        """(T, raw) of the innovation detector at the sample just stepped: (NaN, False) where not
        valid, on a rejected sample and without one."""
        io = self._innov_output() if status >= 0 else None
        return (float(io.stat), bool(io.raw)) if io is not None and io.valid else (float("nan"), False)

    def _innov_detection(self) -> Optional[Verdict]:
        io = self._innov_output()
        if io is None or not io.detected:
            return None
        return Verdict("innov", self._row(int(io.onset)), self._row(int(io.confirmation)), self._config.T)

    def _c_config(self):
        return c_config(self._config, self.precision)

    def step(self, e: float, u: float, ft: Optional[float] = None) -> Step:
        """Process one sample; a rejected sample gives a negative status and advances nothing.
        ``ft`` (the forcing function) is validated like e and u and kept in the pipeline's
        delay line (:meth:`ft_history`); it does not change the estimate."""
        ffi, lib = self._ffi, self._lib
        o = ffi.new("tvid_pipeline_output_t *")
        if ft is None:
            s = lib.tvid_pipeline_step(self._pl, float(e), float(u), o)
        else:
            s = lib.tvid_pipeline_step_ft(self._pl, float(e), float(u), float(ft), o)
        if s < 0:
            self._rejected.append(self._rows)
        self._rows += 1
        p = o.params
        n = int(self._pl.cfg.n_detectors)
        return Step(s, o.k, bool(o.estimating), tuple(o.theta),
                    D2C(p.a1c, p.a2c, p.b0c, p.b1c, p.ke, p.kedot, p.zeta, p.omega, p.valid,
                        o.d2c_status, status_name(o.d2c_status, self.precision)),
                    tuple(bool(o.det[i].raw) for i in range(n)),
                    tuple(bool(o.det[i].confirmed) for i in range(n)),
                    tuple(float(o.sigma[i]) if o.sigma_valid & (1 << i) else float("nan") for i in range(4)),
                    bool(o.converging), tuple(o.det[i].centre if o.det[i].band_valid else np.nan for i in range(n)),
                    bool(o.retrieved), *self._innov_now(s), self.verdict())

    def detection(self, i: int) -> Detection:      # detector i so far, after step(): no per-sample arrays
        return self.detection_of(range(int(self._pl.cfg.n_detectors))[i], np.empty(0), np.empty(0, dtype=bool))

    def run(self, e, u, ft=None) -> RunResult:
        """Process whole arrays e, u (one C call); the pipeline continues from its state.
        ``ft``, the forcing function (same length), is passed to the C pipeline with every
        sample when given: validated like e and u (a bad ft rejects its sample) and kept; the
        "arx" estimate does not use it (the results equal those without it), the "iv" one
        needs it (``RunResult.iv_event`` says per sample whether theta is the IV's)."""
        e = np.ascontiguousarray(e, dtype=np.float64)
        u = np.ascontiguousarray(u, dtype=np.float64)
        if e.ndim != 1 or e.shape != u.shape:
            raise ValueError(f"e and u must be 1-D arrays of equal length, got {e.shape} and {u.shape}")
        if ft is not None:
            ft = np.ascontiguousarray(ft, dtype=np.float64)
            if ft.shape != e.shape:
                raise ValueError(f"ft must be a 1-D array as long as e and u, got {ft.shape} and {e.shape}")
        elif self._config.estimator == "iv":
            raise ValueError("the 'iv' estimator needs the forcing function: run(e, u, ft=...)")
        n, nd = e.size, int(self._pl.cfg.n_detectors)      # sized from the C instance
        ffi, lib = self._ffi, self._lib
        row0 = self._rows
        real = np.float32 if ffi.sizeof("tvid_real_t") == 4 else np.float64
        with np.errstate(over="ignore"):                   # as C's cast: out of range -> Inf
            e_r, u_r = e.astype(real, copy=False), u.astype(real, copy=False)
            ft_r = None if ft is None else ft.astype(real, copy=False)
        out = {"status": np.empty(n, dtype=np.int8), "flags": np.empty(n, dtype=np.uint8),
               "theta": np.empty((n, 4), dtype=real), "params": np.empty((n, lib.TVID_RUN_PARAMS), dtype=real),
               "params_valid": np.empty(n, dtype=np.uint8), "iv_event": np.empty(n, dtype=np.uint8),
               "sigma": np.empty((n, 4), dtype=real), "sigma_valid": np.empty(n, dtype=np.uint8),
               "det_centre": np.zeros((n, max(nd, 1)), dtype=real),   # nd 0: a column C never writes
               "det_flags": np.empty((n, max(nd, 1)), dtype=np.uint8),
               "innov_stat": np.empty(n, dtype=real), "innov_flags": np.empty(n, dtype=np.uint8)}
        c_out, ctype = ffi.new("tvid_pipeline_run_t *"), {np.dtype(np.int8): "int8_t[]", np.dtype(np.uint8): "uint8_t[]"}
        keep = [ffi.from_buffer(ctype.get(a.dtype, "tvid_real_t[]"), a) for a in out.values()]  # alive through the call
        for name, buf_ in zip(out, keep):
            setattr(c_out, name, buf_)
        buf = lambda a: ffi.NULL if a is None else ffi.from_buffer("tvid_real_t[]", a)  # noqa: E731
        s = lib.tvid_pipeline_run(self._pl, buf(e_r), buf(u_r), buf(ft_r), n, c_out)
        if s != 0:
            raise TvidError(s, "tvid_pipeline_run", status_name(s, self.precision))
        status, flags = out["status"], out["det_flags"]
        self._note_rows(status)
        params, valid = out["params"].astype(np.float64, copy=False), out["params_valid"]
        gains, nm = (valid & lib.TVID_D2C_VALID_GAINS) != 0, (valid & lib.TVID_D2C_VALID_NM) != 0
        centre = out["det_centre"].astype(np.float64, copy=False)
        dets = [self.detection_of(i, np.where((flags[:, i] & lib.TVID_RUN_BAND_VALID) != 0, centre[:, i], np.nan),
                                (flags[:, i] & lib.TVID_RUN_RAW) != 0)
                for i in range(nd)]
        t = (row0 + np.arange(n)) * self._config.T
        sig_ok = (out["sigma_valid"][:, None] & (1 << np.arange(4))) != 0
        return RunResult(t, out["theta"].astype(np.float64, copy=False), params[:, :4], params[:, 4], params[:, 5],
                         params[:, 6], params[:, 7], gains, nm, status, dets, out["iv_event"],
                         np.where(sig_ok, out["sigma"].astype(np.float64, copy=False), np.nan),
                         (out["flags"] & lib.TVID_RUN_CONVERGING) != 0, (out["flags"] & lib.TVID_RUN_RETRIEVED) != 0,
                         np.where(out["innov_flags"] & lib.TVID_RUN_INNOV_VALID,
                                  out["innov_stat"].astype(np.float64, copy=False), np.nan),
                         (out["innov_flags"] & lib.TVID_RUN_RAW) != 0, self._innov_detection(), self.verdict())

    @property
    def rejected(self) -> int:
        """Input samples rejected (NaN/Inf or beyond input_limit) since construction."""
        return int(self._pl.rls.rejected)

    def ft_history(self) -> np.ndarray:
        """The forcing function the C pipeline holds, oldest first: ft(k - held + 1) .. ft(k)
        for the last accepted sample k (empty after construction, reset, flush or a sample
        without ft; at most TVID_PIPELINE_FT_LEN = nk_max + 2 values)."""
        held = int(self._lib.tvid_pipeline_ft_held(self._pl))
        v = self._ffi.new("tvid_real_t *")
        out = np.empty(held)
        for lag in range(held):
            self._lib.tvid_pipeline_ft(self._pl, lag, v)
            out[held - 1 - lag] = v[0]
        return out

    @property
    def rls_form(self) -> str:
        """The covariance form this pipeline runs: ``Config.rls_form``, or libtvid's default for
        its precision when that is None (:func:`default_rls_form`)."""
        return _rls_form_name(self._lib, self._pl.cfg.rls.form)

    @property
    def windup_holds(self) -> int:
        """Samples at which the windup guard suspended forgetting."""
        return int(self._pl.rls.windup_holds)

    @property
    def ud_floors(self) -> int:
        """UD form: samples at which a factor D_j was raised to its floor (the smallest normal)."""
        return int(self._pl.rls.ud_floors)

    @property
    def ud_resets(self) -> int:
        """UD form: samples whose update overflowed (U, D reset to P0, theta kept)."""
        return int(self._pl.rls.ud_resets)

    @property
    def P(self) -> np.ndarray:
        """The estimator's current 4x4 covariance (either form: tvid_rls_covariance)."""
        out = self._ffi.new("tvid_real_t[4][4]")
        self._lib.tvid_rls_covariance(self._ffi.addressof(self._pl, "rls"), out)
        return np.array([[out[i][j] for j in range(4)] for i in range(4)])

    @property
    def k(self) -> int:
        return int(self._pl.rls.k)

    def check(self) -> int:
        """Run-time invariant check of every stage; 0 when all hold."""
        return int(self._lib.tvid_pipeline_check(self._pl))

    def reset(self) -> None:
        """Back to the state after construction (the row count restarts too)."""
        self._lib.tvid_pipeline_reset(self._pl)
        self._start_rows()

    def flush(self) -> None:
        """After a gap in the input: the next nk + 1 samples refill the delay line without an
        update (not estimating); theta, P and the detectors are kept."""
        self._lib.tvid_pipeline_flush(self._pl)
