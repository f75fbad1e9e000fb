# SPDX-License-Identifier: MIT
"""The synthetic cohort (tvid.sim.cohort): deterministic, disjoint seeds, the protocol and the
spread of its participants, the mixed cohort's models. Moved whole from test_experiment.py."""
import numpy as np
import pytest

from tvid.sim import cohort as co


def test_cohort_is_deterministic_and_seeds_are_disjoint():
    a, b, c = co.Cohort(5), co.Cohort(5), co.Cohort(6)
    assert a.participants == b.participants
    assert [r.seed for r in a.runs()] == [r.seed for r in b.runs()]
    assert [r.pilot() for r in a.runs()[:6]] == [r.pilot() for r in b.runs()[:6]]
    seeds_a = {r.seed for r in a.runs() + a.references()}
    seeds_c = {r.seed for r in c.runs() + c.references()}
    assert len(seeds_a) == 144 + 24 and not seeds_a & seeds_c
    pa = {tuple(sorted(p.as_dict().items() - {("pid", p.pid), ("cohort_seed", p.cohort_seed)}))
          for p in a}
    pc = {tuple(sorted(p.as_dict().items() - {("pid", p.pid), ("cohort_seed", p.cohort_seed)}))
          for p in c}
    assert not pa & pc
    # participant i does not depend on how many follow it
    assert co.Cohort(5, n_participants=3).participants == a.participants[:3]


def test_cohort_protocol_and_spread():
    c = co.Cohort(1)
    runs = c.runs()
    assert len(runs) == 144 and len(c.references()) == 24
    for cond in co.CONDITIONS:
        rs = [r for r in runs if r.condition == cond]
        assert len(rs) == 72
        assert sorted({r.run_in for r in rs}) == [5.0, 10.0, 15.0]
        assert sorted({r.rep for r in rs}) == [0, 1, 2]
    assert {r.condition for r in c.references()} == {"TI"}
    for p in c:
        for k, (_, _, lo, hi) in co.SPREAD.items():
            if k in ("tl_before", "tl_after"):
                continue
            assert lo <= getattr(p, k) <= hi, k
        assert 0.35 * p.ke_before <= p.kedot_before <= 0.51 * p.ke_before
        for k, (lo, hi) in co.UNIFORM.items():
            assert lo <= getattr(p, k) <= hi, k
        assert p.ke_after < p.ke_before and p.kedot_after > p.kedot_before
    # button press later for the gradual change, per participant and on average per run
    for p in c:
        assert p.pilot("TV12S").button_lag > p.pilot("TV12F").button_lag
    lag = {cond: np.mean([r.pilot().button_lag for r in runs if r.condition == cond])
           for cond in co.CONDITIONS}
    assert lag["TV12S"] - lag["TV12F"] > 3.0
    # repetitions differ (jitter), the same spec does not
    r0, r1 = runs[0], runs[1]
    assert r0.pilot() == runs[0].pilot() and r0.pilot().adapt_lag != r1.pilot().adapt_lag
    with pytest.raises(ValueError):
        co.Cohort(1, conditions=("TI",))


def test_mixed_cohort_assigns_models_round_robin():
    """The "mixed" spec: four pilot/remnant models, two participants each; the base draws are
    those of the other specs (same seed), its remnant ranges the high-drift spec's, the named
    specs keep one model each."""
    mixed, hl = co.Cohort(1, spec="mixed"), co.Cohort(1, spec="high-drift")
    models = co.COHORT_SPECS["mixed"].models
    assert [p.model for p in mixed] == list(models) * 2
    for p, q in zip(mixed, hl):
        assert p.ke_before == q.ke_before and p.remnant_ratio == q.remnant_ratio
        at, filt, eff = co.parse_model(p.model)
        assert (p.remnant_at, p.remnant_filter) == (at, filt)
        assert (p.drift_sd > 0) == ("drift" in eff) and (p.lapse_rate > 0) == ("lapse" in eff)
    assert {p.model for p in co.Cohort(1)} == {"nm/lp1/none"}
    assert {p.model for p in hl} == {"nm/lp1/drift+lapse"}
    spec = co.CohortSpec.from_dict(co.COHORT_SPECS["mixed"].to_dict())
    assert spec == co.COHORT_SPECS["mixed"]
    with pytest.raises(ValueError):
        co.CohortSpec(models=("nm/lp2/none",))
