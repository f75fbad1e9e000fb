# SPDX-License-Identifier: MIT
"""The libtvid bus protocol on the host side, driven by the committed DBC (protocol/tvid.dbc).

CANaerospace v1.7 general message format on classic CAN, 11-bit identifiers, 8 data bytes:
node-id, data type, service code, message code (rolling per-sample counter 0..255), 4-byte
big-endian payload. The DBC is the single source of truth: identifiers, node-ids and data types
are read from it (cantools); the per-frame fast paths below (``struct``) are checked against
cantools' own encoder/decoder by the tests.

    proto = Protocol()                         # protocol/tvid.dbc, id base 200
    fe, fu = proto.sample_frames(code, e, u)   # two 8-byte payloads
    fft = proto.ft_frame(code, ft)             # the optional PlantFt payload (tvid-fw --ft)
    out = proto.decode_output(msg.arbitration_id, msg.data)   # Output or None

Outputs of one processed sample (a burst, all with the sample's message code): ``AscKe``,
``AscKedot``, ``AscZetaNm``, ``AscOmegaNm`` (FLOAT), [the four ``AscSigma*`` of ``tvid-fw --sigma``],
[``AscInnovation`` (FLOAT, the statistic T) and ``AscVerdict`` (UCHAR4) of ``tvid-fw --innov-dir``],
``AscDetection`` and ``AscHealth`` (UCHAR4).
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np

__all__ = ["REPO_ROOT", "DBC_PATH", "DATA_FLOAT", "DATA_UCHAR4", "FLOAT_OUTPUTS", "OUTPUT_MESSAGES", "SIGMA_OUTPUTS",
           "INNOV_OUTPUTS", "SOURCE_INNOV", "SOURCE_NONE",
           "Output", "Protocol", "HealthCounts", "HEALTH_COUNTERS", "find_dbc", "load_dbc", "float_bits",
           "to_wire_bits"]

REPO_ROOT = Path(__file__).resolve().parents[3]
DBC_PATH = REPO_ROOT / "protocol" / "tvid.dbc"
DATA_FLOAT = 2
DATA_UCHAR4 = 16
E_MESSAGE, U_MESSAGE, FT_MESSAGE = "PlantE", "PlantU", "PlantFt"
# output message -> the name used on the host (tvid.RunResult attribute)
FLOAT_OUTPUTS = {"AscKe": "Ke", "AscKedot": "Kedot", "AscZetaNm": "zeta", "AscOmegaNm": "omega"}
OUTPUT_MESSAGES = ("AscKe", "AscKedot", "AscZetaNm", "AscOmegaNm", "AscDetection", "AscHealth")
# the optional sigma frames (tvid-fw --sigma), sent after AscOmegaNm, before AscDetection
SIGMA_OUTPUTS = {"AscSigmaKe": "sigma_Ke", "AscSigmaKedot": "sigma_Kedot", "AscSigmaZetaNm": "sigma_zeta",
                 "AscSigmaOmegaNm": "sigma_omega"}
# the optional innovation frames (tvid-fw --innov-dir), sent after the parameters (and sigmas),
# before AscDetection: the statistic T (FLOAT) and the verdict frame (UCHAR4)
INNOV_OUTPUTS = {"AscInnovation": "innov_stat", "AscVerdict": "verdict"}
# AscVerdict's VerdictSource codes beside the detector indices 0..7 (the DBC's value table)
SOURCE_INNOV, SOURCE_NONE = 0x80, 0xFF
# the three rolling 8-bit counters of AscHealth (bytes 5, 6, 7), as the host names them
HEALTH_COUNTERS = ("rejected", "lost", "duplicates")

_HDR = struct.Struct(">BBBB")
_FLOAT_FRAME = struct.Struct(">BBBBf")
_U32 = struct.Struct(">I")


def find_dbc(path: Optional[os.PathLike] = None) -> Path:
    """``path``, else ``$TVID_DBC``, else ``<repo>/protocol/tvid.dbc``."""
    p = Path(path) if path else Path(os.environ.get("TVID_DBC") or DBC_PATH)
    if not p.is_file():
        raise FileNotFoundError(f"DBC file not found: {p}")
    return p


def load_dbc(path: Optional[os.PathLike] = None):
    import cantools
    return cantools.database.load_file(str(find_dbc(path)))


def float_bits(x) -> np.ndarray:
    """The IEEE single bit patterns of ``np.float32(x)`` (uint32), for bitwise comparison."""
    return np.asarray(x, dtype=np.float64).astype(np.float32).view(np.uint32)


@dataclass(frozen=True)
class Output:
    """One decoded output frame. ``value`` is the float (FLOAT frames) or None; ``bits`` the
    raw 32-bit payload; ``kind`` the host name: Ke, Kedot, zeta, omega, detection, health (and
    sigma_Ke .. sigma_omega, innov_stat, verdict of the optional frames)."""
    kind: str
    node: int
    dtype: int
    service: int
    code: int
    bits: int
    value: Optional[float]


class Protocol:
    """Identifiers and layouts from the DBC; fast encode/decode of the tvid frames.

    ``id_base`` shifts every identifier like ``tvid-fw --id-base`` does (the DBC is written
    for base 200). Node-ids default to the DBC's ``NodeId`` node attributes.
    """

    def __init__(self, dbc: Optional[os.PathLike] = None, id_base: int = 200,
                 plant_node: Optional[int] = None, sc_node: Optional[int] = None):
        self.db = load_dbc(dbc)
        self.dbc_path = find_dbc(dbc)
        msgs = {m.name: m for m in self.db.messages}
        missing = [n for n in (E_MESSAGE, U_MESSAGE, FT_MESSAGE) + OUTPUT_MESSAGES + tuple(SIGMA_OUTPUTS)
                   + tuple(INNOV_OUTPUTS) if n not in msgs]
        if missing:
            raise ValueError(f"{self.dbc_path}: messages missing: {', '.join(missing)}")
        self.base_dbc = min(m.frame_id for m in self.db.messages)
        self.id_base = int(id_base)
        shift = self.id_base - self.base_dbc
        self.messages = msgs
        self.ids: Dict[str, int] = {n: m.frame_id + shift for n, m in msgs.items()}
        self.names: Dict[int, str] = {i: n for n, i in self.ids.items()}
        self.e_id, self.u_id, self.ft_id = self.ids[E_MESSAGE], self.ids[U_MESSAGE], self.ids[FT_MESSAGE]
        self.output_ids = tuple(self.ids[n] for n in OUTPUT_MESSAGES)
        self.kinds: Dict[int, str] = {self.ids[n]: FLOAT_OUTPUTS.get(n, n[3:].lower())
                                      for n in OUTPUT_MESSAGES}
        self.kinds.update({self.ids[n]: k for n, k in SIGMA_OUTPUTS.items()})
        self.kinds.update({self.ids[n]: k for n, k in INNOV_OUTPUTS.items()})
        # every output identifier, the optional ones too (what a monitor's kernel filter passes)
        self.all_output_ids = tuple(sorted(self.kinds))
        nodes = {n.name: n for n in self.db.nodes}

        def node_id(name: str, default: int) -> int:
            n = nodes.get(name)
            if n is not None and "NodeId" in n.dbc.attributes:
                return int(n.dbc.attributes["NodeId"].value)
            return default
        self.plant_node = node_id("Plant", 10) if plant_node is None else int(plant_node)
        self.sc_node = node_id("SupportComputer", 20) if sc_node is None else int(sc_node)
        self.dtypes = {}
        for n, m in msgs.items():
            a = m.dbc.attributes.get("CANaerospaceDataType") if m.dbc else None
            self.dtypes[n] = int(a.value) if a is not None else DATA_FLOAT
        self.cycle_time_ms = {n: (m.cycle_time or 0) for n, m in msgs.items()}
        state = msgs["AscHealth"].get_signal_by_name("State")
        # the estimator states by value, from the DBC's value table (VAL_ 215 State ...)
        self.health_states: Dict[int, str] = {int(v): str(name) for v, name in (state.choices or {}).items()}
        source = msgs["AscVerdict"].get_signal_by_name("VerdictSource")
        # the verdict's sources by code (VAL_ 221 VerdictSource ...: Detector0.., Innovation, None)
        self.verdict_sources: Dict[int, str] = {int(v): str(name) for v, name in (source.choices or {}).items()}

    # --- inputs ----------------------------------------------------------------------------

    def input_payload(self, value: float, code: int, node: Optional[int] = None,
                      dtype: int = DATA_FLOAT, service: int = 0) -> bytes:
        """8 data bytes of an e, u or ft frame; ``value`` is rounded to IEEE single."""
        return _FLOAT_FRAME.pack(self.plant_node if node is None else node, dtype, service,
                                 code & 0xFF, value)

    def sample_frames(self, code: int, e: float, u: float) -> Tuple[bytes, bytes]:
        """Payloads of the e and u frames of one sample (ids ``e_id``, ``u_id``)."""
        n, c = self.plant_node, code & 0xFF
        return _FLOAT_FRAME.pack(n, DATA_FLOAT, 0, c, e), _FLOAT_FRAME.pack(n, DATA_FLOAT, 0, c, u)

    def ft_frame(self, code: int, ft: float) -> bytes:
        """Payload of the PlantFt frame of one sample (id ``ft_id``): the forcing function, read
        by a firmware started with ``--ft`` (foreign traffic to one without it)."""
        return _FLOAT_FRAME.pack(self.plant_node, DATA_FLOAT, 0, code & 0xFF, ft)

    # --- outputs ---------------------------------------------------------------------------

    def decode_output(self, arbitration_id: int, data: bytes) -> Optional[Output]:
        """Decode one output frame (fast path); None when it is not a tvid output frame of the
        right length."""
        kind = self.kinds.get(arbitration_id)
        if kind is None or len(data) != 8:
            return None
        node, dtype, service, code = _HDR.unpack_from(data, 0)
        bits = _U32.unpack_from(data, 4)[0]
        value = struct.unpack_from(">f", data, 4)[0] if dtype == DATA_FLOAT else None
        return Output(kind, node, dtype, service, code, bits, value)

    def decode(self, arbitration_id: int, data: bytes, decode_choices: bool = False) -> dict:
        """cantools' decoding of any frame of the DBC (the oracle for the fast paths)."""
        name = self.names[arbitration_id]
        return self.messages[name].decode(bytes(data), decode_choices=decode_choices)

    @staticmethod
    def detection_fields(bits: int) -> dict:
        """Fields of an AscDetection payload (bytes 4..7 as one big-endian uint32): the three
        per-detector bytes, byte 7 whole (``flags``) and its bits by name."""
        b4, b5, b6, b7 = (bits >> 24) & 0xFF, (bits >> 16) & 0xFF, (bits >> 8) & 0xFF, bits & 0xFF
        return {"raw": b4, "confirmed": b5, "band_valid": b6, "flags": b7, "ct_valid": b7 & 1,
                "gains_valid": (b7 >> 1) & 1, "nm_valid": (b7 >> 2) & 1, "estimating": (b7 >> 3) & 1,
                "stale": (b7 >> 4) & 1, "bridged": (b7 >> 5) & 1, "input_rejected": (b7 >> 6) & 1,
                "converging": (b7 >> 7) & 1}

    @staticmethod
    def health_fields(bits: int) -> dict:
        """Fields of an AscHealth payload: state and the three rolling 8-bit counters."""
        return {"state": (bits >> 24) & 0xFF, "rejected": (bits >> 16) & 0xFF,
                "lost": (bits >> 8) & 0xFF, "duplicates": bits & 0xFF}

    @staticmethod
    def verdict_fields(bits: int) -> dict:
        """Fields of an AscVerdict payload (bytes 4..7 as one big-endian uint32): the innovation
        detector's bits (byte 4), the direction that gave T (5), the verdict's source (6) and its
        flags (7), each bit by name."""
        b4, b5, b6, b7 = (bits >> 24) & 0xFF, (bits >> 16) & 0xFF, (bits >> 8) & 0xFF, bits & 0xFF
        return {"innov": b4, "innov_valid": b4 & 1, "innov_raw": (b4 >> 1) & 1, "innov_confirmed": (b4 >> 2) & 1,
                "innov_confirmed_now": (b4 >> 3) & 1, "direction": b5, "source": b6, "flags": b7,
                "detected": b7 & 1, "detected_now": (b7 >> 1) & 1, "retrieved": (b7 >> 2) & 1}

    def source_name(self, source: Optional[int], detectors=()) -> str:
        """The verdict's source by name: a detector's (``detectors``: their names in bank order),
        else the DBC's value table ("Detector1", "Innovation", "None"); "-" for None."""
        if source is None:
            return "-"
        s = int(source)
        if s < len(detectors):
            return str(detectors[s])
        return self.verdict_sources.get(s, str(s))

    def state_name(self, state: Optional[int]) -> str:
        """The DBC's name of a health state value ("-" for None, the number if unnamed)."""
        if state is None:
            return "-"
        return self.health_states.get(int(state), str(state))

    def bus_load(self, bitrate: float = 1e6, rate_hz: float = 100.0, ft: bool = False, sigma: bool = False,
                 innov: bool = False) -> float:
        """Worst-case fraction of ``bitrate`` used by the 8 frames of one sample at ``rate_hz``
        (one more with ``ft``: PlantFt; 4 more with ``sigma``, 2 more with ``innov``; classic
        CAN, 11-bit id, 8 bytes: 111 bits + worst-case stuffing = 135 bits/frame)."""
        n = ((3 if ft else 2) + len(OUTPUT_MESSAGES) + (len(SIGMA_OUTPUTS) if sigma else 0)
             + (len(INNOV_OUTPUTS) if innov else 0))
        return n * 135.0 * rate_hz / bitrate


class HealthCounts:
    """Exact counts recovered from the rolling 8-bit counters of the health frames.

    Between two consecutive health frames no counter advances by more than 255
    (protocol/README.md), so summing ``(new - old) mod 256`` over every health frame gives the
    exact counts. ``update(bits)`` takes one AscHealth payload (bytes 4..7 as a big-endian
    uint32); :meth:`restart` starts a new firmware lifetime (its counters start from 0 again;
    the totals go on). ``totals``: ``rejected``, ``lost``, ``duplicates`` (duplicate + late).
    """

    def __init__(self):
        self.totals: Dict[str, int] = dict.fromkeys(HEALTH_COUNTERS, 0)
        self.state: Optional[int] = None
        self._last = (0, 0, 0)

    def update(self, bits: int) -> dict:
        """Account for one health payload; returns its fields (:meth:`Protocol.health_fields`)."""
        h = Protocol.health_fields(bits)
        cur = tuple(h[k] for k in HEALTH_COUNTERS)
        for key, a, b in zip(HEALTH_COUNTERS, self._last, cur):
            self.totals[key] += (b - a) & 0xFF
        self._last = cur
        self.state = h["state"]
        return h

    def restart(self) -> None:
        self._last = (0, 0, 0)


# --- what goes on the wire for a double result -----------------------------------------------

_FLT_MAX = float(np.finfo(np.float32).max)


def to_wire_bits(x) -> np.ndarray:
    """What tvid-fw puts on the wire for double results, as uint32 IEEE single bit patterns:
    float32 round-to-nearest, +-FLT_MAX beyond the float range, 0 for NaN (protocol/README.md)."""
    x = np.asarray(x, dtype=np.float64)
    x = np.where(np.isnan(x), 0.0, np.clip(x, -_FLT_MAX, _FLT_MAX))
    return x.astype(np.float32).view(np.uint32)
