#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""ASSURANCE.md's cost table, written from what `tools/target_cost.py --json` measured.

  cost_table.py BUILD/cost.json ASSURANCE.md            check: exit 1 when the table is stale
  cost_table.py BUILD/cost.json ASSURANCE.md --update   rewrite the table in place

The table sits between two marker comments; nothing outside them is touched. Every cell is
computed from the JSON, so the document can only quote the last measurement
(`make target-cost` runs the check; `target_cost.py --update-doc` runs the update).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

BEGIN = "<!-- cost table: written by tools/target_cost.py --update-doc; do not edit -->"
END = "<!-- end of the cost table -->"

CHAIN = ("tvid_common", "tvid_rls", "tvid_d2c", "tvid_detect", "tvid_pipeline")
ENTRY_POINTS = {"tvid_pipeline_step": "pipeline_step", "tvid_pipeline_step_ft": "pipeline_step_iv",
                "tvid_pipeline_init": "pipeline_init", "tvid_pipeline_check": "pipeline_check",
                "tvid_rls_step": "rls_step", "tvid_d2c": "d2c", "tvid_detector_step": "detector_step",
                "tvid_innov_step": "innov_step",
                "tvid_node_rx": "node_rx", "tvid_node_init": "node_init", "tvid_node_finish": "node_finish"}


def _met(value: float, target: float) -> str:
    return "met" if value <= target else "**NOT met**"


def rows(js: dict) -> list:
    """(figure, value, budget) for every row, from the JSON alone."""
    b, t = js["budget"], js["target_iv"]
    objs = js["objects"]
    form = {"ud": "UD", "conventional": "conventional"}[js["rls_form_default"]]
    out = [
        ("instructions per pipeline step, steady state "
         f"({js['steady_samples']} of {js['samples']} samples estimating)",
         f"**{js['instr_per_step_steady']:.0f}** (the float default, {form} form): tvid_rls_step "
         f"{js['instr_rls_step']:.0f}, tvid_d2c {js['instr_d2c']:.0f}, MA detector "
         f"{js['instr_detector_ma']:.0f} each", f"<= {b['instr_per_step']}"),
    ]
    if "instr_per_step_steady_conventional" in js:
        out.append(("the paper's conventional covariance form, the same samples",
                    f"**{js['instr_per_step_steady_conventional']:.0f}** (tvid_rls_step "
                    f"{js['instr_rls_step_conventional']:.0f})", ""))
    out += [
        ("instructions per step over all samples; worst single step",
         f"{js['instr_per_step_all']:.0f}; {js['instr_step_max']} (+-40: SysTick resolution)", ""),
        ("`tvid_pipeline_check()` (background task, O(n_s))", f"{js['instr_pipeline_check']}", ""),
    ]
    if "instr_per_step_steady_sigma" in js:
        out.append(("the pipeline step with the uncertainty (`tvid_sigma`)",
                    f"**{js['instr_per_step_steady_sigma']:.0f}**; measured stack "
                    f"{js['stack_measured']['pipeline_step_sigma']} B; `tvid_sigma.c` "
                    f"{js['sigma_text']} B of text", ""))
    if "instr_per_step_steady_iv" in js:
        iv = js["instr_per_step_steady_iv"]
        cell = f"**{iv:.0f}** (target {t['instr_per_step']}: {_met(iv, t['instr_per_step'])}); " \
               f"`tvid_iv_step` alone {js['instr_iv_step']:.0f}"
        if "instr_per_step_steady_iv_t" in js:
            cell += f"; with the tracking options (IV-T) {js['instr_per_step_steady_iv_t']:.0f}"
        out.append(("the pipeline step with the IV estimator (`TVID_ESTIMATOR_IV`)",
                    cell + f"; measured stack {js['stack_measured']['pipeline_step_iv']} B",
                    f"{t['instr_per_step']} (target)"))
    if "instr_innov_step" in js:
        ti, inn = js["target_innov"]["instr_per_step"], js["instr_innov_step"]
        out.append(("the innovation detector, `tvid_innov_step` beside the pipeline (its reference RLS "
                    "included)", f"**{inn:.0f}** with one direction (target {ti}: {_met(inn, ti)}), "
                    f"{js['instr_innov_step_bank']:.0f} with a bank of {js['config'].get('TVID_INNOV_DIRS_MAX', 4)}; "
                    f"measured stack {js['stack_measured']['innov_step']} B; `tvid_innov.c` {js['innov_text']} B "
                    "of text", f"{ti} (target)"))
    if "instr_per_step_steady_innov" in js:
        ti, top, sparse = js["target_innov"]["instr_per_step"], js["instr_innov_on_top"], js["instr_innov_sparse_on_top"]
        out.append(("the pipeline step with the innovation detector as a stage (`cfg.innov_enabled`, one "
                    "direction): beside the paper's bank; alone, with the retrieval every 10th sample "
                    "(`cfg.retrieve_every`, no parameter detectors)",
                    f"**{js['instr_per_step_steady_innov']:.0f}**, {top:.0f} on top of the paper's step "
                    f"(target {ti}: {_met(top, ti)}); alone: **{js['instr_per_step_steady_innov_sparse']:.0f}**, "
                    f"{sparse:.0f} on top ({_met(sparse, ti)}); measured stack "
                    f"{js['stack_measured']['pipeline_step_innov']} B, "
                    f"{js['stack_measured']['pipeline_step_innov_sparse']} B; `tvid_pipeline_innov.c` "
                    f"{js['innov_stage_text']} B of text", f"{ti} on top (target)"))
    if js.get("instr_detector_scale_free"):
        out.append(("scale-free detectors, one `tvid_detector_step` each (Kedot trace, in the band)",
                    ", ".join(f"{k.upper()} {v:.0f}" for k, v in js["instr_detector_scale_free"].items()), ""))
    out += [
        ("flash: the paper's estimation chain (" + ", ".join(CHAIN) + ")",
         f"**{js['lib_core_text']} B** (" + ", ".join(f"{n[5:]} {objs[n]['text']}" for n in CHAIN if n in objs)
         + f"); {js['lib_core_text_with_ud']} B with `tvid_rls_ud`, which the float default links",
         f"<= {b['text']} B"),
        ("flash: libtvid, all of it",
         f"**{js['lib_text']} B** (" + ", ".join(f"{n[5:]} {o['text']}" for n, o in objs.items()
                                                   if n not in CHAIN) + ")", f"<= {b['text_all']} B"),
    ]
    if "iv_image_linked" in js:
        img = js["iv_image_linked"]
        out.append(("flash: the bias-free application (`tvid_target_image`: the IV pipeline and the "
                    "codec, the `TVID_WITH_` options at 0, `--gc-sections`)",
                    f"**{img} B** of libtvid (target {t['text']}: {_met(img, t['text'])}); the whole image "
                    f"{js['iv_image_linked_total']} B", f"{t['text']} B (target)"))
    out += [
        ("flash pulled in by linking libtvid whole",
         ", ".join(f"{k} {v} B" for k, v in sorted(js["linked_flash_by_archive"].items())
                   if not k.startswith("libtvid")), ""),
        ("RAM: libtvid data + bss", f"**{js['lib_data'] + js['lib_bss']} B**; linked: " +
         ", ".join(f"{k} {v} B" for k, v in sorted(js["linked_ram_by_archive"].items())), ""),
        ("heap", "**none**" if not js["heap_symbols"] else ", ".join(js["heap_symbols"]), "none"),
        ("stack, worst call chain", f"**{max(js['stack_static'].values())} B** static bound ("
         + " > ".join(js["stack_worst_chain"]) + ")", f"<= {b['stack']} B"),
        ("stack per entry point, static bound / measured", ", ".join(
            f"{f} {js['stack_static'][f]}/{js['stack_measured'][m]}" for f, m in ENTRY_POINTS.items()
            if f in js["stack_static"] and m in js["stack_measured"]), ""),
    ]
    s, c = js["sizes"], js["config"]
    out.append((f"instance sizes (n_s {c['TVID_MA_LEN_MAX']}, TVID_DETECTORS_MAX {c['TVID_DETECTORS_MAX']})",
                f"tvid_pipeline_t **{s['tvid_pipeline_t']} B** ({js['pipeline_t_2_detectors']} with "
                f"TVID_DETECTORS_MAX 2), " + ", ".join(f"{k} {v}" for k, v in s.items()
                                                      if k not in ("tvid_pipeline_t", "tvid_real_t")), ""))
    if "instr_node_pair" in js:
        out.append(("bus node: `tvid_node_rx` per received frame pair, steady state "
                    f"({js['node_steady_pairs']} of {js['node_pairs']} pairs)",
                    f"**{js['instr_node_pair']:.0f}** (e frame {js['instr_node_rx_e']:.0f}, u frame with the "
                    f"pipeline step and its burst {js['instr_node_rx_u_burst']:.0f}); the node's own share "
                    f"{js['instr_node_own']:.0f}; worst u frame {js['instr_node_pair_max_u']}; "
                    f"`tvid_node_finish()` with nothing pending {js['instr_node_finish']}", ""))
    return out


def render(js: dict) -> str:
    lines = [BEGIN, "| figure | value | budget |", "|---|---|---|"]
    lines += [f"| {a} | {v} | {b} |" for a, v, b in rows(js)]
    return "\n".join(lines + [END])


def replace(doc: str, table: str) -> str:
    i, j = doc.find(BEGIN), doc.find(END)
    if i < 0 or j < i:
        raise ValueError(f"the document has no cost table between {BEGIN!r} and {END!r}")
    return doc[:i] + table + doc[j + len(END):]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("json", type=Path, help="what tools/target_cost.py --json wrote")
    ap.add_argument("doc", type=Path, help="the document holding the table (ASSURANCE.md)")
    ap.add_argument("--update", action="store_true", help="rewrite the table instead of checking it")
    a = ap.parse_args(argv)
    table = render(json.loads(a.json.read_text()))
    doc = a.doc.read_text()
    try:
        new = replace(doc, table)
    except ValueError as exc:
        print(f"{a.doc}: {exc}")
        return 1
    if a.update:
        if new != doc:
            a.doc.write_text(new)
        print(f"{a.doc}: cost table written from {a.json}")
        return 0
    if new != doc:
        print(f"{a.doc}: the cost table is not what {a.json} measured; run "
              f"`python3 tools/target_cost.py --update-doc {a.doc}` (or this script with --update)")
        return 1
    print(f"{a.doc}: cost table as measured")
    return 0


if __name__ == "__main__":
    sys.exit(main())
