# SPDX-License-Identifier: MIT
"""A lab session's plan, as the paper's protocol: training runs first, then every condition
``runs_per_condition`` times in an order drawn from ``seed`` (run-ins balanced over the
paper's 5/10/15 s within each condition), a rest between runs. The same seed gives the same
plan, so a session can be announced, repeated or resumed. A run that ends incomplete is flown
again next (:meth:`RunPlan.again`: the same condition and run-in, its own label)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import List, Sequence

import numpy as np

from tvid.sim.task import CONDITIONS

__all__ = ["RunPlan", "session_plan", "RUN_INS", "LAB_CONDITIONS"]

RUN_INS = (5.0, 10.0, 15.0)             # the paper's run-ins [s]
LAB_CONDITIONS = ("TI", "TV12F", "TV12S")


@dataclass(frozen=True)
class RunPlan:
    """One run of the session; ``index`` counts from 1 in the order planned; ``attempt`` counts
    the times it was flown again after ending incomplete."""
    index: int
    condition: str
    run_in: float
    training: bool
    attempt: int = 0

    @property
    def label(self) -> str:
        again = f"_again{self.attempt}" if self.attempt else ""
        return f"run{self.index:03d}_{'training_' if self.training else ''}{self.condition}{again}"

    def again(self) -> "RunPlan":
        """This run once more (it ended incomplete): same condition and run-in, the next attempt."""
        return replace(self, attempt=self.attempt + 1)

    def as_dict(self) -> dict:
        return {**asdict(self), "label": self.label}


def session_plan(runs_per_condition: int = 3, conditions: Sequence[str] = LAB_CONDITIONS,
                 training: int = 2, seed: int = 1, run_ins: Sequence[float] = RUN_INS) -> List[RunPlan]:
    """The session's runs in the order flown: ``training`` runs (conditions cycling in a seeded
    order, the shortest run-in), then ``runs_per_condition`` runs of each condition shuffled."""
    conditions = list(dict.fromkeys(conditions))
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad or not conditions:
        raise ValueError(f"conditions must be some of {', '.join(LAB_CONDITIONS)}, got {', '.join(bad) or 'none'}")
    if runs_per_condition < 0 or training < 0 or runs_per_condition + training < 1:
        raise ValueError("need runs_per_condition >= 0, training >= 0 and at least one run")
    if not run_ins or any(not r >= 0 for r in run_ins):
        raise ValueError(f"run-ins must be non-negative seconds, got {list(run_ins)}")
    rng = np.random.default_rng(seed)
    train_order = [conditions[i] for i in rng.permutation(len(conditions))]
    plan = [(train_order[i % len(train_order)], float(min(run_ins)), True) for i in range(training)]
    measured = [(c, float(run_ins[i % len(run_ins)]), False)
                for c in conditions for i in range(runs_per_condition)]
    plan += [measured[i] for i in rng.permutation(len(measured))]
    return [RunPlan(i + 1, c, r, tr) for i, (c, r, tr) in enumerate(plan)]
