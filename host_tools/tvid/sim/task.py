# SPDX-License-Identifier: MIT
"""The fixed parts of the tracking task the plant simulator runs (docs/DESIGN.md §4): the
forcing function, the controlled element and its change, the pilot's exact ARX map, the remnant
filter, and the drift and lapse signals of a synthetic pilot. Functions of time and parameters
only; :mod:`tvid.sim.plant` puts them together into a run (and re-exports every name here).
"""
from __future__ import annotations

import math
from typing import Union

import numpy as np

from tvid.sim import numerics

__all__ = [
    "FF_N", "FF_A", "FF_PHI", "FF_SHIFT", "TM", "WM",
    "KC_BEFORE", "KC_AFTER", "WC_BEFORE", "WC_AFTER", "G_FAST", "G_SLOW", "REMNANT_TAU",
    "REMNANT_AT", "REMNANT_FILTERS", "REMNANT_LP3_OMEGA", "LAPSE_MODES", "CONDITIONS",
    "forcing_function", "sigmoid", "pilot_theta", "ce_coefficients", "ce_matrices",
    "remnant_lp3_zoh", "band_limited_drift", "lapse_mask",
]

ArrayLike = Union[float, np.ndarray]

# --- Forcing function (Zaal 2016 pitch), docs/DESIGN.md §4 --------------------------------
TM = 81.92                      # measurement window [s]
WM = 2.0 * math.pi / TM         # base frequency [rad/s]
FF_N = np.array([3, 5, 8, 13, 22, 34, 53, 86, 139, 229], dtype=np.int64)
FF_A = np.array([1.186, 1.121, 0.991, 0.756, 0.447, 0.245, 0.123, 0.061, 0.036, 0.025])  # deg
FF_PHI = np.array([-0.753, 1.564, 0.588, -0.546, 0.674, -1.724, -1.963, -2.189, 0.875, 0.604])
FF_SHIFT = 10.5                 # the paper's 10.5 s shift back in time: f(t + 10.5)

# --- Controlled element --------------------------------------------------------------------
KC_BEFORE, KC_AFTER = 90.0, 30.0
WC_BEFORE, WC_AFTER = 6.0, 0.2
G_FAST, G_SLOW = 100.0, 0.5
CONDITIONS = {"TV12F": G_FAST, "TV12S": G_SLOW, "TI": None}

REMNANT_TAU = 0.2               # remnant filter time constant [s]: Kn/(0.2 s + 1)
REMNANT_AT = ("nm", "stick", "e")  # remnant injection point: NM input (motor noise), the stick,
                                   # or the perceived error (observation noise)
REMNANT_FILTERS = ("lp1", "lp3")   # Kn/(0.2 s + 1) | Kn w^3/(s + w)^3, w = REMNANT_LP3_OMEGA
REMNANT_LP3_OMEGA = 12.7           # break frequency of the third-order remnant filter [rad/s]
LAPSE_MODES = ("hold", "gain")     # lapse of attention: stick held | Ke, Kedot scaled by lapse_gain


def forcing_function(t: ArrayLike) -> ArrayLike:
    """Shifted forcing function ``f(t + 10.5) = sum A_k sin(n_k wm (t + 10.5) + phi_k)`` [deg].

    ``t`` is measurement-window time (s), scalar or array; returns the same shape.
    """
    phase = FF_PHI + FF_N * WM * FF_SHIFT          # the shift folded into the phases
    return numerics.sum_of_sines(t, FF_A, FF_N * WM, phase)


def sigmoid(t: ArrayLike, p1: float, p2: float, rate: float, t_mid: float) -> ArrayLike:
    """``p1 + (p2 - p1) / (1 + exp(-rate (t - t_mid)))``, overflow-safe for large rate*|t|."""
    return numerics.sigmoid(t, p1, p2, rate, t_mid)


def ce_coefficients(kc: ArrayLike, wc: ArrayLike, T: float = 0.01):
    """Exact ZOH step coefficients of ``y'' = -wc y' + Kc u`` (vectorised).

    Returns ``(E, g, h1, h2)`` arrays with ``y+ = y + g ydot + h2 u`` and
    ``ydot+ = E ydot + h1 u``: ``E = exp(-wc T)``, ``g = (1 - E)/wc``, ``h1 = Kc g``,
    ``h2 = Kc (T - g)/wc`` (limits ``T`` and ``Kc T^2/2`` at ``wc = 0``). Requires ``wc >= 0``.
    The direct formulas lose ~log10(1/x) digits to cancellation at ``x = wc T`` = 0.002 (after
    the CE change), so below x = 0.1 the phi-functions are Taylor series (tvsim.h).
    """
    return numerics.ce_coefficients(kc, wc, T)


def ce_matrices(kc: ArrayLike, wc: ArrayLike, T: float = 0.01):
    """``(Ad, Bd)`` of the CE state ``(y, ydot)``: shapes ``(..., 2, 2)`` and ``(..., 2)``."""
    E, g, h1, h2 = ce_coefficients(kc, wc, T)
    shape = np.broadcast(E, h1).shape
    Ad = np.zeros(shape + (2, 2))
    Ad[..., 0, 0] = 1.0
    Ad[..., 0, 1] = g
    Ad[..., 1, 1] = E
    Bd = np.zeros(shape + (2,))
    Bd[..., 0] = h2
    Bd[..., 1] = h1
    return Ad, Bd


def pilot_theta(ke: ArrayLike, kedot: ArrayLike, zeta: ArrayLike, omega: ArrayLike,
                T: float = 0.01) -> np.ndarray:
    """ZOH ARX coefficients ``(a1, a2, b0, b1)`` of ``(kedot s + ke) omega^2/(s^2+2 zeta omega s+omega^2)``.

    Exact zero-order-hold equivalent at sample time ``T``, delay excluded: numerator
    ``b0 z + b1``, denominator ``z^2 + a1 z + a2`` (``scipy.signal.cont2discrete`` 'zoh'
    convention, leading zero of the numerator dropped). Vectorised: inputs broadcast, result
    has shape ``broadcast_shape + (4,)``. Domain: ``omega > 0``, ``zeta >= 0`` (under-, over- and
    critically damped all handled); accuracy degrades like ``1/(omega T)^2`` for ``omega T``
    far below 0.1.

    Closed form in controllable canonical form ``A = [[0, 1], [-w^2, -2 s]]``, ``s = zeta w``:
    ``e^{AT} = e^{-sT} (C I + S (A + s I))`` with ``beta^2 = w^2 (zeta^2 - 1)``,
    ``C = cosh(beta T)``, ``S = sinh(beta T)/beta`` (cos/sin for a complex pair, series at
    ``beta ~ 0``), ``Bd = A^-1 (Ad - I) B``, numerator ``C adj(zI - Ad) Bd``.
    """
    return numerics.pilot_theta(ke, kedot, zeta, omega, T)


def remnant_lp3_zoh(omega: float = REMNANT_LP3_OMEGA, T: float = 0.01):
    """ZOH discretisation ``(b, a)`` (``scipy.signal.lfilter`` form) of ``w^3/(s + w)^3``.

    Closed form: the sampled step response is ``1 - p^k (1 + c k + c^2 k^2 / 2)`` with
    ``c = w T``, ``p = exp(-c)``; ``H(z) = (1 - z^-1) Z{step}`` over the denominator
    ``(z - p)^3``. Unit DC gain, strictly proper (``b[0] = 0``).
    """
    c = omega * T
    p = numerics.exp(-c)
    den = np.array([1.0, -3.0 * p, 3.0 * p * p, -(p * p * p)])  # (z - p)^3, z^3 first
    # inner = (z - p)^2 + c p (z - p) + c^2 p (z + p) / 2 = z^2 + i1 z + i2
    i1 = (-2.0 * p + c * p) + 0.5 * c * c * p
    i2 = (p * p - c * p * p) + 0.5 * c * c * p * p
    # num = den - (z - 1) inner; its z^3 terms cancel exactly
    num = np.array([0.0, den[1] - (i1 - 1.0), den[2] - (i2 - i1), den[3] + i2])
    return num, den


def band_limited_drift(n: int, fs: float, sd: float, band: float,
                       rng: np.random.Generator) -> np.ndarray:
    """Zero-mean band-limited Gaussian process of ``n`` samples, standard deviation ``sd`` exactly.

    Flat (white) spectrum on the DFT frequencies ``0 < w <= band`` [rad/s] of the run, exactly
    zero above ``band`` and at DC (the inverse real DFT of those bins, summed in a fixed order:
    ``numerics.fourier_series``); the realisation is scaled to sample standard deviation
    ``sd`` so that the size is the spec, not a random variable.
    """
    nf = n // 2 + 1
    w = 2.0 * math.pi * fs * np.arange(nf) / n
    sel = (w > 0.0) & (w <= band) & (np.arange(nf) < n / 2.0)     # no Nyquist bin
    m = int(np.count_nonzero(sel))
    if m == 0:
        raise ValueError(f"drift_band {band} rad/s is below the run's lowest frequency "
                         f"{2.0 * math.pi * fs / n:.4f} rad/s")
    re = rng.standard_normal(m)                                   # real, then imaginary parts
    im = rng.standard_normal(m)
    x = numerics.fourier_series(n, np.flatnonzero(sel), re, im)   # irfft up to scale
    return sd * x / numerics.std(x)


def lapse_mask(n: int, fs: float, rate: float, duration, rng: np.random.Generator) -> np.ndarray:
    """Samples inside a lapse of attention: a Poisson process of ``rate`` lapses per minute of
    attentive time (exponential gaps, mean ``60/rate`` s), each lasting ``U(duration)`` s."""
    mask = np.zeros(n, dtype=bool)
    if rate <= 0.0:
        return mask
    lo, hi = duration
    t_end = n / fs
    t = float(rng.exponential(60.0 / rate))
    while t < t_end:
        d = float(rng.uniform(lo, hi))
        mask[int(round(t * fs)):min(n, int(round((t + d) * fs)))] = True
        t += d + float(rng.exponential(60.0 / rate))
    return mask
