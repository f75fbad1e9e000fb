# SPDX-License-Identifier: MIT
"""tvid lab without a browser: the vehicle against the simulator, the protocol, the message
rules, a real server's sockets (bad messages, a second participant, the experimenter's key, a
dropped page), and a recorded run identified offline against its live estimates."""
import json
import math
import time

import numpy as np
import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
from websockets.exceptions import ConnectionClosed  # noqa: E402
from websockets.sync.client import connect  # noqa: E402

from lab_server import KEY, LabServer  # noqa: E402
from tvid.cli import main  # noqa: E402
from tvid.cli.common import bank_configs, make_pipeline  # noqa: E402
from tvid.csvio import read_run_file  # noqa: E402
from tvid.lab.liverun import STICK_GAIN, LiveRun  # noqa: E402
from tvid.lab.messages import MAX_BYTES, MessageError, parse_experimenter, parse_participant  # noqa: E402
from tvid.lab.pilot import SyntheticPilot  # noqa: E402
from tvid.lab.protocol import RunPlan, session_plan  # noqa: E402
from tvid.lab.record import read_meta, write_run  # noqa: E402
from tvid.lab.vehicle import Vehicle  # noqa: E402
from tvid.lib.pipeline import Config  # noqa: E402
from tvid.sim.plant import PilotParams, Scenario, simulate  # noqa: E402


# --- the task and the protocol -------------------------------------------------------------------

@pytest.mark.parametrize("condition", ["TI", "TV12F", "TV12S"])
def test_vehicle_is_the_simulators_task_bit_for_bit(condition):
    r = simulate(Scenario(condition, run_in=5.0, seed=2), PilotParams.default(condition, remnant_ratio=0.0))
    v = Vehicle(condition, 5.0)
    y, e = np.empty(v.n), np.empty(v.n)
    for k in range(v.n):
        y[k], e[k] = v.y, v.error()
        v.advance(r.u[k])
    assert v.n == r.t.size and v.t_change == r.t_change
    assert np.array_equal(y, r.y) and np.array_equal(e, r.e) and np.array_equal(v.ft[:-1], r.ft)
    with pytest.raises(IndexError):
        v.advance(0.0)


def test_session_plan_is_seeded_balanced_and_starts_with_training():
    a = session_plan(3, ("TI", "TV12F", "TV12S"), training=2, seed=7)
    assert a == session_plan(3, ("TI", "TV12F", "TV12S"), training=2, seed=7)
    assert [p.index for p in a] == list(range(1, 12))
    assert [p.training for p in a] == [True, True] + [False] * 9
    measured = [(p.condition, p.run_in) for p in a if not p.training]
    assert sorted(measured) == sorted((c, r) for c in ("TI", "TV12F", "TV12S") for r in (5.0, 10.0, 15.0))
    orders = {tuple(p.condition for p in session_plan(3, seed=s)) for s in range(8)}
    assert len(orders) > 1, "the seed changes the order"
    with pytest.raises(ValueError, match="conditions"):
        session_plan(1, ("TV99",))


# --- the message rules ---------------------------------------------------------------------------

@pytest.mark.parametrize("raw, reason", [
    ("{not json", "malformed"), ("[1, 2]", "malformed"), ('{"x": 1}', "malformed"),
    ('{"type": "stick", "x": NaN, "seq": 1, "t": 0}', "non_finite"),
    ('{"type": "stick", "x": Infinity, "seq": 1, "t": 0}', "non_finite"),
    ('{"type": "stick", "x": 1e999, "seq": 1, "t": 0}', "non_finite"),
    ('{"type": "stick", "x": 1.0001, "seq": 1, "t": 0}', "out_of_range"),
    ('{"type": "stick", "x": "0.5", "seq": 1, "t": 0}', "malformed"),
    ('{"type": "stick", "x": true, "seq": 1, "t": 0}', "malformed"),
    ('{"type": "stick", "x": 0.1, "seq": 1, "t": 0, "cmd": "start"}', "malformed"),
    ('{"type": "start"}', "unknown_type"), ('{"type": "timing", "frames": [1, -2], "delays": []}', "out_of_range"),
    ('{"type": "stick", "x": 0.0, "seq": 1, "t": 0, "pad": "' + "x" * MAX_BYTES + '"}', "oversized"),
    (b"\x00\x01", "binary"),
])
def test_participant_messages_refused_with_a_reason(raw, reason):
    with pytest.raises(MessageError) as exc:
        parse_participant(raw)
    assert exc.value.reason == reason and str(exc.value)


def test_participant_and_experimenter_messages_accepted():
    assert parse_participant('{"type": "stick", "x": -1, "seq": 3, "t": 12.5}') == \
        {"type": "stick", "x": -1.0, "seq": 3, "t": 12.5}
    assert parse_participant('{"type": "timing", "frames": [16.7], "delays": [20]}')["delays"] == [20.0]
    assert parse_experimenter('{"type": "start"}') == {"type": "start"}
    with pytest.raises(MessageError):
        parse_experimenter('{"type": "stick", "x": 0, "seq": 1, "t": 0}')


# --- a recorded run is what was identified live ---------------------------------------------------

def fly(plan, config, stop_after=None):
    """A run flown by the simulator's pilot without clock or sockets (the server's per-sample path)."""
    run = LiveRun(plan, [make_pipeline(c, "double") for c in bank_configs(config)])
    pilot = SyntheticPilot(plan.condition, run.vehicle.t_change)
    while not run.done and (stop_after is None or run.k < stop_after):
        run.stick(max(-1.0, min(1.0, pilot.step(run.vehicle.error()) / STICK_GAIN)), run.k, 0.0)
        if pilot.t_press is not None and run.k == int(round(pilot.t_press / run.T)):
            run.press()
        run.sample(0.0)
    if stop_after is not None:
        run.end_reason = "aborted by the test"
    return run


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("lab")
    config = Config()                       # identify's defaults: MA on Ke and Kedot
    run = fly(RunPlan(1, "TV12F", 5.0, False), config)
    write_run(str(out), run, {"test": True})
    return out, run


def test_recorded_run_reidentifies_offline_bit_identically(recorded, tmp_path, capsys):
    out, run = recorded
    csv = out / "run001_TV12F.csv"
    est = tmp_path / "est.csv"
    assert main(["identify", "--in", str(csv), "--out", str(est), "--summary-json", str(tmp_path / "s.json")]) == 0
    off = read_run_file(est, ("t", "Ke", "Kedot", "valid"))
    rec = read_run_file(csv, ("t", "e", "u", "ft", "Ke_live", "Kedot_live", "valid_live", "press"))
    assert off["t"].size == run.n == rec["t"].size
    assert np.array_equal(off["Ke"], rec["Ke_live"]) and np.array_equal(off["Kedot"], rec["Kedot_live"])
    assert np.array_equal(off["valid"], rec["valid_live"]) and off["valid"].mean() > 0.9
    summary = json.loads((tmp_path / "s.json").read_text())
    live = read_meta(str(out / "run001_TV12F.json"))["live_detections"]
    assert [(d["name"], d["onset_time"], d["confirmation_time"]) for d in summary["detectors"]] == \
        [(d["name"], d["onset_time"], d["confirmation_time"]) for d in live]
    assert any(d["confirmed"] for d in live), "the adapting pilot is detected"
    assert rec["press"].sum() == 1


def test_recorded_run_mat_and_json_hold_its_truth(recorded):
    out, run = recorded
    mat = read_run_file(out / "run001_TV12F.mat", ("t", "e", "u", "ft", "y"))
    csv = read_run_file(out / "run001_TV12F.csv", ("t", "e", "u", "ft", "y"))
    assert all(np.array_equal(mat[c], csv[c]) for c in csv)
    meta = read_meta(str(out / "run001_TV12F.json"))
    assert meta["complete"] and meta["end_reason"] is None and meta["samples"] == run.n
    assert meta["t_change"] == pytest.approx(5.0 + 40.96) and meta["t_press"] == pytest.approx(45.96 + 2.0)
    assert meta["device"]["kind"] == "mouse" and meta["timing"]["missed"] == 0


def test_score_folder_scores_measured_complete_runs_only(recorded, tmp_path, capsys):
    out, _ = recorded
    write_run(str(out), fly(RunPlan(2, "TV12F", 5.0, True), Config(), stop_after=None), {})
    write_run(str(out), fly(RunPlan(3, "TV12S", 10.0, False), Config(), stop_after=600), {})
    assert main(["score", str(out)]) == 0
    text = capsys.readouterr().out
    assert "1 run(s) scored" in text
    assert "run002_training_TV12F (training run)" in text
    assert "run003_TV12S (incomplete: aborted by the test)" in text
    row = [ln.split() for ln in text.splitlines() if ln.startswith("TV12F") and " MA " in ln and "Kedot" in ln]
    assert len(row) == 2 and sum(int(x) for x in row[0][3:7]) == 1     # the matrix (TP FP TN FN of one run), the lags
    assert main(["score", str(tmp_path / "none")]) == 2


# --- a real server ---------------------------------------------------------------------------------

@pytest.fixture
def lab(tmp_path):
    srv = LabServer(tmp_path)
    yield srv
    srv.stop()


def recv_type(ws, kind, timeout=10.0):
    deadline = time.monotonic() + timeout
    while True:
        m = json.loads(ws.recv(timeout=max(0.01, deadline - time.monotonic())))
        if m["type"] == kind:
            return m


def experimenter(lab):
    return connect(lab.url(f"/ws/experimenter?key={KEY}", ws=True))


def start_run(lab, exp):
    recv_type(exp, "status")
    exp.send('{"type": "start"}')
    lab.wait(lambda s: s["phase"] == "running", what="the run to start")


def test_bad_participant_messages_are_counted_and_change_nothing(lab, tmp_path):
    with connect(lab.url("/ws/participant", ws=True)) as part, experimenter(lab) as exp:
        assert recv_type(part, "config")["stick_gain"] == STICK_GAIN
        start_run(lab, exp)
        recv_type(part, "state")
        for raw in ("{oops", '{"type": "stick", "x": NaN, "seq": 1, "t": 0}',
                    '{"type": "stick", "x": -3, "seq": 2, "t": 0}', '{"type": "abort"}',
                    '{"type": "start"}', "x" * (MAX_BYTES + 1), b"\x01\x02"):
            part.send(raw)
        err = recv_type(part, "error")
        assert err["reason"] == "malformed" and "not JSON" in err["message"]
        part.send('{"type": "stick", "x": 0.25, "seq": 3, "t": 1}')
        while recv_type(part, "state")["seq"] != 3:     # the server applies the good stick
            pass
        st = lab.wait(lambda s: sum(s["refused"].values()) >= 7, what="the refusals to be counted")
        assert st["refused"] == {"malformed": 1, "non_finite": 1, "out_of_range": 1, "unknown_type": 2,
                                 "oversized": 1, "binary": 1}
        assert st["phase"] == "running", "nothing the participant sends stops or restarts a run"
        exp.send('{"type": "abort"}')
        st = lab.wait(lambda s: s["finished"], what="the aborted run to be recorded")
    meta = read_meta(str(tmp_path / "run001_TI.json"))
    assert not meta["complete"] and meta["end_reason"] == "aborted by the experimenter"
    rec = read_run_file(tmp_path / "run001_TI.csv", ("t", "u"))
    assert rec["t"].size == meta["samples"] and set(np.unique(rec["u"])) <= {0.0, 0.25 * STICK_GAIN}


def test_second_participant_is_refused_and_the_first_keeps_flying(lab):
    with connect(lab.url("/ws/participant", ws=True)) as first, experimenter(lab) as exp:
        recv_type(first, "config")
        with connect(lab.url("/ws/participant", ws=True)) as second:
            assert "one participant at a time" in recv_type(second, "refused")["message"]
            with pytest.raises(ConnectionClosed) as exc:
                second.recv(timeout=10)
            assert exc.value.rcvd.code == 4409
        start_run(lab, exp)
        assert recv_type(first, "state")["k"] >= 1
        assert lab.status()["refused"] == {"second_participant": 1}


def test_experimenter_needs_the_key_and_a_participant(lab):
    import urllib.error
    import urllib.request
    with pytest.raises(urllib.error.HTTPError) as exc:
        urllib.request.urlopen(lab.url("/experimenter?key=wrong"), timeout=10)
    assert exc.value.code == 403
    with connect(lab.url("/ws/experimenter?key=wrong", ws=True)) as bad:
        with pytest.raises(ConnectionClosed) as cl:
            bad.recv(timeout=10)
        assert cl.value.rcvd.code == 4403
    with connect(lab.url(f"/ws/experimenter?key={KEY}", ws=True)) as exp:
        recv_type(exp, "status")
        exp.send('{"type": "start"}')
        assert recv_type(exp, "error")["message"] == "no participant page is connected"
    assert lab.status()["phase"] == "ready"


def test_dropped_page_mid_run_saves_an_incomplete_run(lab, tmp_path):
    with experimenter(lab) as exp:
        with connect(lab.url("/ws/participant", ws=True)) as part:
            recv_type(part, "config")
            start_run(lab, exp)
            for i in range(30):
                part.send(json.dumps({"type": "stick", "x": 0.1 * math.sin(i), "seq": i, "t": float(i)}))
                recv_type(part, "state")
        st = lab.wait(lambda s: s["finished"], what="the cut-short run to be recorded")
    assert st["finished"][0]["complete"] is False and st["participant"] is False
    meta = read_meta(str(tmp_path / "run001_TI.json"))
    assert meta["end_reason"] == "participant page disconnected" and not meta["complete"]
    rec = read_run_file(tmp_path / "run001_TI.csv", ("t", "e", "u", "lateness"))
    assert 30 <= rec["t"].size == meta["samples"] < meta["samples_planned"]
    assert np.array_equal(rec["t"], np.arange(rec["t"].size) / 100.0)
    assert any(line.startswith("run001_TI:") and "clock jitter" in line for line in lab.logs)


def test_unwritable_folder_is_reported_and_the_session_goes_on(tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the session's folder should be\n")
    lab = LabServer(blocker, plan=session_plan(2, ["TI"], 0, 1))
    try:
        with experimenter(lab) as exp, connect(lab.url("/ws/participant", ws=True)) as part:
            recv_type(part, "config")
            start_run(lab, exp)
            recv_type(part, "state")
            exp.send('{"type": "abort"}')
            st = lab.wait(lambda s: s["finished"], what="the run to end")
    finally:
        lab.stop()
    err = st["finished"][0]["error"]
    assert err.startswith("cannot write run001_TI into ") and st["finished"][0]["files"] == []
    assert err in lab.logs and st["phase"] == "ready"
    assert st["next"]["label"] == "run001_TI_again1", "the aborted run is flown again next"
    assert st["finished"][0]["saved"] is False and st["unsaved"] == ["run001_TI"]


# --- the clock's figures ----------------------------------------------------------------------------

def test_lateness_counts_late_and_missed_samples():
    from tvid.lab.clock import lateness_stats
    st = lateness_stats([0.0, 0.0015, 0.0021, 0.0099, 0.01, 0.25], 0.01)
    assert st["late"] == 4 and st["missed"] == 2 and st["jitter_ms"]["max"] == pytest.approx(250.0)
    assert st["jitter_ms"]["n"] == 6 and lateness_stats([], 0.01)["jitter_ms"]["p99"] is None


def test_clock_keeps_absolute_deadlines_after_a_stall():
    """A stalled loop makes the samples after it late, never later than their own deadlines
    require: the clock catches up instead of shifting the schedule."""
    import asyncio

    from tvid.lab.clock import SampleClock

    async def go():
        clock, woke = SampleClock(0.01), []
        async for k in clock.ticks(40, lead=0.0):
            woke.append(time.perf_counter())
            if k == 10:
                time.sleep(0.3)             # a 300 ms stall: samples 11-40 are due meanwhile
        return clock, woke
    clock, woke = asyncio.run(go())
    assert len(clock.lateness) == 40
    assert min(clock.lateness[11:20]) >= 0.01, "the samples due during the stall are taken late"
    # the whole run takes its nominal 0.39 s (+ a wide margin), not nominal + the 0.3 s stall
    assert woke[-1] - woke[0] < 0.39 + 0.25
    with pytest.raises(ValueError):
        SampleClock(0.01, spin=0.02)


def test_score_centres_tica_on_the_folders_ti_runs(recorded, tmp_path, capsys):
    import shutil
    out, _ = recorded
    for ext in (".csv", ".mat", ".json"):
        shutil.copy(out / f"run001_TV12F{ext}", tmp_path / f"run001_TV12F{ext}")
    assert main(["score", str(tmp_path), "--method", "TICA"]) == 2
    assert "no complete measured TI run" in capsys.readouterr().err
    ti = fly(RunPlan(2, "TI", 5.0, False), Config())
    write_run(str(tmp_path), ti, {})
    assert main(["score", str(tmp_path), "--method", "MA", "TICA"]) == 0
    text = capsys.readouterr().out
    m = ti.valid & (ti.cols["t"] >= 10.0)
    assert f"TICA centres from run002_TI (mean of valid estimates, t >= 10 s): Ke " \
           f"{np.mean(ti.cols['Ke_live'][m]):.4f}, Kedot {np.mean(ti.cols['Kedot_live'][m]):.4f}" in text
    assert "run002_TI (TI: no change to detect)" in text
    assert any(ln.split()[:3] == ["TV12F", "TICA", "Kedot"] for ln in text.splitlines())


def test_live_sigma_is_what_identify_sigma_computes(tmp_path):
    from dataclasses import replace
    run = fly(RunPlan(1, "TV12S", 10.0, False), replace(Config(), sigma=True))
    write_run(str(tmp_path), run, {})
    csv, est = tmp_path / "run001_TV12S.csv", tmp_path / "est.csv"
    assert main(["identify", "--in", str(csv), "--out", str(est), "--sigma"]) == 0
    from tvid.sim.plant import from_csv         # reads NaN (sigma where none is computed)
    off, rec = from_csv(est), from_csv(csv)
    assert np.array_equal(off["sigma_Ke"], rec["sigma_Ke_live"], equal_nan=True)
    assert np.array_equal(off["sigma_Kedot"], rec["sigma_Kedot_live"], equal_nan=True)
    assert np.array_equal(off["converging"], rec["converging_live"]) and 0 < rec["converging_live"].sum() < run.n
    assert run.live_view()["converging"] is False


def test_live_iv_is_what_identify_estimator_iv_computes_and_score_takes_it(tmp_path, capsys):
    """tvid lab --estimator iv: the live IV estimates (ft stepped in with every sample) are
    identify --estimator iv's on the recording, bit for bit, and not the ARX's; tvid score
    --estimator iv scores the folder with them."""
    from dataclasses import replace
    run = fly(RunPlan(1, "TV12F", 5.0, False), replace(Config(), estimator="iv"))
    write_run(str(tmp_path), run, {})
    csv = tmp_path / "run001_TV12F.csv"
    for est, extra in (("iv.csv", ["--estimator", "iv"]), ("arx.csv", [])):
        assert main(["identify", "--in", str(csv), "--out", str(tmp_path / est), *extra]) == 0
    iv, arx = (read_run_file(tmp_path / f, ("Ke", "Kedot", "valid")) for f in ("iv.csv", "arx.csv"))
    rec = read_run_file(csv, ("Ke_live", "Kedot_live", "valid_live"))
    assert np.array_equal(iv["Ke"], rec["Ke_live"]) and np.array_equal(iv["Kedot"], rec["Kedot_live"])
    assert np.array_equal(iv["valid"], rec["valid_live"]) and iv["valid"].mean() > 0.5
    assert not np.array_equal(arx["Ke"], rec["Ke_live"]), "the IV's estimates are its own"
    capsys.readouterr()
    assert main(["score", str(tmp_path), "--estimator", "iv"]) == 0
    assert "1 run(s) scored" in capsys.readouterr().out
