# SPDX-License-Identifier: MIT
"""The simulator's arithmetic, the same bits on every machine.

numpy's transcendental ufuncs (``exp``, ``log``, ``sin``, ...) dispatch to SIMD code chosen for
the CPU at import (AVX2, AVX-512), and its reductions (``sum``, ``mean``, ``std``, ``@``) add in
an order that follows the vector width or the BLAS kernel: both change the last bits from one
machine, or one numpy release, to another, and a closed loop carries the change into every
later sample. The simulator therefore computes

* elementary functions and its recursive kernels in C (host_tools/simcore: IEEE-754
  operations in a written order, no fused multiply-add; tvsim.h, tvsim_math.h), and
* sums by compensated summation in index order (``tvsim_sum``: Neumaier's), in C as well.

numpy is left the element-wise ``+ - * /``, ``sqrt``, comparisons, indexing and its random
generators, whose results IEEE-754 and numpy's stream definitions fix.
tests/python/test_sim_numerics.py checks the functions against mpmath and that no numpy
transcendental function or reduction feeds a simulation.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence, Union

import numpy as np

from tvid.sim._simcore import ffi, lib

__all__ = ["exp", "expm1", "log", "sin", "cos", "sinh", "cosh", "csum", "mean", "var", "std",
           "dot", "sum_of_sines", "sigmoid", "ce_coefficients", "pilot_theta",
           "fourier_series", "lowpass1", "iir", "closed_loop"]

ArrayLike = Union[float, np.ndarray]
_FN = {"exp": 0, "expm1": 1, "log": 2, "sin": 3, "cos": 4, "sinh": 5, "cosh": 6}
_ERRORS = {-1: "an argument is out of range", -2: "a pilot delay is below one sample",
           -3: "unknown function"}


def _arr(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64, order="C")


def _p(a: Optional[np.ndarray], ctype: str = "double[]"):
    if a is None:
        return ffi.NULL
    return ffi.from_buffer(ctype, a) if a.size else ffi.new(ctype, 1)


def _check(status: int, what: str) -> None:
    if status != 0:
        raise ValueError(f"tvsim_{what}: {_ERRORS.get(status, f'status {status}')}")


def _map(name: str, x: ArrayLike) -> ArrayLike:
    xa = _arr(x)
    out = np.empty_like(xa)
    _check(lib.tvsim_map(_FN[name], _p(xa), xa.size, _p(out)), "map")
    return float(out) if np.ndim(x) == 0 else out


def exp(x: ArrayLike) -> ArrayLike:
    """e^x, elementwise (scalar in, float out)."""
    return _map("exp", x)


def expm1(x: ArrayLike) -> ArrayLike:
    """e^x - 1, accurate near 0."""
    return _map("expm1", x)


def log(x: ArrayLike) -> ArrayLike:
    """Natural logarithm (NaN below 0, -inf at 0)."""
    return _map("log", x)


def sin(x: ArrayLike) -> ArrayLike:
    """Sine; NaN beyond |x| = 2^26 pi/2 (tvsim_math.h)."""
    return _map("sin", x)


def cos(x: ArrayLike) -> ArrayLike:
    """Cosine; NaN beyond |x| = 2^26 pi/2."""
    return _map("cos", x)


def sinh(x: ArrayLike) -> ArrayLike:
    return _map("sinh", x)


def cosh(x: ArrayLike) -> ArrayLike:
    return _map("cosh", x)


def csum(x) -> float:
    """The sum of all elements, compensated (Neumaier) in index order: the same bits on every
    machine, within eps |sum| + n eps^2 sum|x| of the exact sum (tvsim.h ``tvsim_sum``)."""
    xa = _arr(np.ravel(x))
    return float(lib.tvsim_sum(_p(xa), xa.size))


def mean(x) -> float:
    return csum(x) / np.size(x)


def var(x) -> float:
    """Population variance (numpy's ``var``, ddof 0): the mean of squared deviations."""
    d = _arr(x) - mean(x)
    return dot(d, d) / np.size(x)


def std(x) -> float:
    return math.sqrt(var(x))


def dot(a, b) -> float:
    """sum(a * b): the products rounded once each, then :func:`csum`'s compensated sum."""
    aa, ba = _arr(np.ravel(a)), _arr(np.ravel(b))
    if aa.shape != ba.shape:
        raise ValueError("dot: a and b must have one length")
    return float(lib.tvsim_dot(_p(aa), _p(ba), aa.size))


def sum_of_sines(t: ArrayLike, amp: Sequence[float], omega: Sequence[float],
                 phase: Sequence[float]) -> ArrayLike:
    """sum_j amp[j] sin(omega[j] t + phase[j]), terms added in order."""
    ta, a, w, ph = _arr(t), _arr(amp), _arr(omega), _arr(phase)
    if not a.shape == w.shape == ph.shape:
        raise ValueError("amp, omega and phase must have one length")
    out = np.empty_like(ta)
    _check(lib.tvsim_sum_of_sines(_p(ta), ta.size, _p(a), _p(w), _p(ph), a.size, _p(out)),
           "sum_of_sines")
    return float(out) if np.ndim(t) == 0 else out


def sigmoid(t: ArrayLike, p1: float, p2: float, rate: float, t_mid: float) -> ArrayLike:
    """``p1 + (p2 - p1) / (1 + exp(-rate (t - t_mid)))``; exp's overflow gives the limits."""
    ta = _arr(t)
    out = np.empty_like(ta)
    _check(lib.tvsim_sigmoid(_p(ta), ta.size, float(p1), float(p2), float(rate), float(t_mid),
                             _p(out)), "sigmoid")
    return float(out) if np.ndim(t) == 0 else out


def ce_coefficients(kc: ArrayLike, wc: ArrayLike, T: float):
    """``(E, g, h1, h2)`` of the controlled element's exact ZOH step (tvsim.h), broadcast."""
    kb, wb = np.broadcast_arrays(_arr(kc), _arr(wc))
    kb, wb = _arr(kb), _arr(wb)
    out = [np.empty_like(kb) for _ in range(4)]
    _check(lib.tvsim_ce_coefficients(_p(kb), _p(wb), kb.size, float(T), *map(_p, out)),
           "ce_coefficients")
    return tuple(out)


def pilot_theta(ke: ArrayLike, kedot: ArrayLike, zeta: ArrayLike, omega: ArrayLike,
                T: float) -> np.ndarray:
    """``(a1, a2, b0, b1)`` per element of the broadcast inputs: shape ``shape + (4,)``."""
    args = [_arr(v) for v in np.broadcast_arrays(*(_arr(v) for v in (ke, kedot, zeta, omega)))]
    theta = np.empty(args[0].shape + (4,))
    _check(lib.tvsim_pilot_theta(*map(_p, args), args[0].size, float(T), _p(theta)),
           "pilot_theta")
    return theta


def fourier_series(n: int, bins: np.ndarray, re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """``sum_i re[i] cos(2 pi k_i j / n) - im[i] sin(2 pi k_i j / n)``, j = 0 .. n-1."""
    k = np.ascontiguousarray(bins, dtype=np.int64)
    ra, ia = _arr(re), _arr(im)
    if not k.shape == ra.shape == ia.shape:
        raise ValueError("bins, re and im must have one length")
    out = np.empty(n)
    work = np.empty(2 * n)
    _check(lib.tvsim_fourier_series(n, _p(k, "int64_t[]"), _p(ra), _p(ia), k.size, _p(work),
                                    _p(out)), "fourier_series")
    return out


def lowpass1(w: np.ndarray, p: float, x0: float) -> np.ndarray:
    """``x[0] = x0``, ``x[k] = p x[k-1] + (1 - p) w[k]``."""
    wa = _arr(w)
    out = np.empty_like(wa)
    _check(lib.tvsim_lowpass1(_p(wa), wa.size, float(p), float(x0), _p(out)), "lowpass1")
    return out


def iir(b: Sequence[float], a: Sequence[float], x: np.ndarray) -> np.ndarray:
    """``scipy.signal.lfilter(b, a, x)`` from zero state, in a fixed order of operations."""
    ba, aa, xa = _arr(b), _arr(a), _arr(x)
    y = np.empty_like(xa)
    _check(lib.tvsim_iir(_p(ba), ba.size, _p(aa), aa.size, _p(xa), xa.size, _p(y)), "iir")
    return y


def closed_loop(src: Optional[np.ndarray], inj: Optional[np.ndarray], theta: np.ndarray,
                ce, delay: np.ndarray):
    """One channel of the tracking loop (tvsim.h ``tvsim_closed_loop``): ``(y, e, u)``.

    ``src`` is what the error is taken from (the forcing function; None: zero), ``inj`` what
    is added to the pilot's recursion (the unit remnant; None: nothing), ``theta`` (N, 4),
    ``ce`` the ``(E, g, h1, h2)`` of :func:`ce_coefficients`, ``delay`` the pilot's delay in
    samples per sample (>= 1)."""
    th = _arr(theta)
    n = th.shape[0]
    E, g, h1, h2 = (_arr(c) for c in ce)
    d = np.ascontiguousarray(delay, dtype=np.int64)
    s = None if src is None else _arr(src)
    j = None if inj is None else _arr(inj)
    if th.shape != (n, 4) or any(len(v) != n for v in (E, g, h1, h2, d)) or \
            any(v is not None and len(v) != n for v in (s, j)):
        raise ValueError("closed_loop: every input needs one value per sample")
    y, e, u = np.empty(n), np.empty(n), np.empty(n)
    _check(lib.tvsim_closed_loop(n, _p(s), _p(j), _p(th), _p(E), _p(g), _p(h1), _p(h2),
                                 _p(d, "int64_t[]"), _p(y), _p(e), _p(u)), "closed_loop")
    return y, e, u
