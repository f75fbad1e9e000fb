#!/bin/sh
# SPDX-License-Identifier: MIT
# fuzz.sh [SECONDS] [BUILD_DIR] - build the libFuzzer harnesses (fuzz/, clang, ASan + UBSan)
# and run each for SECONDS (default 20; `make fuzz-long` runs longer), two at a time, from the
# committed seed corpus fuzz/corpus/<kind>/ (read only: new inputs go to BUILD_DIR/corpus).
# Fails when any harness finds a crash, an invariant violation, a leak or a timeout; the input
# is then in BUILD_DIR/artifacts/. Prints runs, executions per second, coverage and corpus size.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
t=${1:-20}
b=${2:-$root/build-fuzz}
mkdir -p "$b" && b=$(cd "$b" && pwd)
cmake -S "$root/fuzz" -B "$b" -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$b" -j2 >/dev/null
mkdir -p "$b/artifacts" "$b/logs"
harnesses="fuzz_pipeline_f64 fuzz_pipeline_f32 fuzz_run_f64 fuzz_run_f32 fuzz_detector_f64 fuzz_detector_f32 fuzz_d2c_f64 fuzz_d2c_f32 fuzz_innov_f64 fuzz_innov_f32"
[ -x "$b/fuzz_can" ] && harnesses="$harnesses fuzz_can"
[ -x "$b/fuzz_node_f64" ] && harnesses="$harnesses fuzz_node_f64 fuzz_node_f32"
run() {
    h=$1
    kind=$(echo "$h" | sed -e 's/^fuzz_//' -e 's/_f[36][24]$//')
    mkdir -p "$b/corpus/$h"
    "$b/$h" -max_total_time="$t" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$b/artifacts/$h-" "$b/corpus/$h" "$root/fuzz/corpus/$kind" >"$b/logs/$h.log" 2>&1
}
status=0
set -- $harnesses
while [ $# -gt 0 ]; do
    run "$1" & p1=$!
    p2=""
    if [ $# -gt 1 ]; then run "$2" & p2=$!; fi
    wait $p1 || status=1
    if [ -n "$p2" ]; then wait $p2 || status=1; shift; fi
    shift
done
printf '%-20s %12s %10s %8s %8s %s\n' harness runs exec/s cov corpus result
for h in $harnesses; do
    log="$b/logs/$h.log"
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    eps=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
    cov=$(grep -E '(DONE|pulse|NEW|REDUCE) +cov:' "$log" | tail -1 | sed -n 's/.*cov: \([0-9]*\).*/\1/p')
    corp=$(grep -E 'corp: ' "$log" | tail -1 | sed -n 's/.*corp: \([0-9]*\/[0-9A-Za-z]*\).*/\1/p')
    if grep -qE 'ERROR: libFuzzer|invariant violated|SUMMARY: (Address|UndefinedBehavior)Sanitizer' "$log"; then
        res="FAILED (see $log)"; status=1
    else
        res=ok
    fi
    printf '%-20s %12s %10s %8s %8s %s %s\n' "$h" "${runs:-?}" "${eps:-?}" "${cov:-?}" "${corp:-?}" "$res" \
        "$(grep -h 'fuzz_pipeline:' "$log" | tail -1)"
done
[ $status -eq 0 ] && echo "fuzz: $(echo $harnesses | wc -w) harnesses, ${t} s each, no failure"
exit $status
