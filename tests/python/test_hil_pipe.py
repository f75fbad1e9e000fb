# SPDX-License-Identifier: MIT
"""HIL over the pipe bus: tvid-fw --bus pipe behind python-can's "tvid-pipe" interface.

Equivalence on full TV12F and TV12S runs (bit for bit against the offline tvid.Pipeline on the
float32 inputs), the log read back by python-can and by ``cantools decode``, the CLI, the
forcing function on the bus; the faults are test_hil_faults.py's, the fixtures (fw, proto,
clean_tv12f) conftest.py's. Deterministic seeds; every wait bounded. A missing tvid-fw is a
failure, not a skip.
"""
from __future__ import annotations

import argparse
import io
import os
import re
import select
import signal
import subprocess
import sys
import time
from contextlib import redirect_stdout
from dataclasses import replace
from pathlib import Path

import can
import numpy as np
import pytest

from tvid.bus import hil
from tvid.bus.candump import format_line, parse_line
from tvid.bus.canbus import PipeBus
from tvid.bus.firmware import FirmwareExited, parse_counters
from tvid.bus.offline import offline_reference
from tvid.bus.protocol import Protocol
from tvid.bus.stream import build_stream, parse_fault
from tvid.bus.summary import summary
from tvid.lib.pipeline import _METHODS as METHODS, Config
from hil_checks import check_common, kinds, same_as_offline

REPO = Path(__file__).resolve().parents[2]
DBC = REPO / "protocol" / "tvid.dbc"
N_FULL = 8192          # a full run: the 81.92 s measurement window at 100 Hz, no run-in


# ---------------------------------------------------------------------------------------------
# python-can plugin, PipeBus mechanics, codec fast paths
# ---------------------------------------------------------------------------------------------

def test_pipebus_is_the_tvid_pipe_python_can_interface(fw, proto):
    bus = can.Bus(interface="tvid-pipe", channel=fw)
    try:
        assert isinstance(bus, PipeBus) and bus.alive()
        fe, fu = proto.sample_frames(7, 0.5, -0.25)
        bus.send(can.Message(arbitration_id=proto.e_id, is_extended_id=False, data=fe))
        bus.send(can.Message(arbitration_id=proto.u_id, is_extended_id=False, data=fu))
        got = [bus.recv(timeout=5.0) for _ in range(6)]
        assert all(m is not None for m in got)
        assert [m.arbitration_id for m in got] == list(proto.output_ids)
        assert all(m.data[3] == 7 and m.dlc == 8 and not m.is_extended_id for m in got)
        assert bus.recv(timeout=0.05) is None
        assert bus.close_input(timeout=5.0) == 0
    finally:
        bus.shutdown()
    c = parse_counters(bus.stderr_lines)
    assert c["frames"] == 2 and c["samples"] == 1 and c["bursts"] == 1
    assert bus.returncode == 0


def test_pipebus_recv_without_waiting_reads_what_the_firmware_wrote(fw, proto):
    """recv(timeout=0) polls: it returns a frame the firmware has already written (it used to
    return None until a waiting recv read the pipe)."""
    bus = PipeBus(fw)
    try:
        fe, fu = proto.sample_frames(3, 0.5, -0.25)
        bus.send(can.Message(arbitration_id=proto.e_id, is_extended_id=False, data=fe))
        bus.send(can.Message(arbitration_id=proto.u_id, is_extended_id=False, data=fu))
        ready = select.select([bus.firmware.stdout_fd], [], [], 30.0)[0]  # written, not read
        assert ready and bus.pending() == 0
        m = bus.recv(timeout=0)
        assert m is not None and m.arbitration_id == proto.output_ids[0]
        assert bus.close_input(timeout=5.0) == 0
    finally:
        bus.shutdown()


def test_pipebus_firmware_death_is_an_error_not_a_hang(fw, proto):
    bus = PipeBus(fw)
    try:
        bus.kill(signal.SIGKILL)
        bus.start()                     # restartable
        assert bus.alive() and bus.starts == 2
        os.kill(bus.pid, signal.SIGKILL)
        # The death is noticed, not waited out: recv raises long before its (wide) timeout.
        # 30 s of margin below the 60 s timeout: a loaded machine cannot fail this.
        t = time.monotonic()
        with pytest.raises(FirmwareExited) as ei:
            bus.recv(timeout=60.0)
        assert time.monotonic() - t < 30.0
        assert ei.value.returncode == -signal.SIGKILL
        with pytest.raises(can.CanOperationError):
            bus.send(can.Message(arbitration_id=proto.e_id, is_extended_id=False, data=bytes(8)))
    finally:
        bus.shutdown()


def test_pipebus_send_is_bounded_when_the_firmware_stops_reading(fw):
    bus = PipeBus(fw)
    try:
        os.kill(bus.pid, signal.SIGSTOP)
        big = b"(1.000000) vcan0 123#00\n" * 200000          # far beyond a pipe buffer
        # Bounded, not hung: unbounded, the write into the stopped reader's full pipe never
        # returns, so a 30 s bound on a 0.5 s timeout checks the same while a loaded machine
        # (the assertion was 3 s) cannot fail it.
        t = time.monotonic()
        with pytest.raises(can.CanOperationError):
            bus.send_lines(big, timeout=0.5)
        assert time.monotonic() - t < 30.0
        os.kill(bus.pid, signal.SIGCONT)
    finally:
        bus.shutdown()
    assert bus.returncode is not None


def test_candump_line_parser_is_strict():
    m = parse_line(b"(1436509053.249713) vcan0 0C8#0A02000542280000")
    assert (m.arbitration_id, m.is_extended_id, bytes(m.data), m.channel) == (0xC8, False, bytes.fromhex("0A02000542280000"), "vcan0")
    assert m.timestamp == pytest.approx(1436509053.249713)
    assert parse_line(b"(1.0) vcan0 12345678#01 T").is_extended_id
    for bad in (b"", b"garbage", b"(1.0) vcan0 0C8#0A0", b"(1.0) vcan0 0C8#" + b"00" * 9,
                b"(1.0) vcan0 C8#00", b"(1.0) vcan0 0C8##100", b"(1.0) vcan0 0C8#R", b"1.0 vcan0 0C8#00"):
        assert parse_line(bad) is None, bad
    line = format_line(can.Message(timestamp=2.5, arbitration_id=0x0D7, is_extended_id=False, data=b"\x01\xab"))
    assert line == "(2.500000) vcan0 0D7#01AB\n"


def test_fast_codec_matches_cantools(proto, clean_tv12f):
    db = proto.db
    h = clean_tv12f[0]
    rng = np.random.default_rng(5)
    for k in rng.integers(0, h.decoded.n, 50):
        fe, fu = proto.sample_frames(int(k), float(h.e32[k]), float(h.u32[k]))
        want_e = db.get_message_by_name("PlantE").encode(
            {"NodeId": 10, "DataType": 2, "ServiceCode": 0, "MessageCode": int(k) & 255, "e": float(h.e32[k])})
        assert fe == want_e
        assert db.decode_message(proto.u_id, fu)["u"] == float(h.u32[k])
    for r in h.stream.rx[:600]:
        o = proto.decode_output(r.arbitration_id, r.data)
        ref = proto.decode(r.arbitration_id, r.data)
        assert ref["MessageCode"] == o.code and ref["NodeId"] == o.node == 20
        if o.value is not None:
            sig = {"Ke": "Ke", "Kedot": "Kedot", "zeta": "zeta_nm", "omega": "omega_nm"}[o.kind]
            assert ref[sig] == o.value
        elif o.kind == "detection":
            f = Protocol.detection_fields(o.bits)
            assert f["raw"] == ref["Det0Raw"] | ref["Det1Raw"] << 1
            assert f["gains_valid"] == ref["GainsValid"] and f["stale"] == ref["Stale"]
        else:
            f = Protocol.health_fields(o.bits)
            assert (f["state"], f["rejected"], f["lost"], f["duplicates"]) == (
                ref["State"], ref["RejectedFrames"], ref["LostSamples"], ref["DuplicateFrames"])


# ---------------------------------------------------------------------------------------------
# Equivalence
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("condition,seed", [("TV12F", 1), ("TV12S", 2)])
def test_full_run_bit_identical_to_offline_pipeline(fw, condition, seed, clean_tv12f):
    h = clean_tv12f[0] if (condition, seed) == ("TV12F", 1) else hil.run("pipe", condition=condition, seed=seed, fw=fw)
    assert h.decoded.n == N_FULL
    check_common(h)
    # the reference: tvid.Pipeline (double) on float32(e), float32(u) converted back to double
    e = np.float32(h.sim.e).astype(np.float64)
    u = np.float32(h.sim.u).astype(np.float64)
    from tvid import Pipeline
    res = Pipeline(Config()).run(e, u)
    conf = offline_reference(h.e32, h.u32)[1]
    same_as_offline(h, res, conf)
    assert h.offline["identical"] and h.offline["Ke"] == N_FULL
    # invalid parameters travel as 0 (protocol/README.md); valid ones are what float32() gives
    dec = h.decoded
    assert np.all(dec.bits["Ke"][~res.valid] == 0) and np.all(dec.bits["zeta"][~res.valid_nm] == 0)
    assert np.array_equal(dec.value("Kedot")[res.valid], np.float32(res.Kedot[res.valid]).astype(np.float64))
    c = h.stream.fw_counters[0]
    assert (c["frames"], c["samples"], c["bursts"], c["lost"], c["rejected"], c["duplicate"]) == (2 * N_FULL, N_FULL, N_FULL, 0, 0, 0)
    # the detections the firmware reports are the offline ones
    for i, d in enumerate(res.detections):
        on, cf = dec.detection(i)
        assert (on, cf) == ((d.onset, d.confirmation) if d.confirmed else (None, None)), d.detector.name


def test_full_run_with_sigma_bit_identical_and_decoded_by_cantools(fw, proto):
    """tvid hil --sigma: tvid-fw --sigma-level publishes the four sigma frames and Converging;
    they are the offline pipeline's (Config(sigma=True)) bit for bit, the other outputs stay the
    paper's, and cantools decodes the sigma frames from the DBC to the same float32 values."""
    cfg = Config(sigma=True, sigma_level=0.3)
    h = hil.run("pipe", condition="TV12F", seed=1, fw=fw, config=cfg, samples=2000)
    check_common(h)
    assert h.offline["identical"], h.offline
    assert h.offline["converging"] == 2000 and h.offline["sigma_Kedot"] == 2000
    ref = tvid_pipeline_on(h, cfg)
    plain = tvid_pipeline_on(h, Config())
    assert np.array_equal(ref.Ke, plain.Ke) and np.array_equal(ref.Kedot, plain.Kedot)
    dec = h.decoded
    conv = np.flatnonzero(dec.converging)
    assert conv.size > 0 and np.array_equal(dec.converging, ref.converging)
    ok = np.isfinite(ref.sigma[:, 1])
    assert ok.sum() > 1000
    assert np.array_equal(dec.value("sigma_Kedot")[ok], ref.sigma[ok, 1].astype(np.float32))
    # cantools on the received frames, in order (lockstep, one burst per sample): each sample's
    # AscSigmaKedot decodes from the DBC to the float32 tvid's decoder gave it
    sid = proto.db.get_message_by_name("AscSigmaKedot").frame_id
    vals = [proto.db.decode_message(sid, r.data)["sigma_Kedot"] for r in h.stream.rx if r.arbitration_id == sid]
    assert len(vals) == 2000
    assert np.array_equal(np.float32(vals), np.float32(dec.value("sigma_Kedot")))
    with pytest.raises(ValueError, match="one --sigma-level"):
        hil.run("pipe", fw=fw, config=Config(sigma=True, sigma_level={"Ke": 0.2, "Kedot": 0.3}), samples=10)


def test_gated_detectors_on_the_bus_are_the_offline_ones(fw):
    """tvid-fw --det ...,gate=X: the detectors gated on the uncertainty detect on the bus as the
    offline pipeline does (Config(sigma=True) with Detector.gate), and the gate changes them."""
    from tvid import Detector
    dets = [Detector("Kedot", "MA", delta=0.004, dT=0.25, n_s=250, gate=0.05),
            Detector("TL", "MA", delta=0.05, dT=0.25, n_s=250, gate=0.08),
            Detector("Kedot", "MA", delta=0.004, dT=0.25, n_s=250)]
    cfg = Config(sigma=True, detectors=dets)
    h = hil.run("pipe", condition="TV12F", seed=1, fw=fw, config=cfg, samples=4000)
    check_common(h)
    assert h.offline["identical"], h.offline
    ref = tvid_pipeline_on(h, cfg)
    got = [h.decoded.detection(i) for i in range(3)]
    assert got == [(d.onset, d.confirmation) if d.confirmed else (None, None) for d in ref.detections]
    assert not np.array_equal(ref.detections[0].raw, ref.detections[2].raw)   # the gate acted


def test_rls_form_reaches_the_firmware(fw):
    """Config(rls_form=...) reaches tvid-fw as --rls-form; with rls_form None none is passed and
    tvid-fw runs its libtvid's default, as Pipeline does in the same precision. The bus carries
    what the offline UD pipeline gives. (In double the two forms agree far below float32's
    resolution, so the frames cannot tell them apart: the mapping is checked on the arguments.)"""
    from tvid.bus.firmware import fw_args_from_config
    assert "--rls-form" not in fw_args_from_config(Config())
    for form in ("conventional", "ud"):
        args = fw_args_from_config(Config(rls_form=form))
        assert args[args.index("--rls-form") + 1] == form
        p = subprocess.run([fw, "--rls-form", form], stdin=subprocess.DEVNULL, capture_output=True,
                           text=True, timeout=20)
        assert p.returncode == 0, p.stderr
    cfg = Config(rls_form="ud")
    h = hil.run("pipe", condition="TV12F", seed=1, fw=fw, config=cfg, samples=3000)
    check_common(h)
    assert h.offline["identical"], h.offline
    ref = tvid_pipeline_on(h, cfg)
    ok = ref.valid
    assert np.array_equal(h.decoded.value("Kedot")[ok], np.float32(ref.Kedot[ok]).astype(np.float64))
    for bad in ("UD", "square-root"):
        p = subprocess.run([fw, "--rls-form", bad], stdin=subprocess.DEVNULL, capture_output=True,
                           text=True, timeout=20)
        assert p.returncode == 2 and "--rls-form: need conventional or ud" in p.stderr, p.stderr


def test_scale_free_detectors_on_the_bus_are_the_offline_ones(fw):
    """tvid-fw --det with every scale-free METHOD (tvid.Detector's names) detects on the bus as
    the offline pipeline with the same Config: a full bank (TVID_DETECTORS_MAX) of TICA-REL
    (non-zero centre), MA-REL (gated), MA-SIGMA and CUSUM-SIGMA on Ke, Kedot and TL; raw,
    confirmed and band-valid bits on every sample, onsets and confirmations. Each detector
    confirms in the run, so the comparison is not one of empty detections."""
    from tvid import Detector
    from tvid.lib.pipeline import DETECTORS_MAX
    # the centre a numpy float, as a median-derived one is: fw_args_from_config passes its repr
    dets = [Detector("Ke", "TICA-REL", delta=0.2, dT=0.5, centre=np.float64(0.09), side="below"),
            Detector("Kedot", "MA-REL", delta=0.2, dT=0.5, n_s=500, gate=0.08),
            Detector("TL", "MA-SIGMA", delta=3.0, dT=0.25, n_s=300),
            Detector("Kedot", "CUSUM-SIGMA", delta=0.5, dT=0.25, n_s=300, h=8.0, side="above")]
    assert len(dets) == DETECTORS_MAX
    cfg = Config(sigma=True, detectors=dets)
    h = hil.run("pipe", condition="TV12F", seed=1, fw=fw, config=cfg, samples=4000)
    check_common(h)
    assert h.offline["identical"], h.offline
    ref = tvid_pipeline_on(h, cfg)
    conf = offline_reference(h.e32, h.u32, cfg)[1]
    same_as_offline(h, ref, conf)                       # raw and confirmed bits, per detector
    for i, d in enumerate(ref.detections):
        assert np.array_equal(((h.decoded.band_valid >> i) & 1) == 1, np.isfinite(d.centre)), d.detector.name
    assert all(d.confirmed for d in ref.detections), [d.detector.name for d in ref.detections if not d.confirmed]
    for i, d in enumerate(ref.detections):
        on, cf = h.decoded.detection(i)
        assert cf == d.confirmation, d.detector.name
        if d.detector.method == "CUSUM-SIGMA":
            # the bus carries no onset: the bits give the raw run's start, the CUSUM's onset is
            # its change-time estimate, at or before it
            assert d.onset <= on < cf, (d.onset, on, cf)
        else:
            assert on == d.onset, d.detector.name
    ungated = tvid_pipeline_on(h, Config(sigma=True, detectors=[replace(dets[1], gate=0.0)]))
    assert not np.array_equal(ungated.detections[0].raw, ref.detections[1].raw)   # the gate acted
    out = io.StringIO()
    summary(h, out)                       # tvid hil's table: the fixed centre of the REL kind too
    row = next(ln for ln in out.getvalue().splitlines() if ln.startswith("TICA-REL-Ke "))
    assert row.split()[1] == "0.0900", row


@pytest.mark.parametrize("method", sorted(METHODS))     # tvid.Detector's names (pipeline._METHODS)
def test_fw_det_accepts_every_tvid_detector_method(fw, method):
    """tvid-fw --det takes each of tvid.Detector's method names (a new one must reach the
    firmware too): a bank of that method starts and stops cleanly on an empty stream."""
    p = subprocess.run([fw, "--det", f"Kedot,{method},centre=0.02,n_s=10"], stdin=subprocess.DEVNULL,
                       capture_output=True, text=True, timeout=20)
    assert p.returncode == 0, p.stderr
    assert "1 detector(s)" in p.stderr


def test_fw_det_unknown_method_or_refused_detector_is_a_usage_error(fw):
    """An unknown METHOD is a usage error (exit 2) naming it; a detector libtvid refuses (TICA-REL
    without a centre, MA-SIGMA with one sample) is one too, by the check tvid.Pipeline applies."""
    from tvid import Detector, Pipeline, TvidError

    def usage(spec):
        p = subprocess.run([fw, "--det", spec], stdin=subprocess.DEVNULL, capture_output=True,
                           text=True, timeout=20)
        assert p.returncode == 2, (spec, p.returncode, p.stderr)
        return p.stderr

    err = usage("Kedot,MA-FOO")
    assert "unknown METHOD 'MA-FOO'" in err and "CUSUM-SIGMA" in err, err
    assert "unknown PARAM 'Kedo'" in usage("Kedo,MA")
    for spec, d in (("Ke,TICA-REL", Detector("Ke", "TICA-REL")),
                    ("Kedot,MA-SIGMA,n_s=1", Detector("Kedot", "MA-SIGMA", n_s=1))):
        assert f"libtvid refuses '{spec}'" in usage(spec)
        with pytest.raises(TvidError):
            Pipeline(Config(detectors=[d]))
    assert "--det 'Kedot,MA,gate=-0.1': gate must be >= 0" in usage("Kedot,MA,gate=-0.1")
    with pytest.raises(TvidError):
        Pipeline(Config(sigma=True, detectors=[Detector("Kedot", "MA", gate=-0.1)]))


def tvid_pipeline_on(h, cfg):
    from tvid import Pipeline
    return Pipeline(cfg).run(np.float32(h.e32).astype(np.float64), np.float32(h.u32).astype(np.float64))


# ---------------------------------------------------------------------------------------------
# The log: python-can's readers and cantools decode
# ---------------------------------------------------------------------------------------------

def test_log_read_back_by_python_can_and_cantools(fw, proto, tmp_path):
    log = tmp_path / "run.log"
    h = hil.run("pipe", seed=4, samples=600, fw=fw, log_path=str(log),
                faults=[parse_fault("flood=300"), parse_fault("length=0.01")], fault_seed=3)
    check_common(h)
    st = h.stream
    n_tx = sum(1 for t in st.tx_times if t is not None)
    sent = [(f.arbitration_id, f.data, f.extended) for f, t in zip(st.tx_frames, st.tx_times) if t is not None]
    recvd = [(r.arbitration_id, r.data, r.extended) for r in st.rx]
    for reader in (can.LogReader(str(log)), can.io.CanutilsLogReader(str(log))):
        msgs = list(reader)
        assert len(msgs) == n_tx + len(st.rx)
        frames = [(m.arbitration_id, bytes(m.data), m.is_extended_id) for m in msgs]
        # the log is an interleaving of the frames sent and the frames received, each in order
        i = j = 0
        for f in frames:
            if i < len(sent) and f == sent[i]:
                i += 1
            elif j < len(recvd) and f == recvd[j]:
                j += 1
            else:
                pytest.fail(f"log frame {f} is neither the next sent ({i}) nor the next received ({j})")
        assert (i, j) == (len(sent), len(recvd))
        assert all(msgs[i].timestamp <= msgs[i + 1].timestamp + 1.0 for i in range(len(msgs) - 1))
    # cantools decode on the command line, single-line output
    r = subprocess.run([sys.executable, "-m", "cantools", "decode", "-s", str(DBC)], stdin=open(log),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == n_tx + len(st.rx)
    pat = re.compile(r"^\((?P<ts>[\d.]+)\) \S+ (?P<id>[0-9A-F]+)#(?P<data>[0-9A-F]*) :: (?P<rest>.*)$")
    sig = re.compile(r"(\w+): ([^,)]+)")
    names = {"AscKe": "Ke", "AscKedot": "Kedot", "AscZetaNm": "zeta_nm", "AscOmegaNm": "omega_nm",
             "PlantE": "e", "PlantU": "u"}
    checked = {k: 0 for k in ("float", "detection", "health", "unknown", "bad_size")}
    for line in lines:
        m = pat.match(line)
        assert m, line
        ident, data, rest = int(m["id"], 16), bytes.fromhex(m["data"]), m["rest"]
        if rest.startswith("Unknown frame id"):
            checked["unknown"] += 1
            assert ident not in proto.names or len(m["id"]) == 8
            continue
        if rest.startswith("Wrong data size"):
            assert ident in proto.names and len(data) != 8
            checked["bad_size"] += ident in (proto.e_id, proto.u_id)
            continue
        name = rest.split("(", 1)[0]
        vals = dict(sig.findall(rest.split("(", 1)[1]))
        assert int(vals["MessageCode"]) == data[3] and int(vals["NodeId"]) == data[0]
        if name in names:
            v = float(vals[names[name]].split()[0])
            w = float(np.frombuffer(data[4:], ">f4")[0])
            assert v == w or (np.isnan(v) and np.isnan(w)), line       # exact, not approximate
            checked["float"] += 1
        elif name == "AscDetection":
            assert int(vals["Det0Raw"]) == data[4] & 1 and int(vals["Det1Confirmed"]) == (data[5] >> 1) & 1
            assert int(vals["GainsValid"]) == (data[7] >> 1) & 1
            checked["detection"] += 1
        elif name == "AscHealth":
            assert (int(vals["RejectedFrames"].split()[0]), int(vals["LostSamples"].split()[0])) == (data[5], data[6])
            checked["health"] += 1
    assert checked["float"] > 4 * h.decoded.bursts and checked["health"] == h.decoded.bursts + h.decoded.extra_health
    assert checked["unknown"] > 0 and checked["bad_size"] == kinds(h)["bad"]
    # the decoded e/u values are the float32 inputs
    e_vals = [float(np.frombuffer(d[4:], ">f4")[0]) for i, d, x in sent if i == proto.e_id and len(d) == 8 and not x]
    assert set(e_vals) <= set(map(float, h.e32))


def test_recorded_log_replays_through_the_firmware(fw, proto, tmp_path):
    """tvid-fw < log reproduces the recorded outputs (the replay path of docs/DESIGN.md §5)."""
    log = tmp_path / "run.log"
    h = hil.run("pipe", seed=5, samples=800, fw=fw, log_path=str(log))
    check_common(h)
    inputs = [l for l in log.read_text().splitlines() if l.split()[2][:3] in ("0C8", "0C9")]
    r = subprocess.run([fw, "--bus", "pipe"], input="\n".join(inputs) + "\n", capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0
    out = [parse_line(l.encode()) for l in r.stdout.splitlines()]
    assert [(m.arbitration_id, bytes(m.data)) for m in out] == [(x.arbitration_id, x.data) for x in h.stream.rx]


# ---------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------

def _parser():
    from tvid import cli
    return cli.build_parser()


def test_cli_hil_and_monitor_replay(fw, tmp_path):
    log = tmp_path / "cli.log"
    js = tmp_path / "cli.json"
    args = _parser().parse_args(["hil", "--bus", "pipe", "--fw", fw, "--samples", "1200", "--log", str(log),
                                 "--json", str(js), "--no-progress", "--fault", "dup=0.05"])
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = args.func(args)
    out = buf.getvalue()
    assert rc == 0, out
    assert "tvid_node on the host" in out and "all identical" in out and "MA-Kedot" in out and "score" in out
    import json
    info = json.loads(js.read_text())
    assert info["frames_identical"] and info["fw_counters"][0]["duplicate"] > 0
    args = _parser().parse_args(["monitor", "--replay", str(log), "--count", "50", "--lines", "--interval", "0"])
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = args.func(args)
    assert rc == 0
    last = buf.getvalue().strip().splitlines()[-1]
    assert "Kedot" in last and "50 bursts" in last


def test_cli_hil_settings_runs_the_picked_detectors_of_a_tuned_bank(fw, tmp_path):
    """tvid hil --settings FILE --pick ...: the firmware runs those detectors of the bank, in that
    order (a gated scale-free one: the uncertainty switched on; TICA on TL: its centre the ratio
    of the two --centre-*), bit-identical to the offline pipeline; --pick and --settings alone,
    too many or unknown picks, a fixed centre missing and --method beside --settings are usage
    errors."""
    import json
    from tvid.cli import CliError
    from tvid.experiment.runner import default_setting

    s = default_setting()
    s.detectors[("MA-REL", "Kedot")] = replace(s.detectors[("MA-REL", "Kedot")], delta=0.3, dT=0.5,
                                               n_s=500, side="above", gate=0.2)
    tuned = tmp_path / "tuned.json"
    tuned.write_text(json.dumps({"setting": s.to_json()}))
    js = tmp_path / "hil.json"
    base = ["hil", "--bus", "pipe", "--fw", fw, "--samples", "5000", "--log", str(tmp_path / "h.log"),
            "--no-progress", "--settings", str(tuned)]
    pick = ["--pick", "MA-REL-Kedot", "TICA-TL", "CUSUM-SIGMA-Kedot"]
    centres = ["--centre-ke", "0.09", "--centre-kedot", "0.04"]
    args = _parser().parse_args(base + pick + centres + ["--json", str(js)])
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = args.func(args)
    assert rc == 0, buf.getvalue()
    info = json.loads(js.read_text())
    assert [d["name"] for d in info["detectors"]] == pick[1:]
    assert info["offline"]["identical"] and info["frames_identical"]
    assert re.search(r"^TICA-TL\s+0\.4444\s", buf.getvalue(), re.M), buf.getvalue()   # 0.04 / 0.09
    assert info["offline"]["sigma_Kedot"] == 5000               # the gate's uncertainty, on the bus
    assert info["detectors"][0]["confirmation_time"] is not None
    for bad, msg in ((pick + centres, "--settings TUNED.json"),           # --pick alone
                     (["--settings", str(tuned)], "needs --pick"),
                     (["--settings", str(tuned), "--pick"] + ["MA-Ke", "MA-Kedot", "TICA-Ke", "MA-TL", "CUSUM-Ke"],
                      "at most 4"),
                     (["--settings", str(tuned), "--pick", "MA-FOO"], "MA-FOO: not in"),
                     (["--settings", str(tuned), "--pick", "TICA-TL"], "TICA needs --centre-ke"),
                     (["--settings", str(tuned), "--pick", "MA-Ke", "--method", "MA"], "drop --method")):
        args = _parser().parse_args(base[:-2] + bad)
        with pytest.raises(CliError, match=re.escape(msg)):
            args.func(args)


def test_cli_hil_bad_options_are_usage_errors(fw):
    from tvid.cli import CliError
    args = _parser().parse_args(["hil", "--fw", fw, "--fault", "down=10:5", "--no-progress"])
    with pytest.raises(CliError, match="SocketCAN"):
        args.func(args)
    with pytest.raises(ValueError):
        parse_fault("loss=2")
    with pytest.raises(ValueError):
        parse_fault("bogus=1")


def test_tvid_cli_registers_hil_monitor_and_bench():
    from tvid import cli
    ap = cli.build_parser()
    sub = [a for a in ap._actions if isinstance(a, argparse._SubParsersAction)][0]
    assert {"hil", "monitor", "hil-bench"} <= set(sub.choices)


def test_bench_prints_latency_and_throughput(fw, capsys):
    args = _parser().parse_args(["hil-bench", "--bus", "pipe", "--fw", fw, "--latency-samples", "150",
                                 "--windows", "1", "16", "--repeat", "1"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "latency  pipe" in out and "p99" in out and "lockstep pipe   window   1" in out
    assert "native" in out or "vm" in out
    # A figure is printed, not judged: the speed of the machine is no test verdict.
    m = re.search(r"window  16:\s+(\d+) samples/s", out)
    assert m and int(m.group(1)) > 0


# ---------------------------------------------------------------------------------------------
# The forcing function on the bus (PlantFt, tvid-fw --ft)
# ---------------------------------------------------------------------------------------------

def test_ft_run_bit_identical_to_offline_pipeline(fw, clean_tv12f):
    """e, u and ft on the bus, tvid-fw --ft: the firmware's frames are its host-side node's, and
    its outputs equal the offline Pipeline on the same float32 inputs (ft carried, not used)."""
    _, res, conf = clean_tv12f
    h = hil.run("pipe", condition="TV12F", seed=1, fw=fw, ft=True)
    assert h.ft32 is not None and h.ft32.dtype == np.float32
    assert kinds(h)["ft"] == N_FULL
    check_common(h)
    assert h.offline["identical"]
    same_as_offline(h, res, conf)          # the same frames as without ft
    c = h.stream.fw_counters[0]
    assert (c["frames"], c["samples"], c["foreign"], c["lost"], c["rejected"]) == (3 * N_FULL, N_FULL, 0, 0, 0)


def test_ft_frames_without_ft_flag_are_foreign(fw, proto, clean_tv12f):
    """PlantFt to a firmware without --ft: foreign traffic, the outputs unchanged."""
    _, res, conf = clean_tv12f
    from tvid.bus.runner import run_stream
    from tvid.bus.links import open_link
    from tvid.bus.firmware import fw_args_from_config
    h = clean_tv12f[0]
    ft32 = np.float32(h.sim.ft[:400])
    slots = build_stream(proto, h.e32[:400], h.u32[:400], ft32=ft32)
    link = open_link("pipe", fw, fw_args_from_config(Config()))
    st = run_stream(link, proto, slots, config=Config())
    assert not st.mismatches()
    c = st.fw_counters[0]
    assert (c["samples"], c["foreign"], c["frames"]) == (400, 400, 1200)


def test_ft_loss_fault_counts_ft_frames(fw):
    h = hil.run("pipe", seed=1, fw=fw, ft=True, samples=3000, faults=[parse_fault("loss=0.02")], fault_seed=21)
    check_common(h)
    c = h.stream.fw_counters[0]
    sent = sum(kinds(h).get(k, 0) for k in ("e", "u", "ft"))
    assert c["frames"] == sent and c["lost"] > 0
    assert c["samples"] + c["lost"] <= 3000
