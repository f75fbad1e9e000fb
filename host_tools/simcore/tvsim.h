/* SPDX-License-Identifier: MIT */
/**
 * @file tvsim.h
 * @brief The plant simulator's numerical core: the kernels of tvid.sim.plant, in C.
 *
 * Host code beside libtvid, not part of it: the Python package's simulator of the
 * compensatory tracking task (docs/DESIGN.md §4) calls these through cffi. Two reasons:
 *
 * - **The same bits on every machine.** Each kernel uses only IEEE-754 operations with one
 *   correctly rounded result (+ - * / sqrt) in the order written here, and the elementary
 *   functions of tvsim_math.h; the file is compiled with floating-point contraction off. A
 *   run, a cohort and everything tuned on them are then identical on CPUs with and without
 *   AVX2 or AVX-512, whatever numpy dispatches to.
 * - **Speed.** The closed loop is a recursion over samples; here it costs about as much as
 *   one numpy call over the run.
 *
 * Conventions: arrays are contiguous float64 of the length given; outputs may not alias
 * inputs unless stated; functions that can fail return a negative tvsim_status_t and then
 * leave outputs unspecified. Time in s, frequencies in rad/s. Python's tvid.sim.plant states
 * the model each kernel implements; this header states the arithmetic.
 */
#ifndef TVSIM_H
#define TVSIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    TVSIM_OK = 0,
    TVSIM_ERR_ARGUMENT = -1,   /**< a NULL pointer, a zero length or size out of range */
    TVSIM_ERR_DELAY = -2,      /**< a pilot delay below one sample */
    TVSIM_ERR_FUNCTION = -3    /**< an unknown tvsim_fn_t */
} tvsim_status_t;

/** The elementary functions of tvsim_math.h, for tvsim_map. */
typedef enum {
    TVSIM_FN_EXP = 0, TVSIM_FN_EXPM1, TVSIM_FN_LOG, TVSIM_FN_SIN, TVSIM_FN_COS,
    TVSIM_FN_SINH, TVSIM_FN_COSH
} tvsim_fn_t;

/** out[i] = fn(x[i]); out may be x. */
tvsim_status_t tvsim_map(int fn, const double *x, size_t n, double *out);

/** Neumaier's compensated sum of x[0 .. n-1], added in index order (0 for n = 0): the same
 *  bits on every machine, and within eps |sum| + n eps^2 sum|x[i]| of the exact sum. */
double tvsim_sum(const double *x, size_t n);

/** tvsim_sum of the products a[i] b[i], each rounded once. */
double tvsim_dot(const double *a, const double *b, size_t n);

/** out[i] = sum over j = 0 .. m-1, in order, of amp[j] sin(omega[j] t[i] + phase[j]). */
tvsim_status_t tvsim_sum_of_sines(const double *t, size_t n, const double *amp,
                                  const double *omega, const double *phase, size_t m,
                                  double *out);

/** out[i] = p1 + (p2 - p1) s, s = 1 / (1 + exp(-rate (t[i] - t_mid))); exp's overflow to inf
 *  gives s = 0 exactly. out may be t. */
tvsim_status_t tvsim_sigmoid(const double *t, size_t n, double p1, double p2, double rate,
                             double t_mid, double *out);

/** Exact ZOH step of y'' = -wc y' + Kc u at sample time T (wc >= 0):
 *  y+ = y + g ydot + h2 u, ydot+ = E ydot + h1 u, E = exp(-wc T), g = T phi1(wc T),
 *  h1 = Kc g, h2 = Kc T^2 phi2(wc T), phi1(x) = (1 - e^-x)/x, phi2(x) = (e^-x - 1 + x)/x^2
 *  (10-term Taylor series below x = 0.1, expm1 above). */
tvsim_status_t tvsim_ce_coefficients(const double *kc, const double *wc, size_t n, double T,
                                     double *E, double *g, double *h1, double *h2);

/** Exact ZOH ARX coefficients theta[4i .. 4i+3] = (a1, a2, b0, b1) of
 *  (kedot s + ke) omega^2 / (s^2 + 2 zeta omega s + omega^2) at sample time T, per sample
 *  (omega > 0, zeta >= 0; tvid.sim.plant.pilot_theta gives the closed form). */
tvsim_status_t tvsim_pilot_theta(const double *ke, const double *kedot, const double *zeta,
                                 const double *omega, size_t n, double T, double *theta);

/** out[j] = sum over i = 0 .. m-1, in order, of re[i] c(k_i j) - im[i] s(k_i j), j < n, with
 *  c(q) = cos(2 pi (q mod n) / n), s(q) likewise: a real signal of m DFT bins k_i
 *  (0 < k_i < n), up to scale the inverse real DFT. work: 2n doubles of scratch. */
tvsim_status_t tvsim_fourier_series(size_t n, const int64_t *bins, const double *re,
                                    const double *im, size_t m, double *work, double *out);

/** out[0] = x0, out[k] = p out[k-1] + (1 - p) w[k]: white noise held over each period
 *  through a first-order low-pass (ZOH, pole p). */
tvsim_status_t tvsim_lowpass1(const double *w, size_t n, double p, double x0, double *out);

/** y = b(z)/a(z) x with zero initial state, as scipy.signal.lfilter(b, a, x):
 *  y[k] = (sum_i b[i] x[k-i] - sum_{i>=1} a[i] y[k-i]) / a[0], each sum in order of i.
 *  nb, na in 1 .. 8, a[0] != 0. */
tvsim_status_t tvsim_iir(const double *b, size_t nb, const double *a, size_t na,
                         const double *x, size_t n, double *y);

/** The closed loop of the tracking task for one channel, per sample k = 0 .. n-1:
 *
 *      y[k] = the CE output (0 at k = 0),  e[k] = src[k] - y[k]  (src NULL: -y[k])
 *      u[k] = b0 e(k - d_k) + b1 e(k - d_k - 1) - a1 u[k-1] - a2 u[k-2]  (+ inj[k])
 *      (y, ydot) advanced with u[k] held: y+ = (y + g ydot) + h2 u, ydot+ = E ydot + h1 u
 *
 *  with (a1, a2, b0, b1) = theta[4k .. 4k+3], d_k = delay[k] >= 1 samples, and every e and u
 *  before sample 0 zero. The sums are evaluated left to right as written. inj may be NULL. */
tvsim_status_t tvsim_closed_loop(size_t n, const double *src, const double *inj,
                                 const double *theta, const double *E, const double *g,
                                 const double *h1, const double *h2, const int64_t *delay,
                                 double *y, double *e, double *u);

#ifdef __cplusplus
}
#endif

#endif /* TVSIM_H */
