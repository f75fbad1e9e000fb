# SPDX-License-Identifier: MIT
"""An independent Python implementation of libtvid's closed-loop recursive IV (tvid_iv), the
oracle test_iv.py and test_iv_tracking.py hold the C step to, bit for bit.

Plain Python floats, its own loop, its own constants (stated below, not read from libtvid: the
tests check that the C defaults are these), the same operation order as tvid_iv.c, so the
double build and this agree exactly. It covers what libtvid implements: the IV with the
auxiliary closed loop, the online vehicle (CE) identification, the guards, the covariance hold
and the restart from the fallback, and the two tracking options (the B-only forgetting boost
and the output hold, tvid_iv.h). What was tried beside it and dropped lives in the studies
(studies/iv_study.py, studies/forgetting_study.py), not here.

    run(e, u, ft, fallback, boost=0.0, boost_samples=300, hold=False) -> Trace
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Sequence

import numpy as np

# The defaults of tvid_iv_config_default() and the fixed constants of tvid_iv.c, stated here.
NK = 28                                    # pilot delay in samples
START = 300                                # first estimating sample
LAMBDA = 0.99609                           # forgetting of the IV
P0 = 1.0e2                                 # initial (and restart) IV covariance P0 I
P_MAX = 1.0e6                              # forgetting held above |P| / lambda > P_MAX
THETA_LIMIT = 1.0e3                        # |theta_i| beyond restarts from the fallback
Z_MIN = 1.0e-12                            # z'z at or below: degenerate instrument
THETA0 = (-1.85, 0.85, 0.08, -0.08)
THETA_AUX0 = (-1.91211305, 0.92427096, 0.04427659, -0.04318238)   # the nominal auxiliary pilot
LAMBDA_CE = 0.995                          # forgetting of the CE identification
P0_CE = 1.0e4
CE0 = (0.9, 0.0, 0.0)
GUARD = 20.0                               # auxiliary-loop bound, multiples of RMS(e), RMS(u)
RMS_POLE = 0.999                           # running mean squares: 1000 samples
GUARD_FLOOR = 1.0e-3
DEGENERATE_TOL = 1.0e-6
CE_TRACE_CAP = 3.0                         # trace(Pce) < 3 P0_CE: forget, else hold
RESET_FACTOR = 10.0                        # |P| > 10 P_MAX restarts the IV
BOOST_GATE2 = 1.0e-4                       # boost while the CE one-step error^2 > 1e-4 mean(dy^2)
BOOST_FROM = 1000                          # no boost in the CE model's own start-up

IDLE, UPDATED, DEGENERATE, RESET = 0, 1, 2, 3     # tvid_iv_event_t


def plausible(th) -> bool:
    """tvid_iv_plausible: poles inside the unit circle with a margin and in its right half,
    positive static gain; false for NaN."""
    a1, a2, b0, b1 = th[0], th[1], th[2], th[3]
    return (a1 < 0.0) and (a2 > 0.0) and (a2 < 0.999) and (-a1 < (1.0 + a2) - 1e-4) and (b0 + b1 > 0.0)


def _d4(a, b):
    return ((a[0] * b[0]) + (a[1] * b[1])) + ((a[2] * b[2]) + (a[3] * b[3]))


@dataclass
class Trace:
    """One run: ``theta`` what the pipeline's retrieval sees (the IV's where it updated, held
    or not, else the fallback); ``iv_theta`` the IV's own theta after each step; ``event`` per
    sample; ``counts`` degenerate, resets, holds (forgetting held), aux_restarts, held (output)."""
    theta: np.ndarray
    iv_theta: np.ndarray
    event: np.ndarray
    counts: Dict[str, int] = field(default_factory=dict)


class _IV:
    """theta and P: g = P z/(lambda + phi' P z), P <- (P - g phi' P) s, s_ij by the blocks of
    (a1 a2 | b0 b1): 1/lambda everywhere, or with the boost (1/lambda, 1/sqrt(lambda boost),
    1/boost)."""

    def __init__(self):
        self.restart(THETA0)
        self.degenerate = self.resets = self.holds = 0

    def restart(self, theta):
        self.th = list(theta)
        self.P = [[P0 if i == j else 0.0 for j in range(4)] for i in range(4)]
        self.norm = 4.0 * P0

    def update(self, f, z, y, fb, sc) -> int:
        P = self.P
        pz = [_d4(P[i], z) for i in range(4)]
        fp = [((f[0] * P[0][j]) + (f[1] * P[1][j])) + ((f[2] * P[2][j]) + (f[3] * P[3][j])) for j in range(4)]
        den = LAMBDA + _d4(f, pz)
        d = abs(den) - DEGENERATE_TOL * LAMBDA
        if not (d > 0.0 and d * d > (DEGENERATE_TOL * DEGENERATE_TOL) * (_d4(f, f) * _d4(pz, pz))
                and _d4(z, z) > Z_MIN):
            self.degenerate += 1
            return DEGENERATE
        inv = 1.0 / den
        err = y - _d4(f, self.th)
        g = [pz[i] * inv for i in range(4)]
        th = [self.th[i] + (g[i] * err) for i in range(4)]
        saa, sab, sbb = sc
        if self.norm * max(saa, sbb) > P_MAX:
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
        if not (norm <= RESET_FACTOR * P_MAX and all(abs(x) <= THETA_LIMIT for x in th)):
            self.resets += 1
            self.restart(fb)
            return RESET
        self.norm, self.th, self.P = norm, th, newP
        return UPDATED


def run(e: Sequence[float], u: Sequence[float], ft: Sequence[float], fallback,
        boost: float = 0.0, boost_samples: int = 300, hold: bool = False) -> Trace:
    """The IV over one run, sample by sample; ``fallback`` (N, 4): the theta a restart starts
    from and the retrieval sees where the IV did not update (in the pipeline: the same
    sample's RLS-ARX theta)."""
    e, u, ft = list(map(float, e)), list(map(float, u)), list(map(float, ft))
    fallback = np.asarray(fallback, dtype=float)
    n = len(e)
    iv = _IV()
    out = np.array(fallback, dtype=float)
    iv_theta = np.empty((n, 4))
    event = np.zeros(n, dtype=int)
    L = NK + 2
    eline = [0.0] * L
    ehline = [0.0] * L
    head = 0
    filled = 0
    u1 = u2 = y1 = y2 = uh1 = uh2 = yh1 = yh2 = 0.0
    ce = list(CE0)
    m = [[P0_CE if i == j else 0.0 for j in range(3)] for i in range(3)]
    ilc = 1.0 / LAMBDA_CE
    ms_e = ms_u = ms_dy = 0.0
    aux = list(THETA_AUX0)
    aux_est = False            # aux holds an estimate (not THETA_AUX0)
    boost_left = 0
    aux_restarts = held = 0
    s = 1.0 / LAMBDA
    sc_norm = (s, s, s)
    sc_boost = (s, 1.0 / math.sqrt(LAMBDA * boost), 1.0 / boost) if boost > 0.0 else sc_norm
    g2 = GUARD * GUARD
    for k in range(n):
        ek_, uk_ = e[k], u[k]
        y = ft[k] - ek_
        head = head + 1 if head + 1 < L else 0
        eline[head] = ek_
        filled = min(L, filled + 1)
        ms_e = (RMS_POLE * ms_e) + ((1.0 - RMS_POLE) * (ek_ * ek_))
        ms_u = (RMS_POLE * ms_u) + ((1.0 - RMS_POLE) * (uk_ * uk_))
        if plausible(iv.th):
            aux = list(iv.th)
            aux_est = True
        if filled >= 3:        # the CE identification: dy(k) = E dy(k-1) + d1 u(k-1) + d2 u(k-2)
            f0, f1, f2 = y1 - y2, u1, u2
            v0 = ((m[0][0] * f0) + (m[0][1] * f1)) + (m[0][2] * f2)
            v1 = ((m[0][1] * f0) + (m[1][1] * f1)) + (m[1][2] * f2)
            v2 = ((m[0][2] * f0) + (m[1][2] * f1)) + (m[2][2] * f2)
            den = LAMBDA_CE + (((f0 * v0) + (f1 * v1)) + (f2 * v2))
            err = (y - y1) - (((f0 * ce[0]) + (f1 * ce[1])) + (f2 * ce[2]))
            ms_dy = (RMS_POLE * ms_dy) + ((1.0 - RMS_POLE) * (f0 * f0))
            if boost > 0.0 and k >= BOOST_FROM and err * err > BOOST_GATE2 * ms_dy:
                boost_left = boost_samples
            tr = (m[0][0] + m[1][1]) + m[2][2]
            sce = ilc if tr < CE_TRACE_CAP * P0_CE else 1.0
            inv = 1.0 / den
            c0, c1, c2 = v0 * inv, v1 * inv, v2 * inv
            ce[0] += c0 * err
            ce[1] += c1 * err
            ce[2] += c2 * err
            n00 = (m[0][0] - (c0 * v0)) * sce
            n01 = (m[0][1] - (c0 * v1)) * sce
            n02 = (m[0][2] - (c0 * v2)) * sce
            n11 = (m[1][1] - (c1 * v1)) * sce
            n12 = (m[1][2] - (c1 * v2)) * sce
            n22 = (m[2][2] - (c2 * v2)) * sce
            m = [[n00, n01, n02], [n01, n11, n12], [n02, n12, n22]]
        a = aux                # the auxiliary loop, driven by ft alone
        yh = (yh1 + (ce[0] * (yh1 - yh2))) + ((ce[1] * uh1) + (ce[2] * uh2))
        eh = ft[k] - yh
        uh = ((-(a[0] * uh1)) - (a[1] * uh2)) + ((a[2] * ehline[(head - NK) % L]) + (a[3] * ehline[(head - NK - 1) % L]))
        xu = abs(uh) - GUARD_FLOOR
        xe = abs(eh) - GUARD_FLOOR
        if not ((xu <= 0.0 or xu * xu <= g2 * ms_u) and (xe <= 2.0 * abs(ft[k]) or xe * xe <= g2 * ms_e)):
            ehline = [0.0] * L             # it runs away: restart it from rest
            uh1 = uh2 = yh1 = yh2 = 0.0
            yh, uh, eh = 0.0, 0.0, ft[k]
            aux_restarts += 1
        ehline[head] = eh
        if filled >= NK + 2 and k >= START:
            f = (-u1, -u2, eline[(head - NK) % L], eline[(head - NK - 1) % L])
            z = (-uh1, -uh2, ehline[(head - NK) % L], ehline[(head - NK - 1) % L])
            ev = iv.update(f, z, uk_, fallback[k], sc_boost if boost_left > 0 else sc_norm)
            event[k] = ev
            cur = iv.th if ev == UPDATED else fallback[k]
            if hold and ev == UPDATED and aux_est and not plausible(iv.th):
                cur = aux      # the hold: the last plausible IV theta, once there has been one
                held += 1
            out[k] = cur
        iv_theta[k] = iv.th
        boost_left = max(0, boost_left - 1)
        uh2, uh1 = uh1, uh
        yh2, yh1 = yh1, yh
        u2, u1 = u1, uk_
        y2, y1 = y1, y
    return Trace(out, iv_theta, event, {"degenerate": iv.degenerate, "resets": iv.resets, "holds": iv.holds,
                                        "aux_restarts": aux_restarts, "held": held})

