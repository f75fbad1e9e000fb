# SPDX-License-Identifier: MIT
"""``tvid tune``: detector hyperparameters tuned on one cohort and tested on another."""
from __future__ import annotations

import json
import math
import os
import time
from typing import Optional

from tvid.cli.common import CliError, executor_from_args
from tvid.cli.protocol import add_protocol_args, cohort_from_args, command_line, detect_from_args
from tvid.experiment.generalise import (best_header, best_rows, generalisation, pairing_header,
                                        matrix_header, matrix_rows, pairing_rows, reference_header,
                                        reference_rows)
from tvid.experiment.report import check_targets, write_report
from tvid.experiment.executor import make_executor
from tvid.experiment.innov import describe, false_alarm_line, innovation_header, innovation_rows, judge, learn
from tvid.experiment.runner import DEFAULT_DETECT_FROM, ESTIMATORS, default_setting, run_experiments
from tvid.experiment.tune import LAG_CONSTRAINTS, fast_path_agrees, tune_setting
from tvid.experiment.tune_report import (COMBINED_HEADER, combined_rows, sync_document, tune_json,
                                         tune_markdown)
from tvid.tables import md_table, text_table

CORR_COHORTS = ("high-drift", "high-drift-corr0.5", "high-drift-corr0")


def _cmd_tune(args) -> int:

    t0 = time.perf_counter()
    if args.train_seed == args.test_seed:
        raise CliError("--train-seed and --test-seed must differ (the test cohort must be disjoint)")
    if not (args.fp_weight >= 0 and math.isfinite(args.fp_weight)):
        raise CliError(f"--fp-weight must be a non-negative number, got {args.fp_weight}")
    if not math.isfinite(args.lag_margin):
        raise CliError(f"--lag-margin must be a number of seconds, got {args.lag_margin}")
    detect_from = detect_from_args(args)
    try:
        os.makedirs(args.out_dir, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create output directory {args.out_dir}: {exc.strerror or exc}") from None
    extra = list(dict.fromkeys(x for x in args.extra_test_seeds if x != args.test_seed))
    if args.train_seed in extra:
        raise CliError("--extra-test-seeds must not contain the training seed")
    with executor_from_args(args) as ex:
        out, exps, keys = _sweep(args, ex, detect_from, extra)
    ests = list(exps)
    first = exps[ests[0]]
    train, test = first[args.cohort][args.train_seed], first[args.cohort][args.test_seed]
    tres = out[(ests[0], args.cohort)][0]
    gens = [out[k][1] for k in keys]
    for exp in (train, test):
        exp.evaluate(default_setting())       # the paper's and the scale-free kinds' defaults
        exp.evaluate(tres.setting)
    agree = fast_path_agrees(tres, train)
    n_sim = sum(x.n_runs for d in first.values() for x in d.values())
    innov = _innovation(args, train, detect_from)
    tres.setting.innov = innov[0].config      # tuned.json's bank gets it

    print(f"tuned on cohort seed {args.train_seed} ({tres.n_runs} runs), tested on seed "
          f"{args.test_seed}: {tres.n_candidates} candidates searched in {tres.seconds:.2f} s; "
          f"J = TP - {args.fp_weight:g} FP, lag constraint {args.lag_constraint} "
          f"(margin {args.lag_margin:g} s)")
    for (m, p), ch in tres.choices.items():
        print(f"  {m:5s} {p:5s}  {tres.setting.describe(m, p)}"
              + ("" if ch.feasible else "   (lag constraint not met: unconstrained optimum)"))
    print("\nTP/FP/FN of 72 runs per condition (TN = 0); lags in s after the CE change:")
    print(text_table(combined_rows(train, test, tres.setting.name), COMBINED_HEADER, right_from=3))
    print("\ntargets on the test cohort:")
    for t, ok, d in check_targets(test.evaluations[tres.setting.name]):
        print(f"  [{'met' if ok else 'NOT met'}] {t}: {d}")
    print(f"fast path vs libtvid re-score of the chosen settings on train: {agree[0]} compared, "
          f"{agree[1]} differing")
    for g in gens:
        print(f"\ngeneralisation matrix, tuned on {g.cohort} seed {g.train_seed}{g.tag} (TP/FP/FN per "
              f"condition, runs per condition in brackets; worst and mean of (TP - "
              f"{args.fp_weight:g} FP) per 72 runs over the held-out sets):")
        print(text_table(matrix_rows(g), matrix_header(g), right_from=4))
        print(f"\nfalse alarms on the no-change reference runs (default/tuned), tuned on {g.cohort}{g.tag}:")
        print(text_table(reference_rows(g), reference_header(g), right_from=1))
    print(f"\ninnovation detector (tvid_innov.h), learned on {args.cohort} seed {args.train_seed} "
          f"({describe(innov[0].config)}), judged on the test seed of each cohort:")
    for res in innov:
        name = res.cohort_name
        print(text_table(innovation_rows(res), innovation_header(res, name), right_from=1))
        print(false_alarm_line(res))
    print("\nestimator x detector on the held-out sets (worst and mean over sets and conditions):")
    print(text_table(pairing_rows(gens), pairing_header(gens), right_from=4))
    print(text_table(best_rows(gens), best_header(gens), right_from=4))

    cmd = (f"tvid tune --train-seed {args.train_seed} --test-seed {args.test_seed} "
           + (f"--extra-test-seeds {' '.join(map(str, extra))} " if extra != [4] else "")
           + (f"--cohort {args.cohort} " if args.cohort != "stationary" else "")
           + (f"--gen-cohort {args.gen_cohort} " if args.gen_cohort != "mixed" else "")
           + (f"--corr-cohorts {' '.join(args.corr_cohorts)} " if list(args.corr_cohorts) != list(CORR_COHORTS)
              else "")
           + f"--fp-weight {args.fp_weight:g} --lag-constraint {args.lag_constraint} "
           f"--lag-margin {args.lag_margin:g}"
           + (f" --participants {args.participants}" if args.participants != 8 else "")
           + (f" --detect-from {args.detect_from}" if detect_from != 5.0 else "")
           + (f" --score-on {args.score_on}" if args.score_on != "confirmation" else "")
           + (f" --estimators {' '.join(ests)}" if ests != list(ESTIMATORS) else ""))
    p_json = os.path.join(args.out_dir, "tuned.json")
    try:
        with open(p_json, "w", encoding="utf-8") as fh:
            json.dump({**tune_json(tres, train, test, gens), "innovation": [innov_json(r) for r in innov]}, fh,
                      indent=1, default=float)
            fh.write("\n")
        files = [p_json]
        if not args.no_reports:
            reps = [(os.path.join(args.out_dir, name), exp,
                     experiment_command(args, exp.cohort.seed, p_json), not args.no_plots)
                    for name, exp in (("train", train), ("test", test))]
            # the two reports (mostly their figures) in two local processes: they write here
            # even when the runs went to a Dask cluster
            with make_executor(min(args.jobs, len(reps))) as local:
                files += local.map(_report, range(len(reps)), shared=reps)
        wall = time.perf_counter() - t0
        p_md = os.path.join(args.out_dir, "tune.md")
        with open(p_md, "w", encoding="utf-8") as fh:
            fh.write(tune_markdown(tres, train, test, cmd, wall, agree, gens) + innov_markdown(innov, args))
        files.insert(0, p_md)
        if args.update_doc:
            with open(args.update_doc, "r", encoding="utf-8") as fh:
                doc = fh.read()
            with open(p_md, "r", encoding="utf-8") as fh:
                text, done = sync_document(doc, fh.read())
            with open(args.update_doc, "w", encoding="utf-8") as fh:
                fh.write(text)
            files.append(f"{args.update_doc} ({len(done)} tables)")
    except OSError as exc:
        raise CliError(f"cannot write to {args.out_dir}: {exc.strerror or exc}") from None
    print(f"wrote {', '.join(files)}")
    print(f"tvid tune: {n_sim} runs simulated, each identified by {' and '.join(e.upper() for e in ests)}, "
          f"{tres.n_candidates} candidates, "
          f"{time.perf_counter() - t0:.1f} s wall time")
    return 0

def _innovation_cohorts(args) -> list:
    """Where the innovation detector is judged: the training spec, the generalisation spec and
    the human-like one, each at the test seed (its participants never trained on)."""
    return list(dict.fromkeys([args.cohort] + [c for c in (args.gen_cohort, "human-like") if c != "none"]))


def _innovation(args, train, detect_from) -> list:
    """The innovation detector learned on the training cohort and judged on each of
    :func:`_innovation_cohorts` at the test seed (a few seconds: its C loop over e and u)."""
    at = DEFAULT_DETECT_FROM if detect_from is None else detect_from
    cfg = learn(train.cohort, at)
    return [judge(cfg, args.train_seed, cohort_from_args(_with_cohort(args, c), args.test_seed), at)
            for c in _innovation_cohorts(args)]


def innov_json(res) -> dict:
    return {"cohort": res.cohort_name, "train_seed": res.train_seed, "test_seed": res.test_seed,
            "conditions": {c: dict(zip(("TP", "FP", "FN", "median_lag", "median_button_lag"), v))
                           for c, v in res.conditions.items()},
            "false_alarms": res.false_alarms, "hours": res.hours}


def innov_markdown(innov: list, args) -> str:
    out = [f"\n## The innovation detector\n\nLearned on {args.cohort} seed {args.train_seed} "
           f"({describe(innov[0].config)}); judged on the test seed of each cohort.\n"]
    for res in innov:
        out += [md_table(innovation_rows(res), innovation_header(res, res.cohort_name), align="l" + "r" * 5),
                "", false_alarm_line(res) + ".", ""]
    return "\n".join(out)


def _sweep(args, ex, detect_from, extra):
    """The identified cohorts (every run on ``ex``) and each estimator x training cohort's tuned
    setting and generalisation matrix: (matrices by key, experiments, keys)."""
    kw = dict(detect_from=detect_from, on=args.score_on, progress=not args.no_progress,
              precision=args.precision, executor=ex)
    tkw = dict(fp_weight=args.fp_weight, on=args.score_on, lag_constraint=args.lag_constraint,
               lag_margin=args.lag_margin)
    # The training cohort (--cohort) and, for the generalisation matrix, a second training
    # cohort (--gen-cohort, default "mixed": several pilot/remnant models, so that each can be
    # left out of training); each is tested on its own spec's other seeds and on the other's.
    specs = [args.cohort] + ([args.gen_cohort] if args.gen_cohort not in ("none", args.cohort) else [])
    # Held-out cohorts whose gains drift with a correlation below 1 (--corr-cohorts), at the
    # test seed: scored by every matrix, never trained on.
    corr_specs = [c for c in dict.fromkeys(args.corr_cohorts) if c != "none" and c not in specs]
    # Each run is simulated once and identified by every estimator (--estimators); the first
    # gives the train/test tables and tuned.json, each gets its generalisation matrices.
    ests = list(dict.fromkeys(args.estimators))
    exps = {e: {} for e in ests}
    for sp in specs:
        args_sp = _with_cohort(args, sp)
        for seed in [args.train_seed, args.test_seed] + extra:
            for e, res in run_experiments(cohort_from_args(args_sp, seed), ests, **kw).items():
                exps[e].setdefault(sp, {})[seed] = res
    for sp in corr_specs:
        for e, res in run_experiments(cohort_from_args(_with_cohort(args, sp), args.test_seed), ests,
                                      **kw).items():
            exps[e].setdefault(sp, {})[args.test_seed] = res
    keys = [(e, sp) for e in ests for sp in specs]
    job = dict(exps=exps, specs=specs, corr_specs=corr_specs, seeds=[args.test_seed] + extra,
               train_seed=args.train_seed, tkw=tkw)
    out = {}
    if ex.workers > 1 and len(keys) > 1:
        # The matrices are independent: tuned and judged by the executor's workers, which get
        # the identified runs once (forked from this process's memory, or sent to each Dask
        # worker), the cohorts with leave-one-model-out folds first, the longest jobs.
        # Single-process: one memo for every matrix.
        order = sorted(keys, key=lambda k: -len({r.spec.participant.model
                                                  for r in exps[k[0]][k[1]][args.train_seed].records}))
        for k, tr, g in ex.imap_unordered(_matrix, order, shared=job):
            out[k] = (tr, g)
    else:
        memo: dict = {}
        for k in keys:
            out[k] = _matrix(k, job, memo, progress=not args.no_progress and k == keys[0])[1:]
    return out, exps, keys


def _matrix(key, job: dict, memo: Optional[dict] = None, progress: bool = False):
    """One estimator x training cohort: the setting tuned on its training seed and its
    generalisation matrix (held-out seeds, the other training cohorts, the drift-correlation
    cohorts, leave-one-model-out)."""
    j = job
    e, sp = key
    exps, seeds = j["exps"][e], j["seeds"]
    tr_sp = exps[sp][j["train_seed"]]
    cache: dict = {}
    tres_sp = tune_setting(tr_sp, progress=progress, cache=cache, **j["tkw"])
    tests = [exps[sp][s] for s in seeds]
    cross = [exps[o][s] for o in j["specs"] if o != sp for s in seeds]
    corr = [exps[c][seeds[0]] for c in j["corr_specs"]]
    return key, tres_sp, generalisation(tr_sp, tests, tres_sp, cross, cache=cache, memo=memo,
                                        corr=corr, **j["tkw"])


def _report(i: int, reps) -> str:
    """Write the i-th of tune's train/test reports; its summary.md's path."""
    out_dir, exp, command, plots = reps[i]
    return write_report(exp, out_dir, command, plots=plots)[0]


def experiment_command(args, seed: int, settings: str) -> str:
    """The `tvid experiment` line that reruns one of tune's cohorts with the tuned setting: the
    protocol options of the run (--cohort whenever it is not the experiment's default, which
    differs from tune's), the seed and the settings file."""
    import argparse

    ns = argparse.Namespace(**vars(args))
    ns.seed, ns.settings = seed, [settings]
    return command_line("experiment", ns)


def _with_cohort(args, spec):
    import argparse

    ns = argparse.Namespace(**vars(args))
    ns.cohort = spec
    return ns


def add_parser(sub) -> None:
    """Register ``tvid tune`` on an argparse subparsers object."""

    p = sub.add_parser(
        "tune", help="tune the detector hyperparameters on a training cohort, test on another",
        description="Search the detector hyperparameters (MA: delta, dT, n_s; TICA: delta, dT; "
                    "CUSUM: slack, h, n_s, dT; the scale-free kinds TICA-REL, MA-REL, MA-SIGMA, "
                    "CUSUM-SIGMA in their own units; TICA, MA and CUSUM-SIGMA also on the lead time "
                    "TL = Kedot/Ke; each one- or two-sided; the windowed Kedot and TL detectors "
                    "ungated or gated on the estimate's uncertainty, sigma <= 0.2 |p|) over a fixed grid on the "
                    "training cohort's identified traces, maximising TP - w FP (both conditions, "
                    "one setting per method x parameter) with the Kedot and TL detectors' "
                    "median TP lag "
                    "on TV12F a margin earlier than the median subjective lag; then score the chosen setting on a disjoint "
                    "test cohort (another seed) and print default vs tuned, train vs test. The "
                    "objective is the worst case over the training cohort's pilot/remnant models. "
                    "Then the generalisation matrix: the setting tuned on --cohort and one tuned "
                    "on --gen-cohort (default mixed), each scored on other seeds, on the other "
                    "cohort, on the high-drift cohort with its gain drifts correlated 1, 0.5 and 0 "
                    "(--corr-cohorts, reported apart), and (several models) with each model left "
                    "out of training; worst "
                    "case and mean per detector, false alarms on the no-change reference runs; "
                    "all of it for each estimator (--estimators), and which estimator x detector "
                    "pairing holds best on the held-out sets. "
                    "Writes tuned.json (for 'tvid experiment --settings' and 'tvid identify "
                    "--settings'), tune.md and full train/ and test/ reports.")
    add_protocol_args(p, with_seed=False)
    p.add_argument("--train-seed", type=int, default=1, help="training cohort seed (default: %(default)s)")
    p.add_argument("--test-seed", type=int, default=3,
                   help="test cohort seed (default: %(default)s; seed 2 was the validation cohort "
                        "on which the objective and grid were designed)")
    p.add_argument("--extra-test-seeds", type=int, nargs="*", default=[4], metavar="SEED",
                   help="further test cohorts of the generalisation matrix (default: %(default)s)")
    p.add_argument("--gen-cohort", default="mixed", metavar="NAME|SPEC.json|none",
                   help="second training cohort of the generalisation matrix, with its "
                        "leave-one-model-out folds when it mixes pilot/remnant models "
                        "(default: %(default)s; none: only --cohort)")
    p.add_argument("--corr-cohorts", nargs="+", default=list(CORR_COHORTS), metavar="NAME|none",
                   help="held-out cohorts (at the test seed) whose Ke and Kedot drift with a "
                        "correlation below the training cohorts' 1, scored by every matrix and "
                        "reported apart (default: %(default)s; none: no such cohort)")
    p.add_argument("--estimators", nargs="+", choices=ESTIMATORS, default=list(ESTIMATORS),
                   help="identify every run with each of these estimators (the paper's RLS-ARX, "
                        "the bias-free IV of docs/ESTIMATORS.md) and tune and judge the detectors "
                        "on each; the first gives the train/test tables and tuned.json "
                        "(default: %(default)s)"),
    p.add_argument("--fp-weight", type=float, default=2.0, metavar="W",
                   help="objective J = TP - W FP (default: %(default)s)")
    p.add_argument("--lag-constraint", choices=LAG_CONSTRAINTS, default="Kedot",
                   help="require the median TP lag on TV12F <= the training cohort's median "
                        "subjective TV12F lag for the Kedot detectors, for all detectors, or none "
                        "(default: %(default)s)")
    p.add_argument("--lag-margin", type=float, default=1.0, metavar="S",
                   help="... at least S seconds earlier than the subjective median (default: %(default)s)")
    p.add_argument("--out-dir", default="out/tune", metavar="DIR",
                   help="output directory (default: %(default)s)")
    p.add_argument("--update-doc", metavar="FILE.md",
                   help="then rewrite FILE.md's results tables (those tune.md holds, by first "
                        "header cell) and its pipeline-check count from this run's tune.md; "
                        "prose and hand-written tables stay (EXPERIMENT.md: 'tvid tune "
                        "--update-doc EXPERIMENT.md')")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures of the reports")
    p.add_argument("--no-reports", action="store_true", help="skip the train/ and test/ reports")
    p.set_defaults(func=_cmd_tune)

