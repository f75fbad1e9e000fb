# SPDX-License-Identifier: MIT
"""``tvid lab``: the paper's tracking task in a browser, identified live, every run recorded."""
from __future__ import annotations

import os
import secrets
from datetime import datetime, timezone

from tvid.cli.common import (EXIT_OK, CliError, add_bank_args, add_detector_args, add_estimator_args, add_rls_args,
                             bank_config, bank_configs, bus_error_hint, check_time_options, make_pipeline, setting_from_args)
from tvid.lab.protocol import LAB_CONDITIONS, RUN_INS, session_plan


def add_parser(sub) -> None:
    p = sub.add_parser(
        "lab", help="the tracking task in a browser: a person flies it, libtvid identifies live",
        description="Serve the paper's compensatory tracking task (docs/DESIGN.md: forcing function, "
                    "vehicle Kc/(s(s+wc)), TI, TV12F, TV12S with the change at M after the run-in, "
                    "81.92 s window) as a web page. The vehicle and the 100 Hz sample clock run in "
                    "this server; the participant's page (http://HOST:PORT/) shows the error and "
                    "streams the stick (gamepad through the Gamepad API, or mouse/trackpad; Space or "
                    "gamepad button A = 'I noticed a change'). Every sample goes through the live "
                    "libtvid pipeline built from the options below exactly as tvid identify builds "
                    "it (--settings included). The experimenter's page (the URL printed at start, "
                    "with the session key) shows Ke, Kedot, bands, detections, the true change time "
                    "and the press live, the protocol's progress, and starts each run. Every run is "
                    "written to --out-dir as LABEL.csv, LABEL.mat and LABEL.json (the run's truth, "
                    "press, device, timing; incomplete runs marked), readable by tvid identify and "
                    "scored by tvid score. The clock's jitter, late and missed samples, the page's "
                    "frame times and input-to-display delay are printed after each run. "
                    "With --bus pipe|IFNAME every sample goes through the firmware simulator "
                    "tvid-fw instead, exactly as tvid hil runs it, and the estimates and detections "
                    "shown and recorded are those of its published frames. "
                    "--bench S times the server's loop without a browser instead.")
    g = p.add_argument_group("server")
    g.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default: %(default)s, this machine only; 0.0.0.0 "
                        "exposes the pages to the network)")
    g.add_argument("--port", type=int, default=8022, help="TCP port (default: %(default)s)")
    g.add_argument("--experimenter-key", metavar="KEY",
                   help="the session key of the experimenter's page and socket (default: a random one, printed)")
    g.add_argument("--realtime", action="store_true",
                   help="real-time scheduling for the sample clock: SCHED_FIFO, memory locked "
                        "(mlockall), optionally pinned to --cpu, the cyclic garbage collector "
                        "paused while a run flies; each step that is not permitted is skipped and "
                        "said so in one line (needs root or CAP_SYS_NICE)")
    g.add_argument("--rt-priority", type=int, default=None, metavar="P",
                   help="with --realtime: the SCHED_FIFO priority, 1-99 (default: 50)")
    g.add_argument("--cpu", type=int, nargs="+", metavar="N",
                   help="with --realtime: run on these CPUs only (sched_setaffinity)")
    b = p.add_argument_group("the firmware in the loop")
    b.add_argument("--bus", metavar="pipe|IFNAME",
                   help="send every sample to tvid-fw and show and record the estimates of its "
                        "frames: pipe (tvid-fw --bus pipe, python-can interface tvid-pipe) or a "
                        "SocketCAN interface such as vcan0, as tvid hil --bus (one firmware per run; "
                        "e, u, ft as float32 frames; at most the firmware's bank of detectors; "
                        "each run's frames both ways recorded as LABEL.candump). Default: libtvid "
                        "in this process")
    b.add_argument("--fw", metavar="PATH", help="tvid-fw binary (default: as tvid hil finds it: $TVID_FW, "
                   "$TVID_BUILD_DIR/firmware_sim/tvid-fw, build/firmware_sim/tvid-fw, PATH)")
    s = p.add_argument_group("session protocol")
    s.add_argument("--out-dir", metavar="DIR",
                   help="where the runs are recorded (default: out/lab/<UTC date-time>)")
    s.add_argument("--conditions", nargs="+", choices=LAB_CONDITIONS, default=list(LAB_CONDITIONS),
                   help="conditions of the measured runs (default: %(default)s)")
    s.add_argument("--runs-per-condition", type=int, default=3, metavar="N",
                   help="measured runs of each condition, run-ins 5/10/15 s in turn (default: %(default)s)")
    s.add_argument("--training", type=int, default=2, metavar="N",
                   help="training runs first, not scored (default: %(default)s)")
    s.add_argument("--seed", type=int, default=1, help="seed of the run order (default: %(default)s)")
    s.add_argument("--rest", type=float, default=30.0, metavar="S",
                   help="least rest between runs before the next may start [s] (default: %(default)s)")
    s.add_argument("--bench", type=float, default=None, metavar="S",
                   help="no server: run the sample clock with the live estimator (libtvid, or tvid-fw "
                        "with --bus) and the simulator's pilot for S seconds and print its timing "
                        "(with --realtime: under the scheduling granted)")
    s.add_argument("--bench-browser", metavar="CHROMIUM",
                   help="no session: fly one TV12F run with the simulator's pilot in this headless "
                        "chromium (e.g. /usr/bin/chromium; needs playwright) against a tvid lab "
                        "server process (identify's default configuration; --realtime, --cpu, "
                        "--bus, --fw passed on to it), and print its timing, page included")
    add_rls_args(p)
    add_estimator_args(p)
    p.add_argument("--sigma", action="store_true",
                   help="also compute the first-order sigma of Ke and Kedot and the converging flag "
                        "live (as tvid identify --sigma): shown on the experimenter's page and "
                        "recorded (sigma_Ke_live, sigma_Kedot_live, converging_live)")
    add_detector_args(p)
    add_bank_args(p)
    p.set_defaults(func=run)


def _bench_browser(args) -> int:
    server = (["--realtime"] if args.realtime else []) + (["--cpu", *map(str, args.cpu)] if args.cpu else []) + \
        (["--rt-priority", str(args.rt_priority)] if args.rt_priority is not None else []) + \
        (["--bus", args.bus] if args.bus else []) + (["--fw", args.fw] if args.fw else [])
    try:
        from tvid.lab.browserbench import browser_bench
        browser_bench(args.bench_browser, server_args=server)
    except ImportError as exc:
        raise CliError(f"--bench-browser needs playwright (pip install 'tvid[test]'): {exc}") from None
    except RuntimeError as exc:
        raise CliError(f"--bench-browser: {exc}") from None
    return EXIT_OK


def _firmware_bank(args, config, cfgs):
    """The factory of tvid-fw banks of ``--bus``, its configuration checked now (not at the
    first run): the firmware's build, bank size and options, its binary, the interface."""
    from tvid.bus.firmware import find_firmware, fw_args_from_config
    from tvid.lab.estimators import FirmwareBank
    from tvid.lib.pipeline import DETECTORS_MAX

    if args.precision != "double":
        raise CliError("--bus: tvid-fw runs libtvid's double build; --precision float is in-process only")
    if config.estimator != "arx":
        raise CliError(f"--bus: tvid-fw runs the ARX estimator only; --estimator {config.estimator} is in-process only")
    if len(cfgs) > 1:
        raise CliError(f"--bus: the firmware's bank holds at most {DETECTORS_MAX} detectors, "
                       f"the options give {len(config.detectors)}")
    try:
        fw_args_from_config(config, ft=True)
        fw = str(find_firmware(args.fw))
    except (ValueError, FileNotFoundError) as exc:
        raise CliError(f"--bus: {exc}") from None
    if args.bus != "pipe":                      # SocketCAN: the interface must exist now
        import socket
        try:
            with socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as sk:
                sk.bind((args.bus,))
        except (OSError, AttributeError) as exc:
            raise CliError(f"--bus {args.bus}: cannot open the interface: {exc}"
                           f"{bus_error_hint(exc, args.bus)}") from None
    return lambda: FirmwareBank(args.bus, cfgs[0], fw)


def _realtime(args) -> list:
    """--realtime: enter it and say in one line what was granted; [] without it."""
    if not args.realtime:
        if args.cpu or args.rt_priority is not None:
            raise CliError("--cpu and --rt-priority go with --realtime")
        return []
    from tvid.lab.realtime import DEFAULT_PRIORITY, enter_realtime
    try:
        _, notes = enter_realtime(DEFAULT_PRIORITY if args.rt_priority is None else args.rt_priority, args.cpu)
    except ValueError as exc:
        raise CliError(f"--rt-priority: {exc}") from None
    print(f"tvid lab: real-time: {'; '.join(notes)}", flush=True)
    return notes


def run(args) -> int:
    check_time_options(args)
    config = bank_config(args, setting_from_args(args))
    cfgs = bank_configs(config)
    for c in cfgs:
        make_pipeline(c, args.precision)          # an invalid configuration is reported now
    if args.bus is not None:
        make = _firmware_bank(args, config, cfgs)
    else:
        make = lambda: [make_pipeline(c, args.precision) for c in cfgs]  # noqa: E731
    if args.bench is not None:
        from tvid.lab.bench import bench
        if not args.bench > 0:
            raise CliError(f"--bench needs a positive duration, got {args.bench:g}")
        notes = _realtime(args)
        bench(args.bench, make, config.T, notes + (["cyclic GC paused in runs"] if args.realtime else []),
              pause_gc=args.realtime)
        return EXIT_OK
    if args.bench_browser is not None:
        return _bench_browser(args)
    if not 0 <= args.port <= 65535:
        raise CliError(f"--port must be 0-65535, got {args.port}")
    if args.rest < 0:
        raise CliError(f"--rest must not be negative, got {args.rest:g}")
    try:
        plan = session_plan(args.runs_per_condition, args.conditions, args.training, args.seed, RUN_INS)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    try:
        from tvid.lab.server import build_app, make_server
        from tvid.lab.session import LabSession
    except ImportError as exc:
        raise CliError(f"tvid lab needs the lab extra (pip install 'tvid[lab]'): {exc}") from None
    out = args.out_dir or os.path.join("out", "lab", datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ"))
    info = {"estimates": "in-process" if args.bus is None else f"tvid-fw over {args.bus}", "bus": args.bus,
            "precision": args.precision, "estimator": config.estimator, "iv_boost": config.iv_boost,
            "iv_boost_samples": config.iv_boost_samples, "iv_hold": config.iv_hold, "sigma": config.sigma, "lambda": config.lam, "nk": config.nk, "t_start": config.t_start,
            "detect_from": config.detect_from, "settings": args.settings,
            "detectors": [{"name": d.name, "delta": d.delta, "dT": d.dT, "n_s": d.n_s, "side": d.side,
                           "centre": d.centre, "h": d.h, "gate": d.gate} for d in config.detectors]}
    _realtime(args)
    session = LabSession(plan, out, make, info, T=config.T, rest=args.rest, log=lambda m: print(m, flush=True),
                         pause_gc=args.realtime)
    key = args.experimenter_key or secrets.token_urlsafe(12)
    try:
        server, sock = make_server(build_app(session, key), args.host, args.port)
    except OSError as exc:
        raise CliError(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}") from None
    port = sock.getsockname()[1]
    host = f"[{args.host}]" if ":" in args.host else args.host
    print(f"tvid lab: {len(plan)} runs ({args.training} training), recording into {out}\n"
          f"  participant:  http://{host}:{port}/\n"
          f"  experimenter: http://{host}:{port}/experimenter?key={key}\n"
          f"Ctrl-C stops the server (a run in flight is recorded as incomplete).", flush=True)
    import asyncio
    try:
        asyncio.run(server.serve(sockets=[sock]))
    except KeyboardInterrupt:
        pass
    return EXIT_OK
