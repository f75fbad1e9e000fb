# SPDX-License-Identifier: MIT
"""The summary of a HIL run, printed like ``tvid demo`` prints the offline one."""
from __future__ import annotations

import sys
from typing import Dict, Optional, Tuple

import numpy as np

from tvid.bus.hil import HilRun
from tvid.bus.protocol import SIGMA_OUTPUTS, SOURCE_INNOV, Protocol
from tvid.bus.runner import counters_add
from tvid.experiment.scoring import TP_LIMIT, classify, window_time
from tvid.lib.node import COUNTER_NAMES
from tvid.tables import fmt, median_where, text_table

__all__ = ["summary"]

def _percentiles(x: np.ndarray) -> Optional[Tuple[float, float, float]]:
    if x.size == 0:
        return None
    return float(np.percentile(x, 50)), float(np.percentile(x, 99)), float(x.max())


def _innovation(h: HilRun, p, tc: float, tb: float) -> Optional[Dict[str, object]]:
    """The innovation detector's and the verdict's lines (Config.innov: AscInnovation and
    AscVerdict on the bus), scored like the detectors; None without it."""
    cfg, dec, sc = h.config, h.decoded, h.sim.scenario
    if cfg.innov is None:
        return None
    T = cfg.T
    stat = dec.innov_stat
    ok = np.isfinite(stat)
    on, cf = dec.innov_detection()
    on_t, cf_t = (None if x is None else x * T for x in (on, cf))
    score = classify(window_time(cf_t, sc.run_in), m=tc - sc.run_in)
    top = int(np.nanargmax(np.where(ok, stat, -np.inf))) if ok.any() else None
    p(f"\ninnovation detector (tvid-fw --innov-dir, {len(cfg.innov.directions)} direction(s), threshold "
      f"{cfg.innov.threshold:g}, dwell {cfg.innov.dwell} samples): T valid on {int(ok.sum())} of {dec.n} samples"
      + (f", max {stat[top]:.3g} at t = {top * T:.2f} s" if top is not None else "")
      + f", above the threshold on {int(dec.innov_raw.sum())}")
    p(f"  onset {fmt(on_t)} s, confirmed {fmt(cf_t)} s (conf.-change "
      f"{fmt(None if cf_t is None else cf_t - tc, '+.2f')}, conf.-button {fmt(None if cf_t is None else cf_t - tb, '+.2f')}), "
      f"score {score}")
    src, vc = dec.verdict()
    names = [d.name for d in cfg.detectors]
    vname = None if src is None else ("innov" if src == SOURCE_INNOV else Protocol().source_name(src, names))
    vt = None if vc is None else vc * T
    vscore = classify(window_time(vt, sc.run_in), m=tc - sc.run_in)
    p(f"verdict (the bank's first confirmation, AscVerdict): {vname or 'none'}"
      + (f" at t = {vt:.2f} s (conf.-change {vt - tc:+.2f} s), score {vscore}" if vt is not None else ""))
    if cfg.retrieve_every != 1:
        p(f"retrieval on every {cfg.retrieve_every}-th estimating sample: {int(dec.retrieved.sum())} retrieved")
    return {"innovation": {"valid": int(ok.sum()), "raw": int(dec.innov_raw.sum()), "onset_time": on_t,
                           "confirmation_time": cf_t, "score": score,
                           "max_stat": None if top is None else float(stat[top])},
            "verdict": {"source": vname, "confirmation_time": vt, "score": vscore},
            "retrieved": int(dec.retrieved.sum())}


def summary(h: HilRun, out=None) -> Dict[str, object]:
    """Print the run like ``tvid demo`` prints the offline one; return it as a dict (JSON)."""
    out = out if out is not None else sys.stdout
    p = lambda *a: print(*a, file=out)
    s, st, dec, cfg = h.sim, h.stream, h.decoded, h.config
    sc = s.scenario
    t = np.arange(dec.n) * cfg.T
    tc, tb = s.t_change, s.t_button
    p(f"tvid hil: {sc.condition} over {h.bus} ({h.mode}), default pilot, remnant ratio "
      f"{s.remnant_ratio:.2f}, run-in {sc.run_in:g} s, seed {sc.seed}; {dec.n} samples, "
      f"faults: {', '.join(map(str, h.faults)) or 'none'}")
    p(f"CE change at t = {tc:.2f} s (M = {sc.m:.2f} s into the measurement window), button press "
      f"at {tb:.2f} s; firmware: {st.lifetimes} lifetime(s), {len(st.rx)} frames received, "
      f"{sum(1 for x in st.tx_times if x is not None)} sent, {st.wall:.2f} s "
      f"({dec.n / max(st.wall, 1e-9):.0f} samples/s)")
    for note in st.events:
        p(f"  {note}")
    before = (t >= tc - 10.0) & (t < tc)
    after = t >= t[-1] - 10.0 + 0.5 * cfg.T
    truth = {"Ke": s.ke, "Kedot": s.kedot, "zeta": s.zeta, "omega": s.omega}
    rows = []
    for name in ("Ke", "Kedot", "zeta", "omega"):
        v = dec.nm_valid if name in ("zeta", "omega") else dec.gains_valid
        tr = dec.value(name)
        tt = truth[name][: dec.n]
        rows.append([name, fmt(median_where(tt, before), ".4g"), fmt(median_where(tr, before & v), ".4g"),
                     fmt(median_where(tt, after), ".4g"), fmt(median_where(tr, after & v), ".4g")])
    p("\nmedians over valid samples (firmware outputs): before = 10 s before the change, after = last 10 s")
    p(text_table(rows, ["param", "true before", "ident. before", "true after", "ident. after"]))
    nv = int(dec.gains_valid.sum())
    p(f"Ke/Kedot valid on {nv} of {dec.n} samples ({100.0 * nv / max(dec.n, 1):.1f}%; estimation "
      f"starts at {cfg.t_start:g} s); {dec.bursts} output bursts, {dec.extra_health} extra health "
      f"frames, {dec.stray} stray frames")
    t_hi = sc.run_in + TP_LIMIT
    drows, dets = [], []
    for i, d in enumerate(cfg.detectors):
        on, cf = dec.detection(i)
        on_t = None if on is None else on * cfg.T
        cf_t = None if cf is None else cf * cfg.T
        v = classify(window_time(cf_t, sc.run_in), m=tc - sc.run_in)
        dets.append({"name": d.name, "onset_time": on_t, "confirmation_time": cf_t, "score": v})
        drows.append([d.name, fmt(d.centre, ".4f") if d.kind.fixed_centre else "moving", fmt(on_t),
                      fmt(cf_t), fmt(None if on_t is None else on_t - tc, "+.2f"),
                      fmt(None if cf_t is None else cf_t - tc, "+.2f"),
                      fmt(None if cf_t is None else cf_t - tb, "+.2f"), v])
    p(f"\ndetectors (firmware bank); TP when {tc:.2f} < t_d < {t_hi:.2f} s, t_d = confirmation")
    p(text_table(drows, ["detector", "centre", "onset [s]", "confirmed [s]", "onset-change",
                     "conf.-change", "conf.-button", "score"]))
    innov = _innovation(h, p, tc, tb)
    bad = st.mismatches()
    p(f"\ntvid_node on the host (the firmware's C): {len(st.expected)} output frames predicted, "
      f"{len(st.rx)} received, "
      f"{'all identical' if not bad else f'{len(bad)} differ (first at frame {bad[0]})'}")
    mt = st.node_total()
    reported = [f for f in st.fw_counters if f is not None]
    fc: Optional[Dict[str, int]] = None
    if reported:
        fc = {}
        for f in reported:
            counters_add(fc, f)
    mr: Dict[str, int] = {}            # the host-side node over the lifetimes that reported
    for m, f in zip(st.node_counters, st.fw_counters):
        if f is not None:
            counters_add(mr, m)
    keys = [k for k in COUNTER_NAMES if mt.get(k) or (fc or {}).get(k)]
    mshow = mr if fc is not None else mt
    crow = [[k, str(mshow.get(k, 0)), "-" if fc is None else str(fc.get(k, "?")),
             "" if fc is None or fc.get(k) == mr.get(k, 0) else "MISMATCH"] for k in keys]
    if len(reported) < len(st.fw_counters):
        p(f"({len(st.fw_counters) - len(reported)} of {len(st.fw_counters)} firmware lifetimes ended "
          f"by SIGKILL without a report; the tvid-fw column covers the others)")
    hc = st.health_counts
    p(text_table(crow, ["counter", "host node", "tvid-fw", ""]))
    p(f"health frames (unwrapped): rejected {hc['rejected']}, lost {hc['lost']}, duplicate+late "
      f"{hc['duplicates']}")
    if h.offline is not None:
        o = h.offline
        p(f"offline tvid.Pipeline on the float32 inputs: Ke {o['Ke']}/{o['samples']}, Kedot "
          f"{o['Kedot']}, zeta {o['zeta']}, omega {o['omega']}, detection bits {o['raw']}/"
          f"{o['confirmed']}/{o['band_valid']}"
          + (f", sigma {'/'.join(str(o[k]) for k in SIGMA_OUTPUTS.values())}, converging "
             f"{o['converging']}" if "converging" in o else "")
          + (f", innovation T/flags/direction {o['innov_stat']}/{o['innov_flags']}/{o['innov_direction']}, "
             f"verdict source/flags {o['verdict_source']}/{o['verdict_flags']}" if "innov_stat" in o else "")
          + f" bit-identical -> {'IDENTICAL' if o['identical'] else 'DIFFERENT'}")
    if h.config.sigma:
        conv = np.flatnonzero(h.decoded.converging)
        p(f"uncertainty (tvid-fw --sigma): {conv.size} samples flagged Converging"
          + (f", the last at t = {conv[-1] * h.config.T:.2f} s" if conv.size else ""))
    lat = st.latencies() if h.mode == "realtime" else np.array([])
    pc = _percentiles(lat * 1e3) if lat.size else None
    if pc:
        p(f"latency frame-in -> last output frame (host clock, {h.bus}): p50 {pc[0]:.3f} ms, p99 "
          f"{pc[1]:.3f} ms, max {pc[2]:.3f} ms over {lat.size} samples")
    if h.log_path:
        p(f"log: {h.log_path} (candump -L; decode with: python -m cantools decode "
          f"{Protocol().dbc_path} < {h.log_path})")
    return {"condition": sc.condition, "bus": h.bus, "mode": h.mode, "samples": dec.n,
            "faults": [str(f) for f in h.faults], "detectors": dets, "frames_identical": not bad,
            "node_counters": st.node_counters, "fw_counters": st.fw_counters, "health_counts": hc,
            "offline": h.offline, "wall_s": st.wall, "lifetimes": st.lifetimes,
            "latency_ms": None if pc is None else dict(zip(("p50", "p99", "max"), pc)),
            "log": h.log_path, **(innov or {})}

