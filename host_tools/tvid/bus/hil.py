# SPDX-License-Identifier: MIT
"""Hardware-in-the-loop runs: the plant simulator on one side of a CAN bus, ``tvid-fw`` on the other.

    tvid hil --bus pipe --condition TV12F --seed 1 --log run.log       # lock-step, pipe
    tvid hil --bus vcan0 --realtime --log run.log                      # 100 Hz over SocketCAN
    tvid hil --bus pipe --fault loss=0.05 --fault flood=100000         # faults, exact checks
    tvid hil --bench                                                   # latency / throughput
    tvid monitor --bus vcan0                                           # live parameters

What a run does
    1. simulates one closed-loop tracking run (``tvid.sim``) and rounds e and u (and the forcing
       function ft, with ``ft=True``) to float32 -- what goes on the wire;
    2. builds the frame stream (``PlantE``/``PlantU`` per sample, and ``PlantFt`` with
       ``ft=True`` for a firmware started with ``--ft``; message code = k mod 256) and
       applies the requested faults (deterministic by ``--fault-seed``);
    3. sends it to the firmware over the bus -- lock-step (as fast as possible, at most
       ``--window`` samples ahead of the outputs received; the frames carry virtual 100 Hz
       timestamps on the pipe) or paced at 100 Hz real time -- and records every frame both
       ways to a candump ``-L`` log;
    4. predicts every output frame with the firmware's own C node run on the host
       (:class:`tvid.lib.node.Node`, ``tvid_node``, finished at the end of the stream like
       tvid-fw finishes it) and compares the firmware's frames with it one by one, and the
       firmware's exact counters (its stderr at shutdown, and the rolling health counters
       unwrapped) with the node's;
    5. on a fault-free stream also compares the firmware's Ke, Kedot, zeta_nm, omega_nm
       bit for bit with ``np.float32`` of the offline ``tvid.Pipeline`` run on
       ``np.float32(e).astype(np.float64)`` (and the detection flags with its detections; with
       ``Config.innov`` the innovation statistic, its flags and direction and the verdict);
    6. decodes the outputs (fast path, cross-checked with cantools through the DBC), scores the
       detections like the offline path (TP when M < t_d < 60 s) and prints the same summary.

This module is the one-run API: :func:`run` returns a :class:`HilRun`. The pieces, one job
each: :mod:`tvid.bus.stream` (frames and faults), :mod:`tvid.bus.links` (the bus with the
firmware on it), :mod:`tvid.bus.runner` (``run_stream``), :mod:`tvid.bus.outputs` (decoding the
bursts), :mod:`tvid.bus.offline` (the offline reference), :mod:`tvid.bus.summary` (printing).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from tvid.bus.firmware import fw_args_from_config
from tvid.bus.links import open_link
from tvid.bus.offline import compare_offline, innov_rows, offline_reference
from tvid.bus.outputs import Decoded, decode_outputs
from tvid.bus.protocol import Protocol
from tvid.bus.runner import StreamResult, run_stream
from tvid.bus.stream import Fault, build_stream, split_faults
from tvid.lib.pipeline import Config

__all__ = ["HilRun", "run", "simulate_inputs"]


@dataclass
class HilRun:
    stream: StreamResult
    decoded: Decoded
    offline: Optional[Dict[str, object]]
    sim: object
    config: Config
    bus: str
    mode: str
    faults: List[Fault]
    log_path: Optional[str]
    e32: np.ndarray
    u32: np.ndarray
    ft32: Optional[np.ndarray] = None

    @property
    def frames_ok(self) -> bool:
        """Every frame the firmware sent is the one its node, run on the host, emitted."""
        return not self.stream.mismatches()

    @property
    def counters_ok(self) -> Optional[bool]:
        """The host-side node's and the firmware's counters agree for every lifetime that reported (None: none did)."""
        if all(f is None for f in self.stream.fw_counters):
            return None
        return not self.stream.counter_mismatches()


def simulate_inputs(condition: str, run_in: float, seed: int, remnant: float, samples: Optional[int] = None):
    from tvid.sim.plant import PilotParams, Scenario, simulate
    s = simulate(Scenario(condition, run_in=run_in, seed=seed), PilotParams.default(condition, remnant_ratio=remnant))
    e32 = s.e.astype(np.float32)
    u32 = s.u.astype(np.float32)
    if samples is not None:
        e32, u32 = e32[:samples], u32[:samples]
    return s, e32, u32


def run(bus: str = "pipe", *, condition: str = "TV12F", run_in: float = 0.0, seed: int = 1,
        remnant: float = 0.15, samples: Optional[int] = None, config: Optional[Config] = None,
        faults: Sequence[Fault] = (), fault_seed: int = 0, mode: str = "lockstep", window: int = 16,
        reorder: int = 0, max_hold: int = 2, gap_timeout: float = 1.0, fw: Optional[str] = None,
        spawn: bool = True, log_path: Optional[str] = None, timeout: float = 5.0,
        progress: Optional[Callable[[int, int], None]] = None, ft: bool = False) -> HilRun:
    """One HIL run: simulate, stream (with faults) to tvid-fw over ``bus``, record, compare.
    ``ft``: send the forcing function too (PlantFt) to a firmware started with ``--ft``."""
    config = config if config is not None else Config()
    sim_run, e32, u32 = simulate_inputs(condition, run_in, seed, remnant, samples)
    ft32 = None
    if ft:
        ft32 = np.asarray(sim_run.ft, dtype=np.float64).astype(np.float32)[:len(e32)]
    proto = Protocol()
    frame_faults, events = split_faults(faults)
    slots = build_stream(proto, e32, u32, frame_faults, seed=fault_seed, ft32=ft32)
    fw_args = fw_args_from_config(config, reorder=reorder, max_hold=max_hold, gap_timeout=gap_timeout, ft=ft)
    link = open_link(bus, fw, fw_args, spawn=spawn)
    fh = open(log_path, "w", encoding="ascii") if log_path else None
    try:
        st = run_stream(link, proto, slots, config=config, reorder=reorder, max_hold=max_hold,
                        gap_timeout=gap_timeout, mode=mode, window=window, events=events, log=fh,
                        T=config.T, timeout=timeout, progress=progress, ft=ft)
    except BaseException:
        link.close()
        raise
    finally:
        if fh is not None:
            fh.close()
    dec = decode_outputs(proto, st.rx, len(e32))
    offline = None
    if not faults:
        res, conf = offline_reference(e32, u32, config, ft32)
        rows = None
        if config.innov is not None:
            e, u = (np.float32(x).astype(np.float64) for x in (e32, u32))
            rows = innov_rows(e, u, config, None if ft32 is None else np.float32(ft32).astype(np.float64))
        offline = compare_offline(dec, res, conf, rows)
    return HilRun(st, dec, offline, sim_run, config, bus, mode, list(faults), log_path, e32, u32, ft32)
