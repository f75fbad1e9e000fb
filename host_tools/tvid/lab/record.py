# SPDX-License-Identifier: MIT
"""A lab run on disk, in the project's run format, so that ``tvid identify`` reads it like a
simulated run:

- ``LABEL.csv``: one row a sample, ``%.17g`` (exact round trip): t, ft, e, u, y (the truth of
  the loop), kc, wc (the vehicle's parameters per sample), press (1 at a sample the participant
  pressed), Ke_live, Kedot_live, valid_live (what libtvid estimated live; with --sigma also
  sigma_Ke_live, sigma_Kedot_live, converging_live), lateness [s] (how late the server's clock
  took the sample);
- ``LABEL.mat``: the same vectors, and the run's facts as MATLAB variables (condition,
  t_change, t_press, run_in, device, complete, timing figures);
- ``LABEL.json``: the run's facts in full: plan, condition, true change time, presses, input
  device, complete or why not, timing statistics, the live detections, the configuration, where
  the estimates came from (in-process, or tvid-fw over the bus with the run's checks);
- ``LABEL.candump`` (``tvid lab --bus`` only): every frame both ways, candump ``-L`` lines, as
  ``tvid hil --log`` writes them.

A save that fails part-way (a full disk) removes what it wrote, so a folder holds whole runs
only; the caller keeps the run and may write it again.

A run cut short (the participant's page closed, an abort, the server stopped) is written with
the samples it has and ``complete: false``; ``tvid score`` leaves such runs out and says so.
"""
from __future__ import annotations

import json
import math
import os
from datetime import datetime, timezone
from typing import Dict, List, Optional

import numpy as np

from tvid.csvio import write_columns
from tvid.lab.liverun import STICK_GAIN, LiveRun

__all__ = ["write_run", "record_paths", "read_meta", "list_runs", "RunRecordError", "CSV_COLUMNS"]

CSV_COLUMNS = ("t", "ft", "e", "u", "y", "kc", "wc", "press", "Ke_live", "Kedot_live", "valid_live",
               "lateness")


class RunRecordError(ValueError):
    """A recorded run's metadata is missing or unusable; the message names the file."""


def _columns(run: LiveRun) -> Dict[str, np.ndarray]:
    n = run.k
    c = {name: run.cols[name][:n] for name in ("t", "ft", "e", "u", "y", "kc", "wc")}
    press = np.zeros(n)
    for t in run.presses:
        press[min(int(round(t / run.T)), n - 1)] = 1.0
    c["press"] = press
    c["Ke_live"], c["Kedot_live"] = run.cols["Ke_live"][:n], run.cols["Kedot_live"][:n]
    c["valid_live"] = run.valid[:n]
    if run.sigma:               # with --sigma: the uncertainty as identify --sigma writes it
        c["sigma_Ke_live"], c["sigma_Kedot_live"] = run.cols["sigma_Ke_live"][:n], run.cols["sigma_Kedot_live"][:n]
        c["converging_live"] = run.converging[:n]
    c["lateness"] = run.cols["lateness"][:n]
    return c


def _meta(run: LiveRun, config: dict, session: dict) -> dict:
    p = run.plan
    complete = run.k == run.n and run.end_reason is None
    return {"format": "tvid-lab-run/1", "label": p.label, "plan": p.as_dict(), "condition": p.condition,
            "training": p.training, "run_in": p.run_in, "T": run.T, "t_change": run.vehicle.t_change,
            "t_press": None if math.isnan(run.first_press()) else run.first_press(),
            "presses": list(run.presses), "device": dict(run.device), "stick_gain": STICK_GAIN,
            "complete": complete, "end_reason": None if complete else (run.end_reason or "cut short"),
            "samples": run.k, "samples_planned": run.n,
            "started_utc": datetime.fromtimestamp(run.started_wall, timezone.utc).isoformat(),
            "timing": run.timing_stats(), "live_detections": run.detections(),
            "estimates": run.bank.info(), "notes": list(run.notes), "config": config, "session": session}


def _mat_facts(meta: dict) -> dict:
    tm = meta["timing"]
    out = {"condition": meta["condition"], "t_change": meta["t_change"],
           "t_press": np.nan if meta["t_press"] is None else meta["t_press"], "run_in": meta["run_in"],
           "device": meta["device"]["kind"], "device_id": meta["device"]["id"],
           "complete": bool(meta["complete"]), "end_reason": meta["end_reason"] or "",
           "late_samples": tm["late"], "missed_samples": tm["missed"]}
    for key in ("jitter_ms", "frame_ms", "input_to_display_ms"):
        for q in ("p50", "p99", "max"):
            v = tm[key][q]
            out[f"{key.replace('_ms', '')}_{q}_ms"] = np.nan if v is None else v
    return out


def record_paths(folder: str, run: LiveRun) -> List[str]:
    """The files :func:`write_run` writes for ``run``: CSV, MAT, [candump,] JSON (the JSON last)."""
    base = os.path.join(folder, run.plan.label)
    bus = [base + ".candump"] if run.bank.log_text else []
    return [base + ".csv", base + ".mat", *bus, base + ".json"]


def write_run(folder: str, run: LiveRun, config: dict, session: Optional[dict] = None) -> List[str]:
    """Write ``run`` as LABEL.csv, LABEL.mat (LABEL.candump) and LABEL.json into ``folder`` (the
    JSON last: its presence says the run is on disk in full). Returns the paths; raises OSError
    (disk full, no permission) for the caller to report, having removed what it wrote."""
    paths = record_paths(folder, run)
    try:
        _write(folder, run, config, session or {}, paths)
    except OSError:
        for p in paths + [paths[-1] + ".part"]:
            try:
                os.remove(p)
            except OSError:
                pass
        raise
    return paths


def _write(folder: str, run: LiveRun, config: dict, session: dict, paths: List[str]) -> None:
    import scipy.io

    os.makedirs(folder, exist_ok=True)
    cols = _columns(run)
    meta = _meta(run, config, session)
    if run.k >= 1:
        write_columns(paths[0], cols)
    else:                                      # nothing sampled: a header, so the file says so
        with open(paths[0], "w", encoding="ascii") as fh:
            fh.write(",".join(CSV_COLUMNS) + "\n")
    scipy.io.savemat(paths[1], {**{k: np.asarray(v, dtype=np.float64).reshape(-1, 1) for k, v in cols.items()},
                                **_mat_facts(meta)}, do_compression=True)
    if len(paths) == 4:
        with open(paths[2], "w", encoding="ascii") as fh:
            fh.write(run.bank.log_text)
    tmp = paths[-1] + ".part"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(meta, fh, indent=1, allow_nan=False)
        fh.write("\n")
    os.replace(tmp, paths[-1])


def read_meta(path: str) -> dict:
    """A run's facts (LABEL.json), checked for what scoring needs."""
    try:
        with open(path, encoding="utf-8") as fh:
            meta = json.load(fh)
    except OSError as exc:
        raise RunRecordError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise RunRecordError(f"{path}: not a JSON run record ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != "tvid-lab-run/1":
        raise RunRecordError(f"{path}: not a tvid lab run record (no format 'tvid-lab-run/1')")
    missing = [k for k in ("condition", "run_in", "t_change", "t_press", "complete", "training", "label")
               if k not in meta]
    if missing:
        raise RunRecordError(f"{path}: missing {', '.join(missing)}")
    return meta


def list_runs(folder: str) -> List[str]:
    """The run records (LABEL.json) of ``folder``, in the order flown (by label)."""
    if not os.path.isdir(folder):
        raise RunRecordError(f"{folder}: no such directory")
    return sorted(os.path.join(folder, f) for f in os.listdir(folder)
                  if f.endswith(".json") and f.startswith("run"))
