/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_rls.h"

#include "tvid_math.h"
#include "tvid_rls_ud.h"

#define N TVID_RLS_NPARAM

static bool rls_config_valid(const tvid_rls_config_t *cfg);

void tvid_rls_config_default(tvid_rls_config_t *cfg)
{
    if (cfg != NULL)
    {
        cfg->lambda = TVID_R(0.99609);
        cfg->theta0[0] = TVID_R(-1.85);
        cfg->theta0[1] = TVID_R(0.85);
        cfg->theta0[2] = TVID_R(0.08);
        cfg->theta0[3] = TVID_R(-0.08);
        cfg->p0 = TVID_R(1.0e4);
        cfg->trace_max = tvid_rls_trace_max_default(cfg->p0);
        cfg->input_limit = TVID_R(1.0e4);
        cfg->nk = 28U;
        cfg->start_sample = 300U;
        cfg->form = TVID_RLS_FORM_DEFAULT; /* float (with the UD form built): UD; else the paper's */
    }
}

tvid_real_t tvid_rls_trace_max_default(tvid_real_t p0)
{
    return TVID_R(4.0) * p0; /* trace(p0 I), 4 = TVID_RLS_NPARAM */
}

tvid_status_t tvid_rls_config_check(const tvid_rls_config_t *cfg)
{
    return ((cfg != NULL) && rls_config_valid(cfg)) ? TVID_OK : TVID_ERR_ARGUMENT;
}

static bool rls_config_valid(const tvid_rls_config_t *cfg)
{
    bool ok = tvid_finite(cfg->lambda) && tvid_finite(cfg->p0) && tvid_finite(cfg->trace_max) &&
              tvid_finite(cfg->input_limit);
    for (uint32_t i = 0U; i < N; i++)
    {
        ok = ok && tvid_finite(cfg->theta0[i]);
    }
    ok = ok && (cfg->lambda > TVID_R(0.0)) && (cfg->lambda <= TVID_R(1.0));
    ok = ok && (cfg->p0 > TVID_R(0.0)) && (cfg->trace_max >= tvid_rls_trace_max_default(cfg->p0));
    ok = ok && (cfg->input_limit > TVID_R(0.0));
    ok = ok && (cfg->nk >= 1U) && (cfg->nk <= (uint32_t)TVID_NK_MAX);
    /* UD: D = p0 at reset must already be above the floor. */
#if TVID_WITH_RLS_UD
    ok = ok && ((cfg->form == TVID_RLS_FORM_CONVENTIONAL) ||
                ((cfg->form == TVID_RLS_FORM_UD) && (cfg->p0 >= TVID_RLS_UD_D_MIN)));
#else
    ok = ok && (cfg->form == TVID_RLS_FORM_CONVENTIONAL); /* the UD form is not built (tvid_common.h) */
#endif
    return ok;
}

tvid_status_t tvid_rls_init(tvid_rls_t *rls, const tvid_rls_config_t *cfg)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((rls != NULL) && (cfg != NULL) && rls_config_valid(cfg))
    {
        rls->cfg = *cfg;
        rls->inv_lambda = TVID_R(1.0) / cfg->lambda;
        rls->rejected = 0U;
        tvid_rls_reset(rls);
        status = TVID_OK;
    }
    return status;
}

/* P0 = p0 I: in the UD form the same array reads U = I, D = p0 (the storage of the factors:
 * D on the diagonal, U above it, zeros below). */
void tvid_rls_reset(tvid_rls_t *rls)
{
    if (rls != NULL)
    {
        for (uint32_t i = 0U; i < N; i++)
        {
            rls->theta[i] = rls->cfg.theta0[i];
            for (uint32_t j = 0U; j < N; j++)
            {
                rls->p[i][j] = (i == j) ? rls->cfg.p0 : TVID_R(0.0);
            }
        }
        for (uint32_t i = 0U; i < TVID_RLS_DELAY_LEN; i++)
        {
            rls->e_line[i] = TVID_R(0.0);
        }
        rls->u_prev[0] = TVID_R(0.0);
        rls->u_prev[1] = TVID_R(0.0);
        rls->e_head = 0U;
        rls->filled = 0U;
        rls->k = 0U;
        rls->updates = 0U;
        rls->windup_holds = 0U;
        rls->ud_floors = 0U;
        rls->ud_resets = 0U;
        rls->last_updated = false;
        rls->started = false;
    }
}

void tvid_rls_flush(tvid_rls_t *rls)
{
    if (rls != NULL)
    {
        rls->filled = 0U;
    }
}

/* One RLS update, written out on the upper triangle of P (P is exactly symmetric).
 * The chain P -> P phi -> denominator -> division -> P is the only dependency that
 * carries from one sample to the next, so the sums are pairwise (two additions deep
 * instead of four) and everything else -- the windup decision, the scaling by 1/lambda,
 * the prediction error -- runs beside the chain rather than after it. */
static void update(tvid_rls_t *rls, tvid_real_t u)
{
    tvid_real_t *const theta = rls->theta;
    const tvid_real_t p00 = rls->p[0][0];
    const tvid_real_t p01 = rls->p[0][1];
    const tvid_real_t p02 = rls->p[0][2];
    const tvid_real_t p03 = rls->p[0][3];
    const tvid_real_t p11 = rls->p[1][1];
    const tvid_real_t p12 = rls->p[1][2];
    const tvid_real_t p13 = rls->p[1][3];
    const tvid_real_t p22 = rls->p[2][2];
    const tvid_real_t p23 = rls->p[2][3];
    const tvid_real_t p33 = rls->p[3][3];
    const tvid_real_t f0 = -rls->u_prev[0];
    const tvid_real_t f1 = -rls->u_prev[1];
    const tvid_real_t f2 = tvid_rls_delayed_e(rls, rls->cfg.nk);
    const tvid_real_t f3 = tvid_rls_delayed_e(rls, rls->cfg.nk + 1U);

    /* v = P phi */
    const tvid_real_t v0 = ((p00 * f0) + (p01 * f1)) + ((p02 * f2) + (p03 * f3));
    const tvid_real_t v1 = ((p01 * f0) + (p11 * f1)) + ((p12 * f2) + (p13 * f3));
    const tvid_real_t v2 = ((p02 * f0) + (p12 * f1)) + ((p22 * f2) + (p23 * f3));
    const tvid_real_t v3 = ((p03 * f0) + (p13 * f1)) + ((p23 * f2) + (p33 * f3));
    /* denom >= lambda > 0: P is positive definite, so no division by zero. */
    const tvid_real_t denom = rls->cfg.lambda + (((f0 * v0) + (f1 * v1)) + ((f2 * v2) + (f3 * v3)));
    const tvid_real_t err = u - (((f0 * theta[0]) + (f1 * theta[1])) + ((f2 * theta[2]) + (f3 * theta[3])));
    /* Windup guard, decided before P is touched and from denom rather than 1/denom:
     * forget only while the forgotten P stays under the cap, trace(P - v v'/denom)/lambda
     * <= trace_max, i.e. (trace(P) - lambda trace_max) denom <= v'v. In that form an
     * overflow still has the right sign. */
    const tvid_real_t trace = (p00 + p11) + (p22 + p33);
    const tvid_real_t vv = ((v0 * v0) + (v1 * v1)) + ((v2 * v2) + (v3 * v3));
    tvid_real_t scale = rls->inv_lambda;
    if (((trace - (rls->cfg.lambda * rls->cfg.trace_max)) * denom) > vv)
    {
        scale = TVID_R(1.0);
        rls->windup_holds++;
    }
    const tvid_real_t inv = TVID_R(1.0) / denom;
    const tvid_real_t k0 = v0 * inv; /* the gain */
    const tvid_real_t k1 = v1 * inv;
    const tvid_real_t k2 = v2 * inv;
    const tvid_real_t k3 = v3 * inv;
    const tvid_real_t vs0 = v0 * scale;
    const tvid_real_t vs1 = v1 * scale;
    const tvid_real_t vs2 = v2 * scale;
    const tvid_real_t vs3 = v3 * scale;
    theta[0] += k0 * err;
    theta[1] += k1 * err;
    theta[2] += k2 * err;
    theta[3] += k3 * err;
    /* P scale - k (v scale)' on the triangle, mirrored: exact symmetry by construction. */
    const tvid_real_t n00 = (p00 * scale) - (k0 * vs0);
    const tvid_real_t n01 = (p01 * scale) - (k0 * vs1);
    const tvid_real_t n02 = (p02 * scale) - (k0 * vs2);
    const tvid_real_t n03 = (p03 * scale) - (k0 * vs3);
    const tvid_real_t n11 = (p11 * scale) - (k1 * vs1);
    const tvid_real_t n12 = (p12 * scale) - (k1 * vs2);
    const tvid_real_t n13 = (p13 * scale) - (k1 * vs3);
    const tvid_real_t n22 = (p22 * scale) - (k2 * vs2);
    const tvid_real_t n23 = (p23 * scale) - (k2 * vs3);
    const tvid_real_t n33 = (p33 * scale) - (k3 * vs3);
    rls->p[0][0] = n00;
    rls->p[0][1] = n01;
    rls->p[0][2] = n02;
    rls->p[0][3] = n03;
    rls->p[1][0] = n01;
    rls->p[1][1] = n11;
    rls->p[1][2] = n12;
    rls->p[1][3] = n13;
    rls->p[2][0] = n02;
    rls->p[2][1] = n12;
    rls->p[2][2] = n22;
    rls->p[2][3] = n23;
    rls->p[3][0] = n03;
    rls->p[3][1] = n13;
    rls->p[3][2] = n23;
    rls->p[3][3] = n33;
    rls->updates++;
}

tvid_status_t tvid_rls_step(tvid_rls_t *rls, tvid_real_t e, tvid_real_t u)
{
    tvid_status_t status = TVID_OK;
    if (rls == NULL)
    {
        status = TVID_ERR_ARGUMENT;
    }
    else if (!tvid_finite(e) || !tvid_finite(u))
    {
        status = TVID_ERR_NONFINITE;
    }
    else if ((TVID_FABS(e) > rls->cfg.input_limit) || (TVID_FABS(u) > rls->cfg.input_limit))
    {
        status = TVID_ERR_RANGE;
    }
    else
    {
        rls->e_head++;
        if (rls->e_head >= TVID_RLS_DELAY_LEN)
        {
            rls->e_head = 0U;
        }
        rls->e_line[rls->e_head] = e;
        if (rls->filled < TVID_RLS_DELAY_LEN)
        {
            rls->filled++;
        }
        /* filled > nk + 1: e(k-nk-1), u(k-1) and u(k-2) are all from this stream. */
        /* started latches, so the index wrapping after 2^32 samples (497 days) cannot pause it. */
        rls->started = rls->started || (rls->k >= rls->cfg.start_sample);
        bool ready = (rls->filled >= (rls->cfg.nk + 2U)) && rls->started;
        if (ready)
        {
#if TVID_WITH_RLS_UD
            if (rls->cfg.form == TVID_RLS_FORM_UD)
            {
                /* false when the UD update was not kept (ud_resets): theta not updated */
                ready = tvid_rls_ud_update(rls, u);
            }
            else
#endif
            {
                update(rls, u);
            }
        }
        rls->u_prev[1] = rls->u_prev[0];
        rls->u_prev[0] = u;
        rls->k++;
        rls->last_updated = ready;
    }
    if ((status != TVID_OK) && (status != TVID_ERR_ARGUMENT))
    {
        rls->rejected++;
    }
    return status;
}

bool tvid_rls_estimating(const tvid_rls_t *rls)
{
    return (rls != NULL) && rls->last_updated;
}

/* Exact symmetry, finiteness, trace cap and positive definiteness of P. */
static bool covariance_ok(const tvid_rls_t *rls)
{
    bool ok = true;
    tvid_real_t trace = TVID_R(0.0);
    for (uint32_t i = 0U; i < N; i++)
    {
        ok = ok && tvid_finite(rls->theta[i]);
        for (uint32_t j = 0U; j < N; j++)
        {
            ok = ok && tvid_finite(rls->p[i][j]);
            /* Exact symmetry is required; compare bit patterns through equality. */
            ok = ok && !((rls->p[i][j] < rls->p[j][i]) || (rls->p[i][j] > rls->p[j][i]));
        }
        trace += rls->p[i][i];
    }
    ok = ok && (trace <= (rls->cfg.trace_max * (TVID_R(1.0) + (TVID_R(16.0) * TVID_EPS))));
    /* Cholesky of the 4x4: every pivot must be positive. */
    tvid_real_t l[N][N] = {{TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0)},
                           {TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0)},
                           {TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0)},
                           {TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0)}};
    for (uint32_t j = 0U; ok && (j < N); j++)
    {
        tvid_real_t d = rls->p[j][j];
        for (uint32_t m = 0U; m < j; m++)
        {
            d -= l[j][m] * l[j][m];
        }
        ok = ok && (d > TVID_R(0.0));
        if (ok)
        {
            l[j][j] = TVID_SQRT(d);
            for (uint32_t i = j + 1U; i < N; i++)
            {
                tvid_real_t s = rls->p[i][j];
                for (uint32_t m = 0U; m < j; m++)
                {
                    s -= l[i][m] * l[j][m];
                }
                l[i][j] = s / l[j][j];
            }
        }
    }
    return ok;
}

tvid_status_t tvid_rls_check(const tvid_rls_t *rls)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (rls != NULL)
    {
        const bool cov = (rls->cfg.form == TVID_RLS_FORM_UD) ? tvid_rls_ud_factors_ok(rls) : covariance_ok(rls);
        const bool ok = cov && (rls->e_head < TVID_RLS_DELAY_LEN) &&
                        (rls->filled <= TVID_RLS_DELAY_LEN) && (rls->started || (rls->updates == 0U));
        status = ok ? TVID_OK : TVID_ERR_INVARIANT;
    }
    return status;
}
