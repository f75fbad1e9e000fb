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


# The slow tests (marker `slow`, tests/python/pytest.ini): what `make check`'s quick loop leaves
# to `make test`. Picked by `pytest --durations=0` (2026-12-25, 2-core EPYC guest, load 8-20):
# every test of 4 s or more (or whose fixture is: a tune, the Eigen oracle's build, the d2c
# systems), and the HIL fault runs. By module, then test function (every parameter of it).
SLOW = {
    "test_docs.py": {"test_experiment_md_false_alarms_per_hour_are_what_the_tool_prints",
                     "test_experiment_md_detectability_is_what_the_tool_prints",
                     "test_experiment_md_results_table_is_what_tvid_tune_prints",
                     "test_every_experiment_md_table_is_what_tvid_tune_prints",
                     "test_estimators_md_holds_what_tvid_identify_eval_prints",
                     "test_innovation_md_holds_what_the_study_prints",
                     "test_participants_md_calibration_is_what_task_spread_prints"},
    "test_pipeline.py": {"test_against_eigen_reference_full_run", "test_eigen_reference_d2c_agrees"},
    "test_d2c.py": {"test_double_round_trip_10000", "test_double_against_40_digit_logm",
                    "test_float_against_logm_10000", "test_logm_oracle_agrees_with_cont2discrete"},
    "test_experiment.py": {"test_cli_tune_small", "test_report_builds_from_small_cohort",
                           "test_fast_path_agreement_under_numpy_dispatch_variations",
                           "test_cli_tune_reports_regenerate_the_test_cohort",
                           "test_worst_case_objective_and_leave_one_model_out",
                           "test_tuning_is_reproducible_and_agrees_with_c"},
    "test_executor.py": {"test_tune_on_dask_cluster_matches_local_run"},
    "test_dispatch.py": {"test_results_do_not_depend_on_the_vector_extensions"},
    "test_packaging.py": {"test_wheel_builds_without_cxx_and_runs_in_a_clean_venv"},
    "test_cli.py": {"test_bench_quick_agrees_with_padasip_and_numpy", "test_demo_writes_png_and_prints_summary",
                    "test_console_script_subprocess"},
    "test_sigma.py": {"test_jacobian_against_scipy_logm",
                      "test_sigma_under_predicts_with_the_simulators_remnant"},
    "test_hil_faults.py": "*",
    "test_lab_browser.py": "*",         # one full 87 s run in chromium
    "test_hil_pipe.py": {"test_bench_prints_latency_and_throughput"},
    "test_hil_innov.py": {"test_cli_hil_reports_the_innovation_and_monitor_shows_it"},   # 5.6 s
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        slow = SLOW.get(item.path.name, ())
        if slow == "*" or getattr(item, "originalname", item.name) in slow:
            item.add_marker(pytest.mark.slow)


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

