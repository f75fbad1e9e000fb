# SPDX-License-Identifier: MIT
"""Where a lab run's live estimates come from: one object per run, fresh for each.

- :class:`InProcessBank`: libtvid pipelines in this process, configured as ``tvid identify``
  configures them (a bank larger than TVID_DETECTORS_MAX as several pipelines of one estimator
  configuration); sample k's estimates are known as soon as it is taken, in double.
- :class:`FirmwareBank` (``tvid lab --bus pipe|IFNAME``): ``tvid-fw`` on the bus, exactly as
  ``tvid hil`` runs it (:class:`tvid.bus.live.LiveStream`); sample k goes out as float32 frames
  when it is taken and its estimates are filled in when the firmware's burst comes back (on the
  pipe, by the next sample), then once more at the end from the whole decoded stream, with the
  run's checks (every frame as the firmware's node run on the host emits it, exact counters).
  The bus carries float32: the firmware's pipeline runs on float32(e), float32(u), float32(ft),
  and publishes float32 Ke, Kedot (0 while invalid) and no band centre.

Both write into the run through :meth:`tvid.lab.liverun.LiveRun.put`.
"""
from __future__ import annotations

import asyncio
import math
from typing import List, Optional, Sequence

import numpy as np

from tvid.lib.pipeline import Config, Pipeline

__all__ = ["InProcessBank", "FirmwareBank"]


class InProcessBank:
    """The live pipelines of one run, stepped with (e, u, ft) of each sample."""

    source = "in-process"

    def __init__(self, pipelines: Sequence[Pipeline]):
        if not pipelines:
            raise ValueError("a run needs at least one pipeline")
        self.pipelines = list(pipelines)
        self.detectors = [d for pl in self.pipelines for d in pl.config.detectors]
        self.sigma = bool(self.pipelines[0].config.sigma)
        self.log_text = ""

    async def start(self) -> None:
        pass

    def step(self, run, k: int, e: float, u: float, ft: float) -> None:
        raw, confirmed, centre = [], [], []
        for i, pl in enumerate(self.pipelines):
            s = pl.step(e, u, ft)
            if i == 0:                      # the estimator is the same in every pipeline
                first = s
            raw += s.raw
            confirmed += s.confirmed
            centre += s.centre
        p = first.params
        run.put(k, p.Ke, p.Kedot, p.gains_valid, first.sigma[0], first.sigma[1], first.converging,
                raw, confirmed, centre)

    async def finish(self, run) -> None:
        pass

    def close(self) -> None:
        pass

    def detections(self) -> List[dict]:
        """Each detector's result: onset and confirmation times [s, recording time]."""
        out = []
        for pl in self.pipelines:
            for i, d in enumerate(pl.config.detectors):
                det = pl.detection(i)
                out.append({"name": d.name, "confirmed": det.confirmed, "onset_time": det.onset_time,
                            "confirmation_time": det.confirmation_time})
        return out

    def info(self) -> dict:
        return {"source": self.source}


class FirmwareBank:
    """``tvid-fw`` on ``bus`` configured as ``config`` (at most TVID_DETECTORS_MAX detectors, the
    firmware's bank), for one run. :meth:`start` spawns it (off the clock: it waits for the
    process)."""

    def __init__(self, bus: str, config: Config, fw: Optional[str] = None, timeout: float = 5.0):
        self.bus, self.config, self.fw, self.timeout = bus, config, fw, timeout
        self.source = f"tvid-fw over {bus}"
        self.detectors = list(config.detectors)
        self.sigma = bool(config.sigma)
        self.stream = None
        self.result = None
        self._pending: list = []        # received frames not decoded yet (an unfinished burst)
        self._checks: dict = {}
        self._detections: List[dict] = [{"name": d.name, "confirmed": False, "onset_time": None,
                                         "confirmation_time": None} for d in self.detectors]

    async def start(self) -> None:
        from tvid.bus.live import LiveStream
        self.stream = await asyncio.to_thread(LiveStream, self.bus, self.config, fw=self.fw,
                                              timeout=self.timeout)

    def step(self, run, k: int, e: float, u: float, ft: float) -> None:
        self.stream.send(k, e, u, ft)
        self._pending += self.stream.poll()
        end = self._last_burst_end()
        if end >= 0:
            done, self._pending = self._pending[:end + 1], self._pending[end + 1:]
            self._put(run, done, run.n)

    def _last_burst_end(self) -> int:
        """Index in the pending frames of the last one that ends a burst (AscHealth right after
        AscDetection), -1 when none does yet."""
        ids = self.stream.proto.ids
        health, det = ids["AscHealth"], ids["AscDetection"]
        p = self._pending
        for i in range(len(p) - 1, 0, -1):
            if p[i].arbitration_id == health and p[i - 1].arbitration_id == det:
                return i
        return -1

    def _put(self, run, frames, n: int):
        """Decode ``frames`` (whole bursts) and write every sample they answer into ``run``."""
        from tvid.bus.outputs import decode_outputs
        dec = decode_outputs(self.stream.proto, frames, n)
        idx = np.flatnonzero(dec.have)
        nd, nan = len(self.detectors), math.nan
        # only the answered samples' values (the bursts' float32 bit patterns), not whole arrays
        f = {k: dec.bits[k][idx].view(np.float32).astype(np.float64).tolist()
             for k in ("Ke", "Kedot") + (("sigma_Ke", "sigma_Kedot") if self.sigma else ())}
        valid, conv = dec.gains_valid[idx].tolist(), dec.converging[idx].tolist()
        raw, conf = dec.raw[idx].tolist(), dec.confirmed[idx].tolist()
        for j, s in enumerate(idx.tolist()):
            run.put(s, f["Ke"][j], f["Kedot"][j], valid[j], f["sigma_Ke"][j] if self.sigma else nan,
                    f["sigma_Kedot"][j] if self.sigma else nan, conv[j],
                    [bool((raw[j] >> i) & 1) for i in range(nd)], [bool((conf[j] >> i) & 1) for i in range(nd)],
                    [nan] * nd)
        return dec

    async def finish(self, run) -> None:
        """End of stream: the rest of the firmware's frames, the whole stream decoded once more
        (every sample's estimates from its frames), the detections and the run's checks."""
        if self.stream is None:
            return
        st = self.result = await asyncio.to_thread(self.stream.finish)
        self._pending = []
        dec = self._put(run, st.rx, run.k)
        self._detections = []
        for i, d in enumerate(self.detectors):
            on, cf = dec.detection(i)
            self._detections.append({"name": d.name, "confirmed": cf is not None,
                                     "onset_time": None if on is None else on * run.T,
                                     "confirmation_time": None if cf is None else cf * run.T})
        mism = st.mismatches()
        fc = st.fw_counters[-1] if st.fw_counters else None
        self._checks = {"samples_sent": st.n_samples, "bursts": int(dec.bursts),
                        "frames_as_node": not mism, "frames_differing": len(mism),
                        "counters_match": None if fc is None else not st.counter_mismatches(),
                        "stalled": bool(st.stalled), "fw_counters": fc, "notes": list(st.events)}

    def close(self) -> None:
        if self.stream is not None:
            self.stream.close()

    @property
    def log_text(self) -> str:
        return "" if self.stream is None else self.stream.log_text

    def detections(self) -> List[dict]:
        return self._detections

    def info(self) -> dict:
        return {"source": self.source, "bus": self.bus,
                "fw": None if self.stream is None else self.stream.fw_path,
                "wire": "float32 e, u, ft in; float32 Ke, Kedot (0 while invalid) out, no band centre",
                **self._checks}
