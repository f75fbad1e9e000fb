# SPDX-License-Identifier: MIT
"""One lab run, sample by sample: the vehicle, the stick as last received, the live estimator
bank, and everything recorded (the run's truth and the live estimates).

The server's clock calls :meth:`LiveRun.sample` once per sample. The estimates come from the
run's bank (:mod:`tvid.lab.estimators`): by default the pipelines ``tvid identify`` builds from
the same options, stepped with ``(e, u, ft)`` of each sample, so that identifying the recorded
run offline gives the same estimates bit for bit; with ``tvid lab --bus`` the firmware's
published frames, filled in as they come back (:meth:`LiveRun.put`).
"""
from __future__ import annotations

import math
import time
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from tvid.lab.clock import LATE_S, lateness_stats, quantiles_ms
from tvid.lab.estimators import InProcessBank
from tvid.lab.protocol import RunPlan
from tvid.lab.vehicle import Vehicle

__all__ = ["LiveRun", "STICK_GAIN"]

STICK_GAIN = 0.4    # u [stick units] at full deflection: Kc = 90 then gives 36 deg/s^2


class LiveRun:
    """The state of one run; ``bank`` is its live estimator (:mod:`tvid.lab.estimators`, fresh
    for the run), or a list of pipelines (one estimator configuration) run in this process."""

    def __init__(self, plan: RunPlan, bank, T: float = 0.01):
        if isinstance(bank, (list, tuple)):
            bank = InProcessBank(bank)
        self.plan, self.T = plan, float(T)
        self.vehicle = Vehicle(plan.condition, plan.run_in, T)
        self.bank = bank
        self.detectors = list(bank.detectors)
        n, nd = self.vehicle.n, len(self.detectors)
        self.cols = {c: np.full(n, np.nan) for c in ("t", "ft", "e", "u", "y", "kc", "wc", "Ke_live",
                                                    "Kedot_live", "lateness")}
        self.sigma = bool(bank.sigma)     # the uncertainty of Ke, Kedot is computed
        if self.sigma:
            self.cols.update({c: np.full(n, np.nan) for c in ("sigma_Ke_live", "sigma_Kedot_live")})
        self.converging = np.zeros(n, dtype=bool)
        self.valid = np.zeros(n, dtype=bool)
        self.raw = np.zeros((n, nd), dtype=bool)
        self.confirmed = np.zeros((n, nd), dtype=bool)
        self.centre = np.full((n, nd), np.nan)
        self.x, self.seq, self.input_t = 0.0, -1, None    # the stick as last received
        self.presses: List[float] = []
        self.device: Dict[str, str] = {"kind": "mouse", "id": ""}
        self.frames: List[float] = []
        self.delays: List[float] = []
        self.k = 0
        self.known = 0                  # samples whose estimates are in (the firmware's come back later)
        self.started_wall = time.time()
        self.end_reason: Optional[str] = None
        self.notes: List[str] = []      # what went wrong beside the samples (the bus's end)

    @property
    def n(self) -> int:
        return self.vehicle.n

    @property
    def done(self) -> bool:
        return self.k >= self.n

    # --- input from the participant's page ------------------------------------------------
    def stick(self, x: float, seq: int, t_client: float) -> None:
        self.x, self.seq, self.input_t = float(x), int(seq), float(t_client)

    def press(self) -> float:
        """The press at the current sample's time [s]; the record keeps every press."""
        t = min(self.k, self.n - 1) * self.T
        self.presses.append(t)
        return t

    def timing(self, frames: Sequence[float], delays: Sequence[float]) -> None:
        self.frames.extend(frames)
        self.delays.extend(delays)

    # --- one sample ------------------------------------------------------------------------
    def sample(self, lateness: float) -> dict:
        """Take sample k with the stick as held now; returns what the display needs next."""
        v, k, c = self.vehicle, self.k, self.cols
        e, ft = v.error(), v.ft[k]
        u = self.x * STICK_GAIN
        c["t"][k], c["ft"][k], c["e"][k], c["u"][k], c["y"][k] = v.t[k], ft, e, u, v.y
        c["kc"][k], c["wc"][k], c["lateness"][k] = v.kc[k], v.wc[k], lateness
        self.bank.step(self, k, e, u, ft)
        v.advance(u)
        self.k = k + 1
        return {"type": "state", "k": self.k, "e": v.error() if not v.done else e, "seq": self.seq}

    def put(self, k: int, ke: float, kedot: float, valid: bool, sigma_ke: float, sigma_kedot: float,
            converging: bool, raw: Sequence[bool], confirmed: Sequence[bool], centre: Sequence[float]) -> None:
        """The live estimates of sample ``k`` (from the bank, when they are known)."""
        c = self.cols
        c["Ke_live"][k], c["Kedot_live"][k], self.valid[k] = ke, kedot, valid
        if self.sigma:
            c["sigma_Ke_live"][k], c["sigma_Kedot_live"][k], self.converging[k] = sigma_ke, sigma_kedot, converging
        self.raw[k], self.confirmed[k], self.centre[k] = raw, confirmed, centre
        self.known = max(self.known, k + 1)

    # --- the run's results -----------------------------------------------------------------
    def detections(self) -> List[dict]:
        """Each detector's live result: onset and confirmation times [s, recording time]."""
        return self.bank.detections()

    def timing_stats(self) -> dict:
        n = self.k
        return {**lateness_stats(self.cols["lateness"][:n], self.T),
                "frame_ms": quantiles_ms(np.asarray(self.frames) / 1e3),
                "input_to_display_ms": quantiles_ms(np.asarray(self.delays) / 1e3)}

    def first_press(self) -> float:
        return self.presses[0] if self.presses else math.nan

    def summary_line(self) -> str:
        """The timing figures printed after each run."""
        s = self.timing_stats()
        q = lambda d: "-" if d["n"] == 0 else f"p50 {d['p50']:.2f} / p99 {d['p99']:.2f} / max {d['max']:.2f} ms"  # noqa: E731
        return (f"{self.plan.label}: {self.k}/{self.n} samples, clock jitter {q(s['jitter_ms'])}, "
                f"late (> {s['late_threshold_ms']:g} ms) {s['late']}, missed {s['missed']}; "
                f"page frames {q(s['frame_ms'])}; input-to-display {q(s['input_to_display_ms'])}")

    def live_view(self) -> dict:
        """What the experimenter's page shows of the latest sample with estimates."""
        k = max(self.known - 1, 0)
        c = self.cols
        f = lambda x: None if not math.isfinite(x) else float(x)  # noqa: E731
        return {"type": "live", "k": self.k, "n": self.n, "t": float(k * self.T),
                "Ke": f(c["Ke_live"][k]), "Kedot": f(c["Kedot_live"][k]), "valid": bool(self.valid[k]),
                "e": f(c["e"][k]), "u": f(c["u"][k]),
                "centre": [f(x) for x in self.centre[k]], "raw": self.raw[k].tolist(),
                "confirmed": self.confirmed[k].tolist(), "presses": self.presses,
                "sigma_Ke": f(c["sigma_Ke_live"][k]) if self.sigma else None,
                "sigma_Kedot": f(c["sigma_Kedot_live"][k]) if self.sigma else None,
                "converging": bool(self.converging[k]) if self.sigma else None,
                "late": int(np.count_nonzero(c["lateness"][:self.k] > LATE_S))}
