# SPDX-License-Identifier: MIT
"""The innovation detector on the bus: tvid-fw --innov-dir (Config.innov) over the pipe link.

Its two frames (AscInnovation: the statistic T; AscVerdict: the detector's bits, the direction
that gave T, the bank's verdict and the Retrieved flag) come after the parameters (and sigmas)
and before detection and health. The firmware's published values must equal the offline
``tvid.Pipeline`` with the same Config on the same float32 inputs (the firmware runs libtvid in
double: T bit for bit as its float32), checked here against the pipeline's Python results
(RunResult: innov_stat, innov_raw, innov_detection, verdict, retrieved), not only against the
C rows tvid hil compares with; cantools decodes the frames from the DBC to the same values.
A missing tvid-fw is a failure (conftest's fw fixture), not a skip.
"""
from __future__ import annotations

import io
import json
import re
import subprocess
from contextlib import redirect_stdout

import numpy as np
import pytest

import tvid
from tvid.bus import hil
from tvid.bus.firmware import fw_args_from_config, innov_args
from tvid.bus.protocol import SOURCE_INNOV, SOURCE_NONE
from hil_checks import check_common

LEAD = (0.114, -0.130, 0.695, -0.698)    # the mean adaptation of a training cohort (studies/innovation_lead.py)
DIRS = (LEAD, tuple(-x for x in LEAD))


def offline(h, cfg):
    e, u = (np.float32(x).astype(np.float64) for x in (h.e32, h.u32))
    return tvid.Pipeline(cfg, "double").run(e, u)


def same_innovation(h, ref, proto):
    """The firmware's innovation frames are the offline pipeline's, field by field."""
    dec = h.decoded
    assert dec.has_innov.all() and dec.have.all()
    ok = np.isfinite(ref.innov_stat)
    assert np.array_equal(dec.innov_valid, ok)
    assert np.array_equal(dec.bits["innov_stat"][ok], np.float32(ref.innov_stat[ok]).view(np.uint32))
    assert np.all(dec.bits["innov_stat"][~ok] == 0)                 # 0 where not valid
    assert np.array_equal(dec.innov_raw, ref.innov_raw)
    assert not np.any(dec.direction[~ok])                           # direction 0 where T is not valid
    det = ref.innov_detection
    assert dec.innov_detection() == ((det.onset, det.confirmation) if det else (None, None))
    conf = np.zeros(dec.n, bool)
    if det:
        conf[det.confirmation:] = True
    assert np.array_equal(dec.innov_confirmed, conf)
    src, at = dec.verdict()
    if ref.verdict is None:
        assert (src, at) == (None, None) and np.all(dec.source == SOURCE_NONE)
    else:
        names = [d.name for d in h.config.detectors]
        got = "innov" if src == SOURCE_INNOV else names[src]
        assert (got, at) == (ref.verdict.source, ref.verdict.confirmation)
        assert np.all(dec.source[:at] == SOURCE_NONE) and np.all(dec.source[at:] == src)   # latched
    assert np.array_equal(dec.retrieved, ref.retrieved)
    # cantools, from the DBC, on the received frames in order: the same T and verdict signals
    db = proto.db
    t_id, v_id = (db.get_message_by_name(n).frame_id for n in ("AscInnovation", "AscVerdict"))
    ts = [db.decode_message(t_id, r.data)["innov_stat"] for r in h.stream.rx if r.arbitration_id == t_id]
    vs = [db.decode_message(v_id, r.data, decode_choices=False) for r in h.stream.rx if r.arbitration_id == v_id]
    assert len(ts) == len(vs) == dec.n
    assert np.array_equal(np.float32(ts), np.float32(dec.bits["innov_stat"].view(np.float32)))
    assert [v["InnovRaw"] for v in vs] == dec.innov_raw.astype(int).tolist()
    assert [v["VerdictSource"] for v in vs] == dec.source.tolist()
    assert [v["Retrieved"] for v in vs] == dec.retrieved.astype(int).tolist()


def test_innovation_on_the_bus_is_the_offline_pipelines(fw, proto):
    """The paper's bank and the innovation detector along +-LEAD on a TV12F run with a minute of
    run-in: 8-frame bursts, bit-identical to the offline pipeline; the detector confirms after the
    change and gives the verdict (before the MA detectors); the other outputs are the paper's."""
    cfg = tvid.Config(innov=tvid.Innovation(directions=DIRS))
    h = hil.run("pipe", condition="TV12F", seed=1, run_in=60.0, fw=fw, config=cfg)
    check_common(h)
    assert h.offline["identical"], h.offline
    assert h.offline["innov_stat"] == h.offline["verdict_flags"] == h.decoded.n
    ref = offline(h, cfg)
    same_innovation(h, ref, proto)
    assert ref.verdict is not None and ref.verdict.source == "innov"
    assert ref.innov_detection.confirmation * cfg.T > h.sim.t_change
    assert np.isfinite(ref.innov_stat).sum() > 5000 and ref.innov_raw.sum() > 50
    assert {0, 1} <= set(h.decoded.direction[np.isfinite(ref.innov_stat)].tolist())   # both directions gave T
    paper = offline(h, tvid.Config())
    for name in ("Ke", "Kedot", "zeta", "omega"):
        assert np.array_equal(getattr(ref, name), getattr(paper, name)), name
    # the burst: Ke Kedot zeta omega, T, verdict, detection, health, one code
    ids = [r.arbitration_id for r in h.stream.rx[:8]]
    assert ids == [proto.ids[n] for n in ("AscKe", "AscKedot", "AscZetaNm", "AscOmegaNm", "AscInnovation",
                                           "AscVerdict", "AscDetection", "AscHealth")]


def test_innovation_with_sigma_and_a_detector_verdict(fw, proto):
    """--sigma and --innov-dir together: 12-frame bursts (the sigmas before T); a quick MA
    detector on Kedot confirms first and gives the verdict (source 0), the innovation detector's
    own confirmation still travels in its bits."""
    dets = [tvid.Detector("Kedot", "MA", delta=0.004, dT=0.25, n_s=250)]
    inn = tvid.Innovation(directions=DIRS, bin_len=20, delay_bins=3, ref_warm=600, v_warm=400,
                          threshold=3.0, dwell=10)
    cfg = tvid.Config(sigma=True, detectors=dets, innov=inn)
    h = hil.run("pipe", condition="TV12F", seed=1, fw=fw, config=cfg, samples=4000)
    check_common(h)
    assert h.offline["identical"], h.offline
    ref = offline(h, cfg)
    same_innovation(h, ref, proto)
    assert ref.verdict.source == "MA-Kedot" and h.decoded.verdict()[0] == 0
    assert ref.innov_detection is not None and ref.innov_detection.confirmation > ref.verdict.confirmation
    assert len(h.stream.rx) == 12 * 4000


def test_sparse_retrieval_on_the_bus(fw, proto):
    """The innovation detector alone with --retrieve-every 10: Retrieved marks the retrieved
    samples, the parameters in between are not valid (GainsValid 0, sent as 0), all as offline."""
    cfg = tvid.Config(detectors=[], innov=tvid.Innovation(directions=DIRS), retrieve_every=10)
    h = hil.run("pipe", condition="TV12F", seed=2, fw=fw, config=cfg, samples=3000)
    check_common(h)
    assert h.offline["identical"], h.offline
    ref = offline(h, cfg)
    same_innovation(h, ref, proto)
    r = h.decoded.retrieved
    assert 250 <= r.sum() <= 300                        # (3000 - 300) / 10 estimating samples
    ke = h.decoded.bits["Ke"]
    assert not (h.decoded.gains_valid & ~r).any() and np.all(ke[~r] == 0)      # between: no estimate
    assert h.decoded.gains_valid[r].sum() > 200


def test_every_innovation_setting_reaches_the_firmware(fw, proto):
    """Every field of tvid.Innovation away from its default (the reference's nk and start too):
    fw_args_from_config maps it to an --innov-* option, the counts as N * T seconds that tvid-fw
    rounds back to N; the run is the offline one. An Innovation with a field mis-mapped would
    differ (each changes T)."""
    inn = tvid.Innovation(directions=(LEAD, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, -1.0)), bin_len=37,
                          delay_bins=4, ref_warm=777, v_warm=555, lambda_s=0.985, lambda_v=0.9993,
                          threshold=4.25, dwell=33, detect_start=1234, ref_lambda=0.9991, nk=27,
                          start_sample=321)
    cfg = tvid.Config(innov=inn)
    args = innov_args(inn, cfg.T)
    assert args[args.index("--innov-dwell") + 1] == repr(33 * 0.01)
    assert args[args.index("--innov-ref-nk") + 1] == "27" and args.count("--innov-dir") == 3
    assert set(innov_args(inn, 0.01)) <= set(fw_args_from_config(cfg))
    h = hil.run("pipe", condition="TV12F", seed=3, fw=fw, config=cfg, samples=5000)
    check_common(h)
    assert h.offline["identical"], h.offline
    ref = offline(h, cfg)
    same_innovation(h, ref, proto)
    assert np.isfinite(ref.innov_stat).sum() > 1000
    default_ref = offline(h, tvid.Config(innov=tvid.Innovation(directions=inn.directions)))
    assert not np.array_equal(np.isfinite(ref.innov_stat), np.isfinite(default_ref.innov_stat))
    plain = fw_args_from_config(tvid.Config())       # the default burst: no new option at all
    assert not {"none", "--innov-dir", "--retrieve-every"} & set(plain) and plain.count("--det") == 2
    assert fw_args_from_config(tvid.Config(detectors=[]))[-2:] == ["--det", "none"]
    with pytest.raises(ValueError, match="directions"):
        innov_args(tvid.Innovation(directions=()), 0.01)


def test_firmware_refuses_a_bad_innovation_setting(fw):
    """A setting libtvid refuses never reaches a run: tvid-fw's usage error names the option."""
    for bad, msg in ((["--innov-dir", "0,0,0,0"], "--innov-dir: need four numbers"),
                     (["--innov-dwell", "1"], "--innov-dwell needs the innovation detector"),
                     (["--innov-dir", "1,0,0,0", "--innov-lambda-s", "1.5"], "--innov-lambda-s: need 0 < X < 1"),
                     (["--retrieve-every", "5"], "--retrieve-every: more than 1 needs an empty parameter bank")):
        p = subprocess.run([fw, *bad], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=20)
        assert p.returncode == 2 and msg in p.stderr, (bad, p.stderr)


def test_cli_hil_reports_the_innovation_and_monitor_shows_it(fw, tmp_path):
    """tvid hil --innov-dir: the summary's innovation and verdict lines, JSON, exit 0; tvid
    monitor --replay of its log shows T, the detector's bits and the verdict's source."""
    from tvid import cli
    log, js = tmp_path / "innov.log", tmp_path / "innov.json"
    d = ",".join(map(str, LEAD))
    args = cli.build_parser().parse_args(
        ["hil", "--bus", "pipe", "--fw", fw, "--run-in", "60", "--log", str(log), "--json", str(js),
         "--no-progress", "--innov-dir", d, "--innov-threshold", "6", "--innov-dwell", "0.5"])
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = args.func(args)
    out = buf.getvalue()
    assert rc == 0, out
    assert re.search(r"^innovation detector \(tvid-fw --innov-dir, 1 direction\(s\), threshold 6, dwell 50", out, re.M)
    assert re.search(r"^verdict \(the bank's first confirmation, AscVerdict\): innov at t = [0-9.]+ s", out, re.M), out
    assert "verdict source/flags 14192/14192" in out and "IDENTICAL" in out
    info = json.loads(js.read_text())
    assert info["verdict"]["source"] == "innov" and info["innovation"]["score"] == "TP"
    assert info["innovation"]["confirmation_time"] == info["verdict"]["confirmation_time"]
    args = cli.build_parser().parse_args(["monitor", "--replay", str(log), "--count", "14000", "--lines",
                                          "--interval", "1000"])
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert args.func(args) == 0
    last = buf.getvalue().strip().splitlines()[-1]
    assert re.search(r"T [0-9.e+-]+ V-C verdict Innovation", last), last
    from tvid.cli import CliError
    for bad, msg in ((["--innov-dir", "1,2,3"], "need four numbers"),
                     (["--innov-threshold", "3"], "need the innovation detector"),
                     (["--retrieve-every", "0"], ">= 1")):
        a = cli.build_parser().parse_args(["hil", "--fw", fw, "--no-progress", "--samples", "10", *bad])
        with pytest.raises(CliError, match=re.escape(msg)):
            a.func(a)
