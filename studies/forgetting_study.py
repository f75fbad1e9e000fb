#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Issue 11, the settling and invalid-share targets: per-parameter (selective) forgetting and
vehicle-triggered forgetting boosts for the closed-loop IV, on identify-eval populations.

    .venv/bin/python studies/forgetting_study.py [--seed 3] [--pilots 6] [--only IV,IV/sf.99]
                                               [--remnant nm stick-lp1 stick-lp3] [--ratio 0.15]

Every figure is computed by ``tvid.experiment.identify_eval.measure`` (the definitions of
``tvid identify-eval`` and docs/ESTIMATORS.md: bias, spread, t63/t90 from the adaptation
midpoint, invalid share) on the populations ``identify_eval.population`` draws for the given
seed; tune on seeds other than 11 (the document's), check on 11 last. The ARX fallback is the
C pipeline's own RLS-ARX theta (double); each candidate IV runs in plain Python floats (the
studies/iv_study.py prototype of tvid_iv, P0 = 1e2 I, same guards), its theta retrieved by
libtvid's tvid_d2c. "IV" here is that prototype with the C defaults (a check that it agrees
with libtvid's IV row).

Selective forgetting ("sf"): P <- S (P - g phi' P) S with S = diag(lambda_i^-1/2), i.e. the
information matrix R = P^-1 is weighted R_ij <- sqrt(lambda_i lambda_j) R_ij: theta = (a1 a2 b0
b1) keeps the neuromuscular denominator A with lambda_a and forgets the pilot's gains B (b0,
b1: Ke and Kedot, with A fixed, are linear in them) with lambda_b. A congruence with a positive
diagonal, so a symmetric positive-definite P stays so (and in UD form: U_ij s_i/s_j, D_i s_i^2).
Boost ("bst"): lambda_b replaced by boost_lam while the identified vehicle's one-step error
exceeds 1 % of RMS(dy) and for boost_n samples after (the IV's own CE identification: knowledge
the support computer has), A untouched ("bst" with boost_a: all four, the earlier study's).
Gate ("gate"): IV updates paused for gate_n samples while the vehicle changes. Prefilter ("pf"):
data and instruments through (1 + a1 + a2)/A(q) of the auxiliary pilot (simplified refined IV).
Hold ("hold"): an updated but implausible IV theta is output as the last plausible one.
libtvid implements "IV/bstB.98/hold" (tvid_iv.h tracking options, identify-eval's IV-T); the
Python IV here equals the C step bit for bit, options on or off (the "IV" row beside "IV(C)"
shows it; the tests hold the C step to tests/python/iv_oracle.py, a trimmed copy of this IV).
The constants are the study's own (those of studies/iv_study.py's prototype, stated below).
Measured trade-offs and the variants dropped: docs/ESTIMATORS.md, "Tracking options of the IV".
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from typing import Dict, List, Sequence

import numpy as np

from tvid.experiment import identify_eval as ie
from tvid.lib import _libtvid_f64
from tvid.lib.pipeline import Config, Pipeline
from tvid.sim.plant import Scenario, simulate

# The prototype's constants (studies/iv_study.py's IV-CL, the values tvid_iv was given).
NK = 28                      # pilot delay, samples
START = 300                  # first estimating sample
P0 = 1.0e4                   # initial covariance of the CE identification
THETA0 = (-1.85, 0.85, 0.08, -0.08)
THETA_AUX0 = (-1.91211305, 0.92427096, 0.04427659, -0.04318238)  # docs/DESIGN.md test pilot
LAM = 0.99609


def plausible(th) -> bool:
    """A pilot the auxiliary loop may use (studies/iv_study.py): poles inside the unit circle
    with a margin and in its right half, a positive static gain."""
    a1, a2, b0, b1 = th[0], th[1], th[2], th[3]
    return (a1 < 0.0 < a2 < 0.999) and (-a1 < 1.0 + a2 - 1e-4) and (b0 + b1 > 0.0)


@dataclass(frozen=True)
class Cand:
    name: str
    lam_a: float = LAM        # forgetting of a1, a2
    lam_b: float = LAM        # forgetting of b0, b1
    boost_lam: float = 0.0    # lambda_b while the vehicle changes (0: off)
    boost_n: int = 300
    boost_from: int = 1000    # not during the CE model's own start-up
    boost_a: bool = False     # boost A as well (the earlier study's variant)
    gate_n: int = 0           # IV updates paused for gate_n samples after the vehicle's one-step error
                              # exceeded 1 % of RMS(dy) (0: off)
    pf: bool = False          # SRIV prefilter: u, e and the instruments through (1 + a1 + a2)/A(q),
                              # A of the auxiliary pilot (the latest plausible IV estimate)
    hold: bool = False        # output policy: a non-plausible IV theta is replaced by the last plausible one
    p0: float = 1.0e2
    p_cap: float = 1.0e6


def _d4(a, b):
    """dot4 of tvid_iv.c, same association (so the prototype equals the C step bit for bit)."""
    return ((a[0] * b[0]) + (a[1] * b[1])) + ((a[2] * b[2]) + (a[3] * b[3]))


def _scales(lam_a: float, lam_b: float):
    """(s_AA, s_AB, s_BB): entry (i, j) of P is multiplied by 1/sqrt(lambda_i lambda_j)."""
    if lam_a == lam_b:
        s = 1.0 / lam_a
        return s, s, s
    return 1.0 / lam_a, 1.0 / math.sqrt(lam_a * lam_b), 1.0 / lam_b


class IV:
    """tvid_iv's theta/P update with per-parameter forgetting: g = P z/(lambda_a + phi' P z),
    P <- [(P - g phi' P) s_ij], s = (s_AA, s_AB, s_BB) by the blocks of (a1 a2 | b0 b1). This is
    the vector-forgetting recursion of P/lambda_a (a congruence with diag(lambda_i^-1/2)); with
    lambda_b = lambda_a every s_ij is 1/lambda and the step is tvid_iv's, bit for bit."""

    def __init__(self, c: Cand):
        self.c = c
        self.reset(THETA0)
        self.resets = 0
        self.holds = 0

    def reset(self, theta):
        self.th = list(theta)
        self.P = [[self.c.p0 if i == j else 0.0 for j in range(4)] for i in range(4)]
        self.mx = 4.0 * self.c.p0

    def update(self, f, z, y, fb, lam_a, sc):
        P = self.P
        pz = [_d4(P[i], z) for i in range(4)]
        fp = [((f[0] * P[0][j]) + (f[1] * P[1][j])) + ((f[2] * P[2][j]) + (f[3] * P[3][j])) for j in range(4)]
        den = lam_a + _d4(f, pz)
        d = abs(den) - 1e-6 * lam_a
        if not (d > 0.0 and d * d > 1e-12 * (_d4(f, f) * _d4(pz, pz)) and _d4(z, z) > 1e-12):
            return 2
        inv = 1.0 / den
        err = y - _d4(f, self.th)
        g = [pz[i] * inv for i in range(4)]
        th = [self.th[i] + (g[i] * err) for i in range(4)]
        saa, sab, sbb = sc
        if self.mx * max(sc) > self.c.p_cap:
            saa = sab = sbb = 1.0
            self.holds += 1
        rows = ((saa, sab), (saa, sab), (sab, sbb), (sab, sbb))
        newP = []
        norm = 0.0
        for i in range(4):
            sa, sb = rows[i]
            r = [(P[i][0] - (g[i] * fp[0])) * sa, (P[i][1] - (g[i] * fp[1])) * sa,
                 (P[i][2] - (g[i] * fp[2])) * sb, (P[i][3] - (g[i] * fp[3])) * sb]
            norm = norm + ((abs(r[0]) + abs(r[1])) + (abs(r[2]) + abs(r[3])))
            newP.append(r)
        if not (norm <= 10.0 * self.c.p_cap and all(abs(x) <= 1e3 for x in th)):
            self.resets += 1
            self.reset(fb)
            return 3
        self.mx, self.th, self.P = norm, th, newP
        return 1


def run_iv(c: Cand, e, u, ft, arx: np.ndarray) -> np.ndarray:
    """theta the retrieval sees (N, 4), as the C pipeline forms it: the IV's on the samples
    where it updated, else the ARX fallback (the same sample's C RLS-ARX theta)."""
    n = len(e)
    iv = IV(c)
    out = np.array(arx, dtype=float)
    L = NK + 2
    eline = [0.0] * L
    ehline = [0.0] * L
    efl = [0.0] * L
    ehfl = [0.0] * L
    uf1 = uf2 = uhf1 = uhf2 = 0.0
    head = 0
    filled = 0
    u1 = u2 = y1 = y2 = uh1 = uh2 = yh1 = yh2 = 0.0
    ce = [0.9, 0.0, 0.0]
    m = [[P0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    ilc = 1.0 / 0.995
    ms_e = ms_u = ms_dy = 0.0
    aux = list(THETA_AUX0)
    aux_est = False           # aux holds an estimate (not theta_aux0)
    boost_left = 0
    gate_left = 0
    sc_norm = _scales(c.lam_a, c.lam_b)
    sc_boost = _scales(c.boost_lam if c.boost_a else c.lam_a, c.boost_lam) if c.boost_lam > 0.0 else sc_norm
    la_boost = c.boost_lam if (c.boost_lam > 0.0 and c.boost_a) else c.lam_a
    g2 = 400.0
    for k in range(n):
        ek_, uk_ = e[k], u[k]
        y = ft[k] - ek_
        head = head + 1 if head + 1 < L else 0
        eline[head] = ek_
        filled = min(L, filled + 1)
        ms_e = (0.999 * ms_e) + ((1.0 - 0.999) * (ek_ * ek_))
        ms_u = (0.999 * ms_u) + ((1.0 - 0.999) * (uk_ * uk_))
        if plausible(iv.th):
            aux = list(iv.th)
            aux_est = True
        if filled >= 3:
            f0, f1, f2 = y1 - y2, u1, u2
            v0 = ((m[0][0] * f0) + (m[0][1] * f1)) + (m[0][2] * f2)
            v1 = ((m[0][1] * f0) + (m[1][1] * f1)) + (m[1][2] * f2)
            v2 = ((m[0][2] * f0) + (m[1][2] * f1)) + (m[2][2] * f2)
            den = 0.995 + (((f0 * v0) + (f1 * v1)) + (f2 * v2))
            err = (y - y1) - (((f0 * ce[0]) + (f1 * ce[1])) + (f2 * ce[2]))
            ms_dy = (0.999 * ms_dy) + ((1.0 - 0.999) * (f0 * f0))
            if c.boost_lam > 0.0 and k >= c.boost_from and err * err > 1e-4 * ms_dy:
                boost_left = c.boost_n
            if c.gate_n > 0 and k >= c.boost_from and err * err > 1e-4 * ms_dy:
                gate_left = c.gate_n
            tr = (m[0][0] + m[1][1]) + m[2][2]
            s = ilc if tr < 3.0 * P0 else 1.0
            inv = 1.0 / den
            g0, g1, gg2 = v0 * inv, v1 * inv, v2 * inv
            ce[0] += g0 * err
            ce[1] += g1 * err
            ce[2] += gg2 * err
            n00 = (m[0][0] - (g0 * v0)) * s
            n01 = (m[0][1] - (g0 * v1)) * s
            n02 = (m[0][2] - (g0 * v2)) * s
            n11 = (m[1][1] - (g1 * v1)) * s
            n12 = (m[1][2] - (g1 * v2)) * s
            n22 = (m[2][2] - (gg2 * v2)) * s
            m = [[n00, n01, n02], [n01, n11, n12], [n02, n12, n22]]
        a = aux
        yh = (yh1 + (ce[0] * (yh1 - yh2))) + ((ce[1] * uh1) + (ce[2] * uh2))
        eh = ft[k] - yh
        uh = ((-(a[0] * uh1)) - (a[1] * uh2)) + ((a[2] * ehline[(head - NK) % L]) + (a[3] * ehline[(head - NK - 1) % L]))
        xu = abs(uh) - 1e-3
        xe = abs(eh) - 1e-3
        if not ((xu <= 0.0 or xu * xu <= g2 * ms_u) and (xe <= 2.0 * abs(ft[k]) or xe * xe <= g2 * ms_e)):
            ehline = [0.0] * L
            ehfl = [0.0] * L
            uhf1 = uhf2 = 0.0
            uh1 = uh2 = yh1 = yh2 = 0.0
            yh, uh, eh = 0.0, 0.0, ft[k]
        ehline[head] = eh
        if c.pf:
            fa1, fa2 = a[0], a[1]
            gdc = (1.0 + fa1) + fa2
            h1, h2 = (head - 1) % L, (head - 2) % L
            efl[head] = gdc * ek_ - fa1 * efl[h1] - fa2 * efl[h2]
            ehfl[head] = gdc * eh - fa1 * ehfl[h1] - fa2 * ehfl[h2]
            uf_k = gdc * uk_ - fa1 * uf1 - fa2 * uf2
            uhf_k = gdc * uh - fa1 * uhf1 - fa2 * uhf2
        if gate_left > 0 and k >= START:
            gate_left -= 1
        elif filled >= NK + 2 and k >= START:
            if c.pf:
                f = (-uf1, -uf2, efl[(head - NK) % L], efl[(head - NK - 1) % L])
                z = (-uhf1, -uhf2, ehfl[(head - NK) % L], ehfl[(head - NK - 1) % L])
                yy = uf_k
            else:
                f = (-u1, -u2, eline[(head - NK) % L], eline[(head - NK - 1) % L])
                z = (-uh1, -uh2, ehline[(head - NK) % L], ehline[(head - NK - 1) % L])
                yy = uk_
            boosting = boost_left > 0
            ev = iv.update(f, z, yy, arx[k], la_boost if boosting else c.lam_a, sc_boost if boosting else sc_norm)
            cur = iv.th if ev == 1 else arx[k]
            if c.hold and ev == 1 and aux_est and not plausible(iv.th):
                # tvid_iv's hold: an updated but implausible IV theta is replaced by the
                # auxiliary pilot (the last plausible IV theta), once there has been one
                cur = aux
            out[k] = cur
        boost_left = max(0, boost_left - 1)
        uh2, uh1 = uh1, uh
        if c.pf:
            uf2, uf1 = uf1, uf_k
            uhf2, uhf1 = uhf1, uhf_k
        yh2, yh1 = yh1, yh
        u2, u1 = u1, uk_
        y2, y1 = y1, y
    return out


_ffi, _lib = _libtvid_f64.ffi, _libtvid_f64.lib
_TH = _ffi.new("tvid_real_t[4]")
_OUT = _ffi.new("tvid_d2c_t *")


class Res:
    """The fields of RunResult that identify_eval.measure reads, from a theta trace."""

    def __init__(self, theta: np.ndarray, estimating: np.ndarray):
        n = len(theta)
        self.Ke, self.Kedot, self.zeta, self.omega = (np.zeros(n) for _ in range(4))
        self.valid = np.zeros(n, bool)
        self.valid_nm = np.zeros(n, bool)
        self.status = np.zeros(n, int)
        for k in np.flatnonzero(estimating):
            for i in range(4):
                _TH[i] = float(theta[k, i])
            self.status[k] = _lib.tvid_d2c(_TH, 0.01, _OUT)
            o = _OUT
            if o.valid & _lib.TVID_D2C_VALID_GAINS:
                self.valid[k] = True
                self.Ke[k], self.Kedot[k] = o.ke, o.kedot
            if o.valid & _lib.TVID_D2C_VALID_NM:
                self.valid_nm[k] = True
                self.zeta[k], self.omega[k] = o.zeta, o.omega


CANDS = {c.name: c for c in (
    Cand("IV"),
    Cand("IV/hold", hold=True),
    Cand("IV/l.993", lam_a=0.993, lam_b=0.993),
    Cand("IV/sf.993", lam_b=0.993),
    Cand("IV/sf.99", lam_b=0.99),
    Cand("IV/sf.99a.998", lam_a=0.998, lam_b=0.99),
    Cand("IV/sf.985a.998", lam_a=0.998, lam_b=0.985),
    Cand("IV/sf.99a.999", lam_a=0.999, lam_b=0.99),
    Cand("IV/bst.985", boost_lam=0.985, boost_n=500, boost_from=0, boost_a=True),
    Cand("IV/bstB.98", boost_lam=0.98, boost_n=300),
    Cand("IV/bstB.98a.998", lam_a=0.998, boost_lam=0.98, boost_n=300),
    Cand("IV/bstB.97a.998", lam_a=0.998, boost_lam=0.97, boost_n=300),
    Cand("IV/bstB.98a.998b.998", lam_a=0.998, lam_b=0.998, boost_lam=0.98, boost_n=300),
    Cand("IV/sf.99a.998/hold", lam_a=0.998, lam_b=0.99, hold=True),
    Cand("IV/bstB.98/hold", boost_lam=0.98, boost_n=300, hold=True),
    Cand("IV/sf.993/hold", lam_b=0.993, hold=True),
    Cand("IV/a.999bstB.98", lam_a=0.999, boost_lam=0.98, boost_n=300),
    Cand("IV/a.999bstB.98/hold", lam_a=0.999, boost_lam=0.98, boost_n=300, hold=True),
    Cand("IV/a.9995bstB.98/hold", lam_a=0.9995, boost_lam=0.98, boost_n=300, hold=True),
    Cand("IV/a.998bstB.97/hold", lam_a=0.998, boost_lam=0.97, boost_n=300, hold=True),
    Cand("IV/a.998b.998bstB.97/hold", lam_a=0.998, lam_b=0.998, boost_lam=0.97, boost_n=300, hold=True),
    Cand("IV/gate/bstB.98/hold", gate_n=100, boost_lam=0.98, boost_n=300, hold=True),
    Cand("IV/gate/bstB.97/hold", gate_n=100, boost_lam=0.97, boost_n=300, hold=True),
    Cand("IV/gate/a.999bstB.97/hold", gate_n=100, lam_a=0.999, boost_lam=0.97, boost_n=300, hold=True),
    Cand("IV/gate/bst.98/hold", gate_n=100, boost_lam=0.98, boost_n=300, boost_a=True, hold=True),
    Cand("IV/pf", pf=True),
    Cand("IV/pf/hold", pf=True, hold=True),
    Cand("IV/pf/gate/bst.98/hold", pf=True, gate_n=100, boost_lam=0.98, boost_n=300, boost_a=True, hold=True),
    Cand("IV/pf/gate/bstB.98/hold", pf=True, gate_n=100, boost_lam=0.98, boost_n=300, hold=True),
    Cand("IV/pf/sf.99/hold", pf=True, lam_b=0.99, hold=True),
    Cand("IV/pf/l.993/hold", pf=True, lam_a=0.993, lam_b=0.993, hold=True),
    Cand("IV/pf/sf.985/hold", pf=True, lam_b=0.985, hold=True),
    Cand("IV/pf/sf.99a.998/hold", pf=True, lam_a=0.998, lam_b=0.99, hold=True),
    Cand("IV/pf/gate/sf.99/hold", pf=True, lam_b=0.99, gate_n=100, hold=True),
    Cand("IV/pf/sf.99bstB.98/hold", pf=True, lam_b=0.99, boost_lam=0.98, boost_n=300, hold=True),
    Cand("IV/pf/gate/sf.99bstB.98/hold", pf=True, lam_b=0.99, gate_n=100, boost_lam=0.98, boost_n=300, hold=True),
    Cand("IV/pf/gate/bstB.97/hold", pf=True, gate_n=100, boost_lam=0.97, boost_n=300, hold=True),
    Cand("IV/bstB.97/hold", boost_lam=0.97, boost_n=300, hold=True),
    Cand("IV/bstB.98n500/hold", boost_lam=0.98, boost_n=500, hold=True),
    Cand("IV/a.999b.998bstB.97/hold", lam_a=0.999, lam_b=0.998, boost_lam=0.97, boost_n=300, hold=True),
)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=3, help="population seed (default: %(default)s)")
    ap.add_argument("--pilots", type=int, default=6, help="pilots per condition and remnant model (default: %(default)s)")
    ap.add_argument("--only", default="", metavar="NAMES",
                    help="comma-separated candidate names (default: every candidate)")
    ap.add_argument("--remnant", nargs="+", default=list(ie.REMNANT_MODELS), metavar="MODEL",
                    help="remnant models (default: %(default)s)")
    ap.add_argument("--ratio", type=float, nargs="+", default=[0.15], metavar="R",
                    help="remnant ratios (default: %(default)s)")
    args = ap.parse_args(argv)
    cands = [CANDS[n] for n in args.only.split(",")] if args.only else list(CANDS.values())
    t0 = time.time()
    runs = ie.population(args.pilots, args.seed, models=args.remnant, ratios=args.ratio)
    figs: List[Dict[str, dict]] = []
    for r in runs:
        sim = simulate(Scenario(r.condition, run_in=ie.RUN_IN, seed=r.seed), r.pilot)
        cfg = Config(detectors=[])
        arx = Pipeline(cfg).run(sim.e, sim.u, sim.ft)
        civ = Pipeline(Config(detectors=[], estimator="iv")).run(sim.e, sim.u, sim.ft)
        est = sim.t >= cfg.t_start
        f = {"ARX": ie.measure(sim, arx, cfg.t_start), "IV(C)": ie.measure(sim, civ, cfg.t_start)}
        e, u, ft = sim.e.tolist(), sim.u.tolist(), sim.ft.tolist()
        for c in cands:
            th = run_iv(c, e, u, ft, arx.theta)
            div = (not np.all(np.isfinite(th))) or float(np.abs(th).max()) > 1e3
            m = ie.measure(sim, Res(th, est), cfg.t_start)
            m["div"] = float(div)
            f[c.name] = m
        figs.append(f)
    names = ["ARX", "IV(C)"] + [c.name for c in cands]
    ev = ie.Evaluation(runs, figs, tuple(names))
    print(f"seed {args.seed}, {len(runs)} runs, {time.time() - t0:.0f} s\n")
    hdr = ("remnant", "est", "|Ke| b/a", "|Kd| b/a", "|z| b/a", "|w| b/a", "IQR Ke b/a", "IQR Kd b/a",
           "IQR z b", "Ke t90", "Kd t63", "Kd t90", "inv %")
    print("| " + " | ".join(hdr) + " |")
    print("|" + "---|" * len(hdr))
    worst: Dict[str, List[float]] = {}
    for model, ratio in ev.groups():
        for n in names:
            def c_(k, cond=None):
                return ev.cell(n, k, model, ratio, cond)
            b = {p: (c_(f"{p}_bias_before"), c_(f"{p}_bias_after")) for p in ie.PARAMS}
            q = {p: (c_(f"{p}_iqr_before"), c_(f"{p}_iqr_after")) for p in ie.PARAMS}
            t90k, t63d, t90d = c_("Ke_t90", "TV12F"), c_("Kedot_t63", "TV12F"), c_("Kedot_t90", "TV12F")
            inv = c_("invalid")
            cells = [model, n] + [f"{100 * b[p][0]:+.1f}/{100 * b[p][1]:+.1f}" for p in ie.PARAMS] \
                + [f"{100 * q[p][0]:.0f}/{100 * q[p][1]:.0f}" for p in ("Ke", "Kedot")] \
                + [f"{100 * q['zeta'][0]:.0f}", f"{t90k:.2f}", f"{t63d:.2f}", f"{t90d:.2f}", f"{100 * inv:.2f}"]
            print("| " + " | ".join(cells) + " |")
            w = worst.setdefault(n, [0.0] * 5)
            w[0] = max(w[0], *(abs(x) for p in ("Ke", "Kedot") for x in b[p]))
            w[1] = max(w[1], *(abs(x) for p in ("zeta", "omega") for x in b[p]))
            w[2] = max(w[2], t90k, t90d)
            w[3] = max(w[3], inv)
            w[4] += sum(fg.get(n, {}).get("div", 0.0) for r, fg in zip(runs, figs) if r.model == model)
    print("\nworst over remnant models (targets: 5 %, 20 %, 3 s, 2 %, 0)\n")
    print("| est | Ke,Kd bias % | z,w bias % | t90 s | inv % | div |\n|---|---|---|---|---|---|")
    for n, w in worst.items():
        print(f"| {n} | {100 * w[0]:.1f} | {100 * w[1]:.1f} | {w[2]:.2f} | {100 * w[3]:.2f} | {int(w[4])} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
