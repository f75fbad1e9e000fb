# SPDX-License-Identifier: MIT
"""cffi (API mode) builder of ``tvid.sim._simcore``: the simulator's C kernels (host_tools/simcore).

Compiled with floating-point contraction off and without fast-math, whatever the interpreter's
own CFLAGS say: the kernels' results must be the IEEE-754 ones of the order they are written in
(tvsim.h), so that a simulation gives the same bits on every machine.
"""
import os
from pathlib import Path

import cffi

HERE = Path(__file__).resolve().parent
SETUP_DIR = HERE.parents[1]      # setuptools wants sources relative to setup.py
SIMCORE = SETUP_DIR / "simcore"

CDEF = """
typedef int tvsim_status_t;
int tvsim_map(int fn, const double *x, size_t n, double *out);
double tvsim_sum(const double *x, size_t n);
double tvsim_dot(const double *a, const double *b, size_t n);
int tvsim_sum_of_sines(const double *t, size_t n, const double *amp, const double *omega,
                       const double *phase, size_t m, double *out);
int tvsim_sigmoid(const double *t, size_t n, double p1, double p2, double rate, double t_mid,
                  double *out);
int tvsim_ce_coefficients(const double *kc, const double *wc, size_t n, double T, double *E,
                          double *g, double *h1, double *h2);
int tvsim_pilot_theta(const double *ke, const double *kedot, const double *zeta,
                      const double *omega, size_t n, double T, double *theta);
int tvsim_fourier_series(size_t n, const int64_t *bins, const double *re, const double *im,
                         size_t m, double *work, double *out);
int tvsim_lowpass1(const double *w, size_t n, double p, double x0, double *out);
int tvsim_iir(const double *b, size_t nb, const double *a, size_t na, const double *x, size_t n,
              double *y);
int tvsim_closed_loop(size_t n, const double *src, const double *inj, const double *theta,
                      const double *E, const double *g, const double *h1, const double *h2,
                      const int64_t *delay, double *y, double *e, double *u);
"""

def build_ffi(path=lambda p: os.path.relpath(p, SETUP_DIR)):
    """The module's FFI, its sources named by ``path`` (relative to setup.py by default: what
    setuptools wants; tools/build_sanitized_python.py passes absolute ones)."""
    ffi = cffi.FFI()
    ffi.cdef(CDEF)
    ffi.set_source(
        "tvid.sim._simcore",
        '#include "tvsim.h"',
        sources=sorted(path(p) for p in SIMCORE.glob("*.c")),
        include_dirs=[str(SIMCORE)],
        extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-ffp-contract=off",
                            "-fno-fast-math"],
        libraries=["m"],
    )
    return ffi


ffi = build_ffi()
