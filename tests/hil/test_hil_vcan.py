# SPDX-License-Identifier: MIT
"""HIL over real SocketCAN (vcan0): the same checks as tests/python/test_hil_pipe.py.

tvid-fw runs as ``tvid-fw --bus vcan0`` (spawned per test, stopped with SIGTERM so it prints
its exact counters); the host side is python-can's ``socketcan`` interface. Run through
``tests/hil/run_hil.py`` (natively where vcan0 exists, else in its QEMU guest). Over SocketCAN
the firmware's kernel receive filter passes only the two input identifiers, so foreign frames
never reach the application (its ``foreign`` counter stays 0); the host feeds only those
frames to its copy of the node (``SocketcanLink.reaches_node``).

Full TV12F and TV12S runs (8192 samples) for the equivalence, over either bus as the bus issue
asks; the fault runs use the first N_FAULT samples so the whole file fits the emulated VM's
time budget. Every wait is bounded.
"""
from __future__ import annotations

import io
import re
import subprocess
import sys
import threading
import time
from contextlib import redirect_stdout
from pathlib import Path

import can
import numpy as np
import pytest

from tvid.bus import bench as hilbench, hil
from tvid.bus.offline import offline_reference
from tvid.bus.protocol import to_wire_bits
from tvid.bus.stream import parse_fault
from hil_checks import check_common, in_order_expectation, kinds, same_as_offline

pytestmark = pytest.mark.vcan

REPO = Path(__file__).resolve().parents[2]
DBC = REPO / "protocol" / "tvid.dbc"
N_FULL = 8192
N_FAULT = 1000


@pytest.fixture(scope="module")
def fwp(tvid_fw) -> str:
    return str(tvid_fw)


@pytest.fixture(scope="module")
def clean(vcan_channel, fwp):
    """A fault-free N_FAULT-sample TV12F run over vcan and its offline reference."""
    h = hil.run(vcan_channel, seed=1, samples=N_FAULT, fw=fwp)
    res, conf = offline_reference(h.e32, h.u32)
    return h, res, conf


@pytest.mark.parametrize("condition,seed", [("TV12F", 1), ("TV12S", 2)])
def test_vcan_full_run_bit_identical_to_offline_pipeline(vcan_channel, fwp, condition, seed, record_property):
    h = hil.run(vcan_channel, condition=condition, seed=seed, fw=fwp)
    assert h.decoded.n == N_FULL
    check_common(h)
    res, conf = offline_reference(h.e32, h.u32)
    same_as_offline(h, res, conf)
    assert h.offline["identical"]
    c = h.stream.fw_counters[0]
    assert (c["frames"], c["samples"], c["lost"], c["rejected"], c["duplicate"]) == (2 * N_FULL, N_FULL, 0, 0, 0)
    for i, d in enumerate(res.detections):
        assert h.decoded.detection(i) == ((d.onset, d.confirmation) if d.confirmed else (None, None))
    record_property("lockstep_samples_per_s", round(N_FULL / h.stream.wall))


def test_vcan_fault_loss(vcan_channel, fwp):
    h = hil.run(vcan_channel, seed=1, samples=N_FAULT, fw=fwp, faults=[parse_fault("loss=0.05")], fault_seed=11)
    check_common(h)
    c, x = h.stream.fw_counters[0], in_order_expectation(h)
    assert (c["samples"], c["lost"], c["bridged"], c["gaps"]) == (x["samples"], x["lost"], x["bridged"], x["gaps"])
    assert c["lost"] > 0 and c["rejected"] == c["duplicate"] == c["late"] == 0
    assert np.array_equal(h.decoded.have, x["done"])


def test_vcan_fault_duplicates_swaps_reorder_window(vcan_channel, fwp, clean):
    _, res, conf = clean
    h = hil.run(vcan_channel, seed=1, samples=N_FAULT, fw=fwp, reorder=1, fault_seed=12,
                faults=[parse_fault("dup=0.1"), parse_fault("swap=0.5"), parse_fault("reorder=0.02")])
    check_common(h)
    c = h.stream.fw_counters[0]
    assert c["duplicate"] == kinds(h)["dup"] > 0
    assert c["lost"] == c["late"] == 0 and c["samples"] == N_FAULT
    same_as_offline(h, res, conf)


def test_vcan_fault_reordered_pairs_without_window(vcan_channel, fwp):
    h = hil.run(vcan_channel, seed=1, samples=N_FAULT, fw=fwp, faults=[parse_fault("reorder=0.02")], fault_seed=14)
    check_common(h)
    c = h.stream.fw_counters[0]
    seen, sw = set(), set()
    for f in h.stream.tx_frames:
        if f.kind in ("e", "u"):
            if f.sample not in seen and f.sample + 1 in seen:
                sw.add(f.sample)
            seen.add(f.sample)
    s, at0 = len(sw), int(0 in sw)
    assert s > 0
    assert (c["lost"], c["late"], c["bridged"]) == (s - at0, 2 * s, s - at0)


@pytest.mark.parametrize("faults", [("length", "type", "node", "service"), ("nan", "inf")])
def test_vcan_fault_rejected_frames(vcan_channel, fwp, faults):
    reason = {"length": "rej_length", "type": "rej_data_type", "node": "rej_node",
              "service": "rej_service", "nan": "rej_nonfinite", "inf": "rej_nonfinite"}
    h = hil.run(vcan_channel, seed=1, samples=N_FAULT, fw=fwp, fault_seed=15,
                faults=[parse_fault(f"{f}=0.01") for f in faults])
    check_common(h)
    c, x = h.stream.fw_counters[0], in_order_expectation(h)
    bad = [f for f in h.stream.tx_frames if f.kind == "bad"]
    assert c["rejected"] == len(bad) > 0
    for f in faults:
        n = sum(1 for b in bad if reason[b.fault] == reason[f])
        assert n > 0 and c[reason[f]] == n, f
    assert (c["samples"], c["lost"], c["bridged"], c["gaps"]) == (x["samples"], x["lost"], x["bridged"], x["gaps"])


def test_vcan_fault_flood_of_100000_foreign_frames(vcan_channel, fwp, clean, record_property):
    _, res, conf = clean
    t = time.monotonic()
    h = hil.run(vcan_channel, seed=1, samples=N_FAULT, fw=fwp, faults=[parse_fault("flood=100000")],
                fault_seed=17, timeout=10.0)
    record_property("flood_run_s", round(time.monotonic() - t, 1))
    check_common(h)
    sent_foreign = sum(1 for f, tt in zip(h.stream.tx_frames, h.stream.tx_times) if f.kind == "foreign" and tt is not None)
    assert sent_foreign == 100000
    c = h.stream.fw_counters[0]
    assert c["frames"] == 2 * N_FAULT and c["foreign"] == 0
    same_as_offline(h, res, conf)


def test_vcan_fault_firmware_killed_and_restarted(vcan_channel, fwp):
    K, N = 1000, 3000
    h = hil.run(vcan_channel, seed=1, samples=N, fw=fwp, faults=[parse_fault(f"kill={K}")])
    check_common(h)
    st = h.stream
    assert st.lifetimes == 2 and st.fw_counters[0] is None
    c = st.fw_counters[1]
    assert (c["frames"], c["samples"]) == (2 * (N - K), N - K)
    res, conf = offline_reference(h.e32, h.u32)
    same_as_offline(h, res, conf, slice(0, K))
    res2, _ = offline_reference(h.e32[K:], h.u32[K:])
    for name in ("Ke", "Kedot", "zeta", "omega"):
        assert np.array_equal(h.decoded.bits[name][K:], to_wire_bits(getattr(res2, name)))
    tail = slice(N - 500, N)
    for name in ("Ke", "Kedot"):
        assert np.max(np.abs(h.decoded.value(name)[tail] - getattr(res, name)[tail])) < 1e-3, name


def test_vcan_interface_down_and_up(vcan_channel, fwp):
    K, N = 500, 20                        # 20 slots with the interface down
    # `ip link` down/up can take over a second in the emulated VM: a gap timeout that long would
    # turn the outage into a resync (no "lost" count), so the loss is counted by message code here.
    h = hil.run(vcan_channel, seed=1, samples=N_FAULT, fw=fwp, faults=[parse_fault(f"down={K}:{N}")],
                gap_timeout=60.0)
    st = h.stream
    unsent = [f for f, t in zip(st.tx_frames, st.tx_times) if t is None]
    assert len(unsent) == 2 * N and {f.sample for f in unsent} == set(range(K, K + N))
    assert not st.stalled, f"{st.events}; tvid-fw stderr: {st.stderr[-4:]}"
    check_common(h)                      # tvid-fw survived (it printed its counters at the end)
    c = st.fw_counters[0]
    assert (c["lost"], c["gaps"], c["samples"]) == (N, 1, N_FAULT - N)


def test_vcan_realtime_100hz_latency(vcan_channel, fwp, hil_where, record_property):
    r = hilbench.bench_latency(vcan_channel, 500, fwp)
    assert r["n"] == 500, r
    for k in ("p50_ms", "p99_ms", "max_ms"):
        record_property(f"vcan_latency_{k}", round(r[k], 4))
    record_property("vcan_latency_host_clock_ms", r.get("host_clock_ms"))
    record_property("where", r["where"])
    assert r["frames_identical"] and r["n"] == 500
    assert r["clock"].startswith("kernel")
    # The p99 <= 1 ms target (HIL.md) is a figure recorded above, not a verdict: a tail percentile
    # follows the host's load (2 shared cores, the pytest suite and the assurance stages beside
    # this run, hosts 2.5x apart). What the test asserts is structural, with wide margins: a reply
    # that waited for the next 100 Hz sample or a poll would put the median near 10 ms, so the
    # median stays below half a sample period natively (measured 0.5-0.7 ms, tests/hil/README.md:
    # ~7x margin), and the tail below ten periods anywhere (emulated VM p99 measured 10 ms).
    if hil_where == "native":
        assert r["p50_ms"] < 5.0, r
    assert r["p99_ms"] < 100.0, r


def test_vcan_lockstep_throughput(vcan_channel, fwp, record_property):
    for w in (1, 16):
        r = hilbench.bench_throughput(vcan_channel, w, 1000, fwp, repeat=1)
        assert r["frames_identical"]
        record_property(f"vcan_lockstep_w{w}_samples_per_s", round(r["samples_per_s"]))


def test_vcan_log_python_can_and_cantools(vcan_channel, fwp, tmp_path):
    log = tmp_path / "vcan.log"
    h = hil.run(vcan_channel, seed=4, samples=400, fw=fwp, log_path=str(log),
                faults=[parse_fault("flood=200"), parse_fault("length=0.01")], fault_seed=3)
    check_common(h)
    st = h.stream
    sent = [(f.arbitration_id, f.data, f.extended) for f, t in zip(st.tx_frames, st.tx_times) if t is not None]
    recvd = [(r.arbitration_id, r.data, r.extended) for r in st.rx]
    msgs = list(can.LogReader(str(log)))
    frames = [(m.arbitration_id, bytes(m.data), m.is_extended_id) for m in msgs]
    assert sorted(frames) == sorted(sent + recvd)
    assert all(m.channel == vcan_channel for m in msgs)
    # cantools imports pyplot at start-up; in the emulated VM that alone takes minutes under load
    # (run_hil.py pre-builds matplotlib's font cache for it), hence the wide margin.
    with open(log) as fh:
        r = subprocess.run([sys.executable, "-m", "cantools", "decode", "-s", str(DBC)], stdin=fh,
                           capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == len(msgs)
    n_ke = 0
    for line, (ident, data, ext) in zip(lines, frames):
        if ident == 210 and not ext and len(data) == 8 and data[0] == 20:
            v = float(re.search(r"Ke: (\S+)", line).group(1))
            assert v == float(np.frombuffer(data[4:], ">f4")[0])
            n_ke += 1
    assert n_ke == h.decoded.bursts


def test_vcan_monitor_shows_live_parameters(vcan_channel, fwp):
    from tvid.cli import build_parser
    args = build_parser().parse_args(["monitor", "--bus", vcan_channel, "--count", "200", "--lines", "--interval", "0",
                          "--duration", "120"])
    buf = io.StringIO()
    rc = {}

    def mon():
        with redirect_stdout(buf):
            rc["rc"] = args.func(args)

    th = threading.Thread(target=mon, daemon=True)
    th.start()
    time.sleep(0.5)                         # the monitor's socket is bound
    h = hil.run(vcan_channel, seed=1, samples=600, fw=fwp)
    th.join(60.0)
    assert not th.is_alive(), "monitor did not stop after --count bursts"
    assert rc["rc"] == 0
    lines = buf.getvalue().strip().splitlines()
    assert len(lines) >= 200 and "200 bursts" in lines[-1] and "Kedot" in lines[-1]
    check_common(h)
