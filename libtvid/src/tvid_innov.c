/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_innov.h"

#include <float.h>

#include "tvid_math.h"

#if TVID_REAL_FLOAT
#define INNOV_REAL_MAX FLT_MAX
#else
#define INNOV_REAL_MAX DBL_MAX
#endif

void tvid_innov_config_default(tvid_innov_config_t *cfg)
{
    if (cfg != NULL)
    {
        tvid_rls_config_default(&cfg->ref);
        cfg->ref.lambda = TVID_R(0.9995);
        for (uint32_t j = 0U; j < TVID_INNOV_DIRS_MAX; j++)
        {
            for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
            {
                cfg->dir[j][i] = TVID_R(0.0);
            }
        }
        cfg->n_dirs = 1U;
        cfg->bin_len = 100U;
        cfg->delay_bins = 6U;
        cfg->ref_warm = 1500U;
        cfg->v_warm = 1500U;
        cfg->lambda_s = TVID_R(0.99);
        cfg->lambda_v = TVID_R(0.9998);
        cfg->threshold = TVID_R(6.0);
        cfg->dwell = 50U;
        cfg->detect_start = 0U;
    }
}

static bool direction_ok(const tvid_real_t d[TVID_RLS_NPARAM])
{
    bool finite = true;
    bool nonzero = false;
    for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
    {
        finite = finite && tvid_finite(d[i]);
        nonzero = nonzero || (TVID_FABS(d[i]) > TVID_R(0.0));
    }
    return finite && nonzero;
}

static bool open_unit(tvid_real_t x)
{
    return (x > TVID_R(0.0)) && (x < TVID_R(1.0));
}

tvid_status_t tvid_innov_config_check(const tvid_innov_config_t *cfg)
{
    bool ok = (cfg != NULL) && (tvid_rls_config_check(&cfg->ref) == TVID_OK);
    ok = ok && (cfg->n_dirs >= 1U) && (cfg->n_dirs <= TVID_INNOV_DIRS_MAX) && (cfg->bin_len >= 1U) &&
         (cfg->delay_bins >= 1U) && (cfg->delay_bins <= TVID_INNOV_DELAY_MAX) && (cfg->v_warm >= 1U) &&
         (cfg->dwell >= 1U) && open_unit(cfg->lambda_s) && open_unit(cfg->lambda_v) &&
         tvid_finite(cfg->threshold) && (cfg->threshold > TVID_R(0.0));
    for (uint32_t j = 0U; ok && (j < cfg->n_dirs); j++)
    {
        ok = direction_ok(cfg->dir[j]);
    }
    return ok ? TVID_OK : TVID_ERR_ARGUMENT;
}

void tvid_innov_reset(tvid_innov_t *inn)
{
    if (inn != NULL)
    {
        tvid_rls_reset(&inn->ref);
        for (uint32_t b = 0U; b < TVID_INNOV_DELAY_MAX; b++)
        {
            for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
            {
                inn->ring_theta[b][i] = TVID_R(0.0);
            }
            for (uint32_t j = 0U; j < TVID_INNOV_DIRS_MAX; j++)
            {
                inn->ring_v[b][j] = TVID_R(0.0);
            }
            inn->ring_n[b] = 0U;
        }
        for (uint32_t j = 0U; j < TVID_INNOV_DIRS_MAX; j++)
        {
            inn->s[j] = TVID_R(0.0);
            inn->v2[j] = TVID_R(0.0);
        }
        inn->decay = TVID_R(1.0);
        inn->head = 0U;
        inn->snapshots = 0U;
        inn->ref_updates = 0U;
        inn->in_bin = 0U;
        inn->scored = 0U;
        inn->run = 0U;
        inn->k = 0U;
        inn->out.stat = TVID_R(0.0);
        inn->out.dir = 0U;
        inn->out.valid = false;
        inn->out.raw = false;
        inn->out.detected = false;
        inn->out.onset = 0U;
        inn->out.confirmation = 0U;
    }
}

tvid_status_t tvid_innov_init(tvid_innov_t *inn, const tvid_innov_config_t *cfg)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((inn != NULL) && (tvid_innov_config_check(cfg) == TVID_OK))
    {
        inn->cfg = *cfg;
        (void)tvid_rls_init(&inn->ref, &cfg->ref); /* checked above */
        inn->rejected = 0U;
        tvid_innov_reset(inn);
        status = TVID_OK;
    }
    return status;
}

void tvid_innov_flush(tvid_innov_t *inn)
{
    if (inn != NULL)
    {
        tvid_rls_flush(&inn->ref);
    }
}

/* The reference's theta and the scores' scales into the oldest slot, which becomes the newest. */
static void snapshot(tvid_innov_t *inn)
{
    const uint32_t h = inn->head;
    const tvid_real_t w = TVID_R(1.0) - inn->decay;
    for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
    {
        inn->ring_theta[h][i] = inn->ref.theta[i];
    }
    for (uint32_t j = 0U; j < inn->cfg.n_dirs; j++)
    {
        inn->ring_v[h][j] = (w > TVID_R(0.0)) ? (inn->v2[j] / w) : TVID_R(0.0);
    }
    inn->ring_n[h] = inn->scored;
    inn->head = tvid_ring_wrap(h + 1U, inn->cfg.delay_bins);
    if (inn->snapshots < inn->cfg.delay_bins)
    {
        inn->snapshots++;
    }
}

/* d' phi */
static tvid_real_t along(const tvid_real_t d[TVID_RLS_NPARAM], const tvid_real_t phi[TVID_RLS_NPARAM])
{
    return ((d[0] * phi[0]) + (d[1] * phi[1])) + ((d[2] * phi[2]) + (d[3] * phi[3]));
}

/* Scores of sample k against the oldest snapshot; false (nothing kept) when a result would not
 * be finite (inputs or a reference near the overflow range). The first pass only checks, the
 * second recomputes and stores: cheaper on the core than keeping the results aside, whose copy
 * the compiler makes a call to memcpy. */
static bool score(tvid_innov_t *inn, const tvid_real_t phi[TVID_RLS_NPARAM], tvid_real_t u)
{
    const tvid_real_t *theta_r = inn->ring_theta[inn->head];
    const tvid_real_t ls = inn->cfg.lambda_s;
    const tvid_real_t lv = inn->cfg.lambda_v;
    const tvid_real_t wv = TVID_R(1.0) - lv;
    /* V = v2 / (1 - lambda_v^n) <= v2 / (1 - lambda_v): v2 below this keeps every scale finite */
    const tvid_real_t v_limit = INNOV_REAL_MAX * wv;
    const tvid_real_t eps = u - along(theta_r, phi);
    bool ok = tvid_finite(eps);
    for (uint32_t j = 0U; ok && (j < inn->cfg.n_dirs); j++)
    {
        const tvid_real_t s = (ls * inn->s[j]) + (along(inn->cfg.dir[j], phi) * eps);
        ok = ((lv * inn->v2[j]) + (wv * (s * s))) <= v_limit; /* false for NaN too */
    }
    if (ok)
    {
        for (uint32_t j = 0U; j < inn->cfg.n_dirs; j++)
        {
            const tvid_real_t s = (ls * inn->s[j]) + (along(inn->cfg.dir[j], phi) * eps);
            inn->s[j] = s;
            inn->v2[j] = (lv * inn->v2[j]) + (wv * (s * s));
        }
        inn->decay *= lv;
        if (inn->scored < UINT32_MAX)
        {
            inn->scored++;
        }
    }
    return ok;
}

/* T(k) = max_j S_j / sqrt(V_j(delayed)) over the directions with S_j > 0, as T^2. */
static bool statistic(const tvid_innov_t *inn, tvid_real_t *t2, uint32_t *dir)
{
    const bool valid = inn->ring_n[inn->head] >= inn->cfg.v_warm;
    *t2 = TVID_R(0.0);
    *dir = 0U;
    for (uint32_t j = 0U; valid && (j < inn->cfg.n_dirs); j++)
    {
        const tvid_real_t v = inn->ring_v[inn->head][j];
        if ((inn->s[j] > TVID_R(0.0)) && (v > TVID_R(0.0)))
        {
            tvid_real_t r = (inn->s[j] * inn->s[j]) / v;
            if (!(r <= INNOV_REAL_MAX))
            {
                r = INNOV_REAL_MAX; /* a scale near the underflow range: T saturates, stays finite */
            }
            if (r > *t2)
            {
                *t2 = r;
                *dir = j;
            }
        }
    }
    return valid;
}

static void decide(tvid_innov_t *inn, uint32_t idx, bool valid, tvid_real_t t2, uint32_t dir)
{
    tvid_innov_output_t *o = &inn->out;
    o->valid = valid;
    o->stat = valid ? TVID_SQRT(t2) : TVID_R(0.0);
    o->dir = dir;
    o->raw = valid && (idx >= inn->cfg.detect_start) && (o->stat > inn->cfg.threshold);
    inn->run = o->raw ? (inn->run + 1U) : 0U;
    if (!o->detected && (inn->run >= inn->cfg.dwell))
    {
        o->detected = true;
        o->confirmation = idx;
        o->onset = (idx - inn->cfg.dwell) + 1U;
    }
}

/* Field by field: a struct assignment becomes a call to memcpy on the Cortex-M. */
static void copy_output(tvid_innov_output_t *dst, const tvid_innov_output_t *src)
{
    dst->stat = src->stat;
    dst->dir = src->dir;
    dst->valid = src->valid;
    dst->raw = src->raw;
    dst->detected = src->detected;
    dst->onset = src->onset;
    dst->confirmation = src->confirmation;
}

tvid_status_t tvid_innov_step(tvid_innov_t *inn, tvid_real_t e, tvid_real_t u, tvid_innov_output_t *out)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (inn != NULL)
    {
        tvid_real_t phi[TVID_RLS_NPARAM];
        (void)tvid_rls_regressor(&inn->ref, phi); /* phi(k), before sample k moves the line */
        status = tvid_rls_step(&inn->ref, e, u);
        if (status == TVID_OK)
        {
            const uint32_t idx = inn->k;
            bool valid = false;
            tvid_real_t t2 = TVID_R(0.0);
            uint32_t dir = 0U;
            if (tvid_rls_estimating(&inn->ref))
            {
                const bool full = inn->snapshots == inn->cfg.delay_bins;
                if (full && score(inn, phi, u))
                {
                    valid = statistic(inn, &t2, &dir);
                }
                if (inn->ref_updates < inn->cfg.ref_warm)
                {
                    inn->ref_updates++;
                }
                else
                {
                    inn->in_bin++;
                    if (inn->in_bin >= inn->cfg.bin_len)
                    {
                        inn->in_bin = 0U;
                        snapshot(inn);
                    }
                }
            }
            decide(inn, idx, valid, t2, dir);
            inn->k++;
        }
        else
        {
            inn->rejected++;
        }
        if (out != NULL)
        {
            copy_output(out, &inn->out);
        }
    }
    return status;
}

tvid_status_t tvid_innov_check(const tvid_innov_t *inn)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (inn != NULL)
    {
        const tvid_innov_config_t *c = &inn->cfg;
        const tvid_innov_output_t *o = &inn->out;
        bool ok = (tvid_rls_check(&inn->ref) == TVID_OK) && (tvid_innov_config_check(c) == TVID_OK) &&
                  (inn->head < c->delay_bins) && (inn->snapshots <= c->delay_bins) &&
                  (inn->ref_updates <= c->ref_warm) && (inn->in_bin < c->bin_len) && tvid_finite(inn->decay) &&
                  (inn->decay >= TVID_R(0.0)) && (inn->decay <= TVID_R(1.0)) && tvid_finite(o->stat) &&
                  (o->stat >= TVID_R(0.0)) && (o->dir < c->n_dirs) && (inn->run <= inn->k);
        if (ok && o->detected)
        {
            ok = (o->confirmation == ((o->onset + c->dwell) - 1U)) && (o->onset >= c->detect_start) &&
                 (o->confirmation < inn->k);
        }
        for (uint32_t j = 0U; ok && (j < c->n_dirs); j++)
        {
            ok = tvid_finite(inn->s[j]) && tvid_finite(inn->v2[j]) && (inn->v2[j] >= TVID_R(0.0));
        }
        for (uint32_t b = 0U; ok && (b < c->delay_bins); b++)
        {
            for (uint32_t i = 0U; ok && (i < TVID_RLS_NPARAM); i++)
            {
                ok = tvid_finite(inn->ring_theta[b][i]);
            }
            for (uint32_t j = 0U; ok && (j < c->n_dirs); j++)
            {
                ok = tvid_finite(inn->ring_v[b][j]) && (inn->ring_v[b][j] >= TVID_R(0.0));
            }
            ok = ok && (inn->ring_n[b] <= inn->scored);
        }
        status = ok ? TVID_OK : TVID_ERR_INVARIANT;
    }
    return status;
}
