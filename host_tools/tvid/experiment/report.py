# SPDX-License-Identifier: MIT
"""The experiment report: a directory with ``summary.md``, ``results.json`` and PNG figures.

- Table-1-style confusion matrix per setting (condition x method x parameter: TP FP TN FN)
  printed beside the paper's Table 1;
- TP detection lags against the subjective (button-press) lags: n, mean, sd, median, Welch t(df)
  and p (paper section 4.3 / Fig. 8);
- the targets of the tracker issue checked on a tuned setting (when one is evaluated);
- figures: ``fig5_average_TV12F.png`` (paper Fig. 5), ``fig6_tica_<setting>.png`` and
  ``fig7_ma_<setting>.png`` (Figs. 6/7: one run, band, raw and confirmed detections, button
  press), ``fig7c_cusum_<setting>.png`` (the same for CUSUM) and ``fig8_lags_<setting>.png``.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, replace
from typing import List, Optional, Sequence, Tuple

from tvid.sim.cohort import CONDITIONS, RunSpec
from tvid.lib.pipeline import Pipeline
from tvid.experiment.runner import (FIXED_CENTRE, METHODS, PARAMS, Evaluation, ExperimentResult, RunRecord,
                                    Setting, run_detect_from)
from tvid.experiment.scoring import M, TP_LIMIT
from tvid.tables import fmt, md_table, text_table

__all__ = ["PAPER_TABLE1", "PAPER_LAG_TESTS", "TARGETS", "check_targets", "confusion_markdown",
           "lags_markdown", "text_tables", "write_report", "results_dict", "eval_dict"]

# Paper Table 1 (delta Ke 0.06, delta Kedot 0.02, dT 3 s, n_s 1500): TP FP TN FN of 72 runs.
PAPER_TABLE1 = {
    ("TV12F", "TICA", "Ke"): (12, 33, 0, 27), ("TV12F", "TICA", "Kedot"): (41, 27, 0, 4),
    ("TV12F", "MA", "Ke"): (0, 15, 0, 57), ("TV12F", "MA", "Kedot"): (20, 12, 0, 40),
    ("TV12S", "TICA", "Ke"): (6, 30, 0, 35), ("TV12S", "TICA", "Kedot"): (41, 26, 0, 4),
    ("TV12S", "MA", "Ke"): (2, 10, 0, 59), ("TV12S", "MA", "Kedot"): (11, 7, 0, 53),
}
# Paper section 4.3: Welch t-tests of TP detection lags against the subjective lags.
PAPER_LAG_TESTS = {("TV12F", "TICA"): "t(103.1) = -1.62, p > 0.05",
                   ("TV12F", "MA"): "t(66.7) = -0.63, p > 0.05",
                   ("TV12S", "TICA"): "t(97.0) = 1.42, p > 0.05",
                   ("TV12S", "MA"): "t(35.0) = 5.13, p < 0.05"}
PAPER_BEST_KE_TP = 12
PAPER_BEST_KE_FP = 33
TARGETS = ("MA on Kedot: >= 65 of 72 TP and <= 4 FP, per condition",
           "best method on Ke: more than the paper's best Ke (12/72 TP), per condition",
           "TV12F: median TP confirmation lag not later than the median subjective lag")


def _param_label(p: str) -> str:
    return {"Ke": "Ke", "Kedot": "Kedot", "TL": "TL"}[p]


# --- tables ---------------------------------------------------------------------------------

def confusion_rows(ev: Evaluation, with_paper: bool = True) -> List[List]:
    tab = ev.table()
    rows = []
    for (c, m, p), cf in tab.items():
        row = [c, m, _param_label(p), cf.TP, cf.FP, cf.TN, cf.FN]
        if with_paper:
            pt = PAPER_TABLE1.get((c, m, p))
            row += list(pt) if pt else ["-"] * 4
        rows.append(row)
    return rows


def confusion_markdown(ev: Evaluation) -> str:
    hdr = ["Condition", "Method", "Parameter", "TP", "FP", "TN", "FN",
           "paper TP", "paper FP", "paper TN", "paper FN"]
    return md_table(confusion_rows(ev), hdr, "lllrrrrrrrr")


def lag_rows(ev: Evaluation) -> List[List]:
    rows = []
    for (c, m, p), ls in ev.lags().items():
        rows.append([c, m, _param_label(p), ls.n, f"{fmt(ls.mean)} ± {fmt(ls.sd)}", fmt(ls.median),
                     f"{fmt(ls.mean_subj)} ± {fmt(ls.sd_subj)}", fmt(ls.median_subj), ls.t_text(),
                     PAPER_LAG_TESTS.get((c, m), "") if p == "Kedot" else ""])
    return rows


def lags_markdown(ev: Evaluation) -> str:
    hdr = ["Condition", "Method", "Parameter", "n TP", "lag mean ± sd [s]", "median [s]",
           "subjective mean ± sd [s]", "subj. median [s]", "Welch t-test (detection - subjective)",
           "paper"]
    return md_table(lag_rows(ev), hdr, "lllrrrrrll")


def text_tables(ev: Evaluation, title: str) -> str:
    tab = ev.table()
    lags = ev.lags()
    rows = []
    for k, cf in tab.items():
        c, m, p = k
        ls = lags[k]
        pt = PAPER_TABLE1.get(k)
        rows.append([c, m, p, cf.TP, cf.FP, cf.TN, cf.FN, fmt(ls.median), fmt(ls.median_subj),
                     "/".join(str(x) for x in pt) if pt else "-"])
    hdr = ["condition", "method", "param", "TP", "FP", "TN", "FN", "med lag", "med subj",
           "paper TP/FP/TN/FN"]
    return f"{title}\n" + text_table(rows, hdr, right_from=3)


# --- targets --------------------------------------------------------------------------------

def check_targets(ev: Evaluation) -> List[Tuple[str, bool, str]]:
    """The issue's targets on one evaluation: (target, met, detail) per condition/item."""
    tab = ev.table()
    lags = ev.lags()
    out = []
    conds = [c for c in CONDITIONS if (c, "MA", "Kedot") in tab]
    for c in conds:
        cf = tab[(c, "MA", "Kedot")]
        n = cf.n
        out.append((f"{c}: MA on Kedot >= 65/72 TP, <= 4 FP", cf.TP >= 65 * n / 72 and cf.FP <= 4 * n / 72,
                    f"{cf.TP}/{n} TP, {cf.FP} FP"))
    for c in conds:
        ke = [(m, tab[(c, m, "Ke")]) for m in METHODS if (c, m, "Ke") in tab]
        if not ke:
            continue
        n = ke[0][1].n
        lim = PAPER_BEST_KE_TP * n / 72
        # The paper's "best Ke result" is its Ke row with the most TP (TICA, TV12F: 12 TP at
        # 33 FP): the best method here is likewise the one with the most TP.
        m, cf = max(ke, key=lambda x: (x[1].TP, -x[1].FP))
        out.append((f"{c}: best method on Ke (most TP) > 12/72 TP (paper's best Ke)", cf.TP > lim,
                    f"{m}: {cf.TP}/{n} TP, {cf.FP} FP (paper's best: TICA 12 TP, 33 FP)"))
        out.append((f"{c}: ... and with fewer FP than the paper's 33 (dominates it; extra)",
                    cf.TP > lim and cf.FP < PAPER_BEST_KE_FP * n / 72, f"{m}: {cf.FP} FP"))
        few = [x for x in ke if x[1].FP <= 4 * n / 72]
        if few:
            m2, cf2 = max(few, key=lambda x: (x[1].TP, -x[1].FP))
            out.append((f"{c}: best Ke method with <= 4 FP > 12/72 TP (stricter; extra)", cf2.TP > lim,
                        f"{m2}: {cf2.TP}/{n} TP, {cf2.FP} FP"))
        else:
            out.append((f"{c}: best Ke method with <= 4 FP > 12/72 TP (stricter; extra)", False,
                        "no Ke method has <= 4 FP"))
    if ("TV12F", "MA", "Kedot") in lags:
        for m in METHODS:
            if ("TV12F", m, "Kedot") not in lags:
                continue
            ls = lags[("TV12F", m, "Kedot")]
            ok = ls.n > 0 and ls.median <= ls.median_subj
            tag = "" if m == "MA" else " (extra)"
            out.append((f"TV12F: {m} on Kedot median TP lag <= median subjective lag{tag}", ok,
                        f"{fmt(ls.median)} s vs {fmt(ls.median_subj)} s (n = {ls.n} TP)"))
    return out


def targets_markdown(ev: Evaluation) -> str:
    rows = [[t, "**met**" if ok else "**not met**", d] for t, ok, d in check_targets(ev)]
    return md_table(rows, ["target", "result", "measured"])


# --- JSON -----------------------------------------------------------------------------------

def eval_dict(ev: Evaluation) -> dict:
    tab, lags = ev.table(), ev.lags()
    rows = []
    for k, cf in tab.items():
        ls = lags[k]
        rows.append({"condition": k[0], "method": k[1], "param": k[2], **cf.as_dict(),
                     "lag": {kk: (None if isinstance(v, float) and not math.isfinite(v) else v)
                             for kk, v in asdict(ls).items()},
                     "paper": dict(zip(("TP", "FP", "TN", "FN"), PAPER_TABLE1[k])) if k in PAPER_TABLE1 else None})
    return {"setting": ev.setting.to_json(), "score_on": ev.on, "rows": rows,
            "targets": [{"target": t, "met": ok, "measured": d} for t, ok, d in check_targets(ev)]}


def results_dict(exp: ExperimentResult) -> dict:
    return {
        "cohort_seed": exp.cohort.seed,
        "participants": exp.cohort.describe(),
        "protocol": {"conditions": list(exp.cohort.conditions), "run_ins": list(exp.cohort.run_ins),
                     "repetitions": exp.cohort.repetitions, "n_reference": exp.cohort.n_reference,
                     "M": M, "TP_limit": TP_LIMIT, "runs": len(exp.records), "reference_runs": len(exp.refs)},
        "detect_from": "window" if exp.detect_from is None else exp.detect_from,
        "identification": {"lambda": exp.config.lam, "theta0": list(exp.config.theta0), "p0": exp.config.p0,
                           "nk": exp.config.nk, "t_start": exp.config.t_start, "T": exp.config.T},
        "tica_centres": {str(k): v for k, v in exp.centres.items()},
        "pipeline_check": {"compared": exp.pipeline_check[0], "mismatches": exp.pipeline_check[1]},
        "evaluations": {name: eval_dict(ev) for name, ev in exp.evaluations.items()},
        "timings": exp.timings,
    }


# --- figures --------------------------------------------------------------------------------

def _pick_run(exp: ExperimentResult, condition: str = "TV12F") -> RunRecord:
    """The example run of Figs. 6/7: first participant, run-in 10 s (or the first), rep 1."""
    recs = [r for r in exp.records if r.condition == condition]
    for r in recs:
        if r.run_in == 10.0 and r.spec.rep == 0:
            return r
    return recs[0]


def _fig_run(exp: ExperimentResult, rec: RunRecord, setting: Setting, method: str, path: str) -> None:
    from tvid.experiment.plots import plot_run
    from tvid.sim.plant import simulate

    spec: RunSpec = rec.spec
    simr = simulate(spec.scenario(), spec.pilot())
    c = exp.centres[spec.participant.pid]
    dets = [setting.detector(method, p, c[p] if method in FIXED_CENTRE else 0.0) for p in PARAMS]
    cfg = replace(exp.config, detect_from=run_detect_from(exp.detect_from, spec.run_in), detectors=dets)
    res = Pipeline(cfg, exp.precision).run(simr.e, simr.u)
    truth = {"t": simr.t, "ke_true": simr.ke, "kedot_true": simr.kedot}
    desc = "; ".join(f"{p}: {setting.describe(method, p)}" for p in PARAMS)
    title = (f"{method} adaptation detection ({setting.name} hyperparameters), {spec.label}\n{desc}")
    plot_run(truth, res, path, t_change=simr.t_change, t_button=simr.t_button, run_in=spec.run_in,
             tp_window=(spec.run_in + M, spec.run_in + TP_LIMIT), title=title,
             t_from=max(0.0, spec.run_in + 10.0))


def _fig_lags(ev: Evaluation, path: str) -> None:
    from tvid.experiment.plots import plot_lag_distributions

    data = {}
    for c in ev.subjective:
        for p in PARAMS:
            g = {"SUBJ.": ev.subjective[c]}
            for m in METHODS:
                if (c, m, p) in ev.outcomes:
                    g[m] = [o.lag for o in ev.outcomes[(c, m, p)] if o.kind == "TP"]
            data[(c, p)] = g
    plot_lag_distributions(data, path, title=f"TP detection lags ({ev.setting.name} hyperparameters, "
                                             f"t_d = {ev.on}) vs subjective lags")


def _fig5(exp: ExperimentResult, path: str, condition: str = "TV12F") -> None:
    from tvid.experiment.plots import plot_average_traces

    decs = [r.dec for r in exp.records if r.condition == condition]
    plot_average_traces(decs, path, m=M, title=f"Average over the {len(decs)} {condition} runs "
                                                f"(cohort seed {exp.cohort.seed}): tracking signals "
                                                f"and identified pilot parameters")


# --- the summary ----------------------------------------------------------------------------

def _cohort_markdown(exp: ExperimentResult) -> str:
    rows = []
    for p in exp.cohort.participants:
        c = exp.centres.get(p.pid, {})
        rows.append([p.name, f"{p.ke_before:.4f} → {p.ke_after:.4f}",
                     f"{p.kedot_before:.4f} → {p.kedot_after:.4f}", f"{p.tau:.3f}",
                     f"{p.zeta_nm:.2f}", f"{p.omega_nm:.2f}", f"{p.remnant_ratio:.3f}",
                     f"{p.adapt_lag_sudden:.2f} / {p.adapt_lag_gradual:.2f}", f"{p.adapt_rate:.2f}",
                     f"{p.adapt_lag_sudden + p.button_delay_sudden:.2f} / "
                     f"{p.adapt_lag_gradual + p.button_delay_gradual:.2f}",
                     f"{fmt(c.get('Ke'), '.4f')} ± {fmt(c.get('Ke_sd'), '.4f')}",
                     f"{fmt(c.get('Kedot'), '.4f')} ± {fmt(c.get('Kedot_sd'), '.4f')}"])
    return md_table(rows, ["", "Ke true", "Kedot true [s]", "tau [s]", "zeta_nm", "omega_nm",
                           "remnant", "adapt lag F/S [s]", "rate [1/s]", "button lag F/S [s]",
                           "TICA centre Ke (± sd)", "TICA centre Kedot (± sd)"])


def summary_markdown(exp: ExperimentResult, command: Optional[str] = None, wall: Optional[float] = None,
                     figures: Sequence[str] = ()) -> str:
    co = exp.cohort
    df = ("each run's own measurement window (detect_from = run_in)" if exp.detect_from is None else
          f"t = {exp.detect_from:g} s after the start of every recording (one value for all runs)")
    n_ti = len(exp.refs)
    L = []
    L.append(f"# libtvid experiment replication — cohort seed {co.seed}\n")
    if co.spec.name != "stationary":
        L.append(f"Cohort spec **{co.spec.name}** (docs/PARTICIPANTS.md): "
                 f"`{json.dumps(co.spec.to_dict())}`\n")
    if command:
        L.append(f"Regenerate: `{command}`\n")
    L.append("## Protocol\n")
    L.append(f"- {len(co.participants)} synthetic participants (`tvid.cohort`, seed {co.seed}); conditions "
             f"{', '.join(co.conditions)}; run-in {', '.join(f'{r:g}' for r in co.run_ins)} s before the "
             f"81.92 s measurement window; {co.repetitions} repetitions: {len(exp.records)} runs "
             f"({len(exp.records) // max(1, len(co.conditions))} per condition), plus {n_ti} "
             f"time-invariant reference runs ({co.n_reference} per participant).")
    L.append(f"- One libtvid pipeline configuration for every run: RLS-ARX λ = {exp.config.lam}, "
             f"θ0 = {tuple(exp.config.theta0)}, P0 = {exp.config.p0:g} I, nk = {exp.config.nk}, "
             f"estimation from t = {exp.config.t_start:g} s; detectors watch from {df}. "
             f"Protocol runs carry the paper's four detectors (MA, TICA × Ke, Kedot) in the pipeline; "
             f"every other setting re-runs the same C detector on the stored trace (TraceDetector). "
             f"Check: {exp.pipeline_check[0]} in-pipeline detector results re-run with TraceDetector, "
             f"{exp.pipeline_check[1]} mismatches.")
    L.append("- TICA band centres: per participant, the mean of the valid identified Ke, Kedot of its "
             "reference runs (measurement window, t ≥ 10 s), never the true values.")
    L.append(f"- Scoring (paper §2.4) on measurement-window time t_d = t − run_in with t_d = the "
             f"**{exp.on}** time: TP when {M} < t_d < {TP_LIMIT:g} s, FP for any other confirmed "
             f"detection (a detection during the run-in has t_d < 0: FP), FN when none is "
             f"confirmed; TN is 0 by construction (every run has a CE change). Lags: t_d − M "
             f"(detections, TP only) and button press − CE change (subjective, all runs); Welch "
             f"t-test of detection − subjective.")
    rem = [r.remnant_ratio for r in exp.records]
    rej = sum(r.rejected for r in exp.records + exp.refs)
    bad = sum(int(r.check != 0) for r in exp.records + exp.refs)
    L.append(f"- Health: remnant ratio achieved {min(rem):.3f}–{max(rem):.3f}; rejected input samples "
             f"{rej}; runs failing tvid_pipeline_check at the end: {bad}.\n")
    L.append("### Cohort\n")
    L.append(_cohort_markdown(exp) + "\n")
    L.append("Button lag = adaptation lag + button delay (means; each run draws its own jitter).\n")
    for name, ev in exp.evaluations.items():
        L.append(f"## Setting `{name}`\n")
        rows = [[m, p, ev.setting.describe(m, p)] for (m, p) in ev.setting.keys()]
        L.append(md_table(rows, ["Method", "Parameter", "hyperparameters"]) + "\n")
        L.append(f"### Confusion matrix (Table 1 layout), t_d = {ev.on}, beside the paper's Table 1\n")
        L.append("The paper's numbers are for δKe 0.06, δKedot 0.02, ΔT 3 s, n_s 1500 on human data "
                 "(its TV12S rows sum to 71, as printed); the paper has no CUSUM.\n")
        L.append(confusion_markdown(ev) + "\n")
        L.append("### Detection lags of TPs vs subjective lags\n")
        L.append(lags_markdown(ev) + "\n")
        L.append("The paper's t values (its §4.3) are placed on the Kedot rows: its text says Ke, but "
                 "its degrees of freedom (e.g. t(103.1) with 72 subjective lags) fit its Kedot TP "
                 "counts (41), not its Ke ones (12); it does not state the sign convention. Here "
                 "t < 0 means detections earlier than the button press.\n")
        fa = exp.ti_false_alarms(ev.setting)
        if fa:
            L.append(f"False alarms on the {n_ti} time-invariant reference runs (no change at all; "
                     "TICA excluded: its centre comes from these runs): "
                     + ", ".join(f"{m}-{p} {v}" for (m, p), v in fa.items()) + ".\n")
        if name != "default":
            L.append("### Targets (tracker issue), on this cohort\n")
            L.append(targets_markdown(ev) + "\n")
    if figures:
        L.append("## Figures\n")
        for f in figures:
            L.append(f"![{f}]({f})\n")
    if wall is not None or exp.timings:
        L.append("## Run time\n")
        t = exp.timings
        parts = [f"identification of {exp.n_runs} runs {t.get('identify_total', math.nan):.2f} s "
                 f"on {exp.jobs} worker(s)", f"evaluation {t.get('evaluation', math.nan):.2f} s"]
        if wall is not None:
            parts.append(f"wall time {wall:.2f} s ({exp.n_runs / wall:.1f} runs/s)")
        L.append("; ".join(parts) + ".\n")
    return "\n".join(L)


def write_report(exp: ExperimentResult, out_dir: str, command: Optional[str] = None,
                 wall: Optional[float] = None, plots: bool = True,
                 t_start: Optional[float] = None) -> List[str]:
    """Write summary.md, results.json and (``plots``) the figures; returns the written paths.

    ``t_start`` (a ``time.perf_counter()`` value): the wall time reported is measured from it
    to after the figures (``wall`` gives it directly)."""
    os.makedirs(out_dir, exist_ok=True)
    figs: List[str] = []
    if plots:
        f = "fig5_average_TV12F.png"
        if any(r.condition == "TV12F" for r in exp.records):
            _fig5(exp, os.path.join(out_dir, f))
            figs.append(f)
            rec = _pick_run(exp, "TV12F")
            for name, ev in exp.evaluations.items():
                for method, stem in (("TICA", "fig6_tica"), ("MA", "fig7_ma"), ("CUSUM", "fig7c_cusum")):
                    if all((method, p) in ev.setting.detectors for p in PARAMS):
                        f = f"{stem}_{name}.png"
                        _fig_run(exp, rec, ev.setting, method, os.path.join(out_dir, f))
                        figs.append(f)
        for name, ev in exp.evaluations.items():
            f = f"fig8_lags_{name}.png"
            _fig_lags(ev, os.path.join(out_dir, f))
            figs.append(f)
    if wall is None and t_start is not None:
        import time

        wall = time.perf_counter() - t_start
    res = results_dict(exp)
    if wall is not None:
        res["wall_time_s"] = wall
        res["runs_per_s"] = exp.n_runs / wall
    summary = summary_markdown(exp, command, wall, figs)
    p_md = os.path.join(out_dir, "summary.md")
    with open(p_md, "w", encoding="utf-8") as fh:
        fh.write(summary)
    p_js = os.path.join(out_dir, "results.json")
    with open(p_js, "w", encoding="utf-8") as fh:
        json.dump(res, fh, indent=1, default=float)
        fh.write("\n")
    return [p_md, p_js] + [os.path.join(out_dir, f) for f in figs]


# --- command line: tvid report ------------------------------------------------------------------
