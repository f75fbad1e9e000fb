/* SPDX-License-Identifier: MIT */
/*
 * Inverse ZOH in symmetric functions of the poles. Notation (dimensionless):
 *   x_i = s_i T = ln z_i,  p = a1c T = -(x1 + x2) = -ln a2,  q = a2c T^2 = x1 x2,
 *   hn = h(T)/T = (z1 - z2)/(x1 - x2)      logarithmic mean of the poles,
 *   gn = g(T)/T^2 = integral_0^1 eta(u) du  with eta'' + p eta' + q eta = 0,
 *                                           eta(0) = 0, eta'(0) = 1,
 *   rr = (1 + a1 + a2)/q = prod_i (1 - z_i)/ln z_i   (finite at z_i = 1).
 * Then b1c = (b0 + b1)/(T^2 rr) and b0 = b0c h(T) + b1c g(T) gives b0c.
 * Each quantity is evaluated in the form that has no cancellation where it
 * matters: x/atanh(x) for close real poles, the pole angle by the library's own
 * arctangent (studies/atan_poly.py) for complex pairs, a power series for gn when
 * both |p| and |q| are small (slow poles), partial fractions when one real pole
 * is slow and the other fast.
 */
#include "tvid/tvid_d2c.h"

#include "tvid_math.h"

#define SERIES_Q_MAX TVID_R(0.25)
#define SERIES_P_MAX TVID_R(4.0)
#define SERIES_TERMS_MAX 60U
/* The closed form of gn is used while |p| <= 16 |q|: its cancellation costs <= 4 bits. */
#define GN_CLOSED_CANCEL_MAX TVID_R(16.0)

static bool is_zero(tvid_real_t x)
{
    return !((x < TVID_R(0.0)) || (x > TVID_R(0.0)));
}

/* (1 - z)/ln z = w/ln(1 - w) for w = 1 - z < 1, with its limit -1 at w = 0. */
static tvid_real_t one_minus_over_log(tvid_real_t w, tvid_real_t ln_z)
{
    return is_zero(ln_z) ? TVID_R(-1.0) : (w / ln_z);
}

/* atan(t) for |t| <= tan(pi/8), given s = t^2 (to within a few ulps: s only scales the
 * correction): t + t s P(s). P has the coefficients that studies/atan_poly.py derives and
 * measures (0.68 ulp worst on 700,000 points, double), evaluated by Estrin's scheme,
 * whose dependency chain is four multiplications shorter than Horner's. */
static tvid_real_t atan_kernel(tvid_real_t t, tvid_real_t s)
{
    static const tvid_real_t c[11] = {
        TVID_R(-0.3333333333333333),   TVID_R(0.1999999999999552),   TVID_R(-0.14285714284666542),
        TVID_R(0.11111111015256361),   TVID_R(-0.09090904578123901), TVID_R(0.07692183190826085),
        TVID_R(-0.06664511447381931),  TVID_R(0.05858148912802064),  TVID_R(-0.05085449737939498),
        TVID_R(0.03923165829556517),   TVID_R(-0.019176887119035296)};
    const tvid_real_t s2 = s * s;
    const tvid_real_t s4 = s2 * s2;
    const tvid_real_t s8 = s4 * s4;
    const tvid_real_t r0 = (c[0] + (c[1] * s)) + ((c[2] + (c[3] * s)) * s2);
    const tvid_real_t r1 = (c[4] + (c[5] * s)) + ((c[6] + (c[7] * s)) * s2);
    const tvid_real_t r2 = (c[8] + (c[9] * s)) + (c[10] * s2);
    const tvid_real_t poly = (r0 + (r1 * s4)) + (r2 * s8);
    return t + ((t * s) * poly);
}

static tvid_real_t atan_reduced(tvid_real_t t)
{
    return atan_kernel(t, t * t);
}

/* The angle of the pole pair, atan2(y, x) in (0, pi), for y > 0 given y2 = y^2.
 * Slow poles (the usual case) take the first branch, where neither the square root
 * behind y nor a division lies between theta and the polynomial: s = y^2/x^2 comes
 * from y2 and 1/x, which is divided out beside the square root. Elsewhere one
 * division brings the argument into the kernel's range,
 * atan(t) = pi/4 + atan((t - 1)/(t + 1)) = pi/2 - atan(1/t).
 * Within 2.7 ulp of atan2 in either precision (libm: 0.5 double, 1.4 float; measured on
 * 2e6 angles clustered at the branch switches), mostly from t = y (1/x): dividing y/x
 * instead costs 1 ns per step and moved no d2c output measurably (tests/python/test_d2c.py). */
static tvid_real_t pole_angle(tvid_real_t y, tvid_real_t y2, tvid_real_t x)
{
    const tvid_real_t a = TVID_FABS(x);
    tvid_real_t th = TVID_R(0.0);
    if (y2 <= ((TVID_R(0.17157287525380990) * a) * a)) /* tan(pi/8)^2 */
    {
        const tvid_real_t inv_a = TVID_R(1.0) / a;
        th = atan_kernel(y * inv_a, (y2 * inv_a) * inv_a);
    }
    else if (y <= (TVID_R(2.414213562373095) * a)) /* tan(3 pi/8) */
    {
        th = TVID_R(0.7853981633974483) + atan_reduced((y - a) / (y + a));
    }
    else
    {
        th = TVID_R(1.5707963267948966) - atan_reduced(a / y);
    }
    return (x < TVID_R(0.0)) ? (TVID_R(3.141592653589793) - th) : th;
}

/* gn as the Taylor series of eta at 0 integrated over [0, 1]:
 * gn = sum_{n>=1} d_n/(n+1)!, d_1 = 1, d_{n+2} = -p d_{n+1} - q d_n. */
static tvid_real_t step_integral_series(tvid_real_t p, tvid_real_t q)
{
    tvid_real_t d_prev = TVID_R(0.0);
    tvid_real_t d_cur = TVID_R(1.0);
    tvid_real_t inv_fact = TVID_R(0.5);
    tvid_real_t sum = TVID_R(0.5);
    tvid_real_t last_term = TVID_R(0.5);
    bool done = false;
    /* Two consecutive negligible terms end it: single terms may vanish (p = 0). */
    for (uint32_t n = 1U; (n < SERIES_TERMS_MAX) && !done; n++)
    {
        const tvid_real_t d_next = (-p * d_cur) - (q * d_prev);
        const uint32_t n_plus_2 = n + 2U;
        inv_fact /= (tvid_real_t)n_plus_2;
        const tvid_real_t term = d_next * inv_fact;
        sum += term;
        done = (TVID_FABS(term) + TVID_FABS(last_term)) <= (TVID_EPS * TVID_FABS(sum));
        last_term = term;
        d_prev = d_cur;
        d_cur = d_next;
    }
    return sum;
}

static void clear(tvid_d2c_t *out)
{
    out->a1c = TVID_R(0.0);
    out->a2c = TVID_R(0.0);
    out->b0c = TVID_R(0.0);
    out->b1c = TVID_R(0.0);
    out->ke = TVID_R(0.0);
    out->kedot = TVID_R(0.0);
    out->zeta = TVID_R(0.0);
    out->omega = TVID_R(0.0);
    out->valid = 0U;
}

static bool inputs_valid(const tvid_real_t theta[4], tvid_real_t t_s)
{
    return tvid_finite(theta[0]) && tvid_finite(theta[1]) && tvid_finite(theta[2]) &&
           tvid_finite(theta[3]) && tvid_finite(t_s) && (t_s > TVID_R(0.0));
}

/* The pole-dependent quantities of the header comment. */
typedef struct
{
    tvid_real_t q;  /* a2c T^2 */
    tvid_real_t hn; /* h(T)/T */
    tvid_real_t inv_hn;    /* T/h(T) */
    tvid_real_t inv_rr;    /* q/(1 + a1 + a2) = 1/prod_i (1 - z_i)/ln z_i */
    tvid_real_t ke_factor; /* 1/(1 + a1 + a2): Ke = (b0 + b1) ke_factor (0 for an integrator) */
    tvid_real_t gn_split; /* gn by partial fractions (real poles only, else 0) */
    tvid_real_t c1;       /* 2 + a1 = (1 - z1) + (1 - z2) */
} poles_t;

/* Real poles as z_i = 1 - w_i, from w1 + w2 = 2 + a1 and w1 w2 = 1 + a1 + a2:
 * for poles near 1 (slow poles, the usual case at 100 Hz) both sums are exact
 * or nearly so, where z1 + z2 and z1 z2 would lose the digits that matter. */
static void real_poles_near_one(tvid_real_t c1, tvid_real_t dc, tvid_real_t sq, tvid_real_t z[2],
                                tvid_real_t ln_z[2], tvid_real_t r[2])
{
    tvid_real_t c1_sq = c1 - sq; /* c1 + sign(c1) sq, without cancellation */
    if (c1 >= TVID_R(0.0))
    {
        c1_sq = c1 + sq;
    }
    const tvid_real_t wa = TVID_R(0.5) * c1_sq;
    const tvid_real_t wb = is_zero(wa) ? TVID_R(0.0) : (dc / wa);
    z[0] = TVID_R(1.0) - wa;
    z[1] = TVID_R(1.0) - wb;
    ln_z[0] = TVID_LOG1P(-wa);
    ln_z[1] = TVID_LOG1P(-wb);
    r[0] = one_minus_over_log(wa, ln_z[0]);
    r[1] = one_minus_over_log(wb, ln_z[1]);
}

/* Real poles directly: the larger without cancellation, the other from a2. */
static void real_poles_direct(tvid_real_t a1, tvid_real_t a2, tvid_real_t sq, tvid_real_t z[2],
                              tvid_real_t ln_z[2], tvid_real_t r[2])
{
    z[0] = TVID_R(0.5) * (sq - a1);
    z[1] = a2 / z[0];
    for (uint32_t i = 0U; i < 2U; i++)
    {
        ln_z[i] = TVID_LOG(z[i]);
        r[i] = one_minus_over_log(TVID_R(1.0) - z[i], ln_z[i]);
    }
}

/* Real poles (disc >= 0, a1 < 0, a2 > 0): hn, q, 1/rr and gn by partial fractions. */
static tvid_status_t analyse_real_poles(tvid_real_t a1, tvid_real_t a2, tvid_real_t dc, tvid_real_t disc,
                                        bool near_one, poles_t *pl)
{
    tvid_status_t status = TVID_OK;
    const tvid_real_t sq = TVID_SQRT(disc);
    tvid_real_t z[2];
    tvid_real_t ln_z[2];
    tvid_real_t r[2];
    if (near_one)
    {
        real_poles_near_one(pl->c1, dc, sq, z, ln_z, r);
    }
    else
    {
        real_poles_direct(a1, a2, sq, z, ln_z, r);
    }
    if ((z[0] <= TVID_R(0.0)) || (z[1] <= TVID_R(0.0)))
    {
        status = TVID_ERR_POLE_NEGATIVE; /* rounding at the edge of the domain */
    }
    else
    {
        /* hn = m x/atanh(x), m = -a1/2, x = (z1 - z2)/(z1 + z2) in [0, 1);
         * atanh(x) = log1p(|z1 - z2|/z_min)/2 keeps a pole near z = 0 exact. */
        const tvid_real_t x = sq / -a1;
        const tvid_real_t m = TVID_R(-0.5) * a1;
        if (is_zero(x))
        {
            pl->hn = m;
        }
        else
        {
            const tvid_real_t z_min = (z[0] < z[1]) ? z[0] : z[1];
            const tvid_real_t atanh_x = TVID_R(0.5) * TVID_LOG1P(sq / z_min);
            pl->hn = (m * x) / atanh_x;
        }
        pl->inv_hn = TVID_R(1.0) / pl->hn; /* hn >= min(z1, z2) > 0 */
        pl->q = ln_z[0] * ln_z[1];
        pl->inv_rr = TVID_R(1.0) / (r[0] * r[1]); /* finite at z = 1, where q = 0 */
        pl->ke_factor = is_zero(pl->q) ? TVID_R(0.0) : (pl->inv_rr / pl->q);
        if (!is_zero(ln_z[0] - ln_z[1]))
        {
            pl->gn_split = (r[1] - r[0]) / (ln_z[0] - ln_z[1]);
        }
    }
    return status;
}

static tvid_status_t analyse_poles(tvid_real_t a1, tvid_real_t a2, tvid_real_t ln_a2, poles_t *pl)
{
    tvid_status_t status = TVID_OK;
    const tvid_real_t c1 = TVID_R(2.0) + a1;        /* (1 - z1) + (1 - z2) */
    const tvid_real_t dc = (TVID_R(1.0) + a1) + a2; /* (1 - z1)(1 - z2) */
    /* Mean pole above 0.5: the discriminant in w = 1 - z is the more accurate one. */
    const bool near_one = c1 < -a1;
    const tvid_real_t disc = near_one ? ((c1 * c1) - (TVID_R(4.0) * dc)) : ((a1 * a1) - (TVID_R(4.0) * a2));
    pl->gn_split = TVID_R(0.0);
    pl->c1 = c1;
    if (disc < TVID_R(0.0))
    {
        /* Complex pair z = sqrt(a2) exp(+-i th), 0 < th < pi. 1/w and 1/dc are divided
         * out beside the angle, not after it. */
        const tvid_real_t w = TVID_SQRT(-disc); /* 2 |z| sin(th) */
        const tvid_real_t inv_w = TVID_R(1.0) / w;
        const tvid_real_t th = pole_angle(w, -disc, -a1);
        const tvid_real_t half_ln = TVID_R(0.5) * ln_a2;
        pl->q = (half_ln * half_ln) + (th * th);
        pl->hn = w / (TVID_R(2.0) * th);
        pl->inv_hn = (TVID_R(2.0) * th) * inv_w;
        pl->ke_factor = TVID_R(1.0) / dc; /* dc = |1 - z|^2 > 0 */
        pl->inv_rr = pl->q * pl->ke_factor;
    }
    else if (a1 >= TVID_R(0.0))
    {
        status = TVID_ERR_POLE_NEGATIVE; /* a2 > 0 and z1 + z2 <= 0: both negative */
    }
    else
    {
        status = analyse_real_poles(a1, a2, dc, disc, near_one, pl);
    }
    return status;
}

static bool outputs_finite(const tvid_d2c_t *out)
{
    return tvid_finite(out->a1c) && tvid_finite(out->a2c) && tvid_finite(out->b0c) &&
           tvid_finite(out->b1c) && tvid_finite(out->ke) && tvid_finite(out->kedot) &&
           tvid_finite(out->zeta) && tvid_finite(out->omega);
}

/* gn = g(T)/T^2 where the closed form (c1 - hn p)/(2 q) would cancel (p = a1c T). */
static tvid_real_t step_integral(const poles_t *pl, tvid_real_t p)
{
    tvid_real_t gn = pl->gn_split; /* one slow and one fast real pole */
    if ((TVID_FABS(pl->q) <= SERIES_Q_MAX) && (TVID_FABS(p) <= SERIES_P_MAX))
    {
        gn = step_integral_series(p, pl->q); /* slow poles */
    }
    return gn;
}

/* The continuous model and, where they exist, the pilot parameters of theta
 * (a2 > 0, poles analysed in *pl, p = -ln a2). */
static tvid_status_t continuous_model(const tvid_real_t theta[4], tvid_real_t t_s, tvid_real_t p,
                                      const poles_t *pl, tvid_d2c_t *out)
{
    tvid_status_t status = TVID_OK;
    const tvid_real_t b0 = theta[2];
    const tvid_real_t b1 = theta[3];
    const bool q_zero = is_zero(pl->q);
    const tvid_real_t inv_q = q_zero ? TVID_R(0.0) : (TVID_R(1.0) / pl->q);
    const tvid_real_t inv_t = TVID_R(1.0) / t_s;
    const tvid_real_t b1c_t2 = (b0 + b1) * pl->inv_rr; /* b1c T^2 */
    /* r0 = b0 - b1c T^2 gn = b0c h(T). With e^{Ac T} = alpha I + h(T) Ac and
     * g(T) = (1 - alpha)/a2c, 1 - alpha = (c1 - hn p)/2 with c1 exact: that loses at most
     * log2(16) bits while |p| <= 16 |q|, and the q of gn cancels against b1c's. */
    tvid_real_t r0 = TVID_R(0.0);
    if (!q_zero && (TVID_FABS(p) <= (GN_CLOSED_CANCEL_MAX * TVID_FABS(pl->q))))
    {
        r0 = b0 - (((TVID_R(0.5) * (b0 + b1)) * pl->ke_factor) * (pl->c1 - (pl->hn * p)));
    }
    else
    {
        r0 = b0 - (b1c_t2 * step_integral(pl, p));
    }
    out->a1c = p * inv_t;
    out->a2c = (pl->q * inv_t) * inv_t;
    out->b1c = (b1c_t2 * inv_t) * inv_t;
    out->b0c = (r0 * pl->inv_hn) * inv_t;
    out->valid = TVID_D2C_VALID_CT;
    /* A pole at z = 1 to within rounding (theta0 is one) is an integrator. */
    if (TVID_FABS(pl->q) <= ((TVID_R(4.0) * TVID_EPS) * TVID_FABS(p)))
    {
        status = TVID_ERR_INTEGRATOR;
    }
    else
    {
        out->ke = (b0 + b1) * pl->ke_factor;           /* b1c/a2c */
        out->kedot = ((r0 * t_s) * pl->inv_hn) * inv_q; /* b0c/a2c */
        out->valid |= TVID_D2C_VALID_GAINS;
        /* An NM pair only where both poles lie strictly inside the unit circle: q = a2c T^2 > 0
         * and p = a1c T = -ln a2 > 0 (zeta_nm > 0). Otherwise omega/zeta describe no physical
         * neuromuscular system; the gains (DC gain and numerator) remain. */
        if ((pl->q > TVID_R(0.0)) && (p > TVID_R(0.0)))
        {
            const tvid_real_t sqrt_q = TVID_SQRT(pl->q);
            out->omega = sqrt_q * inv_t;
            out->zeta = ((TVID_R(0.5) * p) * sqrt_q) * inv_q;
            out->valid |= TVID_D2C_VALID_NM;
        }
        else
        {
            status = TVID_ERR_UNSTABLE_NM;
        }
    }
    return status;
}

tvid_status_t tvid_d2c(const tvid_real_t theta[4], tvid_real_t t_s, tvid_d2c_t *out)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (out != NULL)
    {
        clear(out);
    }
    if ((theta != NULL) && (out != NULL) && inputs_valid(theta, t_s))
    {
        const tvid_real_t a2 = theta[1];
        if (is_zero(a2))
        {
            status = TVID_ERR_POLE_ZERO;
        }
        else if (a2 < TVID_R(0.0))
        {
            status = TVID_ERR_POLE_NEGATIVE; /* real poles of opposite sign */
        }
        else
        {
            const tvid_real_t ln_a2 = TVID_LOG(a2);
            poles_t pl = {TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0),
                          TVID_R(0.0)};
            status = analyse_poles(theta[0], a2, ln_a2, &pl);
            if (status == TVID_OK)
            {
                status = continuous_model(theta, t_s, -ln_a2, &pl, out);
            }
        }
        if ((out->valid != 0U) && !outputs_finite(out))
        {
            clear(out);
            status = TVID_ERR_RANGE;
        }
    }
    return status;
}
