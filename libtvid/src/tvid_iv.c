/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_iv.h"

#include "tvid_math.h"

#define NP TVID_IV_NPARAM
#define NC TVID_IV_NCE
#define LEN TVID_IV_DELAY_LEN

/* Fixed constants of the algorithm (tests/python/iv_oracle.py states them too, and test_iv.py
 * holds this step to it). */
#define IV_RMS_POLE TVID_R(0.999)    /* running mean squares: 1000 samples = 10 s */
#define IV_GUARD_FLOOR TVID_R(1.0e-3) /* absolute floor of the auxiliary-loop bounds */
#define IV_DEGENERATE_TOL TVID_R(1.0e-6)
#define IV_CE_TRACE_CAP TVID_R(3.0)  /* trace(Pce) <= 3 p0_ce */
#define IV_RESET_FACTOR TVID_R(10.0) /* max |P_ij| > 10 p_max restarts the IV */
#define IV_BOOST_GATE2 TVID_R(1.0e-4) /* boost while the CE one-step error^2 > 1e-4 mean(dy^2) */
#define IV_BOOST_FROM 1000U           /* no boost in the CE model's own start-up (samples) */

static bool iv_config_valid(const tvid_iv_config_t *cfg);
static void pce_restart(tvid_iv_t *iv);

void tvid_iv_config_default(tvid_iv_config_t *cfg)
{
    static const tvid_iv_config_t defaults = {
        TVID_R(0.99609),                                                                  /* lambda */
        {TVID_R(-1.85), TVID_R(0.85), TVID_R(0.08), TVID_R(-0.08)},                       /* theta0 */
        TVID_R(1.0e2),                                                                    /* p0 */
        TVID_R(1.0e6),                                                                    /* p_max */
        TVID_R(1.0e3),                                                                    /* theta_limit */
        TVID_R(1.0e-12),                                                                  /* z_min */
        {TVID_R(-1.91211305), TVID_R(0.92427096), TVID_R(0.04427659), TVID_R(-0.04318238)}, /* theta_aux0 */
        TVID_R(0.995),                                                                    /* lambda_ce */
        TVID_R(1.0e4),                                                                    /* p0_ce */
        {TVID_R(0.9), TVID_R(0.0), TVID_R(0.0)},                                          /* ce0 */
        TVID_R(20.0),                                                                     /* guard */
        TVID_R(0.0),                                                                      /* boost_lambda: off */
        300U,                                                                             /* boost_samples */
        false                                                                             /* hold */
    };
    if (cfg != NULL)
    {
        *cfg = defaults;
    }
}

bool tvid_iv_plausible(const tvid_real_t theta[TVID_IV_NPARAM])
{
    bool ok = false;
    if (theta != NULL)
    {
        const tvid_real_t a1 = theta[0];
        const tvid_real_t a2 = theta[1];
        /* Every comparison is false for NaN, so a non-finite theta is never plausible. */
        ok = (a1 < TVID_R(0.0)) && (a2 > TVID_R(0.0)) && (a2 < TVID_R(0.999)) &&
             ((-a1) < ((TVID_R(1.0) + a2) - TVID_R(1.0e-4))) && ((theta[2] + theta[3]) > TVID_R(0.0));
    }
    return ok;
}

static bool all_finite(const tvid_real_t *x, uint32_t n)
{
    bool ok = true;
    for (uint32_t i = 0U; i < n; i++)
    {
        ok = ok && tvid_finite(x[i]);
    }
    return ok;
}

static bool iv_config_valid(const tvid_iv_config_t *cfg)
{
    bool ok = tvid_finite(cfg->lambda) && tvid_finite(cfg->p0) && tvid_finite(cfg->p_max) &&
              tvid_finite(cfg->theta_limit) && tvid_finite(cfg->z_min) && tvid_finite(cfg->lambda_ce) &&
              tvid_finite(cfg->p0_ce) && tvid_finite(cfg->guard);
    ok = ok && all_finite(cfg->theta0, NP) && all_finite(cfg->theta_aux0, NP) && all_finite(cfg->ce0, NC);
    ok = ok && (cfg->lambda > TVID_R(0.0)) && (cfg->lambda <= TVID_R(1.0));
    ok = ok && (cfg->lambda_ce > TVID_R(0.0)) && (cfg->lambda_ce <= TVID_R(1.0));
    ok = ok && (cfg->p0 > TVID_R(0.0)) && (cfg->p_max >= ((tvid_real_t)NP * cfg->p0)) && (cfg->p0_ce > TVID_R(0.0));
    ok = ok && (cfg->theta_limit > TVID_R(0.0)) && (cfg->z_min >= TVID_R(0.0));
    ok = ok && (cfg->guard > TVID_R(0.0));
    ok = ok && tvid_iv_plausible(cfg->theta_aux0);
    ok = ok && tvid_finite(cfg->boost_lambda) && (cfg->boost_lambda >= TVID_R(0.0)) &&
         (cfg->boost_lambda <= TVID_R(1.0));
    return ok;
}

tvid_status_t tvid_iv_config_check(const tvid_iv_config_t *cfg)
{
    return ((cfg != NULL) && iv_config_valid(cfg)) ? TVID_OK : TVID_ERR_ARGUMENT;
}

tvid_status_t tvid_iv_init(tvid_iv_t *iv, const tvid_iv_config_t *cfg, const tvid_rls_config_t *arx)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((iv != NULL) && (cfg != NULL) && iv_config_valid(cfg) && (tvid_rls_config_check(arx) == TVID_OK))
    {
        iv->cfg = *cfg;
        iv->nk = arx->nk;
        iv->start_sample = arx->start_sample;
        iv->input_limit = arx->input_limit;
        iv->inv_lambda = TVID_R(1.0) / cfg->lambda;
        iv->inv_lambda_ce = TVID_R(1.0) / cfg->lambda_ce;
        iv->inv_boost_ab = iv->inv_lambda;
        iv->inv_boost_b = iv->inv_lambda;
        if (cfg->boost_lambda > TVID_R(0.0))
        {
            iv->inv_boost_ab = TVID_R(1.0) / TVID_SQRT(cfg->lambda * cfg->boost_lambda);
            iv->inv_boost_b = TVID_R(1.0) / cfg->boost_lambda;
        }
        iv->rejected = 0U;
        tvid_iv_reset(iv);
        status = TVID_OK;
    }
    return status;
}

static void restart_theta(tvid_iv_t *iv, const tvid_real_t theta[NP])
{
    const tvid_real_t lim = iv->cfg.theta_limit;
    for (uint32_t i = 0U; i < NP; i++)
    {
        /* clamped to +-theta_limit: a fallback (or theta0) beyond it must not restart the IV
         * into a state its own invariant refuses (fuzz_pipeline found an ARX theta of 5e3) */
        tvid_real_t v = theta[i];
        if (v > lim)
        {
            v = lim;
        }
        else if (v < -lim)
        {
            v = -lim;
        }
        else
        {
            /* within the limit: as it is */
        }
        iv->theta[i] = v;
        for (uint32_t j = 0U; j < NP; j++)
        {
            iv->p[i][j] = (i == j) ? iv->cfg.p0 : TVID_R(0.0);
        }
    }
    iv->p_norm = (tvid_real_t)NP * iv->cfg.p0;
}

/* The auxiliary loop from rest: eh, uh, yh all zero. */
static void aux_rest(tvid_iv_t *iv)
{
    for (uint32_t i = 0U; i < LEN; i++)
    {
        iv->eh_line[i] = TVID_R(0.0);
    }
    iv->uh_prev[0] = TVID_R(0.0);
    iv->uh_prev[1] = TVID_R(0.0);
    iv->yh_prev[0] = TVID_R(0.0);
    iv->yh_prev[1] = TVID_R(0.0);
}

void tvid_iv_reset(tvid_iv_t *iv)
{
    if (iv != NULL)
    {
        restart_theta(iv, iv->cfg.theta0);
        for (uint32_t i = 0U; i < NP; i++)
        {
            iv->aux[i] = iv->cfg.theta_aux0[i];
        }
        for (uint32_t i = 0U; i < NC; i++)
        {
            iv->ce[i] = iv->cfg.ce0[i];
        }
        pce_restart(iv);
        for (uint32_t i = 0U; i < LEN; i++)
        {
            iv->e_line[i] = TVID_R(0.0);
        }
        aux_rest(iv);
        iv->u_prev[0] = TVID_R(0.0);
        iv->u_prev[1] = TVID_R(0.0);
        iv->y_prev[0] = TVID_R(0.0);
        iv->y_prev[1] = TVID_R(0.0);
        iv->ms_e = TVID_R(0.0);
        iv->ms_u = TVID_R(0.0);
        iv->head = 0U;
        iv->filled = 0U;
        iv->k = 0U;
        iv->updates = 0U;
        iv->degenerate = 0U;
        iv->resets = 0U;
        iv->holds = 0U;
        iv->aux_restarts = 0U;
        iv->ce_resets = 0U;
        iv->last_event = TVID_IV_IDLE;
        iv->started = false;
        iv->ms_dy = TVID_R(0.0);
        iv->boost_left = 0U;
        iv->boosted = 0U;
        iv->held = 0U;
        iv->aux_estimated = false;
    }
}

void tvid_iv_flush(tvid_iv_t *iv)
{
    if (iv != NULL)
    {
        aux_rest(iv);
        iv->filled = 0U;
    }
}

/* x(k - lag) of a ring whose sample k sits at iv->head; lag < LEN. */
static tvid_real_t lagged(const tvid_iv_t *iv, const tvid_real_t *line, uint32_t lag)
{
    return line[tvid_ring_wrap((iv->head + LEN) - lag, LEN)];
}

/* Pce positive definite and finite: its leading principal minors are positive (Sylvester), no
 * division; every comparison is false for NaN, and an infinite entry makes a minor NaN or Inf. */
static bool pce_positive_definite(const tvid_iv_t *iv)
{
    const tvid_real_t(*const m)[NC] = iv->pce;
    const tvid_real_t c00 = (m[1][1] * m[2][2]) - (m[1][2] * m[2][1]);
    const tvid_real_t c01 = (m[1][0] * m[2][2]) - (m[1][2] * m[2][0]);
    const tvid_real_t c02 = (m[1][0] * m[2][1]) - (m[1][1] * m[2][0]);
    const tvid_real_t minor2 = (m[0][0] * m[1][1]) - (m[0][1] * m[1][0]);
    const tvid_real_t minor3 = ((m[0][0] * c00) - (m[0][1] * c01)) + (m[0][2] * c02);
    return (m[0][0] > TVID_R(0.0)) && (minor2 > TVID_R(0.0)) && (minor3 > TVID_R(0.0)) &&
           tvid_finite(m[0][0]) && tvid_finite(minor2) && tvid_finite(minor3);
}

static void pce_restart(tvid_iv_t *iv)
{
    for (uint32_t i = 0U; i < NC; i++)
    {
        for (uint32_t j = 0U; j < NC; j++)
        {
            iv->pce[i][j] = (i == j) ? iv->cfg.p0_ce : TVID_R(0.0);
        }
    }
}

/* The CE identification, dy(k) = E dy(k-1) + d1 u(k-1) + d2 u(k-2), one RLS step on the
 * upper triangle of Pce (mirrored: exactly symmetric), windup rule of tvid_rls. Written out
 * (no loops): it runs every sample. */
static void ce_update(tvid_iv_t *iv, tvid_real_t y)
{
    tvid_real_t(*const m)[NC] = iv->pce; /* read through m, written through iv->pce (cppcheck) */
    tvid_real_t *const c = iv->ce;
    const tvid_real_t f0 = iv->y_prev[0] - iv->y_prev[1];
    const tvid_real_t f1 = iv->u_prev[0];
    const tvid_real_t f2 = iv->u_prev[1];
    const tvid_real_t v0 = ((m[0][0] * f0) + (m[0][1] * f1)) + (m[0][2] * f2);
    const tvid_real_t v1 = ((m[0][1] * f0) + (m[1][1] * f1)) + (m[1][2] * f2);
    const tvid_real_t v2 = ((m[0][2] * f0) + (m[1][2] * f1)) + (m[2][2] * f2);
    const tvid_real_t den = iv->cfg.lambda_ce + (((f0 * v0) + (f1 * v1)) + (f2 * v2));
    const tvid_real_t err = (y - iv->y_prev[0]) - (((f0 * c[0]) + (f1 * c[1])) + (f2 * c[2]));
    const tvid_real_t trace = (m[0][0] + m[1][1]) + m[2][2];
    const tvid_real_t scale = (trace < (IV_CE_TRACE_CAP * iv->cfg.p0_ce)) ? iv->inv_lambda_ce : TVID_R(1.0);
    const tvid_real_t inv = TVID_R(1.0) / den; /* den >= lambda_ce > 0: Pce is positive definite */
    const tvid_real_t g0 = v0 * inv;
    const tvid_real_t g1 = v1 * inv;
    const tvid_real_t g2 = v2 * inv;
    c[0] += g0 * err;
    c[1] += g1 * err;
    c[2] += g2 * err;
    const tvid_real_t n00 = (m[0][0] - (g0 * v0)) * scale;
    const tvid_real_t n01 = (m[0][1] - (g0 * v1)) * scale;
    const tvid_real_t n02 = (m[0][2] - (g0 * v2)) * scale;
    const tvid_real_t n11 = (m[1][1] - (g1 * v1)) * scale;
    const tvid_real_t n12 = (m[1][2] - (g1 * v2)) * scale;
    const tvid_real_t n22 = (m[2][2] - (g2 * v2)) * scale;
    if (iv->cfg.boost_lambda > TVID_R(0.0)) /* tracking option: the vehicle is changing */
    {
        iv->ms_dy = (IV_RMS_POLE * iv->ms_dy) + ((TVID_R(1.0) - IV_RMS_POLE) * (f0 * f0));
        if ((iv->k >= IV_BOOST_FROM) && ((err * err) > (IV_BOOST_GATE2 * iv->ms_dy)))
        {
            iv->boost_left = iv->cfg.boost_samples;
        }
    }
    iv->pce[0][0] = n00;
    iv->pce[0][1] = n01;
    iv->pce[1][0] = n01;
    iv->pce[0][2] = n02;
    iv->pce[2][0] = n02;
    iv->pce[1][1] = n11;
    iv->pce[1][2] = n12;
    iv->pce[2][1] = n12;
    iv->pce[2][2] = n22;
    /* Rounding can take Pce out of the positive-definite cone (float, inputs near the limit):
     * restart its covariance, and (E d1 d2) too should they have gone non-finite. */
    if (!pce_positive_definite(iv))
    {
        pce_restart(iv);
        iv->ce_resets++;
    }
    if (!(tvid_finite(c[0]) && tvid_finite(c[1]) && tvid_finite(c[2])))
    {
        c[0] = iv->cfg.ce0[0];
        c[1] = iv->cfg.ce0[1];
        c[2] = iv->cfg.ce0[2];
    }
}

/* One auxiliary-loop sample: writes eh(k) at head, returns nothing; uh, yh shifted by the caller.
 * *uh_k and *yh_k receive uh(k), yh(k). */
static void aux_step(tvid_iv_t *iv, tvid_real_t ft, tvid_real_t *uh_k, tvid_real_t *yh_k)
{
    const tvid_real_t *const a = iv->aux;
    tvid_real_t yh = (iv->yh_prev[0] + (iv->ce[0] * (iv->yh_prev[0] - iv->yh_prev[1]))) +
                     ((iv->ce[1] * iv->uh_prev[0]) + (iv->ce[2] * iv->uh_prev[1]));
    tvid_real_t eh = ft - yh;
    tvid_real_t uh = ((-(a[0] * iv->uh_prev[0])) - (a[1] * iv->uh_prev[1])) +
                     ((a[2] * lagged(iv, iv->eh_line, iv->nk)) +
                      (a[3] * lagged(iv, iv->eh_line, iv->nk + 1U)));
    /* |uh| <= guard RMS(u) + floor and |eh| <= max(guard RMS(e) + floor, 2 |ft| + floor),
     * without square roots: x <= g sqrt(ms) + floor  <=>  x - floor <= 0 or (x - floor)^2 <= g^2 ms.
     * Written so that a NaN fails the test too. */
    const tvid_real_t g2 = iv->cfg.guard * iv->cfg.guard;
    const tvid_real_t xu = TVID_FABS(uh) - IV_GUARD_FLOOR;
    const tvid_real_t xe = TVID_FABS(eh) - IV_GUARD_FLOOR;
    const bool u_ok = (xu <= TVID_R(0.0)) || ((xu * xu) <= (g2 * iv->ms_u));
    const bool e_ok = (xe <= (TVID_R(2.0) * TVID_FABS(ft))) || ((xe * xe) <= (g2 * iv->ms_e));
    if (!(u_ok && e_ok))
    {
        aux_rest(iv);
        yh = TVID_R(0.0);
        uh = TVID_R(0.0);
        eh = ft;
        iv->aux_restarts++;
    }
    iv->eh_line[iv->head] = eh;
    *uh_k = uh;
    *yh_k = yh;
}

/* Row i of P: (row - g_i fp) scale, in place (columns 0, 1 by scale_a, 2, 3 by scale_b: the
 * boost's per-parameter forgetting); returns norm + sum |new entries| (a non-finite entry makes
 * the sum non-finite, so one test covers all 16). */
static inline tvid_real_t p_row_update(tvid_real_t row[NP], tvid_real_t gi, const tvid_real_t fp[NP],
                                       tvid_real_t scale_a, tvid_real_t scale_b, tvid_real_t norm)
{
    const tvid_real_t r0 = (row[0] - (gi * fp[0])) * scale_a;
    const tvid_real_t r1 = (row[1] - (gi * fp[1])) * scale_a;
    const tvid_real_t r2 = (row[2] - (gi * fp[2])) * scale_b;
    const tvid_real_t r3 = (row[3] - (gi * fp[3])) * scale_b;
    row[0] = r0;
    row[1] = r1;
    row[2] = r2;
    row[3] = r3;
    return norm + ((TVID_FABS(r0) + TVID_FABS(r1)) + (TVID_FABS(r2) + TVID_FABS(r3)));
}

static inline tvid_real_t dot4(const tvid_real_t a[NP], const tvid_real_t b[NP])
{
    return ((a[0] * b[0]) + (a[1] * b[1])) + ((a[2] * b[2]) + (a[3] * b[3]));
}

/* The IV update with phi and z (both already formed); returns the event. Forgetting is held
 * when the previous update left max |P_ij| / lambda above p_max (decided before P is touched,
 * as tvid_rls does); P is then written in place, and a result that breaks an invariant (theta
 * non-finite or beyond theta_limit, max |P_ij| > 10 p_max, a non-finite P) restarts the IV
 * from the fallback. */
static tvid_iv_event_t iv_update(tvid_iv_t *iv, const tvid_real_t phi[NP], const tvid_real_t z[NP],
                                 tvid_real_t u, const tvid_real_t fb[NP])
{
    tvid_iv_event_t event = TVID_IV_UPDATED;
    tvid_real_t(*const p)[NP] = iv->p;
    const tvid_real_t pz[NP] = {dot4(p[0], z), dot4(p[1], z), dot4(p[2], z), dot4(p[3], z)};
    const tvid_real_t fp[NP] = {((phi[0] * p[0][0]) + (phi[1] * p[1][0])) + ((phi[2] * p[2][0]) + (phi[3] * p[3][0])),
                                ((phi[0] * p[0][1]) + (phi[1] * p[1][1])) + ((phi[2] * p[2][1]) + (phi[3] * p[3][1])),
                                ((phi[0] * p[0][2]) + (phi[1] * p[1][2])) + ((phi[2] * p[2][2]) + (phi[3] * p[3][2])),
                                ((phi[0] * p[0][3]) + (phi[1] * p[1][3])) + ((phi[2] * p[2][3]) + (phi[3] * p[3][3]))};
    const tvid_real_t den = iv->cfg.lambda + dot4(phi, pz);
    /* |den| > tol (lambda + |phi| |P z|) without a square root: d = |den| - tol lambda > 0 and
     * d^2 > tol^2 |phi|^2 |P z|^2 (false for NaN). */
    const tvid_real_t d = TVID_FABS(den) - (IV_DEGENERATE_TOL * iv->cfg.lambda);
    const bool den_ok = (d > TVID_R(0.0)) &&
                        ((d * d) > ((IV_DEGENERATE_TOL * IV_DEGENERATE_TOL) * (dot4(phi, phi) * dot4(pz, pz))));
    if ((!den_ok) || (!(dot4(z, z) > iv->cfg.z_min)))
    {
        event = TVID_IV_DEGENERATE;
        iv->degenerate++;
    }
    else
    {
        const tvid_real_t inv = TVID_R(1.0) / den;
        const tvid_real_t err = u - dot4(phi, iv->theta);
        const tvid_real_t g[NP] = {pz[0] * inv, pz[1] * inv, pz[2] * inv, pz[3] * inv};
        const tvid_real_t th[NP] = {iv->theta[0] + (g[0] * err), iv->theta[1] + (g[1] * err),
                                    iv->theta[2] + (g[2] * err), iv->theta[3] + (g[3] * err)};
        const bool boost = iv->boost_left > 0U; /* off the boost all three scales are 1/lambda */
        tvid_real_t scale = iv->inv_lambda;
        tvid_real_t scale_ab = boost ? iv->inv_boost_ab : scale;
        tvid_real_t scale_b = boost ? iv->inv_boost_b : scale;
        if (boost)
        {
            iv->boosted++;
        }
        if ((iv->p_norm * ((scale_b > scale) ? scale_b : scale)) > iv->cfg.p_max)
        {
            scale = TVID_R(1.0);
            scale_ab = TVID_R(1.0);
            scale_b = TVID_R(1.0);
            iv->holds++;
        }
        tvid_real_t norm = TVID_R(0.0);
        /* rows of a1, a2: columns by (s_AA, s_AB); rows of b0, b1: by (s_AB, s_BB) */
        norm = p_row_update(p[0], g[0], fp, scale, scale_ab, norm);
        norm = p_row_update(p[1], g[1], fp, scale, scale_ab, norm);
        norm = p_row_update(p[2], g[2], fp, scale_ab, scale_b, norm);
        norm = p_row_update(p[3], g[3], fp, scale_ab, scale_b, norm);
        const tvid_real_t lim = iv->cfg.theta_limit;
        /* Every comparison is false for NaN, and a NaN or Inf entry makes norm NaN or Inf. */
        const bool ok = (norm <= (IV_RESET_FACTOR * iv->cfg.p_max)) &&
                        (TVID_FABS(th[0]) <= lim) && (TVID_FABS(th[1]) <= lim) && (TVID_FABS(th[2]) <= lim) &&
                        (TVID_FABS(th[3]) <= lim);
        if (ok)
        {
            iv->theta[0] = th[0];
            iv->theta[1] = th[1];
            iv->theta[2] = th[2];
            iv->theta[3] = th[3];
            iv->p_norm = norm;
            iv->updates++;
        }
        else
        {
            restart_theta(iv, fb);
            event = TVID_IV_RESET;
            iv->resets++;
        }
    }
    return event;
}

static tvid_iv_event_t accept(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft, const tvid_real_t fb[NP])
{
    tvid_iv_event_t event = TVID_IV_IDLE;
    const tvid_real_t y = ft - e;
    iv->head = tvid_ring_wrap(iv->head + 1U, LEN);
    iv->e_line[iv->head] = e;
    if (iv->filled < LEN)
    {
        iv->filled++;
    }
    iv->ms_e = (IV_RMS_POLE * iv->ms_e) + ((TVID_R(1.0) - IV_RMS_POLE) * (e * e));
    iv->ms_u = (IV_RMS_POLE * iv->ms_u) + ((TVID_R(1.0) - IV_RMS_POLE) * (u * u));
    /* The auxiliary pilot: the IV estimate while it is plausible, else the last one that was. */
    if (tvid_iv_plausible(iv->theta))
    {
        for (uint32_t i = 0U; i < NP; i++)
        {
            iv->aux[i] = iv->theta[i];
        }
        iv->aux_estimated = true;
    }
    if (iv->filled >= 3U) /* y(k-2) and u(k-2) are from this stream */
    {
        ce_update(iv, y);
    }
    tvid_real_t uh = TVID_R(0.0);
    tvid_real_t yh = TVID_R(0.0);
    aux_step(iv, ft, &uh, &yh);
    iv->started = iv->started || (iv->k >= iv->start_sample);
    if ((iv->filled >= (iv->nk + 2U)) && iv->started)
    {
        const tvid_real_t phi[NP] = {-iv->u_prev[0], -iv->u_prev[1], lagged(iv, iv->e_line, iv->nk),
                                     lagged(iv, iv->e_line, iv->nk + 1U)};
        const tvid_real_t z[NP] = {-iv->uh_prev[0], -iv->uh_prev[1], lagged(iv, iv->eh_line, iv->nk),
                                   lagged(iv, iv->eh_line, iv->nk + 1U)};
        event = iv_update(iv, phi, z, u, fb);
    }
    iv->uh_prev[1] = iv->uh_prev[0];
    iv->uh_prev[0] = uh;
    iv->yh_prev[1] = iv->yh_prev[0];
    iv->yh_prev[0] = yh;
    iv->u_prev[1] = iv->u_prev[0];
    iv->u_prev[0] = u;
    iv->y_prev[1] = iv->y_prev[0];
    iv->y_prev[0] = y;
    if (iv->boost_left > 0U)
    {
        iv->boost_left--;
    }
    iv->k++;
    return event;
}

/* Tracking option hold: an update that left theta implausible outputs the last plausible one
 * (aux, counted in held); the state is not changed. */
static bool hold_output(tvid_iv_t *iv, tvid_iv_event_t event)
{
    const bool held = (event == TVID_IV_UPDATED) && iv->cfg.hold && iv->aux_estimated &&
                      (!tvid_iv_plausible(iv->theta));
    if (held)
    {
        iv->held++;
    }
    return held;
}

const tvid_real_t *tvid_iv_step_valid(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                      const tvid_real_t fallback[TVID_IV_NPARAM], tvid_iv_event_t *event)
{
    const tvid_real_t *const fb = all_finite(fallback, NP) ? fallback : iv->cfg.theta0;
    const tvid_real_t *estimate = fallback;
    iv->last_event = accept(iv, e, u, ft, fb);
    *event = iv->last_event;
    if (*event == TVID_IV_UPDATED)
    {
        estimate = hold_output(iv, *event) ? iv->aux : iv->theta;
    }
    return estimate;
}

tvid_status_t tvid_iv_step(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                           const tvid_real_t fallback[TVID_IV_NPARAM], tvid_iv_output_t *out)
{
    tvid_status_t status = TVID_OK;
    tvid_iv_event_t event = TVID_IV_IDLE;
    const tvid_real_t *fb = NULL;
    if (iv == NULL)
    {
        status = TVID_ERR_ARGUMENT;
    }
    else if (!tvid_finite(e) || !tvid_finite(u) || !tvid_finite(ft))
    {
        status = TVID_ERR_NONFINITE;
    }
    else if ((TVID_FABS(e) > iv->input_limit) || (TVID_FABS(u) > iv->input_limit) ||
             (TVID_FABS(ft) > iv->input_limit))
    {
        status = TVID_ERR_RANGE;
    }
    else
    {
        fb = ((fallback != NULL) && all_finite(fallback, NP)) ? fallback : iv->cfg.theta0;
        event = accept(iv, e, u, ft, fb);
        iv->last_event = event;
    }
    if ((status == TVID_ERR_NONFINITE) || (status == TVID_ERR_RANGE))
    {
        iv->rejected++;
    }
    const bool held = (iv != NULL) && hold_output(iv, event);
    if ((out != NULL) && (iv != NULL))
    {
        const bool use_fb = (event == TVID_IV_DEGENERATE) || (event == TVID_IV_RESET);
        const tvid_real_t *const src = held ? iv->aux : iv->theta;
        for (uint32_t i = 0U; i < NP; i++)
        {
            out->theta[i] = (use_fb && (fb != NULL)) ? fb[i] : src[i];
        }
        out->event = event;
        out->estimating = event != TVID_IV_IDLE;
    }
    return status;
}

/* Exact symmetry, finiteness, trace cap and positive definiteness of Pce (3x3 Cholesky). */
static bool pce_ok(const tvid_iv_t *iv)
{
    bool ok = all_finite(iv->ce, NC);
    tvid_real_t trace = TVID_R(0.0);
    for (uint32_t i = 0U; i < NC; i++)
    {
        for (uint32_t j = 0U; j < NC; j++)
        {
            ok = ok && tvid_finite(iv->pce[i][j]);
            ok = ok && !((iv->pce[i][j] < iv->pce[j][i]) || (iv->pce[i][j] > iv->pce[j][i]));
        }
        trace += iv->pce[i][i];
    }
    /* One forgetting step may take the trace from just under the cap to cap / lambda_ce. */
    ok = ok && (trace <= ((IV_CE_TRACE_CAP * iv->cfg.p0_ce) * (iv->inv_lambda_ce * (TVID_R(1.0) + (TVID_R(16.0) * TVID_EPS)))));
    ok = ok && pce_positive_definite(iv);
    return ok;
}

tvid_status_t tvid_iv_check(const tvid_iv_t *iv)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (iv != NULL)
    {
        bool ok = all_finite(iv->theta, NP) && tvid_iv_plausible(iv->aux) && pce_ok(iv);
        for (uint32_t i = 0U; i < NP; i++)
        {
            ok = ok && (TVID_FABS(iv->theta[i]) <= iv->cfg.theta_limit);
        }
        tvid_real_t norm = TVID_R(0.0);
        for (uint32_t i = 0U; i < NP; i++)
        {
            const tvid_real_t *const row = iv->p[i];
            norm += (TVID_FABS(row[0]) + TVID_FABS(row[1])) + (TVID_FABS(row[2]) + TVID_FABS(row[3]));
        }
        ok = ok && (norm <= (IV_RESET_FACTOR * iv->cfg.p_max));
        ok = ok && !((norm < iv->p_norm) || (norm > iv->p_norm)); /* the recorded norm is the norm */
        ok = ok && tvid_finite(iv->ms_e) && tvid_finite(iv->ms_u) && (iv->ms_e >= TVID_R(0.0)) &&
             (iv->ms_u >= TVID_R(0.0));
        ok = ok && (iv->head < LEN) && (iv->filled <= LEN) && (iv->started || (iv->updates == 0U));
        ok = ok && tvid_finite(iv->ms_dy) && (iv->ms_dy >= TVID_R(0.0)) &&
             (iv->boost_left <= iv->cfg.boost_samples);
        status = ok ? TVID_OK : TVID_ERR_INVARIANT;
    }
    return status;
}
