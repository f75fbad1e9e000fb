# SPDX-License-Identifier: MIT
"""Print, as JSON, a fingerprint of everything the simulator and its users produce: the pinned
runs of every option, the cohorts' participants, libtvid's estimates in both precisions, and a
small ``tvid tune`` (tuned.json without its run time, and tune.md's tables). test_dispatch.py
runs it under numpy's CPU-dispatch variations and compares.

Usage: python dispatch_fingerprint.py OUT_DIR
"""
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim_cases import digest, mixed_batch  # noqa: E402

from tvid.cli import main  # noqa: E402
from tvid.lib.pipeline import Config, Pipeline  # noqa: E402
from tvid.sim.cohort import COHORT_SPECS, Cohort  # noqa: E402
from tvid.sim.plant import PilotParams, Scenario, simulate  # noqa: E402


def _h(*arrays) -> str:
    m = hashlib.sha256()
    for a in arrays:
        m.update(np.ascontiguousarray(a).tobytes())
    return m.hexdigest()[:16]


def fingerprint(out_dir: Path) -> dict:
    import numpy._core._multiarray_umath as mu
    runs = [digest(simulate(sc, pp)) for sc, pp in mixed_batch()]
    people = hashlib.sha256(repr([[p.as_dict() for p in Cohort(s, spec=n).participants]
                                  for s in (1, 3) for n in COHORT_SPECS]).encode()).hexdigest()[:16]
    res = simulate(Scenario("TV12F", run_in=5.0, seed=2), PilotParams.default("TV12F"))
    estimates = {}
    for prec in ("double", "float"):
        for est in ("arx", "iv"):
            out = Pipeline(Config(estimator=est, sigma=True), prec).run(res.e, res.u, ft=res.ft)
            estimates[f"{prec}/{est}"] = _h(out.Ke, out.Kedot, out.valid, out.sigma)
    assert main(["tune", "--participants", "2", "--gen-cohort", "none", "--corr-cohorts", "none",
                 "--estimators", "arx", "--no-reports", "--no-plots", "--no-progress",
                 "--out-dir", str(out_dir)]) == 0
    tuned = json.loads((out_dir / "tuned.json").read_text())
    tuned["tuning"].pop("seconds")
    tables = [ln for ln in (out_dir / "tune.md").read_text().splitlines() if ln.startswith("|")]
    return {"features_on": [f for f, on in mu.__cpu_features__.items() if on],
            "runs": runs, "participants": people, "estimates": estimates,
            "tuned": hashlib.sha256(json.dumps(tuned, sort_keys=True).encode()).hexdigest()[:16],
            "tune_tables": hashlib.sha256("\n".join(tables).encode()).hexdigest()[:16]}


if __name__ == "__main__":
    print(json.dumps(fingerprint(Path(sys.argv[1]))))
