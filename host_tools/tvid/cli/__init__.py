# SPDX-License-Identifier: MIT
"""The ``tvid`` command: one module per subcommand, each with ``add_parser(subparsers)``.

    tvid simulate --condition TV12F --run-in 10 --seed 1 --out run.csv
    tvid identify --in run.csv --out est.csv --method MA TICA --reference ti.csv
    tvid identify-eval --pilots 6      estimator bias, spread, settling against the truth
    tvid demo --out-dir tvid-demo
    tvid bench                           per-sample cost of the C step beside padasip
    tvid experiment --seed 1             the paper's protocol on synthetic participants
    tvid tune --train-seed 1 --test-seed 3
    tvid report --seed 3 --cohort stationary --settings out/tune/tuned.json
    tvid hil --bus pipe                  plant simulator against tvid-fw over CAN
    tvid hil-bench                       HIL latency and throughput
    tvid monitor --bus vcan0             live outputs of a running tvid-fw
    tvid lab --out-dir out/lab/p01       the tracking task in a browser, identified live
    tvid score out/lab/p01               recorded lab runs scored (Table-1 matrix, lags)

Exit status: 0 success, 2 unusable input or options (message on stderr, starting
``tvid: error:``), 1 an unexpected failure or a failed check.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Optional, Sequence

from tvid import __version__
from tvid.cli.common import EXIT_FAIL, EXIT_INPUT, EXIT_OK, CliError
from tvid.csvio import CsvError

__all__ = ["main", "build_parser", "CliError", "COMMANDS"]

# Subcommand modules of this package, in the order --help lists them.
COMMANDS = ("simulate", "identify", "identify_eval", "demo", "bench", "experiment", "tune", "report", "hil",
            "hil_bench", "monitor", "lab", "score")


def build_parser() -> argparse.ArgumentParser:
    """The full argparse parser (exposed for documentation and tests)."""
    ap = argparse.ArgumentParser(
        prog="tvid", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Online identification of pilot adaptation (libtvid host tools): RLS-ARX "
                    "pilot identification at 100 Hz, inverse-ZOH retrieval of Ke, Kedot, zeta_nm, "
                    "omega_nm, and MA/TICA adaptation detection.",
        epilog="Run 'tvid COMMAND --help' for the options of a command. Exit status: 0 ok, "
               "2 unusable input or options, 1 unexpected failure or a failed check.")
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"tvid.cli.{name}").add_parser(sub)
    return ap


def _error(msg: str) -> None:
    print(f"tvid: error: {msg}", file=sys.stderr)


def _exit_code(exc: SystemExit) -> int:
    c = exc.code
    if c is None:
        return EXIT_OK
    if isinstance(c, int):
        return c
    print(c, file=sys.stderr)       # SystemExit("message") convention
    return EXIT_FAIL


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the ``tvid`` console script; returns the exit status (never raises
    SystemExit, so tests and other tools can call it in-process)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return _exit_code(exc)
    try:
        return int(args.func(args))
    except (CliError, CsvError) as exc:
        _error(str(exc))
        return EXIT_INPUT
    except KeyboardInterrupt:
        _error("interrupted")
        return 130


if __name__ == "__main__":          # python -m tvid.cli
    sys.exit(main())
