# SPDX-License-Identifier: MIT
"""Tests of the experiment replication: the experiment runner (tvid.experiment), tuning
(tvid.tune), the report (tvid.report) and the experiment/tune/report subcommands (scoring on
hand-made cases: test_scoring.py; the cohort: test_cohort.py).

Small cohorts only (2 participants, one run-in level, one repetition: 4 protocol runs), so the
whole file runs in a few seconds.
"""
import itertools
import json
import os
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import tvid
from tvid.cli import main
from tvid.experiment import report, scoring, tune
from tvid.experiment import runner as ex
from tvid.lib.pipeline import Detector
from tvid.lib.trace import TraceDetector
from tvid.sim import cohort as co

M = scoring.M


# --- a small experiment ------------------------------------------------------------------------

def _small(seed):
    return co.Cohort(seed, n_participants=2, run_ins=(10.0,), repetitions=1, n_reference=1)


@pytest.fixture(scope="module")
def small_exp():
    tuned = ex.paper_setting()
    tuned.name = "alt"
    tuned.detectors[("MA", "Kedot")] = Detector("Kedot", "MA", 0.016, 1.0, 1500, side="above")
    return ex.run_experiment(_small(11), [tuned], jobs=1, progress=False)


def test_small_experiment_runs_and_reproduces_pipeline(small_exp):
    e = small_exp
    assert len(e.records) == 4 and len(e.refs) == 2
    assert e.pipeline_check == (4 * 4 + 2 * 2, 0)      # MA+TICA x 2 per run, MA x 2 per reference
    assert all(r.rejected == 0 and r.check == 0 for r in e.records + e.refs)
    # TICA centres come from the identified reference runs, not the true values
    for p in e.cohort:
        c = e.centres[p.pid]
        assert abs(c["Ke"] - p.ke_before) < 0.3 * p.ke_before
        assert c["Kedot"] != pytest.approx(p.kedot_before, rel=1e-3)
    tab = e.evaluations["default"].table()
    assert set(tab) == {(c, m, p) for c in co.CONDITIONS for m in ex.METHODS for p in ex.PARAMS}
    assert all(cf.n == 2 and cf.TN == 0 for cf in tab.values())
    # deterministic: the same cohort again gives the same traces and outcomes
    again = ex.run_experiment(_small(11), jobs=2, progress=False)      # worker processes
    np.testing.assert_array_equal(again.records[0].Kedot, e.records[0].Kedot)
    assert again.evaluations["default"].outcomes == e.evaluations["default"].outcomes


def test_run_experiments_identifies_each_run_by_each_estimator(small_exp):
    """One simulation per run, identified by ARX and by IV: the ARX result is the single-estimator
    experiment's, the IV one sees the same runs (button, change) through other estimates, with
    its own TICA centres."""
    both = ex.run_experiments(_small(11), ("arx", "iv"), jobs=1, progress=False)
    arx, iv = both["arx"], both["iv"]
    assert arx.estimator == "arx" and iv.estimator == "iv" and iv.config.estimator == "iv"
    for a, b, c in zip(small_exp.records, arx.records, iv.records):
        np.testing.assert_array_equal(a.Kedot, b.Kedot)
        assert (b.t_button, b.t_change, b.spec) == (c.t_button, c.t_change, c.spec)
        assert not np.array_equal(np.nan_to_num(b.Kedot), np.nan_to_num(c.Kedot))
    assert arx.evaluations["default"].outcomes == small_exp.evaluations["default"].outcomes
    assert iv.centres != arx.centres and iv.pipeline_check[1] == 0
    with pytest.raises(ValueError):
        ex.run_experiments(_small(11), ("arx", "ud"), jobs=1, progress=False)


def test_watch_mask_and_detect_from(small_exp):
    r = small_exp.records[0]
    w = ex.watch_mask(r, 5.0)
    assert not w[:500].any() and (w[500:] == r.valid[500:]).all()
    ww = ex.watch_mask(r, None)                # each run's own measurement window
    k0 = int(round(r.run_in / r.T))
    assert not ww[:k0].any() and (ww[k0:] == r.valid[k0:]).all()


def test_first_confirmations_hand_made():
    kv = np.array([10, 11, 12, 13, 20, 21, 22, 23, 24, 25])     # watched samples (gap 14..19)
    raw = np.array([1, 1, 0, 1, 1, 1, 1, 0, 1, 1], dtype=bool)
    dw = np.array([0, 1, 2, 8, 9, 10, 11])
    onset, conf = tune.first_confirmations(kv, raw, kv, dw)
    # runs: [10, 11] span 1; [13, 20, 21, 22] span 9 (the gap of unwatched samples does not end
    # it); [24, 25] span 1
    assert onset.tolist() == [10, 10, 13, 13, 13, -1, -1]
    assert conf.tolist() == [10, 11, 20, 21, 22, -1, -1]
    o2, c2 = tune.first_confirmations_2d(kv, np.vstack([raw, ~raw, np.zeros_like(raw)]), kv, dw)
    assert o2[0].tolist() == onset.tolist() and c2[0].tolist() == conf.tolist()
    assert o2[1].tolist() == [12, -1, -1, -1, -1, -1, -1] and c2[1].tolist() == [12, -1, -1, -1, -1, -1, -1]
    assert (o2[2] == -1).all() and (c2[2] == -1).all()
    # the same with the C detector on a synthetic trace (TICA at 0: raw where p > 0.5)
    p = np.full(30, np.nan)
    p[kv] = np.where(raw, 1.0, 0.0)
    for d, want in zip(dw, conf):
        det = TraceDetector(Detector("Ke", "TICA", 0.5, dT=d * 0.01)).run(p)
        assert (det.confirmation if det.confirmed else -1) == want


@pytest.mark.parametrize("method", ex.ALL_METHODS)
def test_fast_path_matches_libtvid_detector(small_exp, method):
    """The oracle of the tuning: the numpy replica against the C detector, every kind (a
    population sigma with ddof 1, or a window that holds the sample itself, fails here), on
    every parameter it watches (TL: the kinds of TL_METHODS)."""
    rng = np.random.default_rng(3)
    for p in [q for m, q in ex.DETECTOR_KEYS if m == method]:
        cands = tune.candidates(method, p)
        pick = [cands[i] for i in rng.choice(len(cands), 30, replace=False)]
        n, bad = tune.crosscheck(small_exp, method, p, pick)
        assert n == 30 * 4 and bad == 0


def test_fast_path_families_in_one_pass_match_one_at_a_time(small_exp):
    """run_families (what tune_setting calls: every family in one pass over the runs, the moving
    averages, window sigmas and CUSUM sums of a run shared between the kinds) gives exactly
    what run gives family by family, for every family of the grid on random candidates."""
    rng = np.random.default_rng(17)
    fams = []
    for m, p in tune.grid_keys():
        cands = tune.candidates(m, p)
        fams.append((m, p, [cands[i] for i in rng.choice(len(cands), min(40, len(cands)),
                                                            replace=False)]))
    fe = tune.FastEvaluator(small_exp.records, small_exp.centres, small_exp.detect_from)
    together = fe.run_families(fams)
    assert len(together) == len(fams)
    for (m, p, cands), (onset, conf) in zip(fams, together):
        o1, c1 = tune.FastEvaluator(small_exp.records, small_exp.centres,
                                    small_exp.detect_from).run(m, p, cands)
        np.testing.assert_array_equal(onset, o1)
        np.testing.assert_array_equal(conf, c1)
        assert (conf >= 0).any() or m.startswith("TICA")     # something was detected


def test_detect_outcome_is_run_detectors_memoised(small_exp):
    """The memoised outcome (TraceDetector.first: fed up to the first confirmation) equals
    libtvid's TraceDetector run over the whole trace on every record and detector of the
    default setting, each windowed one also gated, and a second call is served from the
    record's memo; in both precisions."""
    s = ex.default_setting()
    n_conf = 0
    for r in small_exp.records + small_exp.refs:
        for (m, p) in s.keys():
            c = small_exp.centres[r.spec.participant.pid][p] if m in ex.FIXED_CENTRE else 0.0
            d0 = s.detector(m, p, c)
            for d, df, prec in itertools.product(
                    [d0] + ([] if m in ex.FIXED_CENTRE else [replace(d0, gate=0.2)]),
                    (small_exp.detect_from, None), ("double", "float")):
                want = ex.run_detector(r, d, df, prec)
                got = ex.detect_outcome(r, d, df, prec)
                assert (got.confirmed, got.onset, got.confirmation, got.onset_time,
                        got.confirmation_time) == (want.confirmed, want.onset, want.confirmation,
                                                   want.onset_time, want.confirmation_time)
                assert ex.detect_outcome(r, d, df, prec) is got
                n_conf += got.confirmed
    assert n_conf > 0


@pytest.mark.parametrize("method", ("MA-SIGMA", "CUSUM-SIGMA"))
def test_fast_path_matches_libtvid_without_a_usable_sigma(small_exp, method):
    """A stretch held constant (a frozen estimate) gives s = 0: libtvid has no band there (a
    non-detection that ends a raw run, no CUSUM update), and the jump out of it is many sigmas;
    the fast path does the same, candidate by candidate."""
    recs = []
    for r in small_exp.records:
        kedot = r.Kedot.copy()
        kedot[3000:4200] = kedot[3000]            # > 2 n_s valid samples for n_s 250 and 500
        recs.append(replace(r, Kedot=kedot))
    # ungated: a gate would shut samples of the stretch (its sigma is the original trace's), and
    # a window only partly constant is not the case under test
    cands = [d for d in tune.candidates(method, "Kedot") if d.n_s in (250, 500) and not d.gate]
    pick = [cands[i] for i in np.random.default_rng(5).choice(len(cands), 40, replace=False)]
    n, bad = tune.crosscheck(small_exp, method, "Kedot", pick, records=recs)
    assert n == 40 * 4 and bad == 0
    det = TraceDetector(Detector("Kedot", method, 3.0, 0.0, 250, h=5.0))
    out = det.run(recs[0].Kedot, ex.watch_mask(recs[0], small_exp.detect_from))
    assert np.isnan(out.centre[3000 + 2 * 250:4200]).all()      # no band while s = 0


def _cusum_replay(dev, ok, slack):
    """cusum_update (tvid_detect_impl.h) in scalar IEEE double, the C's order: g = max(0, (g +
    x) - slack) for x = dev and -dev at the samples ``ok``; the sums after each step."""
    gu = gd = 0.0
    out = np.zeros((2, dev.size))
    for i, (x, use) in enumerate(zip(dev.tolist(), ok.tolist())):
        if use:
            gu = max((gu + x) - slack, 0.0)
            gd = max((gd - x) - slack, 0.0)
        out[:, i] = gu, gd
    return out


def test_detector_stats_are_the_steps_own(small_exp):
    """TraceDetector.stats, what the fast path compares with its thresholds, is what libtvid's
    step decided with, bit for bit: s as tvid_detector_scale gives it before the sample (fed up
    to, not including, it), band_valid as run() flags it, and the CUSUM sums those of Page's
    recursion on clip((p - centre) / s) in the C's order (scalar IEEE double here)."""
    r = small_exp.records[0]
    w = ex.watch_mask(r, small_exp.detect_from)
    n = 250
    st = TraceDetector(Detector("Kedot", "MA-SIGMA", 3.0, 0.0, n)).stats(r.Kedot, w, scale=True)
    run = TraceDetector(Detector("Kedot", "MA-SIGMA", 3.0, 0.0, n)).run(r.Kedot, w)
    np.testing.assert_array_equal(st.band_valid, np.isfinite(run.centre))
    ks = np.flatnonzero(w & np.isfinite(r.Kedot))
    for j in (n, n + 1, n + 777, ks.size - 1):
        det = TraceDetector(Detector("Kedot", "MA-SIGMA", 3.0, 0.0, n))
        det.run(r.Kedot[:ks[j]], w[:ks[j]])
        assert det.scale() == st.scale[ks[j]]
    assert np.isnan(st.scale[:ks[n]]).all()                # the window not yet full
    for method, slack in (("CUSUM", 0.005), ("CUSUM-SIGMA", 0.5)):
        cu = TraceDetector(Detector("Kedot", method, slack, 0.0, n, h=1e300)).stats(r.Kedot, w, cusum=True)
        if method == "CUSUM":
            c = TraceDetector(Detector("Kedot", "MA", 1e300, 0.0, n)).run(r.Kedot, w).centre
            ok = np.isfinite(c)
            x = np.where(ok, r.Kedot - c, 0.0)
        else:
            ok = st.band_valid
            with np.errstate(invalid="ignore", divide="ignore"):
                x = np.where(ok, np.clip((r.Kedot - run.centre) / st.scale, -1e6, 1e6), 0.0)
        g = _cusum_replay(x, ok, slack)
        assert (g[0] > 0).any() and (g[1] > 0).any()
        np.testing.assert_array_equal(cu.g_up, g[0])
        np.testing.assert_array_equal(cu.g_down, g[1])
    header = (Path(__file__).resolve().parents[2] / "libtvid/include/tvid/tvid_detect.h").read_text()
    assert float(re.search(r"#define TVID_DETECT_Z_MAX (\S+)", header).group(1)) == 1e6   # the clip above


def _at_thresholds(r, detect_from, method, n_s=250, top=4):
    """Candidates whose thresholds are the C detector's own statistics on run ``r`` (the
    largest few), and the neighbouring doubles: band kinds delta = |p - c| / unit at a sample
    (unit 1, |c| or s), CUSUM kinds h = the sum g+ or g- after a sample. Each decision there is
    within an ulp of its threshold, so any other rounding of the statistic re-decides it."""
    w = ex.watch_mask(r, detect_from)
    p = r.Kedot
    c = TraceDetector(Detector("Kedot", "MA", 1e300, 0.0, n_s)).run(p, w).centre
    out = []
    if method.startswith("CUSUM"):
        slack = 0.5 if method.endswith("SIGMA") else 0.002
        st = TraceDetector(Detector("Kedot", method, slack, 0.0, n_s, h=1e300)).stats(p, w, cusum=True)
        for side, g in (("above", st.g_up), ("below", st.g_down), ("both", np.maximum(st.g_up, st.g_down))):
            for v in np.unique(g[np.isfinite(c)])[-top:]:
                out += [Detector("Kedot", method, slack, 0.0, n_s, side=side, h=float(h))
                        for h in (np.nextafter(v, -np.inf), v, np.nextafter(v, np.inf))]
        return out
    if method == "MA-SIGMA":
        st = TraceDetector(Detector("Kedot", method, 1.0, 0.0, n_s)).stats(p, w, scale=True)
        unit = np.where(st.band_valid, st.scale, np.nan)
    else:
        unit = np.abs(c) if method == "MA-REL" else np.ones_like(c)
    with np.errstate(invalid="ignore"):
        for side, d in (("above", p - c), ("below", c - p), ("both", np.abs(p - c))):
            ratio = d / unit
            for v in np.unique(ratio[np.isfinite(ratio)])[-top:]:
                out += [Detector("Kedot", method, float(dl), 0.0, n_s, side=side)
                        for dl in (np.nextafter(v, -np.inf), v, np.nextafter(v, np.inf))]
    return out


@pytest.mark.parametrize("method", ("MA", "MA-REL", "MA-SIGMA", "CUSUM", "CUSUM-SIGMA"))
def test_fast_path_decides_like_libtvid_at_its_thresholds(small_exp, method):
    """Constructed to land on the thresholds: a synthetic Kedot (noise about a level, a step
    up and one down, the records' validity) and candidates whose delta or h is libtvid's own
    statistic at the samples where it is largest, and the doubles either side. A fast path
    that computes s, z or the CUSUM sums in any other order than the C's (numpy's prefix sums,
    the Lindley recursion by cumsum) re-decides some of them; this one agrees on every run."""
    rng = np.random.default_rng(23)
    recs = []
    for r in small_exp.records:
        x = 0.31 + 0.004 * rng.standard_normal(r.n)
        x[r.n // 2:] += 0.02
        x[3 * r.n // 4:] -= 0.035
        recs.append(replace(r, Kedot=np.where(np.isfinite(r.Kedot), x, np.nan)))
    pick = [d for r in recs for d in _at_thresholds(r, small_exp.detect_from, method)]
    n, bad = tune.crosscheck(small_exp, method, "Kedot", pick, records=recs)
    assert n == len(pick) * len(recs) and bad == 0


def _numpy_dispatch_variations():
    """(tier, features to disable) for each of numpy's vector tiers this CPU has, AVX-512
    (X86_V4) and AVX2 (X86_V3): the tier and every dispatch target above it (numpy keeps a
    tier that a higher enabled one implies)."""
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:                                    # numpy < 2
        from numpy.core import _multiarray_umath as mu
    found, dispatch = mu.__cpu_features__, list(mu.__cpu_dispatch__)
    out = []
    for tiers in (("X86_V4", "AVX512_SKX", "AVX512F"), ("X86_V3", "AVX2")):
        tier = next((t for t in tiers if t in dispatch), None)
        if tier is not None and found.get(tier):
            out.append((tier, [t for t in dispatch[dispatch.index(tier):] if found.get(t)]))
    return out


@pytest.mark.skipif("NPY_DISABLE_CPU_FEATURES" in os.environ, reason="already under a variation")
def test_fast_path_agreement_under_numpy_dispatch_variations():
    """The fast path's agreement tests (and TraceDetector.stats') again, in a subprocess per
    vector tier of this CPU switched off (NPY_DISABLE_CPU_FEATURES): numpy then takes other
    code paths (and the simulator gives other data), and the decisions must still be libtvid's."""
    variations = _numpy_dispatch_variations()
    if not variations:
        pytest.skip("numpy dispatches to neither AVX2 nor AVX-512 on this CPU")
    probe = ("import sys\ntry:\n from numpy._core._multiarray_umath import __cpu_features__ as f\n"
             "except ImportError:\n from numpy.core._multiarray_umath import __cpu_features__ as f\n"
             "print(int(bool(f.get(sys.argv[1]))))")
    for tier, off in variations:
        env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(off))
        on = subprocess.run([sys.executable, "-c", probe, tier], env=env, capture_output=True, text=True)
        assert on.stdout.strip() == "0", f"{tier} still enabled with {off}: {on.stderr}"
        res = subprocess.run([sys.executable, "-m", "pytest", __file__, "-q", "-p", "no:cacheprovider",
                              "-k", "(fast_path or steps_own) and not dispatch"], env=env,
                             capture_output=True, text=True, timeout=900)
        tail = res.stdout[-4000:] + res.stderr[-2000:]
        assert res.returncode == 0 and " passed" in res.stdout and "failed" not in res.stdout, \
            f"NPY_DISABLE_CPU_FEATURES={' '.join(off)}:\n{tail}"


def test_tuning_is_reproducible_and_agrees_with_c(small_exp):
    a = tune.tune_setting(small_exp)
    b = tune.tune_setting(small_exp)
    assert a.setting.detectors == b.setting.detectors
    assert a.n_candidates == tune.grid_size() and a.n_runs == 4
    small_exp.evaluate(a.setting)
    assert tune.fast_path_agrees(a, small_exp) == (2 * len(ex.DETECTOR_KEYS), 0)
    for (m, p), d in a.setting.detectors.items():
        assert d.method == m and d.param == p
        TraceDetector(a.setting.detector(m, p, 1.0))       # libtvid accepts it (any centre)
    with pytest.raises(ValueError):
        tune.tune_setting(small_exp, lag_constraint="TV12X")


def test_worst_case_objective_and_leave_one_model_out():
    """Folds are the pilot/remnant models; leaving a model out is training without its
    participants (participant 1 of a 2-participant mixed cohort is participant 1 of a
    1-participant one), and the fold scores' minimum is the objective."""
    kw = dict(run_ins=(10.0,), repetitions=1, n_reference=1, spec="mixed")
    two = ex.run_experiment(co.Cohort(21, n_participants=2, **kw), jobs=1, progress=False)
    one = ex.run_experiment(co.Cohort(21, n_participants=1, **kw), jobs=1, progress=False)
    models = co.COHORT_SPECS["mixed"].models
    cache = {}
    both = tune.tune_setting(two, cache=cache)
    assert both.folds == list(models[:2]) and both.n_runs == 4
    for ch in both.choices.values():
        assert ch.objective == min(ch.fold_objectives.values())
        assert ch.objective_mean == pytest.approx(np.mean(list(ch.fold_objectives.values())))
    # recomputed from the candidates' detections: each fold's score scaled to all runs, the
    # objective their minimum, and the choice (Ke: no lag constraint) the best minimum
    for (m, p), ch in both.choices.items():
        cands = tune.candidates(m, p)
        conf = cache[(m, p, tuple(map(repr, cands)))][1]
        J = []
        for f in both.folds:
            sel = np.array([r.spec.participant.model == f for r in two.records])
            recs = [r for r, s in zip(two.records, sel) if s]
            sc = tune._scores(conf[:, sel], recs)
            J.append(sum(tp - 2 * fp for tp, fp, _ in sc.values()) * len(two.records) / len(recs))
        Jmin = np.min(J, axis=0)
        assert ch.objective == Jmin[cands.index(ch.detector)]
        if p == "Ke":
            assert ch.objective == Jmin.max()
    lomo = tune.tune_setting(two, leave_out=models[1], cache=cache)
    alone = tune.tune_setting(one)
    assert lomo.folds == [models[0]] and lomo.leave_out == models[1] and lomo.n_runs == 2
    assert lomo.setting.detectors == alone.setting.detectors
    assert {k: c.objective for k, c in lomo.choices.items()} == \
        {k: c.objective for k, c in alone.choices.items()}
    with pytest.raises(ValueError):
        tune.tune_setting(one, leave_out=models[0])


def test_setting_json_round_trip(tmp_path):
    s = ex.paper_setting()
    s.name = "x"
    back = ex.Setting.from_json(json.loads(json.dumps(s.to_json())))
    assert back.detectors == s.detectors
    path = tmp_path / "tuned.json"
    path.write_text(json.dumps({"setting": s.to_json(), "tuning": {}}))
    assert ex.load_setting(str(path)).detectors == s.detectors
    bad = s.to_json()
    i = [d["method"] for d in bad["detectors"]].index("MA")
    bad["detectors"][i]["n_s"] = 5000                       # beyond TVID_MA_LEN_MAX
    path.write_text(json.dumps(bad))
    with pytest.raises(tvid.TvidError):
        ex.load_setting(str(path))


def test_report_builds_from_small_cohort(small_exp, tmp_path):
    files = report.write_report(small_exp, str(tmp_path / "rep"), command="tvid experiment", wall=1.0)
    names = {os.path.basename(f) for f in files}
    for want in ("summary.md", "results.json", "fig5_average_TV12F.png", "fig6_tica_default.png",
                 "fig7_ma_default.png", "fig7c_cusum_default.png", "fig8_lags_default.png",
                 "fig7_ma_alt.png", "fig8_lags_alt.png"):
        assert want in names, want
    for f in files:
        assert os.path.getsize(f) > 1000, f
    md = (tmp_path / "rep" / "summary.md").read_text()
    assert "paper TP" in md and "| TV12F | TICA | Kedot |" in md and "Welch" in md
    assert "Targets" in md                                   # the non-default setting
    res = json.loads((tmp_path / "rep" / "results.json").read_text())
    rows = res["evaluations"]["default"]["rows"]
    assert len(rows) == 12 and all(r["TP"] + r["FP"] + r["TN"] + r["FN"] == 2 for r in rows)
    assert {r["paper"]["TP"] for r in rows if r["method"] == "TICA" and r["param"] == "Kedot"} == {41}
    assert res["pipeline_check"]["mismatches"] == 0


def _evaluation(counts, lags=(), subjective=()):
    """A hand-made Evaluation: counts[(cond, method, param)] = (TP, FP, FN) of 72 runs; the TP
    outcomes carry the detection lags ``lags`` (s after the change), cycled."""
    outcomes = {}
    for key, (tp, fp, fn) in counts.items():
        lag = list(lags) or [2.0]
        out = [scoring.Outcome("TP", M + lag[i % len(lag)], None, M + lag[i % len(lag)], 1.0) for i in range(tp)]
        out += [scoring.Outcome("FP", 10.0, None, 10.0, 1.0)] * fp
        out += [scoring.Outcome("FN", None, None, None, 1.0)] * fn
        outcomes[key] = out
    subj = {c: list(subjective) or [3.0] * 8 for c in ("TV12F", "TV12S")}
    return ex.Evaluation(ex.paper_setting(), "confirmation", outcomes, subj)


def _verdicts(ev):
    return {t: ok for t, ok, _ in report.check_targets(ev)}


def test_check_targets_rules():
    """The met / not-met logic at its edges (65 TP and 4 FP of 72 for MA-Kedot; more than the
    paper's 12 Ke TP; median TP lag not later than the median subjective lag)."""
    ke = {("TV12F", m, "Ke"): (0, 0, 72) for m in ("TICA", "CUSUM")}
    met = _evaluation({("TV12F", "MA", "Kedot"): (65, 4, 3), ("TV12F", "MA", "Ke"): (13, 32, 27), **ke},
                      lags=[2.0, 3.0], subjective=[3.0] * 8)
    v = _verdicts(met)
    assert v["TV12F: MA on Kedot >= 65/72 TP, <= 4 FP"] is True
    assert v["TV12F: best method on Ke (most TP) > 12/72 TP (paper's best Ke)"] is True
    assert v["TV12F: ... and with fewer FP than the paper's 33 (dominates it; extra)"] is True
    assert v["TV12F: best Ke method with <= 4 FP > 12/72 TP (stricter; extra)"] is False
    assert v["TV12F: MA on Kedot median TP lag <= median subjective lag"] is True
    for tp, fp in ((64, 4), (65, 5)):
        ev = _evaluation({("TV12F", "MA", "Kedot"): (tp, fp, 72 - tp - fp), ("TV12F", "MA", "Ke"): (12, 0, 60)})
        assert _verdicts(ev)["TV12F: MA on Kedot >= 65/72 TP, <= 4 FP"] is False
        assert _verdicts(ev)["TV12F: best method on Ke (most TP) > 12/72 TP (paper's best Ke)"] is False
    late = _evaluation({("TV12F", "MA", "Kedot"): (65, 4, 3)}, lags=[3.5], subjective=[3.0] * 8)
    assert _verdicts(late)["TV12F: MA on Kedot median TP lag <= median subjective lag"] is False


# --- command line ------------------------------------------------------------------------------

def test_cli_experiment_small(tmp_path, capsys):
    out = tmp_path / "exp"
    rc = main(["experiment", "--participants", "1", "--jobs", "2", "--no-plots", "--no-progress",
               "--out-dir", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "runs/s" in text and "wall time" in text and "21 runs (18 protocol + 3 reference)" in text
    assert (out / "summary.md").is_file() and (out / "results.json").is_file()


@pytest.mark.parametrize("argv", [
    ["tune", "--train-seed", "4", "--test-seed", "4", "--no-progress"],
    ["experiment", "--settings", "/nonexistent/tuned.json", "--no-progress"],
    ["experiment", "--detect-from", "soon", "--no-progress"],
    ["experiment", "--participants", "0", "--no-progress"],
    ["report", "--jobs", "0", "--no-progress"],
])
def test_cli_unusable_options_exit_2(argv, tmp_path, capsys):
    assert main(argv + ["--out-dir", str(tmp_path / "o")]) == 2
    assert "tvid: error:" in capsys.readouterr().err


def test_cli_tune_small(tmp_path, capsys):
    """`tvid tune` on 2 participants: the generalisation matrices of the stationary and the
    mixed training cohort (2 participants = 2 models: two leave-one-model-out folds), and the
    tuned setting runs in `tvid identify --settings`."""
    out = tmp_path / "tune"
    rc = main(["tune", "--participants", "2", "--jobs", "1", "--no-progress", "--no-reports",
               "--extra-test-seeds", "--out-dir", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "candidates searched" in text and "targets on the test cohort" in text
    obj = json.loads((out / "tuned.json").read_text())
    assert obj["tuning"]["train_seed"] == 1 and obj["tuning"]["test_seed"] == 3
    assert obj["tuning"]["folds"] == ["nm/lp1/none"]
    gens = obj["generalisation"]
    assert [(g["cohort"], g["estimator"]) for g in gens] == [
        ("stationary", "arx"), ("mixed", "arx"), ("stationary", "iv"), ("mixed", "iv")]
    models = list(co.COHORT_SPECS["mixed"].models[:2])
    assert [s["label"] for s in gens[1]["sets"]] == (["train s1", "s3", "stationary s3", "high-drift s3",
                                                      "high-drift-corr0.5 s3", "high-drift-corr0 s3"]
                                                     + [f"LOMO {m}" for m in models])
    lomo = gens[1]["sets"][-1]
    assert lomo["runs"] == {"TV12F": 9, "TV12S": 9} and lomo["reference_runs"] == 3
    # every kind is in the matrix, default and tuned, and on the no-change runs
    assert {k.split("/")[1] for k in lomo["tuned"]} == set(ex.ALL_METHODS)
    assert set(lomo["reference_false_alarms"]["default"]) == {
        f"{m}-{p}" for m, p in ex.DETECTOR_KEYS if m not in ex.FIXED_CENTRE}
    # the IV matrices score other traces than the ARX ones
    assert gens[3]["sets"][0]["default"] != gens[1]["sets"][0]["default"]
    md = (out / "tune.md").read_text()
    for needle in ("## Generalisation matrix: tuned on stationary seed 1 (ARX)",
                   "## Generalisation matrix: tuned on mixed seed 1 (IV)", "| tuned on mixed s1 |",
                   "| tuned on mixed s1 (IV) |", f"LOMO {models[0]} (9)", "worst (TP−2FP)/72",
                   "| reference runs (tuned on mixed s1) |", "| pairing: estimator |",
                   "| best pairing: tuned on |"):
        assert needle in md, needle
    pair = [r for r in md.splitlines() if r.startswith("| ARX | mixed s1 |") or r.startswith("| IV | mixed s1 |")]
    assert len(pair) == 2 * len(ex.DETECTOR_KEYS)
    s = ex.load_setting(str(out / "tuned.json"))
    assert len(s.detectors) == len(ex.DETECTOR_KEYS)
    run = tmp_path / "run.csv"
    ref = tmp_path / "ti.csv"
    assert main(["simulate", "--condition", "TV12S", "--seed", "2", "--out", str(run)]) == 0
    assert main(["simulate", "--condition", "TI", "--seed", "3", "--out", str(ref)]) == 0
    assert main(["identify", "--in", str(run), "--out", str(tmp_path / "est.csv"), "--settings",
                 str(out / "tuned.json"), "--reference", str(ref)]) == 0
    header = (tmp_path / "est.csv").read_text().splitlines()[0].split(",")
    for m, p in s.keys():
        assert f"{m}-{p}_raw" in header and f"{m}-{p}_confirmed" in header


def test_cli_help_lists_commands(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for c in ("experiment", "tune", "report", "simulate", "identify", "demo", "bench"):
        assert c in text
    for c in ("experiment", "tune", "report"):
        assert main([c, "--help"]) == 0


@pytest.mark.parametrize("cohort, expect", [
    ("stationary", "tvid experiment --seed 3 --cohort stationary --settings t/tuned.json"),
    ("human-like", "tvid experiment --seed 3 --settings t/tuned.json"),
    ("mixed", "tvid experiment --seed 3 --cohort mixed --settings t/tuned.json"),
])
def test_tune_regenerate_line_names_the_cohort(cohort, expect):
    """tune trains on stationary by default, `tvid experiment` runs human-like by default: the
    train/test reports' Regenerate line carries --cohort unless it is the experiment's default,
    and parses back to tune's cohort and seed."""
    from tvid.cli import build_parser
    from tvid.cli.tune import experiment_command

    args = build_parser().parse_args(["tune", "--cohort", cohort])
    line = experiment_command(args, 3, "t/tuned.json")
    assert line == expect
    back = build_parser().parse_args(line.split()[1:])
    assert (back.cohort, back.seed, back.settings) == (cohort, 3, ["t/tuned.json"])


def test_cli_tune_reports_regenerate_the_test_cohort(tmp_path, capsys):
    """The test/ report written by `tvid tune` (stationary by default) regenerates with --cohort
    stationary, not with `tvid experiment`'s human-like default, and with tune's protocol
    options (--participants)."""
    out = tmp_path / "tune"
    assert main(["tune", "--participants", "1", "--jobs", "1", "--no-progress", "--no-plots",
                 "--gen-cohort", "none", "--estimators", "arx", "--extra-test-seeds",
                 "--out-dir", str(out)]) == 0
    capsys.readouterr()
    text = "\n".join(p.read_text() for p in (out / "test").glob("*.md"))
    assert (f"`tvid experiment --seed 3 --cohort stationary --participants 1 --settings "
            f"{out / 'tuned.json'}`") in text
