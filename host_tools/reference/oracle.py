# SPDX-License-Identifier: MIT
"""Build and load the Eigen oracle (tvid_ref.cpp) as the cffi module ``tvid_oracle``.

The oracle is a test dependency, not part of the ``tvid`` package: it needs g++ and Eigen,
which the runtime package does not. The tests call :func:`load`, which compiles it once into
a build directory (again only when a source is newer) and imports it from there.

    python host_tools/reference/oracle.py OUT_DIR      # build only, unless up to date
"""
import importlib.util
import sys
from pathlib import Path

import cffi

HERE = Path(__file__).resolve().parent
NAME = "tvid_oracle"
CDEF = """
    int tvid_ref_rls_run(const double *e, const double *u, size_t n, int nk, double lambda,
                         const double theta0[4], double p0, size_t start_sample,
                         double *theta_out);
    int tvid_ref_d2c(const double theta[4], double T, double ct_out[4], double params_out[4]);
"""


def _ffi() -> cffi.FFI:
    ffi = cffi.FFI()
    ffi.cdef(CDEF)
    ffi.set_source(NAME, '#include "tvid_ref.h"', source_extension=".cpp",
                   sources=[str(HERE / "tvid_ref.cpp")],
                   include_dirs=[str(HERE), "/usr/include/eigen3"],
                   extra_compile_args=["-std=c++17", "-O2"], libraries=["stdc++", "m"])
    return ffi


def _built(out_dir: Path):
    found = sorted(out_dir.glob(NAME + ".*.so"))
    return found[0] if found else None


def build(out_dir, force: bool = False) -> Path:
    """Compile the oracle into ``out_dir`` unless an up-to-date build is there; its path."""
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    so = _built(out_dir)
    newest = max(p.stat().st_mtime for p in (HERE / "tvid_ref.cpp", HERE / "tvid_ref.h", Path(__file__)))
    if force or so is None or so.stat().st_mtime < newest:
        so = Path(_ffi().compile(tmpdir=str(out_dir), verbose=False))
    return so


def load(out_dir):
    """The oracle module (``.ffi``, ``.lib``), built into ``out_dir`` if needed."""
    so = build(out_dir)
    spec = importlib.util.spec_from_file_location(NAME, so)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: oracle.py OUT_DIR")
    print(build(sys.argv[1]))
