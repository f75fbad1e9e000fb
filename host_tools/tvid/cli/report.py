# SPDX-License-Identifier: MIT
"""``tvid report``: regenerate the experiment's report directory from the cohort seed."""
from __future__ import annotations

from tvid.cli.protocol import DEFAULT_COHORT, add_protocol_args, add_report_args, run_and_report


def _cmd_report(args) -> int:
    return run_and_report(args, "report", verbose=False)


def add_parser(sub) -> None:
    """Register ``tvid report`` on an argparse subparsers object."""
    p = sub.add_parser(
        "report", help="regenerate the experiment report directory from the cohort seed",
        description="Regenerate the report of 'tvid experiment' from the seed alone (everything is "
                    "re-simulated, deterministic): summary.md with the Table-1-style confusion "
                    "matrix beside the paper's Table 1 and the lag statistics (Welch t-test), "
                    "results.json, and the figures fig5 (average traces, TV12F), fig6/fig7 (one "
                    "run: band, raw and confirmed detections, button press; TICA, MA, CUSUM) and "
                    "fig8 (lag distributions). Give tvid tune's tuned.json with --settings to "
                    "report a tuned setting beside the paper's.")
    add_protocol_args(p, cohort=DEFAULT_COHORT)
    add_report_args(p, "out/report")
    p.set_defaults(func=_cmd_report)

