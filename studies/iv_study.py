#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Issue 11 item 3: bias-free closed-loop estimators beside RLS-ARX, on tvid.sim runs.

    .venv/bin/python studies/iv_study.py [--set tune|holdout|both] [--pilots 4] [--only ARX,IV-CL]
                                       [--remnants nm+lp1,stick+lp1,stick+lp3] [--conditions TV12F,TV12S]

About 3.5 min per set with the defaults (one core). Every candidate identifies the same
ARX(2,2,nk) pilot model (theta = a1 a2 b0 b1, nk 28, start at sample 300, theta0 of the
paper) sample by sample, in plain Python floats
(a prototype of the C step, not a batch method), and its theta is converted to Ke, Kedot,
zeta_nm, omega_nm by libtvid's own tvid_d2c (double build, through cffi).

Candidates (CANDIDATES below; IV-CL is what libtvid's tvid_iv implements, same constants)
  ARX        RLS-ARX, lambda 0.99609 (today's libtvid estimator); ARX/l0.993 a faster lambda.
  IV-CL      recursive IV, P0 = 1e2 I; the instrument is the ARX regressor rebuilt from an
             auxiliary closed loop driven by ft alone: the latest plausible IV estimate as the
             pilot (stable, poles in the right half of the unit disc, positive static gain;
             a nominal pilot until there is one) in the loop with a controlled element
             identified online by a 3-parameter RLS (lambda 0.995) on u -> y, y = ft - e (a
             noise-free function of u), in the form dy(k) = E dy(k-1) + d1 u(k-1) + d2 u(k-2)
             (the integrator of Kc/(s^2 + wc s) known, exact under ZOH). Guard: when the
             auxiliary u or e leaves 20 x its running RMS (10 s) the auxiliary loop restarts
             from rest (counted).
  IV-CL/p1e4 the same with P0 = 1e4 I (the paper's RLS value); IV-CL/arx the ARX estimate as
             the auxiliary pilot; IV-CL/gate IV updates paused for 1 s while the CE one-step
             error exceeds 1 % of RMS(dy); IV-CL/l0.993 a faster lambda; IV-CL/b.985 lambda
             0.985 while the CE one-step error exceeds 1 % of RMS(dy) (the vehicle is changing,
             also during the CE model's start-up) and for 5 s after; IV-CL/b.99late lambda
             0.99 for 3 s, not before sample 1000.
  IV-FT      recursive IV, no vehicle model: the instrument is (-x(k-1), -x(k-2), ft(k-nk),
             ft(k-nk-1)), x = the IV pilot estimate driven by ft itself (open loop).

Metrics, per run, then the median over runs (all relative to the exact truth of the sim):
  bias  median of (est - true)/true over the window, "pre" = the 20 s before the CE change,
        "post" = the last 20 s of the run; IQR = interquartile range of that ratio (spread);
  t63/t90  TV12F only: time from the pilot's adaptation midpoint (t_change + adapt_lag) until
        a 0.5 s moving average of Ke (Kedot) first reaches 63 % / 90 % of the way from the
        estimator's own pre level to its own post level (speed, separate from bias);
  inv   share of estimating samples whose retrieval is not fully valid (d2c status != OK);
  div   runs where theta went non-finite or beyond 1e3 (must be 0).
Pilots: the published TV12F/TV12S pilot with tau 0.27 s (nk_true = 28: the pilot is an exact
ARX(2,2,28) process, so the remnant is the only bias source), Ke, Kedot, zeta_nm, omega_nm
each scaled by a factor in [0.8, 1.2] drawn per pilot; "tune" and "holdout" use disjoint
seeds and pilots. Remnant ratio 0.15, models nm+lp1, stick+lp1, stick+lp3.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, replace
from typing import Dict, List, Sequence, Tuple

import numpy as np

from tvid.lib import _libtvid_f64
from tvid.sim import PilotParams, Scenario, simulate

NK = 28
START = 300
LAMBDA = 0.99609
P0 = 1.0e4
THETA0 = (-1.85, 0.85, 0.08, -0.08)
T_S = 0.01
REMNANTS = (("nm", "lp1"), ("stick", "lp1"), ("stick", "lp3"))
PARAMS = ("Ke", "Kedot", "zeta", "omega")


# --------------------------------------------------------------------------- estimators
@dataclass(frozen=True)
class Cand:
    name: str
    kind: str                 # "arx" | "ivcl" | "ivft"
    lam: float = LAMBDA
    lam_ce: float = 0.995     # forgetting of the CE identification (IV-CL)
    guard: float = 20.0       # aux-loop bound, multiples of the running RMS of e and u
    p_cap: float = 1.0e6      # cap on |P| = sum |P_ij| of the IV covariance
    aux: str = "iv"           # pilot in the auxiliary model: "iv" (the IV estimate while it is
                              # plausible, else the last plausible one) | "arx" (the ARX estimate
                              # while plausible, else the last plausible one)
    p0: float = P0            # initial (and reset) IV covariance p0 I
    gate: float = 0.0         # CE residual gate: IV updates pause for gate_n samples while the
                              # CE one-step error exceeds gate x RMS(dy) (0: off)
    gate_n: int = 100
    boost_lam: float = 0.0    # forgetting while the CE is changing and boost_n samples after (0: off)
    boost_n: int = 500
    boost_gate: float = 0.01  # CE one-step error above boost_gate x RMS(dy): the CE is changing
    boost_from: int = 0       # no boost before this sample (the CE model's own start-up)


def rls_arx(e: Sequence[float], u: Sequence[float], lam: float = LAMBDA) -> np.ndarray:
    """Reference RLS-ARX (the C estimator's update, without its windup cap)."""
    n = len(e)
    th = list(THETA0)
    P = [[P0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    out = np.empty((n, 4))
    il = 1.0 / lam
    for k in range(n):
        if k >= START and k >= NK + 1:
            f = (-u[k - 1], -u[k - 2], e[k - NK], e[k - NK - 1])
            v = [sum(P[i][j] * f[j] for j in range(4)) for i in range(4)]
            den = lam + sum(f[i] * v[i] for i in range(4))
            err = u[k] - sum(f[i] * th[i] for i in range(4))
            g = [vi / den for vi in v]
            for i in range(4):
                th[i] += g[i] * err
                for j in range(4):
                    P[i][j] = (P[i][j] - g[i] * v[j]) * il
        out[k] = th
    return out


THETA_AUX0 = (-1.91211305, 0.92427096, 0.04427659, -0.04318238)  # docs/DESIGN.md test pilot


def plausible(th) -> bool:
    """A pilot the auxiliary loop may use: both poles inside the unit circle with a margin and
    in its right half (a1 < 0 < a2: positive real poles or a complex pair with Re > 0), and a
    positive static gain (b0 + b1 > 0). Cheap and branch-light: the C module's test."""
    a1, a2, b0, b1 = th[0], th[1], th[2], th[3]
    return (a1 < 0.0 < a2 < 0.999) and (-a1 < 1.0 + a2 - 1e-4) and (b0 + b1 > 0.0)


class IVState:
    """Recursive IV, non-symmetric P: K = P z/(lam + phi' P z), P = (P - K phi' P)/lam."""

    def __init__(self, lam: float, p_cap: float, p0: float = P0):
        self.lam = lam
        self.p0 = p0
        self.p_cap = p_cap
        self.reset(THETA0)
        self.skips = 0
        self.fallbacks = 0
        self.holds = 0

    def reset(self, theta):
        self.th = list(theta)
        self.P = [[self.p0 if i == j else 0.0 for j in range(4)] for i in range(4)]
        self.mx = 4.0 * self.p0

    def update(self, f, z, y, arx_theta, lam=None):
        lam = self.lam if lam is None else lam
        P = self.P
        pz = [P[i][0] * z[0] + P[i][1] * z[1] + P[i][2] * z[2] + P[i][3] * z[3] for i in range(4)]
        fp = [f[0] * P[0][j] + f[1] * P[1][j] + f[2] * P[2][j] + f[3] * P[3][j] for j in range(4)]
        q = f[0] * pz[0] + f[1] * pz[1] + f[2] * pz[2] + f[3] * pz[3]
        den = lam + q
        nf = math.sqrt(sum(x * x for x in f))
        npz = math.sqrt(sum(x * x for x in pz))
        zz = z[0] * z[0] + z[1] * z[1] + z[2] * z[2] + z[3] * z[3]
        if not (abs(den) > 1e-6 * (lam + nf * npz) and zz > 1e-12):   # degenerate instrument
            self.skips += 1
            return
        g = [x / den for x in pz]
        err = y - (f[0] * self.th[0] + f[1] * self.th[1] + f[2] * self.th[2] + f[3] * self.th[3])
        scale = 1.0 / lam
        if self.mx * scale > self.p_cap:          # decided from the last update's P, before touching P
            scale = 1.0
            self.holds += 1
        newP = [[(P[i][j] - g[i] * fp[j]) * scale for j in range(4)] for i in range(4)]
        mx = sum(abs(newP[i][j]) for i in range(4) for j in range(4))      # |P| = sum |P_ij|
        th = [self.th[i] + g[i] * err for i in range(4)]
        if (not all(math.isfinite(x) for x in th)) or max(abs(x) for x in th) > 1e3 or not math.isfinite(mx) \
                or mx > 10.0 * self.p_cap:
            self.fallbacks += 1
            self.reset(arx_theta)
            return
        self.mx = mx
        self.th = th
        self.P = newP


def run_candidate(c: Cand, e, u, ft, arx: np.ndarray) -> Tuple[np.ndarray, Dict[str, int]]:
    """theta trace (N, 4) of candidate c; arx = the ARX trace (its fall-back)."""
    if c.kind == "arx":
        return (arx if c.lam == LAMBDA else rls_arx(e, u, c.lam)), {}
    n = len(e)
    iv = IVState(c.lam, c.p_cap, c.p0)
    ms_dy = 0.0
    gate_left = 0
    gated = 0
    boost_left = 0
    boosted = 0
    out = np.empty((n, 4))
    # auxiliary signals (instruments), histories as lists indexed by sample
    uh = [0.0] * n
    eh = [0.0] * n
    yh1 = yh2 = 0.0
    # CE identification with its integrator known: dy(k) = E dy(k-1) + d1 u(k-1) + d2 u(k-2),
    # dy(k) = y(k) - y(k-1), y = ft - e (exact for Kc/(s^2 + wc s) under ZOH, noise-free)
    ce = [0.9, 0.0, 0.0]
    Pc = [[P0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    ilc = 1.0 / c.lam_ce
    y = [ft[k] - e[k] for k in range(n)]
    ms_e = ms_u = 0.0
    a_rms = 0.999                      # running mean squares of e and u for the guard
    guards = 0
    aux_th = list(THETA_AUX0)
    for k in range(n):
        ms_e = a_rms * ms_e + (1.0 - a_rms) * e[k] * e[k]
        ms_u = a_rms * ms_u + (1.0 - a_rms) * u[k] * u[k]
        # the auxiliary pilot: the latest plausible estimate (IV first, else ARX), else the last one
        if c.aux == "iv" and plausible(iv.th):
            aux_th = list(iv.th)
        elif c.aux == "arx" and plausible(arx[k]):
            aux_th = list(arx[k])
        th = aux_th
        if c.kind == "ivcl":
            if k >= 2:                 # CE RLS on noise-free u -> y
                f = (y[k - 1] - y[k - 2], u[k - 1], u[k - 2])
                v = [Pc[i][0] * f[0] + Pc[i][1] * f[1] + Pc[i][2] * f[2] for i in range(3)]
                den = c.lam_ce + f[0] * v[0] + f[1] * v[1] + f[2] * v[2]
                err = (y[k] - y[k - 1]) - (f[0] * ce[0] + f[1] * ce[1] + f[2] * ce[2])
                ms_dy = a_rms * ms_dy + (1.0 - a_rms) * f[0] * f[0]
                if c.gate > 0.0 and err * err > c.gate * c.gate * ms_dy:
                    gate_left = c.gate_n
                if c.boost_lam > 0.0 and k >= c.boost_from and err * err > c.boost_gate * c.boost_gate * ms_dy:
                    boost_left = c.boost_n
                g = [vi / den for vi in v]
                sc = ilc if (Pc[0][0] + Pc[1][1] + Pc[2][2]) < 3.0 * P0 else 1.0
                for i in range(3):
                    ce[i] += g[i] * err
                    for j in range(3):
                        Pc[i][j] = (Pc[i][j] - g[i] * v[j]) * sc
            yk = yh1 + ce[0] * (yh1 - yh2) + ce[1] * (uh[k - 1] if k >= 1 else 0.0) \
                + ce[2] * (uh[k - 2] if k >= 2 else 0.0)
            ek = ft[k] - yk
        else:
            yk = 0.0
            ek = ft[k]
        ed0 = eh[k - NK] if k >= NK else 0.0
        ed1 = eh[k - NK - 1] if k >= NK + 1 else 0.0
        uk = -th[0] * (uh[k - 1] if k >= 1 else 0.0) - th[1] * (uh[k - 2] if k >= 2 else 0.0) \
            + th[2] * ed0 + th[3] * ed1
        lim_e = c.guard * math.sqrt(ms_e) + 1e-3
        lim_u = c.guard * math.sqrt(ms_u) + 1e-3
        if not (abs(uk) <= lim_u and abs(ek) <= max(lim_e, 2.0 * abs(ft[k]) + 1e-3)):
            guards += 1            # aux loop runs away: restart it from rest
            for j in range(max(0, k - NK - 2), k):
                uh[j] = 0.0
                eh[j] = 0.0 if c.kind == "ivcl" else ft[j]
            yk = 0.0
            uk = 0.0
            ek = ft[k]
            yh1 = yh2 = 0.0
        eh[k] = ek
        uh[k] = uk
        yh2 = yh1
        yh1 = yk
        if gate_left > 0:
            gate_left -= 1
            gated += 1 if k >= START else 0
        elif k >= START:
            f = (-u[k - 1], -u[k - 2], e[k - NK], e[k - NK - 1])
            z = (-uh[k - 1], -uh[k - 2], eh[k - NK], eh[k - NK - 1])
            boosted += 1 if boost_left > 0 else 0
            iv.update(f, z, u[k], arx[k], c.boost_lam if boost_left > 0 else None)
        boost_left = max(0, boost_left - 1)
        out[k] = iv.th
    return out, {"skips": iv.skips, "fallbacks": iv.fallbacks, "holds": iv.holds, "guards": guards, "gated": gated, "boosted": boosted}


# --------------------------------------------------------------------------- retrieval
_ffi, _lib = _libtvid_f64.ffi, _libtvid_f64.lib
_TH = _ffi.new("tvid_real_t[4]")
_OUT = _ffi.new("tvid_d2c_t *")


def gains(theta: np.ndarray, idx: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(len(idx), 4) Ke Kedot zeta omega (NaN where invalid) and the per-sample status."""
    res = np.full((len(idx), 4), np.nan)
    st = np.zeros(len(idx), dtype=int)
    for r, k in enumerate(idx):
        th = theta[k]
        for i in range(4):
            _TH[i] = float(th[i])
        s = _lib.tvid_d2c(_TH, T_S, _OUT)
        st[r] = s
        if _OUT.valid & _lib.TVID_D2C_VALID_GAINS:
            res[r, 0] = _OUT.ke
            res[r, 1] = _OUT.kedot
        if _OUT.valid & _lib.TVID_D2C_VALID_NM:
            res[r, 2] = _OUT.zeta
            res[r, 3] = _OUT.omega
    return res, st


# --------------------------------------------------------------------------- scenario set
def pilots(which: str, condition: str, n: int) -> List[Tuple[int, PilotParams]]:
    """n (seed, pilot) pairs; tune and holdout draw from disjoint seeds and factor streams."""
    base_seed = 1 if which == "tune" else 1001
    rng = np.random.default_rng(7 if which == "tune" else 77)
    out = []
    for i in range(n):
        fk, fkd, fz, fw = rng.uniform(0.8, 1.2, 4)
        p = PilotParams.default(condition, tau=0.27, remnant_ratio=0.15)
        p = replace(p, ke_before=p.ke_before * fk, ke_after=p.ke_after * fk,
                    kedot_before=p.kedot_before * fkd, kedot_after=p.kedot_after * fkd,
                    zeta_nm=p.zeta_nm * fz, omega_nm=p.omega_nm * fw)
        out.append((base_seed + i, p))
    return out


def settle(t, x, t0, pre, post, frac):
    """First time after t0 at which the 0.5 s moving average of x is frac of the way pre->post."""
    if not (math.isfinite(pre) and math.isfinite(post)) or pre == post:
        return math.nan
    ok = np.isfinite(x)
    xs = np.where(ok, x, 0.0)
    w = 50 // STRIDE if STRIDE < 50 else 1
    cs = np.cumsum(xs)
    cn = np.cumsum(ok)
    ma = (cs[w:] - cs[:-w]) / np.maximum(cn[w:] - cn[:-w], 1)
    tt = t[w:]
    target = pre + frac * (post - pre)
    sel = tt >= t0
    hit = (ma - target) * np.sign(post - pre) >= 0.0
    idx = np.nonzero(sel & hit)[0]
    return float(tt[idx[0]] - t0) if len(idx) else math.inf


STRIDE = 5          # retrieval every 5th sample for the metrics


def evaluate(cands: Sequence[Cand], which: str, n_pilots: int, conditions=("TV12F", "TV12S"),
             remnants=REMNANTS):
    rows: Dict[Tuple[str, str, str], List[Dict[str, float]]] = {}
    for cond in conditions:
        for seed, pil in pilots(which, cond, n_pilots):
            for at, filt in remnants:
                p = replace(pil, remnant_at=at, remnant_filter=filt)
                run = simulate(Scenario(cond, run_in=0.0, seed=seed), p)
                e, u, ft = run.e.tolist(), run.u.tolist(), run.ft.tolist()
                arx = rls_arx(e, u)
                idx = np.arange(START, len(e), STRIDE)
                t = run.t[idx]
                tc = run.t_change
                truth = np.column_stack([run.ke[idx], run.kedot[idx], run.zeta[idx], run.omega[idx]])
                pre = (t >= tc - 20.0) & (t < tc)
                post = t >= t[-1] - 20.0
                for c in cands:
                    th, cnt = run_candidate(c, e, u, ft, arx)
                    div = (not np.all(np.isfinite(th))) or np.abs(th).max() > 1e3
                    g, st = gains(th, idx)
                    rel = g / truth - 1.0
                    m: Dict[str, float] = {"inv": float(np.mean(st != 0)), "div": float(div)}
                    for j, name in enumerate(PARAMS):
                        for wname, wsel in (("pre", pre), ("post", post)):
                            x = rel[wsel, j]
                            x = x[np.isfinite(x)]
                            m[f"{name}_{wname}"] = float(np.median(x)) if len(x) else math.nan
                            m[f"{name}_{wname}_iqr"] = (float(np.subtract(*np.percentile(x, [75, 25])))
                                                        if len(x) else math.nan)
                    if cond == "TV12F":
                        t0 = tc + p.adapt_lag
                        for j, name in ((0, "Ke"), (1, "Kedot")):
                            lp = np.nanmedian(g[pre, j])
                            lq = np.nanmedian(g[post, j])
                            m[f"{name}_t63"] = settle(t, g[:, j], t0, lp, lq, 0.63)
                            m[f"{name}_t90"] = settle(t, g[:, j], t0, lp, lq, 0.90)
                    for kk, vv in cnt.items():
                        m[kk] = float(vv)
                    rows.setdefault((c.name, f"{at}+{filt}", cond), []).append(m)
    return rows


def table(rows, cands: Sequence[Cand]) -> str:
    hdr = ("cand", "remnant", "cond", "Ke pre", "Ke post", "Kd pre", "Kd post", "z pre", "z post",
           "w pre", "w post", "Ke IQR", "Kd IQR", "Ke t63/t90", "Kd t63/t90", "inv%", "div")
    lines = ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    for c in cands:
        for (name, rem, cond), ms in rows.items():
            if name != c.name:
                continue

            def med(key):
                v = np.array([m.get(key, math.nan) for m in ms])
                v = v[~np.isnan(v)]
                return float(np.median(v)) if len(v) else math.nan

            def pct(key):
                return f"{100.0 * med(key):+.1f}"
            cells = [name, rem, cond]
            for pn in PARAMS:
                cells += [pct(f"{pn}_pre"), pct(f"{pn}_post")]
            cells += [f"{100 * med('Ke_post_iqr'):.1f}", f"{100 * med('Kedot_post_iqr'):.1f}"]
            if cond == "TV12F":
                cells += [f"{med('Ke_t63'):.2f}/{med('Ke_t90'):.2f}", f"{med('Kedot_t63'):.2f}/{med('Kedot_t90'):.2f}"]
            else:
                cells += ["-", "-"]
            cells += [f"{100 * med('inv'):.2f}", f"{int(sum(m['div'] for m in ms))}"]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def worst(rows, cands: Sequence[Cand]) -> str:
    """Per candidate, the worst case over remnant models and conditions of the target metrics."""
    lines = ["| cand | max|med bias| Ke,Kd % | max|med bias| z,w % | max t90 Ke,Kd s | max inv % | div |",
             "|---|---|---|---|---|---|"]
    for c in cands:
        bk, bz, t9, inv, dv = 0.0, 0.0, 0.0, 0.0, 0
        for (name, _rem, cond), ms in rows.items():
            if name != c.name:
                continue
            for key in ("Ke_pre", "Ke_post", "Kedot_pre", "Kedot_post", "zeta_pre", "zeta_post",
                        "omega_pre", "omega_post"):
                v = abs(np.nanmedian([m[key] for m in ms]))
                if key.startswith(("Ke_", "Kedot_")):
                    bk = max(bk, v)
                else:
                    bz = max(bz, v)
            if cond == "TV12F":
                for key in ("Ke_t90", "Kedot_t90"):
                    t9 = max(t9, float(np.nanmedian([m[key] for m in ms])))
            inv = max(inv, float(np.median([m["inv"] for m in ms])))
            dv += int(sum(m["div"] for m in ms))
        lines.append(f"| {c.name} | {100 * bk:.1f} | {100 * bz:.1f} | {t9:.2f} | {100 * inv:.2f} | {dv} |")
    return "\n".join(lines)


CANDIDATES = (
    Cand("ARX", "arx"),
    Cand("ARX/l0.993", "arx", lam=0.993),
    Cand("IV-FT", "ivft"),
    Cand("IV-CL/p1e4", "ivcl"),
    Cand("IV-CL/arx", "ivcl", aux="arx", p0=1e2),
    Cand("IV-CL/gate", "ivcl", p0=1e2, gate=0.01),
    Cand("IV-CL/l0.993", "ivcl", p0=1e2, lam=0.993),
    Cand("IV-CL/b.985", "ivcl", p0=1e2, boost_lam=0.985, boost_n=500),
    Cand("IV-CL/b.99late", "ivcl", p0=1e2, boost_lam=0.99, boost_n=300, boost_from=1000),
    Cand("IV-CL", "ivcl", p0=1e2),          # the winner: libtvid's tvid_iv
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", choices=("tune", "holdout", "both"), default="both")
    ap.add_argument("--pilots", type=int, default=4, help="pilots (seeds) per condition and set")
    ap.add_argument("--only", default="", help="comma-separated candidate names")
    ap.add_argument("--remnants", default="nm+lp1,stick+lp1,stick+lp3",
                    help="comma-separated remnant models, injection+filter")
    ap.add_argument("--conditions", default="TV12F,TV12S")
    args = ap.parse_args(argv)
    remnants = tuple(tuple(x.split("+")) for x in args.remnants.split(","))
    conditions = tuple(args.conditions.split(","))
    cands = [c for c in CANDIDATES if not args.only or c.name in args.only.split(",")]
    sets = ("tune", "holdout") if args.set == "both" else (args.set,)
    for s in sets:
        t0 = time.time()
        rows = evaluate(cands, s, args.pilots, conditions, remnants)
        print(f"\n## set {s}: {args.pilots} pilots x {len(conditions)} conditions x {len(remnants)} remnant "
              f"models, r = 0.15 "
              f"({time.time() - t0:.0f} s)\n")
        print("median over runs of the per-run window median of est/true - 1 (%), IQR of that ratio in "
              "the post window (%), t63/t90 (s, TV12F, from the adaptation midpoint), invalid "
              "retrievals (%), divergent runs\n")
        print(table(rows, cands))
        print("\nworst case over remnant models and conditions:\n")
        print(worst(rows, cands))
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
