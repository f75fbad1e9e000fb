# SPDX-License-Identifier: MIT
"""The published data set's task (tvid.sim.dataset_task) and the human-like cohort's calibration
on it (tvid.experiment.task_spread, docs/PARTICIPANTS.md "Calibrated on the data set's task"):
the disturbance's lines and ramp, the disturbance entering at the stick, the task's loop being
the plant's, the crossover-model pilot, the identification configured as `tvid identify`, and
the calibrated spreads beside the human figures of issue 21."""
import math

import numpy as np
import pytest

import tvid
from tvid.cli.identify import config_for
from tvid.experiment import task_spread as ts
from tvid.sim import dataset_task as dt
from tvid.sim.cohort import Cohort
from tvid.sim.plant import PilotParams, Scenario, simulate, simulate_task
from tvid.sim.task import KC_AFTER, KC_BEFORE, WC_AFTER, WC_BEFORE

CALIBRATED = "human-like"


def test_disturbance_lines_amplitudes_and_ramp():
    n = int(dt.TRIAL * dt.FS)
    d = dt.disturbance(n, dt.FS, np.random.default_rng(3))
    k5, kp = int(dt.RAMP * dt.FS), int(dt.PERIOD * dt.FS)
    assert d[0] == 0.0 and abs(d[k5 // 2]) <= 0.25 * sum(1.0 / p for p in dt.PRIMES) + 1e-12
    np.testing.assert_allclose(d[k5 + kp:], d[k5:n - kp], atol=1e-12)      # 20 s periodic
    spec = np.abs(np.fft.rfft(d[k5:k5 + kp])) * 2.0 / kp                  # one period: 0.05 Hz bins
    lines = np.asarray(dt.PRIMES)
    np.testing.assert_allclose(spec[lines], 1.0 / lines, rtol=1e-9)
    others = np.delete(spec, lines)
    assert np.max(others) < 1e-9


def test_disturbance_enters_at_the_stick():
    """The vehicle's output q = -e is the vehicle's response to the pilot's stick plus d."""
    p = PilotParams.constant(ke=4.0, kedot=2.0, tau=0.28, remnant_ratio=0.3)
    tr = dt.simulate_trial(p, seed=11)
    q = dt.vehicle_response(tr.result.u + tr.d, dt.FS)
    np.testing.assert_allclose(-tr.result.e, q, atol=1e-12 * np.max(np.abs(q)))
    assert tr.result.remnant_ratio == pytest.approx(0.3, rel=1e-9)


def test_simulate_task_is_the_plants_loop():
    """Given the forcing function and the paper's initial CE, simulate_task is simulate, bit for
    bit: one loop, not a copy."""
    sc = Scenario("TI", run_in=5.0, seed=4)
    p = PilotParams.default("TI", drift_sd=0.3, lapse_rate=2.0, remnant_ratio=0.2)
    a = simulate(sc, p)
    b = simulate_task(sc, p, a.ft, KC_BEFORE, WC_BEFORE)
    for f in ("e", "u", "y", "n", "ke", "kedot", "theta_true"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    with pytest.raises(ValueError):
        simulate_task(Scenario("TV12F"), p, a.ft, 1.0, 1.0)


def _loop(w, ke, tl, kc, pole, z, o, tau):
    s = 1j * w
    return ke * (1 + tl * s) * o * o / (s * s + 2 * z * o * s + o * o) * kc / (s * (s + pole)) \
        * np.exp(-s * tau)


def test_task_pilot_keeps_crossover_and_phase_margin():
    for p in Cohort(2).participants:
        ke, kedot = dt.task_gains(p)
        tl0 = p.kedot_after / p.ke_after
        wc = dt.crossover(p.ke_after, tl0, KC_AFTER, WC_AFTER, p.zeta_nm, p.omega_nm)
        before = _loop(wc, p.ke_after, tl0, KC_AFTER, WC_AFTER, p.zeta_nm, p.omega_nm, p.tau)
        after = _loop(wc, ke, kedot / ke, dt.VEHICLE_KC, dt.VEHICLE_WC, p.zeta_nm, p.omega_nm, p.tau)
        assert abs(before) == pytest.approx(1.0, abs=1e-9)
        assert abs(after) == pytest.approx(1.0, abs=1e-9)
        assert np.angle(after) == pytest.approx(np.angle(before), abs=1e-9)
        assert 0.2 < kedot / ke < tl0                      # less lead: the pole at 1 lags less
        pp = dt.task_pilot(p)
        assert (pp.ke_before, pp.kedot_before, pp.tau) == (ke, kedot, p.tau) and not pp.adapts


CFG = config_for(ts.IDENTIFY_ARGS)


def test_identification_is_tvid_identifys():
    assert (CFG.T, CFG.nk, CFG.lam) == (1.0 / 60.0, 15, tvid.Config().lam)
    assert [(d.method, d.param, d.n_s) for d in CFG.detectors] == [("MA", "Ke", 900), ("MA", "Kedot", 900)]
    assert config_for(["--nk", "20"]).nk == 20 and config_for([]) == tvid.Config(
        detectors=config_for([]).detectors)


def test_trials_are_deterministic_and_their_own():
    c = Cohort(1, n_participants=2, spec=CALIBRATED)
    a, b = dt.cohort_trials(c, 2), dt.cohort_trials(c, 2)
    assert all(np.array_equal(x.result.e, y.result.e) for x, y in zip(a, b))
    assert len({x.seed for x in a}) == 4 and [x.pid for x in a] == [1, 1, 2, 2]
    assert not np.array_equal(a[0].d, a[1].d)                      # phases new every trial


def test_calibrated_cohort_matches_the_human_spreads():
    """Pooled over the calibration cohorts (360 trials): medians and the Ke quartiles and
    Kedot's lower quartile within 10 % of the human figures; Kedot's upper quartile, which no
    spec tried reaches (docs/PARTICIPANTS.md), between the human median and upper quartile.
    Without drift and lapses the spread is below the full one and 55-80 % of the human
    bootstrap's; every trial's error stays below the disturbance's RMS (stable loops)."""
    full = ts.task_spread(CALIBRATED, CFG)
    still = ts.task_spread(CALIBRATED, CFG, stationary=True)
    h = ts.HUMAN_TASK_SPREAD
    assert full["trials"] == 360
    for k, q in (("Ke", "median"), ("Ke", "q1"), ("Ke", "q3"), ("Kedot", "median"),
                 ("Kedot", "q1")):
        assert full[k][q] == pytest.approx(h[k][q], rel=0.10), (k, q, full[k][q])
    assert h["Kedot"]["median"] < full["Kedot"]["q3"] < h["Kedot"]["q3"]
    for k in ("Ke", "Kedot"):
        assert still[k]["median"] < full[k]["median"]
        assert 0.55 < still[k]["median"] / ts.HUMAN_BOOTSTRAP[k] < 0.80
    assert full["e_over_d_rms_max"] < 1.0 and math.isfinite(still["e_over_d_rms_max"])


def test_high_drift_is_too_drifty_for_this_task():
    """The spec calibrated on the earlier figure (the human-like cohort until issue 21, now the
    high-drift stress case) overshoots the human Ke spread on this task by more than half."""
    rep = ts.task_spread("high-drift", CFG, seeds=(1, 2))
    assert rep["Ke"]["median"] > 1.5 * ts.HUMAN_TASK_SPREAD["Ke"]["median"]
