#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Build the tvid package's cffi modules with AddressSanitizer + UndefinedBehaviorSanitizer.

  build_sanitized_python.py OUT_DIR

Writes OUT_DIR/tvid: host_tools/tvid (its tree of directories, its files symlinked) whose compiled
modules (libtvid in double and float, the simulator's kernels) are built with
-fsanitize=address,undefined -fno-sanitize-recover=all from the same sources and cffi definitions
(tvid/lib/_build.py, tvid/sim/_build.py). With
OUT_DIR first on PYTHONPATH and libasan preloaded, the pytest suite runs against them
(tools/sanitize.sh); the project's editable install is left alone. The tests' Eigen oracle is
not code under test and is not rebuilt here (an Eigen build with ASan took 3 minutes).
"""
import os
import runpy
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HOST = ROOT / "host_tools"
SAN = "-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g"


def main() -> int:
    out = Path(sys.argv[1]).resolve()
    pkg = out / "tvid"
    if pkg.exists():
        shutil.rmtree(pkg)
    # Symlinks to the package's own files (the package finds protocol/ and the repository
    # through Path(__file__).resolve()), next to the sanitized extension modules.
    src = HOST / "tvid"
    for d in [src] + sorted(p for p in src.rglob("*") if p.is_dir() and p.name != "__pycache__"):
        (pkg / d.relative_to(src)).mkdir(parents=True, exist_ok=True)
        for f in sorted(d.iterdir()):
            if f.is_file() and not f.name.endswith(".so"):
                (pkg / f.relative_to(src)).symlink_to(f)
    for var in ("CFLAGS", "CXXFLAGS", "LDFLAGS"):
        os.environ[var] = SAN
    ns = runpy.run_path(str(src / "lib" / "_build.py"))
    # _build.py names its sources relative to setup.py's directory (what setuptools wants);
    # rebuild its FFI objects with absolute paths so that cffi can compile them anywhere.
    g = ns["_libtvid"].__globals__
    g["_rel"] = lambda path: str(Path(path).resolve())
    g["SOURCES"] = [str((HOST / s).resolve()) for s in g["SOURCES"]]
    sim_ffi = runpy.run_path(str(src / "sim" / "_build.py"))["build_ffi"]
    ffis = [("lib", ns["_libtvid"]("tvid.lib._libtvid_f64", use_float=False)),
            ("lib", ns["_libtvid"]("tvid.lib._libtvid_f32", use_float=True)),
            ("sim", sim_ffi(lambda p: str(Path(p).resolve())))]
    with tempfile.TemporaryDirectory() as tmp:
        for sub, ffi in ffis:
            so = Path(ffi.compile(tmpdir=tmp, verbose=False))
            shutil.copy2(so, pkg / sub / so.name)
            print(f"built {pkg / sub / so.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
