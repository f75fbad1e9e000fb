#!/bin/sh
# SPDX-License-Identifier: MIT
# valgrind_wrap.sh PROGRAM [ARG...] - ctest's emulator in the valgrind build (tools/valgrind.sh).
# Judges memcheck, not the program's own checks: valgrind computes x87 long double in 64 bits,
# so the tests' long double oracles (test_d2c, test_rls, test_detect) lose the precision they
# compare against; those checks run natively in `make test-c`. Fails on any memcheck error
# (exit 99: invalid access, uninitialised value, definite or indirect leak) and on a crash
# (killed by a signal); a program that only reports failed checks (exit 1) passes with a note.
valgrind --tool=memcheck --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    --track-origins=yes --quiet --suppressions="$(dirname "$0")/valgrind.supp" "$@"
rc=$?
case $rc in
0) exit 0 ;;
99) echo "valgrind_wrap: memcheck reported errors in $1"; exit 1 ;;
1) echo "valgrind_wrap: memcheck clean; $1 reported failed checks (its long double oracles under valgrind)"; exit 0 ;;
*) echo "valgrind_wrap: $1 exited $rc under valgrind"; exit 1 ;;
esac
