# SPDX-License-Identifier: MIT
"""The detector kinds: libtvid's ``tvid_detect_kind_t`` (tvid_detect.h) as a Python enum.

Each member's value is the C enumerator's, read from the binding (so the two cannot drift);
its ``label`` is the method name a :class:`tvid.Detector` carries and the CLI, the reports and
tuned.json use ("MA", "MA-SIGMA", ...). Tell kinds apart by the properties below, never by
the label's spelling: which settings a kind reads is tvid_detect.h's contract (its
tvid_detect_config_t field comments), written here once.
"""
from __future__ import annotations

import enum

from tvid.lib.backend import backend

__all__ = ["DetectorKind"]

_lib = backend("double")[1]


class DetectorKind(enum.IntEnum):
    """tvid_detect_kind_t, value for value (the same in both precisions)."""
    TICA = _lib.TVID_DETECT_TICA                # fixed centre
    MA = _lib.TVID_DETECT_MA                    # moving average of the trace's previous n_s valid samples
    CUSUM = _lib.TVID_DETECT_CUSUM              # Page's CUSUM of the deviation from the moving average
    TICA_REL = _lib.TVID_DETECT_TICA_REL        # fixed centre, band delta |centre|
    MA_REL = _lib.TVID_DETECT_MA_REL            # moving average, band delta |mean|
    MA_SIGMA = _lib.TVID_DETECT_MA_SIGMA        # moving average, band delta s (the window's sd)
    CUSUM_SIGMA = _lib.TVID_DETECT_CUSUM_SIGMA  # CUSUM of z = (p - mean) / s

    @property
    def label(self) -> str:
        """The method name: "TICA", "MA", "CUSUM", "TICA-REL", "MA-REL", "MA-SIGMA", "CUSUM-SIGMA"."""
        return self.name.replace("_", "-")

    @classmethod
    def from_method(cls, method: str) -> "DetectorKind":
        """The kind of a method name (``Detector.method``); ValueError for an unknown one."""
        try:
            return cls[method.replace("-", "_")]
        except KeyError:
            raise ValueError(f"unknown detector method {method!r}, expected one of "
                             f"{tuple(k.label for k in cls)}") from None

    @property
    def fixed_centre(self) -> bool:
        """The band is around a given centre (``centre``; no window, ``n_s`` ignored)."""
        return self in (DetectorKind.TICA, DetectorKind.TICA_REL)

    @property
    def windowed(self) -> bool:
        """The centre is the moving average of the previous ``n_s`` valid samples (ma_len)."""
        return not self.fixed_centre

    @property
    def cusum(self) -> bool:
        """Page's CUSUM: decision interval ``h`` (threshold), ``delta`` the slack."""
        return self in (DetectorKind.CUSUM, DetectorKind.CUSUM_SIGMA)

    @property
    def relative(self) -> bool:
        """Band delta times |centre| (delta a fraction)."""
        return self in (DetectorKind.TICA_REL, DetectorKind.MA_REL)

    @property
    def sigma(self) -> bool:
        """In units of the window's standard deviation s (n_s >= 2; no band without a spread)."""
        return self in (DetectorKind.MA_SIGMA, DetectorKind.CUSUM_SIGMA)

    @property
    def scale_free(self) -> bool:
        """One of the scale-free kinds (built unless TVID_WITH_SCALE_FREE is 0)."""
        return self.relative or self.sigma
