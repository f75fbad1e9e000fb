# SPDX-License-Identifier: MIT
"""``tvid experiment``: the paper's protocol on a synthetic cohort, scored and reported."""
from __future__ import annotations

from tvid.cli.protocol import DEFAULT_COHORT, add_protocol_args, add_report_args, run_and_report


def _cmd_experiment(args) -> int:
    return run_and_report(args, "experiment", verbose=True)


def add_parser(sub) -> None:
    """Register ``tvid experiment`` on an argparse subparsers object."""
    p = sub.add_parser(
        "experiment", help="the paper's protocol on synthetic participants: score, lags, report",
        description="Run the paper's experiment on 8 synthetic participants (cohort from --seed; "
                    "human-like by default, calibrated on a published data set's task; --cohort "
                    "high-drift for the stress case, stationary for the calm ones): "
                    "time-invariant reference runs (TICA centres), then TV12F and TV12S at run-in "
                    "5/10/15 s x 3 repetitions (144 runs), all identified with one libtvid "
                    "pipeline configuration; score the paper's MA/TICA detectors and CUSUM (and "
                    "any --settings, e.g. from 'tvid tune') exactly as the paper (TP when "
                    "M < t_d < 60 s); print the Table-1-style confusion matrix beside the paper's, "
                    "the lag statistics, and write the report directory (summary.md, results.json, "
                    "Fig. 5-8 style PNGs). Ends with the wall time and runs per second.")
    add_protocol_args(p, cohort=DEFAULT_COHORT)
    add_report_args(p, "out/experiment")
    p.set_defaults(func=_cmd_experiment)

