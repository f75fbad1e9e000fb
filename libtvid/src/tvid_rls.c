/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_rls.h"

#include "tvid_math.h"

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
        cfg->trace_max = TVID_R(4.0e4);
        cfg->input_limit = TVID_R(1.0e4);
        cfg->nk = 28U;
        cfg->start_sample = 300U;
    }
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
    ok = ok && (cfg->p0 > TVID_R(0.0)) && (cfg->trace_max >= (TVID_R(4.0) * cfg->p0));
    ok = ok && (cfg->input_limit > TVID_R(0.0));
    ok = ok && (cfg->nk >= 1U) && (cfg->nk <= (uint32_t)TVID_NK_MAX);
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

/* e(k - lag) from the ring; lag <= nk + 1 < TVID_RLS_DELAY_LEN. e_head points
 * at the slot that e(k) was just written to. */
static tvid_real_t delayed_e(const tvid_rls_t *rls, uint32_t lag)
{
    uint32_t idx = (rls->e_head + TVID_RLS_DELAY_LEN) - lag;
    if (idx >= TVID_RLS_DELAY_LEN)
    {
        idx -= TVID_RLS_DELAY_LEN;
    }
    return rls->e_line[idx];
}

static void update(tvid_rls_t *rls, tvid_real_t u)
{
    tvid_real_t phi[N];
    tvid_real_t v[N]; /* P phi, equal to (phi' P)' because P is symmetric */
    phi[0] = -rls->u_prev[0];
    phi[1] = -rls->u_prev[1];
    phi[2] = delayed_e(rls, rls->cfg.nk);
    phi[3] = delayed_e(rls, rls->cfg.nk + 1U);

    tvid_real_t denom = rls->cfg.lambda;
    tvid_real_t pred = TVID_R(0.0);
    tvid_real_t trace = TVID_R(0.0);
    tvid_real_t vv = TVID_R(0.0);
    for (uint32_t i = 0U; i < N; i++)
    {
        tvid_real_t acc = TVID_R(0.0);
        for (uint32_t j = 0U; j < N; j++)
        {
            acc += rls->p[i][j] * phi[j];
        }
        v[i] = acc;
        denom += phi[i] * acc;
        pred += phi[i] * rls->theta[i];
        trace += rls->p[i][i];
        vv += acc * acc;
    }
    /* denom >= lambda > 0: P is positive definite, so no division by zero. */
    const tvid_real_t inv = TVID_R(1.0) / denom;
    const tvid_real_t err = u - pred;
    /* Windup guard, decided before P is touched: trace(P - v v'/denom) = trace(P) - v'v/denom;
     * forget only while the forgotten P stays under the cap. */
    tvid_real_t scale = rls->inv_lambda;
    if (((trace - (vv * inv)) * scale) > rls->cfg.trace_max)
    {
        scale = TVID_R(1.0);
        rls->windup_holds++;
    }
    /* One triangle of (P - K v') scale, mirrored: exact symmetry by construction. */
    for (uint32_t i = 0U; i < N; i++)
    {
        const tvid_real_t ki = v[i] * inv;
        rls->theta[i] += ki * err;
        for (uint32_t j = i; j < N; j++)
        {
            const tvid_real_t x = (rls->p[i][j] - (ki * v[j])) * scale;
            rls->p[i][j] = x;
            rls->p[j][i] = x;
        }
    }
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
        const bool ready = (rls->filled >= (rls->cfg.nk + 2U)) && rls->started;
        if (ready)
        {
            update(rls, u);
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
        const bool ok = covariance_ok(rls) && (rls->e_head < TVID_RLS_DELAY_LEN) &&
                        (rls->filled <= TVID_RLS_DELAY_LEN) && (rls->started || (rls->updates == 0U));
        status = ok ? TVID_OK : TVID_ERR_INVARIANT;
    }
    return status;
}
