# SPDX-License-Identifier: MIT
"""Pins of the simulator: the same runs, cohorts and participants, bit for bit, on every machine.

The simulator's arithmetic is fixed by IEEE-754 (tvid.sim.numerics: C kernels without fused
operations, correctly rounded sums), so these digests do not depend on the CPU's vector
extensions; test_dispatch.py checks that with numpy's dispatch switched off feature by feature.
They do depend on numpy's random streams, hence on numpy's version: with a numpy other than
the lock's (host_tools/constraints.txt), ``locked`` skips them with one line saying so, except in
CI, where the lock is installed and a mismatch fails.

Recorded on 2026-12-25 on an AMD EPYC guest with AVX-512 (numpy 2.4.6 finds X86_V3, X86_V4,
AVX512_ICL), numpy 2.4.6, after the simulator moved to host_tools/simcore; the same digests
with X86_V3 and X86_V4 disabled. SHA-256 over the raw bytes of every SimResult field.
"""
import pytest

from sim_cases import digest, mixed_batch
from tvid.sim.cohort import Cohort
from tvid.sim.plant import REMNANT_AT, REMNANT_FILTERS, PilotParams, Scenario, simulate

pytestmark = pytest.mark.usefixtures("locked")


# mixed_batch(), in order
PINS = [
    "f0def26852aff80e", "10814d00c4c88445", "9756beedb2925820", "7ac43a1e52f2901f", "ff60bdd11ae5dc9b",
    "6a9e894665efe578", "c70ea98f3bc0f9c4", "3361cfc9d8aa41e7", "419db7a3c5281589", "ec7d2f34b6969ecb",
    "6a9e894665efe578", "afa259ffbb4c9cdb", "3361cfc9d8aa41e7", "4128cdbce9843121", "cd9fbd79d4390313",
    "9dcf352f002e5662", "1ade3e19925b586f", "0eb85641b280f1ef", "0ae2debc03d30b0d", "a2f947f0fde14877",
    "3e60181005127867", "c4bddaf443614d7b", "c02a6aa744619c1c", "68afa7ea9548ec0a", "0106ba3733527690",
    "e9ca629e1475329a", "364111c118c4cc4c", "dc77ab83674242d3", "8d275b92caf07203", "b676ad6afaf50d11",
    "d29b536d9eec491e", "415599c53e8202c6", "0cd87117f81a6c5a", "68a8b1b419f2f601", "cd7cc090fc97ebec",
]


def test_the_batch_covers_every_option():
    pairs = mixed_batch()
    pilots = [p for _, p in pairs]
    assert {p.remnant_at for p in pilots if p.remnant_ratio > 0} == set(REMNANT_AT)
    assert {p.remnant_filter for p in pilots if p.remnant_ratio > 0} == set(REMNANT_FILTERS)
    assert any(p.remnant_ratio == 0 for p in pilots) and any(p.tau_drift_sd > 0 for p in pilots)
    assert any(p.lapse_rate > 0 for p in pilots) and any(p.drift_sd > 0 for p in pilots)
    assert len({s.n_samples for s, _ in pairs}) >= 4
    assert {s.condition for s, _ in pairs} == {"TI", "TV12F", "TV12S"}


def test_every_option_is_pinned():
    got = [digest(simulate(sc, pp)) for sc, pp in mixed_batch()]
    assert got == PINS


@pytest.mark.parametrize("cond, at, pin, u600, kn", [
    ('TV12F', 'nm', '932e357e6029f47b', 0.06352008714662521, 0.2145525645421578),
    ('TV12S', 'nm', '071f75582f267d5c', 0.06485716378227532, 0.20385264922345278),
    ('TI', 'stick', '700cee66e425879f', 0.09245166035957454, 0.16072359236412748),
])
def test_default_runs_are_pinned(cond, at, pin, u600, kn):
    res = simulate(Scenario(cond, run_in=5.0, seed=3), PilotParams.default(cond, remnant_at=at))
    assert (res.u[600], res.remnant_gain) == (u600, kn)
    assert digest(res) == pin


def test_stationary_cohort_is_pinned():
    c = Cohort(1)
    got = [(digest(res), res.u[1000]) for res in (simulate(s.scenario(), s.pilot())
                                                  for s in (c.runs()[0], c.references()[0]))]
    assert got == [('0b1aedb660d25314', -0.1640791680169435), ('f7a2c5e60af4997f', -0.060603315655338864)]
    p = c.participants[0]
    assert (p.ke_before, p.remnant_ratio, p.tau) == (0.10552237940220928, 0.15103329555603334, 0.2799169530925323)
