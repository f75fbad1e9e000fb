# SPDX-License-Identifier: MIT
"""The vehicle of one lab run: the simulator's task (docs/DESIGN.md §4) one sample at a time.

The forcing function, the controlled element ``Kc/(s(s + wc))`` and its sigmoid change at
``run_in + M`` are those of :mod:`tvid.sim.task`, computed for the whole run up front (the same
vectorised kernels as ``tvid simulate``), so a lab run and a simulated run differ only in who
holds the stick. Loop order as the simulator's (:mod:`tvid.sim.plant`): at sample k the error
``e(k) = ft(k) - y(k)`` is seen, the stick ``u(k)`` is taken, and the state advances to k + 1
with ``u(k)`` held (exact ZOH).
"""
from __future__ import annotations

import numpy as np

from tvid.sim.task import (CONDITIONS, KC_AFTER, KC_BEFORE, TM, WC_AFTER, WC_BEFORE, ce_coefficients,
                           forcing_function, sigmoid)

__all__ = ["Vehicle", "M"]

M = TM / 2.0        # [s] the change, measurement-window time (the paper's M = 40.96 s)


class Vehicle:
    """Controlled element and forcing function of one run of ``condition`` with ``run_in``."""

    def __init__(self, condition: str, run_in: float, T: float = 0.01):
        if condition not in CONDITIONS:
            raise ValueError(f"condition must be one of {sorted(CONDITIONS)}, got {condition!r}")
        if not run_in >= 0.0:
            raise ValueError(f"run_in must not be negative, got {run_in!r}")
        self.condition, self.run_in, self.T = condition, float(run_in), float(T)
        self.n = int(round((self.run_in + TM) / self.T))
        self.t_change = self.run_in + M
        fs = 1.0 / self.T                                       # the simulator's grid: k / fs
        t = np.arange(self.n + 1, dtype=np.float64) / fs        # one more: the state after the last sample
        self.t = t[:-1]
        self.ft = forcing_function(t - self.run_in)
        g = CONDITIONS[condition]
        if g is None:
            self.kc, self.wc = np.full(t.size, KC_BEFORE), np.full(t.size, WC_BEFORE)
        else:
            self.kc = sigmoid(t, KC_BEFORE, KC_AFTER, g, self.t_change)
            self.wc = sigmoid(t, WC_BEFORE, WC_AFTER, g, self.t_change)
        self._E, self._g, self._h1, self._h2 = (np.asarray(a, dtype=np.float64).tolist()
                                                for a in ce_coefficients(self.kc, self.wc, self.T))
        self._ft = self.ft.tolist()
        self.k, self.y, self.ydot = 0, 0.0, 0.0

    @property
    def done(self) -> bool:
        return self.k >= self.n

    def error(self) -> float:
        """``e(k) = ft(k) - y(k)`` [deg] at the current sample."""
        return self._ft[self.k] - self.y

    def advance(self, u: float) -> None:
        """Hold ``u`` over sample k and move to k + 1 (y+ = y + g ydot + h2 u, ydot+ = E ydot + h1 u)."""
        k = self.k
        if k >= self.n:
            raise IndexError(f"the run has {self.n} samples")
        self.y, self.ydot = (self.y + self._g[k] * self.ydot) + self._h2[k] * u, \
            self._E[k] * self.ydot + self._h1[k] * u
        self.k = k + 1
