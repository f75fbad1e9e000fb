#!/bin/sh
# SPDX-License-Identifier: MIT
# valgrind.sh [BUILD_DIR] - every ctest test program under valgrind memcheck: any error (invalid
# read/write, use of uninitialised values, definite or indirect leak) fails it.
# The build is an ordinary RelWithDebInfo one; ctest runs each test executable through
# CMAKE_CROSSCOMPILING_EMULATOR = tools/valgrind_wrap.sh, which CMake prefixes to add_test()
# commands on executable targets (test scripts such as cmake_package and fw_pipe run as they
# are). See valgrind_wrap.sh for what is judged.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
b=${1:-$root/build-valgrind}
mkdir -p "$b" && b=$(cd "$b" && pwd)
cmake -S "$root" -B "$b" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      "-DCMAKE_CROSSCOMPILING_EMULATOR=$root/tools/valgrind_wrap.sh" >/dev/null
cmake --build "$b" -j2 >/dev/null
ctest --test-dir "$b" --output-on-failure --no-tests=error -j2 -E '^cmake_package$'
# The emulator really was applied (a test run without it would prove nothing).
grep -q valgrind_wrap "$b/tests/c/CTestTestfile.cmake"
