# SPDX-License-Identifier: MIT
"""The firmware's output frames as per-sample arrays: bursts assembled and decoded.

:func:`decode_outputs` groups the received frames into bursts (``AscKe``, ``AscKedot``,
``AscZetaNm``, ``AscOmegaNm``, [the four ``AscSigma*`` of ``tvid-fw --sigma``], ``AscDetection``,
``AscHealth``, one message code) and decodes
them with :class:`tvid.bus.protocol.Protocol` into a :class:`Decoded`, indexed by host sample.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from tvid.bus.links import RxFrame
from tvid.bus.protocol import SIGMA_OUTPUTS, Protocol

__all__ = ["Decoded", "decode_outputs"]

@dataclass
class Decoded:
    """Per-sample view of the firmware's outputs (index = host sample index)."""
    n: int
    have: np.ndarray           # a burst was received for the sample
    bits: Dict[str, np.ndarray]   # Ke, Kedot, zeta, omega (sigma_Ke ... sigma_omega): float32 patterns
    raw: np.ndarray            # detection byte 4
    confirmed: np.ndarray      # byte 5
    band_valid: np.ndarray     # byte 6
    flags: np.ndarray          # byte 7
    state: np.ndarray          # health byte 4
    bursts: int
    extra_health: int
    stray: int                 # frames that are no tvid output or do not fit a burst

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

    def detection(self, i: int) -> Tuple[Optional[int], Optional[int]]:
        """(onset, confirmation) sample indices of detector i from the bits, or (None, None)."""
        conf = np.flatnonzero(self.have & (((self.confirmed >> i) & 1) != 0))
        if conf.size == 0:
            return None, None
        c = int(conf[0])
        raw = ((self.raw >> i) & 1) != 0
        band = ((self.band_valid >> i) & 1) != 0
        onset = c
        j = c
        while j >= 0:
            if not self.have[j] or not band[j]:
                j -= 1
                continue
            if not raw[j]:
                break
            onset = j
            j -= 1
        return onset, c


def decode_outputs(proto: Protocol, rx: Sequence[RxFrame], n: int) -> Decoded:
    """Assemble the bursts (6 frames with one code, ending in AscHealth; 10 with the sigma
    frames) into per-sample arrays."""
    sig = tuple(SIGMA_OUTPUTS.values())
    bits = {k: np.zeros(n, np.uint32) for k in ("Ke", "Kedot", "zeta", "omega") + sig}
    have = np.zeros(n, bool)
    raw = np.zeros(n, np.uint8)
    conf = np.zeros(n, np.uint8)
    band = np.zeros(n, np.uint8)
    flags = np.zeros(n, np.uint8)
    state = np.zeros(n, np.uint8)
    order = ("Ke", "Kedot", "zeta", "omega", "detection", "health")
    orders = {6: order, 10: order[:4] + sig + order[4:]}
    bursts = extra = stray = 0
    i = 0
    while i < len(rx):
        r = rx[i]
        o = proto.decode_output(r.arbitration_id, r.data)
        if o is None:
            stray += 1
            i += 1
            continue
        if o.kind == "health":
            extra += 1
            i += 1
            continue
        nb = 10 if o.kind == "Ke" and i + 4 < len(rx) and rx[i + 4].arbitration_id in proto.kinds \
            and proto.kinds[rx[i + 4].arbitration_id] == sig[0] else 6
        grp = rx[i:i + nb]
        outs = [proto.decode_output(g.arbitration_id, g.data) for g in grp]
        if (len(grp) == nb and all(x is not None for x in outs) and [x.kind for x in outs] == list(orders[nb])
                and len({x.code for x in outs}) == 1 and 0 <= r.sample < n):
            s = r.sample
            have[s] = True
            for x in outs[:-2]:
                bits[x.kind][s] = x.bits
            d = Protocol.detection_fields(outs[-2].bits)
            raw[s], conf[s], band[s], flags[s] = d["raw"], d["confirmed"], d["band_valid"], d["flags"]
            state[s] = Protocol.health_fields(outs[-1].bits)["state"]
            bursts += 1
            i += nb
        else:
            stray += 1
            i += 1
    return Decoded(n, have, bits, raw, conf, band, flags, state, bursts, extra, stray)
