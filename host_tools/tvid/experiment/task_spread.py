# SPDX-License-Identifier: MIT
"""The identified-gain spread of a cohort on the published data set's task, measured as issue 21
measured it on the human trials: the calibration figure of the human-like cohort.

Per trial (``tvid.sim.dataset_task``): the libtvid pipeline configured as
``tvid identify --T 1/60 --nk 15 --n-s 900`` (``IDENTIFY_ARGS``; the caller builds the Config
with ``tvid identify``'s own parser, ``tvid.cli.identify.config_for``: this layer sits below
the command line), on the trial's ``e``, ``u``; the statistic is the sd of the identified
gain minus its trailing 10 s moving mean over ``|median gain|`` (``moving_deviation_spread``),
on the valid samples after the first 10 s (the estimator's start-up), a sample counting when
its whole window is valid. Over the trials: the median and the quartiles.

Where the issue's wording leaves a choice, this follows the project's adopted statistic
(docs/PARTICIPANTS.md): the trailing mean is taken over the samples after 10 s only, as over
a run's measurement window. That this is how the issue windowed it is an **inference**.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Dict, List, Optional, Sequence, Union

import numpy as np

from tvid.sim.cohort import Cohort, CohortSpec, moving_deviation_spread
from tvid.sim.dataset_task import FS, TaskTrial, cohort_trials

__all__ = ["HUMAN_TASK_SPREAD", "HUMAN_BOOTSTRAP", "IDENTIFY_ARGS", "WINDOW", "SKIP", "CALIBRATION_SEEDS",
           "trial_spread", "task_spread", "format_task_spread"]

# Issue 21, section 1: 70 trials of the published data set with the vehicle 1/(s(s+1)), the
# statistic above; median and quartiles over the trials. Measured by the author, not
# here (the data set is not in this repository).
HUMAN_TASK_SPREAD = {"Ke": {"median": 0.174, "q1": 0.129, "q3": 0.233},
                     "Kedot": {"median": 0.270, "q1": 0.196, "q3": 0.644}}
# The same statistic on the stationary-pilot bootstrap of those trials (a batch ARX fit
# of each trial re-driven with its own residual as remnant): the spread estimation noise alone
# gives, median over trials.
HUMAN_BOOTSTRAP = {"Ke": 0.159, "Kedot": 0.236}

IDENTIFY_ARGS = ("--T", repr(1.0 / 60.0), "--nk", "15", "--n-s", "900")
WINDOW = 10.0                 # [s] trailing moving mean
SKIP = 10.0                   # [s] start-up left out
# The cohorts the calibration pools: 5 x 8 participants x 9 trials = 360 trials, so that the
# figure is the cohort spec's and not one draw of 8 participants' (one seed's 72 trials move
# the median by about +-15 %: docs/PARTICIPANTS.md).
CALIBRATION_SEEDS = (1, 2, 3, 4, 5)


def trial_spread(trial: TaskTrial, config, fs: float = FS) -> Dict[str, float]:
    """The statistic of one trial for Ke and Kedot (NaN when no sample qualifies)."""
    from tvid.lib.pipeline import Pipeline   # noqa: PLC0415 (the compiled library)
    out = Pipeline(config).run(trial.result.e, trial.result.u)
    k0, w = int(round(SKIP * fs)), int(round(WINDOW * fs))
    return {p: abs(moving_deviation_spread(getattr(out, p)[k0:], w, out.valid[k0:]))
            for p in ("Ke", "Kedot")}


def _stationary(c: Cohort) -> Cohort:
    """The same participants without drift and lapses (remnant and base parameters kept)."""
    c.participants = [replace(p, drift_sd=0.0, lapse_rate=0.0, tau_drift_sd=0.0)
                      for p in c.participants]
    return c


def task_spread(spec: Union[str, dict, CohortSpec, None], config,
                seeds: Sequence[int] = CALIBRATION_SEEDS, n_participants: int = 8,
                trials: int = 9, stationary: bool = False) -> dict:
    """The statistic over ``n_participants x trials`` simulated trials of the data set's task
    in each cohort of ``seeds``, pooled, identified with ``config`` (the issue's:
    ``tvid.cli.identify.config_for(IDENTIFY_ARGS)``).

    ``stationary``: the same participants and trials with drift and lapses off, the
    counterpart of the issue's stationary-pilot bootstrap. Returns ``{"spec", "seeds",
    "trials", "stationary", "e_over_d_rms_max", "Ke", "Kedot"}``, each gain with ``median``,
    ``q1``, ``q3`` and ``per_trial``.
    """
    cfg = config
    per: Dict[str, List[float]] = {"Ke": [], "Kedot": []}
    e_max, name = 0.0, ""
    for seed in seeds:
        c = Cohort(seed, n_participants=n_participants, spec=spec)
        name = c.spec.name
        for tr in cohort_trials(_stationary(c) if stationary else c, trials):
            for k, v in trial_spread(tr, cfg).items():
                per[k].append(v)
            d_rms = float(np.sqrt(np.mean(tr.d * tr.d)))   # a report figure, not simulation
            e_max = max(e_max, float(np.sqrt(np.mean(tr.result.e ** 2))) / d_rms)
    rep = {"spec": name, "seeds": [int(s) for s in seeds], "trials": len(per["Ke"]),
           "stationary": bool(stationary), "e_over_d_rms_max": e_max}
    for k, v in per.items():
        q1, med, q3 = np.nanpercentile(np.asarray(v), [25, 50, 75])
        rep[k] = {"median": float(med), "q1": float(q1), "q3": float(q3), "per_trial": v}
    return rep


def format_task_spread(rep: dict, human: Optional[dict] = None) -> str:
    """One line per gain: the simulated median (IQR) beside the human figure."""
    what = "no drift, no lapses" if rep["stationary"] else "as specified"
    seeds = ", ".join(str(x) for x in rep["seeds"])
    lines = [f"cohort {rep['spec']!r} seeds {seeds} ({what}): {rep['trials']} trials of the "
             "data set's task, identified-gain deviation from its trailing 10 s mean, sd/|median|"]
    for k in ("Ke", "Kedot"):
        r = rep[k]
        line = f"  {k:6s} median {r['median']:.3f} (IQR {r['q1']:.3f}-{r['q3']:.3f})"
        if human is not None and k in human:
            h = human[k]
            line += (f"   human {h['median']:.3f} (IQR {h['q1']:.3f}-{h['q3']:.3f})"
                     if isinstance(h, dict) else f"   human bootstrap {h:.3f}")
        lines.append(line)
    lines.append(f"  (largest e RMS / d RMS over trials: {rep['e_over_d_rms_max']:.2f})")
    return "\n".join(lines)
