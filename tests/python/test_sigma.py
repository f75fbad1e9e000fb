# SPDX-License-Identifier: MIT
"""The uncertainty of the estimate (libtvid tvid_sigma.h), against oracles not written here.

- The Jacobian of the retrieval (forward differences of tvid_d2c in C) against
  scipy.optimize.approx_fprime around scipy's own inverse ZOH (scipy.linalg.logm of the
  augmented discrete system: test_d2c's logm_oracle).
- The predicted sigma against Monte Carlo: many noise realisations of one run, the empirical
  standard deviation of the identified Ke, Kedot, zeta, omega at fixed times of a stationary
  window against the median predicted sigma at those times.
  * White equation error (the case the first-order sigma is derived for, docs/ESTIMATORS.md):
    e from a tvid.sim run, u from the true ARX with white noise: calibrated.
  * The simulator's closed loop with its remnant models (coloured equation error): the
    measured under-prediction, pinned in a band so that a change shows.
- The Python API, the CLI and the start-up transient of the demo run.
"""
import csv

import numpy as np
import pytest
import scipy.optimize
import scipy.signal

import tvid
from tvid import sim
from tvid.lib.backend import backend
from tvid.lib.pipeline import TvidError

from test_d2c import logm_oracle, zoh_theta

T = 0.01
THETA_TV = (-1.91211305, 0.92427096, 0.04427659, -0.04318238)   # docs/DESIGN.md §3.4
PARAMS = ("Ke", "Kedot", "zeta", "omega")


def c_jacobian(theta, precision):
    ffi, lib = backend(precision)
    th = ffi.new("tvid_real_t[4]", list(theta))
    at, probe = ffi.new("tvid_d2c_t *"), ffi.new("tvid_d2c_t *")
    assert lib.tvid_d2c(th, T, at) == 0
    jac, pt = ffi.new("tvid_real_t[4][4]"), ffi.new("tvid_real_t[4]")
    rows = lib.tvid_sigma_jacobian(th, T, at, jac, pt, probe)
    return rows, np.array([[jac[i][j] for j in range(4)] for i in range(4)])


def pilots(n, seed=3):
    rng = np.random.default_rng(seed)
    out = [THETA_TV]
    for _ in range(n):
        ke, kd = rng.uniform(0.03, 0.15), rng.uniform(0.02, 0.1)
        z, w = rng.uniform(0.15, 0.8), rng.uniform(6.0, 16.0)
        th = zoh_theta(np.array([kd * w * w]), np.array([ke * w * w]), np.array([2 * z * w]), np.array([w * w]))
        out.append(tuple(float(x) for x in np.asarray(th).ravel()[:4]))
    return out


@pytest.mark.parametrize("precision, tol", [("double", 1e-4), ("float", 3e-2)])
def test_jacobian_against_scipy_logm(precision, tol):
    worst = 0.0
    for theta in pilots(12):
        th = np.array(theta, dtype=np.float32 if precision == "float" else np.float64).astype(np.float64)
        rows, jac = c_jacobian(th, precision)
        assert rows == 0x0F
        ref = scipy.optimize.approx_fprime(th, lambda x: logm_oracle(x)[4:8], 1e-8)
        for i in range(4):
            err = np.max(np.abs(jac[i] - ref[i])) / np.max(np.abs(ref[i]))
            worst = max(worst, err)
    assert worst < tol, worst


def _zoh_check():
    """zoh_theta returns (a1 a2 b0 b1): the test vector comes back from its continuous model."""
    w, z = 11.25, 0.35
    th = np.asarray(zoh_theta(np.array([0.036 * w * w]), np.array([0.09 * w * w]), np.array([2 * z * w]),
                              np.array([w * w]))).ravel()[:4]
    return np.max(np.abs(th - np.array(THETA_TV)))


def test_pilot_generator_is_the_design_vector():
    assert _zoh_check() < 1e-8


def _monte_carlo(make_run, n_runs, precision="double", min_valid=1.0):
    idx = np.arange(2000, 5000, 250)          # t = 20 .. 47.5 s: past the start-up, stationary
    est, sig = [], []
    for s in range(n_runs):
        e, u = make_run(s)
        r = tvid.Pipeline(tvid.Config(sigma=True), precision=precision).run(e, u)
        est.append(np.column_stack([getattr(r, p) for p in PARAMS])[idx])
        sig.append(r.sigma[idx])
    est, sig = np.array(est), np.array(sig)
    ok = np.isfinite(sig)                     # sigma exactly where the retrieval is valid
    assert ok.mean() >= min_valid, ok.mean()
    est = np.where(ok, est, np.nan)
    ratio = np.nanstd(est, axis=0, ddof=1) / np.nanmedian(sig, axis=0)     # per time point and parameter
    return np.median(ratio, axis=0)


@pytest.fixture(scope="module")
def white_case():
    """e from one closed-loop run of the simulator, u = the true ARX output of it plus white
    equation error (sd 0.02, u's RMS 0.075), a new noise realisation per run."""
    e = sim.simulate(sim.Scenario("TI", run_in=0, seed=0), sim.PilotParams(tau=0.27)).e
    th = np.array(THETA_TV)
    x = np.concatenate([np.zeros(28), e[:-28]])
    u0 = scipy.signal.lfilter(th[2:], [1.0, th[0], th[1]], x)

    def make(seed):
        eps = np.random.default_rng(seed).normal(0.0, 0.02, e.size)
        return e, u0 + scipy.signal.lfilter([1.0], [1.0, th[0], th[1]], eps)
    return make


@pytest.mark.parametrize("precision", ["double", "float"])
def test_sigma_is_calibrated_on_white_equation_error(white_case, precision):
    # measured (200 runs): 0.92 1.02 0.98 0.98 (double), 0.92 1.02 0.99 0.98 (float)
    ratio = _monte_carlo(white_case, 200, precision)
    print(precision, np.round(ratio, 3))
    assert np.all((ratio > 0.8) & (ratio < 1.25)), ratio


@pytest.mark.parametrize("at, filt, lo, hi, min_valid", [("nm", "lp1", 2.0, 6.5, 1.0), ("stick", "lp3", 1.3, 4.5, 1.0),
                                                         ("stick", "lp1", 0.5, 1.3, 0.7)])
def test_sigma_under_predicts_with_the_simulators_remnant(at, filt, lo, hi, min_valid):
    """Closed loop, remnant ratio 0.15: the equation error is coloured, so the white-noise sigma
    is too small by a factor the docs report (measured, 100 runs, Ke Kedot zeta omega: nm 4.81
    3.81 2.60 3.57, stick-lp3 3.32 2.60 1.64 2.53; stick-lp1, on the samples whose retrieval is
    valid, 0.80 0.83 0.74 0.90 -- a spread that says nothing of its bias, x10 on zeta)."""
    pp = sim.PilotParams(tau=0.27, remnant_ratio=0.15, remnant_at=at, remnant_filter=filt)

    def make(seed):
        r = sim.simulate(sim.Scenario("TI", run_in=0, seed=seed), pp)
        return r.e, r.u
    ratio = _monte_carlo(make, 100, min_valid=min_valid)   # stick-lp1: a quarter of the retrievals invalid
    print(at, filt, np.round(ratio, 2))
    assert np.all((ratio > lo) & (ratio < hi)), ratio


def test_config_and_result_fields(tv12f_run):
    run = tv12f_run
    off = tvid.Pipeline(tvid.Config()).run(run.e, run.u)
    on = tvid.Pipeline(tvid.Config(sigma=True)).run(run.e, run.u)
    assert off.sigma.shape == on.sigma.shape == (run.e.size, 4)
    assert np.isnan(off.sigma).all() and not off.converging.any()
    # the uncertainty changes nothing else, bit for bit
    for f in ("theta", "Ke", "Kedot", "zeta", "omega", "valid", "valid_nm"):
        assert np.array_equal(getattr(off, f), getattr(on, f), equal_nan=True), f
    ok = np.isfinite(on.sigma)
    assert (on.sigma[ok] > 0).all()
    assert not ok[~on.valid, :2].any() and not ok[~on.valid_nm, 2:].any()
    # converging exactly where a watched sigma is missing or above 0.2 |p|
    rel = on.sigma[:, :2] / np.abs(np.column_stack([on.Ke, on.Kedot]))
    want = ~(np.isfinite(rel) & (rel <= 0.2)).all(axis=1)
    assert np.array_equal(on.converging, want)
    assert tvid.Config().sigma_level == 0.2 and tvid.Config().sigma_watch == ("Ke", "Kedot")
    # per-parameter levels, watching omega too
    strict = tvid.Pipeline(tvid.Config(sigma=True, sigma_level={"omega": 1e-6},
                                       sigma_watch=("Ke", "Kedot", "omega"))).run(run.e, run.u)
    assert strict.converging.all()
    # one sample at a time: the same as the batch run
    pl = tvid.Pipeline(tvid.Config(sigma=True))
    steps = [pl.step(e, u) for e, u in zip(run.e[:600], run.u[:600])]
    assert np.array_equal(np.array([st.sigma for st in steps]), on.sigma[:600], equal_nan=True)
    assert [st.converging for st in steps] == list(on.converging[:600])
    with pytest.raises(ValueError):
        tvid.Pipeline(tvid.Config(sigma=True, sigma_level={"Kee": 0.1}))
    with pytest.raises(TvidError):
        tvid.Pipeline(tvid.Config(sigma=True, sigma_level=0.0))


def test_demo_start_up_transient_is_flagged():
    """The demo's run (TV12F, run-in 10 s, seed 1): Ke swings from -10.8 to +4.2 between 3.0
    and 3.4 s; every such sample is flagged converging, and the flag clears within a second."""
    run = sim.simulate(sim.Scenario("TV12F", run_in=10, seed=1), sim.PilotParams.default("TV12F"))
    r = tvid.Pipeline(tvid.Config(sigma=True)).run(run.e, run.u)
    est = r.valid & (r.t >= 3.0)
    wild = est & ((r.Ke < 0.0) | (r.Ke > 0.3) | (r.Kedot < 0.0))
    assert wild.sum() > 20 and r.converging[wild].all()
    last = r.t[r.converging & (r.t >= 3.0)].max()
    assert 3.3 < last < 4.0, last          # measured 3.69 s
    assert not r.converging[r.t > 4.0].any()


def test_identify_writes_sigma_columns(tmp_path, tv12f_run):
    from tvid.cli import main
    run = tv12f_run
    src = tmp_path / "run.csv"
    with open(src, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "e", "u"])
        for k in range(run.e.size):
            w.writerow([f"{k * T:.2f}", repr(float(run.e[k])), repr(float(run.u[k]))])
    out = tmp_path / "est.csv"
    assert main(["identify", "--in", str(src), "--out", str(out), "--sigma"]) == 0
    with open(out) as f:
        rows = list(csv.DictReader(f))
    for c in ("sigma_Ke", "sigma_Kedot", "sigma_zeta", "sigma_omega", "converging"):
        assert c in rows[0]
    ref = tvid.Pipeline(tvid.Config(sigma=True)).run(run.e, run.u)
    got = np.array([float(r["sigma_Kedot"]) for r in rows])
    assert np.array_equal(np.isnan(got), np.isnan(ref.sigma[:, 1]))
    assert np.allclose(got[~np.isnan(got)], ref.sigma[~np.isnan(got), 1], rtol=1e-15, atol=0)
    assert [r["converging"] == "1" for r in rows] == list(ref.converging)
    # without --sigma the columns are not there (the default output is today's)
    out2 = tmp_path / "est2.csv"
    assert main(["identify", "--in", str(src), "--out", str(out2)]) == 0
    with open(out2) as f:
        assert "sigma_Ke" not in next(csv.reader(f))


def test_sigma_with_the_iv_estimator(tv12f_run):
    """TVID_ESTIMATOR_IV: the sigma is the RLS-ARX one mapped at the theta the retrieval saw
    (tvid_sigma.h): the IV estimates are unchanged by it, and the sigma differs from the ARX
    run's only through the Jacobian's point."""
    run = tv12f_run
    iv = tvid.Config(estimator="iv")
    off = tvid.Pipeline(iv).run(run.e, run.u, ft=run.ft)
    on = tvid.Pipeline(tvid.Config(estimator="iv", sigma=True)).run(run.e, run.u, ft=run.ft)
    arx = tvid.Pipeline(tvid.Config(sigma=True)).run(run.e, run.u)
    assert np.array_equal(off.theta, on.theta) and np.array_equal(off.Ke, on.Ke)
    used_iv = on.iv_event == 1
    assert used_iv.sum() > 5000
    same_theta = np.all(on.theta == arx.theta, axis=1)
    both = np.isfinite(on.sigma[:, 0]) & np.isfinite(arx.sigma[:, 0])
    assert np.array_equal(on.sigma[both & same_theta], arx.sigma[both & same_theta])
    assert not np.array_equal(on.sigma[both & used_iv], arx.sigma[both & used_iv])
    assert np.isfinite(on.sigma[used_iv & on.valid, 0]).mean() > 0.95


@pytest.mark.parametrize("precision", ["double", "float"])
def test_gated_detectors_see_only_tight_estimates(tv12f_run, precision):
    """Config(sigma=True) with Detector.gate: each detector in the pipeline equals the libtvid
    detector alone (TraceDetector) fed the pipeline's own parameter trace with the samples
    tvid.gate_mask keeps, and a gate of 0 is the pipeline without the uncertainty."""
    run = tv12f_run
    dets = [tvid.Detector("Ke", "MA", delta=0.01, dT=1.0, n_s=500, gate=0.045),
            tvid.Detector("Kedot", "MA", delta=0.008, dT=0.5, n_s=500, gate=0.05),
            tvid.Detector("TL", "MA", delta=0.1, dT=0.5, n_s=500, gate=0.06),
            tvid.Detector("Kedot", "MA", delta=0.008, dT=0.5, n_s=500)]
    cfg = tvid.Config(sigma=True, detect_from=5.0, detectors=dets)
    res = tvid.Pipeline(cfg, precision).run(run.e, run.u)
    plain = tvid.Pipeline(tvid.Config(detect_from=5.0, detectors=dets[3:]), precision).run(run.e, run.u)
    values = {"Ke": res.Ke, "Kedot": res.Kedot, "zeta": res.zeta, "omega": res.omega}
    sigmas = dict(zip(PARAMS, res.sigma.T))
    tl = np.where(res.valid & (res.Ke > 0), res.Kedot / np.where(res.Ke > 0, res.Ke, 1.0), np.nan)
    watch = res.valid & (np.arange(run.e.size) >= cfg.samples(5.0))
    shut = []
    for d, got in zip(dets, res.detections):
        keep = tvid.gate_mask(d.gate, d.param, values, sigmas, precision)
        shut.append(int((watch & ~keep).sum()))
        p = tl if d.param == "TL" else values[d.param]
        want = tvid.TraceDetector(d, cfg.T, precision).run(p, watch & keep)
        assert (got.confirmed, got.onset, got.confirmation) == (want.confirmed, want.onset, want.confirmation), d
        assert np.array_equal(got.centre, want.centre, equal_nan=True), d
        assert np.array_equal(got.raw, want.raw), d
    # the gates shut a share of the watched samples, not all of them; gate 0 shuts none
    assert all(0 < s < 0.5 * watch.sum() for s in shut[:3]) and shut[3] == 0, shut
    last = res.detections[3]
    assert (last.onset, last.confirmation) == (plain.detections[0].onset, plain.detections[0].confirmation)
    assert np.array_equal(last.centre, plain.detections[0].centre, equal_nan=True)
    with pytest.raises(ValueError, match="needs Config"):
        tvid.Pipeline(tvid.Config(detectors=dets[:1]))
    with pytest.raises(TvidError):
        tvid.Pipeline(tvid.Config(sigma=True, detectors=[tvid.Detector(gate=-0.1)]))
