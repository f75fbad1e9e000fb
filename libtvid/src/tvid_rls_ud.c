/* SPDX-License-Identifier: MIT */
/*
 * tvid_rls_ud.c - the UD form of the RLS covariance update (Bierman), P = U D U', and
 * tvid_rls_covariance() for both forms. tvid_rls.h is the manual; rls->p holds D_j at [j][j]
 * and U_ij (i < j) at [i][j], zeros below the diagonal.
 */
#include "tvid_rls_ud.h"

#include "tvid_math.h"

#define N TVID_RLS_NPARAM

/* trace(U D U') = sum_j D_j (1 + sum_(i<j) U_ij^2); each term as (D_j U_ij) U_ij, so a large
 * U_ij beside a small D_j does not overflow where the term itself is representable. */
static tvid_real_t ud_trace(tvid_real_t d0, tvid_real_t d1, tvid_real_t d2, tvid_real_t d3, tvid_real_t u01,
                            tvid_real_t u02, tvid_real_t u12, tvid_real_t u03, tvid_real_t u13, tvid_real_t u23)
{
    const tvid_real_t c1 = (d1 * u01) * u01;
    const tvid_real_t c2 = ((d2 * u02) * u02) + ((d2 * u12) * u12);
    const tvid_real_t c3 = (((d3 * u03) * u03) + ((d3 * u13) * u13)) + ((d3 * u23) * u23);
    return ((d0 + d1) + (d2 + d3)) + ((c1 + c2) + c3);
}

/* D_j, raised to the floor when rounding took it below (or to zero). */
static tvid_real_t ud_floor(tvid_real_t d, bool *floored)
{
    tvid_real_t r = d;
    if (d < TVID_RLS_UD_D_MIN)
    {
        r = TVID_RLS_UD_D_MIN;
        *floored = true;
    }
    return r;
}

/* The factor applied to D after the update: 1/lambda, or 1 while the windup guard holds
 * (the forgotten trace would exceed the cap); holding with a trace that rounding left above
 * the cap, cap / trace, which puts it back onto the cap. */
static tvid_real_t ud_windup_scale(const tvid_rls_t *rls, tvid_real_t trace, bool *hold)
{
    const tvid_real_t cap = rls->cfg.trace_max;
    tvid_real_t scale = rls->inv_lambda;
    if ((trace * rls->inv_lambda) > cap)
    {
        *hold = true;
        scale = TVID_R(1.0);
        if (trace > cap)
        {
            scale = cap / trace;
        }
    }
    return scale;
}

/* The update is kept: the new theta, and the counters. */
static void ud_commit(tvid_rls_t *rls, tvid_real_t t0, tvid_real_t t1, tvid_real_t t2, tvid_real_t t3, bool hold,
                      bool floored)
{
    rls->theta[0] = t0;
    rls->theta[1] = t1;
    rls->theta[2] = t2;
    rls->theta[3] = t3;
    rls->updates++;
    if (hold)
    {
        rls->windup_holds++;
    }
    if (floored)
    {
        rls->ud_floors++;
    }
}

/* An update that failed: U = I, D = p0 (P0 of the configuration), counted. */
static void ud_reset_factors(tvid_rls_t *rls)
{
    for (uint32_t i = 0U; i < N; i++)
    {
        for (uint32_t j = i; j < N; j++)
        {
            rls->p[i][j] = (i == j) ? rls->cfg.p0 : TVID_R(0.0);
        }
    }
    rls->ud_resets++;
}

/* One Bierman update of U, D and theta; returns whether theta was updated. The factors are
 * updated in place, column by column (little held in registers: a short stack frame), theta
 * last. A result that is not finite (inf - inf and NaN - NaN are NaN, x - x is 0 otherwise,
 * so one sum over theta, beta_4 and the trace tells), or a floored D with the trace above the cap, is not kept: the factors
 * are reset to P0 (U = I, D = p0) and theta keeps its value. The columns
 * j = 0..3 are done as soon as their inputs exist (column j reads U's column j only, which no
 * earlier column wrote): w_j = (U' phi)_j, g_j = D_j w_j, beta_j = beta_(j-1) + w_j g_j
 * (beta_0 = lambda, beta_4 = lambda + phi' P phi), D_j *= beta_(j-1) / beta_j, U_ij += k_i mu_j
 * (i < j) with mu_j = -w_j / beta_(j-1) and k the gain so far, then k_i += (old U_ij) g_j; at the
 * end k = P phi, and theta += k (u - phi' theta) / beta_4 once the result is known good. The
 * windup guard acts on the updated factors (ud_windup_scale). Every D >= D_MIN > 0 (or NaN)
 * when the result is tested, so an infinite or NaN U_ij makes the trace so too. */
bool tvid_rls_ud_update(tvid_rls_t *rls, tvid_real_t u)
{
    tvid_real_t(*const m)[N] = rls->p;
    tvid_real_t *const theta = rls->theta;
    const tvid_real_t lambda = rls->cfg.lambda;
    const tvid_real_t f0 = -rls->u_prev[0];
    const tvid_real_t f1 = -rls->u_prev[1];
    const tvid_real_t f2 = tvid_rls_delayed_e(rls, rls->cfg.nk);
    const tvid_real_t f3 = tvid_rls_delayed_e(rls, rls->cfg.nk + 1U);
    const tvid_real_t err = u - (((f0 * theta[0]) + (f1 * theta[1])) + ((f2 * theta[2]) + (f3 * theta[3])));
    bool floored = false;
    const tvid_real_t g0 = m[0][0] * f0;
    const tvid_real_t b1 = lambda + (f0 * g0);
    m[0][0] = ud_floor(m[0][0] * (lambda / b1), &floored);
    const tvid_real_t u01 = m[0][1];
    const tvid_real_t w1 = f1 + (u01 * f0);
    const tvid_real_t g1 = m[1][1] * w1;
    const tvid_real_t b2 = b1 + (w1 * g1);
    m[1][1] = ud_floor(m[1][1] * (b1 / b2), &floored);
    m[0][1] = u01 + (g0 * (-w1 / b1));
    tvid_real_t k0 = g0 + (u01 * g1);
    const tvid_real_t u02 = m[0][2];
    const tvid_real_t u12 = m[1][2];
    const tvid_real_t w2 = f2 + ((u02 * f0) + (u12 * f1));
    const tvid_real_t g2 = m[2][2] * w2;
    const tvid_real_t b3 = b2 + (w2 * g2);
    m[2][2] = ud_floor(m[2][2] * (b2 / b3), &floored);
    const tvid_real_t mu2 = -w2 / b2;
    m[0][2] = u02 + (k0 * mu2);
    m[1][2] = u12 + (g1 * mu2);
    k0 += u02 * g2;
    tvid_real_t k1 = g1 + (u12 * g2);
    const tvid_real_t u03 = m[0][3];
    const tvid_real_t u13 = m[1][3];
    const tvid_real_t u23 = m[2][3];
    const tvid_real_t w3 = f3 + (((u03 * f0) + (u13 * f1)) + (u23 * f2));
    const tvid_real_t g3 = m[3][3] * w3;
    const tvid_real_t b4 = b3 + (w3 * g3);
    m[3][3] = ud_floor(m[3][3] * (b3 / b4), &floored);
    const tvid_real_t mu3 = -w3 / b3;
    m[0][3] = u03 + (k0 * mu3);
    m[1][3] = u13 + (k1 * mu3);
    m[2][3] = u23 + (g2 * mu3);
    k0 += u03 * g3;
    k1 += u13 * g3;
    const tvid_real_t k2 = g2 + (u23 * g3);
    const tvid_real_t trace =
        ud_trace(m[0][0], m[1][1], m[2][2], m[3][3], m[0][1], m[0][2], m[1][2], m[0][3], m[1][3], m[2][3]);
    bool hold = false;
    const tvid_real_t scale = ud_windup_scale(rls, trace, &hold);
    for (uint32_t j = 0U; j < N; j++)
    {
        m[j][j] *= scale; /* >= D_MIN already unless the trace was scaled down onto the cap */
    }
    if (scale < TVID_R(1.0))
    {
        for (uint32_t j = 0U; j < N; j++)
        {
            m[j][j] = ud_floor(m[j][j], &floored);
        }
    }
    const tvid_real_t q = err / b4;
    const tvid_real_t t0 = theta[0] + (k0 * q);
    const tvid_real_t t1 = theta[1] + (k1 * q);
    const tvid_real_t t2 = theta[2] + (k2 * q);
    const tvid_real_t t3 = theta[3] + (g3 * q);
    const tvid_real_t z = (((t0 - t0) + (t1 - t1)) + ((t2 - t2) + (t3 - t3))) + ((b4 - b4) + (trace - trace));
    const bool commit = tvid_finite(z) && (!floored || (trace <= rls->cfg.trace_max));
    if (commit)
    {
        ud_commit(rls, t0, t1, t2, t3, hold, floored);
    }
    else
    {
        ud_reset_factors(rls);
    }
    return commit;
}

/* UD form: finite factors, zeros below the diagonal (U unit upper triangular), every D_j at
 * or above the floor, trace(U D U') within the cap; theta finite. */
bool tvid_rls_ud_factors_ok(const tvid_rls_t *rls)
{
    const tvid_real_t(*const m)[N] = rls->p;
    bool ok = true;
    for (uint32_t i = 0U; i < N; i++)
    {
        ok = ok && tvid_finite(rls->theta[i]) && (m[i][i] >= TVID_RLS_UD_D_MIN);
        for (uint32_t j = 0U; j < N; j++)
        {
            ok = ok && tvid_finite(m[i][j]);
            ok = ok && ((i <= j) || !((m[i][j] < TVID_R(0.0)) || (m[i][j] > TVID_R(0.0))));
        }
    }
    const tvid_real_t trace =
        ud_trace(m[0][0], m[1][1], m[2][2], m[3][3], m[0][1], m[0][2], m[1][2], m[0][3], m[1][3], m[2][3]);
    return ok && (trace <= (rls->cfg.trace_max * (TVID_R(1.0) + (TVID_R(16.0) * TVID_EPS))));
}

/* (U D U')_ij for i <= j: sum_(l >= j) U_il D_l U_jl with U_ll = 1; all terms > 0 when i = j. */
static tvid_real_t ud_product(const tvid_rls_t *rls, uint32_t i, uint32_t j)
{
    tvid_real_t s = TVID_R(0.0);
    for (uint32_t l = j; l < N; l++)
    {
        const tvid_real_t uil = (l == i) ? TVID_R(1.0) : rls->p[i][l];
        const tvid_real_t ujl = (l == j) ? TVID_R(1.0) : rls->p[j][l];
        s += (uil * rls->p[l][l]) * ujl;
    }
    return s;
}

tvid_status_t tvid_rls_covariance(const tvid_rls_t *rls, tvid_real_t p_out[TVID_RLS_NPARAM][TVID_RLS_NPARAM])
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((rls != NULL) && (p_out != NULL))
    {
        const bool ud = rls->cfg.form == TVID_RLS_FORM_UD;
        for (uint32_t i = 0U; i < N; i++)
        {
            for (uint32_t j = i; j < N; j++)
            {
                const tvid_real_t s = ud ? ud_product(rls, i, j) : rls->p[i][j];
                p_out[i][j] = s;
                p_out[j][i] = s;
            }
        }
        status = TVID_OK;
    }
    return status;
}
