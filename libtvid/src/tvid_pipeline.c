/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_pipeline.h"

#include "tvid_math.h"
#include "tvid_pipeline_innov.h"

void tvid_pipeline_config_default(tvid_pipeline_config_t *cfg)
{
    if (cfg != NULL)
    {
        tvid_rls_config_default(&cfg->rls);
        cfg->estimator = TVID_ESTIMATOR_ARX;
        tvid_iv_config_default(&cfg->iv);
        cfg->t_s = TVID_R(0.01);
        cfg->detect_start = 0U;
        cfg->n_detectors = 2U;
        for (uint32_t i = 0U; i < (uint32_t)TVID_DETECTORS_MAX; i++)
        {
            cfg->det_param[i] = (i == 0U) ? TVID_PARAM_KE : TVID_PARAM_KEDOT;
            cfg->det[i].kind = TVID_DETECT_MA;
            cfg->det[i].side = TVID_SIDE_BOTH;
            cfg->det[i].delta = (i == 0U) ? TVID_R(0.06) : TVID_R(0.02);
            cfg->det[i].centre = TVID_R(0.0);
            cfg->det[i].dwell = 300U;
            cfg->det[i].ma_len = ((uint32_t)TVID_MA_LEN_MAX < 1500U) ? (uint32_t)TVID_MA_LEN_MAX : 1500U;
            cfg->det_gate[i] = TVID_R(0.0);
        }
        tvid_sigma_config_default(&cfg->sigma);
        cfg->innov_enabled = false;
#if TVID_WITH_INNOV
        tvid_innov_config_default(&cfg->innov); /* not built: left as it is, never read */
#endif
        cfg->retrieve_every = 1U;
    }
}

/* What init and reset set alike, after the stages' own. */
static void reset_stages(tvid_pipeline_t *pl)
{
    pl->d2c_failures = 0U;
    pl->ft_held = 0U;
    tvid_sigma_reset(&pl->sig, &pl->rls);
}

static bool param_valid(tvid_param_t p)
{
    return (p == TVID_PARAM_KE) || (p == TVID_PARAM_KEDOT) || (p == TVID_PARAM_ZETA) ||
           (p == TVID_PARAM_OMEGA) || (p == TVID_PARAM_TL);
}

tvid_status_t tvid_pipeline_init(tvid_pipeline_t *pl, const tvid_pipeline_config_t *cfg)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    bool ok = (pl != NULL) && (cfg != NULL);
    ok = ok && tvid_finite(cfg->t_s) && (cfg->t_s > TVID_R(0.0)) &&
         (cfg->n_detectors <= (uint32_t)TVID_DETECTORS_MAX);
    /* Validate every stage before writing anything, so a failure leaves pl untouched. */
    ok = ok && (tvid_rls_config_check(&cfg->rls) == TVID_OK);
    /* The IV falls back on the ARX theta of the same sample: it takes the model (nk), the start
     * and the input limit from cfg->rls (tvid_iv_init()). */
    ok = ok && ((cfg->estimator == TVID_ESTIMATOR_ARX) ||
                ((cfg->estimator == TVID_ESTIMATOR_IV) && (tvid_iv_config_check(&cfg->iv) == TVID_OK)));
    ok = ok && (tvid_sigma_config_check(&cfg->sigma) == TVID_OK);
#if !TVID_WITH_SIGMA
    ok = ok && !cfg->sigma.enabled; /* the uncertainty is not built (tvid_common.h) */
#endif
#if TVID_WITH_INNOV
    ok = ok && tvid_pipeline_innov_config_ok(cfg);
#else
    ok = ok && !cfg->innov_enabled && (cfg->retrieve_every == 1U); /* the stage is not built */
#endif
    for (uint32_t i = 0U; ok && (i < cfg->n_detectors); i++)
    {
        const tvid_real_t g = cfg->det_gate[i];
        ok = param_valid(cfg->det_param[i]) && (tvid_detect_config_check(&cfg->det[i]) == TVID_OK) &&
             tvid_finite(g) && (g >= TVID_R(0.0)) && (!(g > TVID_R(0.0)) || cfg->sigma.enabled);
    }
    if (ok)
    {
        pl->cfg = *cfg;
        (void)tvid_rls_init(&pl->rls, &cfg->rls);
        if (cfg->estimator == TVID_ESTIMATOR_IV)
        {
            (void)tvid_iv_init(&pl->iv, &cfg->iv, &cfg->rls);
        }
        for (uint32_t i = 0U; i < cfg->n_detectors; i++)
        {
            (void)tvid_detector_init(&pl->det[i], &cfg->det[i]);
        }
#if TVID_WITH_INNOV
        tvid_pipeline_innov_init(pl);
#endif
        reset_stages(pl);
        status = TVID_OK;
    }
    return status;
}

void tvid_pipeline_reset(tvid_pipeline_t *pl)
{
    if (pl != NULL)
    {
        tvid_rls_reset(&pl->rls);
        if (pl->cfg.estimator == TVID_ESTIMATOR_IV)
        {
            tvid_iv_reset(&pl->iv);
        }
        for (uint32_t i = 0U; i < pl->cfg.n_detectors; i++)
        {
            tvid_detector_reset(&pl->det[i]);
        }
#if TVID_WITH_INNOV
        tvid_pipeline_innov_reset(pl);
#endif
        reset_stages(pl);
    }
}

void tvid_pipeline_flush(tvid_pipeline_t *pl)
{
    if (pl != NULL)
    {
        tvid_rls_flush(&pl->rls);
        if (pl->cfg.estimator == TVID_ESTIMATOR_IV)
        {
            tvid_iv_flush(&pl->iv);
        }
#if TVID_WITH_INNOV
        tvid_pipeline_innov_flush(pl);
#endif
        pl->ft_held = 0U;
    }
}

static tvid_real_t select_param(const tvid_d2c_t *d, tvid_param_t which, bool *valid)
{
    tvid_real_t v = TVID_R(0.0);
    switch (which)
    {
    case TVID_PARAM_KE:
        v = d->ke;
        *valid = (d->valid & TVID_D2C_VALID_GAINS) != 0U;
        break;
    case TVID_PARAM_KEDOT:
        v = d->kedot;
        *valid = (d->valid & TVID_D2C_VALID_GAINS) != 0U;
        break;
    case TVID_PARAM_TL:
        /* TL = Kedot / Ke: only where the gains are valid and Ke > 0 (no division otherwise) */
        *valid = ((d->valid & TVID_D2C_VALID_GAINS) != 0U) && (d->ke > TVID_R(0.0));
        v = *valid ? (d->kedot / d->ke) : TVID_R(0.0);
        break;
    case TVID_PARAM_ZETA:
        v = d->zeta;
        *valid = (d->valid & TVID_D2C_VALID_NM) != 0U;
        break;
    case TVID_PARAM_OMEGA:
    default:
        v = d->omega;
        *valid = (d->valid & TVID_D2C_VALID_NM) != 0U;
        break;
    }
    return v;
}

static void clear_detection(tvid_detection_t *d)
{
    d->centre = TVID_R(0.0);
    d->band_valid = false;
    d->raw = false;
    d->confirmed = false;
    d->confirmed_now = false;
    d->onset = 0U;
    d->confirmation = 0U;
}

/* A rejected sample: detectors 0..n-1 not raw, their latched confirmation reported. */
static void latched_detections(const tvid_pipeline_t *pl, tvid_pipeline_output_t *o, uint32_t n)
{
    for (uint32_t i = 0U; i < n; i++)
    {
        clear_detection(&o->det[i]);
        o->det[i].confirmed = pl->det[i].confirmed; /* latched, whatever this sample was */
        o->det[i].onset = pl->det[i].onset;
        o->det[i].confirmation = pl->det[i].confirmation;
    }
}

/* TVID_ESTIMATOR_IV, an accepted sample: step the IV (with ft) or flush it (without), and
 * return the estimate the retrieval sees: the IV's where it updated, else the ARX one.
 * tvid_iv_step_valid(), not tvid_iv_step(): the IV accepts every sample tvid_rls accepted
 * (same input_limit, ft checked before), so its input checks and its output copy would only
 * repeat what is known here. It returns the
 * estimate tvid_iv_step() would output on UPDATED (iv.theta, or the held one with the hold
 * option), and on any other event the fallback, the ARX theta the retrieval sees anyway. */
static const tvid_real_t *step_iv(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft, bool has_ft,
                                  tvid_iv_event_t *event)
{
    const tvid_real_t *theta = pl->rls.theta;
    if (has_ft)
    {
        theta = tvid_iv_step_valid(&pl->iv, e, u, ft, pl->rls.theta, event);
    }
    else
    {
        tvid_iv_flush(&pl->iv);
        *event = TVID_IV_IDLE;
    }
    return theta;
}

/* The detector bank at one sample, after the estimator's @p status: detector i steps on its
 * parameter, valid where the retrieval gave it and bit i of @p watching is set; a rejected sample
 * reports the latched detections. One caller (inlined). */
static void detect(tvid_pipeline_t *pl, tvid_status_t status, uint32_t watching, tvid_pipeline_output_t *o)
{
    const uint32_t n_det = pl->cfg.n_detectors;
    if (status == TVID_OK)
    {
        for (uint32_t i = 0U; i < n_det; i++)
        {
            bool valid = false;
            const tvid_real_t v = select_param(&o->params, pl->cfg.det_param[i], &valid);
            valid = valid && (((watching >> i) & 1U) != 0U);
            tvid_detector_step(&pl->det[i], v, valid, &o->det[i]); /* writes all of it */
        }
    }
    else
    {
        latched_detections(pl, o, n_det);
    }
    for (uint32_t i = n_det; i < (uint32_t)TVID_DETECTORS_MAX; i++)
    {
        clear_detection(&o->det[i]);
    }
}


#if TVID_WITH_SIGMA
/* The detectors' gates at one sample whose uncertainty is in @p o: bit i set for each detector
 * whose gate is shut (det_gate[i] > 0 and its parameter's sigma missing or above det_gate[i] |p|;
 * TL: Ke's or Kedot's, each against its own gain): it is to see this sample as missing. */
static uint32_t shut_gates(const tvid_pipeline_t *pl, const tvid_pipeline_output_t *o)
{
    uint32_t shut = 0U;
    for (uint32_t i = 0U; i < pl->cfg.n_detectors; i++)
    {
        const bool open =
            tvid_sigma_gate_open(pl->cfg.det_param[i], pl->cfg.det_gate[i], &o->params, o->sigma, o->sigma_valid);
        shut |= open ? 0U : (1U << i);
    }
    return shut;
}
#endif

/* tvid_pipeline_step() (ft 0, has_ft false) and tvid_pipeline_step_ft() with a non-null
 * output. A rejected ft takes the estimator's own rejection path (a non-finite e): nothing
 * advances, the rejection is counted and o is written as for any rejected sample. */
static tvid_status_t step_core(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft, bool has_ft,
                               tvid_pipeline_output_t *o)
{
    static const tvid_d2c_t no_params = {TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0),
                                         TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), TVID_R(0.0), 0U};
    const uint32_t k = pl->rls.k;
    const bool ft_ok = TVID_FABS(ft) <= pl->cfg.rls.input_limit; /* false for NaN, Inf too */
    tvid_status_t status = tvid_rls_step(&pl->rls, ft_ok ? e : (tvid_real_t)NAN, u);
    if (status == TVID_OK)
    {
        pl->ft_line[pl->rls.e_head] = ft; /* the slot of e(k); 0 without ft */
        pl->ft_held = has_ft ? (pl->ft_held + ((pl->ft_held < TVID_PIPELINE_FT_LEN) ? 1U : 0U)) : 0U;
#if TVID_WITH_INNOV
        if (pl->cfg.innov_enabled)
        {
            /* it accepts what the estimator accepts (an input limit no lower) */
            (void)tvid_innov_step(&pl->inn, e, u, NULL);
        }
#endif
    }
    else if ((status == TVID_ERR_NONFINITE) && tvid_finite(e) && tvid_finite(u) && tvid_finite(ft))
    {
        status = TVID_ERR_RANGE; /* the NaN was ft's stand-in: only its magnitude was wrong */
    }
    else
    {
        /* the estimator's status stands */
    }
    o->k = k;
    o->estimating = (status == TVID_OK) && pl->rls.last_updated; /* tvid_rls_estimating(), inline */
    const tvid_real_t *theta = pl->rls.theta;
    o->iv_event = TVID_IV_IDLE;
    o->sigma[0] = TVID_R(0.0); /* the uncertainty off; tvid_sigma_step() overwrites them */
    o->sigma[1] = TVID_R(0.0);
    o->sigma[2] = TVID_R(0.0);
    o->sigma[3] = TVID_R(0.0);
    o->sigma_valid = 0U;
    o->converging = false;
    if ((pl->cfg.estimator == TVID_ESTIMATOR_IV) && (status == TVID_OK))
    {
        theta = step_iv(pl, e, u, ft, has_ft, &o->iv_event);
    }
    for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
    {
        o->theta[i] = theta[i];
    }
    o->d2c_status = TVID_OK;
    /* retrieve_every > 1: between two retrievals the params are not valid (a display holds) */
    o->retrieved = o->estimating && ((k % pl->cfg.retrieve_every) == 0U); /* retrieve_every >= 1 */
    if (o->retrieved)
    {
        o->d2c_status = tvid_d2c(theta, pl->cfg.t_s, &o->params);
        if (o->d2c_status != TVID_OK)
        {
            pl->d2c_failures++;
        }
    }
    else
    {
        o->params = no_params; /* theta0 or a frozen estimate is not an identification */
    }
    /* bit i: detector i sees this sample's parameter (when valid); not before detect_start */
    uint32_t watching = (k >= pl->cfg.detect_start) ? UINT32_MAX : 0U;
#if TVID_WITH_SIGMA
    if (pl->cfg.sigma.enabled)
    {
        /* the uncertainty (tvid_sigma.c) and the gates, off the paper's path */
        o->sigma_valid = tvid_sigma_step(&pl->sig, &pl->cfg.sigma, &pl->rls, status == TVID_OK, o->theta, pl->cfg.t_s,
                                         &o->params, o->sigma, &o->converging);
        watching &= ~shut_gates(pl, o);
    }
#endif
    detect(pl, status, watching, o);
    return status;
}

static tvid_status_t step_any(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft, bool has_ft,
                              tvid_pipeline_output_t *out)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (pl != NULL)
    {
        tvid_pipeline_output_t *const o = (out != NULL) ? out : &pl->scratch; /* written in full */
        status = step_core(pl, e, u, ft, has_ft, o);
    }
    return status;
}

tvid_status_t tvid_pipeline_step(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u,
                                 tvid_pipeline_output_t *out)
{
    /* ft = 0 always passes its check (input_limit > 0): the estimator alone decides. */
    return step_any(pl, e, u, TVID_R(0.0), false, out);
}

tvid_status_t tvid_pipeline_step_ft(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                    tvid_pipeline_output_t *out)
{
    return step_any(pl, e, u, ft, true, out);
}

uint32_t tvid_pipeline_ft_held(const tvid_pipeline_t *pl)
{
    return (pl != NULL) ? pl->ft_held : 0U;
}

tvid_status_t tvid_pipeline_ft(const tvid_pipeline_t *pl, uint32_t lag, tvid_real_t *ft)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((pl != NULL) && (ft != NULL) && (lag < pl->ft_held))
    {
        /* lag < ft_held <= TVID_PIPELINE_FT_LEN = TVID_RLS_DELAY_LEN, and e_head < that length */
        *ft = pl->ft_line[tvid_ring_wrap((pl->rls.e_head + TVID_PIPELINE_FT_LEN) - lag, TVID_PIPELINE_FT_LEN)];
        status = TVID_OK;
    }
    return status;
}

tvid_status_t tvid_pipeline_check(const tvid_pipeline_t *pl)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (pl != NULL)
    {
        status = tvid_rls_check(&pl->rls);
        if ((status == TVID_OK) && (pl->cfg.estimator == TVID_ESTIMATOR_IV))
        {
            status = tvid_iv_check(&pl->iv);
        }
        if (pl->ft_held > TVID_PIPELINE_FT_LEN)
        {
            status = TVID_ERR_INVARIANT;
        }
        for (uint32_t i = 0U; (status == TVID_OK) && (i < pl->cfg.n_detectors); i++)
        {
            status = tvid_detector_check(&pl->det[i]);
            /* Detectors step once per accepted sample, in lock-step with the estimator. */
            if ((status == TVID_OK) && (pl->det[i].k != pl->rls.k))
            {
                status = TVID_ERR_INVARIANT;
            }
        }
#if TVID_WITH_INNOV
        if (status == TVID_OK)
        {
            status = tvid_pipeline_innov_check(pl);
        }
#endif
    }
    return status;
}
