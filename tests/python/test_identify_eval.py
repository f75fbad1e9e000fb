# SPDX-License-Identifier: MIT
"""tvid identify-eval: its settling rule on hand-made traces, its figures on runs whose answer
is known (no remnant: the ARX estimate is exact), and the command."""
import json

import numpy as np
import pytest

from tvid.cli import main
from tvid.experiment import identify_eval as ie

T = 0.01


def step_trace(t_step, lo=0.0, hi=1.0, n=2000):
    t = np.arange(n) * T
    return t, np.where(t >= t_step, hi, lo), np.ones(n, bool)


@pytest.mark.parametrize("lo, hi", [(0.0, 1.0), (1.0, 0.0)])
def test_settling_is_the_time_the_estimate_stays_past_the_level(lo, hi):
    t, x, ok = step_trace(7.0, lo, hi)
    assert ie.settling(t, x, ok, 5.0, lo, hi, 0.63) == pytest.approx(2.0)
    assert ie.settling(t, x, ok, 5.0, lo, hi, 0.90) == pytest.approx(2.0)


def test_settling_ignores_excursions_shorter_than_the_hold_and_invalid_samples():
    t, x, ok = step_trace(9.0)
    x[(t >= 6.0) & (t < 6.5)] = 1.0           # 0.5 s past the level, then back
    assert ie.settling(t, x, ok, 5.0, 0.0, 1.0, 0.63) == pytest.approx(4.0)
    ok[(t >= 9.5) & (t < 9.6)] = False        # a gap in validity restarts the hold
    assert ie.settling(t, x, ok, 5.0, 0.0, 1.0, 0.63) == pytest.approx(4.6)
    assert ie.settling(t, np.zeros_like(x), ok, 5.0, 0.0, 1.0, 0.63) == float("inf")


def test_without_remnant_both_estimates_are_exact_and_with_stick_remnant_only_iv_stays_close():
    ev = ie.run_evaluation(n_pilots=1, models=["nm", "stick-lp1"], ratios=[0.0, 0.15])
    assert len(ev.runs) == 8 and ev.names == ("ARX", "IV", "IV-T")
    for name in ev.names:
        for model in ("nm", "stick-lp1"):
            for p in ie.PARAMS:
                for w in ("before", "after"):
                    assert abs(ev.cell(name, f"{p}_bias_{w}", model, 0.0)) < 1e-3, (name, model, p, w)
            assert ev.cell(name, "invalid", model, 0.0) == 0.0
    # the closed-loop bias the estimator issue reports: zeta_nm collapses with stick remnant
    assert ev.cell("ARX", "zeta_bias_before", "stick-lp1", 0.15) > 1.0
    assert ev.cell("ARX", "zeta_bias_after", "stick-lp1", 0.15) > 1.0
    assert abs(ev.cell("IV", "zeta_bias_after", "stick-lp1", 0.15)) < 0.2
    for p in ("Ke", "Kedot"):
        assert abs(ev.cell("IV", f"{p}_bias_after", "stick-lp1", 0.15)) < 0.1, p


def test_population_is_reproducible_and_varies_the_pilot():
    a, b = ie.population(2, seed=5), ie.population(2, seed=5)
    assert a == b and len(a) == 2 * len(ie.REMNANT_MODELS) * len(ie.RATIOS) * len(ie.CONDITIONS)
    kes = {r.pilot.ke_before for r in a}
    assert len(kes) == len(a) and all(0.8 * 0.09 <= k <= 1.2 * 0.09 for k in kes)
    assert {r.pilot.tau for r in a} == {ie.EXACT_TAU}
    with pytest.raises(ValueError, match="unknown remnant model"):
        ie.population(1, models=["stick-lp2"])


def test_cli_prints_three_tables_and_writes_json(tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["identify-eval", "--pilots", "1", "--remnant", "stick-lp3", "--ratio", "0.15",
                 "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Median bias" in text and "Spread" in text and "Kedot t90" in text
    doc = json.loads(out.read_text())
    assert doc["runs"] == 2 and [(r["remnant"], r["estimator"]) for r in doc["rows"]] == [("stick-lp3", "ARX"), ("stick-lp3", "IV"), ("stick-lp3", "IV-T")]
    assert {"Ke_bias_before", "Kedot_t90", "invalid"} <= set(doc["rows"][0])


@pytest.mark.parametrize("argv", [["--pilots", "0"], ["--ratio", "1.5"], ["--remnant", "lp2"], ["--iv-boost", "1.5"],
                                  ["--iv-boost-samples", "-1"]])
def test_cli_rejects_bad_options(argv, capsys):
    assert main(["identify-eval"] + argv) == 2
    assert "error" in capsys.readouterr().err
