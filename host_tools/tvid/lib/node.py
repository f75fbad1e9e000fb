# SPDX-License-Identifier: MIT
"""The support computer's bus node, ``tvid_node`` (libtvid/include/tvid/tvid_node.h), through cffi.

This is not a model of the firmware: it is the firmware's own C code. ``tvid-fw`` is a port
(pipe or SocketCAN) plus ``main`` around exactly this ``tvid_node``; here the same code runs in
the host process, so feeding it the frames the firmware receives gives, frame for frame, the
frames the firmware sends and its exact counters.

    node = Node(Config(), reorder=2)
    out = node.rx(0x0C8, payload, t_us)        # [(arbitration_id, payload), ...] it emits
    out += node.finish()                       # end of input (tvid-fw calls it at EOF / stop)
    node.counters["lost"]

A port may keep frames from the node (the SocketCAN port's kernel filter passes only the two
standard input identifiers): that is the caller's business, not the node's.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

from tvid.lib.backend import backend
from tvid.lib.pipeline import Config, TvidError, c_config, status_name

__all__ = ["Node", "COUNTER_NAMES"]

# the exact counters of tvid_node_counters_t, in the header's order
COUNTER_NAMES: Tuple[str, ...] = tuple(name for name, _ in backend("double")[0].typeof("tvid_node_counters_t").fields)


class Node:
    """One ``tvid_node_t`` instance: frames in, the frames it emits and its counters out.

    :param config: the pipeline configuration (``tvid.Config``; tvid-fw gets the same through
        :func:`tvid.bus.firmware.fw_args_from_config`).
    :param reorder, max_hold, gap_timeout_us: the receive policy (``tvid-fw --reorder``,
        ``--max-hold``, ``--gap-timeout`` in microseconds; 0 disables the timeout).
    :param id_base, plant_node, node_id: ``None`` keeps the node's defaults (200, 10, 20).
    :param ft: expect PlantFt (``tvid-fw --ft``): a sample needs e, u and ft, and ft reaches
        the pipeline; off (the default), PlantFt frames are foreign.
    :param precision: "double" (what tvid-fw runs) or "float".
    """

    def __init__(self, config: Optional[Config] = None, *, reorder: int = 0, max_hold: int = 2,
                 gap_timeout_us: int = 1_000_000, id_base: Optional[int] = None,
                 plant_node: Optional[int] = None, node_id: Optional[int] = None,
                 ft: bool = False, precision: str = "double"):
        self._ffi, self._lib = ffi, lib = backend(precision)
        cfg = ffi.new("tvid_node_config_t *")
        lib.tvid_node_config_default(cfg)
        if id_base is not None:
            cfg.id_base = int(id_base)
        if plant_node is not None:
            cfg.plant_node = int(plant_node)
        if node_id is not None:
            cfg.node_id = int(node_id)
        cfg.reorder = int(reorder)
        cfg.max_hold = int(max_hold)
        cfg.gap_timeout_us = int(gap_timeout_us)
        cfg.ft = bool(ft)
        cfg.pipeline = c_config(config if config is not None else Config(), precision)[0]
        self._pn = ffi.new("tvid_py_node_t *")
        s = lib.tvid_py_node_init(self._pn, cfg)
        if s != lib.TVID_OK:
            raise TvidError(s, "invalid node configuration", status_name(s, precision))
        self._frame = ffi.new("tvid_can_frame_t[1]")
        self._t = ffi.new("uint64_t[1]")
        self._counters = lib.tvid_node_counters(ffi.addressof(self._pn, "node"))
        self._ext, self._rtr = int(lib.TVID_CAN_FLAG_EXT), int(lib.TVID_CAN_FLAG_RTR)
        self.id_base, self.plant_node, self.node_id = int(cfg.id_base), int(cfg.plant_node), int(cfg.node_id)
        self.ft = bool(cfg.ft)

    def _take(self) -> List[Tuple[int, bytes]]:
        pn = self._pn
        n = pn.n_out
        if pn.dropped:
            raise RuntimeError(f"tvid_py_node_t out-buffer overflowed ({pn.dropped} frames dropped)")
        buf = self._ffi.buffer
        out = [(int(f.id), bytes(buf(f.data, f.len))) for f in (pn.out[i] for i in range(n))]
        pn.n_out = 0
        return out

    def rx(self, arbitration_id: int, data: bytes, t_us: int, extended: bool = False,
           remote: bool = False) -> List[Tuple[int, bytes]]:
        """``tvid_node_rx``: one received frame at ``t_us`` microseconds; returns the frames
        the node emits in response (``(arbitration_id, payload)``, in order)."""
        f = self._frame[0]
        f.id = int(arbitration_id) | (self._ext if extended else 0) | (self._rtr if remote else 0)
        d = bytes(data)
        f.len = len(d)
        self._ffi.memmove(f.data, d[:8], min(len(d), 8))
        self._t[0] = int(t_us)
        self._lib.tvid_py_node_rx(self._pn, self._frame, self._t, 1)
        return self._take()

    def finish(self) -> List[Tuple[int, bytes]]:
        """``tvid_node_finish``: end of input; the complete samples still waiting behind a
        missing one are processed in code order, the missing ones counted lost. Returns the
        frames emitted (none with a reorder window of 0)."""
        self._lib.tvid_py_node_finish(self._pn)
        return self._take()

    @property
    def counters(self) -> Dict[str, int]:
        """The node's exact counters (``tvid_node_counters``), a snapshot."""
        c = self._counters
        return {k: int(getattr(c, k)) for k in COUNTER_NAMES}

    @property
    def stale(self) -> bool:
        """``tvid_node_stale``: the estimator is paused after a gap (outputs flagged Stale)."""
        return bool(self._lib.tvid_node_stale(self._ffi.addressof(self._pn, "node")))
