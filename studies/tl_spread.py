#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Spread of the identified Ke, Kedot and TL = Kedot/Ke on time-invariant runs.

    .venv/bin/python studies/tl_spread.py

Cohorts stationary, high-drift (drift_corr 1) and high-drift-corr0, seed 1, 8 participants x 2
TI runs, the paper's RLS-ARX (tvid.Pipeline defaults). Per run, on the measurement window
(all three where the gains are valid and Ke > 0), the deviation of each sample (every 50th) from the
mean of the previous 10 s: a robust spread (IQR / 1.349) and the standard deviation, both over
the run's median; printed: the median over runs. Says how much of TL's constancy under
drift_corr 1 survives the identification. Quoted by EXPERIMENT.md ("the identification does
not keep TL constant").
"""
import argparse

import numpy as np

from tvid.lib.pipeline import Pipeline
from tvid.sim.cohort import Cohort
from tvid.sim.plant import simulate


def spread(x, ok, w=1000):
    """(IQR/1.349, sd) of x(k) - mean(x over the previous w valid samples), over median(x)."""
    x = np.where(ok, x, np.nan)
    d = []
    for k in range(w, x.size, 50):
        win = x[k - w:k]
        win = win[np.isfinite(win)]
        if win.size > w // 2 and np.isfinite(x[k]):
            d.append(x[k] - win.mean())
    d = np.array(d)
    med = np.nanmedian(x)
    q1, q3 = np.percentile(d, [25, 75])
    return (q3 - q1) / 1.349 / med, np.std(d) / med


def main(argv=None) -> None:
    argparse.ArgumentParser(description=__doc__.split("\n")[0],
                            formatter_class=argparse.RawDescriptionHelpFormatter,
                            epilog=__doc__.split("\n", 1)[1]).parse_args(argv)
    for spec in ("stationary", "high-drift", "high-drift-corr0"):
        c = Cohort(1, n_participants=8, n_reference=2, spec=spec)
        per = {"Ke": [], "Kedot": [], "TL": []}
        for rs in c.references():
            res = simulate(rs.scenario(), rs.pilot())
            out = Pipeline(None).run(res.e, res.u)
            m = res.measurement()
            ok = out.valid & (out.Ke > 0)
            tl = np.where(ok, out.Kedot / np.where(ok, out.Ke, 1), np.nan)
            for k, x in (("Ke", out.Ke), ("Kedot", out.Kedot), ("TL", tl)):
                per[k].append(spread(x[m], ok[m]))
        print(f"{spec:18s} " + "  ".join(
            f"{k} {np.median([a[0] for a in v]):.2f} (sd {np.median([a[1] for a in v]):.2f})"
            for k, v in per.items()))


if __name__ == "__main__":
    main()
