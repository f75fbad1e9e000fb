# SPDX-License-Identifier: MIT
"""Shared simulated runs (deterministic seeds), the Eigen oracle, the version lock, the HIL pipe
tests' firmware and clean run; tests/ on sys.path for hil_checks."""
import os
import sys
from pathlib import Path

import pytest

from tvid.sim import plant as sim

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))                       # tests/hil_checks.py
sys.path.insert(0, str(REPO / "host_tools" / "reference"))    # oracle.py


LOCK = REPO / "host_tools" / "constraints.txt"
# The packages whose versions set results: numpy's random streams feed every simulation, and
# scipy's statistics the reports' tests.
RESULT_PACKAGES = ("numpy", "scipy")


def lock_mismatches():
    """'name installed (lock version)' for each result package that differs from the lock."""
    from importlib.metadata import version

    lock = dict(line.split("==", 1) for line in LOCK.read_text().split("\n")
                if "==" in line and not line.startswith("#"))
    return [f"{n} {version(n)} (lock {lock[n]})" for n in RESULT_PACKAGES if version(n) != lock[n]]


@pytest.fixture(scope="session")
def locked():
    """For tests of recorded results (pins, documents' tables): outside the lock they cannot
    hold, so they are skipped with one line saying why; in CI (CI set), where make installs
    the lock, a mismatch fails instead."""
    diffs = lock_mismatches()
    if diffs:
        msg = ("results recorded with host_tools/constraints.txt; this environment has "
               + ", ".join(diffs) + " (make .venv/.installed installs the lock)")
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)


@pytest.fixture(scope="session")
def eigen_oracle():
    """The C++/Eigen reference (host_tools/reference), a test-only module: compiled once into
    $TVID_ORACLE_DIR (default build/oracle) and loaded from there; needs g++ and Eigen."""
    import oracle

    return oracle.load(os.environ.get("TVID_ORACLE_DIR", REPO / "build" / "oracle"))


@pytest.fixture(scope="session")
def tv12f_run():
    """A full 8192-sample TV12F run (81.92 s, no run-in) with remnant 0.15."""
    return sim.simulate(sim.Scenario("TV12F", run_in=0.0, seed=11), sim.PilotParams.default("TV12F"))


@pytest.fixture(scope="session")
def exact_arx_run():
    """A constant pilot whose delay is (nk-1) T: an exact ARX(2,2,28) process."""
    return sim.simulate(sim.Scenario("TI", seed=3), sim.PilotParams.constant(remnant_ratio=0.0))


# --- HIL over the pipe bus (test_hil_pipe.py, test_hil_faults.py) ------------------------------

DBC = REPO / "protocol" / "tvid.dbc"


@pytest.fixture(scope="session")
def fw() -> str:
    from tvid.bus.firmware import find_firmware

    try:
        return str(find_firmware())
    except FileNotFoundError as exc:
        pytest.fail(f"tvid-fw is not built: {exc}")


@pytest.fixture(scope="session")
def proto():
    from tvid.bus.protocol import Protocol

    assert DBC.is_file(), f"{DBC} missing"
    return Protocol()


@pytest.fixture(scope="session")
def clean_tv12f(fw):
    """A fault-free full TV12F run and its offline reference (shared by the HIL pipe and fault tests)."""
    from tvid.bus import hil
    from tvid.bus.offline import offline_reference

    h = hil.run("pipe", condition="TV12F", seed=1, fw=fw)
    res, conf = offline_reference(h.e32, h.u32)
    return h, res, conf

