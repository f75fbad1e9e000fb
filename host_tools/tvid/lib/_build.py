# SPDX-License-Identifier: MIT
"""cffi (API mode) builders: libtvid in double and in float.

Used by setup.py through ``cffi_modules``; the C sources are compiled straight
into the extension modules, so the Python package needs no installed libtvid.
"""
from pathlib import Path

import cffi

import os

HERE = Path(__file__).resolve().parent
SETUP_DIR = HERE.parents[1]      # setuptools wants sources relative to setup.py
LIBTVID = SETUP_DIR.parent / "libtvid"


def _rel(path: Path) -> str:
    return os.path.relpath(path, SETUP_DIR)


SOURCES = sorted(_rel(p) for p in (LIBTVID / "src").glob("*.c"))

# The binding's own C (tvid_py.c: loops over stored traces, the bus node's out-buffer), compiled
# with libtvid's sources into each module; the pipeline's batch form is libtvid's tvid_pipeline_run.
BINDING = HERE / "tvid_py.c"


def _libtvid(module, use_float):
    ffi = cffi.FFI()
    ffi.cdef((HERE / "_cdef.h").read_text())
    ffi.set_source(
        module,
        '#include "tvid_py.h"',
        sources=SOURCES + [_rel(BINDING)],
        include_dirs=[str(LIBTVID / "include"), str(HERE)],
        define_macros=[("TVID_REAL_FLOAT", "1" if use_float else "0")],
        extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra"],
        libraries=["m"],
    )
    return ffi


ffi_f64 = _libtvid("tvid.lib._libtvid_f64", use_float=False)
ffi_f32 = _libtvid("tvid.lib._libtvid_f32", use_float=True)
