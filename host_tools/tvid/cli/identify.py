# SPDX-License-Identifier: MIT
"""``tvid identify``: the libtvid pipeline on a recorded run (CSV or MAT), per-sample estimates out."""
from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from tvid.cli.common import (EXIT_OK, CliError, add_bank_args, add_detector_args, add_estimator_args,
                             add_rls_args, bank_config, check_time_options, detector_rows, estimate_columns,
                             need_ft, run_bank, setting_from_args, verdict_rows, write_json, write_output)
from tvid.csvio import SPACING_TOL, read_run_file, write_columns
from tvid.lib.pipeline import Config
from tvid.tables import fmt, text_table

_TRUTH_COLUMNS = ("ft", "y", "ke_true", "kedot_true", "zeta_true", "omega_true")


def add_parser(sub) -> None:
    i = sub.add_parser("identify", help="identify the pilot and detect adaptation in a CSV or MAT run",
                       description="Run the libtvid pipeline on a CSV run (header row; columns t, e, u "
                                   "required, others ignored; t uniformly spaced at T) or a MATLAB "
                                   ".mat run (vectors t, e, u; v4/v6/v7 files, not v7.3). A forcing "
                                   "function ft (column or variable), when present, is passed to the "
                                   "pipeline with every sample (validated like e and u; it does not "
                                   "change today's estimate). Writes the "
                                   "per-sample estimates: t,a1,a2,b0,b1,Ke,Kedot,zeta,omega,valid,"
                                   "valid_nm (with --sigma: sigma_Ke, sigma_Kedot, sigma_zeta, "
                                   "sigma_omega, converging), then <detector>_centre,_raw,_confirmed "
                                   "for each detector (e.g. MA-Kedot_raw), with a --settings bank's "
                                   "innovation detector innov_stat, innov_raw, innov_confirmed, and "
                                   "the bank's verdict. Detectors are built for Ke and "
                                   "Kedot per --method or --settings. Prints each detector's onset and "
                                   "confirmation time (on the input's time base) and the verdict.")
    i.add_argument("--in", dest="inp", required=True, metavar="RUN.csv|RUN.mat",
                   help="input run: CSV, or MAT when the name ends in .mat")
    i.add_argument("--out", metavar="EST.csv", help="output CSV of per-sample estimates")
    i.add_argument("--summary-json", metavar="PATH", help="also write the detector summary as JSON")
    i.add_argument("--plot", metavar="PNG", help="also draw the run and detections (Fig. 6/7 style)")
    i.add_argument("--tol", type=float, default=SPACING_TOL, metavar="S",
                   help="allowed deviation of t from the uniform grid [s] (default: %(default)g)")
    add_rls_args(i)
    add_estimator_args(i)
    i.add_argument("--sigma", action="store_true",
                   help="also write the first-order standard deviations of Ke, Kedot, zeta, omega "
                        "(sigma_* columns, nan where not computed) and the converging flag "
                        "(libtvid tvid_sigma.h; white equation error assumed: docs/ESTIMATORS.md)")
    i.add_argument("--sigma-level", type=float, default=None, metavar="X",
                   help="converging while the sigma of Ke or Kedot exceeds X times the parameter "
                        "(default: 0.2; implies --sigma)")
    add_detector_args(i)
    add_bank_args(i)
    i.set_defaults(func=run)



def config_for(options: Sequence[str]) -> Config:
    """The Config ``tvid identify OPTIONS`` runs: this parser, its defaults, its detectors (MA
    unless ``--method``); no file is read. tvid.experiment.task_spread's figures use it, so
    that they are measured as the issue measured the human trials."""
    import argparse   # noqa: PLC0415

    sub = argparse.ArgumentParser(prog="tvid").add_subparsers(dest="command")
    add_parser(sub)
    args = sub.choices["identify"].parse_args(["--in", "-", "--out", "-", *options])
    check_time_options(args)
    return bank_config(args, None)


def config_dict(c: Config) -> dict:
    return {"lambda": c.lam, "theta0": list(c.theta0), "p0": c.p0, "nk": c.nk, "t_start": c.t_start,
            "T": c.T, "trace_max": c.trace_max, "input_limit": c.input_limit,
            "detect_from": c.detect_from}


def run(args) -> int:
    check_time_options(args)
    setting = setting_from_args(args)       # an unusable settings file is reported first
    if args.out is None and args.summary_json is None and args.plot is None:
        raise CliError("nothing to write: give --out (and/or --summary-json, --plot)")
    cols = read_run_file(args.inp, ("t", "e", "u"), T=args.T, tol=args.tol,
                         optional=("ft",) + (_TRUTH_COLUMNS if args.plot else ()))
    need_ft(args, cols, args.inp)
    config = bank_config(args, setting)
    has_ft = "ft" in cols
    pl, res = run_bank(config, args.precision, cols["e"], cols["u"], cols["ft"] if has_ft else None)
    t = cols["t"]
    if args.out is not None:
        write_output(args.out, "estimates", lambda p: write_columns(p, estimate_columns(t, res, config.T, config.sigma,
                                                                                             config.innov is not None)))

    n = t.size
    nv, nnm = int(res.valid.sum()), int(res.valid_nm.sum())
    print(f"identified {n} samples ({t[0]:.2f}-{t[-1]:.2f} s, {args.precision}): Ke/Kedot valid on "
          f"{nv} ({100.0 * nv / n:.1f}%), zeta/omega on {nnm} ({100.0 * nnm / n:.1f}%), "
          f"{pl.rejected} rejected" + ("; ft passed" if has_ft else "") +
          (f"; converging on {int(res.converging.sum())} samples, the last at "
           f"{t[np.flatnonzero(res.converging)[-1]]:.2f} s" if config.sigma and res.converging.any() else "") +
          (f"; wrote {args.out}" if args.out else ""))
    rows = detector_rows(res, float(t[0]))
    print(text_table([[r["name"], fmt(r["centre"], ".4f", "moving mean"), f"{r['delta']:g}", r["side"],
                   fmt(r["onset_time"]), fmt(r["confirmation_time"]),
                   "" if r["confirmed"] else "no confirmed detection"] for r in rows],
                 ["detector", "centre", "delta", "side", "onset [s]", "confirmed [s]", ""]))
    bank = verdict_rows(res, config, float(t[0]))
    if bank["innov"] is not None:
        i = bank["innov"]
        print(f"innovation detector ({len(i['directions'])} direction(s), threshold {i['threshold']:g}): " +
              (f"onset {fmt(i['onset_time'])} s, confirmed {fmt(i['confirmation_time'])} s" if i["confirmed"]
               else "no confirmed detection"))
    v = bank["verdict"]
    print(f"verdict (first confirmation of the bank): {v['source']} confirmed at {fmt(v['confirmation_time'])} s"
          if v["confirmed"] else "verdict (first confirmation of the bank): no confirmed detection")
    if args.summary_json is not None:
        summary = {"input": os.fspath(args.inp), "samples": n, "T": args.T,
                   "precision": args.precision, "valid": nv, "valid_nm": nnm,
                   "rejected": pl.rejected, "ft": has_ft, "config": config_dict(config),
                   "detectors": rows, **bank}
        write_output(args.summary_json, "summary", lambda p: write_json(p, summary))
    if args.plot is not None:
        from tvid.experiment.plots import plot_run
        write_output(args.plot, "plot", lambda p: plot_run(cols, res, p, title=f"tvid identify: {args.inp}"))
    return EXIT_OK

