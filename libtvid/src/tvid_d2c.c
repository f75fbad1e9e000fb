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
 * matters: x/atanh(x) for close real poles, atan2 for complex pairs, a power
 * series for gn when both |p| and |q| are small (slow poles), partial fractions
 * when one real pole is slow and the other fast.
 */
#include "tvid/tvid_d2c.h"

#include "tvid_math.h"

#define SERIES_Q_MAX TVID_R(0.25)
#define SERIES_P_MAX TVID_R(4.0)
#define SERIES_TERMS_MAX 60U

static bool is_zero(tvid_real_t x)
{
    return !((x < TVID_R(0.0)) || (x > TVID_R(0.0)));
}

/* (1 - z)/ln z for z > 0, with its limit -1 at z = 1. */
static tvid_real_t one_minus_over_log(tvid_real_t z, tvid_real_t ln_z)
{
    return is_zero(ln_z) ? TVID_R(-1.0) : ((TVID_R(1.0) - z) / ln_z);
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
        inv_fact /= (tvid_real_t)(n + 2U);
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
    tvid_real_t rr; /* (1 + a1 + a2)/q */
    tvid_real_t gn_split; /* gn by partial fractions (real poles only, else 0) */
} poles_t;

static tvid_status_t analyse_poles(tvid_real_t a1, tvid_real_t a2, tvid_real_t ln_a2, poles_t *pl)
{
    tvid_status_t status = TVID_OK;
    const tvid_real_t disc = (a1 * a1) - (TVID_R(4.0) * a2);
    pl->gn_split = TVID_R(0.0);
    if (disc < TVID_R(0.0))
    {
        /* Complex pair z = sqrt(a2) exp(+-i th), 0 < th < pi. */
        const tvid_real_t w = TVID_SQRT(-disc);
        const tvid_real_t th = TVID_ATAN2(w, -a1);
        const tvid_real_t half_ln = TVID_R(0.5) * ln_a2;
        pl->q = (half_ln * half_ln) + (th * th);
        pl->hn = w / (TVID_R(2.0) * th);
        pl->rr = ((TVID_R(1.0) + a1) + a2) / pl->q;
    }
    else if (a1 >= TVID_R(0.0))
    {
        status = TVID_ERR_POLE_NEGATIVE; /* a2 > 0 and z1 + z2 <= 0: both negative */
    }
    else
    {
        /* Two positive real poles; the larger without cancellation, the other from a2. */
        const tvid_real_t sq = TVID_SQRT(disc);
        const tvid_real_t z1 = TVID_R(0.5) * (sq - a1);
        const tvid_real_t z2 = a2 / z1;
        const tvid_real_t ln1 = TVID_LOG(z1);
        const tvid_real_t ln2 = TVID_LOG(z2);
        /* hn = m x/atanh(x), m = -a1/2, x = sq/(-a1) in [0, 1). */
        const tvid_real_t x = sq / -a1;
        const tvid_real_t m = TVID_R(-0.5) * a1;
        if (is_zero(x))
        {
            pl->hn = m;
        }
        else
        {
            const tvid_real_t atanh_x = TVID_R(0.5) * TVID_LOG1P((TVID_R(2.0) * x) / (TVID_R(1.0) - x));
            pl->hn = (m * x) / atanh_x;
        }
        const tvid_real_t r1 = one_minus_over_log(z1, ln1);
        const tvid_real_t r2 = one_minus_over_log(z2, ln2);
        pl->q = ln1 * ln2;
        pl->rr = r1 * r2;
        if (!is_zero(ln1 - ln2))
        {
            pl->gn_split = (r2 - r1) / (ln1 - ln2);
        }
    }
    return status;
}

static bool outputs_finite(const tvid_d2c_t *out)
{
    return tvid_finite(out->a1c) && tvid_finite(out->a2c) && tvid_finite(out->b0c) &&
           tvid_finite(out->b1c) && tvid_finite(out->ke) && tvid_finite(out->kedot) &&
           tvid_finite(out->zeta) && tvid_finite(out->omega);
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
        const tvid_real_t a1 = theta[0];
        const tvid_real_t a2 = theta[1];
        const tvid_real_t b0 = theta[2];
        const tvid_real_t b1 = theta[3];
        poles_t pl = {TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0)};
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
            status = analyse_poles(a1, a2, ln_a2, &pl);
            if (status == TVID_OK)
            {
                const tvid_real_t p = -ln_a2;
                tvid_real_t gn;
                if ((TVID_FABS(pl.q) <= SERIES_Q_MAX) && (TVID_FABS(p) <= SERIES_P_MAX))
                {
                    gn = step_integral_series(p, pl.q);
                }
                else if (TVID_FABS(pl.q) <= SERIES_Q_MAX)
                {
                    gn = pl.gn_split; /* |p| > 4 with small q: real, well-separated poles */
                }
                else
                {
                    /* e^{Ac T} = alpha I + h(T) Ac, and g(T) = (1 - alpha)/a2c. */
                    const tvid_real_t alpha = TVID_R(0.5) * ((pl.hn * p) - a1);
                    gn = (TVID_R(1.0) - alpha) / pl.q;
                }
                const tvid_real_t t2 = t_s * t_s;
                const tvid_real_t b1c = (b0 + b1) / (t2 * pl.rr);
                out->a1c = p / t_s;
                out->a2c = pl.q / t2;
                out->b1c = b1c;
                out->b0c = (b0 - (((b0 + b1) * gn) / pl.rr)) / (t_s * pl.hn);
                out->valid = TVID_D2C_VALID_CT;
                /* A pole at z = 1 to within rounding (theta0 is one) is an integrator. */
                if (TVID_FABS(pl.q) <= ((TVID_R(4.0) * TVID_EPS) * TVID_FABS(p)))
                {
                    status = TVID_ERR_INTEGRATOR;
                }
                else
                {
                    out->ke = out->b1c / out->a2c;
                    out->kedot = out->b0c / out->a2c;
                    out->valid |= TVID_D2C_VALID_GAINS;
                    if (out->a2c > TVID_R(0.0))
                    {
                        out->omega = TVID_SQRT(out->a2c);
                        out->zeta = out->a1c / (TVID_R(2.0) * out->omega);
                        out->valid |= TVID_D2C_VALID_NM;
                    }
                    else
                    {
                        status = TVID_ERR_UNSTABLE_NM;
                    }
                }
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
