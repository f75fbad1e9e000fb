# SPDX-License-Identifier: MIT
"""One lab run, sample by sample: the vehicle, the stick as last received, the live libtvid
pipeline bank, and everything recorded (the run's truth and the live estimates).

The server's clock calls :meth:`LiveRun.sample` once per sample; the pipelines are the
configuration ``tvid identify`` builds from the same options (a bank larger than libtvid's
TVID_DETECTORS_MAX runs as several pipelines of one estimator configuration, as identify's
``run_bank``), stepped with ``(e, u, ft)`` of each sample, so that identifying the recorded
run offline gives the same estimates bit for bit.
"""
from __future__ import annotations

import math
import time
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from tvid.lab.clock import LATE_S, lateness_stats, quantiles_ms
from tvid.lab.protocol import RunPlan
from tvid.lab.vehicle import Vehicle
from tvid.lib.pipeline import Pipeline

__all__ = ["LiveRun", "STICK_GAIN"]

STICK_GAIN = 0.4    # u [stick units] at full deflection: Kc = 90 then gives 36 deg/s^2


class LiveRun:
    """The state of one run; ``pipelines`` is the live bank (fresh, one estimator configuration)."""

    def __init__(self, plan: RunPlan, pipelines: Sequence[Pipeline], T: float = 0.01):
        if not pipelines:
            raise ValueError("a run needs at least one pipeline")
        self.plan, self.T = plan, float(T)
        self.vehicle = Vehicle(plan.condition, plan.run_in, T)
        self.pipelines = list(pipelines)
        self.detectors = [d for pl in self.pipelines for d in pl.config.detectors]
        n, nd = self.vehicle.n, len(self.detectors)
        self.cols = {c: np.full(n, np.nan) for c in ("t", "ft", "e", "u", "y", "kc", "wc", "Ke_live",
                                                    "Kedot_live", "lateness")}
        self.sigma = bool(self.pipelines[0].config.sigma)     # the uncertainty of Ke, Kedot is computed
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
        self.started_wall = time.time()
        self.end_reason: Optional[str] = None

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
        j = 0
        for i, pl in enumerate(self.pipelines):
            s = pl.step(e, u, ft)
            if i == 0:                      # the estimator is the same in every pipeline
                c["Ke_live"][k], c["Kedot_live"][k] = s.params.Ke, s.params.Kedot
                self.valid[k] = s.params.gains_valid
                if self.sigma:
                    c["sigma_Ke_live"][k], c["sigma_Kedot_live"][k] = s.sigma[0], s.sigma[1]
                    self.converging[k] = s.converging
            m = len(s.raw)
            self.raw[k, j:j + m], self.confirmed[k, j:j + m], self.centre[k, j:j + m] = s.raw, s.confirmed, s.centre
            j += m
        v.advance(u)
        self.k = k + 1
        return {"type": "state", "k": self.k, "e": v.error() if not v.done else e, "seq": self.seq}

    # --- the run's results -----------------------------------------------------------------
    def detections(self) -> List[dict]:
        """Each detector's live result: onset and confirmation times [s, recording time]."""
        out = []
        for pl in self.pipelines:
            for i, d in enumerate(pl.config.detectors):
                det = pl.detection(i)
                out.append({"name": d.name, "confirmed": det.confirmed, "onset_time": det.onset_time,
                            "confirmation_time": det.confirmation_time})
        return out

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
        """What the experimenter's page shows of the latest sample."""
        k = max(self.k - 1, 0)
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
