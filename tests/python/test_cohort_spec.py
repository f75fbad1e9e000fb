# SPDX-License-Identifier: MIT
"""Cohort specs (tvid.sim.cohort): the stationary cohort unchanged and Cohort()'s default, the
human-like and high-drift cohorts' draws and their separate stream, spec round trip, the spread
statistic and its reconciliation with the issue's figures, the high-drift cohort's identified
spread of time-invariant runs against its calibration figure, and tvid experiment's default
cohort (the human-like cohort's own calibration: test_task_spread.py)."""
import json
from dataclasses import replace

import numpy as np
import pytest

from tvid.sim import cohort as co
from tvid.sim.plant import PilotParams


def test_stationary_is_the_default_and_has_todays_pilots():
    a, b = co.Cohort(3), co.Cohort(3, spec="stationary")
    assert a.spec == co.COHORT_SPECS["stationary"] == co.CohortSpec()
    assert a.participants == b.participants
    for r in a.runs()[:4] + a.references()[:2]:
        p = r.pilot()
        off = PilotParams()
        assert (p.remnant_at, p.remnant_filter, p.drift_sd, p.lapse_rate, p.remnant_scale_after) \
            == (off.remnant_at, off.remnant_filter, off.drift_sd, off.lapse_rate,
                off.remnant_scale_after)


@pytest.mark.parametrize("name", ["human-like", "high-drift"])
def test_drifting_specs_share_the_base_draws_and_draw_their_effects(name):
    st, hu = co.Cohort(4), co.Cohort(4, spec=name)
    sp = hu.spec
    for ps, ph in zip(st, hu):
        base = ("ke_before", "kedot_before", "ke_after", "kedot_after", "tau", "zeta_nm",
                "omega_nm", "adapt_lag_sudden", "adapt_rate", "button_delay_gradual")
        assert all(getattr(ps, k) == getattr(ph, k) for k in base)
        assert sp.remnant_ratio[0] <= ph.remnant_ratio <= sp.remnant_ratio[1]
        assert sp.drift_sd[0] <= ph.drift_sd <= sp.drift_sd[1]
        assert sp.lapse_rate[0] <= ph.lapse_rate <= sp.lapse_rate[1]
        assert 1.0 <= ph.remnant_scale_after <= 1.5 and ph.lapse_mode in ("hold", "gain")
    assert len({p.drift_sd for p in hu}) == len(hu)                # differs per participant
    assert len({p.lapse_mode for p in co.Cohort(4, n_participants=8, spec=name)}) == 2
    r = hu.runs()[0]
    assert r.pilot().drift_sd == r.participant.drift_sd and r.pilot() == hu.runs()[0].pilot()
    assert co.Cohort(4, n_participants=3, spec=name).participants == hu.participants[:3]


def test_spec_round_trip_and_validation(tmp_path):
    for spec in co.COHORT_SPECS.values():
        d = json.loads(json.dumps(spec.to_dict()))
        assert co.CohortSpec.from_dict(d) == spec
        assert co.cohort_spec(d) == spec and co.cohort_spec(spec.name) == spec
    mix = replace(co.COHORT_SPECS["human-like"], name="mix", remnant_at=("nm", "stick", "e"),
                  remnant_filter=("lp1", "lp3"))
    c = co.Cohort(2, spec=mix.to_dict())
    assert c.spec == mix and {p.remnant_at for p in c} <= {"nm", "stick", "e"}
    for bad in ({"remnant_at": ["elbow"]}, {"drift_sd": [0.5, 0.1]}, {"nope": 1},
                {"remnant_ratio": [0.1, 1.0]}):
        with pytest.raises(ValueError):
            co.CohortSpec.from_dict(bad)
    with pytest.raises(ValueError):
        co.Cohort(1, spec="martian")


def test_moving_deviation_spread_statistic():
    t = np.arange(5000) * 0.01
    x = 2.0 + 0.1 * np.sin(2 * np.pi * t)                # 1 Hz: the 10 s mean removes nothing else
    for mode in co.SPREAD_MODES:
        s = co.moving_deviation_spread(x, 1000, mode=mode)
        assert s == pytest.approx(0.1 / np.sqrt(2) / 2.0, rel=1e-2)
        v = np.ones(5000, dtype=bool)
        v[100:200] = False
        x2 = x.copy()
        x2[100:200] = np.nan
        assert co.moving_deviation_spread(x2, 1000, v, mode) == pytest.approx(s, rel=2e-2)
    # A 20 s period against the 10 s window: the mean of the window attenuates by
    # sinc = sin(pi/2)/(pi/2); centred it has no phase (deviation |1 - sinc|), trailing it lags
    # by half a window, a quarter period (deviation |1 + i sinc|): the two modes differ 3.3x.
    t = np.arange(40000) * 0.01
    x = 2.0 + 0.1 * np.sin(2 * np.pi * t / 20.0)
    sinc = 2.0 / np.pi
    ref = 0.1 / np.sqrt(2) / 2.0
    centred, trailing = (co.moving_deviation_spread(x, 1000, mode=m) for m in ("centred", "trailing"))
    assert centred == pytest.approx(ref * (1 - sinc), rel=1e-2)
    assert trailing == pytest.approx(ref * np.hypot(1, sinc), rel=1e-2)
    assert co.moving_deviation_spread(x, 1000) == trailing                  # the default
    with pytest.raises(ValueError):
        co.moving_deviation_spread(x, 1000, mode="forward")


def test_trailing_statistic_reproduces_the_issues_simulator_figures():
    """The reconciliation (docs/PARTICIPANTS.md): on the default pilot's TI runs at remnant
    0.05/0.15/0.25 the issue's author measured 5/9/13 %; the trailing 10 s mean gives them within
    15 % (12 seeds each), the centred one 20-30 % lower."""
    import tvid  # noqa: PLC0415
    from tvid.sim.plant import Scenario, simulate  # noqa: PLC0415
    for r, issue in ((0.05, 0.05), (0.15, 0.09), (0.25, 0.13)):
        got = {m: [] for m in co.SPREAD_MODES}
        for seed in range(12):
            res = simulate(Scenario("TI", run_in=10.0, seed=seed),
                           PilotParams.default("TI", remnant_ratio=r))
            out = tvid.Pipeline().run(res.e, res.u)
            m = res.measurement()
            for mode in got:
                got[mode].append(co.moving_deviation_spread(out.Ke[m], 1000, out.valid[m], mode))
        assert np.median(got["trailing"]) == pytest.approx(issue, rel=0.15), r
        assert np.median(got["centred"]) < 0.85 * issue, r


def test_high_drift_identified_spread_reaches_its_calibration():
    """Calibration figure of the high-drift cohort (HUMAN_SPREAD, an earlier issue's measurement
    on 60 trials of a published human data set, vehicles mixed): identified Ke deviation from
    its 10 s moving mean, sd 0.40 of the median, IQR/median 0.37. The high-drift cohort (the
    human-like one until issue 21), calibrated on seed 1 with the trailing
    statistic, reaches 0.40 (64 runs; docs/PARTICIPANTS.md). On 32 runs of seed 1 this test
    holds it to 0.40 +- 15 % (the centred statistic, or the drift halved, fall outside; 32 runs
    cannot resolve the 5 % step from the previous drift range), IQR/median to 0.37 +- 0.15, at
    least 3x the stationary spread, a stable loop in every run and a finite, moderate Kedot
    spread."""
    hu = co.spread_report("high-drift", seed=1, n_reference=4)
    st = co.spread_report("stationary", seed=1, n_reference=4)
    assert hu["runs"] == st["runs"] == 32 and hu["mode"] == "trailing"
    assert hu["Ke"]["median"] == pytest.approx(co.HUMAN_SPREAD["ke_median"], rel=0.15)
    assert abs(hu["Ke"]["iqr_over_median"] - co.HUMAN_SPREAD["ke_iqr_over_median"]) <= 0.15
    assert hu["Ke"]["median"] >= 3.0 * st["Ke"]["median"]
    assert st["Ke"]["median"] < 0.13                            # today's calm participants
    assert hu["e_rms_max"] < 1.5        # below the forcing function's RMS: control still helps
    assert np.isfinite(hu["Kedot"]["median"]) and 0.0 < hu["Kedot"]["median"] < 0.6


def test_experiment_defaults_to_human_like_and_tune_keeps_stationary():
    from tvid.cli import build_parser  # noqa: PLC0415
    from tvid.cli.protocol import command_line  # noqa: PLC0415
    ap = build_parser()
    for cmd in ("experiment", "report"):
        args = ap.parse_args([cmd])
        assert args.cohort == "human-like"
        assert "--cohort" not in command_line(cmd, args)
        args = ap.parse_args([cmd, "--cohort", "stationary"])
        assert command_line(cmd, args).startswith(f"tvid {cmd} --seed 1 --cohort stationary")
    assert ap.parse_args(["tune"]).cohort == "stationary"


def test_cli_experiment_takes_a_cohort_spec(tmp_path, capsys):
    from tvid.cli import main  # noqa: PLC0415
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(replace(co.COHORT_SPECS["human-like"], name="mine").to_dict()))
    out = tmp_path / "exp"
    assert main(["experiment", "--participants", "1", "--jobs", "1", "--no-plots",
                 "--no-progress", "--cohort", str(spec), "--out-dir", str(out)]) == 0
    assert "Cohort spec **mine**" in (out / "summary.md").read_text(encoding="utf-8")
    assert main(["experiment", "--cohort", "martian", "--no-progress",
                 "--out-dir", str(tmp_path / "o")]) == 2
    assert "tvid: error:" in capsys.readouterr().err
