# SPDX-License-Identifier: MIT
"""``simulate_many`` (one batched loop over many runs) against ``simulate`` one by one and
against what the scalar per-run loops gave before batching (pinned digests): every field of
every SimResult must be bit-identical (raw bytes, signed zeros included); and
``identify_runs`` (chunks simulated together) against identification of single-run simulations."""
import dataclasses
import hashlib

import numpy as np
import pytest

from tvid.experiment import runner
from tvid.sim import plant
from tvid.sim.cohort import COHORT_SPECS, Cohort
from tvid.sim.plant import PilotParams, Scenario, SimResult, simulate, simulate_many


# --- oracle: the runs as the scalar loops of simulate() before batching (commit 70170bf) gave
# them: SHA-256 over every SimResult field, recorded with a verbatim copy of those loops (the
# copy ran in this file up to commit 1cebee0; the scalar loops themselves still serve simulate()
# for single runs, so a copy here would only repeat plant._closed_loop).

def _digest(res: SimResult) -> str:
    m = hashlib.sha256()
    for f in dataclasses.fields(SimResult):
        x = getattr(res, f.name)
        if isinstance(x, np.ndarray):
            m.update(x.tobytes())
        elif isinstance(x, float):
            m.update(np.float64(x).tobytes())
        else:
            m.update(repr(x).encode())
    return m.hexdigest()[:16]


# _mixed_batch(), in order
PINS = ["3c1b32de8a7ca82c", "2bf32e96f6c1901d", "84328ea297099824", "6c97ae3ec52bd099", "531b25730283377f",
        "d87f4365baa87aa3", "40968c3435a3bc26", "8d63ea5d6c1396cc", "b3762cdd9289d7ba", "56052b381039c7c0",
        "d87f4365baa87aa3", "59cba83c08077455", "8d63ea5d6c1396cc", "0ad41478eb7cc746", "c356faa43481a61a",
        "958d2a198de7508a", "bfe090fe72306f21", "165b7991bef7dd4a", "43a8e030b9a244cd", "92da4aade228a46b",
        "d27acce4599e13fc", "2fa691d8b0efd05e", "108e559aaff370e9", "4e664d62099643af", "7f45b71ad1aa671b",
        "af9ced2ec954c354", "1e93c352d22ff805", "6aeb62cf6ca43ca0", "90b1cf41203acb37", "97375b3d405d7e72"]


def _assert_bit_identical(a: SimResult, b: SimResult):
    for f in dataclasses.fields(SimResult):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), f.name
        elif isinstance(x, float):
            assert np.float64(x).tobytes() == np.float64(y).tobytes(), f.name
        else:
            assert x == y, f.name


def _mixed_batch():
    """Runs of every cohort spec (references and protocol runs: TI, TV12F, TV12S, run-ins 5,
    10, 15 s; lp1 and lp3 remnant at the NM input, the stick and e; drift; lapses held and
    gained) and of hand-made pilots: no remnant, per-sample delay with and without remnant,
    shorter and longer runs."""
    out = []
    for name in COHORT_SPECS:
        c = Cohort(3, n_participants=4, n_reference=1, spec=name)
        runs = c.runs()
        out += [(s.scenario(), s.pilot()) for s in c.references()[:2] + runs[::len(runs) // 3]]
    out += [
        (Scenario("TI", run_in=0.0, seed=4), PilotParams.constant()),              # no remnant
        (Scenario("TV12F", run_in=2.0, tm=20.0, m=8.0, seed=5), PilotParams.default("TV12F")),
        (Scenario("TV12S", run_in=15.0, seed=6), PilotParams.default("TV12S", remnant_ratio=0.0,
                                                                      tau_drift_sd=0.03)),
        (Scenario("TV12F", run_in=5.0, seed=7), PilotParams.default("TV12F", tau_drift_sd=0.04,
                                                                      remnant_at="e")),
        (Scenario("TI", run_in=10.0, seed=8), PilotParams.constant(remnant_ratio=0.2, tau_drift_sd=0.02,
                                                                   remnant_filter="lp3", remnant_at="stick")),
    ]
    return out


@pytest.fixture(scope="module")
def batch():
    pairs = _mixed_batch()
    assert len(pairs) >= plant.BATCH_MIN                       # one batched loop
    return pairs, simulate_many(pairs)


def test_batch_covers_the_cases(batch):
    pairs, _ = batch
    pilots = [p for _, p in pairs]
    assert {p.remnant_at for p in pilots if p.remnant_ratio > 0} == set(plant.REMNANT_AT)
    assert {p.remnant_filter for p in pilots if p.remnant_ratio > 0} == set(plant.REMNANT_FILTERS)
    assert any(p.remnant_ratio == 0 for p in pilots) and any(p.tau_drift_sd > 0 for p in pilots)
    assert any(p.lapse_rate > 0 for p in pilots) and any(p.drift_sd > 0 for p in pilots)
    assert len({s.n_samples for s, _ in pairs}) >= 4
    assert {s.condition for s, _ in pairs} == {"TI", "TV12F", "TV12S"}


def test_simulate_many_is_simulate_and_the_pinned_runs_bit_for_bit(batch):
    pairs, many = batch
    assert len(many) == len(pairs)
    assert len(PINS) == len(pairs)
    for (sc, pp), got, pin in zip(pairs, many, PINS):
        assert _digest(got) == pin
        _assert_bit_identical(got, simulate(sc, pp))


def test_simulate_many_seed_override_and_empty():
    sc, pp = Scenario("TV12F", run_in=5.0, seed=1), PilotParams.default("TV12F")
    got = simulate_many([(sc, pp, 9), (sc, pp)])
    assert [_digest(r) for r in got] == ["15116ebe2de7a42b", "338c299abacdca59"]
    _assert_bit_identical(got[0], simulate(sc, pp, 9))
    _assert_bit_identical(got[1], simulate(sc, pp))
    assert simulate_many([]) == []


def test_identify_runs_in_chunks_is_per_run_identification(monkeypatch):
    c = Cohort(2, n_participants=2, run_ins=(5.0, 15.0), repetitions=1, n_reference=1, spec="mixed")
    specs = c.references() + c.runs()
    cfgs = [runner.identification_config(), runner.identification_config(estimator="iv")]
    monkeypatch.setattr(runner, "CHUNK", 4)                     # several chunks, one short,
    monkeypatch.setattr(plant, "BATCH_MIN", 2)                  # each in one batched loop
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
