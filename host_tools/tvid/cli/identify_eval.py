# SPDX-License-Identifier: MIT
"""``tvid identify-eval``: bias, spread, settling and invalid share of every estimator against
the simulator's truth, per remnant model and remnant ratio (tvid.experiment.identify_eval)."""
from __future__ import annotations

import argparse

from tvid.cli.common import EXIT_OK, CliError, add_sweep_args, executor_from_args, write_json
from tvid.experiment.identify_eval import (RATIOS, REMNANT_MODELS, TRACKING, estimators, format_evaluation,
                                           run_evaluation, to_json)


def _cmd(args) -> int:
    if args.pilots < 1:
        raise CliError("--pilots must be at least 1")
    if any(not 0.0 <= r < 1.0 for r in args.ratio):
        raise CliError("--ratio must be in [0, 1)")
    if not 0.0 <= args.iv_boost <= 1.0:
        raise CliError("--iv-boost must be in [0, 1] (0: off)")
    if args.iv_boost_samples < 0:
        raise CliError("--iv-boost-samples must be at least 0")
    with executor_from_args(args) as ex:
        ev = run_evaluation(n_pilots=args.pilots, seed=args.seed, models=args.remnant, ratios=args.ratio,
                            precision=args.precision,
                            configs=estimators(args.iv_boost, args.iv_boost_samples, args.iv_hold),
                            executor=ex, progress=not args.no_progress)
    print(f"tvid identify-eval: {len(ev.runs)} runs (seed {args.seed}, {args.pilots} pilots per remnant "
          f"model, ratio and condition), estimators {', '.join(ev.names)}, {args.precision}\n")
    print(format_evaluation(ev))
    if args.json:
        write_json(args.json, to_json(ev))
    return EXIT_OK


def add_parser(sub) -> None:
    p = sub.add_parser(
        "identify-eval", help="bias, spread and settling of the estimators against the simulator's truth",
        description="Simulate a population the estimators were never tuned on (the published pilot "
                    "with Ke, Kedot, zeta_nm, omega_nm each scaled by a factor in [0.8, 1.2]; TV12F and "
                    "TV12S) for each remnant model and remnant ratio, identify every run with each "
                    f"estimator ({', '.join(estimators())}), and print the median bias and spread of Ke, "
                    "Kedot, zeta_nm, omega_nm in the 20 s before the CE change and the last 20 s, the "
                    "settling times t63/t90 of Ke and Kedot from the adaptation midpoint (TV12F), and "
                    "the share of invalid retrievals. Definitions: docs/ESTIMATORS.md.")
    p.add_argument("--pilots", type=int, default=6, metavar="N",
                   help="pilots per remnant model, ratio and condition (default: %(default)s)")
    p.add_argument("--seed", type=int, default=11, help="population seed (default: %(default)s)")
    p.add_argument("--remnant", nargs="+", choices=tuple(REMNANT_MODELS), default=list(REMNANT_MODELS),
                   metavar="MODEL", help=f"remnant models: {', '.join(REMNANT_MODELS)} (default: all)")
    p.add_argument("--ratio", nargs="+", type=float, default=list(RATIOS), metavar="R",
                   help="remnant ratios var(n)/var(u) (default: %(default)s)")
    p.add_argument("--precision", choices=("double", "float"), default="double",
                   help="libtvid build to run (default: %(default)s)")
    p.add_argument("--iv-boost", type=float, default=TRACKING["iv_boost"], metavar="LAMBDA",
                   help="IV-T: forgetting of b0, b1 while the identified vehicle changes (0: no boost; "
                        "default: %(default)s)")
    p.add_argument("--iv-boost-samples", type=int, default=TRACKING["iv_boost_samples"], metavar="N",
                   help="IV-T: samples the boost lasts after the change (default: %(default)s)")
    p.add_argument("--iv-hold", action=argparse.BooleanOptionalAction, default=TRACKING["iv_hold"],
                   help="IV-T: output the last plausible estimate where an update leaves an "
                        "implausible one (default: on)")
    p.add_argument("--json", metavar="PATH", help="also write every cell as JSON")
    add_sweep_args(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=_cmd)
