/* SPDX-License-Identifier: MIT */
/* The simulator's kernels (tvsim.h). Compile with -ffp-contract=off: the order written here
 * is the arithmetic, and a fused multiply-add would round differently. */
#include "tvsim.h"

#include <math.h>

#include "tvsim_math.h"

static const double TWO_PI = 6.283185307179586;

tvsim_status_t tvsim_map(int fn, const double *x, size_t n, double *out)
{
    double (*f)(double) = NULL;
    switch (fn) {
    case TVSIM_FN_EXP: f = tvsim_exp; break;
    case TVSIM_FN_EXPM1: f = tvsim_expm1; break;
    case TVSIM_FN_LOG: f = tvsim_log; break;
    case TVSIM_FN_SIN: f = tvsim_sin; break;
    case TVSIM_FN_COS: f = tvsim_cos; break;
    case TVSIM_FN_SINH: f = tvsim_sinh; break;
    case TVSIM_FN_COSH: f = tvsim_cosh; break;
    default: return TVSIM_ERR_FUNCTION;
    }
    if ((x == NULL) || (out == NULL)) {
        return TVSIM_ERR_ARGUMENT;
    }
    for (size_t i = 0; i < n; i++) {
        out[i] = f(x[i]);
    }
    return TVSIM_OK;
}

/* One step of Neumaier's summation: s + x with the rounding error of that addition
 * (Fast2Sum on the larger magnitude first) accumulated in *c. */
static double neumaier_add(double s, double x, double *c)
{
    const double t = s + x;
    if (fabs(s) >= fabs(x)) {
        *c = *c + ((s - t) + x);
    } else {
        *c = *c + ((x - t) + s);
    }
    return t;
}

double tvsim_sum(const double *x, size_t n)
{
    double s = 0.0;
    double c = 0.0;
    for (size_t i = 0; (x != NULL) && (i < n); i++) {
        s = neumaier_add(s, x[i], &c);
    }
    return s + c;
}

double tvsim_dot(const double *a, const double *b, size_t n)
{
    double s = 0.0;
    double c = 0.0;
    for (size_t i = 0; (a != NULL) && (b != NULL) && (i < n); i++) {
        s = neumaier_add(s, a[i] * b[i], &c);
    }
    return s + c;
}

tvsim_status_t tvsim_sum_of_sines(const double *t, size_t n, const double *amp,
                                  const double *omega, const double *phase, size_t m,
                                  double *out)
{
    if ((t == NULL) || (amp == NULL) || (omega == NULL) || (phase == NULL) || (out == NULL)) {
        return TVSIM_ERR_ARGUMENT;
    }
    for (size_t i = 0; i < n; i++) {
        double s = 0.0;
        for (size_t j = 0; j < m; j++) {
            s = s + amp[j] * tvsim_sin(omega[j] * t[i] + phase[j]);
        }
        out[i] = s;
    }
    return TVSIM_OK;
}

tvsim_status_t tvsim_sigmoid(const double *t, size_t n, double p1, double p2, double rate,
                             double t_mid, double *out)
{
    if ((t == NULL) || (out == NULL)) {
        return TVSIM_ERR_ARGUMENT;
    }
    for (size_t i = 0; i < n; i++) {
        const double s = 1.0 / (1.0 + tvsim_exp(-rate * (t[i] - t_mid)));
        out[i] = p1 + (p2 - p1) * s;
    }
    return TVSIM_OK;
}

tvsim_status_t tvsim_ce_coefficients(const double *kc, const double *wc, size_t n, double T,
                                     double *E, double *g, double *h1, double *h2)
{
    if ((kc == NULL) || (wc == NULL) || (E == NULL) || (g == NULL) || (h1 == NULL) ||
        (h2 == NULL)) {
        return TVSIM_ERR_ARGUMENT;
    }
    double E_i = 0.0;
    double p1 = 0.0;
    double p2 = 0.0;
    for (size_t i = 0; i < n; i++) {
        if ((i == 0u) || (wc[i] != wc[i - 1u])) {   /* else the values of the sample before */
            const double x = wc[i] * T;
            if (fabs(x) < 0.1) {          /* the direct forms lose log10(1/x) digits here */
                double term1 = 1.0;       /* (-x)^k / (k+1)! */
                double term2 = 0.5;       /* (-x)^k / (k+2)! */
                p1 = 0.0;
                p2 = 0.0;
                for (int k = 0; k < 10; k++) {
                    p1 = p1 + term1;
                    p2 = p2 + term2;
                    term1 = term1 * (-x) / (double)(k + 2);
                    term2 = term2 * (-x) / (double)(k + 3);
                }
            } else {
                const double em1 = tvsim_expm1(-x);
                p1 = -em1 / x;
                p2 = (em1 + x) / (x * x);
            }
            E_i = tvsim_exp(-x);
        }
        E[i] = E_i;
        g[i] = T * p1;
        h1[i] = kc[i] * g[i];
        h2[i] = kc[i] * (T * T) * p2;
    }
    return TVSIM_OK;
}

tvsim_status_t tvsim_pilot_theta(const double *ke, const double *kedot, const double *zeta,
                                 const double *omega, size_t n, double T, double *theta)
{
    if ((ke == NULL) || (kedot == NULL) || (zeta == NULL) || (omega == NULL) ||
        (theta == NULL)) {
        return TVSIM_ERR_ARGUMENT;
    }
    double ch = 0.0;                          /* cosh(beta T), or cos for a complex pair */
    double sh = 0.0;                          /* sinh(beta T)/(beta T), or sin(.)/(.) */
    double es = 0.0;                          /* exp(-zeta omega T) */
    double a2 = 0.0;
    for (size_t i = 0; i < n; i++) {
        const double w = omega[i];
        const double sig = zeta[i] * w;
        /* the transcendental part depends on (zeta, omega) alone: the same inputs as the
         * sample before give the same values, so they are reused rather than recomputed */
        if ((i == 0u) || (zeta[i] != zeta[i - 1u]) || (w != omega[i - 1u])) {
            const double x = w * w * (zeta[i] * zeta[i] - 1.0) * (T * T);  /* (beta T)^2 */
            if (fabs(x) < 1e-4) {             /* series at beta ~ 0 (critical damping) */
                ch = 1.0 + x / 2.0 + x * x / 24.0 + x * x * x / 720.0;
                sh = 1.0 + x / 6.0 + x * x / 120.0 + x * x * x / 5040.0;
            } else {
                const double r = sqrt(fabs(x));
                ch = (x > 0.0) ? tvsim_cosh(r) : tvsim_cos(r);
                sh = ((x > 0.0) ? tvsim_sinh(r) : tvsim_sin(r)) / r;
            }
            es = tvsim_exp(-sig * T);
            a2 = tvsim_exp(-2.0 * sig * T);   /* det(Ad) */
        }
        const double st = T * sh;
        const double d11 = es * (ch + sig * st);
        const double d12 = es * st;
        const double d21 = -es * w * w * st;
        const double d22 = es * (ch - sig * st);
        const double w2 = w * w;
        const double bd1 = (1.0 - d22 - 2.0 * sig * d12) / w2;
        const double bd2 = d12;
        const double c1 = ke[i] * w2;
        const double c2 = kedot[i] * w2;
        theta[4u * i] = -2.0 * es * ch;                        /* a1 = -trace(Ad) */
        theta[4u * i + 1u] = a2;
        theta[4u * i + 2u] = c1 * bd1 + c2 * bd2;
        theta[4u * i + 3u] = c1 * (-d22 * bd1 + d12 * bd2) + c2 * (d21 * bd1 - d11 * bd2);
    }
    return TVSIM_OK;
}

tvsim_status_t tvsim_fourier_series(size_t n, const int64_t *bins, const double *re,
                                    const double *im, size_t m, double *work, double *out)
{
    if ((bins == NULL) || (re == NULL) || (im == NULL) || (work == NULL) || (out == NULL) ||
        (n == 0u) || (n > (size_t)UINT32_MAX)) {
        return TVSIM_ERR_ARGUMENT;
    }
    for (size_t i = 0; i < m; i++) {
        if ((bins[i] <= 0) || ((uint64_t)bins[i] >= (uint64_t)n)) {
            return TVSIM_ERR_ARGUMENT;
        }
    }
    double *c = work;
    double *s = work + n;
    for (size_t q = 0; q < n; q++) {      /* exact phase q/n: no growth of the argument */
        const double a = (TWO_PI * (double)q) / (double)n;
        c[q] = tvsim_cos(a);
        s[q] = tvsim_sin(a);
    }
    for (size_t j = 0; j < n; j++) {
        double v = 0.0;
        for (size_t i = 0; i < m; i++) {
            const size_t q = (size_t)(((uint64_t)bins[i] * (uint64_t)j) % (uint64_t)n);
            v = v + (re[i] * c[q] - im[i] * s[q]);
        }
        out[j] = v;
    }
    return TVSIM_OK;
}

tvsim_status_t tvsim_lowpass1(const double *w, size_t n, double p, double x0, double *out)
{
    if ((w == NULL) || (out == NULL) || (n == 0u)) {
        return TVSIM_ERR_ARGUMENT;
    }
    const double q = 1.0 - p;
    double acc = x0;
    out[0] = acc;
    for (size_t k = 1; k < n; k++) {
        acc = p * acc + q * w[k];
        out[k] = acc;
    }
    return TVSIM_OK;
}

#define TVSIM_IIR_MAX 8u

tvsim_status_t tvsim_iir(const double *b, size_t nb, const double *a, size_t na,
                         const double *x, size_t n, double *y)
{
    if ((b == NULL) || (a == NULL) || (x == NULL) || (y == NULL) || (nb == 0u) ||
        (na == 0u) || (nb > TVSIM_IIR_MAX) || (na > TVSIM_IIR_MAX) || (a[0] == 0.0)) {
        return TVSIM_ERR_ARGUMENT;
    }
    for (size_t k = 0; k < n; k++) {
        double acc = 0.0;
        for (size_t i = 0; (i < nb) && (i <= k); i++) {
            acc = acc + b[i] * x[k - i];
        }
        for (size_t i = 1; (i < na) && (i <= k); i++) {
            acc = acc - a[i] * y[k - i];
        }
        y[k] = acc / a[0];
    }
    return TVSIM_OK;
}

tvsim_status_t tvsim_closed_loop(size_t n, const double *src, const double *inj,
                                 const double *theta, const double *E, const double *g,
                                 const double *h1, const double *h2, const int64_t *delay,
                                 double *y, double *e, double *u)
{
    if ((theta == NULL) || (E == NULL) || (g == NULL) || (h1 == NULL) || (h2 == NULL) ||
        (delay == NULL) || (y == NULL) || (e == NULL) || (u == NULL)) {
        return TVSIM_ERR_ARGUMENT;
    }
    for (size_t k = 0; k < n; k++) {
        if (delay[k] < 1) {
            return TVSIM_ERR_DELAY;
        }
    }
    double yk = 0.0;
    double yd = 0.0;
    double u1 = 0.0;                      /* u[k-1] */
    double u2 = 0.0;                      /* u[k-2] */
    for (size_t k = 0; k < n; k++) {
        y[k] = yk;
        e[k] = (src == NULL) ? -yk : src[k] - yk;
        const size_t d = (size_t)delay[k];
        const double e0 = (d <= k) ? e[k - d] : 0.0;          /* e(k - d) */
        const double e1 = (d + 1u <= k) ? e[k - d - 1u] : 0.0; /* e(k - d - 1) */
        const double *th = &theta[4u * k];
        double uk = th[2] * e0 + th[3] * e1 - th[0] * u1 - th[1] * u2;
        if (inj != NULL) {
            uk = uk + inj[k];
        }
        u[k] = uk;
        u2 = u1;
        u1 = uk;
        const double y_next = yk + g[k] * yd + h2[k] * uk;
        yd = E[k] * yd + h1[k] * uk;
        yk = y_next;
    }
    return TVSIM_OK;
}
