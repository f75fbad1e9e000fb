# SPDX-License-Identifier: MIT
"""What ``tvid experiment``, ``tvid report`` and ``tvid tune`` share: the protocol options, the
cohort, detection start and settings from them, the command line that reruns a run, and the
experiment's run and report (``run_and_report``)."""
from __future__ import annotations

import json
import os
import time
from typing import List, Optional, Sequence

from tvid.cli.common import CliError, add_sweep_args, executor_from_args
from tvid.experiment.report import check_targets, text_tables, write_report
from tvid.experiment.runner import (DEFAULT_DETECT_FROM, Setting, load_setting, parse_detect_from,
                                    run_experiment)
from tvid.lib.pipeline import TvidError
from tvid.sim.cohort import COHORT_SPECS, Cohort

# The cohort of `tvid experiment` / `tvid report` (the issue: the human-like one, calibrated
# on the data set's task since issue 21; "high-drift" and "stationary" by name). `tvid tune` keeps its own training default (add_protocol_args(cohort=...)).
DEFAULT_COHORT = "human-like"


def add_protocol_args(p, with_seed: bool = True, cohort: str = "stationary") -> None:
    g = p.add_argument_group("protocol")
    if with_seed:
        g.add_argument("--seed", type=int, default=1, help="cohort seed (default: %(default)s)")
    g.add_argument("--cohort", default=cohort, metavar="NAME|SPEC.json",
                   help=f"synthetic participants: a named spec ({', '.join(COHORT_SPECS)}) or a "
                        "CohortSpec JSON file (docs/PARTICIPANTS.md; default: %(default)s)")
    g.add_argument("--participants", type=int, default=8, metavar="N",
                   help="number of synthetic participants (default: %(default)s, the paper's 8)")
    g.add_argument("--score-on", choices=("confirmation", "onset"), default="confirmation",
                   help="t_d of the TP rule M < t_d < 60 s (default: %(default)s)")
    g.add_argument("--detect-from", default=str(DEFAULT_DETECT_FROM), metavar="S|window",
                   help="detectors watch from S seconds after the start of every recording, or "
                        "'window' = from each run's measurement window (default: %(default)s)")
    add_sweep_args(g)
    g.add_argument("--precision", choices=("double", "float"), default="double",
                   help="libtvid build (default: %(default)s)")
    g.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def cohort_from_args(args, seed: Optional[int] = None) -> Cohort:
    if args.participants < 1:
        raise CliError(f"--participants must be at least 1, got {args.participants}")
    if args.jobs < 1:
        raise CliError(f"--jobs must be at least 1, got {args.jobs}")
    spec = getattr(args, "cohort", "stationary")
    if spec not in COHORT_SPECS:
        try:
            with open(spec, encoding="utf-8") as fh:
                spec = json.load(fh)
        except OSError as exc:
            raise CliError(f"--cohort {spec}: not a named spec ({', '.join(COHORT_SPECS)}) and "
                           f"not readable: {exc.strerror or exc}") from None
        except ValueError as exc:
            raise CliError(f"--cohort {spec}: not JSON: {exc}") from None
    try:
        return Cohort(args.seed if seed is None else seed, n_participants=args.participants,
                      spec=spec)
    except (ValueError, TypeError) as exc:
        raise CliError(f"unusable cohort spec: {exc}") from None


def detect_from_args(args) -> Optional[float]:
    try:
        return parse_detect_from(args.detect_from)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def settings_from_args(args) -> List[Setting]:
    out = []
    for path in args.settings or ():
        try:
            out.append(load_setting(path))
        except OSError as exc:
            raise CliError(f"cannot read settings {path}: {exc.strerror or exc}") from None
        except (ValueError, KeyError, TypeError, TvidError) as exc:
            raise CliError(f"unusable settings file {path}: {exc}") from None
    names = [s.name for s in out]
    for i, s in enumerate(out):
        if names.count(s.name) > 1:
            s.name = f"{s.name}{i + 1}"
    return out


def command_line(prog: str, args, extra: Sequence[str] = ()) -> str:
    parts = [f"tvid {prog}", f"--seed {args.seed}"]
    if args.cohort != DEFAULT_COHORT:
        parts.append(f"--cohort {args.cohort}")
    if args.participants != 8:
        parts.append(f"--participants {args.participants}")
    if args.detect_from != str(DEFAULT_DETECT_FROM):
        parts.append(f"--detect-from {args.detect_from}")
    if args.score_on != "confirmation":
        parts.append(f"--score-on {args.score_on}")
    if getattr(args, "settings", None):
        parts += [f"--settings {s}" for s in args.settings]
    return " ".join(parts + list(extra))


def run_and_report(args, prog: str, verbose: bool) -> int:
    t0 = time.perf_counter()
    cohort = cohort_from_args(args)
    detect_from = detect_from_args(args)
    settings = settings_from_args(args)
    try:
        os.makedirs(args.out_dir, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create output directory {args.out_dir}: {exc.strerror or exc}") from None
    with executor_from_args(args) as ex:
        exp = run_experiment(cohort, settings, detect_from=detect_from, on=args.score_on,
                             progress=not args.no_progress, precision=args.precision, executor=ex)
    if verbose:
        for name, ev in exp.evaluations.items():
            print(text_tables(ev, f"\n{name} hyperparameters (cohort seed {cohort.seed}, "
                                  f"t_d = {ev.on}; lags in s after the CE change):"))
            if name != "default":
                for t, ok, d in check_targets(ev):
                    print(f"  [{'met' if ok else 'NOT met'}] {t}: {d}")
        n, bad = exp.pipeline_check
        print(f"\nin-pipeline detections re-run with TraceDetector: {n} compared, {bad} mismatches")
    try:
        files = write_report(exp, args.out_dir, command_line(prog, args), t_start=t0,
                             plots=not args.no_plots)
    except OSError as exc:
        raise CliError(f"cannot write the report to {args.out_dir}: {exc.strerror or exc}") from None
    wall = time.perf_counter() - t0
    print(f"wrote {files[0]} (+ {len(files) - 1} files in {args.out_dir})")
    print(f"{exp.n_runs} runs ({len(exp.records)} protocol + {len(exp.refs)} reference) in "
          f"{wall:.2f} s wall time: {exp.n_runs / wall:.1f} runs/s ({ex.where}; "
          f"identification {exp.timings['identify_total']:.2f} s)")
    return 0


def add_report_args(p, out_dir: str) -> None:
    """The options ``tvid experiment`` and ``tvid report`` share beside the protocol's."""
    p.add_argument("--settings", nargs="+", metavar="JSON",
                   help="detector settings to evaluate and report beside the paper's (tvid tune's "
                        "tuned.json)")
    p.add_argument("--out-dir", default=out_dir, metavar="DIR",
                   help="report directory, created if needed (default: %(default)s)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
