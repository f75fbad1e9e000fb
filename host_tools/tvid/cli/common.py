# SPDX-License-Identifier: MIT
"""What the ``tvid`` subcommands share: the usage error, the estimator, detector and sweep
options, building a pipeline from them with a precise error, a pipeline run as output columns
and detector rows (``identify``, ``demo``), and writing output files. No subcommand module
imports another's."""
from __future__ import annotations

import argparse
import errno
import json
from dataclasses import replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid.experiment.executor import Executor, make_executor
from tvid.csvio import SPACING_TOL, read_run_file
from tvid.lib.pipeline import (DETECTORS_MAX, ESTIMATORS, PAPER_DETECTOR, Config, Detector, DetectorKind,
                                Pipeline, RunResult, TvidError, Verdict)

EXIT_OK, EXIT_FAIL, EXIT_INPUT = 0, 1, 2
DETECTED_PARAMS = ("Ke", "Kedot")   # the two detected parameters (paper §2.4)


class CliError(Exception):
    """Unusable input or options: reported as ``tvid: error: ...`` with exit status 2."""


def write_output(path: str, what: str, fn) -> None:
    """Run the writer ``fn(path)``; a filesystem failure is the user's to fix, not a crash."""
    try:
        fn(path)
    except OSError as exc:
        raise CliError(f"cannot write {what} {path}: {exc.strerror or exc}") from None


def write_json(path: str, obj) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=2)
        fh.write("\n")


def add_sweep_args(g) -> None:
    """``--jobs`` and ``--scheduler``: where a sweep's independent work items run."""
    g.add_argument("--jobs", type=int, default=2, metavar="N",
                   help="worker processes (default: %(default)s; 1 = in-process)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the work items on the Dask cluster of this scheduler (e.g. "
                        "tcp://host:8786; needs tvid[dist]) instead of --jobs local processes; "
                        "the results are the same")


def executor_from_args(args) -> Executor:
    """The executor of ``--jobs`` / ``--scheduler`` (a context manager)."""
    if args.jobs < 1:
        raise CliError(f"--jobs must be at least 1, got {args.jobs}")
    try:
        return make_executor(args.jobs, getattr(args, "scheduler", None))
    except (RuntimeError, OSError, TimeoutError, ValueError) as exc:
        raise CliError(f"--scheduler {args.scheduler}: {exc}") from None


def add_rls_args(p: argparse.ArgumentParser) -> None:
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


def add_estimator_args(p: argparse.ArgumentParser) -> None:
    """--estimator and the IV's tracking options, as tvid identify offers them (for the commands
    that identify recorded or live runs the way identify does: tvid lab, tvid score)."""
    g = p.add_argument_group("estimator")
    g.add_argument("--estimator", choices=tuple(ESTIMATORS), default="arx",
                   help="arx = the paper's RLS-ARX; iv = the closed-loop instrumental-variable "
                        "estimator, bias-free under remnant (needs the forcing function ft; "
                        "docs/ESTIMATORS.md) (default: %(default)s)")
    g.add_argument("--iv-boost", type=float, default=0.0, metavar="LAMBDA",
                   help="with --estimator iv: forget b0, b1 with LAMBDA while the identified vehicle "
                        "changes and --iv-boost-samples after (0.98 recommended: Kedot t90 about 2 s "
                        "instead of 6-7 s; docs/ESTIMATORS.md, IV-T) (default: %(default)s, off)")
    g.add_argument("--iv-boost-samples", type=int, default=300, metavar="N",
                   help="samples the boost lasts after the vehicle's change (default: %(default)s)")
    g.add_argument("--iv-hold", action="store_true",
                   help="with --estimator iv: where an update leaves an implausible theta, output "
                        "the last plausible IV estimate (stale, but no invalid retrieval)")


def add_detector_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("detection hyperparameters (paper §2.4 defaults)")
    g.add_argument("--delta-ke", type=float, default=PAPER_DETECTOR["delta"]["Ke"], metavar="D",
                   help="band half-width on Ke (default: %(default)s)")
    g.add_argument("--delta-kedot", type=float, default=PAPER_DETECTOR["delta"]["Kedot"], metavar="D",
                   help="band half-width on Kedot [s] (default: %(default)s)")
    g.add_argument("--dT", dest="dT", type=float, default=PAPER_DETECTOR["dT"], metavar="S",
                   help="minimum time outside the band for a confirmed detection [s] (default: %(default)s)")
    g.add_argument("--n-s", dest="n_s", type=int, default=PAPER_DETECTOR["n_s"], metavar="N",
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


def config_from_args(args, detectors: List[Detector]) -> Config:
    return Config(lam=args.lam, theta0=tuple(args.theta0), p0=args.p0, nk=args.nk,
                  t_start=args.t_start, T=args.T, trace_max=args.trace_max,
                  input_limit=args.input_limit, detect_from=args.detect_from,
                  detectors=detectors, estimator=getattr(args, "estimator", "arx"),
                  **_sigma_options(args), **_iv_options(args))


def _iv_options(args) -> dict:
    """identify's IV tracking options (tvid_iv.h boost and hold); other commands have none."""
    return {"iv_boost": float(getattr(args, "iv_boost", 0.0)),
            "iv_boost_samples": int(getattr(args, "iv_boost_samples", 300)),
            "iv_hold": bool(getattr(args, "iv_hold", False))}


def _sigma_options(args) -> dict:
    """identify's --sigma / --sigma-level (a level implies --sigma); other commands have neither."""
    level = getattr(args, "sigma_level", None)
    on = bool(getattr(args, "sigma", False)) or level is not None
    return {"sigma": on, **({} if level is None else {"sigma_level": level})}


def detectors_from_args(args, methods: Sequence[str], centres: Dict[str, float]) -> List[Detector]:
    delta = {"Ke": args.delta_ke, "Kedot": args.delta_kedot}
    side = {"Ke": args.side_ke, "Kedot": args.side_kedot}
    out = []
    for m in methods:
        for p in DETECTED_PARAMS:
            d = Detector(param=p, method=m, delta=delta[p], dT=args.dT, n_s=args.n_s, side=side[p])
            out.append(replace(d, centre=centres.get(p, 0.0)) if d.kind.fixed_centre else d)
    return out


_DETECTOR_OPTIONS = (("delta_ke", "--delta-ke"), ("delta_kedot", "--delta-kedot"), ("dT", "--dT"),
                     ("n_s", "--n-s"), ("side_ke", "--side-ke"), ("side_kedot", "--side-kedot"))


def setting_from_args(args):
    """The detector bank of ``--settings`` (None without it; tvid tune's tuned.json or a
    Setting.to_json() file); --method and the detection hyperparameter options may not be
    combined with it."""
    if args.settings is None:
        return None
    from tvid.experiment.runner import load_setting

    clash = ["--method"] if args.method is not None else []
    defaults = {"delta_ke": PAPER_DETECTOR["delta"]["Ke"], "delta_kedot": PAPER_DETECTOR["delta"]["Kedot"],
                "dT": PAPER_DETECTOR["dT"], "n_s": PAPER_DETECTOR["n_s"], "side_ke": "both",
                "side_kedot": "both"}
    clash += [opt for k, opt in _DETECTOR_OPTIONS if getattr(args, k) != defaults[k]]
    if clash:
        raise CliError(f"--settings gives the detector bank: drop {', '.join(clash)}")
    try:
        return load_setting(args.settings)
    except OSError as exc:
        raise CliError(f"cannot read settings {args.settings}: {exc.strerror or exc}") from None
    except (ValueError, KeyError, TypeError, TvidError) as exc:
        raise CliError(f"unusable settings file {args.settings}: {exc}") from None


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


def make_pipeline(config: Config, precision: str) -> Pipeline:
    if not config.T > 0:
        raise CliError(f"--T must be positive, got {config.T:g}")
    try:
        return Pipeline(config, precision)
    except (TvidError, ValueError) as exc:       # libtvid's config check, or a count out of range
        bad = _culprits(config, precision)
        hint = f" (rejected: {'; '.join(bad)})" if bad else ""
        raise CliError(f"invalid hyperparameters: {exc}{hint}") from None


def bus_error_hint(exc: BaseException, bus: str) -> str:
    """What to do about a bus that cannot be opened (no SocketCAN in the kernel, no interface)."""
    if getattr(exc, "errno", None) == errno.EAFNOSUPPORT:
        return " (this kernel has no SocketCAN: use --bus pipe, or tests/hil/run_hil.py's VM; see HIL.md)"
    if getattr(exc, "errno", None) == errno.ENODEV:
        return f" (no interface {bus}: modprobe vcan; ip link add dev {bus} type vcan; ip link set up {bus})"
    return ""


def check_time_options(args) -> None:
    if not args.T > 0:
        raise CliError(f"--T must be positive, got {args.T:g}")
    if not getattr(args, "tol", 0.0) >= 0:
        raise CliError(f"--tol must not be negative, got {args.tol:g}")


# --- a pipeline run as output: tvid identify and tvid demo -------------------------------------

def tica_centres(e: np.ndarray, u: np.ndarray, t: np.ndarray, config: Config,
                 precision: str = "double", t_from: float = 10.0, ft=None) -> Tuple[Dict[str, float], RunResult]:
    """TICA band centres from a time-invariant reference run: the mean of the valid identified
    ``Ke`` and ``Kedot`` at ``t >= t_from`` (paper §2.4: a-priori, from time-invariant runs), and
    of the lead time constant ``TL`` = Kedot / Ke where Ke > 0 (for a TICA detector on TL)."""
    res = make_pipeline(replace(config, detectors=[]), precision).run(e, u, ft)
    m = res.valid & (np.asarray(t) >= t_from)
    if not m.any():
        raise CliError(f"the reference run has no valid identified samples after t = {t_from:g} s")
    out = {"Ke": float(np.mean(res.Ke[m])), "Kedot": float(np.mean(res.Kedot[m]))}
    mt = m & (res.Ke > 0.0)
    if mt.any():
        out["TL"] = float(np.mean(res.Kedot[mt] / res.Ke[mt]))
    return out, res


def estimate_columns(t: np.ndarray, res: RunResult, T: float = 0.01, sigma: bool = False,
                     innov: bool = False) -> Dict[str, np.ndarray]:
    """Per-sample output columns of ``identify``: estimates, validity, with ``sigma`` the
    standard deviations (NaN where not computed) and the converging flag, each detector's
    band centre (NaN where the band is not valid), raw flag and confirmed flag
    (1 from the confirmation sample on, as an online consumer would see it), with ``innov``
    the innovation statistic (NaN where not valid), its raw and confirmed flags, and the
    bank's verdict (confirmed flag of its first confirmation)."""
    cols: Dict[str, np.ndarray] = {"t": t}
    for i, n in enumerate(("a1", "a2", "b0", "b1")):
        cols[n] = res.theta[:, i]
    for n in ("Ke", "Kedot", "zeta", "omega"):
        cols[n] = getattr(res, n)
    cols["valid"] = res.valid
    cols["valid_nm"] = res.valid_nm
    if sigma:
        for i, n in enumerate(("Ke", "Kedot", "zeta", "omega")):
            cols[f"sigma_{n}"] = res.sigma[:, i]
        cols["converging"] = res.converging
    k = np.arange(t.size)
    k0 = int(round(res.t[0] / T))      # onset/confirmation are pipeline sample counts

    def latched(v) -> np.ndarray:     # 1 from the confirmation sample on, as online
        return (k + k0 >= v.confirmation) if v is not None and v.confirmation is not None else np.zeros(t.size, bool)
    for d in res.detections:
        n = d.detector.name
        cols[f"{n}_centre"] = d.centre
        cols[f"{n}_raw"] = d.raw
        cols[f"{n}_confirmed"] = latched(d)
    if innov:
        cols["innov_stat"] = res.innov_stat
        cols["innov_raw"] = res.innov_raw
        cols["innov_confirmed"] = latched(res.innov_detection)
    cols["verdict"] = latched(res.verdict)
    return cols


def verdict_rows(res: RunResult, config: Config, t0: float) -> dict:
    """The innovation detector's result (None without one) and the bank's verdict, as dicts;
    times on the input's time base (``t0`` = first sample)."""
    def when(v):
        return {"confirmed": v is not None,
                "onset_time": None if v is None else t0 + v.onset_time,
                "confirmation_time": None if v is None else t0 + v.confirmation_time}
    innov = None
    if config.innov is not None:
        c = config.innov
        innov = {"directions": [list(d) for d in c.directions], "threshold": c.threshold,
                 "dwell": c.dwell, **when(res.innov_detection)}
    return {"innov": innov, "verdict": {"source": None if res.verdict is None else res.verdict.source,
                                        **when(res.verdict)}}


def detector_rows(res: RunResult, t0: float) -> List[dict]:
    """Detector results as dicts; times are on the input's time base (``t0`` = first sample)."""
    rows = []
    for d in res.detections:
        rows.append({
            "name": d.detector.name, "param": d.detector.param, "method": d.detector.method,
            "delta": d.detector.delta, "dT": d.detector.dT, "side": d.detector.side,
            "n_s": d.detector.n_s if d.detector.kind.windowed else None,
            "centre": d.detector.centre if d.detector.kind.fixed_centre else None,
            "confirmed": d.confirmed,
            "onset_time": None if d.onset_time is None else t0 + d.onset_time,
            "confirmation_time": None if d.confirmation_time is None else t0 + d.confirmation_time,
            "raw_samples": int(np.count_nonzero(d.raw)),
        })
    return rows


# --- the detector bank of identify's options: tvid identify, tvid lab, tvid score ----------------

def add_bank_args(p: argparse.ArgumentParser) -> None:
    """--method, --settings and the TICA reference (--centre-*, --reference)."""
    tg = p.add_argument_group("detection method and TICA reference")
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


def need_ft(args, cols, path) -> None:
    """--estimator iv needs the forcing function in the run file."""
    if getattr(args, "estimator", "arx") == "iv" and "ft" not in cols:
        raise CliError(f"--estimator iv needs the forcing function: {path} has no ft column or variable")


def bank_config(args, setting) -> Config:
    """The pipeline configuration of the options: RLS, detectors of --method or of ``setting``
    (``setting_from_args(args)``), TICA centres from --reference / --centre-*, the uncertainty on
    when a gated detector needs it."""
    if setting is not None:
        methods = list(dict.fromkeys(m for m, _ in setting.keys()))
    else:
        methods = list(dict.fromkeys(args.method or ["MA"]))   # keep order, drop repeats
    centres: Dict[str, float] = {}
    if any(DetectorKind.from_method(m).fixed_centre for m in methods):
        if args.reference is not None:
            ref = read_run_file(args.reference, ("t", "e", "u"), T=args.T,
                                tol=getattr(args, "tol", SPACING_TOL), optional=("ft",))
            need_ft(args, ref, args.reference)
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
    if setting is not None and setting.innov is not None:
        config = replace(config, innov=setting.innov)
    if any(d.gate for d in dets) and not config.sigma:
        config = replace(config, sigma=True)    # a gated detector of the bank needs the uncertainty
    return config


def bank_configs(config: Config) -> List[Config]:
    """``config`` split into pipelines of at most libtvid's TVID_DETECTORS_MAX detectors each
    (a tuned setting has 6): the same estimator configuration, the bank's detectors in order;
    the innovation detector in the first."""
    n_max = DETECTORS_MAX
    chunks = [config.detectors[i:i + n_max] for i in range(0, len(config.detectors), n_max)] or [[]]
    return [replace(config, detectors=ch, innov=config.innov if i == 0 else None) for i, ch in enumerate(chunks)]


def bank_verdict(res: RunResult, T: float) -> Optional[Verdict]:
    """The verdict of a bank run as several pipelines: libtvid's rule (tvid_pipeline.h) over
    them all, the first confirmation, detectors in bank order, then the innovation detector."""
    stages = [(d.confirmation, i, d.detector.name, d.onset) for i, d in enumerate(res.detections) if d.confirmed]
    if res.innov_detection is not None:
        v = res.innov_detection
        stages.append((v.confirmation, len(res.detections), v.source, v.onset))
    if not stages:
        return None
    conf, _, source, onset = min(stages)
    return Verdict(source, onset, conf, T)


def run_bank(config: Config, precision: str, e: np.ndarray, u: np.ndarray, ft=None):
    """The pipeline with ``config``'s detector bank: a bank larger than libtvid's
    TVID_DETECTORS_MAX runs as several pipelines of the same configuration on the same input
    (:func:`bank_configs`; identical estimates: the estimator does not depend on the detectors),
    the detections concatenated in bank order. Returns (first pipeline, result)."""
    cfgs = bank_configs(config)
    pl = make_pipeline(cfgs[0], precision)
    res = pl.run(e, u, ft)
    if len(cfgs) == 1:
        return pl, res
    dets = list(res.detections)
    for c in cfgs[1:]:
        dets += make_pipeline(c, precision).run(e, u, ft).detections
    whole = replace(res, detections=dets)
    return pl, replace(whole, verdict=bank_verdict(whole, config.T))
