# SPDX-License-Identifier: MIT
"""``tvid score RUNS/``: recorded lab runs scored into the Table-1 matrix with lags."""
from __future__ import annotations

from tvid.cli.common import (EXIT_OK, CliError, add_bank_args, add_detector_args, add_rls_args, bank_config,
                             check_time_options, run_bank, setting_from_args)
from tvid.lab.record import RunRecordError
from tvid.lab.score import score_folder


def add_parser(sub) -> None:
    p = sub.add_parser("score", help="score a folder of recorded tvid lab runs (Table-1 matrix, lags)",
                       description="Identify every complete, measured TV12F/TV12S run of a tvid lab "
                                   "folder offline (the options are tvid identify's) and score its "
                                   "detections with the experiment's rule (TP when M < t_d < 60 s in "
                                   "measurement-window time, t_d the confirmation time); print the "
                                   "Table-1-style matrix and the detection lags against the "
                                   "participant's press lags (Welch t), as tvid experiment does. "
                                   "Training runs, incomplete runs and TI runs are listed as left out. "
                                   "TICA needs --centre-* or --reference (a TI run of the folder).")
    p.add_argument("runs", metavar="RUNS/", help="folder of recorded runs (tvid lab --out-dir)")
    p.add_argument("--on", choices=("confirmation", "onset"), default="confirmation",
                   help="score the confirmation or the onset time (default: %(default)s)")
    add_rls_args(p)
    add_detector_args(p)
    add_bank_args(p)
    p.set_defaults(func=run)


def run(args) -> int:
    check_time_options(args)
    config = bank_config(args, setting_from_args(args))
    try:
        res = score_folder(args.runs, lambda e, u, ft: run_bank(config, args.precision, e, u, ft),
                           T=args.T, on=args.on)
    except RunRecordError as exc:
        raise CliError(str(exc)) from None
    print(res.text(f"{args.runs}: {len(res.scored)} run(s) scored, t_d = {args.on}"))
    return EXIT_OK
