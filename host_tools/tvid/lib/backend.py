# SPDX-License-Identifier: MIT
"""The two compiled builds of libtvid, by precision ("double", "float").

Each is checked once, on import, against the objects it was linked with: libtvid's
``tvid_real_size()`` must be the ``sizeof(tvid_real_t)`` of the module's own interface. A
module linked with the other precision's objects corrupts memory at its first struct
(host_tools/setup.py says how that happened), so it is refused with the remedy instead.
"""
from __future__ import annotations

from tvid.lib import _libtvid_f32, _libtvid_f64

__all__ = ["backend", "PRECISIONS"]

_MODULES = {"double": _libtvid_f64, "float": _libtvid_f32}
PRECISIONS = tuple(_MODULES)

for _name, _mod in _MODULES.items():
    _linked, _declared = _mod.lib.tvid_real_size(), _mod.ffi.sizeof("tvid_real_t")
    if _linked != _declared:
        raise ImportError(f"tvid.lib: the {_name} module was linked with libtvid objects for "
                          f"{_linked}-byte reals, its interface is for {_declared}-byte ones: "
                          "rebuild it (make .venv/.installed, or pip install ./host_tools)")


def backend(precision: str):
    """(ffi, lib) of the build in ``precision``; ValueError for anything else."""
    try:
        mod = _MODULES[precision]
    except KeyError:
        raise ValueError(f"precision must be 'double' or 'float', not {precision!r}") from None
    return mod.ffi, mod.lib
