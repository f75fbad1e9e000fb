# SPDX-License-Identifier: MIT
"""``simulate_many`` against ``simulate`` one by one, every field of every SimResult bit for bit
(raw bytes, signed zeros included); and ``identify_runs`` (chunks simulated together) against
identification of single-run simulations."""
import dataclasses

import numpy as np

from sim_cases import mixed_batch
from tvid.experiment import runner
from tvid.sim.cohort import Cohort
from tvid.sim.plant import PilotParams, Scenario, SimResult, simulate, simulate_many


def _assert_bit_identical(a: SimResult, b: SimResult):
    for f in dataclasses.fields(SimResult):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), f.name
        elif isinstance(x, float):
            assert np.float64(x).tobytes() == np.float64(y).tobytes(), f.name
        else:
            assert x == y, f.name


def test_simulate_many_is_simulate_bit_for_bit():
    pairs = mixed_batch()
    many = simulate_many(pairs)
    assert len(many) == len(pairs)
    for (sc, pp), got in zip(pairs, many):
        _assert_bit_identical(got, simulate(sc, pp))


def test_simulate_many_seed_override_and_empty():
    sc, pp = Scenario("TV12F", run_in=5.0, seed=1), PilotParams.default("TV12F")
    got = simulate_many([(sc, pp, 9), (sc, pp)])
    _assert_bit_identical(got[0], simulate(sc, pp, 9))
    _assert_bit_identical(got[1], simulate(sc, pp))
    assert not np.array_equal(got[0].u, got[1].u)
    assert simulate_many([]) == []


def test_identify_runs_in_chunks_is_per_run_identification(monkeypatch):
    c = Cohort(2, n_participants=2, run_ins=(5.0, 15.0), repetitions=1, n_reference=1, spec="mixed")
    specs = c.references() + c.runs()
    cfgs = [runner.identification_config(), runner.identification_config(estimator="iv")]
    monkeypatch.setattr(runner, "CHUNK", 4)                     # several chunks, one short
    got = runner.identify_runs([(s, cfgs) for s in specs], jobs=1, progress=False)
    assert len(specs) % 4 and len(got) == len(specs)
    for i, (spec, recs) in enumerate(zip(specs, got)):
        _, want = runner._identify((i, spec, tuple(cfgs), "double"),
                                   simulate(spec.scenario(), spec.pilot()))
        assert len(recs) == len(want) == 2
        for r, w in zip(recs, want):
            assert r.spec == w.spec and r.pipeline == w.pipeline and r.check == w.check == 0
            for name in ("Ke", "Kedot", "valid", "sigma"):
                assert getattr(r, name).tobytes() == getattr(w, name).tobytes(), name
            assert all(r.dec[k].tobytes() == w.dec[k].tobytes() for k in w.dec)


def test_identify_runs_calls_a_replaced_identify_per_job(monkeypatch):
    calls = []

    def ident(job):
        calls.append(job[0])
        return job[0], ["rec"]

    monkeypatch.setattr(runner, "_identify", ident)
    specs = Cohort(2, n_participants=1, n_reference=2).references()
    assert runner.identify_runs([(s, []) for s in specs], jobs=1, progress=False) == [["rec"]] * 2
    assert sorted(calls) == [0, 1]
