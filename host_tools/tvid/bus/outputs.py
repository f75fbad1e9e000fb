# SPDX-License-Identifier: MIT
"""The firmware's output frames as per-sample arrays: bursts assembled and decoded.

:func:`decode_outputs` groups the received frames into bursts (``AscKe``, ``AscKedot``,
``AscZetaNm``, ``AscOmegaNm``, [the four ``AscSigma*`` of ``tvid-fw --sigma``], [``AscInnovation``
and ``AscVerdict`` of ``tvid-fw --innov-dir``], ``AscDetection``, ``AscHealth``, one message
code) and decodes them with :class:`tvid.bus.protocol.Protocol` into a :class:`Decoded`, indexed
by host sample.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid.bus.links import RxFrame
from tvid.bus.protocol import SIGMA_OUTPUTS, SOURCE_NONE, Protocol

__all__ = ["Decoded", "decode_outputs", "BURST_ORDERS"]

_PARAMS = ("Ke", "Kedot", "zeta", "omega")
_SIGMAS = tuple(SIGMA_OUTPUTS.values())
_INNOV = ("innov_stat", "verdict")
_TAIL = ("detection", "health")
# every burst the firmware sends: the parameters, [their sigmas], [T and the verdict], detection, health
BURST_ORDERS: Tuple[Tuple[str, ...], ...] = tuple(
    _PARAMS + s + i + _TAIL for s in ((), _SIGMAS) for i in ((), _INNOV))


def _run_start(ok: np.ndarray, raw: np.ndarray, c: int) -> int:
    """First sample of the run of raw samples that ends at ``c``, skipping samples without a
    burst (``ok`` False): the onset the bits on the bus show."""
    onset = j = c
    while j >= 0:
        if not ok[j]:
            j -= 1
            continue
        if not raw[j]:
            break
        onset = j
        j -= 1
    return onset


@dataclass
class Decoded:
    """Per-sample view of the firmware's outputs (index = host sample index)."""
    n: int
    have: np.ndarray           # a burst was received for the sample
    bits: Dict[str, np.ndarray]   # Ke, Kedot, zeta, omega (sigma_Ke ... sigma_omega, innov_stat): float32 patterns
    raw: np.ndarray            # detection byte 4
    confirmed: np.ndarray      # byte 5
    band_valid: np.ndarray     # byte 6
    flags: np.ndarray          # byte 7
    state: np.ndarray          # health byte 4
    bursts: int
    extra_health: int
    stray: int                 # frames that are no tvid output or do not fit a burst
    # AscVerdict (tvid-fw --innov-dir), per sample; has_innov where the burst carried it
    has_innov: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    innov: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint8))       # byte 4
    direction: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint8))   # byte 5
    source: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint8))      # byte 6
    vflags: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint8))      # byte 7

    def value(self, name: str) -> np.ndarray:
        v = self.bits[name].view(np.float32).astype(np.float64)
        return np.where(self.have, v, np.nan)

    @property
    def gains_valid(self) -> np.ndarray:
        return self.have & ((self.flags & 2) != 0)

    @property
    def converging(self) -> np.ndarray:
        return self.have & ((self.flags & 0x80) != 0)

    @property
    def nm_valid(self) -> np.ndarray:
        return self.have & ((self.flags & 4) != 0)

    # --- the innovation detector and the verdict (AscInnovation, AscVerdict) -------------

    def _vbit(self, arr: np.ndarray, mask: int) -> np.ndarray:
        return self.has_innov & ((arr & mask) != 0)

    @property
    def innov_valid(self) -> np.ndarray:
        return self._vbit(self.innov, 1)

    @property
    def innov_raw(self) -> np.ndarray:
        return self._vbit(self.innov, 2)

    @property
    def innov_confirmed(self) -> np.ndarray:
        return self._vbit(self.innov, 4)

    @property
    def retrieved(self) -> np.ndarray:
        return self._vbit(self.vflags, 4)

    @property
    def innov_stat(self) -> np.ndarray:
        """T per sample as float64 (the float32 on the wire), NaN where not valid or missing."""
        v = self.bits["innov_stat"].view(np.float32).astype(np.float64)
        return np.where(self.innov_valid, v, np.nan)

    def innov_detection(self) -> Tuple[Optional[int], Optional[int]]:
        """(onset, confirmation) sample indices of the innovation detector from the bits (the
        confirming sample, and the start of its run of raw samples), or (None, None)."""
        now = np.flatnonzero(self._vbit(self.innov, 8))
        if now.size == 0:
            return None, None
        c = int(now[0])
        return _run_start(self.has_innov, self.innov_raw, c), c

    def verdict(self) -> Tuple[Optional[int], Optional[int]]:
        """(source code, confirmation sample) of the verdict from the bits: the first sample with
        VerdictNow and its source (a detector index or SOURCE_INNOV), or (None, None)."""
        now = np.flatnonzero(self._vbit(self.vflags, 2))
        if now.size == 0:
            return None, None
        c = int(now[0])
        return int(self.source[c]), c

    def detection(self, i: int) -> Tuple[Optional[int], Optional[int]]:
        """(onset, confirmation) sample indices of detector i from the bits, or (None, None)."""
        conf = np.flatnonzero(self.have & (((self.confirmed >> i) & 1) != 0))
        if conf.size == 0:
            return None, None
        c = int(conf[0])
        raw = ((self.raw >> i) & 1) != 0
        band = ((self.band_valid >> i) & 1) != 0
        return _run_start(self.have & band, raw, c), c


def _burst_at(proto: Protocol, rx: Sequence[RxFrame], i: int) -> Optional[List]:
    """The decoded frames of the burst starting at rx[i] (an AscKe), or None when the frames from
    there are not one of BURST_ORDERS with one message code."""
    for order in sorted(BURST_ORDERS, key=len, reverse=True):
        grp = rx[i:i + len(order)]
        if len(grp) != len(order):
            continue
        outs = [proto.decode_output(g.arbitration_id, g.data) for g in grp]
        if (all(x is not None for x in outs) and tuple(x.kind for x in outs) == order
                and len({x.code for x in outs}) == 1):
            return outs
    return None


def decode_outputs(proto: Protocol, rx: Sequence[RxFrame], n: int) -> Decoded:
    """Assemble the bursts (6 frames with one code, ending in AscHealth; 10 with the sigma
    frames, 8 with the innovation frames, 12 with both) into per-sample arrays."""
    bits = {k: np.zeros(n, np.uint32) for k in _PARAMS + _SIGMAS + ("innov_stat",)}
    u8 = lambda: np.zeros(n, np.uint8)     # noqa: E731
    have, has_innov = np.zeros(n, bool), np.zeros(n, bool)
    raw, conf, band, flags, state = u8(), u8(), u8(), u8(), u8()
    innov, direction, vflags = u8(), u8(), u8()
    source = np.full(n, SOURCE_NONE, np.uint8)
    bursts = extra = stray = 0
    i = 0
    while i < len(rx):
        r = rx[i]
        o = proto.decode_output(r.arbitration_id, r.data)
        if o is not None and o.kind == "health":
            extra += 1
            i += 1
            continue
        outs = _burst_at(proto, rx, i) if o is not None and o.kind == "Ke" else None
        if outs is None or not 0 <= r.sample < n:
            stray += 1
            i += 1
            continue
        s = r.sample
        have[s] = True
        for x in outs:
            if x.kind in bits:
                bits[x.kind][s] = x.bits
            elif x.kind == "verdict":
                v = Protocol.verdict_fields(x.bits)
                has_innov[s] = True
                innov[s], direction[s], source[s], vflags[s] = v["innov"], v["direction"], v["source"], v["flags"]
        d = Protocol.detection_fields(outs[-2].bits)
        raw[s], conf[s], band[s], flags[s] = d["raw"], d["confirmed"], d["band_valid"], d["flags"]
        state[s] = Protocol.health_fields(outs[-1].bits)["state"]
        bursts += 1
        i += len(outs)
    return Decoded(n, have, bits, raw, conf, band, flags, state, bursts, extra, stray,
                   has_innov, innov, direction, source, vflags)
