# SPDX-License-Identifier: MIT
"""The innovation detector (tvid_innov.h) against an oracle built from the header's equations
with other code: the reference theta from libtvid's RLS as the pipeline runs it (itself checked
against padasip, test_cli's bench), the exponential windows by scipy.signal.lfilter, the ring's
timing from the header's rules; then its detection on the simulator's TV12F run."""
import numpy as np
import pytest
from scipy.signal import lfilter

from tvid import Config, Innovation, InnovationDetector, Pipeline, TvidError
from tvid.lib.pipeline import PAPER_RLS
from tvid.sim.plant import PilotParams, Scenario, simulate

LEAD = (0.114, -0.130, 0.695, -0.698)   # the mean adaptation of a training cohort (studies/innovation_lead.py)


@pytest.fixture(scope="module")
def run():
    return simulate(Scenario("TV12F", run_in=10.0, seed=3), PilotParams.default("TV12F"))


def oracle(cfg: Innovation, e, u):
    """T(k) and valid(k) as tvid_innov.h defines them, computed without its loop."""
    n, nk = e.size, PAPER_RLS["nk"]                        # alone, the reference is the paper's model
    slow = Pipeline(Config(lam=cfg.ref_lambda, rls_form="conventional")).run(e, u).theta
    phi = np.zeros((n, 4))
    phi[1:, 0], phi[2:, 1] = -u[:-1], -u[:-2]
    phi[nk:, 2], phi[nk + 1:, 3] = e[:-nk], e[:-nk - 1]
    k0 = PAPER_RLS["start_sample"]                          # every sample estimates from here on
    snaps = np.arange(k0 + cfg.ref_warm + cfg.bin_len - 1, n, cfg.bin_len)   # after the step of k
    D = cfg.delay_bins
    k_s = snaps[D - 1] + 1                                  # scoring starts once the ring is full
    ks = np.arange(k_s, n)
    taken = np.searchsorted(snaps, ks, side="left")         # snapshots before sample k
    oldest = snaps[taken - D]
    eps = u[ks] - np.einsum("ij,ij->i", phi[ks], slow[oldest])
    dirs = np.asarray(cfg.directions, float)
    S = lfilter([1.0], [1.0, -cfg.lambda_s], (phi[ks] @ dirs.T) * eps[:, None], axis=0)
    V2 = lfilter([1.0 - cfg.lambda_v], [1.0, -cfg.lambda_v], S ** 2, axis=0)
    scored = np.arange(1, ks.size + 1)
    V = V2 / (1.0 - cfg.lambda_v ** scored)[:, None]
    at = np.searchsorted(ks, oldest)                        # the scored row of each oldest snapshot
    has = oldest >= k_s
    v_old = np.where(has[:, None], V[np.minimum(at, ks.size - 1)], 0.0)
    n_old = np.where(has, scored[np.minimum(at, ks.size - 1)], 0)
    valid = np.zeros(n, bool)
    valid[ks] = n_old >= cfg.v_warm
    r = np.where((S > 0) & (v_old > 0), S ** 2 / np.where(v_old > 0, v_old, 1.0), 0.0)
    stat = np.zeros(n)
    stat[ks] = np.sqrt(r.max(axis=1))
    return np.where(valid, stat, 0.0), valid


def test_statistic_is_the_headers(run):
    cfg = Innovation(directions=(LEAD, tuple(-x for x in LEAD)))
    got = InnovationDetector(cfg).run(run.e, run.u)
    want, valid = oracle(cfg, run.e, run.u)
    assert np.array_equal(got.valid, valid) and valid.sum() > 3000
    np.testing.assert_allclose(got.stat[valid], want[valid], rtol=1e-9, atol=1e-12)
    assert (got.stat[~valid] == 0).all()
    first = int(np.argmax(valid))     # the header's formula for the first valid sample
    assert first == PAPER_RLS["start_sample"] + cfg.ref_warm + (2 * cfg.delay_bins - 1) * cfg.bin_len + cfg.v_warm


def test_detects_the_tv12f_adaptation_after_the_change(run):
    k_change = int(round(run.t_change / 0.01))
    for precision in ("double", "float"):
        det = InnovationDetector(Innovation(directions=(LEAD,)), precision)
        r = det.run(run.e, run.u)
        assert det.check() == 0
        assert r.confirmation is not None, precision
        assert k_change < r.onset and r.confirmation == r.onset + det.config.dwell - 1
        assert r.confirmation < k_change + 500, precision    # within 5 s of a sudden change
        assert r.raw[r.onset:r.confirmation + 1].all() and not r.raw[r.onset - 1]


def test_rejected_samples_change_nothing_but_the_count(run):
    cfg = Innovation(directions=(LEAD,))
    e, u = run.e.copy(), run.u.copy()
    e[4000], u[6000] = np.nan, 1e6
    r = InnovationDetector(cfg).run(e, u)
    assert r.rejected == 2 and r.status[4000] == -2 and r.status[6000] == -3
    clean = InnovationDetector(cfg).run(np.delete(e, [4000, 6000]), np.delete(u, [4000, 6000]))
    np.testing.assert_array_equal(np.delete(r.stat, [4000, 6000]), clean.stat)


def test_bad_configurations_are_refused():
    with pytest.raises(ValueError, match="directions"):
        Innovation(directions=()).c_config()
    with pytest.raises(ValueError, match="directions"):
        Innovation(directions=((1.0, 2.0),)).c_config()
    for bad in ({"directions": ((0.0, 0.0, 0.0, 0.0),)}, {"directions": (LEAD,), "threshold": 0.0},
                {"directions": (LEAD,), "lambda_s": 1.0}, {"directions": (LEAD,), "delay_bins": 0}):
        with pytest.raises(TvidError):
            InnovationDetector(Innovation(**bad))
    with pytest.raises(ValueError):
        InnovationDetector(Innovation(directions=(LEAD,))).run(np.zeros(3), np.zeros(4))


# ---- in the pipeline (Config.innov): tvid_pipeline.h's innovation stage, verdict, sparse retrieval

def test_the_pipeline_stage_is_the_detector_and_leaves_the_paper_alone(run):
    cfg = Innovation(directions=(LEAD,))
    e, u = run.e.copy(), run.u.copy()
    e[4000] = np.nan                                          # a rejected row
    for precision in ("double", "float"):
        paper = Pipeline(Config(), precision).run(e, u)
        with_innov = Pipeline(Config(innov=cfg), precision)
        r = with_innov.run(e, u)
        alone = InnovationDetector(cfg, precision).run(np.delete(e, 4000), np.delete(u, 4000))
        np.testing.assert_array_equal(np.delete(r.innov_stat, 4000), np.where(alone.valid, alone.stat, np.nan))
        np.testing.assert_array_equal(np.delete(r.innov_raw, 4000), alone.raw)
        assert r.innov_detection.onset == alone.onset + (alone.onset >= 4000)   # input rows
        for name in ("theta", "Ke", "Kedot", "zeta", "omega", "valid", "status"):
            np.testing.assert_array_equal(getattr(r, name), getattr(paper, name), err_msg=name)
        assert [d.confirmation for d in r.detections] == [d.confirmation for d in paper.detections]
        assert with_innov.check() == 0


def test_the_verdict_is_the_banks_first_confirmation(run):
    cfg = Config(innov=Innovation(directions=(LEAD,)))
    r = Pipeline(cfg).run(run.e, run.u)
    stages = [(d.confirmation, i, d.detector.name) for i, d in enumerate(r.detections) if d.confirmed]
    stages.append((r.innov_detection.confirmation, len(r.detections), "innov"))
    want = min(stages)                                        # earliest; a tie goes to the lower stage
    assert (r.verdict.confirmation, r.verdict.source) == (want[0], want[2])
    # sample by sample, the same verdict appears at that row and stays
    p = Pipeline(cfg)
    steps = [p.step(e, u) for e, u in zip(run.e, run.u)]
    first = next(i for i, s in enumerate(steps) if s.verdict is not None)
    assert first == r.verdict.confirmation and steps[-1].verdict == r.verdict
    assert all(s.verdict == r.verdict for s in steps[first:])
    only_innov = Pipeline(Config(detectors=[], innov=Innovation(directions=(LEAD,)))).run(run.e, run.u)
    assert only_innov.verdict == only_innov.innov_detection and only_innov.verdict.source == "innov"


def test_a_sparse_retrieval_is_the_full_one_on_its_samples(run):
    base = Config(detectors=[], innov=Innovation(directions=(LEAD,)))
    every = Pipeline(base).run(run.e, run.u)
    sparse = Pipeline(Config(detectors=[], innov=base.innov, retrieve_every=10)).run(run.e, run.u)
    k = np.arange(run.e.size)
    estimating = (every.status == 0) & every.retrieved
    np.testing.assert_array_equal(sparse.retrieved, estimating & (k % 10 == 0))
    np.testing.assert_array_equal(sparse.theta, every.theta)
    np.testing.assert_array_equal(sparse.innov_stat, every.innov_stat)
    on = sparse.retrieved
    np.testing.assert_array_equal(sparse.Ke[on], every.Ke[on])
    assert not sparse.valid[~on].any() and (sparse.Ke[~on] == 0).all()    # between: no estimate
    assert sparse.retrieved.sum() * 9 < every.retrieved.sum()
    for bad in (Config(retrieve_every=10), Config(detectors=[], sigma=True, retrieve_every=10),
                Config(detectors=[], retrieve_every=10), Config(retrieve_every=0)):
        with pytest.raises(TvidError):
            Pipeline(bad)


def test_identify_runs_a_settings_files_innovation_detector_and_reports_the_verdict(run, tmp_path, capsys):
    import json

    from tvid.cli import main
    from tvid.csvio import write_columns

    rec = tmp_path / "run.csv"
    write_columns(str(rec), {"t": run.t, "e": run.e, "u": run.u})
    setting = {"name": "s", "detectors": [{"param": "Ke", "method": "MA", "delta": 0.06, "dT": 3.0, "n_s": 1500,
                                           "side": "both"}],
               "innov": {"directions": [list(LEAD)], "threshold": 6.0, "dwell": 40}}
    (tmp_path / "s.json").write_text(json.dumps(setting))
    est, summ = tmp_path / "est.csv", tmp_path / "sum.json"
    assert main(["identify", "--in", str(rec), "--settings", str(tmp_path / "s.json"), "--out", str(est),
                 "--summary-json", str(summ)]) == 0
    printed = capsys.readouterr().out
    want = Pipeline(Config(detectors=[tvid_detector("Ke", 0.06, 3.0)],
                           innov=Innovation(directions=(LEAD,), threshold=6.0, dwell=40))).run(run.e, run.u)
    s = json.loads(summ.read_text())
    assert s["innov"]["confirmation_time"] == pytest.approx(want.innov_detection.confirmation_time, abs=1e-9)
    assert s["verdict"]["source"] == want.verdict.source
    assert f"verdict (first confirmation of the bank): {want.verdict.source} confirmed at" in printed
    cols = np.genfromtxt(est, delimiter=",", names=True)     # estimates hold NaN where not valid
    np.testing.assert_allclose(cols["innov_stat"], want.innov_stat, rtol=1e-15, equal_nan=True)
    assert cols["verdict"].sum() == run.t.size - want.verdict.confirmation
    for bad, why in (({"directions": [[0, 0, 0, 0]]}, "tvid_innov_config_check"), ({"directions": [list(LEAD)], "x": 1},
                                                                              "unknown field")):
        (tmp_path / "bad.json").write_text(json.dumps({**setting, "innov": bad}))
        assert main(["identify", "--in", str(rec), "--settings", str(tmp_path / "bad.json"), "--out", str(est)]) == 2
        assert why in capsys.readouterr().err


def tvid_detector(param, delta, dT):
    from tvid import Detector
    return Detector(param=param, method="MA", delta=delta, dT=dT, n_s=1500, side="both")
