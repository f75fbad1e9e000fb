# SPDX-License-Identifier: MIT
"""Simulator runs shared by the pin, batch and dispatch tests, and their digest."""
import dataclasses
import hashlib

import numpy as np

from tvid.sim.cohort import COHORT_SPECS, Cohort
from tvid.sim.plant import PilotParams, Scenario, SimResult


def digest(res: SimResult) -> str:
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


def mixed_batch():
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
