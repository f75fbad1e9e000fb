# SPDX-License-Identifier: MIT
"""The ``tvid`` command: simulate runs, identify pilots from CSV runs, a demo, benchmarks.

    tvid simulate --condition TV12F --run-in 10 --seed 1 --out run.csv
    tvid identify --in run.csv --out est.csv --method MA TICA --reference ti.csv
    tvid demo --out-dir tvid-demo
    tvid bench ...                       (tvid.bench)
    tvid experiment --seed 1             (tvid.experiment: the paper's protocol, scoring, report)
    tvid tune --train-seed 1 --test-seed 3   (tvid.tune: detector tuning, train/test)
    tvid report --seed 3 --settings out/tune/tuned.json   (tvid.report)

Exit status: 0 success, 2 unusable input or options (message on stderr, starting
``tvid: error:``), 1 an unexpected failure (with a traceback).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import __version__
from .core import Config, Detector, Pipeline, RunResult, TvidError
from .csvio import SPACING_TOL, CsvError, read_run, write_columns

__all__ = ["main", "build_parser", "score", "tica_centres", "estimate_columns", "CliError"]

EXIT_OK, EXIT_FAIL, EXIT_INPUT = 0, 1, 2
TP_LIMIT = 60.0          # [s] of measurement-window time: latest true-positive detection (§2.4)
_PARAMS = ("Ke", "Kedot")   # the two detected parameters (paper §2.4)
_TRUTH_COLUMNS = ("ft", "y", "ke_true", "kedot_true", "zeta_true", "omega_true")


class CliError(Exception):
    """Unusable input or options: reported as ``tvid: error: ...`` with exit status 2."""


# --- helpers shared by the subcommands ------------------------------------------------------

def score(t_d: Optional[float], t_change: float, run_in: float, limit: float = TP_LIMIT) -> str:
    """Paper §2.4: "TP" if ``t_change < t_d < run_in + limit`` (i.e. ``M < t_d < 60 s`` in
    measurement-window time), "FP" for a detection outside, "FN" for none (``t_d`` None)."""
    if t_d is None:
        return "FN"
    return "TP" if t_change < t_d < run_in + limit else "FP"


def _fmt(x: Optional[float], spec: str = ".2f", none: str = "-") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return none
    return format(x, spec)


def _table(rows: Sequence[Sequence[str]], header: Sequence[str]) -> str:
    widths = [max(len(str(r[i])) for r in list(rows) + [header]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def _write(path: str, what: str, fn) -> None:
    """Run the writer ``fn(path)``; a filesystem failure is the user's to fix, not a crash."""
    try:
        fn(path)
    except OSError as exc:
        raise CliError(f"cannot write {what} {path}: {exc.strerror or exc}") from None


def _add_rls_args(p: argparse.ArgumentParser) -> None:
    d = Config()
    g = p.add_argument_group("identification (RLS-ARX) hyperparameters")
    g.add_argument("--precision", choices=("double", "float"), default="double",
                   help="libtvid build to run: tvid_real_t = double or float (default: %(default)s)")
    g.add_argument("--lambda", dest="lam", type=float, default=d.lam, metavar="L",
                   help="RLS forgetting factor (default: %(default)s, memory 2.56 s)")
    g.add_argument("--nk", type=int, default=d.nk, help="ARX input delay [samples] (default: %(default)s)")
    g.add_argument("--t-start", type=float, default=d.t_start, metavar="S",
                   help="estimation starts this long after the first sample [s] (default: %(default)s)")
    g.add_argument("--p0", type=float, default=d.p0, help="initial covariance P0 = p0 I (default: %(default)g)")
    g.add_argument("--theta0", type=float, nargs=4, default=list(d.theta0),
                   metavar=("A1", "A2", "B0", "B1"),
                   help="initial ARX estimate (default: %(default)s)")
    g.add_argument("--trace-max", type=float, default=None, metavar="X",
                   help="covariance windup cap on trace(P) (default: 4 p0)")
    g.add_argument("--input-limit", type=float, default=d.input_limit, metavar="X",
                   help="largest accepted |e|, |u|; larger samples are rejected (default: %(default)g)")
    g.add_argument("--T", dest="T", type=float, default=d.T, metavar="S",
                   help="sample time [s]; the t column must be on this grid (default: %(default)s)")


def _add_detector_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("detection hyperparameters (paper §2.4 defaults)")
    g.add_argument("--delta-ke", type=float, default=0.06, metavar="D",
                   help="band half-width on Ke (default: %(default)s)")
    g.add_argument("--delta-kedot", type=float, default=0.02, metavar="D",
                   help="band half-width on Kedot [s] (default: %(default)s)")
    g.add_argument("--dT", dest="dT", type=float, default=3.0, metavar="S",
                   help="minimum time outside the band for a confirmed detection [s] (default: %(default)s)")
    g.add_argument("--n-s", dest="n_s", type=int, default=1500, metavar="N",
                   help="MA window: number of previous valid samples averaged (default: %(default)s)")
    g.add_argument("--side-ke", choices=("both", "above", "below"), default="both",
                   help="which band edge the Ke detectors fire on (expected adaptation: below; "
                        "default: %(default)s)")
    g.add_argument("--side-kedot", choices=("both", "above", "below"), default="both",
                   help="which band edge the Kedot detectors fire on (expected adaptation: above; "
                        "default: %(default)s)")
    g.add_argument("--detect-from", type=float, default=0.0, metavar="S",
                   help="detectors ignore samples earlier than this after the first one [s] "
                        "(default: %(default)s)")


def _config(args, detectors: List[Detector]) -> Config:
    return Config(lam=args.lam, theta0=tuple(args.theta0), p0=args.p0, nk=args.nk,
                  t_start=args.t_start, T=args.T, trace_max=args.trace_max,
                  input_limit=args.input_limit, detect_from=args.detect_from,
                  detectors=detectors)


def _detectors(args, methods: Sequence[str], centres: Dict[str, float]) -> List[Detector]:
    delta = {"Ke": args.delta_ke, "Kedot": args.delta_kedot}
    side = {"Ke": args.side_ke, "Kedot": args.side_kedot}
    out = []
    for m in methods:
        for p in _PARAMS:
            out.append(Detector(param=p, method=m, delta=delta[p], dT=args.dT, n_s=args.n_s,
                                centre=centres.get(p, 0.0) if m == "TICA" else 0.0, side=side[p]))
    return out


_OPTION = {"lam": "--lambda", "theta0": "--theta0", "p0": "--p0", "nk": "--nk",
           "t_start": "--t-start", "T": "--T", "trace_max": "--trace-max",
           "input_limit": "--input-limit", "detect_from": "--detect-from"}


def _culprits(config: Config, precision: str) -> List[str]:
    """Which options make libtvid reject ``config``: its status code does not say, so try each
    setting alone on top of the defaults (a few microseconds per try)."""
    bad = []
    base = Config(detectors=[])
    for f, opt in _OPTION.items():
        try:
            Pipeline(replace(base, **{f: getattr(config, f)}), precision)
        except (TvidError, ValueError, ZeroDivisionError):
            bad.append(f"{opt} {getattr(config, f)}")
    for d in config.detectors:
        try:
            Pipeline(replace(base, detectors=[d]), precision)
        except (TvidError, ValueError, ZeroDivisionError):
            bad.append(f"detector {d.name} (delta {d.delta:g}, dT {d.dT:g} s, n_s {d.n_s})")
    return bad


def _pipeline(config: Config, precision: str) -> Pipeline:
    if not config.T > 0:
        raise CliError(f"--T must be positive, got {config.T:g}")
    try:
        return Pipeline(config, precision)
    except (TvidError, ValueError) as exc:       # libtvid's config check, or a count out of range
        bad = _culprits(config, precision)
        hint = f" (rejected: {'; '.join(bad)})" if bad else ""
        raise CliError(f"invalid hyperparameters: {exc}{hint}") from None


def tica_centres(e: np.ndarray, u: np.ndarray, t: np.ndarray, config: Config,
                 precision: str = "double", t_from: float = 10.0) -> Tuple[Dict[str, float], RunResult]:
    """TICA band centres from a time-invariant reference run: the mean of the valid identified
    ``Ke`` and ``Kedot`` at ``t >= t_from`` (paper §2.4: a-priori, from time-invariant runs)."""
    res = _pipeline(replace(config, detectors=[]), precision).run(e, u)
    m = res.valid & (np.asarray(t) >= t_from)
    if not m.any():
        raise CliError(f"the reference run has no valid identified samples after t = {t_from:g} s")
    return {"Ke": float(np.mean(res.Ke[m])), "Kedot": float(np.mean(res.Kedot[m]))}, res


def estimate_columns(t: np.ndarray, res: RunResult, T: float = 0.01) -> Dict[str, np.ndarray]:
    """Per-sample output columns of ``identify``: estimates, validity and each detector's
    band centre (NaN where the band is not valid), raw flag and confirmed flag
    (1 from the confirmation sample on, as an online consumer would see it)."""
    cols: Dict[str, np.ndarray] = {"t": t}
    for i, n in enumerate(("a1", "a2", "b0", "b1")):
        cols[n] = res.theta[:, i]
    for n in ("Ke", "Kedot", "zeta", "omega"):
        cols[n] = getattr(res, n)
    cols["valid"] = res.valid
    cols["valid_nm"] = res.valid_nm
    k = np.arange(t.size)
    k0 = int(round(res.t[0] / T))      # onset/confirmation are pipeline sample counts
    for d in res.detections:
        n = d.detector.name
        cols[f"{n}_centre"] = d.centre
        cols[f"{n}_raw"] = d.raw
        cols[f"{n}_confirmed"] = (k + k0 >= d.confirmation) if d.confirmed else np.zeros(t.size, bool)
    return cols


def _detector_rows(res: RunResult, t0: float) -> List[dict]:
    """Detector results as dicts; times are on the input's time base (``t0`` = first sample)."""
    rows = []
    for d in res.detections:
        rows.append({
            "name": d.detector.name, "param": d.detector.param, "method": d.detector.method,
            "delta": d.detector.delta, "dT": d.detector.dT, "side": d.detector.side,
            "n_s": d.detector.n_s if d.detector.method == "MA" else None,
            "centre": d.detector.centre if d.detector.method == "TICA" else None,
            "confirmed": d.confirmed,
            "onset_time": None if d.onset_time is None else t0 + d.onset_time,
            "confirmation_time": None if d.confirmation_time is None else t0 + d.confirmation_time,
            "raw_samples": int(np.count_nonzero(d.raw)),
        })
    return rows


# --- subcommands -----------------------------------------------------------------------------

def _cmd_simulate(args) -> int:
    from .sim import PilotParams, Scenario, simulate

    over = {k: v for k, v in (("tau", args.tau), ("ke_before", args.ke), ("kedot_before", args.kedot),
                              ("ke_after", args.ke_after), ("kedot_after", args.kedot_after),
                              ("zeta_nm", args.zeta_nm), ("omega_nm", args.omega_nm))
            if v is not None}
    over["remnant_ratio"] = args.remnant
    try:
        pilot = PilotParams.default(args.condition, **over)
        if args.constant:       # keep the "before" pilot throughout: no adaptation
            pilot.ke_after, pilot.kedot_after = pilot.ke_before, pilot.kedot_before
        sc = Scenario(condition=args.condition, run_in=args.run_in, seed=args.seed)
        res = simulate(sc, pilot)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    _write(args.out, "run", res.to_csv)
    m = res.measurement()
    rms = lambda x: float(np.sqrt(np.mean(x[m] ** 2)))
    button = "none" if math.isnan(res.t_button) else f"{res.t_button:.2f} s"
    print(f"wrote {args.out}: {args.condition}, {len(res.t)} samples ({len(res.t) / sc.fs:.2f} s), "
          f"CE change {res.t_change:.2f} s, button {button}, pilot "
          f"{'adapting' if pilot.adapts and sc.g is not None else 'constant'} (nk_true {res.nk_true}), remnant ratio "
          f"{res.remnant_ratio:.3f}, RMS e {rms(res.e):.3f} deg, u {rms(res.u):.3f}")
    return EXIT_OK


def _check_time_options(args) -> None:
    if not args.T > 0:
        raise CliError(f"--T must be positive, got {args.T:g}")
    if not getattr(args, "tol", 0.0) >= 0:
        raise CliError(f"--tol must not be negative, got {args.tol:g}")


def _cmd_identify(args) -> int:
    _check_time_options(args)
    methods = list(dict.fromkeys(args.method))          # keep order, drop repeats
    if args.out is None and args.summary_json is None and args.plot is None:
        raise CliError("nothing to write: give --out (and/or --summary-json, --plot)")
    cols = read_run(args.inp, ("t", "e", "u"), T=args.T, tol=args.tol,
                    optional=_TRUTH_COLUMNS if args.plot else ())
    centres: Dict[str, float] = {}
    if "TICA" in methods:
        if args.reference is not None:
            ref = read_run(args.reference, ("t", "e", "u"), T=args.T, tol=args.tol)
            centres, _ = tica_centres(ref["e"], ref["u"], ref["t"], _config(args, []),
                                      args.precision, args.reference_from)
            print(f"TICA centres from {args.reference} (mean of valid estimates, "
                  f"t >= {args.reference_from:g} s): Ke {centres['Ke']:.4f}, "
                  f"Kedot {centres['Kedot']:.4f}")
        for p, v in (("Ke", args.centre_ke), ("Kedot", args.centre_kedot)):
            if v is not None:
                centres[p] = v      # an explicit centre overrides the reference
        missing = [f"--centre-{p.lower()}" for p in _PARAMS if p not in centres]
        if missing:
            raise CliError(f"TICA needs a fixed band centre: give {' and '.join(missing)} "
                           f"or --reference TI_RUN.csv")
    config = _config(args, _detectors(args, methods, centres))
    pl = _pipeline(config, args.precision)
    res = pl.run(cols["e"], cols["u"])
    t = cols["t"]
    if args.out is not None:
        _write(args.out, "estimates", lambda p: write_columns(p, estimate_columns(t, res, config.T)))

    n = t.size
    nv, nnm = int(res.valid.sum()), int(res.valid_nm.sum())
    print(f"identified {n} samples ({t[0]:.2f}-{t[-1]:.2f} s, {args.precision}): Ke/Kedot valid on "
          f"{nv} ({100.0 * nv / n:.1f}%), zeta/omega on {nnm} ({100.0 * nnm / n:.1f}%), "
          f"{pl.rejected} rejected" + (f"; wrote {args.out}" if args.out else ""))
    rows = _detector_rows(res, float(t[0]))
    print(_table([[r["name"], _fmt(r["centre"], ".4f", "moving mean"), f"{r['delta']:g}", r["side"],
                   _fmt(r["onset_time"]), _fmt(r["confirmation_time"]),
                   "" if r["confirmed"] else "no confirmed detection"] for r in rows],
                 ["detector", "centre", "delta", "side", "onset [s]", "confirmed [s]", ""]))
    if args.summary_json is not None:
        summary = {"input": os.fspath(args.inp), "samples": n, "T": args.T,
                   "precision": args.precision, "valid": nv, "valid_nm": nnm,
                   "rejected": pl.rejected, "config": _config_dict(config), "detectors": rows}
        _write(args.summary_json, "summary", lambda p: _write_json(p, summary))
    if args.plot is not None:
        from .plots import plot_run
        _write(args.plot, "plot", lambda p: plot_run(cols, res, p, title=f"tvid identify: {args.inp}"))
    return EXIT_OK


def _write_json(path: str, obj) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=2)
        fh.write("\n")


def _config_dict(c: Config) -> dict:
    return {"lambda": c.lam, "theta0": list(c.theta0), "p0": c.p0, "nk": c.nk, "t_start": c.t_start,
            "T": c.T, "trace_max": c.trace_max, "input_limit": c.input_limit,
            "detect_from": c.detect_from}


def _median(x: np.ndarray, m: np.ndarray) -> Optional[float]:
    return float(np.median(x[m])) if m.any() else None


def _cmd_demo(args) -> int:
    import time

    from .sim import PilotParams, Scenario, simulate

    t_wall = time.perf_counter()
    _check_time_options(args)
    out_dir = args.out_dir
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create output directory {out_dir}: {exc.strerror or exc}") from None
    cond, run_in, seed, ref_seed = args.condition, args.run_in, args.seed, args.seed + 1
    try:
        pilot = PilotParams.default(cond, remnant_ratio=args.remnant)
        sim = simulate(Scenario(cond, run_in=run_in, seed=seed), pilot)
        # The TICA reference: the same pilot on the stable CE, another noise realisation.
        ref = simulate(Scenario("TI", run_in=run_in, seed=ref_seed), PilotParams.default("TI", remnant_ratio=args.remnant))
    except ValueError as exc:
        raise CliError(str(exc)) from None
    base = _config(args, [])
    centres, _ = tica_centres(ref.e, ref.u, ref.t, base, args.precision, t_from=run_in)
    config = _config(args, _detectors(args, ("MA", "TICA"), centres))
    pl = _pipeline(config, args.precision)
    res = pl.run(sim.e, sim.u)

    t, tc, tb = sim.t, sim.t_change, sim.t_button
    print(f"tvid demo: {cond}, default pilot, remnant ratio {sim.remnant_ratio:.2f}, run-in "
          f"{run_in:g} s, seed {seed}, {args.precision} precision")
    print(f"CE change at t = {tc:.2f} s (M = {sim.scenario.m:.2f} s into the measurement window), "
          f"button press at {tb:.2f} s; TICA centres from a TI run (seed {ref_seed}, t >= "
          f"{run_in:g} s): Ke {centres['Ke']:.4f}, Kedot {centres['Kedot']:.4f}")
    before = (t >= tc - 10.0) & (t < tc)
    after = t >= t[-1] - 10.0 + 0.5 * config.T
    rows = []
    for p, truth in (("Ke", sim.ke), ("Kedot", sim.kedot), ("zeta", sim.zeta), ("omega", sim.omega)):
        v = res.valid_nm if p in ("zeta", "omega") else res.valid
        tr = getattr(res, p)
        rows.append([p, _fmt(_median(truth, before), ".4g"), _fmt(_median(tr, before & v), ".4g"),
                     _fmt(_median(truth, after), ".4g"), _fmt(_median(tr, after & v), ".4g")])
    print("\nmedians over valid samples: before = 10 s before the change, after = last 10 s")
    print(_table(rows, ["param", "true before", "ident. before", "true after", "ident. after"]))
    nv = int(res.valid.sum())
    print(f"Ke/Kedot valid on {nv} of {t.size} samples ({100.0 * nv / t.size:.1f}%; "
          f"estimation starts at {config.t_start:g} s)")

    t_hi = run_in + TP_LIMIT
    drows, verdicts = [], {}
    for r in _detector_rows(res, 0.0):
        td = r["onset_time"] if args.score_on == "onset" else r["confirmation_time"]
        verdicts[r["name"]] = v = score(td, tc, run_in)
        on, cf = r["onset_time"], r["confirmation_time"]
        drows.append([r["name"], _fmt(r["centre"], ".4f", "moving"), _fmt(on), _fmt(cf),
                      _fmt(None if on is None else on - tc, "+.2f"),
                      _fmt(None if cf is None else cf - tc, "+.2f"),
                      _fmt(None if cf is None else cf - tb, "+.2f"), v])
    print(f"\ndetectors (delta Ke {args.delta_ke:g}, delta Kedot {args.delta_kedot:g}, dT {args.dT:g} s, "
          f"n_s {args.n_s}); TP when {tc:.2f} < t_d < {t_hi:.2f} s, t_d = {args.score_on}")
    print(_table(drows, ["detector", "centre", "onset [s]", "confirmed [s]", "onset-change",
                         "conf.-change", "conf.-button", "score"]))

    _write(os.path.join(out_dir, "run.csv"), "run", sim.to_csv)
    _write(os.path.join(out_dir, "estimates.csv"), "estimates",
           lambda p: write_columns(p, estimate_columns(t, res, config.T)))
    written = ["run.csv", "estimates.csv"]
    if not args.no_plot:
        from .plots import plot_run
        png = os.path.join(out_dir, "demo.png")
        title = (f"{cond}: online pilot identification and adaptation detection\n"
                 f"run-in {run_in:g} s, seed {seed}, remnant ratio {sim.remnant_ratio:.2f};  "
                 f"δKe {args.delta_ke:g}, δKedot {args.delta_kedot:g}, ΔT {args.dT:g} s, "
                 f"n_s {args.n_s}, λ {args.lam:g}, nk {args.nk}")
        _write(png, "plot", lambda p: plot_run(sim, res, p, tp_window=(tc, t_hi), title=title))
        written.append("demo.png")
    print(f"\nwrote {', '.join(os.path.join(out_dir, w) for w in written)} "
          f"({time.perf_counter() - t_wall:.1f} s)")
    return EXIT_OK


def _cmd_bench(argv: Sequence[str]) -> int:
    import importlib

    try:
        bench = importlib.import_module(__package__ + ".bench")
    except ModuleNotFoundError as exc:
        if exc.name == __package__ + ".bench":
            _error("'tvid bench' needs the module tvid.bench, which this installation does not "
                   "have (reinstall host_tools from a tree that contains tvid/bench.py)")
            return EXIT_INPUT
        _error(f"'tvid bench' cannot start: tvid.bench needs {exc.name!r}, which is not installed")
        return EXIT_INPUT
    if not hasattr(bench, "main"):
        _error("tvid.bench has no main(argv) entry point")
        return EXIT_FAIL
    try:
        rc = bench.main(list(argv))
    except SystemExit as exc:           # its argparse: --help, usage errors
        return _exit_code(exc)
    return EXIT_OK if rc is None else int(rc)


# --- parser and entry point -------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    """The full argparse parser (exposed for documentation and tests)."""
    ap = argparse.ArgumentParser(
        prog="tvid", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Online identification of pilot adaptation (libtvid host tools): RLS-ARX "
                    "pilot identification at 100 Hz, inverse-ZOH retrieval of Ke, Kedot, zeta_nm, "
                    "omega_nm, and MA/TICA adaptation detection.",
        epilog="Run 'tvid COMMAND --help' for the options of a command. Exit status: 0 ok, "
               "2 unusable input or options, 1 unexpected failure.")
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    s = sub.add_parser("simulate", help="simulate one closed-loop tracking run to CSV",
                       description="Simulate one compensatory pitch-tracking run (plant, forcing "
                                   "function, synthetic pilot with remnant) and write it as CSV: "
                                   "t,ft,e,u,y,ke_true,kedot_true,zeta_true,omega_true.")
    s.add_argument("--condition", choices=("TV12F", "TV12S", "TI"), default="TV12F",
                   help="TV12F sudden / TV12S gradual CE degradation, TI time-invariant (default: %(default)s)")
    s.add_argument("--run-in", type=float, default=0.0, metavar="S",
                   help="run-in before the 81.92 s measurement window [s] (default: %(default)s)")
    s.add_argument("--seed", type=int, default=0, help="remnant noise seed (default: %(default)s)")
    s.add_argument("--remnant", type=float, default=0.15, metavar="R",
                   help="remnant ratio var(n)/var(u) on the measurement window, 0 = none (default: %(default)s)")
    s.add_argument("--constant", action="store_true",
                   help="non-adapting pilot: keeps its 'before' parameters after the CE change")
    pg = s.add_argument_group("pilot parameters (default: published sudden-condition values)")
    pg.add_argument("--tau", type=float, help="pilot delay [s], rounded to whole samples (default 0.28)")
    pg.add_argument("--ke", type=float, help="Ke before the change (default 0.09)")
    pg.add_argument("--kedot", type=float, help="Kedot before the change [s] (default 0.036)")
    pg.add_argument("--ke-after", type=float, help="Ke after adaptation (default 0.07)")
    pg.add_argument("--kedot-after", type=float, help="Kedot after adaptation [s] (default 0.08)")
    pg.add_argument("--zeta-nm", type=float, help="neuromuscular damping (default 0.35)")
    pg.add_argument("--omega-nm", type=float, help="neuromuscular frequency [rad/s] (default 11.25)")
    s.add_argument("--out", required=True, metavar="RUN.csv", help="output CSV file")
    s.set_defaults(func=_cmd_simulate)

    i = sub.add_parser("identify", help="identify the pilot and detect adaptation in a CSV run",
                       description="Run the libtvid pipeline on a CSV run (header row; columns t, e, u "
                                   "required, others ignored; t uniformly spaced at T) and write the "
                                   "per-sample estimates: t,a1,a2,b0,b1,Ke,Kedot,zeta,omega,valid,"
                                   "valid_nm, then <detector>_centre,_raw,_confirmed for each "
                                   "detector (e.g. MA-Kedot_raw). Detectors are built for Ke and "
                                   "Kedot per --method. Prints each detector's onset and "
                                   "confirmation time (on the input's time base).")
    i.add_argument("--in", dest="inp", required=True, metavar="RUN.csv", help="input CSV run")
    i.add_argument("--out", metavar="EST.csv", help="output CSV of per-sample estimates")
    i.add_argument("--summary-json", metavar="PATH", help="also write the detector summary as JSON")
    i.add_argument("--plot", metavar="PNG", help="also draw the run and detections (Fig. 6/7 style)")
    i.add_argument("--tol", type=float, default=SPACING_TOL, metavar="S",
                   help="allowed deviation of t from the uniform grid [s] (default: %(default)g)")
    _add_rls_args(i)
    _add_detector_args(i)
    tg = i.add_argument_group("detection method and TICA reference")
    tg.add_argument("--method", nargs="+", choices=("MA", "TICA"), default=["MA"],
                    help="detection method(s): MA moving average, TICA fixed a-priori centre "
                         "(default: MA)")
    tg.add_argument("--centre-ke", type=float, metavar="C", help="TICA band centre on Ke")
    tg.add_argument("--centre-kedot", type=float, metavar="C", help="TICA band centre on Kedot [s]")
    tg.add_argument("--reference", metavar="TI.csv",
                    help="time-invariant reference run: TICA centres = mean of its valid "
                         "identified Ke, Kedot (explicit --centre-* override)")
    tg.add_argument("--reference-from", type=float, default=10.0, metavar="S",
                    help="average the reference from this time on [s] (default: %(default)s)")
    i.set_defaults(func=_cmd_identify)

    d = sub.add_parser("demo", help="simulate, identify and plot one TV12F run (paper Fig. 5/6)",
                       description="Simulate one run of the default pilot (remnant 0.15), identify "
                                   "it with the paper's defaults plus TICA detectors centred on a "
                                   "time-invariant run of the same pilot (another seed), print "
                                   "true vs identified parameters and each detector's times and "
                                   "TP/FP/FN score, and write run.csv, estimates.csv and demo.png.")
    d.add_argument("--out-dir", default="tvid-demo", metavar="DIR",
                   help="output directory, created if needed (default: %(default)s)")
    d.add_argument("--seed", type=int, default=1, help="noise seed; the TI reference uses seed+1 (default: %(default)s)")
    d.add_argument("--condition", choices=("TV12F", "TV12S"), default="TV12F",
                   help="CE degradation: sudden or gradual (default: %(default)s)")
    d.add_argument("--run-in", type=float, default=10.0, metavar="S", help="run-in [s] (default: %(default)s)")
    d.add_argument("--remnant", type=float, default=0.15, metavar="R",
                   help="remnant ratio (default: %(default)s)")
    d.add_argument("--score-on", choices=("onset", "confirmation"), default="confirmation",
                   help="which time is t_d in the TP rule M < t_d < 60 s (default: %(default)s)")
    d.add_argument("--no-plot", action="store_true", help="skip demo.png (no matplotlib needed)")
    _add_rls_args(d)
    _add_detector_args(d)
    d.set_defaults(func=_cmd_demo)

    sub.add_parser("bench", help="benchmarks and experiment runs (tvid.bench; 'tvid bench --help')",
                   add_help=False)
    for entry in SUBCOMMANDS:
        _resolve(entry)(sub)
    return ap


# Further subcommands, one line each: "module:function" (module relative to this package or
# absolute); the function receives the argparse subparsers object, adds its parser and sets
# ``func`` (a handler returning the exit status; raise CliError for unusable input -> exit 2).
SUBCOMMANDS: List[str] = [
    ".experiment:add_parser",      # tvid experiment
    ".tune:add_parser",            # tvid tune
    ".report:add_parser",          # tvid report
    ".hil:add_parsers",            # tvid hil, tvid hil-bench, tvid monitor
]


def _resolve(entry: str):
    import importlib

    mod, _, fn = entry.partition(":")
    module = importlib.import_module(mod, __package__) if mod.startswith(".") else importlib.import_module(mod)
    return getattr(module, fn)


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
    if argv and argv[0] == "bench":
        # Delegate before parsing: every option after 'bench' belongs to tvid.bench.
        return _cmd_bench(argv[1:])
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
