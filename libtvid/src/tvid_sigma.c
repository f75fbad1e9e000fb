/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_sigma.h"

#include "tvid_math.h"
#include "tvid_pipeline_impl.h"
#include "tvid_rls_ud.h"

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
        s->u2 = rls->u_prev[1];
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
    /* The regressor of the update just made, from after it: u(k-1) moved to u_prev[1], u(k-2)
     * was kept in u2, e(k) sits at e_head. */
    s->phi[0] = -rls->u_prev[1];
    s->phi[1] = -s->u2;
    s->phi[2] = tvid_rls_delayed_e(rls, rls->cfg.nk);
    s->phi[3] = tvid_rls_delayed_e(rls, rls->cfg.nk + 1U);
    /* eps epost = eps^2 lambda / (lambda + phi' P phi) >= 0 in exact arithmetic. */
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

/* One sample of the pipeline, after the step whose tvid_rls_step() took stick u: when estimating
 * (theta updated) observe the residual, then map P through the Jacobian at theta (the estimate
 * the retrieval saw, params its tvid_d2c()) into sigma; set converging as tvid_sigma.h says; when
 * accepted keep theta and u(k-1) for the next sample (a rejected sample leaves s untouched).
 * Returns the TVID_PARAM bits whose sigma is valid (0 when not estimating, before N_eff reaches
 * 5, or for a parameter the retrieval did not give). Static, with one caller: inlined, so the
 * bus node's deepest call chain (tvid_pipeline_sigma() > ... > tvid_d2c) carries no frame of
 * its own nor its eleven arguments (the 512 B budget, make target-cost). */
static uint8_t sigma_step(tvid_sigma_t *s, const tvid_sigma_config_t *cfg, const tvid_rls_t *rls, tvid_real_t u,
                          bool accepted, bool estimating, const tvid_real_t theta[TVID_RLS_NPARAM], tvid_real_t t_s,
                          const tvid_d2c_t *params, tvid_real_t sigma[TVID_PARAM_COUNT], bool *converging)
{
    uint8_t ok = 0U;
    uint8_t rows = 0U;
    tvid_real_t c = TVID_R(0.0);
    if (estimating)
    {
        tvid_sigma_observe(s, rls, u);
        if (tvid_sigma_scale(s, &c) == TVID_OK)
        {
            rows = tvid_sigma_jacobian(theta, t_s, params, s->jac, s->probe_theta, &s->probe);
        }
    }
    if (rows != 0U)
    {
        (void)tvid_rls_covariance(rls, s->p);
    }
    ok = tvid_sigma_map(s, c, rows, sigma); /* rows 0: only writes the zeros */
    bool conv = (cfg->watch & ~(uint32_t)ok) != 0U; /* a watched sigma missing */
    for (uint32_t i = 0U; (!conv) && (i < TVID_PARAM_COUNT); i++)
    {
        conv = ((cfg->watch & (1U << i)) != 0U) && (sigma[i] > (cfg->level[i] * TVID_FABS(param_of(params, i))));
    }
    *converging = conv;
    if (accepted)
    {
        /* what the next update's residuals need (a rejected sample changes nothing) */
        s->u2 = rls->u_prev[1];
        for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
        {
            s->theta_prior[i] = rls->theta[i];
        }
    }
    return ok;
}

/* The parameter's sigma is valid and within gate |p|. */
static bool gate_within(const tvid_d2c_t *params, const tvid_real_t *sigma, uint8_t sigma_valid, uint32_t param,
                        tvid_real_t gate)
{
    return ((sigma_valid & (1U << param)) != 0U) && (sigma[param] <= (gate * TVID_FABS(param_of(params, param))));
}

/* The gate rule (tvid_sigma_gate_open()), for a known parameter and non-null pointers: the
 * pipeline's gates call it directly (inlined into their loop), the public function after its checks. */
static bool gate_rule(uint32_t param, tvid_real_t gate, const tvid_d2c_t *params, const tvid_real_t *sigma,
                      uint8_t sigma_valid)
{
    bool open = true;
    if (gate > TVID_R(0.0))
    {
        open = (param == (uint32_t)TVID_PARAM_TL)
                   ? (gate_within(params, sigma, sigma_valid, (uint32_t)TVID_PARAM_KE, gate) &&
                      gate_within(params, sigma, sigma_valid, (uint32_t)TVID_PARAM_KEDOT, gate))
                   : gate_within(params, sigma, sigma_valid, param, gate);
    }
    return open;
}

bool tvid_sigma_gate_open(tvid_param_t param, tvid_real_t gate, const tvid_d2c_t *params,
                          const tvid_real_t sigma[TVID_PARAM_COUNT], uint8_t sigma_valid)
{
    const uint32_t p = (uint32_t)param;
    bool open = !(gate > TVID_R(0.0)); /* the gate off: open whatever the rest */
    if ((!open) && (params != NULL) && (sigma != NULL) && (p <= (uint32_t)TVID_PARAM_TL))
    {
        open = gate_rule(p, gate, params, sigma, sigma_valid);
    }
    return open;
}

uint32_t tvid_pipeline_sigma(tvid_pipeline_t *pl, tvid_status_t status, tvid_pipeline_output_t *o)
{
    /* u(k) only matters to an accepted sample, and tvid_rls_step() has just stored it */
    const tvid_real_t u = pl->rls.u_prev[0];
    o->sigma_valid = sigma_step(&pl->sig, &pl->cfg.sigma, &pl->rls, u, status == TVID_OK, o->estimating, o->theta,
                                pl->cfg.t_s, &o->params, o->sigma, &o->converging);
    uint32_t gated = 0U;
    for (uint32_t i = 0U; i < pl->cfg.n_detectors; i++)
    {
        const bool open =
            gate_rule((uint32_t)pl->cfg.det_param[i], pl->cfg.det_gate[i], &o->params, o->sigma, o->sigma_valid);
        gated |= open ? 0U : (1U << i);
    }
    return gated;
}
