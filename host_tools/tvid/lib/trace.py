# SPDX-License-Identifier: MIT
"""libtvid's detectors on stored parameter traces, outside the pipeline: ``TraceDetector`` (one
tvid_detector_t fed a trace, for re-tuning without re-identifying, and its decision statistics)
and ``gate_mask`` (the pipeline's uncertainty gate, by libtvid's own rule)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from tvid.lib.backend import backend
from tvid.lib.pipeline import (DETECT_PARAMS, PARAMS, PARAM_ENUMS, Detection, Detector, TvidError, detection_of,
                               fill_detect_config, status_name)

__all__ = ["TraceDetector", "DetectorStats", "gate_mask"]


def gate_mask(gate: float, param: str, values, sigmas, precision: str = "double") -> np.ndarray:
    """The samples a detector on ``param`` with ``gate`` > 0 sees, by libtvid's own rule
    (tvid_sigma_gate_open, the one the pipeline applies) in the pipeline's ``precision``: the
    sigma of the parameter valid and at most ``gate`` times its magnitude (TL: Ke's and
    Kedot's both). ``values`` and ``sigmas`` map the names ("Ke", "Kedot", ...) to per-sample
    arrays (sigma NaN where not computed), as a :class:`RunResult` gives them. All True for
    ``gate`` 0 (length of ``values[param]``, or of Ke's for TL)."""
    if param not in PARAM_ENUMS:
        raise ValueError(f"unknown parameter {param!r}, expected one of {DETECT_PARAMS}")
    n = np.shape(values["Ke" if param == "TL" else param])[0]
    ffi, lib = backend(precision)
    arrays = []

    def column(table, name):
        if table.get(name) is None:
            return ffi.NULL
        a = np.ascontiguousarray(table[name], dtype=np.float64)
        if a.shape != (n,):
            raise ValueError(f"{name}: {a.shape[0] if a.ndim == 1 else a.shape} samples, expected {n}")
        arrays.append(a)
        return ffi.from_buffer("double[]", a)
    out = np.empty(n, dtype=np.uint8)
    lib.tvid_py_gate_mask(getattr(lib, PARAM_ENUMS[param]), float(gate), [column(values, p) for p in PARAMS],
                          [column(sigmas, p) for p in PARAMS], n, ffi.from_buffer("uint8_t[]", out))
    return out != 0


@dataclass
class DetectorStats:
    """:meth:`TraceDetector.stats`: per sample, band_valid, the spread s the step decided with
    (NaN where none; None unless asked), the CUSUM sums g+ and g- after the step and their
    change-time estimates (uint32 sample indices; None unless asked)."""
    band_valid: np.ndarray
    scale: Optional[np.ndarray]
    g_up: Optional[np.ndarray]
    g_down: Optional[np.ndarray]
    change_up: Optional[np.ndarray]
    change_down: Optional[np.ndarray]


class TraceDetector:
    """One libtvid detector run on a stored parameter trace (re-tuning without re-identifying)."""

    def __init__(self, detector: Detector, T: float = 0.01, precision: str = "double"):
        self.detector, self.T, self.precision = detector, T, precision
        self._ffi, self._lib = backend(precision)
        cfg = self._ffi.new("tvid_detect_config_t *")
        fill_detect_config(self._lib, cfg, detector, T)
        self._det = self._ffi.new("tvid_detector_t *")
        s = self._lib.tvid_detector_init(self._det, cfg)
        if s != 0:
            raise TvidError(s, f"invalid detector {detector}", status_name(s, precision))

    @staticmethod
    def _inputs(p, valid):
        p = np.ascontiguousarray(p, dtype=np.float64)
        v = np.isfinite(p) if valid is None else (np.asarray(valid, dtype=bool) & np.isfinite(p))
        v = np.ascontiguousarray(v, dtype=np.uint8)
        if p.ndim != 1 or v.shape != p.shape:
            raise ValueError("p and valid must be 1-D arrays of equal length")
        return p, v

    def run(self, p, valid=None) -> Detection:
        """Feed the trace p (invalid where ``valid`` is False or p is NaN); continues from the state."""
        p, v = self._inputs(p, valid)
        centre = np.empty(p.size)
        flags = np.empty(p.size, dtype=np.uint8)
        ffi = self._ffi
        self._lib.tvid_py_detect(self._det, ffi.from_buffer("double[]", p), ffi.from_buffer("uint8_t[]", v),
                                 p.size, ffi.from_buffer("double[]", centre), ffi.from_buffer("uint8_t[]", flags))
        lib = self._lib
        return detection_of(self._det, self.detector, np.where(flags & lib.TVID_RUN_BAND_VALID, centre, np.nan),
                          (flags & lib.TVID_RUN_RAW) != 0, self.T)

    def first(self, p, valid=None) -> Detection:
        """:meth:`run`'s outcome (confirmed, onset, confirmation) without its per-sample centre
        and raw arrays (None), at less cost: the trace is fed only up to the first
        confirmation, which the detector latches; its state is then that after the confirming
        sample."""
        p, v = self._inputs(p, valid)
        self._lib.tvid_py_detect_first(self._det, self._ffi.from_buffer("double[]", p),
                                       self._ffi.from_buffer("uint8_t[]", v), p.size)
        return detection_of(self._det, self.detector, None, None, self.T)

    def stats(self, p, valid=None, scale: bool = False, cusum: bool = False) -> "DetectorStats":
        """Feed the trace like :meth:`run` and return, per sample, the detector's own decision
        statistics (for tvid tune's fast path, which then only compares them with thresholds):
        band validity, with ``scale`` the spread s each step decided with (NaN: none), with
        ``cusum`` the CUSUM sums after each step and their change-time estimates."""
        p, v = self._inputs(p, valid)
        n = p.size
        ffi = self._ffi
        flags = np.empty(n, dtype=np.uint8)
        sc = np.empty(n) if scale else None
        gu, gd = (np.empty(n), np.empty(n)) if cusum else (None, None)
        cu, cd = (np.empty(n, dtype=np.uint32), np.empty(n, dtype=np.uint32)) if cusum else (None, None)
        buf = lambda t, a: ffi.NULL if a is None else ffi.from_buffer(t, a)  # noqa: E731
        self._lib.tvid_py_detect_stats(self._det, ffi.from_buffer("double[]", p), ffi.from_buffer("uint8_t[]", v),
                                       n, ffi.from_buffer("uint8_t[]", flags), buf("double[]", sc),
                                       buf("double[]", gu), buf("double[]", gd), buf("uint32_t[]", cu),
                                       buf("uint32_t[]", cd))
        return DetectorStats((flags & self._lib.TVID_RUN_BAND_VALID) != 0, sc, gu, gd, cu, cd)

    def check(self) -> int:
        return int(self._lib.tvid_detector_check(self._det))

    def scale(self) -> Optional[float]:
        """The window's current spread s (MA-SIGMA, CUSUM-SIGMA), None while the window is
        not full or for a method without s."""
        out = self._ffi.new("tvid_real_t *")
        s = self._lib.tvid_detector_scale(self._det, out)
        return float(out[0]) if s == 0 else None
