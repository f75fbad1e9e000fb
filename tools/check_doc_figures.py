#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Check that a document quotes the figures a measuring command just wrote.

  check_doc_figures.py coverage BUILD/coverage.json ASSURANCE.md   (gcovr's JSON summary)
  check_doc_figures.py cost BUILD/cost.json ASSURANCE.md           (tools/target_cost.py --json)

Each figure is formatted the way the document's summary table writes it, and must appear in the
table row of that check (the row whose first cell names it). Exit 1, with what was expected and
what the row says, when the document is out of step with the measurement.
"""
import json
import sys
from pathlib import Path


def coverage_figures(js: dict) -> list:
    return [f"lines {js['line_percent']:.1f} % ({js['line_covered']}/{js['line_total']})",
            f"branches {js['branch_percent']:.1f} % ({js['branch_covered']}/{js['branch_total']})"]


def cost_figures(js: dict) -> list:
    out = [f"{js['instr_per_step_steady']:.0f} instr/step", f"{js['lib_core_text']} B estimation chain",
           f"{js['lib_text']} B libtvid", f"{max(js['stack_static'].values())} B worst chain"]
    if "instr_per_step_steady_conventional" in js:   # the paper's covariance form beside the default
        out.append(f"conventional form {js['instr_per_step_steady_conventional']:.0f} instr/step")
    if "instr_per_step_steady_iv" in js:
        out.append(f"IV {js['instr_per_step_steady_iv']:.0f} instr/step")
    if "instr_per_step_steady_iv_t" in js:
        out.append(f"IV-T {js['instr_per_step_steady_iv_t']:.0f} instr/step")
    if "iv_image_linked" in js:
        out.append(f"bias-free application {js['iv_image_linked']} B")
    if "instr_node_pair" in js:
        out.append(f"node {js['instr_node_pair']:.0f} instr per frame pair")
    return out


ROWS = {"coverage": ("coverage", coverage_figures), "cost": ("cost", cost_figures)}


def main(argv) -> int:
    if len(argv) != 4 or argv[1] not in ROWS:
        print(__doc__, file=sys.stderr)
        return 2
    row_name, figures = ROWS[argv[1]]
    expected = figures(json.loads(Path(argv[2]).read_text()))
    rows = [ln for ln in Path(argv[3]).read_text(encoding="utf-8").splitlines()
            if ln.startswith(f"| {row_name} |")]
    if len(rows) != 1:
        print(f"{argv[3]}: expected one summary-table row '| {row_name} |', found {len(rows)}")
        return 1
    missing = [f for f in expected if f not in rows[0]]
    if missing:
        print(f"{argv[3]} is out of step with {argv[2]}: its {row_name} row lacks "
              + "; ".join(repr(m) for m in missing) + f"\n  row: {rows[0]}")
        return 1
    print(f"{argv[3]}: {row_name} figures as measured ({'; '.join(expected)})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
