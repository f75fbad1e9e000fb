# SPDX-License-Identifier: MIT
"""``simulate_many`` (one batched loop over many runs) against ``simulate`` one by one and
against the scalar per-run loops it replaced, kept here verbatim as the oracle: every field of
every SimResult must be bit-identical (raw bytes, signed zeros included); and
``identify_runs`` (chunks simulated together) against identification of the oracle's runs."""
import dataclasses

import numpy as np
import pytest

from tvid.experiment import runner
from tvid.sim import plant
from tvid.sim.cohort import COHORT_SPECS, Cohort
from tvid.sim.plant import PilotParams, Scenario, SimResult, simulate, simulate_many


# --- oracle: the loops of simulate() before batching (commit 70170bf), verbatim -------------

def _scalar_loop(ft, inj, a1, a2, b0, b1, E, g, h1, h2, nk):
    """Run the loop for two superposed channels: (ft, no remnant) and (no ft, unit remnant).

    All inputs are Python lists of floats (much faster per element than numpy scalars).
    The unit remnant enters the second channel's ARX recursion (on its total stick output) as
    ``inj[k]``; None gives a noise-free run (one channel). Returns lists (y, e, u) per channel.
    """
    n_s = len(ft)
    # e history, offset so that e(j) sits at index j + nk + 1 and e(j < 0) = 0.
    ef = [0.0] * (n_s + nk + 1)
    yf_out = [0.0] * n_s
    uf_out = [0.0] * n_s
    y = yd = up1 = up2 = 0.0
    if inj is None:
        for k in range(n_s):
            yf_out[k] = y
            ef[k + nk + 1] = ft[k] - y
            up = b0[k] * ef[k + 1] + b1[k] * ef[k] - a1[k] * up1 - a2[k] * up2
            up2 = up1
            up1 = up
            uf_out[k] = up
            y, yd = y + g[k] * yd + h2[k] * up, E[k] * yd + h1[k] * up
        return (yf_out, ef[nk + 1:], uf_out), None
    en = [0.0] * (n_s + nk + 1)
    yn_out = [0.0] * n_s
    un_out = [0.0] * n_s
    z = zd = v1 = v2 = 0.0
    for k in range(n_s):
        A1 = a1[k]; A2 = a2[k]; B0 = b0[k]; B1 = b1[k]
        G = g[k]; EE = E[k]; H1 = h1[k]; H2 = h2[k]
        # channel f: forcing function only
        yf_out[k] = y
        ef[k + nk + 1] = ft[k] - y
        up = B0 * ef[k + 1] + B1 * ef[k] - A1 * up1 - A2 * up2
        up2 = up1
        up1 = up
        uf_out[k] = up
        y, yd = y + G * yd + H2 * up, EE * yd + H1 * up
        # channel n: unit remnant only (e = -y)
        yn_out[k] = z
        en[k + nk + 1] = -z
        v = B0 * en[k + 1] + B1 * en[k] - A1 * v1 - A2 * v2 + inj[k]
        v2 = v1
        v1 = v
        un_out[k] = v
        z, zd = z + G * zd + H2 * v, EE * zd + H1 * v
    return (yf_out, ef[nk + 1:], uf_out), (yn_out, en[nk + 1:], un_out)


def _scalar_loop_var(ft, inj, a1, a2, b0, b1, E, g, h1, h2, i0, nkm):
    """``_scalar_loop`` with a per-sample delay: the pilot reads ``ef[i0[k]]`` = e(k - nk_k)
    and ``ef[i0[k] - 1]`` = e(k - nk_k - 1), ``i0[k] = k - nk_k + nkm + 1``, ``nkm`` = max nk_k."""
    n_s = len(ft)
    chans = [(ft, None)] if inj is None else [(ft, None), ([0.0] * n_s, inj)]
    out = []
    for src, noise in chans:
        eh = [0.0] * (n_s + nkm + 1)
        yo = [0.0] * n_s
        uo = [0.0] * n_s
        y = yd = up1 = up2 = 0.0
        for k in range(n_s):
            yo[k] = y
            eh[k + nkm + 1] = src[k] - y
            j = i0[k]
            up = b0[k] * eh[j] + b1[k] * eh[j - 1] - a1[k] * up1 - a2[k] * up2
            if noise is not None:
                up += noise[k]
            up2 = up1
            up1 = up
            uo[k] = up
            y, yd = y + g[k] * yd + h2[k] * up, E[k] * yd + h1[k] * up
        out.append((yo, eh[nkm + 1:], uo))
    return out[0], (out[1] if inj is not None else None)


def _oracle(scenario, pilot, seed=None):
    """simulate() as it was: the same preparation and finish around the scalar loops."""
    run = plant._prepare(scenario, pilot, seed)
    inj = None if run.inj is None else run.inj.tolist()
    th = run.theta
    args = [a.tolist() for a in (th[:, 0], th[:, 1], th[:, 2], th[:, 3], *run.ce)]
    if pilot.tau_drift_sd > 0.0:
        nk_k = run.delay
        nkm = int(nk_k.max())
        i0 = (np.arange(len(nk_k)) - nk_k + nkm + 1).tolist()
        chf, chn = _scalar_loop_var(run.ft.tolist(), inj, *args, i0, nkm)
    else:
        chf, chn = _scalar_loop(run.ft.tolist(), inj, *args, run.fields["nk_true"])
    arrays = lambda ch: None if ch is None else tuple(np.asarray(v, dtype=np.float64) for v in ch)
    return plant._finish(run, arrays(chf), arrays(chn))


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


def test_simulate_many_is_simulate_and_the_scalar_loop_bit_for_bit(batch):
    pairs, many = batch
    assert len(many) == len(pairs)
    for (sc, pp), got in zip(pairs, many):
        _assert_bit_identical(got, _oracle(sc, pp))
        _assert_bit_identical(got, simulate(sc, pp))


def test_simulate_many_seed_override_and_empty():
    sc, pp = Scenario("TV12F", run_in=5.0, seed=1), PilotParams.default("TV12F")
    got = simulate_many([(sc, pp, 9), (sc, pp)])
    _assert_bit_identical(got[0], _oracle(sc, pp, 9))
    _assert_bit_identical(got[1], _oracle(sc, pp))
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
                                   _oracle(spec.scenario(), spec.pilot()))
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
