/* SPDX-License-Identifier: MIT */
/* Elementary functions from IEEE-754 operations alone (tvsim_math.h says why and how well).
 * Compile with -ffp-contract=off: a fused multiply-add would round differently. */
#include "tvsim_math.h"

#include <math.h>

/* ln 2 = LN2_HI + LN2_LO; LN2_HI has 32 significant bits, so k * LN2_HI is exact for |k| < 2^21. */
static const double LN2_HI = 0x1.62e42fee00000p-1;
static const double LN2_LO = 0x1.a39ef35793c76p-33;
static const double INV_LN2 = 0x1.71547652b82fep+0;
static const double SQRT_HALF = 0x1.6a09e667f3bcdp-1;
/* pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_4 to 131 bits; the first three have 26 significant
 * bits, so k * PIO2_i is exact for |k| <= 2^26 (TVSIM_TRIG_MAX). */
static const double PIO2_1 = 0x1.921fb50000000p+0;
static const double PIO2_2 = 0x1.110b460000000p-26;
static const double PIO2_3 = 0x1.1a62630000000p-54;
static const double PIO2_4 = 0x1.8a2e03707344ap-81;
static const double TWO_OVER_PI = 0x1.45f306dc9c883p-1;
static const double EXP_OVERFLOW = 709.782712893384;    /* ln(2^1024), rounded */
static const double EXP_UNDERFLOW = -745.1332191019412; /* ln(2^-1075): below, exp rounds to 0 */

/* sum_{n=2}^{18} r^(n-2)/n!, so that exp(r) - 1 = r + r^2 q(r). Degree 16 keeps the truncation
 * below 2^-60 relative for |r| <= ln 2 (exp's reduced range is half that). */
static double expm1_tail(double r)
{
    double q = 1.0 / 6402373705728000.0;          /* 1/18! */
    q = 1.0 / 355687428096000.0 + r * q;          /* 1/17! */
    q = 1.0 / 20922789888000.0 + r * q;
    q = 1.0 / 1307674368000.0 + r * q;
    q = 1.0 / 87178291200.0 + r * q;
    q = 1.0 / 6227020800.0 + r * q;
    q = 1.0 / 479001600.0 + r * q;
    q = 1.0 / 39916800.0 + r * q;
    q = 1.0 / 3628800.0 + r * q;
    q = 1.0 / 362880.0 + r * q;
    q = 1.0 / 40320.0 + r * q;
    q = 1.0 / 5040.0 + r * q;
    q = 1.0 / 720.0 + r * q;
    q = 1.0 / 120.0 + r * q;
    q = 1.0 / 24.0 + r * q;
    q = 1.0 / 6.0 + r * q;
    q = 0.5 + r * q;                              /* 1/2! */
    return q;
}

double tvsim_exp(double x)
{
    if (x != x) {
        return x;
    }
    if (x > EXP_OVERFLOW) {
        return HUGE_VAL;
    }
    if (x < EXP_UNDERFLOW) {
        return 0.0;
    }
    const double k = floor(x * INV_LN2 + 0.5);
    const double r = (x - k * LN2_HI) - k * LN2_LO;  /* |r| <= ln(2)/2 + rounding */
    return ldexp(1.0 + (r + r * r * expm1_tail(r)), (int)k);
}

double tvsim_expm1(double x)
{
    if (x != x) {
        return x;
    }
    if (fabs(x) <= 0.6931471805599453) {           /* series: no cancellation near 0 */
        return x + x * x * expm1_tail(x);
    }
    if (x < -40.0) {
        return -1.0;                               /* exp(x) < 2^-57 */
    }
    return tvsim_exp(x) - 1.0;
}

double tvsim_log(double x)
{
    if (x != x) {
        return x;
    }
    if (x < 0.0) {
        return NAN;
    }
    if (x == 0.0) {
        return -HUGE_VAL;
    }
    if (x == HUGE_VAL) {
        return x;
    }
    int e = 0;
    double m = frexp(x, &e);                       /* x = m 2^e, m in [0.5, 1) */
    if (m < SQRT_HALF) {
        m = m * 2.0;
        e = e - 1;
    }
    const double f = m - 1.0;                      /* exact (Sterbenz): m in [0.707, 1.414) */
    const double s = f / (2.0 + f);                /* log(1 + f) = 2 atanh(s), |s| < 0.172 */
    const double z = s * s;
    double p = 1.0 / 23.0;                         /* sum_{n>=1} z^(n-1)/(2n+1): z^11/23 < 2^-60 */
    p = 1.0 / 21.0 + z * p;
    p = 1.0 / 19.0 + z * p;
    p = 1.0 / 17.0 + z * p;
    p = 1.0 / 15.0 + z * p;
    p = 1.0 / 13.0 + z * p;
    p = 1.0 / 11.0 + z * p;
    p = 1.0 / 9.0 + z * p;
    p = 1.0 / 7.0 + z * p;
    p = 1.0 / 5.0 + z * p;
    p = 1.0 / 3.0 + z * p;
    const double rz = 2.0 * z * p;                 /* 2 atanh(s) = 2s + s rz, and 2s = f - s f */
    const double lm = f - s * (f - rz);
    const double ed = (double)e;
    return ed * LN2_HI + (lm + ed * LN2_LO);
}

/* sin and cos on the reduced interval |r| <= pi/4 (+ rounding): Taylor to r^19 and r^20,
 * truncation below 2^-60. */
static double sin_poly(double r)
{
    const double z = r * r;
    double p = 1.0 / 121645100408832000.0;         /* 1/19! */
    p = -1.0 / 355687428096000.0 + z * p;          /* -1/17! */
    p = 1.0 / 1307674368000.0 + z * p;
    p = -1.0 / 6227020800.0 + z * p;
    p = 1.0 / 39916800.0 + z * p;
    p = -1.0 / 362880.0 + z * p;
    p = 1.0 / 5040.0 + z * p;
    p = -1.0 / 120.0 + z * p;
    p = 1.0 / 6.0 + z * p;                         /* sin r = r - r z (1/6 - z/120 + ...) */
    return r - r * z * p;
}

static double cos_poly(double r)
{
    const double z = r * r;
    double p = 1.0 / 2432902008176640000.0;        /* 1/20! */
    p = -1.0 / 6402373705728000.0 + z * p;         /* -1/18! */
    p = 1.0 / 20922789888000.0 + z * p;
    p = -1.0 / 87178291200.0 + z * p;
    p = 1.0 / 479001600.0 + z * p;
    p = -1.0 / 3628800.0 + z * p;
    p = 1.0 / 40320.0 + z * p;
    p = -1.0 / 720.0 + z * p;
    p = 1.0 / 24.0 + z * p;                        /* cos r = 1 - z/2 + z^2 (1/24 - z/720 ...) */
    return (1.0 - 0.5 * z) + z * z * p;
}

/* x = k pi/2 + r, |r| <= pi/4 (+ rounding); returns k mod 4, or -1 outside the domain. */
static int reduce_pio2(double x, double *r)
{
    if (!(fabs(x) < TVSIM_TRIG_MAX)) {
        return -1;                                 /* also inf and NaN */
    }
    if (fabs(x) <= 0.78539816339744828) {
        *r = x;
        return 0;
    }
    const double k = floor(x * TWO_OVER_PI + 0.5);
    double v = x - k * PIO2_1;                     /* exact: both terms within a factor 2 */
    v = v - k * PIO2_2;
    v = v - k * PIO2_3;
    *r = v - k * PIO2_4;
    return (int)((long long)k & 3LL);              /* two's complement: k mod 4 for k < 0 too */
}

double tvsim_sin(double x)
{
    double r = 0.0;
    switch (reduce_pio2(x, &r)) {
    case 0: return sin_poly(r);
    case 1: return cos_poly(r);
    case 2: return -sin_poly(r);
    case 3: return -cos_poly(r);
    default: return NAN;
    }
}

double tvsim_cos(double x)
{
    double r = 0.0;
    switch (reduce_pio2(x, &r)) {
    case 0: return cos_poly(r);
    case 1: return -sin_poly(r);
    case 2: return -cos_poly(r);
    case 3: return sin_poly(r);
    default: return NAN;
    }
}

/* sinh and cosh below |x| = 1 by their (positive) Taylor series to x^21 and x^20. */
static double sinh_series(double x)
{
    const double z = x * x;
    double p = 1.0 / 51090942171709440000.0;       /* 1/21! */
    p = 1.0 / 121645100408832000.0 + z * p;
    p = 1.0 / 355687428096000.0 + z * p;
    p = 1.0 / 1307674368000.0 + z * p;
    p = 1.0 / 6227020800.0 + z * p;
    p = 1.0 / 39916800.0 + z * p;
    p = 1.0 / 362880.0 + z * p;
    p = 1.0 / 5040.0 + z * p;
    p = 1.0 / 120.0 + z * p;
    p = 1.0 / 6.0 + z * p;
    return x + x * z * p;
}

static double cosh_series(double x)
{
    const double z = x * x;
    double p = 1.0 / 2432902008176640000.0;        /* 1/20! */
    p = 1.0 / 6402373705728000.0 + z * p;
    p = 1.0 / 20922789888000.0 + z * p;
    p = 1.0 / 87178291200.0 + z * p;
    p = 1.0 / 479001600.0 + z * p;
    p = 1.0 / 3628800.0 + z * p;
    p = 1.0 / 40320.0 + z * p;
    p = 1.0 / 720.0 + z * p;
    p = 1.0 / 24.0 + z * p;
    p = 0.5 + z * p;
    return 1.0 + z * p;
}

/* e^|x| / 2 without overflowing before the result does. */
static double half_exp_abs(double x)
{
    const double a = fabs(x);
    if (a <= 709.0) {
        return 0.5 * tvsim_exp(a);
    }
    const double t = tvsim_exp(0.5 * a);
    return (0.5 * t) * t;
}

double tvsim_sinh(double x)
{
    if (x != x) {
        return x;
    }
    if (fabs(x) < 1.0) {
        return sinh_series(x);
    }
    const double h = half_exp_abs(x);
    const double s = (fabs(x) < 20.0) ? h - 0.25 / h : h;  /* e^-|x| below 2^-57 of e^|x| */
    return (x < 0.0) ? -s : s;
}

double tvsim_cosh(double x)
{
    if (x != x) {
        return x;
    }
    if (fabs(x) < 1.0) {
        return cosh_series(x);
    }
    const double h = half_exp_abs(x);
    return (fabs(x) < 20.0) ? h + 0.25 / h : h;
}
