# SPDX-License-Identifier: MIT
"""Synthetic participants and the paper's run protocol (docs/DESIGN.md §4, paper section 3).

A *cohort* is 8 synthetic participants drawn from one seed; each participant is a set of pilot
parameters around the published Zaal (2016) pitch values, its own adaptation lag and sigmoid
rate, remnant ratio, and a subjective-detection (button press) model. ``Cohort(seed)`` is
deterministic; another seed gives a disjoint cohort (other parameters, other noise seeds).

Spread (one draw per participant; N(mean, sd) truncated at [lo, hi] by clipping):

=====================  ===================  ==============  =====================================
quantity               distribution         range           source
=====================  ===================  ==============  =====================================
Ke before              N(0.095, 0.006)      [0.083, 0.107]  Ke 0.09-0.10
TL before [s]          N(0.43, 0.04)        [0.35, 0.51]    TL 0.43 s; Kedot = Ke TL ~ 0.041
Ke after               N(0.070, 0.005)      [0.060, 0.080]  Ke ~ 0.07
TL after [s]           N(1.10, 0.08)        [0.94, 1.26]    TL 1.0-1.2 s; Kedot ~ 0.077
tau [s]                U(0.27, 0.29)                        tau 0.27-0.29 (rounded to samples)
zeta_nm                U(0.31, 0.41)                        zeta_nm 0.31-0.41
omega_nm [rad/s]       U(10.9, 11.9)                        omega_nm 10.9-11.9
remnant ratio          U(0.05, 0.25)                        var(n)/var(u) 0.05-0.25
adaptation lag [s]     sudden N(1.5, 0.3)   [0.8, 2.5]      adapted ~1.5 s (sudden)
                       gradual N(4.8, 0.8)  [3.0, 7.0]      ... ~4.8 s (gradual) after the change
adaptation rate [1/s]  N(6.0, 1.0)          [4.0, 9.0]      sigmoid rate ~6 1/s
button delay [s]       sudden N(3.0, 0.6)   [1.8, 4.5]      see "subjective detection" below
                       gradual N(5.0, 1.0)  [3.0, 7.5]
=====================  ===================  ==============  =====================================

Per run (repetition-to-repetition variability of one participant, drawn from the run's seed):
the adaptation lag varies by N(0, 0.2) s (sudden) / N(0, 0.6) s (gradual), the button delay by
a log-normal factor exp(N(0, 0.25)); the remnant noise realisation is new in every run.

Subjective detection (button press): the participant presses ``button_lag = adaptation lag +
button delay`` after the CE change (the run's lags): one first changes one's control, then
decides that the vehicle changed and presses. Calibration, from the paper itself: the example
run of Figs. 6/7 (TV12F) has its button press "very close" to detections "at around 46 s", i.e.
about 5 s after M = 40.96 s, and the sudden change was "noted 5 s earlier on average" than the
gradual one (section 4.3). The model's means: 1.5 + 3.0 = 4.5 s (TV12F), 4.8 + 5.0 = 9.8 s
(TV12S), a 5.3 s difference.

Cohort specs (``Cohort(seed, spec=...)``; docs/PARTICIPANTS.md has sources and calibration)
    A :class:`CohortSpec` names the mix of remnant models and human-like effects the
    participants are drawn from; ``COHORT_SPECS`` holds the named ones:

    * ``"stationary"`` (``Cohort()``'s default and ``tvid tune``'s training cohort): the
      table above, remnant motor noise at the NM input through ``1/(0.2 s + 1)``, no drift, no
      lapses, remnant unchanged by the CE -- exactly the cohort of before the specs existed
      (bit-identical participants and runs).
    * ``"human-like"`` (the default of ``tvid experiment`` / ``tvid report``): the same base
      draws plus, per participant (from a separate stream, so the base parameters are those of
      the stationary cohort of the same seed, except the remnant ratio, drawn from the spec's
      range with the same random number): a remnant ratio ``U(0.40, 0.80)``, slow log-normal
      drift of Ke and Kedot (sd ``U(0, 1.1)`` per participant, band 1.0 rad/s, correlation 0.5,
      factor capped at 1.15), lapses of attention ``U(0.5, 2.0)`` per minute of 0.2-0.6 s
      (stick held or gains dropped to ``U(0, 0.5)``), a remnant intensity factor after the CE
      change ``U(1.0, 1.5)``. Remnant and drift are *calibrated* (not measured) on the
      published data set's task (``tvid.sim.dataset_task``) against issue 21's figures from
      70 human trials: identified Ke spread 0.174 (IQR 0.129-0.233), Kedot 0.270 (IQR
      0.196-0.644) (``tvid.experiment.task_spread``; docs/PARTICIPANTS.md, "Calibrated on the
      data set's task"). The lapses and the CE factor are stated assumptions.
    * ``"high-drift"`` (a stress case; the human-like cohort until issue 21): the same
      structure with a remnant ratio ``U(0.20, 0.45)``, drift sd ``U(0.35, 1.35)``, correlation
      1 (lead time constant), cap 1.5, calibrated on seed 1 against an earlier figure
      (``HUMAN_SPREAD``, identified-Ke spread 0.40, IQR/median 0.37) that mixed vehicles: on
      the data set's task it gives 1.6 times the human Ke spread (docs/PARTICIPANTS.md).

    * ``"mixed"``: the high-drift ranges, with four pilot/remnant models assigned round-robin
      (``CohortSpec.models``; two participants each of 8): ``nm/lp1/drift+lapse`` (the
      high-drift model), ``stick/lp3/drift+lapse``, ``e/lp1/drift+lapse`` and ``nm/lp1/none``
      (high-drift remnant level, no drift, no lapses). ``Participant.model`` is the label; the
      leave-one-model-out folds of ``tvid tune`` group the participants by it.

    A spec round-trips through ``CohortSpec.to_dict`` / ``from_dict`` (JSON-safe).

Protocol (paper section 3.3/3.4): per condition TV12F and TV12S, run-in 5, 10, 15 s before the
81.92 s measurement window, 3 repetitions: 8 x 3 x 3 = 72 runs per condition; plus
``n_reference`` time-invariant runs (initial CE) per participant for the TICA centres.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np

from tvid.sim import numerics
from tvid.sim.plant import LAPSE_MODES, REMNANT_AT, REMNANT_FILTERS, PilotParams, Scenario, simulate

__all__ = ["CONDITIONS", "RUN_INS", "REPETITIONS", "N_PARTICIPANTS", "Participant", "RunSpec",
           "Cohort", "CohortSpec", "COHORT_SPECS", "cohort_spec", "spread_report",
           "HUMAN_SPREAD", "SPREAD_MODES", "moving_deviation_spread", "format_spread_report",
           "parse_model", "MODEL_EFFECTS"]

CONDITIONS = ("TV12F", "TV12S")
RUN_INS = (5.0, 10.0, 15.0)
REPETITIONS = 3
N_PARTICIPANTS = 8
N_REFERENCE = 3                     # TI reference runs per participant (one per run-in level)
_COND_CODE = {"TV12F": 1, "TV12S": 2, "TI": 3}

# (mean, sd, lo, hi) of the truncated normals; (lo, hi) of the uniforms -- the table above.
SPREAD = {
    "ke_before": (0.095, 0.006, 0.083, 0.107),
    "tl_before": (0.43, 0.04, 0.35, 0.51),
    "ke_after": (0.070, 0.005, 0.060, 0.080),
    "tl_after": (1.10, 0.08, 0.94, 1.26),
    "adapt_lag_sudden": (1.5, 0.3, 0.8, 2.5),
    "adapt_lag_gradual": (4.8, 0.8, 3.0, 7.0),
    "adapt_rate": (6.0, 1.0, 4.0, 9.0),
    "button_delay_sudden": (3.0, 0.6, 1.8, 4.5),
    "button_delay_gradual": (5.0, 1.0, 3.0, 7.5),
}
UNIFORM = {"tau": (0.27, 0.29), "zeta_nm": (0.31, 0.41), "omega_nm": (10.9, 11.9),
           "remnant_ratio": (0.05, 0.25)}
RUN_JITTER = {"adapt_lag_sudden": 0.2, "adapt_lag_gradual": 0.6, "button_log_sd": 0.25}

# The calibration target of the high-drift cohort (issue "detection that holds beyond its own
# simulator"): measured by the issue's author on 60 stationary trials of a published human
# tracking data set, run through `tvid identify`: the identified Ke's deviation from its own
# 10 s moving mean has a standard deviation of 40 % of its median (median over trials), with
# IQR/median 0.37 over trials. Not re-measured here (the data set is not in this repository).
HUMAN_SPREAD = {"ke_median": 0.40, "ke_iqr_over_median": 0.37}


@dataclass(frozen=True)
class CohortSpec:
    """The mix a cohort's participants are drawn from (ranges are uniform per participant;
    model tuples are drawn from uniformly, one per participant). Off = today's cohort."""
    name: str = "stationary"
    remnant_ratio: Tuple[float, float] = UNIFORM["remnant_ratio"]
    remnant_at: Tuple[str, ...] = ("nm",)
    remnant_filter: Tuple[str, ...] = ("lp1",)
    remnant_scale_after: Tuple[float, float] = (1.0, 1.0)
    drift_sd: Tuple[float, float] = (0.0, 0.0)
    drift_band: float = 0.6                 # [rad/s]
    drift_corr: float = 0.0                 # correlation of the Ke and Kedot drifts
    drift_cap: float = math.inf             # largest drift factor exp(d) (inf: none)
    lapse_rate: Tuple[float, float] = (0.0, 0.0)   # [1/min]
    lapse_duration: Tuple[float, float] = (0.2, 0.6)   # [s], per lapse
    lapse_mode: Tuple[str, ...] = ("hold",)
    lapse_gain: Tuple[float, float] = (0.0, 0.0)
    tau_drift_sd: Tuple[float, float] = (0.0, 0.0)     # [s]
    # Pilot/remnant models assigned round-robin to the participants (participant pid gets
    # models[(pid - 1) % len(models)]), each "remnant_at/remnant_filter/effects" with effects
    # "none", "drift", "lapse" or "drift+lapse": the model overrides the random pick of
    # remnant_at / remnant_filter, and "none"/"lapse" switch the drift off, "none"/"drift" the
    # lapses. Empty (default): the random picks above, the participants of before.
    models: Tuple[str, ...] = ()

    def __post_init__(self):
        for f in fields(self):                       # lists (JSON) -> tuples (hashable)
            v = getattr(self, f.name)
            if isinstance(v, list):
                object.__setattr__(self, f.name, tuple(v))
        for k, allowed in (("remnant_at", REMNANT_AT), ("remnant_filter", REMNANT_FILTERS),
                           ("lapse_mode", LAPSE_MODES)):
            v = getattr(self, k)
            if not v or any(x not in allowed for x in v):
                raise ValueError(f"{k} must be a non-empty tuple of {allowed}, got {v!r}")
        for k in ("remnant_ratio", "remnant_scale_after", "drift_sd", "lapse_rate",
                  "lapse_duration", "lapse_gain", "tau_drift_sd"):
            lo, hi = getattr(self, k)
            if not lo <= hi:
                raise ValueError(f"{k}: need lo <= hi, got {(lo, hi)}")
        if not (0.0 <= self.remnant_ratio[0] and self.remnant_ratio[1] < 1.0):
            raise ValueError("remnant_ratio range must lie in [0, 1)")
        for m in self.models:
            parse_model(m)

    def to_dict(self) -> dict:
        """JSON-safe dict (tuples as lists); ``CohortSpec.from_dict`` reads it back."""
        return {f.name: (list(v) if isinstance(v, tuple) else v)
                for f in fields(self) for v in (getattr(self, f.name),)}

    @classmethod
    def from_dict(cls, d: dict) -> "CohortSpec":
        known = {f.name for f in fields(cls)}
        extra = set(d) - known
        if extra:
            raise ValueError(f"unknown cohort spec keys {sorted(extra)}")
        return cls(**d)


MODEL_EFFECTS = ("none", "drift", "lapse", "drift+lapse")


def parse_model(label: str) -> Tuple[str, str, str]:
    """``"at/filter/effects"`` -> (remnant_at, remnant_filter, effects), checked."""
    parts = str(label).split("/")
    if (len(parts) != 3 or parts[0] not in REMNANT_AT or parts[1] not in REMNANT_FILTERS
            or parts[2] not in MODEL_EFFECTS):
        raise ValueError(f"model {label!r}: want remnant_at/remnant_filter/effects with "
                         f"remnant_at in {REMNANT_AT}, filter in {REMNANT_FILTERS}, effects in "
                         f"{MODEL_EFFECTS}")
    return parts[0], parts[1], parts[2]


# The high-drift stress case (the human-like spec until issue 21): drift size calibrated on
# seed 1 to HUMAN_SPREAD with the trailing statistic; the other ranges are stated assumptions
# (docs/PARTICIPANTS.md "Calibration").
_HIGH_DRIFT = dict(remnant_ratio=(0.20, 0.45), remnant_scale_after=(1.0, 1.5),
                   drift_sd=(0.35, 1.35), drift_band=1.0, drift_corr=1.0, drift_cap=1.5,
                   lapse_rate=(0.5, 2.0), lapse_duration=(0.2, 0.6),
                   lapse_mode=("hold", "gain"), lapse_gain=(0.0, 0.5))

# Calibrated on the published data set's task (issue 21, section 1; tvid.sim.dataset_task,
# tvid.experiment.task_spread, docs/PARTICIPANTS.md): remnant, drift size, correlation and cap
# fitted so that the identified Ke and Kedot spreads of 5 cohorts x 72 trials match the human
# medians and quartiles; the lapses and the remnant's change with the CE are the high-drift
# spec's stated assumptions. The cap sits below the smallest gain margin (x1.31) of the loops
# the crossover-model pilots close on that task: above it a drifting pilot destabilises them.
_HUMAN_LIKE = dict(_HIGH_DRIFT, remnant_ratio=(0.40, 0.80), drift_sd=(0.0, 1.1),
                   drift_corr=0.5, drift_cap=1.15)

COHORT_SPECS: Dict[str, CohortSpec] = {
    "stationary": CohortSpec(),
    "high-drift": CohortSpec(name="high-drift", **_HIGH_DRIFT),
    # Four pilot/remnant models, two participants each (pid 1, 5: the high-drift model; 2, 6:
    # remnant at the stick through the third-order filter; 3, 7: observation noise on e; 4, 8:
    # the high-drift remnant level without drift or lapses): the cohort of `tvid tune`'s
    # leave-one-model-out generalisation matrix (its ranges left where they were, so that the
    # tuned settings and EXPERIMENT.md's matrices stand).
    "mixed": CohortSpec(name="mixed", models=("nm/lp1/drift+lapse", "stick/lp3/drift+lapse",
                                              "e/lp1/drift+lapse", "nm/lp1/none"), **_HIGH_DRIFT),
    # The high-drift cohort with Ke and Kedot drifting independently (drift_corr 0) and partly
    # together (0.5): held-out tests of the assumption drift_corr = 1 (one gain drift, lead time
    # constant), on which a detector of TL = Kedot / Ke relies. Not calibrated otherwise: the
    # Ke drift is the high-drift one, Kedot's drift has the same size.
    "high-drift-corr0": CohortSpec(name="high-drift-corr0", **{**_HIGH_DRIFT, "drift_corr": 0.0}),
    "high-drift-corr0.5": CohortSpec(name="high-drift-corr0.5", **{**_HIGH_DRIFT, "drift_corr": 0.5}),
    # Last, so that the simulator pins of the specs before it keep their places.
    "human-like": CohortSpec(name="human-like", **_HUMAN_LIKE),
}


def cohort_spec(spec: Union[str, dict, CohortSpec, None]) -> CohortSpec:
    """A CohortSpec from a name in COHORT_SPECS, a dict (``to_dict`` form) or a CohortSpec."""
    if spec is None:
        return COHORT_SPECS["stationary"]
    if isinstance(spec, CohortSpec):
        return spec
    if isinstance(spec, dict):
        return CohortSpec.from_dict(spec)
    if spec not in COHORT_SPECS:
        raise ValueError(f"cohort spec must be one of {sorted(COHORT_SPECS)}, got {spec!r}")
    return COHORT_SPECS[spec]


@dataclass(frozen=True)
class Participant:
    """One synthetic participant (all times in s)."""
    pid: int                     # 1..8 within the cohort
    cohort_seed: int
    ke_before: float
    kedot_before: float
    ke_after: float
    kedot_after: float
    tau: float
    zeta_nm: float
    omega_nm: float
    remnant_ratio: float
    adapt_lag_sudden: float
    adapt_lag_gradual: float
    adapt_rate: float
    button_delay_sudden: float
    button_delay_gradual: float
    # Remnant model and human-like effects (CohortSpec); the defaults are the stationary cohort.
    remnant_at: str = "nm"
    remnant_filter: str = "lp1"
    remnant_scale_after: float = 1.0
    drift_sd: float = 0.0
    drift_band: float = 0.6
    drift_corr: float = 0.0
    drift_cap: float = math.inf
    lapse_rate: float = 0.0
    lapse_duration: Tuple[float, float] = (0.2, 0.6)
    lapse_mode: str = "hold"
    lapse_gain: float = 0.0
    tau_drift_sd: float = 0.0
    model_label: str = ""        # the spec's model name ("" when the spec names none)

    @property
    def name(self) -> str:
        return f"P{self.pid}"

    @property
    def model(self) -> str:
        """The participant's pilot/remnant model: the spec's label, or one built from its
        remnant model and effects ("at/filter/effects")."""
        if self.model_label:
            return self.model_label
        eff = "+".join(e for e, on in (("drift", self.drift_sd > 0), ("lapse", self.lapse_rate > 0))
                       if on) or "none"
        return f"{self.remnant_at}/{self.remnant_filter}/{eff}"

    def as_dict(self) -> dict:
        return asdict(self)

    def pilot(self, condition: str, rng: Optional[np.random.Generator] = None) -> PilotParams:
        """PilotParams of one run. ``rng`` (the run's generator) draws the run-to-run jitter of
        the adaptation lag and the button delay; None gives the participant's means."""
        sudden = condition != "TV12S"
        lag = self.adapt_lag_sudden if sudden else self.adapt_lag_gradual
        delay = self.button_delay_sudden if sudden else self.button_delay_gradual
        if rng is not None:
            sd = RUN_JITTER["adapt_lag_sudden" if sudden else "adapt_lag_gradual"]
            lag = max(0.3, lag + sd * float(rng.standard_normal()))
            delay = delay * numerics.exp(RUN_JITTER["button_log_sd"] * float(rng.standard_normal()))
        return PilotParams(ke_before=self.ke_before, ke_after=self.ke_after,
                           kedot_before=self.kedot_before, kedot_after=self.kedot_after,
                           tau=self.tau, zeta_nm=self.zeta_nm, omega_nm=self.omega_nm,
                           adapt_lag=lag, adapt_rate=self.adapt_rate,
                           remnant_ratio=self.remnant_ratio, button_lag=lag + delay,
                           remnant_at=self.remnant_at, remnant_filter=self.remnant_filter,
                           remnant_scale_after=self.remnant_scale_after, drift_sd=self.drift_sd,
                           drift_band=self.drift_band, drift_corr=self.drift_corr,
                           drift_cap=self.drift_cap,
                           lapse_rate=self.lapse_rate,
                           lapse_duration=self.lapse_duration, lapse_mode=self.lapse_mode,
                           lapse_gain=self.lapse_gain, tau_drift_sd=self.tau_drift_sd)


@dataclass(frozen=True)
class RunSpec:
    """One run of the protocol: everything needed to simulate it (picklable)."""
    participant: Participant
    condition: str               # "TV12F", "TV12S" or "TI" (reference)
    run_in: float
    rep: int                     # repetition 0..2 (reference runs: index 0..n_reference-1)
    seed: int                    # noise seed (also the jitter seed)

    @property
    def key(self) -> Tuple[int, str, float, int]:
        return (self.participant.pid, self.condition, self.run_in, self.rep)

    @property
    def label(self) -> str:
        return f"{self.participant.name} {self.condition} run-in {self.run_in:g} s rep {self.rep + 1}"

    def scenario(self) -> Scenario:
        return Scenario(condition=self.condition, run_in=self.run_in, seed=self.seed)

    def pilot(self) -> PilotParams:
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 7]))
        return self.participant.pilot(self.condition, rng)


def _tnorm(rng: np.random.Generator, spec) -> float:
    mean, sd, lo, hi = spec
    return float(np.clip(mean + sd * rng.standard_normal(), lo, hi))


def _run_seed(cohort_seed: int, pid: int, condition: str, run_in: float, rep: int) -> int:
    ss = np.random.SeedSequence([cohort_seed, pid, _COND_CODE[condition], int(round(run_in * 100)),
                                 rep, 0x7E1D])
    return int(ss.generate_state(2, dtype=np.uint64)[0] >> np.uint64(1))   # 63-bit


class Cohort:
    """Eight synthetic participants and their run list, deterministic from ``seed``.

    ``Cohort(seed).runs()`` lists the 144 protocol runs (condition-major, then participant,
    run-in, repetition); ``references()`` the TI runs. ``n_participants``, ``run_ins``,
    ``repetitions`` and ``conditions`` shrink it (tests, quick looks); ``tm`` shortens the
    measurement window (tests only: the paper's scoring assumes 81.92 s). ``spec`` (a name in
    ``COHORT_SPECS``, a dict or a :class:`CohortSpec`; default "stationary", the cohort of
    before the specs; ``tvid experiment`` defaults to "human-like") names the mix of remnant
    models and human-like effects.
    """

    def __init__(self, seed: int = 1, n_participants: int = N_PARTICIPANTS,
                 run_ins: Sequence[float] = RUN_INS, repetitions: int = REPETITIONS,
                 conditions: Sequence[str] = CONDITIONS, n_reference: int = N_REFERENCE,
                 spec: Union[str, dict, CohortSpec, None] = "stationary"):
        if n_participants < 1 or repetitions < 1 or n_reference < 1 or not run_ins or not conditions:
            raise ValueError("a cohort needs at least one participant, run-in, repetition, "
                             "condition and reference run")
        for c in conditions:
            if c not in CONDITIONS:
                raise ValueError(f"condition must be one of {CONDITIONS}, got {c!r}")
        self.seed = int(seed)
        self.run_ins = tuple(float(r) for r in run_ins)
        self.repetitions = int(repetitions)
        self.conditions = tuple(conditions)
        self.n_reference = int(n_reference)
        self.spec = cohort_spec(spec)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0xC0407]))
        # human-like draws: their own stream, so the base draws are the stationary cohort's
        rng_h = np.random.default_rng(np.random.SeedSequence([self.seed, 0xC0407, 2]))
        self.participants: List[Participant] = [self._draw(rng, rng_h, i + 1)
                                                for i in range(int(n_participants))]

    def _draw(self, rng: np.random.Generator, rng_h: np.random.Generator, pid: int) -> Participant:
        # A fixed number of draws per participant, in a fixed order: participant i does not
        # depend on how many participants follow it.
        sp = self.spec
        g = {k: _tnorm(rng, v) for k, v in SPREAD.items()}
        u = {k: float(rng.uniform(*(sp.remnant_ratio if k == "remnant_ratio" else v)))
             for k, v in UNIFORM.items()}
        h = rng_h.uniform(size=8)                 # always 8 draws, used or not
        pick = lambda opts, x: opts[min(int(x * len(opts)), len(opts) - 1)]   # noqa: E731
        span = lambda rg, x: float(rg[0] + (rg[1] - rg[0]) * x)               # noqa: E731
        at, filt = pick(sp.remnant_at, h[0]), pick(sp.remnant_filter, h[1])
        drift_sd, lapse_rate = span(sp.drift_sd, h[3]), span(sp.lapse_rate, h[4])
        model = ""
        if sp.models:
            model = sp.models[(pid - 1) % len(sp.models)]
            at, filt, eff = parse_model(model)
            drift_sd = drift_sd if "drift" in eff else 0.0
            lapse_rate = lapse_rate if "lapse" in eff else 0.0
        return Participant(pid=pid, cohort_seed=self.seed,
                           ke_before=g["ke_before"], kedot_before=g["ke_before"] * g["tl_before"],
                           ke_after=g["ke_after"], kedot_after=g["ke_after"] * g["tl_after"],
                           tau=u["tau"], zeta_nm=u["zeta_nm"], omega_nm=u["omega_nm"],
                           remnant_ratio=u["remnant_ratio"],
                           adapt_lag_sudden=g["adapt_lag_sudden"],
                           adapt_lag_gradual=g["adapt_lag_gradual"], adapt_rate=g["adapt_rate"],
                           button_delay_sudden=g["button_delay_sudden"],
                           button_delay_gradual=g["button_delay_gradual"],
                           remnant_at=at, remnant_filter=filt, model_label=model,
                           remnant_scale_after=span(sp.remnant_scale_after, h[2]),
                           drift_sd=drift_sd, drift_band=float(sp.drift_band),
                           drift_corr=float(sp.drift_corr), drift_cap=float(sp.drift_cap),
                           lapse_rate=lapse_rate,
                           lapse_duration=tuple(float(x) for x in sp.lapse_duration),
                           lapse_mode=pick(sp.lapse_mode, h[5]), lapse_gain=span(sp.lapse_gain, h[6]),
                           tau_drift_sd=span(sp.tau_drift_sd, h[7]))

    def runs(self, condition: Optional[str] = None) -> List[RunSpec]:
        conds = self.conditions if condition is None else (condition,)
        return [RunSpec(p, c, r, k, _run_seed(self.seed, p.pid, c, r, k))
                for c in conds for p in self.participants for r in self.run_ins
                for k in range(self.repetitions)]

    def references(self) -> List[RunSpec]:
        """TI runs (initial CE only): run-in cycles through the levels."""
        out = []
        for p in self.participants:
            for k in range(self.n_reference):
                r = self.run_ins[k % len(self.run_ins)]
                out.append(RunSpec(p, "TI", r, k, _run_seed(self.seed, p.pid, "TI", r, k)))
        return out

    def __iter__(self) -> Iterator[Participant]:
        return iter(self.participants)

    def __len__(self) -> int:
        return len(self.participants)

    def describe(self) -> List[dict]:
        return [p.as_dict() for p in self.participants]


SPREAD_MODES = ("trailing", "centred")


def moving_deviation_spread(x: np.ndarray, window: int, valid: Optional[np.ndarray] = None,
                            mode: str = "trailing") -> float:
    """``sd(x - MA(x)) / median(x)`` over the samples of ``x`` that have a moving mean.

    ``mode="trailing"`` (default, the reconciled statistic, docs/PARTICIPANTS.md): ``MA(x)[k]``
    is the causal mean of ``x[k - window + 1 .. k]``, like the detectors' MA, and a sample
    counts only when all of its window is valid. ``"centred"``: the mean of the window centred
    on ``k`` (the statistic before the reconciliation), a window needing half its samples
    valid. Only windows inside ``x`` count; ``valid`` (bool) drops samples from the mean and
    the deviation (NaN-safe).
    """
    if mode not in SPREAD_MODES:
        raise ValueError(f"mode must be one of {SPREAD_MODES}, got {mode!r}")
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x) if valid is None else (np.asarray(valid, dtype=bool) & np.isfinite(x))
    xv = np.where(ok, x, 0.0)
    cs = np.concatenate([[0.0], np.cumsum(xv)])
    cn = np.concatenate([[0], np.cumsum(ok)])
    s = cs[window:] - cs[:-window]
    c = cn[window:] - cn[:-window]
    trailing = mode == "trailing"
    at = np.arange(len(s)) + (window - 1 if trailing else window // 2)
    use = ok[at] & (c >= (window if trailing else window // 2))
    if not use.any():
        return math.nan
    d = x[at[use]] - s[use] / c[use]
    return numerics.std(d) / float(np.median(x[ok]))


def spread_report(spec: Union[str, dict, CohortSpec, None] = "high-drift", seed: int = 1,
                  n_participants: int = N_PARTICIPANTS, n_reference: int = 8,
                  window: float = 10.0, config=None, mode: str = "trailing") -> dict:
    """Spread of identified Ke/Kedot in a cohort's time-invariant (TI reference) runs.

    Per run: the libtvid pipeline (``tvid.lib.Pipeline(config)``, default = the paper's
    settings, as ``tvid identify``) on the run's ``e``, ``u``; on the measurement window the
    statistic ``moving_deviation_spread`` of the identified Ke and Kedot (deviation from the
    ``window`` s moving mean, trailing by default: sd over median). Over the runs: the median
    and IQR/median. The high-drift cohort's calibration target (HUMAN_SPREAD, Ke): median 0.40,
    IQR/median 0.37, measured by the issue's author on 60 trials of a published human data set.
    Returns ``{"spec", "seed", "runs", "mode", "e_rms_median", "e_rms_max", "Ke", "Kedot"}``,
    each with ``median``, ``iqr_over_median`` and ``per_run``.
    """
    from tvid.lib.pipeline import Pipeline   # noqa: PLC0415 (the compiled library, only here)
    c = Cohort(seed, n_participants=n_participants, n_reference=n_reference, spec=spec)
    per: Dict[str, List[float]] = {"Ke": [], "Kedot": []}
    e_rms: List[float] = []
    for rs in c.references():
        res = simulate(rs.scenario(), rs.pilot())
        out = Pipeline(config).run(res.e, res.u)
        m = res.measurement()
        w = int(round(window * rs.scenario().fs))
        for k in per:
            per[k].append(moving_deviation_spread(getattr(out, k)[m], w, out.valid[m], mode))
        e_rms.append(math.sqrt(numerics.mean(res.e[m] * res.e[m])))
    rep = {"spec": c.spec.name, "seed": int(seed), "runs": len(per["Ke"]), "mode": mode,
           "e_rms_median": float(np.median(e_rms)), "e_rms_max": float(np.max(e_rms))}
    for k, v in per.items():
        a = np.asarray(v)
        med = float(np.nanmedian(a))
        q1, q3 = np.nanpercentile(a, [25, 75])
        rep[k] = {"median": med, "iqr_over_median": float((q3 - q1) / med), "per_run": v}
    return rep


def format_spread_report(rep: dict) -> str:
    """One line per parameter of a ``spread_report`` result."""
    lines = [f"cohort {rep['spec']!r} seed {rep['seed']}: {rep['runs']} TI runs, identified "
             f"deviation from the 10 s {rep['mode']} moving mean, sd/median (median over runs, "
             "IQR/median)"]
    for k in ("Ke", "Kedot"):
        lines.append(f"  {k:6s} median {rep[k]['median']:.3f}  IQR/median {rep[k]['iqr_over_median']:.2f}")
    lines.append(f"  (e RMS over runs: median {rep['e_rms_median']:.3f} deg, "
                 f"largest {rep['e_rms_max']:.3f} deg)")
    return "\n".join(lines)
