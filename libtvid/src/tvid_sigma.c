/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_sigma.h"

#include "tvid_math.h"

/* Forward-difference step as a fraction of each coordinate's scale: near sqrt(eps) would
 * be optimal for an exact function, but tvid_d2c() rounds 1 + a1 + a2 to about eps/|1 + a1
 * + a2| relative, so float needs a coarser step (truncation 0.8 %, rounding 0.1 %). */
#if TVID_REAL_FLOAT
#define SIGMA_FD_FRACTION TVID_R(0.0078125)
#else
#define SIGMA_FD_FRACTION TVID_R(9.5367431640625e-07)
#endif

void tvid_sigma_config_default(tvid_sigma_config_t *cfg)
{
    if (cfg != NULL)
    {
        cfg->enabled = false;
        cfg->watch = TVID_SIGMA_WATCH_DEFAULT;
        for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
        {
            cfg->level[i] = TVID_R(0.2);
        }
    }
}

tvid_status_t tvid_sigma_config_check(const tvid_sigma_config_t *cfg)
{
    bool ok = cfg != NULL;
    if (ok && cfg->enabled)
    {
        ok = (cfg->watch & ~TVID_SIGMA_WATCH_ALL) == 0U;
        for (uint32_t i = 0U; ok && (i < TVID_PARAM_COUNT); i++)
        {
            ok = tvid_finite(cfg->level[i]) && (cfg->level[i] > TVID_R(0.0));
        }
    }
    return ok ? TVID_OK : TVID_ERR_ARGUMENT;
}

void tvid_sigma_reset(tvid_sigma_t *s, const tvid_rls_t *rls)
{
    if ((s != NULL) && (rls != NULL))
    {
        s->lambda = rls->cfg.lambda;
        s->v = TVID_R(0.0);
        s->w1 = TVID_R(0.0);
        s->w2 = TVID_R(0.0);
        (void)tvid_rls_regressor(rls, s->phi);
        for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
        {
            s->theta_prior[i] = rls->theta[i];
        }
    }
}

static tvid_real_t residual(const tvid_real_t phi[TVID_RLS_NPARAM], const tvid_real_t theta[TVID_RLS_NPARAM],
                            tvid_real_t u)
{
    return u - (((phi[0] * theta[0]) + (phi[1] * theta[1])) + ((phi[2] * theta[2]) + (phi[3] * theta[3])));
}

void tvid_sigma_observe(tvid_sigma_t *s, const tvid_rls_t *rls, tvid_real_t u)
{
    /* s->phi: the regressor of the update just made, taken from rls after the sample before it
     * (tvid_rls_regressor()). eps epost = eps^2 lambda / (lambda + phi' P phi) >= 0 in exact arithmetic. */
    const tvid_real_t r = residual(s->phi, s->theta_prior, u) * residual(s->phi, rls->theta, u);
    s->v = (s->lambda * s->v) + ((r > TVID_R(0.0)) ? r : TVID_R(0.0));
    s->w1 = (s->lambda * s->w1) + TVID_R(1.0);
    s->w2 = ((s->lambda * s->lambda) * s->w2) + TVID_R(1.0);
    if (!tvid_finite(s->v))
    {
        /* an absurd residual would otherwise poison V for good (lambda inf = inf) */
        s->v = TVID_R(0.0);
        s->w1 = TVID_R(0.0);
        s->w2 = TVID_R(0.0);
    }
}

tvid_status_t tvid_sigma_scale(const tvid_sigma_t *s, tvid_real_t *c)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((s != NULL) && (c != NULL))
    {
        const tvid_real_t w11 = s->w1 * s->w1;
        *c = TVID_R(0.0);
        status = TVID_ERR_RANGE;
        /* N_eff = W1^2/W2 >= 5, written without the division; W2 >= 1 after one sample */
        if ((s->w2 > TVID_R(0.0)) && (w11 >= (TVID_R(5.0) * s->w2)))
        {
            *c = (s->v * s->w2) / (w11 - (TVID_R(4.0) * s->w2));
            status = TVID_OK;
        }
    }
    return status;
}

static tvid_real_t param_of(const tvid_d2c_t *d, uint32_t i)
{
    tvid_real_t v = d->omega;
    if (i == (uint32_t)TVID_PARAM_KE)
    {
        v = d->ke;
    }
    else if (i == (uint32_t)TVID_PARAM_KEDOT)
    {
        v = d->kedot;
    }
    else if (i == (uint32_t)TVID_PARAM_ZETA)
    {
        v = d->zeta;
    }
    else
    {
        /* omega */
    }
    return v;
}

/* The tvid_param_t rows that d holds: Ke, Kedot with the gains, zeta, omega with the pair. */
static uint8_t rows_of(const tvid_d2c_t *d)
{
    uint8_t rows = 0U;
    if ((d->valid & TVID_D2C_VALID_GAINS) != 0U)
    {
        rows |= (uint8_t)((1U << (uint32_t)TVID_PARAM_KE) | (1U << (uint32_t)TVID_PARAM_KEDOT));
    }
    if ((d->valid & TVID_D2C_VALID_NM) != 0U)
    {
        rows |= (uint8_t)((1U << (uint32_t)TVID_PARAM_ZETA) | (1U << (uint32_t)TVID_PARAM_OMEGA));
    }
    return rows;
}

/* Column j of the Jacobian: theta_j moved by h; @return @p rows without those the probe lost. */
static uint8_t jacobian_column(const tvid_real_t theta[TVID_RLS_NPARAM], tvid_real_t t_s, const tvid_d2c_t *at,
                               uint32_t j, tvid_real_t h, tvid_real_t jac[TVID_PARAM_COUNT][TVID_RLS_NPARAM],
                               tvid_real_t probe_theta[TVID_RLS_NPARAM], tvid_d2c_t *probe, uint8_t rows)
{
    for (uint32_t m = 0U; m < TVID_RLS_NPARAM; m++)
    {
        probe_theta[m] = theta[m];
    }
    probe_theta[j] = theta[j] + h;
    const tvid_real_t step = probe_theta[j] - theta[j]; /* the step actually taken, exactly */
    (void)tvid_d2c(probe_theta, t_s, probe);
    uint8_t out = rows & rows_of(probe);
    for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
    {
        const tvid_real_t d = (param_of(probe, i) - param_of(at, i)) / step;
        jac[i][j] = d;
        if (!tvid_finite(d))
        {
            out &= (uint8_t)~(1U << i);
        }
    }
    return out;
}

uint8_t tvid_sigma_jacobian(const tvid_real_t theta[TVID_RLS_NPARAM], tvid_real_t t_s, const tvid_d2c_t *at,
                            tvid_real_t jac[TVID_PARAM_COUNT][TVID_RLS_NPARAM],
                            tvid_real_t probe_theta[TVID_RLS_NPARAM], tvid_d2c_t *probe)
{
    uint8_t rows = 0U;
    if ((theta != NULL) && (at != NULL) && (jac != NULL) && (probe_theta != NULL) && (probe != NULL) &&
        (t_s > TVID_R(0.0)))
    {
        const tvid_real_t dc = (TVID_R(1.0) + theta[0]) + theta[1];
        const tvid_real_t scale_a = SIGMA_FD_FRACTION * (TVID_FABS(dc) + TVID_EPS);
        const tvid_real_t h_a = (dc < TVID_R(0.0)) ? -scale_a : scale_a; /* away from an integrator */
        const tvid_real_t h_b = SIGMA_FD_FRACTION * ((TVID_FABS(theta[2]) + TVID_FABS(theta[3])) + TVID_EPS);
        rows = rows_of(at);
        for (uint32_t j = 0U; j < TVID_RLS_NPARAM; j++)
        {
            rows = jacobian_column(theta, t_s, at, j, (j < 2U) ? h_a : h_b, jac, probe_theta, probe, rows);
        }
        for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
        {
            const bool keep = (rows & (1U << i)) != 0U;
            for (uint32_t j = 0U; j < TVID_RLS_NPARAM; j++)
            {
                jac[i][j] = keep ? jac[i][j] : TVID_R(0.0); /* invalid rows are 0 */
            }
        }
    }
    return rows;
}

uint8_t tvid_sigma_map(const tvid_sigma_t *s, tvid_real_t c, uint8_t rows, tvid_real_t sigma[TVID_PARAM_COUNT])
{
    const tvid_real_t (*const p)[TVID_RLS_NPARAM] = s->p;
    const tvid_real_t (*const jac)[TVID_RLS_NPARAM] = s->jac;
    uint8_t ok = 0U;
    for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
    {
        sigma[i] = TVID_R(0.0);
        if ((rows & (1U << i)) != 0U)
        {
            tvid_real_t q = TVID_R(0.0);
            for (uint32_t j = 0U; j < TVID_RLS_NPARAM; j++)
            {
                const tvid_real_t t = ((p[j][0] * jac[i][0]) + (p[j][1] * jac[i][1])) +
                                      ((p[j][2] * jac[i][2]) + (p[j][3] * jac[i][3]));
                q += jac[i][j] * t;
            }
            q *= c;
            if (tvid_finite(q) && (q >= TVID_R(0.0)))
            {
                sigma[i] = TVID_SQRT(q);
                ok |= (uint8_t)(1U << i);
            }
        }
    }
    return ok;
}

/* The rule of tvid_sigma_within(), for arguments known good. */
static bool within(const tvid_real_t sigma[TVID_PARAM_COUNT], uint8_t valid, const tvid_d2c_t *params, uint32_t param,
                   tvid_real_t rel)
{
    return ((valid & (1U << param)) != 0U) && (sigma[param] <= (rel * TVID_FABS(param_of(params, param))));
}

bool tvid_sigma_within(const tvid_real_t sigma[TVID_PARAM_COUNT], uint8_t valid, const tvid_d2c_t *params,
                       uint32_t param, tvid_real_t rel)
{
    return (sigma != NULL) && (params != NULL) && (param < TVID_PARAM_COUNT) && within(sigma, valid, params, param, rel);
}

uint8_t tvid_sigma_step(tvid_sigma_t *s, const tvid_sigma_config_t *cfg, const tvid_rls_t *rls, bool accepted,
                        const tvid_real_t theta[TVID_RLS_NPARAM], tvid_real_t t_s, const tvid_d2c_t *params,
                        tvid_real_t sigma[TVID_PARAM_COUNT], bool *converging)
{
    uint8_t ok = 0U;
    if ((s != NULL) && (cfg != NULL) && (rls != NULL) && (theta != NULL) && (params != NULL) && (sigma != NULL) &&
        (converging != NULL))
    {
        const bool estimating = accepted && tvid_rls_estimating(rls);
        uint8_t rows = 0U;
        tvid_real_t c = TVID_R(0.0);
        if (accepted)
        {
            /* The next update's regressor, parked in the probe's scratch while the residual uses
             * the current one (s->phi); its first entry is -u(k), the stick just taken. */
            (void)tvid_rls_regressor(rls, s->probe_theta);
            if (estimating)
            {
                tvid_sigma_observe(s, rls, -s->probe_theta[0]);
            }
            for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
            {
                s->phi[i] = s->probe_theta[i]; /* kept before the Jacobian's probes overwrite it */
                s->theta_prior[i] = rls->theta[i];
            }
        }
        if (estimating && (tvid_sigma_scale(s, &c) == TVID_OK))
        {
            rows = tvid_sigma_jacobian(theta, t_s, params, s->jac, s->probe_theta, &s->probe);
        }
        if (rows != 0U)
        {
            (void)tvid_rls_covariance(rls, s->p);
        }
        ok = tvid_sigma_map(s, c, rows, sigma); /* rows 0: only writes the zeros */
        bool conv = false;
        for (uint32_t i = 0U; (!conv) && (i < TVID_PARAM_COUNT); i++)
        {
            /* a watched sigma missing, or above its level */
            conv = ((cfg->watch & (1U << i)) != 0U) && !within(sigma, ok, params, i, cfg->level[i]);
        }
        *converging = conv;
    }
    return ok;
}

bool tvid_sigma_gate_open(tvid_param_t param, tvid_real_t gate, const tvid_d2c_t *params,
                          const tvid_real_t sigma[TVID_PARAM_COUNT], uint8_t sigma_valid)
{
    const uint32_t p = (uint32_t)param;
    bool open = !(gate > TVID_R(0.0)); /* the gate off: open whatever the rest */
    if ((!open) && (params != NULL) && (sigma != NULL) && (p <= (uint32_t)TVID_PARAM_TL))
    {
        open = (p == (uint32_t)TVID_PARAM_TL)
                   ? (within(sigma, sigma_valid, params, (uint32_t)TVID_PARAM_KE, gate) &&
                      within(sigma, sigma_valid, params, (uint32_t)TVID_PARAM_KEDOT, gate))
                   : within(sigma, sigma_valid, params, p, gate);
    }
    return open;
}
