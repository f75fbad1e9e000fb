# SPDX-License-Identifier: MIT
"""The offline reference of a HIL run and the bitwise comparison with the firmware's outputs.

The reference is the offline ``tvid.Pipeline`` (double) on the float32 inputs converted back to
double -- exactly what the firmware's node feeds its pipeline when nothing is lost. With
``Config.innov`` the innovation detector's per-sample flags, direction and the verdict's source
come from the same C loop (``tvid_pipeline_run``'s innov rows: :func:`innov_rows`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from tvid.bus.outputs import Decoded
from tvid.bus.protocol import SIGMA_OUTPUTS, SOURCE_INNOV, SOURCE_NONE, to_wire_bits
from tvid.lib.backend import backend
from tvid.lib.pipeline import Config, Pipeline, TvidError, c_config, status_name

__all__ = ["offline_reference", "compare_offline", "innov_rows", "InnovRows"]


@dataclass
class InnovRows:
    """The innovation detector and the verdict per sample, as the C pipeline writes its rows
    (tvid_pipeline_run): flags (TVID_RUN_INNOV_VALID | _RAW | _CONFIRMED | _CONFIRMED_NOW), the
    direction that gave T, and the verdict's source in the protocol's codes (a detector index,
    SOURCE_INNOV, SOURCE_NONE before the verdict)."""
    flags: np.ndarray
    direction: np.ndarray
    source: np.ndarray
    valid: int
    raw: int
    confirmed_now: int
    now: int                    # TVID_RUN_CONFIRMED_NOW's bit value

    def bit(self, name: str) -> np.ndarray:
        lib = backend("double")[1]
        return (self.flags & getattr(lib, name)) != 0


def innov_rows(e: np.ndarray, u: np.ndarray, config: Config, ft: Optional[np.ndarray] = None) -> InnovRows:
    """Run a fresh double ``tvid_pipeline_t`` of ``config`` over e, u (ft) writing only the innov
    rows: the offline side of the innovation detector's frames, from libtvid's own loop."""
    ffi, lib = backend("double")
    pl = ffi.new("tvid_pipeline_t *")
    s = lib.tvid_pipeline_init(pl, c_config(config, "double"))
    if s != 0:
        raise TvidError(s, "invalid pipeline configuration", status_name(s, "double"))
    n = len(e)
    flags, direction, verdict = (np.zeros(n, np.uint8) for _ in range(3))
    out = ffi.new("tvid_pipeline_run_t *")         # zeroed: every other row not written
    keep = [ffi.from_buffer("uint8_t[]", a) for a in (flags, direction, verdict)]
    out.innov_flags, out.innov_dir, out.verdict = keep
    ed, ud = (np.ascontiguousarray(x, dtype=np.float64) for x in (e, u))
    fd = ffi.NULL if ft is None else ffi.from_buffer("double[]", np.ascontiguousarray(ft, dtype=np.float64))
    s = lib.tvid_pipeline_run(pl, ffi.from_buffer("double[]", ed), ffi.from_buffer("double[]", ud), fd, n, out)
    if s != 0:
        raise TvidError(s, "tvid_pipeline_run", status_name(s, "double"))
    source = np.where(verdict == lib.TVID_RUN_NO_VERDICT, SOURCE_NONE,
                      np.where(verdict == lib.TVID_VERDICT_INNOV, SOURCE_INNOV, verdict)).astype(np.uint8)
    return InnovRows(flags, direction, source, int(lib.TVID_RUN_INNOV_VALID), int(lib.TVID_RUN_RAW),
                     int(lib.TVID_RUN_CONFIRMED), int(lib.TVID_RUN_CONFIRMED_NOW))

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


def compare_offline(dec: Decoded, res, conf: np.ndarray,
                    rows: Optional[InnovRows] = None) -> Dict[str, object]:
    """Bitwise comparison of the firmware's outputs with the offline run (every sample must have
    a burst; with the offline run's sigma, its four sigma frames and Converging too). Returns
    counts per field and the first mismatching sample of each. ``rows`` (:func:`innov_rows`, with
    Config.innov): the innovation and verdict frames too."""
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
    if rows is not None:               # Config.innov: AscInnovation and AscVerdict
        ok_all &= _compare_innov(dec, res, rows, out)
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


def _count(out: Dict[str, object], name: str, bad: np.ndarray, n: int) -> bool:
    out[name] = int(n - bad.size)
    out[name + "_first_bad"] = int(bad[0]) if bad.size else None
    return bad.size == 0


def _compare_innov(dec: Decoded, res, rows: InnovRows, out: Dict[str, object]) -> bool:
    """AscInnovation and AscVerdict against the offline run (``rows``: :func:`innov_rows`): T bit
    for bit (0 where not valid), the four innovation bits, the direction, the verdict's source,
    its flags (detected from the source, now at its first sample) and Retrieved."""
    n, miss = dec.n, ~dec.has_innov
    ok = _count(out, "innov_stat", np.flatnonzero(miss | (dec.bits["innov_stat"] != to_wire_bits(
        np.where(np.isfinite(res.innov_stat), res.innov_stat, 0.0)))), n)
    # byte 4 is the run's innov_flags: the TVID_RUN_INNOV_* bits are the protocol's bits 0..3
    ok &= _count(out, "innov_flags", np.flatnonzero(miss | (dec.innov != rows.flags)), n)
    ok &= _count(out, "innov_direction", np.flatnonzero(
        miss | (dec.direction != np.where((rows.flags & rows.valid) != 0, rows.direction, 0))), n)
    detected = rows.source != SOURCE_NONE
    first = np.flatnonzero(detected)
    now = np.zeros(n, bool)
    if first.size:
        now[first[0]] = True
    want_flags = detected.astype(np.uint8) | (now.astype(np.uint8) << 1) | (res.retrieved.astype(np.uint8) << 2)
    ok &= _count(out, "verdict_source", np.flatnonzero(miss | (dec.source != rows.source)), n)
    ok &= _count(out, "verdict_flags", np.flatnonzero(miss | (dec.vflags != want_flags)), n)
    return bool(ok)
