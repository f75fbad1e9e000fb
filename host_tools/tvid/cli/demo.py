# SPDX-License-Identifier: MIT
"""``tvid demo``: simulate, identify and plot one run with the paper's settings."""
from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from tvid.cli.common import (EXIT_OK, CliError, add_detector_args, add_rls_args, check_time_options,
                             config_from_args, detector_rows, detectors_from_args, estimate_columns,
                             make_pipeline, tica_centres, write_output)
from tvid.csvio import write_columns
from tvid.experiment.scoring import TP_LIMIT, classify, window_time
from tvid.sim.plant import PilotParams, Scenario, simulate
from tvid.tables import fmt, median_where, text_table


def add_parser(sub) -> None:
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
    add_rls_args(d)
    add_detector_args(d)
    d.set_defaults(func=run)



def run(args) -> int:
    t_wall = time.perf_counter()
    check_time_options(args)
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
    base = config_from_args(args, [])
    centres, _ = tica_centres(ref.e, ref.u, ref.t, base, args.precision, t_from=run_in)
    # The uncertainty on (host: no cycle budget): it flags the start-up transient as converging,
    # and leaves every other output as it is (tvid_sigma.h).
    config = dataclasses.replace(config_from_args(args, detectors_from_args(args, ("MA", "TICA"), centres)),
                                 sigma=True)
    pl = make_pipeline(config, args.precision)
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
        rows.append([p, fmt(median_where(truth, before), ".4g"), fmt(median_where(tr, before & v), ".4g"),
                     fmt(median_where(truth, after), ".4g"), fmt(median_where(tr, after & v), ".4g")])
    print("\nmedians over valid samples: before = 10 s before the change, after = last 10 s")
    print(text_table(rows, ["param", "true before", "ident. before", "true after", "ident. after"]))
    nv = int(res.valid.sum())
    print(f"Ke/Kedot valid on {nv} of {t.size} samples ({100.0 * nv / t.size:.1f}%; "
          f"estimation starts at {config.t_start:g} s)")
    conv = np.flatnonzero(res.converging & res.valid)
    sd = [median_where(res.sigma[:, j] / np.abs(getattr(res, p)), before & res.valid & ~res.converging)
          for j, p in enumerate(("Ke", "Kedot"))]
    print(f"uncertainty: {conv.size} valid estimates flagged converging (sigma of Ke or Kedot above "
          f"{config.sigma_level:g} of the value)" + (f", the last at t = {t[conv[-1]]:.2f} s" if conv.size else "")
          + f"; median sigma before the change: Ke {fmt(100 * sd[0], '.1f')} %, Kedot {fmt(100 * sd[1], '.1f')} % "
          "(a lower bound: docs/ESTIMATORS.md)")

    t_hi = run_in + TP_LIMIT
    drows, verdicts = [], {}
    for r in detector_rows(res, 0.0):
        td = r["onset_time"] if args.score_on == "onset" else r["confirmation_time"]
        verdicts[r["name"]] = v = classify(window_time(td, run_in), m=tc - run_in)
        on, cf = r["onset_time"], r["confirmation_time"]
        drows.append([r["name"], fmt(r["centre"], ".4f", "moving"), fmt(on), fmt(cf),
                      fmt(None if on is None else on - tc, "+.2f"),
                      fmt(None if cf is None else cf - tc, "+.2f"),
                      fmt(None if cf is None else cf - tb, "+.2f"), v])
    print(f"\ndetectors (delta Ke {args.delta_ke:g}, delta Kedot {args.delta_kedot:g}, dT {args.dT:g} s, "
          f"n_s {args.n_s}); TP when {tc:.2f} < t_d < {t_hi:.2f} s, t_d = {args.score_on}")
    print(text_table(drows, ["detector", "centre", "onset [s]", "confirmed [s]", "onset-change",
                         "conf.-change", "conf.-button", "score"]))

    write_output(os.path.join(out_dir, "run.csv"), "run", sim.to_csv)
    write_output(os.path.join(out_dir, "estimates.csv"), "estimates",
           lambda p: write_columns(p, estimate_columns(t, res, config.T, sigma=True)))
    written = ["run.csv", "estimates.csv"]
    if not args.no_plot:
        from tvid.experiment.plots import plot_run
        png = os.path.join(out_dir, "demo.png")
        title = (f"{cond}: online pilot identification and adaptation detection\n"
                 f"run-in {run_in:g} s, seed {seed}, remnant ratio {sim.remnant_ratio:.2f};  "
                 f"δKe {args.delta_ke:g}, δKedot {args.delta_kedot:g}, ΔT {args.dT:g} s, "
                 f"n_s {args.n_s}, λ {args.lam:g}, nk {args.nk}")
        write_output(png, "plot", lambda p: plot_run(sim, res, p, tp_window=(tc, t_hi), title=title))
        written.append("demo.png")
    print(f"\nwrote {', '.join(os.path.join(out_dir, w) for w in written)} "
          f"({time.perf_counter() - t_wall:.1f} s)")
    return EXIT_OK

