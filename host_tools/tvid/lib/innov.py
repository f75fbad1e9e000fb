# SPDX-License-Identifier: MIT
"""libtvid's innovation detector (tvid_innov.h, the manual): adaptation detected in the
innovations of a slow, delayed reference ARX model, along learned directions of theta, with a
statistic in units of its own spread. Never forms Ke or Kedot.

``Innovation`` mirrors ``tvid_innov_config_t`` field for field (sample counts, as in C; its
defaults are tvid_innov_config_default()'s, read from the library); ``InnovationDetector`` runs
it over stored e and u in the library's own loop.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from tvid.lib.backend import backend
from tvid.lib.pipeline import PAPER_RLS, TvidError, status_name

__all__ = ["Innovation", "InnovationDetector", "InnovationRun", "INNOV_DEFAULTS", "DIRS_MAX"]


def _c_defaults() -> dict:
    ffi, lib = backend("double")
    c = ffi.new("tvid_innov_config_t *")
    lib.tvid_innov_config_default(c)
    names = ("bin_len", "delay_bins", "ref_warm", "v_warm", "dwell", "detect_start")
    out = {n: int(getattr(c, n)) for n in names}
    out.update(lambda_s=float(c.lambda_s), lambda_v=float(c.lambda_v), threshold=float(c.threshold),
               ref_lambda=float(getattr(c.ref, "lambda")))
    return out


INNOV_DEFAULTS = _c_defaults()
DIRS_MAX = int(backend("double")[1].TVID_INNOV_DIRS_MAX)


@dataclass(frozen=True)
class Innovation:
    """tvid_innov_config_t. ``directions``: 1..TVID_INNOV_DIRS_MAX vectors in theta order
    (a1 a2 b0 b1), each finite and not zero. The reference RLS is the paper's with
    ``ref_lambda``; its ``nk`` and ``start_sample`` are the estimator's: in a pipeline
    (``Config.innov``) the pipeline's when None, alone the paper's."""
    directions: Tuple[Tuple[float, float, float, float], ...]
    bin_len: int = INNOV_DEFAULTS["bin_len"]
    delay_bins: int = INNOV_DEFAULTS["delay_bins"]
    ref_warm: int = INNOV_DEFAULTS["ref_warm"]
    v_warm: int = INNOV_DEFAULTS["v_warm"]
    lambda_s: float = INNOV_DEFAULTS["lambda_s"]
    lambda_v: float = INNOV_DEFAULTS["lambda_v"]
    threshold: float = INNOV_DEFAULTS["threshold"]
    dwell: int = INNOV_DEFAULTS["dwell"]
    detect_start: int = INNOV_DEFAULTS["detect_start"]
    ref_lambda: float = INNOV_DEFAULTS["ref_lambda"]
    nk: Optional[int] = None
    start_sample: Optional[int] = None

    def c_config(self, precision: str = "double"):
        """As a ``tvid_innov_config_t *`` of the ``precision`` binding (not yet checked)."""
        ffi, lib = backend(precision)
        c = ffi.new("tvid_innov_config_t *")
        lib.tvid_innov_config_default(c)
        self.fill(c, PAPER_RLS["nk"], PAPER_RLS["start_sample"])
        return c

    def fill(self, c, nk: int, start_sample: int) -> None:
        """Write these settings into the C config ``c`` (defaults already in it); ``nk`` and
        ``start_sample`` stand where this Innovation leaves them None."""
        dirs = [tuple(float(x) for x in d) for d in self.directions]
        if not 1 <= len(dirs) <= DIRS_MAX or any(len(d) != 4 for d in dirs):
            raise ValueError(f"directions: 1..{DIRS_MAX} vectors of 4 numbers, got {self.directions!r}")
        for j, d in enumerate(dirs):
            for i, x in enumerate(d):
                c.dir[j][i] = x
        c.n_dirs = len(dirs)
        for n in ("bin_len", "delay_bins", "ref_warm", "v_warm", "dwell", "detect_start"):
            v = int(getattr(self, n))
            if not 0 <= v <= 0xFFFFFFFF:
                raise ValueError(f"{n} out of range: {v}")
            setattr(c, n, v)
        c.lambda_s, c.lambda_v, c.threshold = self.lambda_s, self.lambda_v, self.threshold
        setattr(c.ref, "lambda", self.ref_lambda)
        c.ref.nk = int(nk if self.nk is None else self.nk)
        c.ref.start_sample = int(start_sample if self.start_sample is None else self.start_sample)


@dataclass
class InnovationRun:
    """Per-sample outputs of :meth:`InnovationDetector.run` (arrays of length N)."""
    stat: np.ndarray        # T(k), 0 where not valid
    direction: np.ndarray   # the direction that gave T
    valid: np.ndarray
    raw: np.ndarray
    status: np.ndarray      # the step's status (0, or the rejection's code)
    onset: Optional[int] = None          # sample index of the confirmed detection's onset
    confirmation: Optional[int] = None   # ... and of its confirmation
    rejected: int = 0


class InnovationDetector:
    """One tvid_innov_t, fed stored e and u by the library's own loop (``run``)."""

    def __init__(self, config: Innovation, precision: str = "double"):
        self.config, self.precision = config, precision
        self._ffi, self._lib = backend(precision)
        self._c = self._ffi.new("tvid_innov_t *")
        s = self._lib.tvid_innov_init(self._c, config.c_config(precision))
        if s != self._lib.TVID_OK:
            raise TvidError(s, "tvid_innov_init", status_name(s, precision))

    def reset(self) -> None:
        self._lib.tvid_innov_reset(self._c)

    def check(self) -> int:
        """tvid_innov_check(): 0 when every invariant holds."""
        return int(self._lib.tvid_innov_check(self._c))

    def run(self, e: Sequence[float], u: Sequence[float]) -> InnovationRun:
        e = np.ascontiguousarray(e, dtype=np.float64)
        u = np.ascontiguousarray(u, dtype=np.float64)
        if e.shape != u.shape or e.ndim != 1:
            raise ValueError(f"e and u must be 1-D of one length, got {e.shape} and {u.shape}")
        n = e.size
        stat = np.zeros(n)
        dirn = np.zeros(n, np.uint8)
        status = np.zeros(n, np.int8)
        flags = np.zeros(n, np.uint8)
        f = self._ffi
        self._lib.tvid_py_innov_run(self._c, f.from_buffer("double[]", e), f.from_buffer("double[]", u), n,
                                    f.from_buffer("double[]", stat), f.from_buffer("uint8_t[]", dirn),
                                    f.from_buffer("int8_t[]", status), f.from_buffer("uint8_t[]", flags))
        lib, o = self._lib, self._c.out
        return InnovationRun(stat=stat, direction=dirn, valid=(flags & lib.TVID_PY_INNOV_VALID) != 0,
                             raw=(flags & lib.TVID_PY_INNOV_RAW) != 0, status=status,
                             onset=int(o.onset) if o.detected else None,
                             confirmation=int(o.confirmation) if o.detected else None,
                             rejected=int(self._c.rejected))
