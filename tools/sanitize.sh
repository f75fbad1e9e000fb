#!/bin/sh
# SPDX-License-Identifier: MIT
# sanitize.sh [BUILD_DIR] - the C tests and the pytest suite under AddressSanitizer +
# UndefinedBehaviorSanitizer, no recovery (the first report ends the run with a failure).
#  1. every ctest test (library, firmware_sim tvid-fw; not the package test, which links the installed
#     library into an unsanitized consumer) in a -fsanitize=address,undefined build;
#  2. the pytest suite, but for the tests listed below, against cffi modules built with the same flags
#     (tools/build_sanitized_python.py), libasan preloaded into the venv's Python, and the
#     sanitized tvid-fw of step 1 for the HIL pipe tests.
# Leak detection is on for the C tests and off for Python (the interpreter keeps its
# allocations to exit by design).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
b=${1:-$root/build-asan}
mkdir -p "$b" && b=$(cd "$b" && pwd)
py=${PYTHON:-$root/.venv/bin/python}
san="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
cmake -S "$root" -B "$b" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_FLAGS="$san" -DCMAKE_CXX_FLAGS="$san" \
      -DCMAKE_EXE_LINKER_FLAGS="$san" -DCMAKE_SHARED_LINKER_FLAGS="$san" >/dev/null
cmake --build "$b" -j2 >/dev/null
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=1:strict_string_checks=1 \
    ctest --test-dir "$b" --output-on-failure --no-tests=error -j2 -E '^cmake_package$'

"$py" "$root/tools/build_sanitized_python.py" "$b/python" >/dev/null
# The tests' Eigen oracle, unsanitized (it is the reference, not code under test), where
# test-python builds it; built here first if missing, before libasan is preloaded.
"$py" "$root/host_tools/reference/oracle.py" "$root/build/oracle" >/dev/null
# libasan first in the process; libstdc++ with it, or ASan's __cxa_throw interceptor finds no
# real __cxa_throw when a C++ extension (matplotlib's ft2font) throws.
preload="$(gcc -print-file-name=libasan.so) $(gcc -print-file-name=libstdc++.so)"
# The sanitized copy must be the one imported, not the editable install.
LD_PRELOAD="$preload" ASAN_OPTIONS=detect_leaks=0 PYTHONPATH="$b/python" "$py" -c \
    "import sys, tvid.lib._libtvid_f64 as m; p = m.__file__; print('pytest under ASan+UBSan with', p); sys.exit(0 if p.startswith('$b/python/') else 1)"
cd "$root"
# TVID_BUILD_DIR: the HIL pipe tests run this build's tvid-fw, sanitized as well.
# Left to test-python, because they reach no C entry point the rest of the suite does not:
# the wheel build (it compiles a fresh, unsanitized libtvid), the document check (a whole
# `tvid tune`), the studies' check (their --help), test_experiment (tuning grids over the
# pipelines and detectors test_cli and test_pipeline drive) and test_d2c's accuracy sweeps
# against scipy/mpmath (numerics: the round trips through the same tvid_d2c stay). Together they took 5 of the 7 minutes here.
# Files are left out by path (--ignore); single tests by node id, which is relative to
# tests/python (its pytest.ini is the rootdir): a path-prefixed --deselect matches nothing.
# And the lab's browser test: chromium cannot start with libasan preloaded, and without it the
# page did not connect to the sanitized server within a minute; test_lab.py drives the same live
# pipeline and recording under the sanitizers. And the lab's --realtime bench: its mlockall()
# would lock ASan's shadow memory too, and the kernel kills the process (CI saw -9); the rest
# of test_lab_bus.py runs the same bus path under the sanitizers.
LD_PRELOAD="$preload" ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:abort_on_error=1 PYTHONPATH="$b/python" \
    TVID_BUILD_DIR="$b" TVID_ORACLE_DIR="$root/build/oracle" \
    "$py" -m pytest -q -p no:cacheprovider tests/python \
    --ignore=tests/python/test_packaging.py --ignore=tests/python/test_docs.py \
    --ignore=tests/python/test_studies.py --ignore=tests/python/test_lab_browser.py \
    --ignore=tests/python/test_experiment.py \
    --deselect test_d2c.py::test_float_against_logm_10000 \
    --deselect test_d2c.py::test_double_against_40_digit_logm \
    --deselect test_d2c.py::test_logm_oracle_agrees_with_cont2discrete \
    --deselect test_lab_bus.py::test_bench_over_the_pipe_with_realtime_is_accepted_and_counts
