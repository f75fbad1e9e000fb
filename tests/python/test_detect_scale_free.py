# SPDX-License-Identifier: MIT
"""The scale-free detectors (MA-REL, TICA-REL, MA-SIGMA, CUSUM-SIGMA) against an independent numpy
implementation written from libtvid/include/tvid/tvid_detect.h's equations, in both precisions, on
a simulated Ke/Kedot trace (tvid.sim.simulate + tvid.Pipeline) and on hand-made traces; and their
scale invariance: a trace multiplied by a > 0 gives the same raw and confirmed outputs (to the
precision's rounding), where the absolute MA detector's change.

The reference: windows over the *valid* samples by numpy.lib.stride_tricks.sliding_window_view,
the window of a sample being the ma_len valid samples before it; c = window mean, s =
np.std(window, ddof=0) (population standard deviation, as the header defines s). It works in
float64 on the samples as the library sees them (rounded to the precision first), so a library
decision can differ from it only where the reference is within rounding of the band edge (or,
for CUSUM, of the decision interval); such samples are counted and excluded, and must be rare.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.lib.stride_tricks import sliding_window_view

import tvid
from tvid.sim import plant as sim

PRECISIONS = ("double", "float")
EPS = {"double": float(np.finfo(np.float64).eps), "float": float(np.finfo(np.float32).eps)}
DTYPE = {"double": np.float64, "float": np.float32}
SIGMA_FLOOR_ULPS = 64      # TVID_DETECT_SIGMA_FLOOR_ULPS
Z_MAX = 1.0e6              # TVID_DETECT_Z_MAX
# relative width of the "within rounding of the edge" zone where the reference may disagree
EDGE = {"double": 1e-9, "float": 1e-4}


def reference(p, valid, method, delta, n_s, dwell, side="both", centre=0.0, h=0.0, precision="double"):
    """raw, band_valid per sample and (onset, confirmation) or None, plus the per-sample
    distance of the decision from its edge (relative), from the header's equations."""
    x = np.asarray(p, dtype=DTYPE[precision]).astype(np.float64)
    delta, centre, h = (float(DTYPE[precision](v)) for v in (delta, centre, h))   # as the library holds them
    ok = np.asarray(valid, dtype=bool) & np.isfinite(x)
    N = x.size
    c = np.full(N, np.nan)
    s = np.full(N, np.nan)
    idx = np.flatnonzero(ok)
    v = x[idx]
    if method == "TICA-REL":
        c[idx] = centre
    elif v.size > n_s:
        w = sliding_window_view(v, n_s)[:-1]          # w[j] = v[j : j + n_s], the window of v[j + n_s]
        c[idx[n_s:]] = w.mean(axis=1)
        s[idx[n_s:]] = w.std(axis=1, ddof=0)
    band = ok & np.isfinite(c)
    sigma = method in ("MA-SIGMA", "CUSUM-SIGMA")
    if sigma:
        with np.errstate(invalid="ignore"):
            band &= (s > 0) & (s > SIGMA_FLOOR_ULPS * EPS[precision] * np.abs(c))
    d = x - c
    sgn = {"both": None, "above": 1.0, "below": -1.0}[side]
    raw = np.zeros(N, dtype=bool)
    margin = np.full(N, np.inf)
    if method == "CUSUM-SIGMA":
        g_up = g_dn = 0.0
        zero_up = zero_dn = 0
        change = np.zeros(N, dtype=np.int64)
        for k in np.flatnonzero(band):
            if not g_up > 0:
                zero_up = k - 1
            if not g_dn > 0:
                zero_dn = k - 1
            z = float(np.clip(d[k] / s[k], -Z_MAX, Z_MAX))
            g_up = max(0.0, g_up + z - delta)
            g_dn = max(0.0, g_dn - z - delta)
            if not g_up > 0:
                zero_up = k
            if not g_dn > 0:
                zero_dn = k
            up = side != "below" and g_up > h
            dn = side != "above" and g_dn > h
            raw[k] = up or dn
            change[k] = (zero_up if up else zero_dn) + 1
            gs = [g for g, use in ((g_up, side != "below"), (g_dn, side != "above")) if use]
            margin[k] = min(abs(g - h) for g in gs) / max(1.0, h)
    else:
        width = delta * (np.abs(c) if method in ("MA-REL", "TICA-REL") else s)
        dev = np.abs(d) if sgn is None else sgn * d
        with np.errstate(invalid="ignore"):
            raw = band & (dev > width)
            scale = np.abs(c) if method in ("MA-REL", "TICA-REL") else s
            margin = np.where(band, np.abs(dev - width) / np.maximum(scale, 1e-300), np.inf)
        change = np.arange(N)
    # dwell: the first run of raw valid samples whose index span reaches dwell
    conf = None
    in_run = False
    start = onset = 0
    for k in idx:
        if not raw[k]:
            in_run = False
            continue
        if not in_run:
            in_run, start, onset = True, k, int(change[k])
        if k - start >= dwell:
            conf = (onset, int(k))
            break
    return raw, band, conf, margin


def compare(det: tvid.Detector, p, valid, precision, min_raw=1):
    """Run the library and the reference; raw must agree away from the edge, the confirmation
    exactly when no sample up to it was near an edge."""
    res = tvid.TraceDetector(det, T=1.0, precision=precision).run(p, valid)
    raw, band, conf, margin = reference(p, valid, det.method, det.delta, det.n_s, int(round(det.dT)),
                                        det.side, det.centre, det.h, precision)
    near = margin < EDGE[precision]
    if det.method == "CUSUM-SIGMA":
        # a sum that once came within rounding of h may differ afterwards until it resets;
        # the whole trace stays comparable only without such a near-miss
        near = np.cumsum(near) > 0
    np.testing.assert_array_equal(np.isfinite(res.centre), band)
    bad = (res.raw != raw) & ~near
    assert not bad.any(), f"{det.name} {precision}: raw differs at {np.flatnonzero(bad)[:10]}"
    assert near.mean() < 0.01 or det.method == "CUSUM-SIGMA"
    assert raw.sum() >= min_raw
    lib_conf = (res.onset, res.confirmation) if res.confirmed else None
    upto = conf[1] if conf is not None else len(p) - 1
    if not near[: upto + 1].any():
        assert lib_conf == conf, f"{det.name} {precision}: {lib_conf} != reference {conf}"
    return res, raw


@pytest.fixture(scope="module")
def ke_traces():
    """Ke and Kedot of a TV12F run (gain change), both precisions, from the pipeline."""
    r = sim.simulate(sim.Scenario("TV12F", run_in=0.0, seed=11), sim.PilotParams.default("TV12F"))
    out = {}
    for prec in PRECISIONS:
        res = tvid.Pipeline(precision=prec).run(r.e, r.u)
        out[prec] = res
    return out


SIM_DETECTORS = [
    tvid.Detector("Ke", "MA-REL", 0.05, 1.0, 300, side="below"),
    tvid.Detector("Kedot", "MA-REL", 0.2, 5.0, 300),
    tvid.Detector("Ke", "TICA-REL", 0.2, 10.0, 0, centre=0.09, side="below"),
    tvid.Detector("Ke", "MA-SIGMA", 3.0, 5.0, 300),
    tvid.Detector("Kedot", "MA-SIGMA", 2.0, 0.0, 500, side="above"),
    tvid.Detector("Ke", "CUSUM-SIGMA", 0.5, 10.0, 300, h=5.0),
    tvid.Detector("Kedot", "CUSUM-SIGMA", 0.5, 0.0, 300, h=8.0, side="above"),
]


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("det", SIM_DETECTORS, ids=lambda d: f"{d.name}-{d.side}")
def test_simulated_trace_matches_reference(ke_traces, det, precision):
    res = ke_traces[precision]
    p = getattr(res, det.param)
    compare(det, p, res.valid, precision)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_pipeline_runs_the_new_kinds(ke_traces, precision):
    """The same detectors inside tvid.Pipeline agree with TraceDetector on the pipeline's trace."""
    r = sim.simulate(sim.Scenario("TV12F", run_in=0.0, seed=11), sim.PilotParams.default("TV12F"))
    cfg = tvid.Config().with_detectors(*SIM_DETECTORS[:4])
    res = tvid.Pipeline(cfg, precision=precision).run(r.e, r.u)
    for det, d in zip(SIM_DETECTORS[:4], res.detections):
        tr = tvid.TraceDetector(det, T=cfg.T, precision=precision).run(getattr(res, det.param), res.valid)
        np.testing.assert_array_equal(d.raw, tr.raw)
        assert (d.onset, d.confirmation) == (tr.onset, tr.confirmation)


def _noisy(n, seed, level=1.0, sd=0.01, step_at=None, step=0.0, invalid=0.02):
    rng = np.random.default_rng(seed)
    p = level + sd * rng.standard_normal(n)
    if step_at is not None:
        p[step_at:] += step
    valid = rng.random(n) > invalid
    p[rng.random(n) < invalid / 2] = np.nan
    return p, valid


# dT in samples (the tests run with T = 1). A sigma band widens as the step enters its window
# (s grows), so it confirms only a short dwell; CUSUM-SIGMA's h 12 keeps its in-control run
# length far beyond the 2000 samples before the step.
HAND = [
    ("MA-REL", dict(delta=0.03, n_s=50, dT=5)),
    ("MA-SIGMA", dict(delta=3.0, n_s=50, dT=2)),
    ("CUSUM-SIGMA", dict(delta=0.5, n_s=50, dT=3, h=12.0)),
    ("TICA-REL", dict(delta=0.03, n_s=0, dT=2, centre=1.0)),
]


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("side", ("both", "above", "below"))
@pytest.mark.parametrize("method,kw", HAND, ids=[h[0] for h in HAND])
def test_hand_traces_match_reference(method, kw, side, precision):
    step = {"both": 0.08, "above": 0.08, "below": -0.08}[side]    # 8 sd
    p, valid = _noisy(3000, 5, step_at=2000, step=step)
    det = tvid.Detector("Ke", method, side=side, **kw)
    res, raw = compare(det, p, valid, precision)
    assert res.confirmed and 2000 - 10 <= res.onset <= res.confirmation < 2100
    # the wrong side sees nothing of the step
    if side != "both":
        other = tvid.Detector("Ke", method, side="below" if side == "above" else "above", **kw)
        r2, _ = compare(other, p, valid, precision, min_raw=0)
        assert not r2.raw[2000:2100].any()


def test_hand_exact_cases():
    """Dyadic windows, exact in both precisions: {0, 2, 0, 2} has c 1, s 1."""
    for prec in PRECISIONS:
        base = [0.0, 2.0, 0.0, 2.0]
        r = tvid.TraceDetector(tvid.Detector("Ke", "MA-SIGMA", 1.5, 0.0, 4), precision=prec).run(
            np.array(base + [2.75]))
        assert r.raw.tolist() == [False] * 4 + [True] and r.centre[4] == 1.0
        td = tvid.TraceDetector(tvid.Detector("Ke", "MA-SIGMA", 1.5, 0.0, 4), precision=prec)
        td.run(np.array(base))
        assert td.scale() == 1.0
        r = tvid.TraceDetector(tvid.Detector("Ke", "MA-REL", 0.25, 0.0, 4, side="below"), precision=prec).run(
            np.array([2.0] * 4 + [1.5, 1.25]))   # band 0.5 about 2; then window mean 1.875
        assert r.raw.tolist() == [False] * 5 + [True]
        assert tvid.TraceDetector(tvid.Detector("Ke", "MA-REL", 0.1), precision=prec).scale() is None


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("method", ("MA-SIGMA", "CUSUM-SIGMA"))
def test_constant_trace_has_no_band(method, precision):
    """s = 0: no band, no alarm, no division by zero, whatever delta (even 0)."""
    p = np.full(1000, 0.3)
    det = tvid.Detector("Ke", method, 0.0, 0.0, 50, h=0.0)
    td = tvid.TraceDetector(det, precision=precision)
    r = td.run(p)
    assert not np.isfinite(r.centre).any() and not r.raw.any() and not r.confirmed
    assert td.scale() == 0.0 and td.check() == 0


def test_invalid_config_rejected():
    with pytest.raises(tvid.TvidError):
        tvid.TraceDetector(tvid.Detector("Ke", "TICA-REL", 0.1, centre=0.0))
    with pytest.raises(tvid.TvidError):
        tvid.TraceDetector(tvid.Detector("Ke", "MA-SIGMA", 3.0, n_s=1))
    with pytest.raises(tvid.TvidError):
        tvid.TraceDetector(tvid.Detector("Ke", "CUSUM-SIGMA", 0.5, h=-1.0))
    with pytest.raises(ValueError):
        tvid.TraceDetector(tvid.Detector("Ke", "MA-sigma", 3.0))


SCALES = (2.0 ** -7, 2.0 ** 10, 3.7, 0.013, 250.0)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_scale_invariance(ke_traces, precision):
    """Multiplying the trace by a > 0 leaves the relative and sigma detectors' raw and confirmed
    outputs unchanged: exactly for a power of two, else up to samples within rounding of an edge
    (at most a few); the absolute MA detector's outputs change."""
    res = ke_traces[precision]
    p, valid = res.Ke, res.valid
    dets = [d for d in SIM_DETECTORS if d.param == "Ke"]
    for det in dets:
        base = tvid.TraceDetector(det, precision=precision).run(p, valid)
        for a in SCALES:
            scaled = det if det.method != "TICA-REL" else tvid.Detector(
                det.param, det.method, det.delta, det.dT, det.n_s, centre=det.centre * a, side=det.side)
            r = tvid.TraceDetector(scaled, precision=precision).run(p * a, valid)
            diff = int((r.raw != base.raw).sum())
            # a power of two by its mantissa (exact bit test), not by np.log2 (a vectorised
            # transcendental whose last bit may follow the CPU)
            exact = math.frexp(a)[0] == 0.5
            if exact:
                assert diff == 0, f"{det.name} a={a}: {diff} raw samples differ"
                assert (r.onset, r.confirmation) == (base.onset, base.confirmation)
            else:
                assert diff <= 3, f"{det.name} a={a}: {diff} raw samples differ"
                assert r.confirmed == base.confirmed
                if diff == 0:
                    assert (r.onset, r.confirmation) == (base.onset, base.confirmation)
    ma = tvid.Detector("Ke", "MA", 0.01, 1.0, 300)
    base = tvid.TraceDetector(ma, precision=precision).run(p, valid)
    changed = 0
    for a in SCALES:
        r = tvid.TraceDetector(ma, precision=precision).run(p * a, valid)
        changed += int((r.raw != base.raw).sum() > 0 or (r.onset, r.confirmation) != (base.onset, base.confirmation))
    assert changed == len(SCALES)
