# SPDX-License-Identifier: MIT
"""``tvid hil``: one hardware-in-the-loop run of the plant simulator against tvid-fw."""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from tvid.bus.hil import run
from tvid.bus.stream import FAULTS, parse_fault
from tvid.bus.summary import summary
from tvid.cli.common import (DETECTED_PARAMS, CliError, add_detector_args, bus_error_hint, detectors_from_args,
                             setting_from_args)
from tvid.lib.pipeline import DETECTORS_MAX, Config, DetectorKind
from tvid.sim.plant import Scenario


def _progress_bar(total: int, enable: bool):
    if not enable:
        return None, lambda: None
    try:
        from tqdm import tqdm
    except ImportError:
        return None, lambda: None
    bar = tqdm(total=total, unit="sample", leave=False, file=sys.stderr)
    state = {"n": 0}

    def cb(done, n):
        bar.update(done - state["n"])
        state["n"] = done
    return cb, bar.close


def _picked(args, setting):
    """The (method, param) keys of the ``--settings`` detectors that ``--pick`` names
    (METHOD-PARAM, at most the firmware's bank size), in that order."""
    names = {f"{m}-{p}": (m, p) for m, p in setting.keys()}
    if not args.pick:
        raise CliError(f"--settings needs --pick: up to {DETECTORS_MAX} of {', '.join(names)}")
    if len(args.pick) > DETECTORS_MAX:
        raise CliError(f"--pick: the firmware's bank holds at most {DETECTORS_MAX} detectors, "
                       f"got {len(args.pick)}")
    unknown = [n for n in args.pick if n not in names]
    if unknown:
        raise CliError(f"--pick {' '.join(unknown)}: not in {args.settings} ({', '.join(names)})")
    return [names[n] for n in dict.fromkeys(args.pick)]


def _innov_config(args, T: float):
    """``--innov-dir`` (repeatable) and its settings as a tvid.Innovation, None without it."""
    from tvid.lib.innov import DIRS_MAX, INNOV_DEFAULTS, Innovation
    if not args.innov_dir:
        if args.innov_threshold is not None or args.innov_dwell is not None:
            raise CliError("--innov-threshold / --innov-dwell need the innovation detector: give --innov-dir")
        return None
    if len(args.innov_dir) > DIRS_MAX:
        raise CliError(f"--innov-dir: at most {DIRS_MAX} directions, got {len(args.innov_dir)}")
    dirs = []
    for spec in args.innov_dir:
        try:
            d = tuple(float(x) for x in spec.split(","))
        except ValueError:
            d = ()
        if len(d) != 4 or not all(np.isfinite(d)) or not any(d):
            raise CliError(f"--innov-dir: need four numbers A1,A2,B0,B1, finite and not all 0, got {spec!r}")
        dirs.append(d)
    dwell = INNOV_DEFAULTS["dwell"] if args.innov_dwell is None else int(round(args.innov_dwell / T))
    threshold = INNOV_DEFAULTS["threshold"] if args.innov_threshold is None else args.innov_threshold
    if dwell < 1 or not threshold > 0:
        raise CliError("--innov-dwell must be at least one sample and --innov-threshold > 0")
    return Innovation(directions=tuple(dirs), threshold=threshold, dwell=dwell)


def _hil_config(args) -> Config:
    centres = {}
    if args.centre_ke is not None:
        centres["Ke"] = args.centre_ke
    if args.centre_kedot is not None:
        centres["Kedot"] = args.centre_kedot
    if set(centres) == {"Ke", "Kedot"} and centres["Ke"] > 0.0:
        centres["TL"] = centres["Kedot"] / centres["Ke"]
    setting = setting_from_args(args)
    if setting is None and args.pick:
        raise CliError("--pick chooses among the detectors of --settings: give --settings TUNED.json")
    if setting is None:
        methods = args.method or ["MA"]
        keys = [(m, p) for m in methods for p in DETECTED_PARAMS]
    else:
        keys = _picked(args, setting)
    fixed = sorted({m for m, p in keys if DetectorKind.from_method(m).fixed_centre and p not in centres})
    if fixed:
        raise CliError(f"{'/'.join(fixed)} needs --centre-ke and --centre-kedot (the firmware's "
                       "fixed centres; TL's is their ratio)")
    dets = (detectors_from_args(args, methods, centres) if setting is None else
            [setting.detector(m, p, centres.get(p, 0.0) if DetectorKind.from_method(m).fixed_centre else 0.0) for m, p in keys])
    if args.retrieve_every < 1:
        raise CliError(f"--retrieve-every: need a whole number >= 1, got {args.retrieve_every}")
    if args.retrieve_every > 1:
        dets = []                       # a sparse retrieval serves no parameter detector
    return Config(lam=args.lam, p0=args.p0, nk=args.nk, t_start=args.t_start, T=args.T,
                  trace_max=args.trace_max, input_limit=args.input_limit, detect_from=args.detect_from,
                  detectors=dets, innov=_innov_config(args, args.T), retrieve_every=args.retrieve_every,
                  sigma=args.sigma or args.sigma_level is not None or any(d.gate for d in dets),
                  **({} if args.sigma_level is None else {"sigma_level": args.sigma_level}))


def _cmd_hil(args) -> int:
    try:
        faults = [parse_fault(s) for s in args.fault]
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.bus == "pipe" and any(f.name == "down" for f in faults):
        raise CliError("fault 'down' needs a SocketCAN interface (--bus vcan0): a pipe cannot go down")
    config = _hil_config(args)
    cb, done = _progress_bar(1, False)
    try:
        n = args.samples or Scenario(args.condition, run_in=args.run_in).n_samples
        cb, done = _progress_bar(n, not args.no_progress and sys.stderr.isatty())
        h = run(args.bus, condition=args.condition, run_in=args.run_in, seed=args.seed,
                remnant=args.remnant, samples=args.samples, config=config, faults=faults,
                fault_seed=args.fault_seed, mode="realtime" if args.realtime else "lockstep",
                window=args.window, reorder=args.fw_reorder, max_hold=args.max_hold,
                gap_timeout=args.gap_timeout, fw=args.fw, spawn=not args.no_spawn,
                log_path=args.log, timeout=args.timeout, progress=cb, ft=args.ft)
    except FileNotFoundError as exc:
        raise CliError(str(exc)) from None
    except (RuntimeError, OSError) as exc:
        raise CliError(f"hil run over {args.bus} failed: {exc}{bus_error_hint(exc, args.bus)}") from None
    finally:
        done()
    info = summary(h)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(info, fh, indent=2, default=lambda o: o.item() if hasattr(o, "item") else str(o))
            fh.write("\n")
    ok = (h.frames_ok and h.counters_ok is not False and not h.stream.stalled
          and (h.offline is None or h.offline["identical"]))
    if not ok:
        print("tvid hil: FAILED: the firmware's outputs or counters differ from the expected ones",
              file=sys.stderr)
    return 0 if ok else 1


def add_parser(subparsers) -> None:
    """Register ``tvid hil``."""
    d = Config()
    h = subparsers.add_parser(
        "hil", help="run the plant simulator against tvid-fw over CAN (vcan0 or the pipe)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Hardware-in-the-loop run: simulate a tracking run, send its e/u frames to the "
                    "firmware tvid-fw over SocketCAN (--bus vcan0) or the candump pipe (--bus pipe), "
                    "record every frame both ways to a candump -L log, compare the outputs frame by "
                    "frame with the firmware's own node (tvid_node) run on the host and "
                    "(fault-free) bit for bit with the offline tvid.Pipeline on the float32 "
                    "inputs, check the firmware's exact counters, "
                    "score the detections and print the summary.",
        epilog="faults (--fault NAME=VALUE, repeatable):\n" + "\n".join(
            f"  {k:8s} {v}" for k, v in FAULTS.items()) +
            "\n\nexit status: 0 all checks passed, 1 a check failed, 2 unusable options or set-up")
    h.add_argument("--bus", default="pipe", metavar="pipe|IFNAME",
                   help="pipe (tvid-fw --bus pipe via python-can interface tvid-pipe) or a SocketCAN "
                        "interface such as vcan0 (default: %(default)s)")
    h.add_argument("--fw", metavar="PATH", help="tvid-fw binary (default: $TVID_FW, "
                   "$TVID_BUILD_DIR/firmware_sim/tvid-fw, build/firmware_sim/tvid-fw, PATH)")
    h.add_argument("--no-spawn", action="store_true",
                   help="SocketCAN: a tvid-fw already runs on the bus (no counters, no kill)")
    h.add_argument("--condition", choices=("TV12F", "TV12S", "TI"), default="TV12F",
                   help="simulated condition (default: %(default)s)")
    h.add_argument("--run-in", type=float, default=0.0, metavar="S", help="run-in [s] (default: %(default)s)")
    h.add_argument("--seed", type=int, default=1, help="simulation seed (default: %(default)s)")
    h.add_argument("--remnant", type=float, default=0.15, metavar="R", help="remnant ratio (default: %(default)s)")
    h.add_argument("--samples", type=int, metavar="N", help="send only the first N samples")
    pg = h.add_argument_group("pacing")
    pg.add_argument("--realtime", action="store_true", help="pace the samples at 1/T (100 Hz) real time "
                    "(default: lock-step, as fast as the firmware answers)")
    pg.add_argument("--window", type=int, default=16, metavar="W",
                    help="lock-step: at most W samples ahead of the received outputs, 1 = strict "
                         "ping-pong (default: %(default)s)")
    pg.add_argument("--timeout", type=float, default=5.0, metavar="S",
                    help="bound on every wait for expected output frames (default: %(default)s)")
    fg = h.add_argument_group("faults and the firmware's receive policy")
    fg.add_argument("--fault", action="append", default=[], metavar="NAME=VALUE",
                    help="inject a fault (see below); repeatable")
    fg.add_argument("--fault-seed", type=int, default=0, help="fault injection seed (default: %(default)s)")
    fg.add_argument("--fw-reorder", type=int, default=0, metavar="R", help="tvid-fw --reorder (default: 0)")
    fg.add_argument("--max-hold", type=int, default=2, metavar="H", help="tvid-fw --max-hold (default: 2)")
    fg.add_argument("--gap-timeout", type=float, default=1.0, metavar="S", help="tvid-fw --gap-timeout (default: 1.0)")
    fg.add_argument("--ft", action="store_true",
                    help="send the forcing function too (PlantFt) and start tvid-fw with --ft: a "
                         "sample is e, u and ft; the outputs stay those of the offline Pipeline")
    eg = h.add_argument_group("estimator (passed to tvid-fw and to the offline reference)")
    eg.add_argument("--lambda", dest="lam", type=float, default=d.lam, metavar="L", help="forgetting factor (default: %(default)s)")
    eg.add_argument("--p0", type=float, default=d.p0, help="P0 = p0 I (default: %(default)g)")
    eg.add_argument("--nk", type=int, default=d.nk, help="input delay [samples] (default: %(default)s)")
    eg.add_argument("--t-start", type=float, default=d.t_start, metavar="S", help="estimation start [s] (default: %(default)s)")
    eg.add_argument("--trace-max", type=float, default=None, metavar="X", help="windup cap on trace(P) (default: 4 p0)")
    eg.add_argument("--input-limit", type=float, default=d.input_limit, metavar="X", help="largest |e|, |u| (default: %(default)g)")
    eg.add_argument("--T", dest="T", type=float, default=d.T, metavar="S", help="sample time [s] (default: %(default)s)")
    add_detector_args(h)
    eg.add_argument("--sigma", action="store_true",
                    help="tvid-fw --sigma: publish the sd of Ke, Kedot, zeta_nm, omega_nm (four more "
                         "frames per burst) and the Converging flag; compared with the offline run too")
    eg.add_argument("--sigma-level", type=float, default=None, metavar="X",
                    help="converging while a watched sd exceeds X |p| (default: libtvid's 0.2); implies --sigma")
    ig = h.add_argument_group("innovation detector (libtvid tvid_innov.h; tvid-fw --innov-*)")
    ig.add_argument("--innov-dir", action="append", default=[], metavar="A1,A2,B0,B1",
                    help="a direction of theta (a1 a2 b0 b1) the score test looks along; repeatable; "
                         "switches the detector on: the firmware then sends AscInnovation (the "
                         "statistic T) and AscVerdict (its flags and the bank's verdict), compared "
                         "with the offline pipeline too")
    ig.add_argument("--innov-threshold", type=float, metavar="X",
                    help="threshold on T, in units of its own sd (default: libtvid's 6)")
    ig.add_argument("--innov-dwell", type=float, metavar="S",
                    help="T above the threshold this long confirms (default: libtvid's 50 samples)")
    ig.add_argument("--retrieve-every", type=int, default=1, metavar="N",
                    help="tvid-fw --retrieve-every: Ke .. omega_nm retrieved on every N-th estimating "
                         "sample only; N > 1 leaves the parameter detectors out (default: %(default)s)")
    tg = h.add_argument_group("detection method")
    tg.add_argument("--method", nargs="+", choices=("MA", "TICA"), default=None,
                    help="detector bank of the firmware (default: MA, as tvid-fw's default)")
    tg.add_argument("--settings", metavar="TUNED.json",
                    help="take the bank from tvid tune's tuned.json (or a Setting.to_json() file) "
                         "instead of --method and the detection hyperparameter options: the "
                         "detectors --pick names; a gated one switches the uncertainty on. It was "
                         "tuned watching from 5 s: give --detect-from 5 to match")
    tg.add_argument("--pick", nargs="+", metavar="METHOD-PARAM",
                    help=f"with --settings: which of its detectors, e.g. MA-REL-Kedot CUSUM-SIGMA-TL "
                         f"(at most {DETECTORS_MAX}, the firmware's bank)")
    tg.add_argument("--centre-ke", type=float, metavar="C", help="TICA centre on Ke")
    tg.add_argument("--centre-kedot", type=float, metavar="C", help="TICA centre on Kedot")
    og = h.add_argument_group("output")
    og.add_argument("--log", default="tvid-hil.log", metavar="FILE",
                    help="candump -L log of every frame both ways (default: %(default)s)")
    og.add_argument("--json", metavar="FILE", help="also write the summary as JSON")
    og.add_argument("--no-progress", action="store_true", help="no progress bar")
    h.set_defaults(func=_cmd_hil)
