# SPDX-License-Identifier: MIT
"""The offline reference of a HIL run and the bitwise comparison with the firmware's outputs.

The reference is the offline ``tvid.Pipeline`` (double) on the float32 inputs converted back to
double -- exactly what the firmware's node feeds its pipeline when nothing is lost.
"""
from __future__ import annotations

from typing import Dict, Optional

import numpy as np

from tvid.bus.outputs import Decoded
from tvid.bus.protocol import SIGMA_OUTPUTS, to_wire_bits
from tvid.lib.pipeline import Config, Pipeline

__all__ = ["offline_reference", "compare_offline"]

def offline_reference(e32: np.ndarray, u32: np.ndarray, config: Optional[Config] = None,
                      ft32: Optional[np.ndarray] = None):
    """The offline ``tvid.Pipeline`` (double) on the float32 inputs converted back to double
    (ft too when given, as a firmware with ``--ft`` feeds it), plus its per-sample detection
    flags (band_valid, raw, confirmed) from the same C loop."""
    config = config if config is not None else Config()
    e = np.float32(e32).astype(np.float64)
    u = np.float32(u32).astype(np.float64)
    ft = None if ft32 is None else np.float32(ft32).astype(np.float64)
    pl = Pipeline(config, "double")
    res = pl.run(e, u, ft)
    # per-sample confirmed flag (RunResult keeps the confirmation index)
    nd = len(config.detectors)
    conf = np.zeros((len(e), nd), bool)
    for i, d in enumerate(res.detections):
        if d.confirmed:
            conf[d.confirmation:, i] = True
    return res, conf


def compare_offline(dec: Decoded, res, conf: np.ndarray) -> Dict[str, object]:
    """Bitwise comparison of the firmware's outputs with the offline run (every sample must have
    a burst; with the offline run's sigma, its four sigma frames and Converging too). Returns
    counts per field and the first mismatching sample of each."""
    out: Dict[str, object] = {"samples": int(dec.n), "bursts": int(dec.have.sum())}
    ok_all = bool(dec.have.all())
    for name in ("Ke", "Kedot", "zeta", "omega"):
        want = to_wire_bits(getattr(res, name))
        bad = np.flatnonzero(~dec.have | (dec.bits[name] != want))
        out[name] = int(dec.n - bad.size)
        out[name + "_first_bad"] = int(bad[0]) if bad.size else None
        ok_all &= bad.size == 0
    raw_off = np.zeros(dec.n, np.uint8)
    band_off = np.zeros(dec.n, np.uint8)
    conf_off = np.zeros(dec.n, np.uint8)
    for i, d in enumerate(res.detections):
        raw_off |= (d.raw.astype(np.uint8) << i)
        band_off |= (np.isfinite(d.centre).astype(np.uint8) << i)
        conf_off |= (conf[:, i].astype(np.uint8) << i)
    for name, a, b in (("raw", dec.raw, raw_off), ("confirmed", dec.confirmed, conf_off),
                       ("band_valid", dec.band_valid, band_off)):
        bad = np.flatnonzero(~dec.have | (a != b))
        out[name] = int(dec.n - bad.size)
        out[name + "_first_bad"] = int(bad[0]) if bad.size else None
        ok_all &= bad.size == 0
    if res.sigma is not None:          # Config.sigma: the four sigma frames and the Converging bit
        for j, name in enumerate(SIGMA_OUTPUTS.values()):
            got = dec.bits.get(name)
            bad = (np.arange(dec.n) if got is None
                   else np.flatnonzero(~dec.have | (got != to_wire_bits(res.sigma[:, j]))))
            out[name] = int(dec.n - bad.size)
            out[name + "_first_bad"] = int(bad[0]) if bad.size else None
            ok_all &= bad.size == 0
        bad = np.flatnonzero(~dec.have | (dec.converging != res.converging))
        out["converging"] = int(dec.n - bad.size)
        out["converging_first_bad"] = int(bad[0]) if bad.size else None
        ok_all &= bad.size == 0
    gv = dec.gains_valid
    bad = np.flatnonzero(~dec.have | (gv != res.valid) | (dec.nm_valid != res.valid_nm))
    out["validity"] = int(dec.n - bad.size)
    ok_all &= bad.size == 0
    # what is sent for invalid parameters (README: 0)
    inv = dec.have & ~gv
    out["invalid_sent_as_zero"] = bool(np.all(dec.bits["Ke"][inv] == 0) and np.all(dec.bits["Kedot"][inv] == 0)
                                       and np.all(dec.bits["zeta"][dec.have & ~dec.nm_valid] == 0))
    out["identical"] = bool(ok_all)
    return out
