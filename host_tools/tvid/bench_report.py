# SPDX-License-Identifier: MIT
"""The report of ``tvid bench``, rendered from the run's JSON document alone.

The same text is printed after a run and written into BENCHMARKS.md by ``tvid bench
--update-doc BENCHMARKS.md``, with the document beside it (``bench/last_run.json``), so that a
test can hold the page to the run it quotes: no figure there is typed by hand.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

BEGIN = "<!-- tvid bench --update-doc: the last run's report; do not edit -->"
END = "<!-- end of the tvid bench report -->"
RECORD = Path("bench") / "last_run.json"   # beside BENCHMARKS.md, relative to its directory


def _median(xs) -> float:
    return float(np.median(np.asarray(xs, dtype=float)))


def rows(doc: Dict) -> List[Tuple[str, str, float, float, Optional[float]]]:
    """(label, per, median ns, min ns, ratio to the C full step) for every timed method."""
    r64 = doc["c_double"]["results"]
    r32 = doc["c_float"]["results"] if doc.get("c_float") else None
    py = doc["python"]
    full = r64["pipeline_est"]["median_ns"]
    out = []

    def add(label, unit, res, ratio=None):
        med = res["median_ns"]
        out.append((label, unit, med, res["min_ns"], med / full if ratio is None else ratio))

    add("C tvid_pipeline_step, double (full step)", "sample", r64["pipeline_est"])
    add("  same, averaged over all samples incl. warm-up", "sample", r64["pipeline"])
    if r32 is not None:
        add("C tvid_pipeline_step, float (full step)", "sample", r32["pipeline_est"])
    if "pipeline_iv_est" in r64:  # the pipeline with the closed-loop IV, same e, u, a stand-in ft
        add("C tvid_pipeline_step_ft, IV estimator, double", "sample", r64["pipeline_iv_est"])
        if r32 is not None and "pipeline_iv_est" in r32:
            add("C tvid_pipeline_step_ft, IV estimator, float", "sample", r32["pipeline_iv_est"])
    add("C tvid_rls_step alone, double", "sample", r64["rls_est"])
    if "rls_ud_est" in r64:  # the UD (Bierman) form of the covariance update, same data
        add("C tvid_rls_step alone, UD form, double", "sample", r64["rls_ud_est"])
        if r32 is not None and "rls_ud_est" in r32:
            add("C tvid_rls_step alone, float", "sample", r32["rls_est"])
            add("C tvid_rls_step alone, UD form, float", "sample", r32["rls_ud_est"])
    add("C tvid_d2c alone, double", "call", r64["d2c"])
    add("C two tvid_detector_step, double", "sample", r64["detect2"])
    for name, label in (("padasip", "padasip FilterRLS.adapt (RLS only)"),
                        ("numpy", "numpy RLS loop (RLS only)")):
        if name in py:
            add(label, "sample", py[name], _median(py[name]["ratio_by_round"]))
    return out


def verdicts(doc: Dict) -> Tuple[bool, Optional[bool]]:
    """(full step within its target, padasip ratio above its target or None without padasip)."""
    t = doc["targets"]
    ok_ns = doc["c_double"]["results"]["pipeline_est"]["median_ns"] <= t["full_step_ns"]
    py = doc["python"]
    ok_ratio = _median(py["padasip"]["ratio_by_round"]) >= t["padasip_ratio"] if "padasip" in py else None
    return ok_ns, ok_ratio


def render(doc: Dict) -> str:
    mach, meta = doc["machine"], doc["c_double"]["meta"]
    r64 = doc["c_double"]["results"]
    r32 = doc["c_float"]["results"] if doc.get("c_float") else None
    py, sc, rounds = doc["python"], doc["scenario"], doc["rounds"]
    full = r64["pipeline_est"]["median_ns"]
    cores = mach.get("cores")
    lines = [f"tvid bench — {doc['date']}",
             f"machine: {mach['cpu']}" + (f" @ {mach['cpu_mhz']:.0f} MHz" if "cpu_mhz" in mach else "") +
             f", {cores if cores else '?'} cores / {mach['logical_cpus']} logical CPUs" +
             (", virtual machine" if mach.get("virtualised") else "") +
             (f", load average {mach['loadavg'][0]:.2f} at start, {doc['load_at_end']:.2f} at end"
              if "loadavg" in mach else ""),
             f"software: {mach['os']}, C compiler {meta['compiler']}, Python {mach['python']}, "
             f"numpy {mach['numpy']}, padasip {mach['padasip'] or 'not installed'}",
             f"C benchmark: {doc['binary']}" + (f"; libtvid at {doc['libtvid']}" if doc.get("libtvid") else ""),
             f"data: {sc['condition']} run-in {sc['run_in']:g} s seed {sc['seed']}: {meta['samples']} samples, "
             f"{meta['estimating']} estimating (k >= {meta['first_estimating']}), e/u sha256 {sc['sha256_12']}",
             f"timing: {rounds} round(s) of C {doc['reps']} reps then Python {doc['py_reps']} rep(s); figures "
             f"are medians over the rounds of each round's median, ratios the median of the rounds' ratios",
             ""]
    table = rows(doc)
    w = max(len(r[0]) for r in table)
    lines.append(f"{'method':<{w}}  {'ns (median)':>12}  {'ns (min)':>10}  {'x C full step':>13}")
    for label, unit, med, mn, ratio in table:
        rs = f"{ratio:.2f}" if ratio is not None and ratio < 10 else (f"{ratio:.0f}" if ratio else "")
        lines.append(f"{label:<{w}}  {med:>12.1f}  {mn:>10.1f}  {rs:>13}   per {unit}")
    lines.append("")
    if "pipeline_iv_est" in r64:
        lines.append("IV estimator / the paper's pipeline, full step: double "
                     f"{r64['pipeline_iv_est']['median_ns'] / full:.2f}" +
                     (f", float {r32['pipeline_iv_est']['median_ns'] / r32['pipeline_est']['median_ns']:.2f}"
                      if r32 is not None and "pipeline_iv_est" in r32 else "") + " (target <= 2)")
    if "rls_ud_est" in r64:
        lines.append("UD form / conventional, tvid_rls_step alone: double "
                     f"{r64['rls_ud_est']['median_ns'] / r64['rls_est']['median_ns']:.2f}" +
                     (f", float {r32['rls_ud_est']['median_ns'] / r32['rls_est']['median_ns']:.2f}"
                      if r32 is not None and "rls_ud_est" in r32 else ""))
    glue = full - r64["rls_est"]["median_ns"] - r64["d2c"]["median_ns"] - r64["detect2"]["median_ns"]
    lines.append(f"C full step = RLS {r64['rls_est']['median_ns']:.1f} + d2c {r64['d2c']['median_ns']:.1f} + "
                 f"detectors {r64['detect2']['median_ns']:.1f} + pipeline glue {glue:.1f} ns (glue = the remainder)")
    lines.append(f"C run: windup holds {meta['windup_holds']}, d2c not fully valid at {meta['d2c_failures']} "
                 f"of {meta['estimating']} estimating samples, rejected inputs {meta['rejected']}")
    for name in ("padasip", "numpy"):
        if name in py:
            lines.append(f"cross-check {name} vs C pipeline theta: max |diff| {py[name]['max_abs_theta_diff']:.3g} "
                         f"over all {py[name]['calls']} updates, {py[name]['final_abs_theta_diff']:.3g} at the end")
    by_round = r64["pipeline_est"].get("median_ns_by_round", [full])
    if rounds > 1:
        lines.append("by round: full step " + " ".join(f"{x:.1f}" for x in by_round) + " ns" +
                     ("; padasip / full step " + " ".join(f"{x:.0f}" for x in py["padasip"]["ratio_by_round"])
                      if "padasip" in py else ""))
        best = min(range(rounds), key=lambda i: by_round[i])
        lines.append(f"least disturbed round ({best + 1}): full step {by_round[best]:.1f} ns" +
                     (f", padasip / full step {py['padasip']['ratio_by_round'][best]:.0f}x" if "padasip" in py else "") +
                     " (the median is the figure; this shows what a slow spell of the machine hides)")
    lines.append("")
    ok_ns, ok_ratio = verdicts(doc)
    t = doc["targets"]
    lines.append(f"target C full step <= {t['full_step_ns']:.0f} ns (double): {'met' if ok_ns else 'NOT met'} "
                 f"({full:.1f} ns)")
    if ok_ratio is not None:
        lines.append(f"target padasip / C full step >= {t['padasip_ratio']:.0f}x: "
                     f"{'met' if ok_ratio else 'NOT met'} ({_median(py['padasip']['ratio_by_round']):.0f}x)")
    return "\n".join(lines)


def block(doc: Dict) -> str:
    """What BENCHMARKS.md holds between its markers for this run."""
    return f"{BEGIN}\n```text\n{render(doc)}\n```\n{END}"


def record_path(page: Path) -> Path:
    return page.parent / RECORD


def replace(page_text: str, doc: Dict) -> str:
    i, j = page_text.find(BEGIN), page_text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"no report block between {BEGIN!r} and {END!r}")
    return page_text[:i] + block(doc) + page_text[j + len(END):]


def update_doc(page: Path, doc: Dict) -> None:
    """Write the run's report into the page and its document beside it."""
    text = replace(page.read_text(encoding="utf-8"), doc)
    record_path(page).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    page.write_text(text, encoding="utf-8")
