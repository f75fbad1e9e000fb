# SPDX-License-Identifier: MIT
"""Closed-loop plant simulator of the compensatory pitch tracking task (docs/DESIGN.md §4).

One run of a single-axis compensatory tracking task at ``fs`` = 100 Hz: a forcing function
``ft`` (Zaal 2016 pitch, shifted 10.5 s back), a time-varying controlled element (CE)
``Hc(s,t) = Kc(t)/(s^2 + wc(t) s)`` and a synthetic pilot
``Hp = (Ke + Kedot s) e^{-s tau} omega^2/(s^2 + 2 zeta omega s + omega^2)`` plus remnant.
Deterministic by seed: the same (scenario, pilot, seed) gives bit-identical arrays.
The task's fixed parts (forcing function, controlled element, the pilot's ARX map, remnant
filter, drift and lapse signals) are :mod:`tvid.sim.task`, re-exported here; this module puts
them together into a run and drives the closed-loop C kernel.

Quick start::

    from tvid.sim import Scenario, PilotParams, simulate
    sc = Scenario(condition="TV12F", run_in=5.0, seed=1)
    res = simulate(sc, PilotParams.default("TV12F"))
    res.e, res.u            # what the identifier sees (deg, stick units)
    res.theta_true          # (N, 4) exact ARX coefficients (a1 a2 b0 b1) of the pilot per sample
    res.to_csv("run.csv")   # t,ft,e,u,y,ke_true,kedot_true,zeta_true,omega_true

Time base and conditions
    ``t[k] = k / fs``, ``k = 0 .. N-1``, ``N = round((run_in + tm) * fs)``. The measurement window
    is ``[run_in, run_in + tm)``; the forcing function is indexed by measurement-window time,
    ``ft[k] = forcing_function(t[k] - run_in)`` (it is periodic in ``tm``, so the run-in is the
    tail of the previous period and the CE change always meets the same part of ``ft``).
    The CE changes at ``t_change = run_in + m`` (``Kc: 90 -> 30``, ``wc: 6 -> 0.2 rad/s``,
    sigmoid rate ``G`` = 100 s^-1 for "TV12F", 0.5 s^-1 for "TV12S"). "TI" keeps
    ``Kc = 90, wc = 6``; the pilot then keeps its "before" parameters, ``t_change`` is still the
    nominal ``run_in + m`` (for uniform scoring) and ``t_button`` is NaN (nothing to notice).

Loop order at sample k (explicit, because the pilot acts on e no later than k - nk_true)::

    e(k) = ft(k) - y(k)
    u(k) = -a1(k) u(k-1) - a2(k) u(k-2) + b0(k) e(k-nk) + b1(k) e(k-nk-1)
           + c0 n_in(k-1) + c1 n_in(k-2)          remnant_at = "nm"   (default)
    u(k) = u_p(k) + n_in(k)                       remnant_at = "stick", u_p = the ARX part alone
    CE state advanced from k to k+1 with u(k) held (ZOH) and Kc(t_k), wc(t_k) frozen.

Controlled element
    Exact ZOH of the state ``(y, ydot)``, ``ydot' = -wc ydot + Kc u``, closed form per sample
    (``exp(-wc T)`` and its phi-functions; series near ``wc T = 0``), computed up front.
    Identical to ``scipy.signal.cont2discrete(..., method='zoh')`` / ``lsim(interp=False)``.

Synthetic pilot (the important convention)
    At each sample the pilot's coefficients are the exact ZOH discretisation (``pilot_theta``)
    of ``(Kedot s + Ke) omega^2/(s^2 + 2 zeta omega s + omega^2)`` at the parameter values of
    that sample, numerator ``b0 z + b1`` over ``z^2 + a1 z + a2``; the input is ``e`` delayed by
    ``d = round(tau * fs)`` samples. With the one-sample ZOH lag this is exactly an
    ARX(2, 2, nk_true) process with ``nk_true = d + 1`` and time-varying ``theta_true[k]``:
    ``u_p(k) = -a1 u_p(k-1) - a2 u_p(k-2) + b0 e(k-nk_true) + b1 e(k-nk_true-1)``.
    For ``tau = 0.27`` (``nk_true = 28`` = the identifier's ``nk``), constant parameters and no
    remnant, ``u`` satisfies the identifier's model exactly (to rounding). The published
    ``tau = 0.28`` gives ``nk_true = 29``: a one-sample mismatch with ``nk = 28``, as in the paper.
    **Delay rounding:** ``tau`` that is not a multiple of ``T`` is rounded to the nearest sample
    (no fractional delay); ``SimResult.nk_true`` and ``SimResult.tau`` report what was used.
    Time variation is "frozen-coefficient": ``theta_true[k]`` is what generated ``u_p(k)``, so it
    is exact ground truth at every sample, not only in constant-parameter runs. Only ``Ke`` and
    ``Kedot`` adapt (sigmoid, rate ``adapt_rate``, centred at ``t_change + adapt_lag``);
    ``tau``, ``zeta_nm``, ``omega_nm`` are constant (the paper found no consistent NM adaptation).
    Initial conditions: all states and all past ``e``, ``u`` are zero at ``t = 0``.

Remnant
    ``n_in = Kn * w_f`` with ``w`` standard white noise (numpy ``default_rng(seed)``) through
    ``1/(0.2 s + 1)`` discretised by ZOH (noise sample held over each period:
    ``w_f(k) = p w_f(k-1) + (1 - p) w(k)``, ``p = exp(-T/0.2)``), started from its stationary
    distribution (``w_f(0) = w(0) sqrt((1-p)/(1+p))``) so there is no start-up transient.
    Injection point ``PilotParams.remnant_at``:

    * ``"nm"`` (default): motor noise at the neuromuscular input. ``n_in`` is held and passes
      through ``omega^2/(s^2 + 2 zeta omega s + omega^2)`` like the pilot's own command, i.e.
      ``c0 n_in(k-1) + c1 n_in(k-2)`` enters the pilot's ARX recursion, ``(c0, c1)`` = ``(b0, b1)``
      of ``pilot_theta(1, 0, zeta, omega)``. Why the default: with remnant at the stick, its
      high-frequency power (not NM-filtered) dominates the one-step-ahead prediction at 100 Hz
      and the equation-error ARX fit collapses onto the remnant filter's pole (zeta_nm ~3.5,
      omega_nm ~32 rad/s already at r = 0.05), unlike identifications from human data; the
      human remnant is mostly motor noise, which passes through the NM system. Injected at the
      NM input the bias is moderate (r = 0.15: Ke -1 %, Kedot -11 %, zeta -49 %, omega -19 %).
    * ``"stick"``: ``n_in`` added at the stick after the pilot's linear dynamics.

    **Ratio**, both modes: ``r = var(n)/var(u)`` over the measurement window ``t >= run_in``
    (variances about the mean), where ``n = SimResult.n`` is the remnant's total contribution to
    the stick (closed-loop response included), i.e. the part of ``u`` not caused by ``ft``.
    **Scaling is analytic, not iterative:** the closed loop is linear in (ft, w_f), so the run is
    simulated once with ``ft`` alone and once with the unit remnant alone (both in the same
    per-sample loop), giving ``u = u_f + Kn u_n1``; ``Kn`` is the positive root of the quadratic
    ``Kn^2 var(u_n1) = r var(u_f + Kn u_n1)`` (it exists for every r in [0, 1)) and all signals
    are the superposition ``x = x_f + Kn x_n1``, so the ratio is met exactly (to rounding).
    ``remnant_ratio = 0`` gives a noise-free run (one loop only; both modes identical).
    ``theta_true`` is the pilot's deterministic part in both modes: the ARX residual of ``u`` is
    ``c0 n_in(k-1) + c1 n_in(k-2)`` ("nm") or ``n_in`` ("stick").

Remnant models (``PilotParams.remnant_at`` x ``remnant_filter``; all meet the ratio exactly)
    The white noise ``w`` is always the same ``default_rng(seed)`` draws; the filter shapes it,
    the injection point decides where it enters; ``Kn`` is then solved as above.

    * ``remnant_filter="lp1"`` (default): ``1/(0.2 s + 1)`` as above (docs/DESIGN.md §4).
    * ``remnant_filter="lp3"``: ``w^3/(s + w)^3``, ``w = REMNANT_LP3_OMEGA = 12.7`` rad/s, exact
      ZOH (``remnant_lp3_zoh``, noise held over each period), started stationary by a 3 s
      burn-in from its own stream. Source: a third-order low-pass with a break at 12.7 rad/s is
      the remnant filter of the TU Delft multimodal pilot-model papers (Zaal, Pool, Mulder,
      van Paassen et al., J. Guidance, Control, and Dynamics, 2009); **not verified here** (no
      access to the papers' text): the triple-real-pole form is this simulator's assumption.
    * ``remnant_at="nm"`` (motor noise) / ``"stick"``: as above. ``remnant_at="e"``: observation
      noise, the pilot acts on ``e + n_in`` (through its delay, lead and NM dynamics), adding
      ``b0 n_in(k-nk) + b1 n_in(k-nk-1)`` to the recursion; the identifier still sees the true
      ``e``. Motor and observation noise as the two remnant sources: Levison, Baron & Kleinman,
      "A model for human controller remnant", IEEE Trans. Man-Machine Systems 10(4), 1969.
    * ``remnant_scale_after``: the remnant input is multiplied by
      ``sigmoid(t, 1, remnant_scale_after, G, t_change)`` (the CE's own transition) before
      injection, so its intensity changes with the controlled element; ``remnant_ratio`` is
      still met exactly over the whole measurement window (the ratio before and after the
      change then differ). TI runs have no change, hence no scaling. Assumption (size not
      measured): remnant grows for the harder, integrator-like CE after the change.

Human-like effects (off by default; each from its own random stream)
    New streams are ``default_rng(SeedSequence([seed, 0x5EED7, tag]))`` (tags: drift Ke 1,
    drift Kedot 2, lapses 3, lp3 burn-in 4), so enabling one effect changes neither the remnant
    noise nor another effect's realisation, and defaults stay bit-identical.

    * Slow drift (``drift_sd``, ``drift_band``): ``Ke(t) = Ke_sched(t) exp(d1(t))``,
      ``Kedot(t) = Kedot_sched(t) exp(d2(t))``, ``d1``, ``d2`` independent zero-mean Gaussian
      processes with a flat spectrum on ``0 < w <= drift_band`` rad/s and none above
      (``band_limited_drift``: one irfft over the run), scaled to sample sd ``drift_sd``
      exactly; ``drift_corr`` = c mixes a common part, ``d2 = c d1 + sqrt(1 - c^2) d2'``
      (rescaled to ``drift_sd``; c = 1: one gain drift, lead time ``Kedot/Ke`` constant);
      ``drift_cap``: the factors ``exp(d)`` are clipped at ``drift_cap`` (default inf = none;
      clipping adds content above the band). Why a cap: the TI loop's frozen poles leave the
      unit circle near gain x1.8 (x1.5: radius 0.997), and a human does not destabilise it. ``theta_true`` and the ``ke``/``kedot`` traces include the drift sample by sample
      (frozen coefficient), so the ground truth stays exact. Assumption: the size and band are
      calibrated (tvid.sim.cohort "human-like", "high-drift", docs/PARTICIPANTS.md), not measured drift.
    * Lapses of attention (``lapse_rate`` per attentive minute, Poisson; durations
      ``U(lapse_duration)`` s; ``lapse_mask``): ``lapse_mode="hold"`` holds the stick,
      ``u(k) = u(k-1)``, i.e. ``theta_true = (-1, 0, 0, 0)``, ``ke = kedot = 0`` and no remnant
      during the lapse (the pilot resumes from the held stick at rest); ``"gain"`` scales Ke and
      Kedot by ``lapse_gain`` during the lapse. ``SimResult.lapse`` marks the samples.
      Assumption: rate and durations are stated, not measured.
    * Delay drift (``tau_drift_sd`` [s]): ``tau(t) = tau + tau_drift_sd d3(t)``, ``d3`` a third
      band-limited process (unit sd, ``drift_band``), rounded per sample to whole samples
      (>= 0); the pilot acts on ``e(k - nk_k)``, ``nk_k = round(tau[k] fs) + 1``.
      ``SimResult.tau`` is the per-sample delay used; ``nk_true`` stays the nominal
      ``round(tau fs) + 1``. The loop reads the delay per sample in every run (constant
      without delay drift). Assumption, size not measured.

Subjective detection
    ``t_button = t_change + button_lag`` (deterministic; defaults 2.0 s sudden, 6.0 s gradual).

Units: time s, frequencies rad/s, ``ft``, ``e``, ``y`` in degrees, ``u`` in stick units such that
``Kc`` maps it to degrees. Default pilot (remnant 0.15 at the NM input), measurement window,
mean of 8 seeds: e RMS 0.65 (TI), 0.69 (TV12S), 0.73 deg (TV12F); u RMS 0.080 (TI), 0.130
(TV12S), 0.135 (TV12F); ft RMS 1.5 deg.

The same bits on every machine: everything that feeds a result is computed by
``tvid.sim.numerics`` (the C kernels of host_tools/simcore: the closed loop, the forcing
function, the schedules, the ZOH coefficients, the remnant filters, the drift's Fourier sum, the
sums) or by numpy's element-wise ``+ - * /``, ``sqrt``, comparisons and random generators; none
of numpy's vectorised transcendental functions or reductions, whose last bits follow the CPU's
vector extensions (numerics.py says why). What still depends on the environment is numpy's
version (its random streams): host_tools/constraints.txt locks it.

Performance: the 168 runs of a mixed cohort take 0.24 of the time of the Python loops this
replaced (2.6 against 10.7 s, median of 3 alternating, one process, loaded 2-core machine).

CSV: ``SimResult.to_csv`` writes one header row and comma-separated ``%.17g`` values (exact
round trip); ``from_csv`` reads it back into a dict of float64 arrays keyed by column name.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Tuple, Union

import numpy as np

from tvid.sim import numerics, task
from tvid.sim.task import (  # noqa: F401 (re-exported: the task is part of the plant's API)
    CONDITIONS, FF_A, FF_N, FF_PHI, FF_SHIFT, G_FAST, G_SLOW, KC_AFTER, KC_BEFORE, LAPSE_MODES,
    REMNANT_AT, REMNANT_FILTERS, REMNANT_LP3_OMEGA, REMNANT_TAU, TM, WC_AFTER, WC_BEFORE, WM,
    band_limited_drift, ce_coefficients, ce_matrices, forcing_function, lapse_mask, pilot_theta,
    remnant_lp3_zoh, sigmoid)

__all__ = task.__all__ + [
    "PilotParams", "Scenario", "SimResult", "simulate", "simulate_many", "simulate_task",
    "from_csv",
]

ArrayLike = Union[float, np.ndarray]

# Tags of the random streams added after the remnant's own default_rng(seed): each is
# default_rng(SeedSequence([seed, _STREAM, tag])), so none perturbs the remnant noise or another.
_STREAM = 0x5EED7
_TAG_DRIFT_KE, _TAG_DRIFT_KEDOT, _TAG_LAPSE, _TAG_LP3_BURN, _TAG_DRIFT_TAU = 1, 2, 3, 4, 5


@functools.lru_cache(maxsize=16)
def _forcing_grid(n_s: int, fs: float, run_in: float) -> np.ndarray:
    ft = forcing_function(np.arange(n_s, dtype=np.float64) / fs - run_in)
    ft.flags.writeable = False
    return ft


def _forcing_on_grid(n_s: int, fs: float, run_in: float) -> np.ndarray:
    """``forcing_function(t - run_in)`` on the run's sample grid, a copy of the few grids the
    protocol uses (its run-ins), computed once each."""
    return _forcing_grid(n_s, fs, run_in).copy()


@dataclass
class PilotParams:
    """Synthetic pilot. Field defaults are the published sudden-condition values (Zaal 2016).

    ``ke``/``kedot`` go from ``*_before`` to ``*_after`` by a sigmoid of rate ``adapt_rate``
    [1/s] centred at ``t_change + adapt_lag`` [s]; ``tau`` [s] (rounded to whole samples),
    ``zeta_nm`` [-], ``omega_nm`` [rad/s] are constant. ``remnant_ratio`` = var(u_n)/var(u) over
    the measurement window, ``u_n`` the part of ``u`` caused by the remnant (0 = no remnant).
    ``remnant_at``: "nm" (motor noise at the neuromuscular input, default) or "stick" (added
    after the pilot dynamics) or "e" (observation noise on the perceived error).
    ``button_lag`` [s]: button press after t_change.

    Human-like effects (module docstring, "Human-like effects"; all off by default):
    ``remnant_filter`` "lp1" (``1/(0.2 s + 1)``, default) or "lp3" (``w^3/(s + w)^3``,
    ``w = 12.7`` rad/s); ``remnant_scale_after``: remnant intensity factor after the CE change
    (follows the CE sigmoid; 1 = unchanged); ``drift_sd`` / ``drift_band`` [rad/s] /
    ``drift_corr``: slow log-normal drift of Ke and Kedot (sd of ``ln(K/K_nominal)``;
    band-limited to ``drift_band``; correlation of the two); ``lapse_rate`` [1/min], ``lapse_duration`` (lo, hi) [s], ``lapse_mode``
    "hold" | "gain", ``lapse_gain``: lapses of attention.
    """
    ke_before: float = 0.09
    ke_after: float = 0.07
    kedot_before: float = 0.036
    kedot_after: float = 0.08
    tau: float = 0.28
    zeta_nm: float = 0.35
    omega_nm: float = 11.25
    adapt_lag: float = 1.5
    adapt_rate: float = 6.0
    remnant_ratio: float = 0.15
    button_lag: float = 2.0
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

    @classmethod
    def default(cls, condition: str = "TV12F", **overrides) -> "PilotParams":
        """Published pilot with the lags of ``condition``: sudden (TV12F, TI) adapt 1.5 s /
        button 2.0 s, gradual (TV12S) adapt 4.8 s / button 6.0 s. Keywords override fields."""
        _check_condition(condition)
        base = cls(adapt_lag=4.8, button_lag=6.0) if condition == "TV12S" else cls()
        return replace(base, **overrides)

    @classmethod
    def constant(cls, ke: float = 0.09, kedot: float = 0.036, tau: float = 0.27,
                 zeta_nm: float = 0.35, omega_nm: float = 11.25, remnant_ratio: float = 0.0,
                 button_lag: float = 2.0, remnant_at: str = "nm", **effects) -> "PilotParams":
        """Non-adapting pilot (before == after). Defaults: the test vector of docs/DESIGN.md §3.4 with
        ``tau = 0.27`` (``nk_true = 28``) and no remnant, i.e. an exact ARX(2,2,28) process.
        ``effects``: further fields (remnant model, drift, lapses)."""
        return cls(ke_before=ke, ke_after=ke, kedot_before=kedot, kedot_after=kedot, tau=tau,
                   zeta_nm=zeta_nm, omega_nm=omega_nm, remnant_ratio=remnant_ratio,
                   button_lag=button_lag, remnant_at=remnant_at, **effects)

    @property
    def adapts(self) -> bool:
        return self.ke_before != self.ke_after or self.kedot_before != self.kedot_after


@dataclass
class Scenario:
    """One run: ``condition`` "TV12F" | "TV12S" | "TI"; times in s; CE change at run_in + m."""
    condition: str = "TV12F"
    run_in: float = 0.0
    tm: float = TM
    m: float = TM / 2.0
    fs: float = 100.0
    seed: int = 0

    @property
    def g(self) -> Optional[float]:
        """CE sigmoid rate [1/s], None for the time-invariant condition."""
        return CONDITIONS[_check_condition(self.condition)]

    @property
    def n_samples(self) -> int:
        return int(round((self.run_in + self.tm) * self.fs))

    @property
    def t_change(self) -> float:
        return self.run_in + self.m


@dataclass
class SimResult:
    """Arrays have length N (float64). ``*_true`` traces are the pilot's parameters per sample.

    ``theta_true[k]`` = (a1 a2 b0 b1) that generated the linear pilot output at sample k with
    delay ``nk_true`` (see module docstring). ``n_in`` = the remnant at its injection point
    (``Kn w_f``: NM input or stick, per ``pilot.remnant_at``); ``n`` = its total contribution to
    the stick, closed-loop response included (``u - n`` is the response to ``ft`` alone).
    ``remnant_gain`` = Kn, ``remnant_ratio`` = var(n)/var(u) achieved on t >= run_in.
    ``lapse[k]`` is True inside a lapse of attention (all False without lapses).
    """
    t: np.ndarray
    ft: np.ndarray
    e: np.ndarray
    u: np.ndarray
    y: np.ndarray
    n: np.ndarray
    n_in: np.ndarray
    ke: np.ndarray
    kedot: np.ndarray
    zeta: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    kc: np.ndarray
    wc: np.ndarray
    theta_true: np.ndarray
    nk_true: int
    t_change: float
    t_button: float
    remnant_gain: float
    remnant_ratio: float
    scenario: Scenario = field(repr=False)
    pilot: PilotParams = field(repr=False)
    lapse: Optional[np.ndarray] = field(default=None, repr=False)   # bool per sample: in a lapse

    CSV_COLUMNS = ("t", "ft", "e", "u", "y", "ke_true", "kedot_true", "zeta_true", "omega_true")

    def to_csv(self, path) -> None:
        """Write ``t,ft,e,u,y,ke_true,kedot_true,zeta_true,omega_true``: one header row, then
        comma-separated ``%.17g`` values (bit-exact round trip; read back with ``from_csv``)."""
        data = np.column_stack([self.t, self.ft, self.e, self.u, self.y,
                                self.ke, self.kedot, self.zeta, self.omega])
        np.savetxt(path, data, delimiter=",", fmt="%.17g",
                   header=",".join(self.CSV_COLUMNS), comments="")

    def measurement(self) -> slice:
        """Slice of the samples in the measurement window ``t >= run_in``."""
        return slice(int(round(self.scenario.run_in * self.scenario.fs)), len(self.t))


def from_csv(path) -> Dict[str, np.ndarray]:
    """Read a file written by ``SimResult.to_csv`` (or any one-header-row numeric CSV)."""
    with open(path, "r", encoding="ascii") as fh:
        names = fh.readline().strip().split(",")
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    return {name: data[:, i].copy() for i, name in enumerate(names)}


def _check_condition(condition: str) -> str:
    if condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {sorted(CONDITIONS)}, got {condition!r}")
    return condition


@dataclass
class _Run:
    """One run prepared for the loop (``_prepare``): the loop's inputs, and what ``_finish``
    needs besides the loop's outputs (``fields``: the SimResult fields known before the loop)."""
    ft: np.ndarray
    theta: np.ndarray
    ce: Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]   # (E, g, h1, h2)
    delay: np.ndarray          # nk_k per sample (int64; constant nk without tau drift)
    inj: Optional[np.ndarray]  # the unit remnant's term in channel n's recursion; None: no remnant
    w_f: Optional[np.ndarray]
    r: float
    meas: slice
    fields: dict


def _loop(run: _Run):
    """The closed loop of both superposed channels (the C kernel ``tvsim_closed_loop``):
    channel f, driven by the forcing function, and channel n, by the unit remnant alone."""
    chf = numerics.closed_loop(run.ft, None, run.theta, run.ce, run.delay)
    chn = None if run.inj is None else numerics.closed_loop(None, run.inj, run.theta, run.ce,
                                                            run.delay)
    return chf, chn


def _remnant_gain(uf: np.ndarray, un: np.ndarray, r: float) -> float:
    """Positive root K of  K^2 var(un) = r var(uf + K un)  (variances about the mean).

    ``(1 - r) vn K^2 - 2 r c K - r vf = 0`` with ``vn = var(un) > 0``: for 0 <= r < 1 the
    roots have opposite signs (or K = 0 at r = 0), so the positive one always exists.
    """
    uf = uf - numerics.mean(uf)
    un = un - numerics.mean(un)
    vf, vn, c = numerics.dot(uf, uf), numerics.dot(un, un), numerics.dot(uf, un)
    qa = (1.0 - r) * vn
    if not qa > 0.0:
        raise ValueError(f"remnant_ratio {r}: the remnant channel has no variance on the "
                         "measurement window")
    sq = math.sqrt((r * c) ** 2 + qa * r * vf)
    # the two algebraically equal forms of the positive root, each free of cancellation on its side
    return float((r * c + sq) / qa if r * c >= 0.0 else r * vf / (sq - r * c))


def simulate(scenario: Scenario, pilot: PilotParams, seed: Optional[int] = None) -> SimResult:
    """Simulate one closed-loop run; ``seed`` (if given) overrides ``scenario.seed``."""
    run = _prepare(scenario, pilot, seed)
    return _finish(run, *_loop(run))


def simulate_task(scenario: Scenario, pilot: PilotParams, ft: np.ndarray, kc: float, wc: float,
                  seed: Optional[int] = None) -> SimResult:
    """``simulate`` of a time-invariant ``scenario`` on another task: the error is taken from
    ``ft`` (one value per sample) instead of the forcing function, and the controlled element
    is ``kc/(s^2 + wc s)`` throughout. The same pilot, effects, remnant scaling and closed-loop
    kernel as ``simulate`` (tvid.sim.dataset_task drives the data set's disturbance task with
    it); ``SimResult.ft``, ``kc`` and ``wc`` report what was used."""
    if scenario.condition != "TI":
        raise ValueError("simulate_task runs a time-invariant scenario (condition 'TI')")
    run = _prepare(scenario, pilot, seed)
    ft = np.array(ft, dtype=np.float64)
    if ft.shape != run.ft.shape:
        raise ValueError(f"ft needs {run.ft.shape[0]} samples, got {ft.shape}")
    kca, wca = np.full(len(ft), float(kc)), np.full(len(ft), float(wc))
    run = replace(run, ft=ft, ce=ce_coefficients(kca, wca, 1.0 / float(scenario.fs)),
                  fields={**run.fields, "ft": ft, "kc": kca, "wc": wca})
    return _finish(run, *_loop(run))


def simulate_many(runs) -> List[SimResult]:
    """``[simulate(*run) for run in runs]``, each run ``(scenario, pilot[, seed])``."""
    return [simulate(*run) for run in runs]


def _prepare(scenario: Scenario, pilot: PilotParams, seed: Optional[int] = None) -> _Run:
    """Everything of ``simulate`` before the loop: validation, schedules, pilot coefficients,
    CE coefficients, remnant."""
    g_rate = scenario.g                                   # also validates the condition
    if not scenario.fs > 0 or not scenario.tm > 0 or scenario.run_in < 0:
        raise ValueError("need fs > 0, tm > 0, run_in >= 0")
    if not pilot.tau >= 0 or not pilot.omega_nm > 0 or not pilot.zeta_nm >= 0:
        raise ValueError("need tau >= 0, omega_nm > 0, zeta_nm >= 0")
    if not 0.0 <= pilot.remnant_ratio < 1.0:
        raise ValueError("remnant_ratio must be in [0, 1)")
    if pilot.remnant_at not in REMNANT_AT:
        raise ValueError(f"remnant_at must be one of {REMNANT_AT}, got {pilot.remnant_at!r}")
    if pilot.remnant_filter not in REMNANT_FILTERS:
        raise ValueError(f"remnant_filter must be one of {REMNANT_FILTERS}, got {pilot.remnant_filter!r}")
    if pilot.lapse_mode not in LAPSE_MODES:
        raise ValueError(f"lapse_mode must be one of {LAPSE_MODES}, got {pilot.lapse_mode!r}")
    if not (pilot.remnant_scale_after > 0 and pilot.drift_sd >= 0 and pilot.drift_band > 0
            and pilot.lapse_rate >= 0 and 0 < pilot.lapse_duration[0] <= pilot.lapse_duration[1]
            and pilot.lapse_gain >= 0 and -1.0 <= pilot.drift_corr <= 1.0
            and pilot.tau_drift_sd >= 0 and pilot.drift_cap > 1.0):
        raise ValueError("need remnant_scale_after > 0, drift_sd >= 0, drift_band > 0, "
                         "lapse_rate >= 0, 0 < lapse_duration[0] <= lapse_duration[1], lapse_gain >= 0, "
                         "-1 <= drift_corr <= 1")
    fs = float(scenario.fs)
    T = 1.0 / fs
    n_s = scenario.n_samples
    t = np.arange(n_s, dtype=np.float64) / fs
    t_change = scenario.t_change
    ft = _forcing_on_grid(n_s, fs, float(scenario.run_in))

    # Schedules (CE and pilot), all evaluated at the sample instants.
    if g_rate is None:
        kc = np.full(n_s, KC_BEFORE)
        wc = np.full(n_s, WC_BEFORE)
        ke = np.full(n_s, float(pilot.ke_before))
        kedot = np.full(n_s, float(pilot.kedot_before))
        t_button = math.nan
    else:
        kc = sigmoid(t, KC_BEFORE, KC_AFTER, g_rate, t_change)
        wc = sigmoid(t, WC_BEFORE, WC_AFTER, g_rate, t_change)
        t_mid = t_change + pilot.adapt_lag
        ke = sigmoid(t, pilot.ke_before, pilot.ke_after, pilot.adapt_rate, t_mid)
        kedot = sigmoid(t, pilot.kedot_before, pilot.kedot_after, pilot.adapt_rate, t_mid)
        t_button = t_change + pilot.button_lag
    zeta = np.full(n_s, float(pilot.zeta_nm))
    omega = np.full(n_s, float(pilot.omega_nm))
    d = int(round(pilot.tau * fs))                        # delay rounded to whole samples
    nk = d + 1                                            # + the ZOH's one-sample lag
    tau = np.full(n_s, d * T)
    nk_k = None                                           # per-sample delay (tau drift only)

    seed_used = int(scenario.seed if seed is None else seed)

    def stream(tag: int) -> np.random.Generator:           # separate from the remnant's rng
        return np.random.default_rng(np.random.SeedSequence([seed_used, _STREAM, tag]))

    if pilot.drift_sd > 0.0:                              # slow log-normal drift of Ke, Kedot
        d1 = band_limited_drift(n_s, fs, pilot.drift_sd, pilot.drift_band, stream(_TAG_DRIFT_KE))
        d2 = band_limited_drift(n_s, fs, pilot.drift_sd, pilot.drift_band, stream(_TAG_DRIFT_KEDOT))
        c = float(pilot.drift_corr)
        if c != 0.0:                                      # a common (gain) part, same band
            d2 = c * d1 + math.sqrt(max(0.0, 1.0 - c * c)) * d2
            d2 = d2 * (pilot.drift_sd / numerics.std(d2))
        if math.isfinite(pilot.drift_cap):               # upper limit of the gain factor
            lc = numerics.log(pilot.drift_cap)
            d1 = np.minimum(d1, lc)
            d2 = np.minimum(d2, lc)
        ke = ke * numerics.exp(d1)
        kedot = kedot * numerics.exp(d2)
    if pilot.tau_drift_sd > 0.0:
        d3 = band_limited_drift(n_s, fs, 1.0, pilot.drift_band, stream(_TAG_DRIFT_TAU))
        dk = np.maximum(0, np.rint((pilot.tau + pilot.tau_drift_sd * d3) * fs)).astype(np.int64)
        nk_k = dk + 1
        tau = dk * T
    lapse = lapse_mask(n_s, fs, pilot.lapse_rate, pilot.lapse_duration, stream(_TAG_LAPSE))
    hold = lapse.any() and pilot.lapse_mode == "hold"
    if lapse.any() and pilot.lapse_mode == "gain":
        ke = np.where(lapse, ke * pilot.lapse_gain, ke)
        kedot = np.where(lapse, kedot * pilot.lapse_gain, kedot)

    theta = pilot_theta(ke, kedot, zeta, omega, T)
    if hold:                    # stick held: u(k) = u(k-1), i.e. theta = (-1, 0, 0, 0), no gain
        theta[lapse] = (-1.0, 0.0, 0.0, 0.0)
        ke = np.where(lapse, 0.0, ke)
        kedot = np.where(lapse, 0.0, kedot)
    E, g, h1, h2 = ce_coefficients(kc, wc, T)

    r = float(pilot.remnant_ratio)
    rng = np.random.default_rng(scenario.seed if seed is None else seed)
    w_f = None
    if r > 0.0 and pilot.remnant_filter == "lp3":
        w = rng.standard_normal(n_s)                      # the same white draws as "lp1"
        b3, a3 = remnant_lp3_zoh(REMNANT_LP3_OMEGA, T)
        nb = int(math.ceil(3.0 * fs))                     # 3 s burn-in (38 time constants):
        burn = stream(_TAG_LP3_BURN).standard_normal(nb)  # starts stationary to < 1e-12
        w_f = numerics.iir(b3, a3, np.concatenate([burn, w]))[nb:]
    if r > 0.0 and pilot.remnant_filter == "lp1":
        p = numerics.exp(-T / REMNANT_TAU)
        w = rng.standard_normal(n_s)
        # Stationary start: var of the ZOH AR(1) = (1-p)^2/(1-p^2) = (1-p)/(1+p).
        w_f = numerics.lowpass1(w, p, float(w[0]) * math.sqrt((1.0 - p) / (1.0 + p)))
    if r > 0.0:
        if g_rate is not None and pilot.remnant_scale_after != 1.0:
            w_f = w_f * sigmoid(t, 1.0, pilot.remnant_scale_after, g_rate, t_change)
        # What the unit remnant adds to the ARX recursion of the total stick output v:
        inj = np.zeros(n_s)
        if pilot.remnant_at == "nm":
            # ZOH of omega^2/(s^2 + 2 zeta omega s + omega^2), w_f held: c0 w_f(k-1) + c1 w_f(k-2)
            c_nm = pilot_theta(1.0, 0.0, zeta, omega, T)
            inj[1:] += c_nm[1:, 2] * w_f[:-1]
            inj[2:] += c_nm[2:, 3] * w_f[:-2]
        elif pilot.remnant_at == "stick":
            # "stick": v = v_p + w_f, so v's recursion gains w_f(k) + a1 w_f(k-1) + a2 w_f(k-2)
            inj += w_f
            inj[1:] += theta[1:, 0] * w_f[:-1]
            inj[2:] += theta[2:, 1] * w_f[:-2]
        elif nk_k is None:
            # "e": the pilot acts on e + w_f: b0 w_f(k-nk) + b1 w_f(k-nk-1)
            inj[nk:] += theta[nk:, 2] * w_f[:-nk]
            inj[nk + 1:] += theta[nk + 1:, 3] * w_f[:-(nk + 1)]
        else:                                             # "e" with a per-sample delay
            kk = np.arange(n_s)
            for lag, col in ((nk_k, 2), (nk_k + 1, 3)):
                j = kk - lag
                ok = j >= 0
                inj[ok] += theta[ok, col] * w_f[j[ok]]
        if hold:
            inj[lapse] = 0.0                              # nothing reaches a held stick
    else:
        inj = None

    fields = dict(t=t, ft=ft, ke=ke, kedot=kedot, zeta=zeta, omega=omega, tau=tau, kc=kc, wc=wc,
                  theta_true=theta, nk_true=nk, t_change=t_change, t_button=t_button,
                  scenario=replace(scenario), pilot=replace(pilot), lapse=lapse)
    return _Run(ft=ft, theta=theta, ce=(E, g, h1, h2),
                delay=np.full(n_s, nk, dtype=np.int64) if nk_k is None else nk_k, inj=inj,
                w_f=w_f, r=r, meas=slice(int(round(scenario.run_in * fs)), n_s), fields=fields)


def _finish(run: _Run, chf, chn) -> SimResult:
    """Everything of ``simulate`` after the loop: the remnant's gain and the superposition."""
    y, e, u = chf
    meas = run.meas
    if chn is None:
        kn = 0.0
        n = np.zeros(len(u))
        n_in = np.zeros(len(u))
        ratio = 0.0
    else:
        yn, en, un = chn
        kn = _remnant_gain(u[meas], un[meas], run.r)
        y = y + kn * yn
        e = e + kn * en
        u = u + kn * un
        n = kn * un
        n_in = kn * run.w_f
        ratio = numerics.var(n[meas]) / numerics.var(u[meas])
    return SimResult(e=e, u=u, y=y, n=n, n_in=n_in, remnant_gain=kn, remnant_ratio=ratio,
                     **run.fields)
