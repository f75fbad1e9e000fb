# SPDX-License-Identifier: MIT
"""``tvid bench``: the per-sample cost of the C pipeline step beside padasip and numpy."""
from __future__ import annotations

import sys

from tvid.bench import BenchError, run


def add_parser(sub) -> None:
    """Register ``tvid bench``."""
    p = sub.add_parser(
        "bench", help="per-sample cost of the C step beside padasip and numpy (BENCHMARKS.md)",
        description="Per-sample cost, in one run on this machine, of the C pipeline step "
                    "(RLS + inverse ZOH + two MA detectors) and its stages, of padasip's RLS "
                    "filter and of a plain numpy RLS loop on the same simulated TV12F run; "
                    "medians, ratios to the C full step, and a theta cross-check.",
        epilog="The C benchmark is taken from the CMake build (targets tvid_bench, tvid_bench_f32) "
               "when it is up to date and optimised, else compiled here with cc -O2 into a cache "
               "directory. Figures from a shared machine are noisy: quote medians and ratios of one "
               "run. See BENCHMARKS.md.")
    p.add_argument("--build-dir", help="CMake build directory holding bench/tvid_bench "
                   "(default: $TVID_BUILD_DIR, else <source>/build)")
    p.add_argument("--source-dir", help="libtvid source tree (default: $TVID_SOURCE_DIR, the build "
                   "dir's CMakeCache, or a parent of the working directory)")
    p.add_argument("--bench-bin", help="use this tvid_bench binary (and <it>_f32 if present)")
    p.add_argument("--self-build", action="store_true",
                   help="ignore the CMake build; compile the benchmark here with cc -O2")
    p.add_argument("--no-build", action="store_true",
                   help="never compile: fail when the CMake build has no usable binary")
    p.add_argument("--cache-dir", help="where self-built binaries go (default: "
                   "$XDG_CACHE_HOME/tvid/bench or ~/.cache/tvid/bench)")
    p.add_argument("--rounds", type=int, default=None,
                   help="rounds of C, then padasip and numpy, back to back; every figure is the "
                        "median over rounds, every ratio the median of the rounds' ratios, so a "
                        "slow spell of the machine spoils one round, not the run (default 5; --quick 1)")
    p.add_argument("--reps", type=int, default=None,
                   help="C repetitions over the whole run, per round (default 21; --quick 5)")
    p.add_argument("--py-reps", type=int, default=None,
                   help="padasip / numpy repetitions per round (default 3; --quick 1)")
    p.add_argument("--no-float", action="store_true", help="skip the float build of the pipeline")
    p.add_argument("--no-python", action="store_true", help="skip padasip and numpy")
    p.add_argument("--seed", type=int, default=1, help="simulation seed (default 1)")
    p.add_argument("--run-in", type=float, default=10.0, help="run-in time [s] (default 10)")
    p.add_argument("--quick", action="store_true",
                   help="few repetitions, for CI smoke tests (well under 10 s)")
    p.add_argument("--json", metavar="FILE", help="also write every figure to FILE as JSON")
    p.add_argument("--update-doc", metavar="PAGE",
                   help="also write the report into PAGE (BENCHMARKS.md) between its markers, and the "
                        "run's JSON beside it (bench/last_run.json), which tests hold the page to")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when the C full step exceeds 60 ns or padasip/C is below 130x")
    p.add_argument("-v", "--verbose", action="store_true", help="show how the binary was found/built")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args) -> int:
    try:
        return run(args)
    except BenchError as exc:
        print(f"tvid bench: {exc}", file=sys.stderr)
        return 2
