# SPDX-License-Identifier: MIT
"""The libtvid pipeline through the binding: Eigen back-to-back, recovery, windup, bad input."""
import numpy as np
import pytest

import tvid
from tvid.sim import plant as sim

PRECISIONS = ["double", "float"]


def eigen_rls(oracle, e, u, cfg=tvid.Config()):
    ffi = oracle.ffi
    out = np.empty((e.size, 4))
    rc = oracle.lib.tvid_ref_rls_run(
        ffi.from_buffer("double[]", np.ascontiguousarray(e)), ffi.from_buffer("double[]", np.ascontiguousarray(u)),
        e.size, cfg.nk, cfg.lam, list(cfg.theta0), cfg.p0, cfg.samples(cfg.t_start), ffi.from_buffer("double[]", out))
    assert rc == 0
    return out


def test_against_eigen_reference_full_run(tv12f_run, eigen_oracle):
    r = tv12f_run
    assert r.e.size == 8192
    res = tvid.Pipeline().run(r.e, r.u)
    ref = eigen_rls(eigen_oracle, r.e, r.u)
    # Relative to |theta| per sample: single coefficients pass through zero (a2 ~ 4e-5 here).
    rel = np.linalg.norm(res.theta - ref, axis=1) / np.linalg.norm(ref, axis=1)
    print(f"max relative theta difference libtvid vs Eigen: {rel.max():.3g}")
    assert rel.max() <= 1e-9


def test_eigen_reference_d2c_agrees(tv12f_run, eigen_oracle):
    """Every 7th identified theta of a run through both d2c's: same verdict, same numbers."""
    res = tvid.Pipeline().run(tv12f_run.e, tv12f_run.u)
    ffi = eigen_oracle.ffi
    compared = 0
    for k in range(300, 8192, 7):
        ct, pars = ffi.new("double[4]"), ffi.new("double[4]")
        rc = eigen_oracle.lib.tvid_ref_d2c(list(res.theta[k]), 0.01, ct, pars)
        assert (rc == 0) == bool(res.valid_nm[k]), (k, rc, res.theta[k])
        if rc == 0:
            np.testing.assert_allclose(list(pars), [res.Ke[k], res.Kedot[k], res.zeta[k], res.omega[k]],
                                       rtol=1e-9)
            compared += 1
    assert compared > 500


@pytest.mark.parametrize("precision", PRECISIONS)
def test_noise_free_recovery(exact_arx_run, precision):
    """All four parameters within 0.5 % at every sample from 10 s of estimation on
    (t >= 13 s). Noise-free, the only error left is the forgotten prior, which decays
    as lambda^k: x0.68 per second, so zeta (the slowest) is at 1.5 % at t = 10 s,
    0.45 % at 13 s and 5e-6 at 30 s (measured here)."""
    r = exact_arx_run
    assert r.nk_true == 28
    res = tvid.Pipeline(precision=precision).run(r.e, r.u)
    late = r.t >= tvid.Config().t_start + 10.0
    assert res.valid[late].all() and res.valid_nm[late].all()
    worst = {}
    for name, truth in (("Ke", r.ke), ("Kedot", r.kedot), ("zeta", r.zeta), ("omega", r.omega)):
        err = np.abs(getattr(res, name)[late] - truth[late]) / truth[late]
        worst[name] = err.max()
    print(precision, {k: f"{v:.2e}" for k, v in worst.items()})
    assert max(worst.values()) <= 0.005


def test_remnant_bias_is_bounded():
    """Remnant ratio 0.15 (motor noise through the neuromuscular dynamics, the
    simulator's default): the equation-error ARX estimate is biased, because the
    remnant is coloured, not white through the ARX denominator. Measured here over
    seeds 100-107 (median over t >= 10 s per run, then the mean over runs):
    Ke -1.0 %, Kedot -10.6 %, zeta -49 %, omega -19 %. The gains that the detectors
    use stay close; the neuromuscular parameters are pulled down. The bounds leave
    about 1.5x margin over the measurement."""
    bias = {k: [] for k in tvid.PARAMS}
    for seed in range(8):
        r = sim.simulate(sim.Scenario("TI", seed=100 + seed), sim.PilotParams.constant(remnant_ratio=0.15))
        res = tvid.Pipeline().run(r.e, r.u)
        late = (r.t >= 10.0) & res.valid_nm
        assert late.mean() > 0.8
        for name, truth in (("Ke", r.ke), ("Kedot", r.kedot), ("zeta", r.zeta), ("omega", r.omega)):
            bias[name].append(np.median(getattr(res, name)[late] / truth[late] - 1.0))
    mean = {k: float(np.mean(v)) for k, v in bias.items()}
    print("remnant 0.15 bias:", {k: f"{v:+.3f}" for k, v in mean.items()})
    bounds = {"Ke": 0.05, "Kedot": 0.16, "zeta": 0.70, "omega": 0.30}
    for k, b in bounds.items():
        assert abs(mean[k]) <= b, (k, mean[k])
    assert mean["zeta"] < 0 and mean["omega"] < 0     # the direction of the bias is part of the finding


@pytest.mark.parametrize("precision", PRECISIONS)
def test_windup_30_minutes_released_stick(exact_arx_run, precision):
    """30 min of e = u = 0, then tracking again: bounded P, invariants, re-convergence."""
    r = exact_arx_run
    pl = tvid.Pipeline(precision=precision)
    before = pl.run(r.e, r.u)
    ref = np.array([before.Ke[-1], before.Kedot[-1], before.zeta[-1], before.omega[-1]])
    for _ in range(180):                       # 180 x 1000 samples = 30 min at 100 Hz
        gap = pl.run(np.zeros(1000), np.zeros(1000))
        assert pl.check() == 0
        assert np.all(np.isfinite(gap.theta))
    assert np.trace(pl.P) <= 4e4 * (1 + 1e-5)
    assert pl.windup_holds > 100_000           # the guard, not luck, bounded P
    after = pl.run(r.e, r.u)
    assert pl.check() == 0
    back = np.arange(after.t.size) >= 1000    # from 10 s after tracking resumes
    est = np.column_stack([after.Ke, after.Kedot, after.zeta, after.omega])[back]
    assert np.all(np.abs(est / ref - 1.0) <= 0.05)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_bad_samples_rejected_state_untouched(tv12f_run, precision):
    r = tv12f_run
    n = 3000
    clean = tvid.Pipeline(precision=precision).run(r.e[:n], r.u[:n])
    rng = np.random.default_rng(5)
    bad_at = np.sort(rng.choice(n, 40, replace=False))
    bad_vals = [np.nan, np.inf, -np.inf, 1e30, -1e6, 2e4]
    e, u, is_bad = [], [], []
    for k in range(n):
        if k in set(bad_at):
            v = bad_vals[k % len(bad_vals)]
            e.append(v if k % 2 else r.e[k]), u.append(r.u[k] if k % 2 else v), is_bad.append(True)
        e.append(r.e[k]), u.append(r.u[k]), is_bad.append(False)
    pl = tvid.Pipeline(precision=precision)
    dirty = pl.run(np.array(e), np.array(u))
    is_bad = np.array(is_bad)
    assert pl.rejected == bad_at.size and pl.k == n and pl.check() == 0
    assert np.all(dirty.status[is_bad] < 0) and np.all(dirty.status[~is_bad] == 0)
    assert not dirty.valid[is_bad].any()
    # Bit-identical to the run that never saw the bad samples.
    np.testing.assert_array_equal(dirty.theta[~is_bad], clean.theta)
    np.testing.assert_array_equal(dirty.Kedot[~is_bad], clean.Kedot)


def test_step_matches_run(tv12f_run):
    r = tv12f_run
    batch = tvid.Pipeline().run(r.e[:600], r.u[:600])
    pl = tvid.Pipeline()
    steps = [pl.step(e, u) for e, u in zip(r.e[:600], r.u[:600])]
    np.testing.assert_array_equal(np.array([s.theta for s in steps]), batch.theta)
    assert [s.params.Ke for s in steps] == list(batch.Ke)
    assert steps[299].estimating is False and steps[300].estimating is True


def test_flush_pauses_for_a_delay_line(tv12f_run):
    """After flush() the next nk + 1 samples refill the delay line: theta frozen, not
    estimating; the one after updates again."""
    r = tv12f_run
    pl = tvid.Pipeline()
    pl.run(r.e[:1000], r.u[:1000])
    theta = pl.step(r.e[1000], r.u[1000]).theta
    pl.flush()
    nk = pl.config.nk
    refill = [pl.step(e, u) for e, u in zip(r.e[1001:1002 + nk], r.u[1001:1002 + nk])]
    assert all(not s.estimating and s.theta == theta and s.params.valid == 0 for s in refill)
    after = pl.step(r.e[1002 + nk], r.u[1002 + nk])
    assert after.estimating and after.theta != theta and after.params.valid == 7


def test_invalid_config_is_a_clear_error():
    with pytest.raises(tvid.TvidError, match="invalid argument"):
        tvid.Pipeline(tvid.Config(lam=1.5))
    with pytest.raises(ValueError, match="unknown parameter"):
        tvid.Pipeline(tvid.Config(detectors=[tvid.Detector(param="Kp")]))
    with pytest.raises(ValueError, match="method"):
        tvid.Pipeline(tvid.Config(detectors=[tvid.Detector(method="EWMA")]))
    with pytest.raises(tvid.TvidError):
        tvid.Pipeline(tvid.Config(nk=65))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_tv12f_adaptation_is_detected(tv12f_run, precision):
    """End to end on the sudden condition: the identified Kedot rises after the change
    and a TICA detector centred on the pre-change value confirms after M."""
    r = tv12f_run
    cfg = tvid.Config(detectors=[tvid.Detector("Kedot", "TICA", 0.02, centre=0.036),
                                 tvid.Detector("Kedot", "MA", 0.02)])
    res = tvid.Pipeline(cfg, precision).run(r.e, r.u)
    pre = (r.t > 20) & (r.t < r.t_change)
    post = r.t > r.t_change + 15
    assert np.median(res.Kedot[post & res.valid]) > np.median(res.Kedot[pre & res.valid]) + 0.02
    tica = res.detections[0]
    assert tica.confirmed and r.t_change < tica.onset_time < tica.confirmation_time < 60.0
    assert tica.confirmation_time - tica.onset_time == pytest.approx(3.0)


def test_tl_detector_sees_kedot_over_ke(tv12f_run):
    """TVID_PARAM_TL: a detector on "TL" in the pipeline sees Kedot / Ke where the gains are
    valid and Ke > 0, sample for sample the same as a TraceDetector fed that ratio (the
    experiment's RunRecord.TL); the adaptation raises TL and a one-sided MA on it confirms."""
    r = tv12f_run
    found = {}
    for det in (tvid.Detector("TL", "MA", 0.2, dT=1.0, side="above"),
                tvid.Detector("TL", "CUSUM-SIGMA", 2.0, dT=0.0, h=100.0, side="above")):
        res = tvid.Pipeline(tvid.Config(detectors=[det]), "double").run(r.e, r.u)
        ok = res.valid & (res.Ke > 0)
        tl = np.full(res.Ke.shape, np.nan)
        tl[ok] = res.Kedot[ok] / res.Ke[ok]
        ref = tvid.TraceDetector(det).run(tl, ok)
        got = res.detections[0]
        np.testing.assert_array_equal(got.centre, ref.centre)
        np.testing.assert_array_equal(got.raw, ref.raw)
        assert (got.confirmed, got.onset, got.confirmation) == (ref.confirmed, ref.onset, ref.confirmation)
        found[det.method] = got
    pre = (r.t > 20) & (r.t < r.t_change) & ok
    post = (r.t > r.t_change + 15) & ok
    assert np.median(tl[post]) > 1.8 * np.median(tl[pre])
    assert found["MA"].confirmed and found["MA"].onset_time > r.t_change


def test_config_changed_after_construction_is_not_seen(tv12f_run):
    """Regression: the pipeline kept the caller's Config and sized its buffers from it, so
    emptying cfg.detectors afterwards made the C batch loop write past them (segfault)."""
    r = tv12f_run
    cfg = tvid.Config()
    pl = tvid.Pipeline(cfg)
    cfg.detectors = []
    cfg.nk = 5
    res = pl.run(r.e, r.u)
    assert len(res.detections) == 2 and pl.config.nk == 28 and len(pl.config.detectors) == 2
    np.testing.assert_array_equal(res.theta, tvid.Pipeline().run(r.e, r.u).theta)
    pl.config.detectors.clear()            # the property hands out a copy, too
    assert len(pl.run(r.e[:100], r.u[:100]).detections) == 2


@pytest.mark.parametrize("precision", PRECISIONS)
def test_detection_times_are_input_rows_when_samples_are_rejected(tv12f_run, precision):
    """Regression: detector indices count accepted samples; with 200 rejected rows before the
    change the reported confirmation came 2 s early. Detections are input rows now."""
    r = tv12f_run
    cfg = tvid.Config(detectors=[tvid.Detector("Kedot", "TICA", 0.02, centre=0.036)])
    clean = tvid.Pipeline(cfg, precision).run(r.e, r.u).detections[0]
    assert clean.confirmed
    at = 2000                              # 20 s: after the start, before the change
    e = np.concatenate([r.e[:at], np.full(200, np.nan), r.e[at:]])
    u = np.concatenate([r.u[:at], np.zeros(200), r.u[at:]])
    pl = tvid.Pipeline(cfg, precision)
    res = pl.run(e, u)
    dirty = res.detections[0]
    assert pl.rejected == 200 and res.t[-1] == pytest.approx((e.size - 1) * 0.01)
    assert (dirty.onset, dirty.confirmation) == (clean.onset + 200, clean.confirmation + 200)
    assert dirty.confirmation_time == pytest.approx(clean.confirmation_time + 2.0)
    # The same through step() and through two run() calls.
    pl2 = tvid.Pipeline(cfg, precision)
    pl2.run(e[:at + 100], u[:at + 100])
    assert pl2.run(e[at + 100:], u[at + 100:]).detections[0].confirmation == dirty.confirmation


# ---- the forcing function ft: an optional third input, carried, not used by the ARX path ----

@pytest.mark.parametrize("precision", ["double", "float"])
def test_ft_round_trip_estimate_unchanged(tv12f_run, precision):
    r = tv12f_run
    n = 3000
    without = tvid.Pipeline(precision=precision).run(r.e[:n], r.u[:n])
    pl = tvid.Pipeline(precision=precision)
    with_ft = pl.run(r.e[:n], r.u[:n], ft=r.ft[:n])
    # ft is carried, not used: every output bit-identical.
    for name in ("theta", "ct", "Ke", "Kedot", "zeta", "omega", "valid", "valid_nm", "status"):
        np.testing.assert_array_equal(getattr(with_ft, name), getattr(without, name), err_msg=name)
    assert [d.confirmation for d in with_ft.detections] == [d.confirmation for d in without.detections]
    # The C delay line holds the last TVID_PIPELINE_FT_LEN ft values, aligned with e's.
    held = pl.ft_history()
    length = int(pl._lib.TVID_PIPELINE_FT_LEN)
    dtype = np.float32 if precision == "float" else np.float64
    assert held.size == length
    np.testing.assert_array_equal(held, r.ft[n - length:n].astype(dtype).astype(np.float64))
    # step() with ft continues the line; step() without empties it.
    s = pl.step(r.e[n], r.u[n], ft=r.ft[n])
    assert s.status == 0 and pl.ft_history()[-1] == np.float64(dtype(r.ft[n]))
    pl.step(r.e[n + 1], r.u[n + 1])
    assert pl.ft_history().size == 0
    pl.step(r.e[n + 2], r.u[n + 2], 0.25)
    assert list(pl.ft_history()) == [0.25]
    pl.flush()
    assert pl.ft_history().size == 0


def test_ft_step_matches_run(tv12f_run):
    r = tv12f_run
    batch = tvid.Pipeline().run(r.e[:400], r.u[:400], r.ft[:400])
    pl = tvid.Pipeline()
    steps = [pl.step(e, u, ft) for e, u, ft in zip(r.e[:400], r.u[:400], r.ft[:400])]
    np.testing.assert_array_equal(np.array([s.theta for s in steps]), batch.theta)
    np.testing.assert_array_equal(pl.ft_history(), r.ft[400 - pl.ft_history().size:400])


@pytest.mark.parametrize("precision", ["double", "float"])
def test_bad_ft_rejected_and_counted(tv12f_run, precision):
    r = tv12f_run
    n = 2000
    clean = tvid.Pipeline(precision=precision).run(r.e[:n], r.u[:n], r.ft[:n])
    bad_vals = [np.nan, np.inf, -np.inf, 2e4, -1e30]
    bad_at = set(range(100, n, 97))
    e, u, ft, is_bad = [], [], [], []
    for k in range(n):
        if k in bad_at:
            e.append(r.e[k]), u.append(r.u[k]), ft.append(bad_vals[k % len(bad_vals)]), is_bad.append(True)
        e.append(r.e[k]), u.append(r.u[k]), ft.append(r.ft[k]), is_bad.append(False)
    pl = tvid.Pipeline(precision=precision)
    dirty = pl.run(np.array(e), np.array(u), np.array(ft))
    is_bad = np.array(is_bad)
    assert pl.rejected == len(bad_at) and pl.k == n and pl.check() == 0
    codes = dirty.status[is_bad]
    assert set(codes[np.isfinite(np.array(ft)[is_bad])]) == {-3}       # TVID_ERR_RANGE
    assert set(codes[~np.isfinite(np.array(ft)[is_bad])]) == {-2}      # TVID_ERR_NONFINITE
    assert np.all(dirty.status[~is_bad] == 0)
    np.testing.assert_array_equal(dirty.theta[~is_bad], clean.theta)
    with pytest.raises(ValueError, match="ft must be"):
        tvid.Pipeline().run(r.e[:10], r.u[:10], r.ft[:9])


def test_detection_rows_through_step_match_run(tv12f_run):
    """step() keeps the same row bookkeeping as run(): rejected rows shift the detection."""
    r = tv12f_run
    cfg = tvid.Config(detectors=[tvid.Detector("Kedot", "TICA", 0.02, centre=0.036)])
    e = np.concatenate([r.e[:2000], np.full(50, np.nan), r.e[2000:]])
    u = np.concatenate([r.u[:2000], np.zeros(50), r.u[2000:]])
    ref = tvid.Pipeline(cfg).run(e, u).detections[0]
    pl = tvid.Pipeline(cfg)
    pl.run(e[:1990], u[:1990])
    for k in range(1990, 2100):
        pl.step(e[k], u[k])
    got = pl.run(e[2100:], u[2100:]).detections[0]
    assert ref.confirmed and (got.onset, got.confirmation) == (ref.onset, ref.confirmation)


def test_iv_estimator_needs_ft_and_names_what_theta_is(tv12f_run):
    r = tv12f_run
    with pytest.raises(ValueError, match="needs the forcing function"):
        tvid.Pipeline(tvid.Config(estimator="iv")).run(r.e, r.u)
    with pytest.raises(ValueError, match="unknown estimator"):
        tvid.Pipeline(tvid.Config(estimator="rpem"))
    arx = tvid.Pipeline(tvid.Config()).run(r.e, r.u, r.ft)
    iv = tvid.Pipeline(tvid.Config(estimator="iv")).run(r.e, r.u, r.ft)
    assert not arx.iv_event.any()
    upd = iv.iv_event == 1                       # TVID_IV_UPDATED: theta is the IV's
    assert upd.mean() > 0.9
    assert np.array_equal(iv.theta[~upd], arx.theta[~upd])   # elsewhere the ARX fallback
    assert not np.array_equal(iv.theta[upd], arx.theta[upd])


def test_ud_float_matches_conventional_double(tv12f_run):
    """The UD (Bierman) form in float against the paper's conventional update in double on a
    simulated TV12F run: theta within 1e-4 relative at every estimating sample (relative to
    |theta|, as above), every invariant holding, the same covariance to float accuracy."""
    r = tv12f_run
    ref = tvid.Pipeline(tvid.Config(), precision="double")
    ud = tvid.Pipeline(tvid.Config(rls_form="ud"), precision="float")
    conv_f = tvid.Pipeline(tvid.Config(rls_form="conventional"), precision="float")
    a, b, c = ref.run(r.e, r.u), ud.run(r.e, r.u), conv_f.run(r.e, r.u)
    est = np.arange(r.e.size) >= tvid.Config().samples(tvid.Config().t_start)
    rel = np.linalg.norm(b.theta - a.theta, axis=1)[est] / np.linalg.norm(a.theta, axis=1)[est]
    rel_conv = np.linalg.norm(c.theta - a.theta, axis=1)[est] / np.linalg.norm(a.theta, axis=1)[est]
    print(f"max relative theta difference, UD float vs conventional double: {rel.max():.3g} "
          f"(conventional float: {rel_conv.max():.3g})")
    assert rel.max() <= 1e-4
    assert ud.check() == 0 and ud.ud_floors == 0 and ud.ud_resets == 0
    P_ud, P_ref = ud.P, ref.P
    assert np.array_equal(P_ud, P_ud.T) and np.all(np.linalg.eigvalsh(P_ud) > 0)
    assert np.max(np.abs(P_ud - P_ref)) <= 1e-3 * np.trace(P_ref)


# The float default's covariance form (tvid_rls.h, TVID_RLS_FORM_DEFAULT): the UD form, which
# keeps P positive definite where the conventional form in float does not (ASSURANCE.md F1,
# F4); double keeps the paper's conventional form. The scenarios are test_pipeline.c's
# test_default_form_holds: a start-up with white e and u of rms 10, 20, 33 from sample 0, and
# 20 s of ARX data followed by ten minutes of a stuck input, checked at every sample.
THETA_TRUE = (-1.91211305, 0.92427096, 0.04427659, -0.04318238)


def _white_startup(rms, seed, n=3000):
    s = rms * np.sqrt(3.0)                     # uniform with standard deviation rms
    rng = np.random.default_rng(seed)
    return rng.uniform(-s, s, n), rng.uniform(-s, s, n)


def _arx_then_stuck(e_stuck, u_stuck, seed, n_arx=2000, n_stuck=60000, nk=28):
    """ARX(2,2,nk) data from THETA_TRUE driven by white e (values rounded to float32 before they
    enter the recursion, so float sees exact ARX data), then constant (e_stuck, u_stuck)."""
    rng = np.random.default_rng(seed)
    e = np.float32(rng.uniform(-np.sqrt(3.0), np.sqrt(3.0), n_arx)).astype(np.float64)
    u = np.zeros(n_arx)
    a1, a2, b0, b1 = THETA_TRUE
    for k in range(n_arx):
        ek = e[k - nk] if k >= nk else 0.0
        ek1 = e[k - nk - 1] if k >= nk + 1 else 0.0
        u[k] = float(np.float32(-a1 * (u[k - 1] if k >= 1 else 0.0) - a2 * (u[k - 2] if k >= 2 else 0.0)
                                + b0 * ek + b1 * ek1))
    return (np.concatenate([e, np.full(n_stuck, e_stuck)]), np.concatenate([u, np.full(n_stuck, u_stuck)]))


PD_SCENARIOS = ([pytest.param("startup", (rms, seed), id=f"startup-rms{rms}-seed{seed}")
                 for rms in (10, 20, 33) for seed in (1, 2, 3)]
                + [pytest.param("stuck", (e, u, seed), id=f"stuck-{e}-{u}")
                   for seed, (e, u) in enumerate(((0.5, 0.3), (2.0, -1.5), (30.0, 20.0)), start=1)])


def test_default_rls_form_by_precision(tv12f_run):
    """Config() leaves the form to libtvid: UD in float, the paper's conventional form in double;
    an explicit rls_form overrides it in either, and double's default is bit-identical to an
    explicit "conventional" (the paper's path unchanged)."""
    assert tvid.Config().rls_form is None
    assert tvid.lib.pipeline.default_rls_form("float") == "ud"
    assert tvid.lib.pipeline.default_rls_form("double") == "conventional"
    assert tvid.Pipeline(tvid.Config(), precision="float").rls_form == "ud"
    assert tvid.Pipeline(tvid.Config(), precision="double").rls_form == "conventional"
    for precision in PRECISIONS:
        for form in ("conventional", "ud"):
            assert tvid.Pipeline(tvid.Config(rls_form=form), precision=precision).rls_form == form
    r = tv12f_run
    for precision in PRECISIONS:
        form = tvid.lib.pipeline.default_rls_form(precision)
        dflt = tvid.Pipeline(tvid.Config(), precision=precision)
        explicit = tvid.Pipeline(tvid.Config(rls_form=form), precision=precision)
        a, b = dflt.run(r.e, r.u), explicit.run(r.e, r.u)
        assert np.array_equal(a.theta, b.theta) and np.array_equal(dflt.P, explicit.P), (precision, form)


@pytest.mark.parametrize("kind, args", PD_SCENARIOS)
def test_float_default_keeps_P_positive_definite(kind, args):
    """The default float pipeline passes tvid_pipeline_check() -- P positive definite, every
    invariant -- at every sample of each scenario (with the old conventional default it failed
    from sample 29 of the start-ups of rms 20 and 33 and during the stuck inputs)."""
    if kind == "startup":
        e, u = _white_startup(*args)
        cfg = tvid.Config(t_start=0)
    else:
        e, u = _arx_then_stuck(*args)
        cfg = tvid.Config()
    pl = tvid.Pipeline(cfg, precision="float")
    bad = []
    for k in range(e.size):
        assert pl.step(e[k], u[k]).status == 0
        if pl.check() != 0:
            bad.append(k)
    assert not bad, f"{len(bad)} of {e.size} samples failed the check, first {bad[:5]}"
    assert pl.ud_floors == 0 and pl.ud_resets == 0
    assert np.all(np.diag(pl.P) > 0)


def test_rls_form_is_validated():
    with pytest.raises(ValueError, match="rls_form"):
        tvid.Pipeline(tvid.Config(rls_form="square-root"))
    for precision in PRECISIONS:
        pl = tvid.Pipeline(tvid.Config(rls_form="ud"), precision=precision)
        assert np.array_equal(pl.P, 1e4 * np.eye(4)) and pl.check() == 0


def test_every_default_is_libtvids():
    """Config() and Detector() are tvid_pipeline_config_default() field for field, through the
    binding (c_config of the defaults writes back exactly what C's default holds), the windup
    cap included: tvid_rls_trace_max_default(p0) for the Config's own p0."""
    from tvid.lib.backend import backend
    from tvid.lib.pipeline import c_config
    for precision in PRECISIONS:
        ffi, lib = backend(precision)
        want = ffi.new("tvid_pipeline_config_t *")
        lib.tvid_pipeline_config_default(want)
        got = c_config(tvid.Config(), precision)
        size = ffi.sizeof("tvid_pipeline_config_t")
        assert bytes(ffi.buffer(got, size)) == bytes(ffi.buffer(want, size)), precision
        for p0 in (1.0, 123.0, 1e4):
            assert c_config(tvid.Config(p0=p0), precision).rls.trace_max == lib.tvid_rls_trace_max_default(p0)
    d, last = tvid.Detector(), tvid.Config().detectors[-1]
    assert (d.param, d.method, d.delta, d.dT, d.n_s) == (last.param, last.method, last.delta, last.dT, last.n_s)


def test_detector_kind_mirrors_the_c_enum():
    """tvid.DetectorKind is tvid_detect_kind_t value for value, and every Detector.method is a label."""
    from tvid.lib.backend import backend
    from tvid.lib.pipeline import _METHODS
    lib = backend("double")[1]
    for k in tvid.DetectorKind:
        assert int(k) == getattr(lib, "TVID_DETECT_" + k.name)
        assert tvid.DetectorKind.from_method(k.label) is k
    assert set(_METHODS) == {k.label for k in tvid.DetectorKind}
    assert [k.label for k in tvid.DetectorKind if k.windowed] == ["MA", "CUSUM", "MA-REL", "MA-SIGMA", "CUSUM-SIGMA"]
    assert [k.label for k in tvid.DetectorKind if k.cusum] == ["CUSUM", "CUSUM-SIGMA"]
    assert tvid.Detector("Ke", "TICA-REL").kind is tvid.DetectorKind.TICA_REL
    with pytest.raises(ValueError, match="unknown detector method"):
        tvid.DetectorKind.from_method("EWMA")


def test_run_flags_by_name():
    """Pipeline.run's rows are tvid_pipeline_run's: its flags are the header's TVID_RUN_* names,
    and a run equals its samples stepped one by one (status, theta, raw, confirmed)."""
    from tvid.lib.backend import backend
    lib = backend("double")[1]
    assert (lib.TVID_RUN_BAND_VALID, lib.TVID_RUN_RAW, lib.TVID_RUN_CONFIRMED) == (1, 2, 4)
    rng = np.random.default_rng(3)
    e = rng.standard_normal(1200) * 0.1
    u = np.convolve(e, [0.0] * 28 + [0.05, -0.04], mode="full")[:e.size] + 1e-3 * rng.standard_normal(e.size)
    e[500] = np.nan
    cfg = tvid.Config(t_start=1.0, detectors=[tvid.Detector("Ke", "MA", 1e-4, 0.1, 50)])
    for precision in PRECISIONS:
        res = tvid.Pipeline(cfg, precision).run(e, u)
        pl = tvid.Pipeline(cfg, precision)
        steps = [pl.step(a, b) for a, b in zip(e, u)]
        assert np.array_equal(res.status, [s.status for s in steps])
        assert np.array_equal(res.theta, [s.theta for s in steps])
        assert np.array_equal(res.detections[0].raw, [s.raw[0] for s in steps])
        assert res.detections[0].raw.any() and res.status[500] < 0
