#!/bin/sh
# SPDX-License-Identifier: MIT
# qemu_run.sh MACHINE IMAGE.elf [ARG...] - run a bare-metal libtvid image under qemu-system-arm
# with semihosting: its stdout is the image's printf, its exit code the image's exit(main())
# (a fault exits with 128 + exception number, see targets/cortex-m/startup.c).
# Bounded: after TVID_QEMU_TIMEOUT seconds (default 600) the run is killed and exits 124.
# TVID_QEMU_ICOUNT=1 adds -icount shift=0: one instruction per virtual ns, so SysTick counts
# instructions deterministically (tools/target_cost.py).
set -eu
machine=$1
image=$2
shift 2
icount=""
if [ "${TVID_QEMU_ICOUNT:-0}" = 1 ]; then icount="-icount shift=0"; fi
semi="enable=on,target=native"
for a in "$@"; do semi="$semi,arg=$a"; done
# shellcheck disable=SC2086
exec timeout -k 5 "${TVID_QEMU_TIMEOUT:-600}" qemu-system-arm -M "$machine" -display none \
    -monitor none -serial none $icount -semihosting-config "$semi" -kernel "$image" </dev/null
