# SPDX-License-Identifier: MIT
"""Checks shared by the HIL tests over the candump pipe (tests/python/test_hil_pipe.py) and over
real SocketCAN (tests/hil/test_hil_vcan.py). Each test directory's conftest.py puts this
directory on sys.path. These are the tests' own oracles, independent of the firmware's node
(run on the host by the stream runner) where they say so."""
from __future__ import annotations

import numpy as np

from tvid.bus import hil
from tvid.bus.protocol import to_wire_bits
from tvid.lib.backend import backend


def check_common(h: hil.HilRun) -> None:
    """What every run must satisfy: every frame as the firmware's node run on the host emits it, counters exact, health
    counters equal to the firmware's, no stall, no stray output, no bad lines; on SocketCAN
    the kernel filter keeps every foreign frame away."""
    st = h.stream
    assert not st.stalled, f"{st.events}; tvid-fw stderr: {st.stderr[-4:]}"
    bad = st.mismatches()
    assert not bad, f"{len(bad)} frames differ from the host-side node's, first at {bad[0]}: {st.events}"
    assert st.counter_mismatches() == []
    last = st.fw_counters[-1]
    assert last is not None, f"tvid-fw printed no counters: {st.stderr[-3:]}"
    assert last["bad_lines"] == 0 and last["tx_errors"] == 0
    lib = backend("double")[1]
    per_burst = ((lib.TVID_NODE_BURST_SIGMA_LEN if h.config.sigma else lib.TVID_NODE_BURST_LEN)
                 + (lib.TVID_NODE_BURST_INNOV_LEN - lib.TVID_NODE_BURST_LEN if h.config.innov is not None else 0))
    assert last["tx_frames"] == per_burst * last["bursts"] + last["health_extra"]
    if h.bus != "pipe":
        assert last["foreign"] == 0
    tot = st.node_total()
    hc = st.health_counts
    assert (hc["rejected"], hc["lost"], hc["duplicates"]) == (tot["rejected"], tot["lost"],
                                                              tot["duplicate"] + tot["late"])
    assert h.decoded.stray == 0
    assert h.decoded.bursts == tot["bursts"]


def same_as_offline(h: hil.HilRun, res, conf, samples=slice(None)) -> None:
    """The firmware's outputs bit-identical to the offline pipeline on the same float32 inputs."""
    dec = h.decoded
    idx = np.arange(dec.n)[samples]
    assert dec.have[idx].all()
    for name in ("Ke", "Kedot", "zeta", "omega"):
        bad = np.flatnonzero(dec.bits[name][idx] != to_wire_bits(getattr(res, name))[idx])
        assert bad.size == 0, f"{name}: {bad.size} samples differ, first {idx[bad[0]]}"
    for i, d in enumerate(res.detections):
        assert np.array_equal(((dec.raw[idx] >> i) & 1) == 1, d.raw[idx]), d.detector.name
        assert np.array_equal(((dec.confirmed[idx] >> i) & 1) == 1, conf[idx, i]), d.detector.name
    assert np.array_equal(dec.gains_valid[idx], res.valid[idx])
    assert np.array_equal(dec.nm_valid[idx], res.valid_nm[idx])


def in_order_expectation(h: hil.HilRun, max_hold: int = 2) -> dict:
    """Counters of an in-order stream (no reordering, no timeouts), counted here from what was
    sent, independently of the node: a sample is processed when both its e and u
    arrived intact; the samples between the first synchronised code and the last processed one
    that were not are lost; a run of lost samples after a processed one is bridged (<= H) or
    a gap (> H)."""
    n = h.decoded.n
    got_e = np.zeros(n, bool)
    got_u = np.zeros(n, bool)
    first = None
    for f, t in zip(h.stream.tx_frames, h.stream.tx_times):
        if t is None or f.kind not in ("e", "u"):
            continue
        (got_e if f.kind == "e" else got_u)[f.sample] = True
        first = f.sample if first is None else first
    done = got_e & got_u
    proc = np.flatnonzero(done)
    lost = bridged = gaps = 0
    run = 0
    seen = False
    for k in range(first, int(proc[-1]) + 1):
        if done[k]:
            if run and seen:
                if run <= max_hold:
                    bridged += run
                else:
                    gaps += 1
            run = 0
            seen = True
        else:
            lost += 1
            run += 1
    return {"samples": int(proc.size), "lost": lost, "bridged": bridged, "gaps": gaps, "done": done}


def kinds(h) -> dict:
    """Frames sent, by kind."""
    out = {}
    for f in h.stream.tx_frames:
        out[f.kind] = out.get(f.kind, 0) + 1
    return out
