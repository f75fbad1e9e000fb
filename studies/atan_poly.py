#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Derive the coefficients of libtvid's arctangent kernel (tvid_d2c.c, atan_kernel()).

atan(t) = t + t s P(s), s = t^2, on 0 <= t <= tan(pi/8) (the range the kernel reduces
every argument to). P is the Chebyshev interpolant, in s, of (atan(t)/t - 1)/s, computed
with 50-digit mpmath and rounded to double. The script then evaluates the kernel exactly as
the C code does (double arithmetic, Estrin's order) on 700,000 points against mpmath's atan
and prints the worst error in units of the last place, so the table is reproducible and
its accuracy is a measured figure.

    python studies/atan_poly.py            # prints the C initialiser and the error

Quoted by BENCHMARKS.md (d2c, "0.68 ulp") and by libtvid/src/tvid_d2c.c, whose table it prints.
"""
import argparse
import sys

import mpmath as mp
import numpy as np

DEGREE = 10
T_MAX = mp.tan(mp.pi / 8) * (1 + mp.mpf(2) ** -40)  # a hair beyond: rounding at the switch


def coefficients():
    mp.mp.dps = 50
    s_max = T_MAX ** 2

    def f(s):
        if s == 0:
            return mp.mpf(-1) / 3
        t = mp.sqrt(s)
        return (mp.atan(t) / t - 1) / s

    high_first = mp.chebyfit(f, [0, s_max], DEGREE + 1)
    return [float(c) for c in reversed(high_first)]  # c0 first


def kernel(t, c):
    """The C kernel's arithmetic, operation by operation (numpy float64, no FMA)."""
    s = t * t
    s2 = s * s
    s4 = s2 * s2
    s8 = s4 * s4
    q = [c[2 * i] + c[2 * i + 1] * s for i in range(5)]
    r0 = q[0] + q[1] * s2
    r1 = q[2] + q[3] * s2
    r2 = q[4] + c[10] * s2
    p = (r0 + r1 * s4) + r2 * s8
    return t + (t * s) * p


def main(argv=None):
    argparse.ArgumentParser(description=__doc__.split("\n")[0],
                            formatter_class=argparse.RawDescriptionHelpFormatter,
                            epilog=__doc__.split("\n", 1)[1]).parse_args(argv)
    c = coefficients()
    rng = np.random.default_rng(1)
    t = np.concatenate([np.linspace(0.0, float(T_MAX), 200_001)[1:],
                        rng.uniform(0.0, float(T_MAX), 400_000),
                        float(T_MAX) * 2.0 ** -rng.uniform(0, 30, 100_000)])  # small t too
    got = kernel(t, c)
    mp.mp.dps = 30
    worst = 0.0
    for ti, gi in zip(t, got):
        ref = mp.atan(mp.mpf(float(ti)))
        worst = max(worst, float(abs(gi - ref) / mp.mpf(np.spacing(float(ref)))))
    print("static const tvid_real_t c[11] = {")
    print(",\n".join(f"    TVID_R({x!r})" for x in c))
    print("};")
    print(f"worst error on {len(t)} points of (0, tan(pi/8)] (grid, uniform, log-uniform): "
          f"{worst:.3f} ulp", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
