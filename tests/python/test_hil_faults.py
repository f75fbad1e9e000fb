# SPDX-License-Identifier: MIT
"""HIL over the pipe bus, the faults: each fault on a full run with exact counters (the
firmware's own report, the health frames unwrapped, the firmware's own node run on the host
(tvid.lib.node.Node) and, where the fault allows, a count made here from the stream),
kill/restart, silences, malformed lines. The fixtures fw and clean_tv12f are conftest.py's.
"""
from __future__ import annotations

import can
import numpy as np
import pytest

from tvid.bus import hil
from tvid.bus.candump import format_line
from tvid.bus.canbus import PipeBus
from tvid.bus.firmware import parse_counters
from tvid.bus.offline import offline_reference
from tvid.bus.protocol import to_wire_bits
from tvid.bus.stream import build_stream, parse_fault
from tvid.lib.node import COUNTER_NAMES
from tvid.lib.pipeline import Config
from hil_checks import check_common, in_order_expectation, kinds, same_as_offline

N_FULL = 8192          # a full run: the 81.92 s measurement window at 100 Hz, no run-in


def test_fault_random_loss_5_percent(fw):
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault("loss=0.05")], fault_seed=11)
    check_common(h)
    c = h.stream.fw_counters[0]
    x = in_order_expectation(h)
    dropped = 2 * N_FULL - kinds(h).get("e", 0) - kinds(h).get("u", 0)
    assert 700 < dropped < 950                 # 5 % of 16384 frames
    assert (c["samples"], c["lost"], c["bridged"], c["gaps"]) == (x["samples"], x["lost"], x["bridged"], x["gaps"])
    assert c["gaps"] > 0 and c["bridged"] > 0        # both policies exercised
    assert c["rejected"] == c["duplicate"] == c["late"] == c["resyncs"] == 0
    assert c["frames"] == 2 * N_FULL - dropped
    # every processed sample got its burst, nothing else did; the last bursts flag Bridged right
    dec = h.decoded
    assert np.array_equal(dec.have, x["done"])
    assert int(((dec.flags & 0x20) != 0).sum()) > 0


def test_fault_duplicated_frames(fw, clean_tv12f):
    _, res, conf = clean_tv12f
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault("dup=0.1")], fault_seed=12)
    check_common(h)
    c = h.stream.fw_counters[0]
    ndup = kinds(h)["dup"]
    assert 1400 < ndup < 1900
    assert c["duplicate"] == ndup and c["late"] == 0 and c["lost"] == 0 and c["samples"] == N_FULL
    assert c["health_extra"] == 0
    same_as_offline(h, res, conf)          # duplicates change nothing


def test_fault_swapped_e_u_within_pairs(fw, clean_tv12f):
    _, res, conf = clean_tv12f
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault("swap=0.5")], fault_seed=13)
    check_common(h)
    c = h.stream.fw_counters[0]
    assert all(c[k] == 0 for k in ("rejected", "duplicate", "late", "lost", "resyncs"))
    same_as_offline(h, res, conf)


def _reordered(h):
    """Pairs (k, k+1) whose frames were sent k+1 first."""
    seen, out = set(), []
    for f in h.stream.tx_frames:
        if f.kind in ("e", "u"):
            if f.sample not in seen and f.sample + 1 in seen:
                out.append(f.sample)
            seen.add(f.sample)
    return sorted(set(out))


def test_fault_reordered_pairs_without_reorder_window(fw):
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault("reorder=0.02")], fault_seed=14)
    check_common(h)
    c = h.stream.fw_counters[0]
    swapped = _reordered(h)
    s = len(swapped)
    at0 = 1 if 0 in swapped else 0            # before the first sample there is nothing to give up
    assert 120 < s < 220
    # R = 0: sample k+1 completes first, k is given up (lost, bridged by hold), its 2 frames are late
    assert (c["lost"], c["late"], c["bridged"], c["samples"]) == (s - at0, 2 * s, s - at0, N_FULL - s)
    assert c["duplicate"] == 0 and c["gaps"] == 0


def test_fault_reordered_pairs_with_reorder_window(fw, clean_tv12f):
    _, res, conf = clean_tv12f
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault("reorder=0.02")], fault_seed=14, reorder=1)
    check_common(h)
    c = h.stream.fw_counters[0]
    assert all(c[k] == 0 for k in ("lost", "late", "duplicate", "bridged", "gaps"))
    assert c["samples"] == N_FULL
    same_as_offline(h, res, conf)           # a window of 1 sample puts every pair back in order


@pytest.mark.parametrize("fault,reason", [("length", "rej_length"), ("type", "rej_data_type"),
                                          ("node", "rej_node"), ("service", "rej_service")])
def test_fault_corrupted_frames(fw, fault, reason):
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault(f"{fault}=0.02")], fault_seed=15)
    check_common(h)
    c = h.stream.fw_counters[0]
    nbad = kinds(h)["bad"]
    assert 250 < nbad < 420
    assert c["rejected"] == c[reason] == nbad
    assert sum(c[k] for k in ("rej_rtr", "rej_length", "rej_data_type", "rej_service", "rej_node", "rej_nonfinite")) == nbad
    x = in_order_expectation(h)
    assert (c["samples"], c["lost"], c["bridged"], c["gaps"]) == (x["samples"], x["lost"], x["bridged"], x["gaps"])


@pytest.mark.parametrize("fault", ["nan", "inf"])
def test_fault_nonfinite_payloads(fw, fault):
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault(f"{fault}=0.02")], fault_seed=16)
    check_common(h)
    c = h.stream.fw_counters[0]
    nbad = kinds(h)["bad"]
    assert 250 < nbad < 420
    assert c["rejected"] == c["rej_nonfinite"] == nbad
    x = in_order_expectation(h)
    assert (c["samples"], c["lost"], c["bridged"], c["gaps"]) == (x["samples"], x["lost"], x["bridged"], x["gaps"])
    assert c["input_rejected"] == 0        # never reaches the estimator
    for name in ("Ke", "Kedot", "zeta", "omega"):    # nothing non-finite ever comes out
        v = h.decoded.bits[name][h.decoded.have]
        assert np.all((v & 0x7F800000) != 0x7F800000)


def test_fault_flood_of_100000_foreign_frames(fw, clean_tv12f):
    _, res, conf = clean_tv12f
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault("flood=100000")], fault_seed=17)
    check_common(h)
    c = h.stream.fw_counters[0]
    k = kinds(h)
    assert k["foreign"] == 100000
    assert c["foreign"] == 100000 and c["frames"] == 100000 + 2 * N_FULL
    assert all(c[x] == 0 for x in ("rejected", "duplicate", "late", "lost"))
    same_as_offline(h, res, conf)
    # the flood includes the firmware's own output identifiers and extended ones
    ids = {(f.arbitration_id, f.extended) for f in h.stream.tx_frames if f.kind == "foreign"}
    assert any(e for _, e in ids) and any((i, False) in ids for i in range(210, 216))


def test_fault_firmware_killed_and_restarted_resumes_and_reconverges(fw, clean_tv12f):
    _, res, conf = clean_tv12f
    K = 4000
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault(f"kill={K}")])
    check_common(h)
    st = h.stream
    assert st.lifetimes == 2 and st.fw_counters[0] is None          # SIGKILL: no last words
    c = st.fw_counters[1]
    assert (c["frames"], c["samples"], c["lost"]) == (2 * (N_FULL - K), N_FULL - K, 0)
    # before the kill: the uninterrupted run; after: a fresh pipeline on the inputs from K on
    same_as_offline(h, res, conf, slice(0, K))
    res2, conf2 = offline_reference(h.e32[K:], h.u32[K:])
    dec = h.decoded
    for name in ("Ke", "Kedot", "zeta", "omega"):
        assert np.array_equal(dec.bits[name][K:], to_wire_bits(getattr(res2, name)))
    # re-converged: the last 10 s agree with the uninterrupted run (forgetting, memory 2.56 s)
    tail = slice(N_FULL - 1000, N_FULL)
    for name in ("Ke", "Kedot"):
        a = dec.value(name)[tail]
        b = getattr(res, name)[tail]
        assert np.max(np.abs(a - b)) < 1e-4 * max(1.0, np.max(np.abs(b))), name
    assert dec.gains_valid[tail].all()


def test_fault_silence_longer_than_gap_timeout_resynchronises(fw):
    K, N = 3000, 150                       # 1.5 s without a frame (timeout 1.0 s)
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault(f"silence={K}:{N}")])
    check_common(h)
    c = h.stream.fw_counters[0]
    assert (c["resyncs"], c["gaps"], c["lost"], c["samples"]) == (1, 1, 0, N_FULL)
    dec = h.decoded
    stale = np.flatnonzero((dec.flags & 0x10) != 0)
    nk = Config().nk
    assert stale[0] == K and np.array_equal(stale, np.arange(K, K + stale.size))
    assert stale.size == nk + 1      # the delay line re-fills with nk + 2 samples; the last one estimates
    assert np.all(dec.state[stale] == 2) and (dec.flags[stale[-1] + 1] & 0x08)


def test_fault_silence_shorter_than_gap_timeout_changes_nothing(fw, clean_tv12f):
    _, res, conf = clean_tv12f
    h = hil.run("pipe", seed=1, fw=fw, faults=[parse_fault("silence=3000:50")])
    check_common(h)
    assert h.stream.fw_counters[0]["resyncs"] == 0
    same_as_offline(h, res, conf)


def test_end_of_stream_finishes_the_reorder_window(fw, proto):
    """--fw-reorder 2 and the e frame of the last-but-one sample lost: the last sample waits in
    the window behind it when the input ends; tvid-fw's tvid_node_finish() at EOF processes it
    and counts the missing one lost (bridged by hold), and the host, finishing its node too,
    expects exactly that burst. Counted here from the sent stream as well."""
    from tvid.bus.links import PipeLink
    from tvid.bus.outputs import decode_outputs
    from tvid.bus.runner import run_stream
    from tvid.bus.stream import build_stream
    from tvid.bus.firmware import fw_args_from_config
    n = 300
    _s, e32, u32 = hil.simulate_inputs("TV12F", 0.0, 1, 0.15, n)
    slots = build_stream(proto, e32, u32)
    slots[n - 2] = [f for f in slots[n - 2] if f.kind != "e"]          # sample n-2 never completes
    config = Config()
    link = PipeLink(fw, fw_args_from_config(config, reorder=2))
    st = run_stream(link, proto, slots, config=config, reorder=2)
    dec = decode_outputs(proto, st.rx, n)
    h = hil.HilRun(st, dec, None, None, config, "pipe", "lockstep", [], None, e32, u32)
    check_common(h)
    # the last burst came from finish() on both sides (no sent frame triggered it)
    fin = [x for x in st.expected if x[2] == -1]
    assert len(fin) == 6 and fin[-1][1][3] == (n - 1) & 0xFF
    # independently of the node: what was sent
    x = in_order_expectation(h)
    c = st.fw_counters[0]
    assert (x["samples"], x["lost"], x["bridged"], x["gaps"]) == (n - 1, 1, 1, 0)
    assert (c["samples"], c["lost"], c["bridged"], c["gaps"]) == (x["samples"], x["lost"], x["bridged"], x["gaps"])
    assert np.array_equal(dec.have, x["done"]) and not dec.have[n - 2] and dec.have[n - 1]
    assert dec.flags[n - 1] & 0x20                                    # Bridged
    assert st.health_counts["lost"] == 1


def test_malformed_text_lines_are_counted_and_skipped(fw, proto):
    bus = PipeBus(fw)
    try:
        fe, fu = proto.sample_frames(0, 0.1, 0.2)
        bus.send_lines(b"not a frame\n(1.0) vcan0 0C8#" + b"00" * 9 + b"\n" +
                       format_line(can.Message(timestamp=1.0, arbitration_id=proto.e_id, is_extended_id=False, data=fe)).encode() +
                       format_line(can.Message(timestamp=1.0, arbitration_id=proto.u_id, is_extended_id=False, data=fu)).encode())
        got = [bus.recv(5.0) for _ in range(6)]
        assert all(m is not None for m in got)
        bus.close_input(5.0)
    finally:
        bus.shutdown()
    c = parse_counters(bus.stderr_lines)
    assert c["bad_lines"] == 2 and c["samples"] == 1 and bus.returncode == 0


def test_node_counters_cover_every_firmware_counter(fw):
    h = hil.run("pipe", seed=3, fw=fw, samples=2000, faults=[parse_fault("loss=0.03"), parse_fault("dup=0.03"),
                                                               parse_fault("nan=0.01"), parse_fault("reorder=0.01")],
                fault_seed=21)
    check_common(h)
    fc = h.stream.fw_counters[0]
    assert set(COUNTER_NAMES) <= set(fc)
