# SPDX-License-Identifier: MIT
"""The same results whatever vector code numpy dispatches to: the fingerprint of the simulator
and its users (dispatch_fingerprint.py: every pinned option, the cohorts, libtvid's estimates, a
small ``tvid tune``) with numpy's dispatch as found, with the AVX-512 targets switched off, and
with every target above the baseline (AVX2 too) switched off (``NPY_DISABLE_CPU_FEATURES``, read
when numpy is imported, hence subprocesses).

This cannot reach AVX-512 code on a CPU without it; there test_sim_numerics.py's guards carry
the argument (no vectorised transcendental function or reduction feeds a result)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy._core._multiarray_umath as mu
import pytest

HERE = Path(__file__).resolve().parent
FOUND = [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]


def _variants():
    avx512 = [f for f in FOUND if f != "X86_V3"]          # X86_V4 and the AVX512_* targets
    out = {"as found": []}
    if avx512:
        out["AVX-512 off"] = avx512
    if "X86_V3" in FOUND:
        out["AVX2 and above off"] = FOUND
    return out


def _fingerprint(tmp_path: Path, disabled):
    env = dict(os.environ)
    env.pop("NPY_DISABLE_CPU_FEATURES", None)
    if disabled:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(disabled)
    out = tmp_path / ("_".join(disabled) or "found")
    proc = subprocess.run([sys.executable, str(HERE / "dispatch_fingerprint.py"), str(out)],
                          env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.usefixtures("locked")
def test_results_do_not_depend_on_the_vector_extensions(tmp_path):
    variants = _variants()
    if len(variants) == 1:
        pytest.skip(f"numpy finds no dispatch target above its baseline on this CPU "
                    f"({mu.__cpu_baseline__[-1]}): there is no vector code to switch off")
    prints = {name: _fingerprint(tmp_path, dis) for name, dis in variants.items()}
    for name, dis in variants.items():                   # the switch took effect
        assert not set(dis) & set(prints[name].pop("features_on")), name
    base = prints.pop("as found")
    assert len(base["runs"]) >= 30 and base["estimates"]
    for name, fp in prints.items():
        assert fp == base, f"results differ with {name}: " + ", ".join(
            k for k in base if fp[k] != base[k])
