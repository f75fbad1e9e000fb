# SPDX-License-Identifier: MIT
"""``tvid score RUNS/``: recorded lab runs scored into the Table-1 matrix with lags."""
from __future__ import annotations

from tvid.cli.common import (EXIT_OK, CliError, add_bank_args, add_detector_args, add_estimator_args, add_rls_args,
                             bank_config, check_time_options, config_from_args, run_bank, setting_from_args)
from tvid.lab.record import RunRecordError
from tvid.lab.score import folder_centres, score_folder
from tvid.lib.pipeline import DetectorKind


def add_parser(sub) -> None:
    p = sub.add_parser("score", help="score a folder of recorded tvid lab runs (Table-1 matrix, lags)",
                       description="Identify every complete, measured TV12F/TV12S run of a tvid lab "
                                   "folder offline (the options are tvid identify's) and score its "
                                   "detections with the experiment's rule (TP when M < t_d < 60 s in "
                                   "measurement-window time, t_d the confirmation time); print the "
                                   "Table-1-style matrix and the detection lags against the "
                                   "participant's press lags (Welch t), as tvid experiment does. "
                                   "Training runs, incomplete runs and TI runs are listed as left out. "
                                   "TICA is centred on --centre-* or --reference, else on the "
                                   "folder's own complete measured TI runs (mean of the valid "
                                   "Ke, Kedot from --reference-from on), as the experiment "
                                   "centres it on a participant's reference runs.")
    p.add_argument("runs", metavar="RUNS/", help="folder of recorded runs (tvid lab --out-dir)")
    p.add_argument("--on", choices=("confirmation", "onset"), default="confirmation",
                   help="score the confirmation or the onset time (default: %(default)s)")
    add_rls_args(p)
    add_estimator_args(p)
    add_detector_args(p)
    add_bank_args(p)
    p.set_defaults(func=run)


def _tica_from_folder(args, setting) -> None:
    """No centre given for a TICA detector: the folder's TI runs give it (--centre-* set)."""
    methods = [m for m, _ in setting.keys()] if setting is not None else (args.method or [])
    if not any(DetectorKind.from_method(m).fixed_centre for m in methods):
        return
    if args.reference is not None or (args.centre_ke is not None and args.centre_kedot is not None):
        return
    plain = config_from_args(args, [])
    try:
        c = folder_centres(args.runs, lambda e, u, ft: run_bank(plain, args.precision, e, u, ft),
                           args.reference_from, args.T)
    except ValueError as exc:
        raise CliError(f"{exc}: give --centre-ke and --centre-kedot or --reference TI_RUN.csv") from None
    args.centre_ke = c["Ke"] if args.centre_ke is None else args.centre_ke
    args.centre_kedot = c["Kedot"] if args.centre_kedot is None else args.centre_kedot
    print(f"TICA centres from {', '.join(c['runs'])} (mean of valid estimates, t >= "
          f"{args.reference_from:g} s): Ke {args.centre_ke:.4f}, Kedot {args.centre_kedot:.4f}")


def run(args) -> int:
    check_time_options(args)
    setting = setting_from_args(args)
    try:
        _tica_from_folder(args, setting)
        config = bank_config(args, setting)
        res = score_folder(args.runs, lambda e, u, ft: run_bank(config, args.precision, e, u, ft),
                           T=args.T, on=args.on)
    except RunRecordError as exc:
        raise CliError(str(exc)) from None
    print(res.text(f"{args.runs}: {len(res.scored)} run(s) scored, t_d = {args.on}"))
    return EXIT_OK
