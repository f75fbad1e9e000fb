#!/bin/sh
# SPDX-License-Identifier: MIT
# ctest fw_signal: tvid-fw --bus pipe in lock-step on an open stdin; one sample must give
# its 6 output lines at once (before stdin ends), and SIGTERM / SIGINT must stop it
# cleanly (exit 0) with the final counters on stderr. Every wait is bounded.
# Usage: test_signal.sh <tvid-fw> <scratch dir>
set -u
fw=$1
dir=$2
mkdir -p "$dir" || exit 1
for sig in TERM INT; do
    fifo="$dir/in.$sig"
    rm -f "$fifo" "$dir/out.$sig" "$dir/err.$sig"
    mkfifo "$fifo" || exit 1
    "$fw" --bus pipe <"$fifo" >"$dir/out.$sig" 2>"$dir/err.$sig" &
    pid=$!
    exec 3>"$fifo" # keep stdin open: tvid-fw must not see the end of its input
    printf '(1700000000.000000) vcan0 0C8#0A0200003F800000\n(1700000000.000000) vcan0 0C9#0A02000000000000\n' >&3
    n=0
    i=0
    while [ "$i" -lt 50 ]; do # up to 5 s for the burst
        n=$(wc -l <"$dir/out.$sig")
        [ "$n" -ge 6 ] && break
        sleep 0.1
        i=$((i + 1))
    done
    if [ "$n" -ne 6 ]; then
        echo "SIG$sig: expected the 6-frame burst while stdin is open, got $n lines"
        kill -KILL "$pid" 2>/dev/null
        exit 1
    fi
    kill -"$sig" "$pid"
    i=0
    while kill -0 "$pid" 2>/dev/null && [ "$i" -lt 50 ]; do
        sleep 0.1
        i=$((i + 1))
    done
    if kill -0 "$pid" 2>/dev/null; then
        echo "SIG$sig: tvid-fw did not stop within 5 s"
        kill -KILL "$pid"
        exit 1
    fi
    wait "$pid"
    rc=$?
    exec 3>&-
    if [ "$rc" -ne 0 ]; then
        echo "SIG$sig: exit status $rc, expected 0"
        cat "$dir/err.$sig"
        exit 1
    fi
    if ! grep -q '^tvid-fw: counters frames=2 .* samples=1 lost=0 .* bursts=1 .* tx_frames=6 tx_errors=0$' "$dir/err.$sig"; then
        echo "SIG$sig: final counters missing or wrong:"
        cat "$dir/err.$sig"
        exit 1
    fi
    echo "SIG$sig: ok"
done
