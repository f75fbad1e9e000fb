# SPDX-License-Identifier: MIT
"""What each socket may send, checked before anything acts on it.

The participant's socket carries input only: the stick, the "I noticed a change" press, the
input device, the page's timing; nothing on it can start, stop or change a run. The
experimenter's carries the protocol commands. A message that is not one of these exactly (too
long, not JSON, not an object, an unknown type, a missing or extra field, a non-finite number,
a stick beyond [-1, 1]) raises :class:`MessageError` whose ``reason`` is a short key the session
counts and whose text says what was wrong. A frame beyond 4 x MAX_BYTES never gets here: the
server (uvicorn's ``ws_max_size``) closes that socket (1009), which ends a run like a closed tab.
"""
from __future__ import annotations

import json
import math
from typing import Any, Dict, Sequence

__all__ = ["MessageError", "MAX_BYTES", "MAX_TIMES", "parse_participant", "parse_experimenter"]

MAX_BYTES = 8192        # longest accepted message: a timing report of MAX_TIMES values fits
MAX_TIMES = 256         # values per timing list (the page reports about once a second)
MAX_MS = 60000.0        # largest frame time or delay a page may report [ms]


class MessageError(ValueError):
    def __init__(self, reason: str, text: str):
        super().__init__(text)
        self.reason = reason


def _load(raw) -> Dict[str, Any]:
    if isinstance(raw, (bytes, bytearray)):
        raise MessageError("binary", "binary messages are not accepted: send JSON text")
    if len(raw) > MAX_BYTES:
        raise MessageError("oversized", f"message of {len(raw)} characters, the limit is {MAX_BYTES}")
    try:
        msg = json.loads(raw, parse_constant=lambda c: float(c))   # NaN/Infinity: caught below
    except (ValueError, RecursionError) as exc:
        raise MessageError("malformed", f"not JSON: {exc}") from None
    if not isinstance(msg, dict):
        raise MessageError("malformed", f"expected a JSON object, got {type(msg).__name__}")
    if not isinstance(msg.get("type"), str):
        raise MessageError("malformed", "the message has no string field 'type'")
    return msg


def _number(msg: dict, key: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    v = msg.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise MessageError("malformed", f"{msg['type']}: field '{key}' must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise MessageError("non_finite", f"{msg['type']}: field '{key}' is {v!r}: finite numbers only")
    if not lo <= v <= hi:
        raise MessageError("out_of_range", f"{msg['type']}: field '{key}' = {v:g} is outside [{lo:g}, {hi:g}]")
    return v


def _fields(msg: dict, allowed: Sequence[str]) -> None:
    extra = sorted(set(msg) - set(allowed) - {"type"})
    if extra:
        raise MessageError("malformed", f"{msg['type']}: unknown field(s) {', '.join(extra)}")


def _times(msg: dict, key: str) -> list:
    v = msg.get(key)
    if not isinstance(v, list) or len(v) > MAX_TIMES:
        raise MessageError("malformed", f"timing: '{key}' must be a list of at most {MAX_TIMES} numbers")
    return [_number({"type": "timing", key: x}, key, 0.0, MAX_MS) for x in v]


def parse_participant(raw) -> Dict[str, Any]:
    """One participant message as a checked dict: ``stick`` (x in [-1, 1], seq, client time t
    [ms]), ``press`` (t), ``device`` (kind "mouse" | "gamepad", id), ``timing`` (frames,
    delays [ms])."""
    msg = _load(raw)
    kind = msg["type"]
    if kind == "stick":
        _fields(msg, ("x", "seq", "t"))
        return {"type": kind, "x": _number(msg, "x", -1.0, 1.0), "seq": int(_number(msg, "seq", 0, 2 ** 53)),
                "t": _number(msg, "t", 0.0)}
    if kind == "press":
        _fields(msg, ("t",))
        return {"type": kind, "t": _number(msg, "t", 0.0)}
    if kind == "device":
        _fields(msg, ("kind", "id"))
        if msg.get("kind") not in ("mouse", "gamepad"):
            raise MessageError("malformed", f"device: kind must be 'mouse' or 'gamepad', got {msg.get('kind')!r}")
        ident = msg.get("id", "")
        if not isinstance(ident, str) or len(ident) > 200:
            raise MessageError("malformed", "device: id must be a string of at most 200 characters")
        return {"type": kind, "kind": msg["kind"], "id": ident}
    if kind == "timing":
        _fields(msg, ("frames", "delays"))
        return {"type": kind, "frames": _times(msg, "frames"), "delays": _times(msg, "delays")}
    raise MessageError("unknown_type", f"the participant's page may send stick, press, device or "
                                       f"timing messages, not {kind!r}")


def parse_experimenter(raw) -> Dict[str, Any]:
    """One experimenter command: ``start`` (the next run of the plan) or ``abort`` (the current one)."""
    msg = _load(raw)
    if msg["type"] not in ("start", "abort"):
        raise MessageError("unknown_type", f"the experimenter may send start or abort, not {msg['type']!r}")
    _fields(msg, ())
    return {"type": msg["type"]}
