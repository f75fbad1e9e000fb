# SPDX-License-Identifier: MIT
"""The simulator's synthetic pilot (:mod:`tvid.sim.plant`, no remnant) one sample at a time, for
flying the lab without a person: the benchmark drives the server with it, the browser test
drives the page with the same coefficients (:meth:`SyntheticPilot.js_params`).

``u(k) = -a1 u(k-1) - a2 u(k-2) + b0(k) e(k-nk) + b1(k) e(k-nk-1)``, ``nk = round(tau fs) + 1``.
Only Ke and Kedot adapt, and the ZOH numerator is linear in them (the denominator depends on
zeta, omega alone), so the sigmoid of the gains is exactly the sigmoid of (b0, b1).
"""
from __future__ import annotations

import math
from collections import deque

from tvid.sim.plant import PilotParams
from tvid.sim.task import pilot_theta

__all__ = ["SyntheticPilot"]


class SyntheticPilot:
    def __init__(self, condition: str, t_change: float, T: float = 0.01, params: PilotParams = None):
        p = params or PilotParams.default(condition)
        self.adapts = condition != "TI"
        self.T = T
        self.nk = int(round(p.tau / T)) + 1
        self.before = [float(v) for v in pilot_theta(p.ke_before, p.kedot_before, p.zeta_nm, p.omega_nm, T)]
        self.after = [float(v) for v in pilot_theta(p.ke_after, p.kedot_after, p.zeta_nm, p.omega_nm, T)]
        self.t_mid, self.rate = t_change + p.adapt_lag, p.adapt_rate
        self.t_press = t_change + p.button_lag if self.adapts else None
        self._e = deque([0.0] * (self.nk + 2), maxlen=self.nk + 2)
        self._u1 = self._u2 = 0.0
        self.k = 0

    def weight(self, t: float) -> float:
        """The adaptation's progress at ``t`` (0 before, 1 after)."""
        if not self.adapts:
            return 0.0
        z = -self.rate * (t - self.t_mid)
        return 0.0 if z > 700 else 1.0 / (1.0 + math.exp(z))

    def step(self, e: float) -> float:
        self._e.append(e)
        w = self.weight(self.k * self.T)
        a1, a2 = self.before[0], self.before[1]
        b0 = self.before[2] + w * (self.after[2] - self.before[2])
        b1 = self.before[3] + w * (self.after[3] - self.before[3])
        # e(k - nk) and e(k - nk - 1): the deque holds e(k - nk - 1) .. e(k)
        u = -a1 * self._u1 - a2 * self._u2 + b0 * self._e[1] + b1 * self._e[0]
        self._u2, self._u1 = self._u1, u
        self.k += 1
        return u

    def js_params(self) -> dict:
        """What the page-side copy of this pilot needs (static/pilot.js)."""
        return {"nk": self.nk, "before": self.before, "after": self.after, "t_mid": self.t_mid,
                "rate": self.rate, "adapts": self.adapts, "t_press": self.t_press, "T": self.T}
