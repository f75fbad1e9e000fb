# SPDX-License-Identifier: MIT
"""How well each estimator identifies the pilot: bias, spread, settling and invalid share of
Ke, Kedot, zeta_nm, omega_nm against the simulator's truth, per remnant model and remnant
ratio, every estimator side by side on the same runs (``tvid identify-eval``).

The population is drawn here, from its own seed, and is tuned on by nothing: each pilot's
Ke, Kedot (before and after), zeta_nm and omega_nm are the published values scaled by
independent factors uniform in [1 - spread, 1 + spread]; the delay is 0.27 s, the one the
estimator's nk = 28 models exactly, so that what remains is the estimator's own error, not a
wrong nk (without remnant the ARX estimate is then exact). Definitions
(docs/ESTIMATORS.md):

* bias of a run: median over a window of (estimate - truth) / truth, on the samples where the
  retrieval is valid; windows: ``before`` the 20 s before the CE change, ``after`` the last
  20 s of the run. A table cell is the median over the runs of that cell.
* spread of a run: the interquartile range of the estimate in the window over the median truth.
* t63 / t90 (Ke, Kedot): from the adaptation midpoint (``t_change + adapt_lag``), the time
  after which the estimate stays, for at least 1 s, past 63 % / 90 % of the way from its own
  ``before`` median to its own ``after`` median (so a bias does not count as slowness);
  a run that never settles counts as infinitely slow.
* invalid: share of the estimating samples whose retrieval is not fully valid.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from tvid.experiment.executor import Executor, InProcess
from tvid.lib.pipeline import Config, Pipeline
from tvid.sim.plant import PilotParams, Scenario, simulate
from tvid.tables import text_table

PARAMS = ("Ke", "Kedot", "zeta", "omega")
TRUTH = {"Ke": "ke", "Kedot": "kedot", "zeta": "zeta", "omega": "omega"}
REMNANT_MODELS: Dict[str, dict] = {
    "nm": dict(remnant_at="nm"),
    "stick-lp1": dict(remnant_at="stick", remnant_filter="lp1"),
    "stick-lp3": dict(remnant_at="stick", remnant_filter="lp3"),
}
RATIOS = (0.05, 0.15, 0.25)
CONDITIONS = ("TV12F", "TV12S")
WINDOW = 20.0          # s, the before and after windows
RUN_IN = 20.0          # s before the measurement window: converged well before `before`
HOLD = 1.0             # s an estimate must stay past a settling level
EXACT_TAU = 0.27       # s: nk_true = 28, the paper's nk (PilotParams.constant's test vector)


TRACKING = dict(iv_boost=0.98, iv_boost_samples=300, iv_hold=True)   # IV-T (studies/forgetting_study.py)


def estimators(iv_boost: float = TRACKING["iv_boost"], iv_boost_samples: int = TRACKING["iv_boost_samples"],
               iv_hold: bool = TRACKING["iv_hold"]) -> Dict[str, Config]:
    """The estimators to compare, by name (identification only, no detectors): the paper's
    RLS-ARX, the closed-loop IV (tvid_iv, fed the forcing function), and the IV with its tracking
    options (IV-T: the B-only forgetting boost while the identified vehicle changes, and the hold
    of the last plausible estimate)."""
    return {"ARX": Config(detectors=[]), "IV": Config(detectors=[], estimator="iv"),
            "IV-T": Config(detectors=[], estimator="iv", iv_boost=iv_boost,
                           iv_boost_samples=iv_boost_samples, iv_hold=iv_hold)}


@dataclass(frozen=True)
class EvalRun:
    model: str
    ratio: float
    condition: str
    pilot: PilotParams
    seed: int


def population(n_pilots: int = 6, seed: int = 11, spread: float = 0.2,
               models: Sequence[str] = tuple(REMNANT_MODELS), ratios: Sequence[float] = RATIOS,
               conditions: Sequence[str] = CONDITIONS) -> List[EvalRun]:
    """Every (model, ratio, condition) x ``n_pilots`` pilots; one noise seed per run."""
    rng = np.random.default_rng(seed)
    runs = []
    for model in models:
        if model not in REMNANT_MODELS:
            raise ValueError(f"unknown remnant model {model!r} (one of {', '.join(REMNANT_MODELS)})")
        for ratio in ratios:
            for condition in conditions:
                for _ in range(n_pilots):
                    f = rng.uniform(1.0 - spread, 1.0 + spread, 6)
                    base = PilotParams.default(condition)
                    pilot = replace(base, ke_before=base.ke_before * f[0], ke_after=base.ke_after * f[1],
                                    kedot_before=base.kedot_before * f[2], kedot_after=base.kedot_after * f[3],
                                    zeta_nm=base.zeta_nm * f[4], omega_nm=base.omega_nm * f[5],
                                    tau=EXACT_TAU, remnant_ratio=float(ratio), **REMNANT_MODELS[model])
                    runs.append(EvalRun(model, float(ratio), condition, pilot, int(rng.integers(2 ** 31))))
    return runs


def settling(t: np.ndarray, x: np.ndarray, ok: np.ndarray, t_mid: float, lo: float, hi: float,
             fraction: float, hold: float = HOLD) -> float:
    """Seconds from ``t_mid`` until ``x`` stays past ``lo + fraction (hi - lo)`` for ``hold``
    seconds (invalid samples count as not past); inf if it never does."""
    level = lo + fraction * (hi - lo)
    past = ok & ((x >= level) if hi >= lo else (x <= level))
    past[t < t_mid - 1.0] = False          # the CE starts changing about 1 s before t_mid
    need = int(round(hold / (t[1] - t[0])))
    run = 0
    for i in np.flatnonzero(t >= t_mid - 1.0):
        run = run + 1 if past[i] else 0
        if run >= need:
            return float(t[i - need + 1] - t_mid)
    return float("inf")


SETTLING = tuple(f"{p}_t{f}" for p in ("Ke", "Kedot") for f in (63, 90))


def measure(sim, res, t_start: float) -> dict:
    """The figures of one run (module docstring); the estimator updates from ``t_start``."""
    t = sim.t
    tc, tend = sim.t_change, t[-1]
    wins = {"before": (t >= tc - WINDOW) & (t < tc), "after": t > tend - WINDOW}
    out: dict = {}
    for p in PARAMS:
        est, truth = getattr(res, p), getattr(sim, TRUTH[p])
        ok = res.valid_nm if p in ("zeta", "omega") else res.valid
        for w, m in wins.items():
            sel = m & ok
            if not sel.any():
                out[f"{p}_bias_{w}"] = out[f"{p}_iqr_{w}"] = float("nan")
                continue
            ref = float(np.median(truth[sel]))
            out[f"{p}_bias_{w}"] = float(np.median((est[sel] - truth[sel]) / truth[sel]))
            q1, q3 = np.percentile(est[sel], (25, 75))
            out[f"{p}_iqr_{w}"] = float((q3 - q1) / ref)
    t_mid = tc + sim.pilot.adapt_lag
    for p in ("Ke", "Kedot"):
        est, ok = getattr(res, p), res.valid
        lo = float(np.median(est[wins["before"] & ok])) if (wins["before"] & ok).any() else float("nan")
        hi = float(np.median(est[wins["after"] & ok])) if (wins["after"] & ok).any() else float("nan")
        for f in (0.63, 0.90):
            key = f"{p}_t{int(f * 100)}"
            out[key] = settling(t, est, ok, t_mid, lo, hi, f) if np.isfinite(lo + hi) else float("inf")
    estimating = t >= t_start
    out["invalid"] = float(np.mean(~(res.valid & res.valid_nm)[estimating]))
    return out


def evaluate_run(run: EvalRun, configs: Dict[str, Config], precision: str = "double") -> Dict[str, dict]:
    sim = simulate(Scenario(run.condition, run_in=RUN_IN, seed=run.seed), run.pilot)
    # ft goes to every estimator: the ARX estimate is bit-identical with or without it
    return {name: measure(sim, Pipeline(cfg, precision).run(sim.e, sim.u, sim.ft), cfg.t_start)
            for name, cfg in configs.items()}


@dataclass
class Evaluation:
    runs: List[EvalRun]
    figures: List[Dict[str, dict]]       # per run: estimator -> figures
    names: Tuple[str, ...]

    def cell(self, name: str, key: str, model: str, ratio: float, condition: Optional[str] = None,
             stat=np.median) -> float:
        vals = [f[name][key] for r, f in zip(self.runs, self.figures)
                if r.model == model and r.ratio == ratio and (condition is None or r.condition == condition)]
        vals = np.asarray(vals, dtype=float)
        vals = vals[~np.isnan(vals)]
        return float(stat(vals)) if len(vals) else float("nan")

    def groups(self) -> List[Tuple[str, float]]:
        seen: List[Tuple[str, float]] = []
        for r in self.runs:
            if (r.model, r.ratio) not in seen:
                seen.append((r.model, r.ratio))
        return seen


def _evaluate_item(item: Tuple[int, EvalRun], shared) -> Tuple[int, Dict[str, dict]]:
    i, run = item
    configs, precision = shared
    return i, evaluate_run(run, configs, precision)


def run_evaluation(n_pilots: int = 6, seed: int = 11, configs: Optional[Dict[str, Config]] = None,
                   models: Sequence[str] = tuple(REMNANT_MODELS), ratios: Sequence[float] = RATIOS,
                   precision: str = "double", executor: Optional[Executor] = None,
                   progress: bool = False) -> Evaluation:
    """Every run of the population evaluated (:func:`evaluate_run`), one work item per run on
    ``executor`` (default: in this process), with a progress bar on stderr."""
    import sys

    from tqdm import tqdm

    configs = estimators() if configs is None else configs
    runs = population(n_pilots, seed, models=models, ratios=ratios)
    ex = InProcess() if executor is None else executor
    figures: List[Optional[Dict[str, dict]]] = [None] * len(runs)
    with tqdm(total=len(runs), desc="identify-eval", unit="run", file=sys.stderr,
              disable=not progress, dynamic_ncols=True, leave=False) as bar:
        for i, f in ex.imap_unordered(_evaluate_item, list(enumerate(runs)), shared=(configs, precision)):
            figures[i] = f
            bar.update(1)
    return Evaluation(runs, figures, tuple(configs))   # type: ignore[arg-type]


def _pct(x: float) -> str:
    return "n/a" if np.isnan(x) else f"{100 * x:+.1f}"


def _sec(x: float) -> str:
    return "never" if np.isinf(x) else ("n/a" if np.isnan(x) else f"{x:.2f}")


def format_evaluation(ev: Evaluation) -> str:
    """Three tables: bias, spread, and dynamics (settling on TV12F, invalid share)."""
    bias_rows, iqr_rows, dyn_rows = [], [], []
    for model, ratio in ev.groups():
        for name in ev.names:
            lead = [model, f"{ratio:.2f}", name]
            bias_rows.append(lead + [_pct(ev.cell(name, f"{p}_bias_{w}", model, ratio))
                                     for p in PARAMS for w in ("before", "after")])
            iqr_rows.append(lead + [f"{100 * ev.cell(name, f'{p}_iqr_{w}', model, ratio):.1f}"
                                    for p in PARAMS for w in ("before", "after")])
            dyn_rows.append(lead + [_sec(ev.cell(name, f"{p}_t{f}", model, ratio, "TV12F"))
                                    for p in ("Ke", "Kedot") for f in (63, 90)]
                            + [f"{100 * ev.cell(name, 'invalid', model, ratio):.2f}"])
    cols = [f"{p} {w[0]}" for p in PARAMS for w in ("before", "after")]
    n = len(ev.runs) // max(1, len(ev.groups()))
    return "\n\n".join([
        f"Median bias [%] over {n} runs per row (TV12F and TV12S; b = the 20 s before the CE change, "
        "a = the last 20 s)",
        text_table(bias_rows, ["remnant", "ratio", "estimator"] + cols, right_from=3),
        "Spread: median IQR of the estimate [% of truth]",
        text_table(iqr_rows, ["remnant", "ratio", "estimator"] + cols, right_from=3),
        "Settling after the adaptation midpoint on TV12F [s] (median), invalid retrievals [% of estimating samples]",
        text_table(dyn_rows, ["remnant", "ratio", "estimator", "Ke t63", "Ke t90", "Kedot t63", "Kedot t90",
                              "invalid"], right_from=3),
    ])


def to_json(ev: Evaluation) -> dict:
    rows = []
    for model, ratio in ev.groups():
        for name in ev.names:
            rows.append({"remnant": model, "ratio": ratio, "estimator": name,
                         **{k: ev.cell(name, k, model, ratio, "TV12F" if k in SETTLING else None)
                            for k in sorted(ev.figures[0][name])}})
    return {"runs": len(ev.runs), "estimators": list(ev.names), "rows": rows}
