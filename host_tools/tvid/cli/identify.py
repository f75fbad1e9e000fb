# SPDX-License-Identifier: MIT
"""``tvid identify``: the libtvid pipeline on a recorded run (CSV or MAT), per-sample estimates out."""
from __future__ import annotations

import os
from dataclasses import replace
from typing import Dict, Sequence

import numpy as np

from tvid.cli.common import (DETECTED_PARAMS, EXIT_OK, CliError, add_detector_args, add_rls_args,
                             check_time_options, config_from_args, detector_rows, detectors_from_args,
                             estimate_columns, make_pipeline, setting_from_args, tica_centres,
                             write_json, write_output)
from tvid.csvio import SPACING_TOL, read_run_file, write_columns
from tvid.lib.pipeline import DETECTORS_MAX, ESTIMATORS, Config, DetectorKind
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
                                   "for each detector (e.g. MA-Kedot_raw). Detectors are built for Ke and "
                                   "Kedot per --method. Prints each detector's onset and "
                                   "confirmation time (on the input's time base).")
    i.add_argument("--in", dest="inp", required=True, metavar="RUN.csv|RUN.mat",
                   help="input run: CSV, or MAT when the name ends in .mat")
    i.add_argument("--out", metavar="EST.csv", help="output CSV of per-sample estimates")
    i.add_argument("--summary-json", metavar="PATH", help="also write the detector summary as JSON")
    i.add_argument("--plot", metavar="PNG", help="also draw the run and detections (Fig. 6/7 style)")
    i.add_argument("--tol", type=float, default=SPACING_TOL, metavar="S",
                   help="allowed deviation of t from the uniform grid [s] (default: %(default)g)")
    add_rls_args(i)
    i.add_argument("--estimator", choices=tuple(ESTIMATORS), default="arx",
                   help="arx = the paper's RLS-ARX; iv = the closed-loop instrumental-variable "
                        "estimator, bias-free under remnant (needs an ft column; docs/ESTIMATORS.md) "
                        "(default: %(default)s)")
    i.add_argument("--iv-boost", type=float, default=0.0, metavar="LAMBDA",
                   help="with --estimator iv: forget b0, b1 with LAMBDA while the identified vehicle "
                        "changes and --iv-boost-samples after (0.98 recommended: Kedot t90 about 2 s "
                        "instead of 6-7 s; docs/ESTIMATORS.md, IV-T) (default: %(default)s, off)")
    i.add_argument("--iv-boost-samples", type=int, default=300, metavar="N",
                   help="samples the boost lasts after the vehicle's change (default: %(default)s)")
    i.add_argument("--iv-hold", action="store_true",
                   help="with --estimator iv: where an update leaves an implausible theta, output "
                        "the last plausible IV estimate (stale, but no invalid retrieval)")
    i.add_argument("--sigma", action="store_true",
                   help="also write the first-order standard deviations of Ke, Kedot, zeta, omega "
                        "(sigma_* columns, nan where not computed) and the converging flag "
                        "(libtvid tvid_sigma.h; white equation error assumed: docs/ESTIMATORS.md)")
    i.add_argument("--sigma-level", type=float, default=None, metavar="X",
                   help="converging while the sigma of Ke or Kedot exceeds X times the parameter "
                        "(default: 0.2; implies --sigma)")
    add_detector_args(i)
    tg = i.add_argument_group("detection method and TICA reference")
    tg.add_argument("--method", nargs="+", choices=("MA", "TICA"), default=None,
                    help="detection method(s): MA moving average, TICA fixed a-priori centre "
                         "(default: MA)")
    tg.add_argument("--settings", metavar="TUNED.json",
                    help="run this detector bank instead of --method and the detection "
                         "hyperparameter options: tvid tune's tuned.json or a "
                         "Setting.to_json() file (any of the detector kinds on Ke and Kedot; TICA "
                         "and TICA-REL need --reference or --centre-*). The bank was tuned with detectors watching "
                         "from 5 s after the start of each recording: give --detect-from 5 to "
                         "match")
    tg.add_argument("--centre-ke", type=float, metavar="C", help="TICA band centre on Ke")
    tg.add_argument("--centre-kedot", type=float, metavar="C", help="TICA band centre on Kedot [s]")
    tg.add_argument("--reference", metavar="TI.csv|TI.mat",
                    help="time-invariant reference run: TICA centres = mean of its valid "
                         "identified Ke, Kedot (explicit --centre-* override)")
    tg.add_argument("--reference-from", type=float, default=10.0, metavar="S",
                    help="average the reference from this time on [s] (default: %(default)s)")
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
    return config_from_args(args, detectors_from_args(args, list(dict.fromkeys(args.method or ["MA"])), {}))


def config_dict(c: Config) -> dict:
    return {"lambda": c.lam, "theta0": list(c.theta0), "p0": c.p0, "nk": c.nk, "t_start": c.t_start,
            "T": c.T, "trace_max": c.trace_max, "input_limit": c.input_limit,
            "detect_from": c.detect_from}


def run_bank(config: Config, precision: str, e: np.ndarray, u: np.ndarray, ft=None):
    """The pipeline with ``config``'s detector bank: a bank larger than libtvid's
    TVID_DETECTORS_MAX (a tuned setting has 6) runs as several pipelines of the same
    configuration on the same input (identical estimates: the estimator does not depend on the
    detectors), the detections concatenated in bank order. Returns (first pipeline, result)."""
    n_max = DETECTORS_MAX
    chunks = [config.detectors[i:i + n_max] for i in range(0, len(config.detectors), n_max)] or [[]]
    pl = make_pipeline(replace(config, detectors=chunks[0]), precision)
    res = pl.run(e, u, ft)
    dets = list(res.detections)
    for ch in chunks[1:]:
        dets += make_pipeline(replace(config, detectors=ch), precision).run(e, u, ft).detections
    return pl, replace(res, detections=dets)


def _need_ft(args, cols, path) -> None:
    if args.estimator == "iv" and "ft" not in cols:
        raise CliError(f"--estimator iv needs the forcing function: {path} has no ft column or variable")


def run(args) -> int:
    check_time_options(args)
    setting = setting_from_args(args)
    if setting is not None:
        methods = list(dict.fromkeys(m for m, _ in setting.keys()))
    else:
        methods = list(dict.fromkeys(args.method or ["MA"]))   # keep order, drop repeats
    if args.out is None and args.summary_json is None and args.plot is None:
        raise CliError("nothing to write: give --out (and/or --summary-json, --plot)")
    cols = read_run_file(args.inp, ("t", "e", "u"), T=args.T, tol=args.tol,
                         optional=("ft",) + (_TRUTH_COLUMNS if args.plot else ()))
    _need_ft(args, cols, args.inp)
    centres: Dict[str, float] = {}
    if any(DetectorKind.from_method(m).fixed_centre for m in methods):
        if args.reference is not None:
            ref = read_run_file(args.reference, ("t", "e", "u"), T=args.T, tol=args.tol, optional=("ft",))
            _need_ft(args, ref, args.reference)
            centres, _ = tica_centres(ref["e"], ref["u"], ref["t"], config_from_args(args, []),
                                      args.precision, args.reference_from, ref.get("ft"))
            print(f"TICA centres from {args.reference} (mean of valid estimates, "
                  f"t >= {args.reference_from:g} s): Ke {centres['Ke']:.4f}, "
                  f"Kedot {centres['Kedot']:.4f}")
        for p, v in (("Ke", args.centre_ke), ("Kedot", args.centre_kedot)):
            if v is not None:
                centres[p] = v      # an explicit centre overrides the reference
        if "TL" not in centres and centres.get("Ke", 0.0) > 0.0 and "Kedot" in centres:
            centres["TL"] = centres["Kedot"] / centres["Ke"]    # no reference: their ratio
        missing = [f"--centre-{p.lower()}" for p in DETECTED_PARAMS if p not in centres]
        if missing:
            raise CliError(f"TICA needs a fixed band centre: give {' and '.join(missing)} "
                           f"or --reference TI_RUN.csv")
    if setting is not None:
        dets = [setting.detector(m, p, centres.get(p, 0.0)) for m, p in setting.keys()]
    else:
        dets = detectors_from_args(args, methods, centres)
    config = config_from_args(args, dets)
    if any(d.gate for d in dets) and not config.sigma:
        config = replace(config, sigma=True)    # a gated detector of the bank needs the uncertainty
    has_ft = "ft" in cols
    pl, res = run_bank(config, args.precision, cols["e"], cols["u"], cols["ft"] if has_ft else None)
    t = cols["t"]
    if args.out is not None:
        write_output(args.out, "estimates", lambda p: write_columns(p, estimate_columns(t, res, config.T,
                                                                                             config.sigma)))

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
    if args.summary_json is not None:
        summary = {"input": os.fspath(args.inp), "samples": n, "T": args.T,
                   "precision": args.precision, "valid": nv, "valid_nm": nnm,
                   "rejected": pl.rejected, "ft": has_ft, "config": config_dict(config),
                   "detectors": rows}
        write_output(args.summary_json, "summary", lambda p: write_json(p, summary))
    if args.plot is not None:
        from tvid.experiment.plots import plot_run
        write_output(args.plot, "plot", lambda p: plot_run(cols, res, p, title=f"tvid identify: {args.inp}"))
    return EXIT_OK

