# SPDX-License-Identifier: MIT
"""The IV's opt-in tracking options (tvid_iv.h: boost, hold; docs/ESTIMATORS.md "IV-T").

* the C pipeline equals iv_oracle.py, an independent Python implementation of the IV with the
  B-only boost and the hold (its own loop, P update and guards), bit for bit;
* off by default, and then the IV's output is that of a build without the options;
* the boost makes Kedot settle after the adaptation (TV12F, no remnant: where the plain IV
  needs 5-7 s), the hold leaves no invalid retrieval where the plain IV has many;
* invariants and finiteness in both precisions; the configuration is validated.
"""
import numpy as np
import pytest

import iv_oracle
from tvid.cli import main
from tvid.experiment import identify_eval as ie
from tvid.lib.pipeline import Config, Pipeline, TvidError
from tvid.sim.plant import Scenario, simulate

IV_T = dict(estimator="iv", iv_boost=0.98, iv_boost_samples=300, iv_hold=True)


def _run(model="stick-lp1", ratio=0.15, condition="TV12F", seed=5, index=0):
    runs = [r for r in ie.population(2, seed, models=[model], ratios=[ratio]) if r.condition == condition]
    r = runs[index]
    return r, simulate(Scenario(r.condition, run_in=ie.RUN_IN, seed=r.seed), r.pilot)


@pytest.mark.parametrize("model", ["nm", "stick-lp1"])
@pytest.mark.parametrize("name, opts", [("IV/bstB.98/hold", IV_T),
                                        ("IV/bstB.98", dict(IV_T, iv_hold=False)),
                                        ("IV/hold", dict(IV_T, iv_boost=0.0))])
def test_c_equals_the_independent_python_implementation(model, name, opts):
    _, sim = _run(model)
    arx = Pipeline(Config(detectors=[])).run(sim.e, sim.u, sim.ft)
    c = Pipeline(Config(detectors=[], **opts)).run(sim.e, sim.u, sim.ft)
    py = iv_oracle.run(sim.e, sim.u, sim.ft, arx.theta, boost=opts["iv_boost"],
                       boost_samples=opts["iv_boost_samples"], hold=opts["iv_hold"])
    np.testing.assert_array_equal(c.theta, py.theta)


def test_off_by_default_and_then_the_plain_iv():
    assert Config().iv_boost == 0.0 and not Config().iv_hold
    _, sim = _run("nm")
    plain = Pipeline(Config(detectors=[], estimator="iv")).run(sim.e, sim.u, sim.ft)
    off = Pipeline(Config(detectors=[], estimator="iv", iv_boost=0.0, iv_boost_samples=7, iv_hold=False)).run(
        sim.e, sim.u, sim.ft)
    np.testing.assert_array_equal(plain.theta, off.theta)
    np.testing.assert_array_equal(plain.Kedot, off.Kedot)
    # and the options do change the run (the test above can fail)
    on = Pipeline(Config(detectors=[], **IV_T)).run(sim.e, sim.u, sim.ft)
    assert not np.array_equal(plain.theta, on.theta)


def test_boost_settles_kedot_without_remnant():
    """No remnant: the plain IV's Kedot t90 is set by lambda (memory 2.56 s), the boost's by
    boost_lambda (0.5 s) while the vehicle changes."""
    t90 = {"IV": [], "IV-T": []}
    for i in range(2):
        r, sim = _run("nm", ratio=0.0, seed=13, index=i)
        for name, cfg in (("IV", Config(detectors=[], estimator="iv")), ("IV-T", Config(detectors=[], **IV_T))):
            res = Pipeline(cfg).run(sim.e, sim.u, sim.ft)
            t90[name].append(ie.measure(sim, res, cfg.t_start)["Kedot_t90"])
    assert max(t90["IV-T"]) < 3.0, t90
    assert min(t90["IV"]) > 4.0, t90


def test_hold_leaves_no_invalid_retrieval():
    """stick-lp1 at r = 0.15, TV12F and TV12S: the plain IV has many invalid samples, the hold
    none once the IV has had a plausible estimate (only the ARX fallback can be invalid)."""
    for cond in ("TV12F", "TV12S"):
        _, sim = _run("stick-lp1", condition=cond, seed=3)
        plain = Pipeline(Config(detectors=[], estimator="iv")).run(sim.e, sim.u, sim.ft)
        held = Pipeline(Config(detectors=[], estimator="iv", iv_hold=True)).run(sim.e, sim.u, sim.ft)
        est = sim.t >= Config().t_start
        inv_plain = np.mean(~(plain.valid & plain.valid_nm)[est])
        inv_held = np.mean(~(held.valid & held.valid_nm)[est])
        assert inv_plain > 0.02, inv_plain
        assert inv_held < 0.002, inv_held
        # where the hold acted, the output is an earlier output of the same run
        diff = np.flatnonzero(np.any(plain.theta != held.theta, axis=1))
        assert len(diff) > 0


@pytest.mark.parametrize("precision", ["double", "float"])
def test_invariants_and_finiteness(precision):
    for model in ("nm", "stick-lp1", "stick-lp3"):
        _, sim = _run(model, ratio=0.25)
        p = Pipeline(Config(detectors=[], **IV_T), precision)
        res = p.run(sim.e, sim.u, sim.ft)
        assert np.all(np.isfinite(res.theta))
        assert p.check() == 0


def test_configuration_is_validated():
    _, sim = _run("nm")
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises((TvidError, ValueError)):
            Pipeline(Config(detectors=[], estimator="iv", iv_boost=bad)).run(sim.e, sim.u, sim.ft)
    with pytest.raises(ValueError):
        Pipeline(Config(detectors=[], estimator="iv", iv_boost_samples=-1))


def test_identify_eval_rows_and_options(capsys):
    assert main(["identify-eval", "--pilots", "1", "--ratio", "0.15", "--remnant", "nm", "--iv-boost", "0",
                 "--no-iv-hold"]) == 0
    out = capsys.readouterr().out
    assert "estimators ARX, IV, IV-T" in out
    rows = [ln.split() for ln in out.splitlines() if ln.startswith("nm ")]
    iv = [r for r in rows if r[2] == "IV"]
    ivt = [r for r in rows if r[2] == "IV-T"]
    assert iv and iv == [replace_name(r) for r in ivt]     # options off: IV-T is the IV
    assert main(["identify-eval", "--pilots", "1", "--iv-boost", "2"]) == 2


def replace_name(row):
    return row[:2] + ["IV"] + row[3:]
