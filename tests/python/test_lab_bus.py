# SPDX-License-Identifier: MIT
"""tvid lab with the firmware in the loop (--bus pipe): a run flown through the server's
participant socket by the simulator's pilot, every sample through tvid-fw as tvid hil runs
it; what is shown and recorded is the firmware's, checked against the offline pipeline on the
same float32 inputs (the wire's precision, as tests/python/test_hil_pipe.py checks tvid hil)
and against the recorded frames decoded offline. The vcan0 path is the same code with a
SocketCAN link; this kernel has none, so only its clear refusal is tested here. A missing
tvid-fw is a failure, not a skip."""
import json
import subprocess
import sys

import can
import numpy as np
import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
from websockets.sync.client import connect  # noqa: E402

from lab_server import KEY, LabServer  # noqa: E402
from tvid.bus.links import RxFrame  # noqa: E402
from tvid.bus.offline import offline_reference  # noqa: E402
from tvid.bus.outputs import decode_outputs  # noqa: E402
from tvid.bus.protocol import Protocol, to_wire_bits  # noqa: E402
from tvid.cli import main  # noqa: E402
from tvid.lab.estimators import FirmwareBank  # noqa: E402
from tvid.lab.liverun import STICK_GAIN  # noqa: E402
from tvid.lab.pilot import SyntheticPilot  # noqa: E402
from tvid.lab.protocol import session_plan  # noqa: E402
from tvid.lab.record import read_meta  # noqa: E402
from tvid.lib.pipeline import Config  # noqa: E402
from tvid.sim.plant import from_csv  # noqa: E402

SAMPLES = 1000          # 10 s: past the estimation start (5 s), estimates valid for the last half


def recv_type(ws, kind, timeout=10.0):
    import time
    deadline = time.monotonic() + timeout
    while True:
        m = json.loads(ws.recv(timeout=max(0.01, deadline - time.monotonic())))
        if m["type"] == kind:
            return m


def fly_through_the_socket(lab, samples):
    """Start the run, answer every display update with the synthetic pilot's stick, abort after
    ``samples``; the session's status once the run is recorded."""
    with connect(lab.url(f"/ws/experimenter?key={KEY}", ws=True)) as exp, \
            connect(lab.url("/ws/participant", ws=True)) as part:
        recv_type(part, "config")
        recv_type(exp, "status")
        exp.send('{"type": "start"}')
        st = lab.wait(lambda s: s["phase"] == "running", what="the run to start")
        pilot = SyntheticPilot(st["current"]["condition"], st["t_change"])
        while True:
            m = recv_type(part, "state", timeout=30.0)
            x = max(-1.0, min(1.0, pilot.step(m["e"]) / STICK_GAIN))
            part.send(json.dumps({"type": "stick", "x": x, "seq": m["k"], "t": float(m["k"])}))
            if m["k"] >= samples:
                break
        live = recv_type(exp, "live")
        while live["k"] < samples - 20:         # the queued updates of the run, up to now
            live = recv_type(exp, "live")
        exp.send('{"type": "abort"}')
        return lab.wait(lambda s: s["finished"], what="the run to be recorded"), live


@pytest.fixture(scope="module")
def bus_run(tmp_path_factory, fw):
    out = tmp_path_factory.mktemp("lab_bus")
    config = Config()                               # the firmware's default bank: MA Ke, MA Kedot
    lab = LabServer(out, plan=session_plan(1, ["TV12F"], 0, 1), config=config,
                    make_bank=lambda: FirmwareBank("pipe", config, fw))
    try:
        st, live = fly_through_the_socket(lab, SAMPLES)
    finally:
        lab.stop()
    return out, config, st, live


def test_bus_run_is_recorded_with_the_firmwares_checks(bus_run):
    out, _, st, live = bus_run
    f = st["finished"][0]
    assert f["error"] is None and f["estimates"]["source"] == "tvid-fw over pipe"
    meta = read_meta(str(out / "run001_TV12F.json"))
    est = meta["estimates"]
    assert est["bus"] == "pipe" and est["fw"].endswith("tvid-fw")
    assert est["frames_as_node"] and est["frames_differing"] == 0, est
    assert est["counters_match"] and not est["stalled"], est
    assert est["samples_sent"] == meta["samples"] == est["bursts"] >= SAMPLES
    assert est["fw_counters"]["samples"] == meta["samples"] and est["fw_counters"]["lost"] == 0
    assert live["valid"] and live["Ke"] > 0, "the experimenter's page gets the firmware's estimates"
    # as they come: the pipe is read every sample, not when its buffer fills (about 230
    # samples of bursts); 50 samples of margin for a loaded machine
    assert live["t"] >= (live["k"] - 50) * 0.01, live


def test_bus_run_estimates_are_the_offline_pipeline_on_the_wires_float32(bus_run):
    out, config, _, _ = bus_run
    rec = from_csv(out / "run001_TV12F.csv")
    n = rec["t"].size
    assert n >= SAMPLES and np.array_equal(rec["t"], np.arange(n) / 100.0)
    res, conf = offline_reference(np.float32(rec["e"]), np.float32(rec["u"]), config, np.float32(rec["ft"]))
    for name in ("Ke", "Kedot"):
        got = np.float32(rec[f"{name}_live"]).view(np.uint32)
        bad = np.flatnonzero(got != to_wire_bits(getattr(res, name)))
        assert bad.size == 0, f"{name}: {bad.size} of {n} samples differ, first {bad[:1]}"
    assert np.array_equal(rec["valid_live"].astype(bool), res.valid)
    assert 0.3 < res.valid.mean() < 1.0, "the estimates become valid within the run"
    # and not merely equal to zero: the firmware's values differ from the double pipeline's by
    # the float32 rounding of the inputs and outputs only
    v = res.valid
    assert np.allclose(rec["Ke_live"][v], res.Ke[v], rtol=1e-3) and np.any(rec["Ke_live"][v] != res.Ke[v])
    live = read_meta(str(out / "run001_TV12F.json"))["live_detections"]
    assert [d["name"] for d in live] == [d.detector.name for d in res.detections]
    assert [d["confirmation_time"] for d in live] == [d.confirmation_time for d in res.detections]


def test_bus_run_candump_decodes_offline_to_the_recorded_estimates(bus_run, proto):
    """The frames recorded both ways, read back by python-can and decoded offline, are the
    recorded estimates bit for bit, and the inputs on them are the run's e, u, ft as float32."""
    out, _, _, _ = bus_run
    rec = from_csv(out / "run001_TV12F.csv")
    n = rec["t"].size
    msgs = list(can.io.CanutilsLogReader(str(out / "run001_TV12F.candump")))
    inputs = {proto.e_id: "e", proto.u_id: "u", proto.ft_id: "ft"}
    sent = {c: [m for m in msgs if m.arbitration_id == i] for i, c in inputs.items()}
    for c, ms in sent.items():
        vals = np.array([np.frombuffer(bytes(m.data[4:8]), ">f4")[0] for m in ms], np.float32)
        assert np.array_equal(vals, np.float32(rec[c])), c
    outs = [m for m in msgs if m.arbitration_id in proto.output_ids]
    per = len(proto.output_ids)
    assert len(outs) == per * n
    rx = [RxFrame(0.0, m.timestamp, m.arbitration_id, bytes(m.data), sample=i // per) for i, m in enumerate(outs)]
    assert all(r.data[3] == r.sample & 0xFF for r in rx)
    dec = decode_outputs(Protocol(), rx, n)
    assert dec.have.all() and dec.stray == 0
    assert np.array_equal(dec.bits["Ke"], np.float32(rec["Ke_live"]).view(np.uint32))
    assert np.array_equal(dec.bits["Kedot"], np.float32(rec["Kedot_live"]).view(np.uint32))
    assert np.array_equal(dec.gains_valid, rec["valid_live"].astype(bool))


def test_lab_bus_refusals_are_clear(tmp_path, capsys, fw):
    assert main(["lab", "--bench", "1", "--bus", "vcan0"]) == 2
    err = capsys.readouterr().err
    assert "--bus vcan0: cannot open the interface" in err
    assert main(["lab", "--bench", "1", "--bus", "pipe", "--precision", "float"]) == 2
    assert "double build" in capsys.readouterr().err
    assert main(["lab", "--bench", "1", "--bus", "pipe", "--fw", str(tmp_path / "no-such-fw")]) == 2
    assert "tvid-fw not found" in capsys.readouterr().err
    assert main(["lab", "--bench", "1", "--bus", "pipe", "--estimator", "iv"]) == 2
    assert "ARX estimator only" in capsys.readouterr().err
    assert main(["lab", "--bench", "1", "--cpu", "0"]) == 2
    assert "--cpu and --rt-priority go with --realtime" in capsys.readouterr().err


def test_bench_over_the_pipe_with_realtime_is_accepted_and_counts(fw):
    """--realtime is accepted (granted or not, said in one line) and the clock still counts
    late and missed samples under it: a stalled loop in a real-time process misses samples."""
    cli = "import sys; from tvid.cli import main; sys.exit(main())"
    r = subprocess.run([sys.executable, "-c", cli, "lab", "--bench", "1", "--bus", "pipe", "--realtime", "--fw", fw],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "tvid lab: real-time: " in r.stdout and ("SCHED_FIFO priority 50" in r.stdout or "not permitted" in r.stdout)
    assert "missed (>= one period)" in r.stdout and "scheduling: " in r.stdout
    code = ("import asyncio, time\n"
            "from tvid.lab.realtime import enter_realtime\n"
            "from tvid.lab.clock import SampleClock\n"
            "print(enter_realtime()[1])\n"
            "async def go():\n"
            "    c = SampleClock(0.01)\n"
            "    async for k in c.ticks(60, lead=0.0):\n"
            "        if k == 10: time.sleep(0.3)\n"
            "    return c.stats()\n"
            "s = asyncio.run(go())\n"
            "print('MISSED', s['missed'], 'LATE', s['late'])\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    words = r.stdout.split()
    missed, late = int(words[words.index("MISSED") + 1]), int(words[words.index("LATE") + 1])
    assert missed >= 25 and late >= missed, r.stdout


def test_collector_is_paused_only_inside_and_only_when_asked():
    import gc

    from tvid.lab.realtime import collector_paused
    assert gc.isenabled()
    with collector_paused(False):
        assert gc.isenabled()
    with pytest.raises(RuntimeError):
        with collector_paused(True):
            assert not gc.isenabled()
            raise RuntimeError("a run that fails still gives the collector back")
    assert gc.isenabled()


def test_firmware_bank_with_sigma_records_the_firmwares_sigma_frames(fw):
    """--bus --sigma: tvid-fw publishes the sd of Ke and Kedot and the Converging bit; the run
    records them bit for bit as the offline pipeline's on the float32 inputs (the server's
    per-sample path, no clock: the pilot answers each sample at once)."""
    import asyncio
    from dataclasses import replace

    from tvid.lab.liverun import LiveRun
    from tvid.lab.protocol import RunPlan
    config = replace(Config(), sigma=True)
    bank = FirmwareBank("pipe", config, fw)
    asyncio.run(bank.start())
    run = LiveRun(RunPlan(1, "TV12S", 5.0, False), bank)
    pilot = SyntheticPilot("TV12S", run.vehicle.t_change)
    while run.k < 1500:
        run.stick(max(-1.0, min(1.0, pilot.step(run.vehicle.error()) / STICK_GAIN)), run.k, 0.0)
        run.sample(0.0)
    run.end_reason = "stopped by the test"
    asyncio.run(bank.finish(run))
    info = bank.info()
    assert info["frames_as_node"] and info["counters_match"] and info["bursts"] == 1500, info
    c = run.cols
    res, _ = offline_reference(np.float32(c["e"][:1500]), np.float32(c["u"][:1500]), config,
                               np.float32(c["ft"][:1500]))
    for j, name in enumerate(("sigma_Ke_live", "sigma_Kedot_live")):
        assert np.array_equal(np.float32(c[name][:1500]).view(np.uint32), to_wire_bits(res.sigma[:, j])), name
    assert np.array_equal(run.converging[:1500], res.converging) and 0 < res.converging.sum() < 1500
    assert np.isfinite(c["sigma_Ke_live"][:1500]).all() and (c["sigma_Ke_live"][:1500] > 0).any()
    assert run.live_view()["sigma_Ke"] is not None
