/* SPDX-License-Identifier: MIT */
/* The pipeline's innovation stage (tvid_pipeline_innov.h): its configuration rules, its
 * lifecycle, and the readers of its output and of the bank's verdict. */
#include "tvid_pipeline_innov.h"

#if TVID_WITH_INNOV
bool tvid_pipeline_innov_config_ok(const tvid_pipeline_config_t *cfg)
{
    /* The innovation detector steps on every sample the estimator accepts: an input limit no lower. */
    bool ok = !cfg->innov_enabled || ((tvid_innov_config_check(&cfg->innov) == TVID_OK) &&
                                      (cfg->innov.ref.input_limit >= cfg->rls.input_limit));
    /* A sparse retrieval leaves nothing for a parameter detector or the uncertainty to see. */
    ok = ok && (cfg->retrieve_every >= 1U) &&
         ((cfg->retrieve_every == 1U) || (cfg->innov_enabled && (cfg->n_detectors == 0U) && !cfg->sigma.enabled));
    return ok;
}

void tvid_pipeline_innov_init(tvid_pipeline_t *pl)
{
    if (pl->cfg.innov_enabled)
    {
        (void)tvid_innov_init(&pl->inn, &pl->cfg.innov); /* checked by tvid_pipeline_innov_config_ok() */
    }
}

void tvid_pipeline_innov_reset(tvid_pipeline_t *pl)
{
    if (pl->cfg.innov_enabled)
    {
        tvid_innov_reset(&pl->inn);
    }
}

void tvid_pipeline_innov_flush(tvid_pipeline_t *pl)
{
    if (pl->cfg.innov_enabled)
    {
        tvid_innov_flush(&pl->inn);
    }
}

tvid_status_t tvid_pipeline_innov_check(const tvid_pipeline_t *pl)
{
    tvid_status_t status = TVID_OK;
    if (pl->cfg.innov_enabled)
    {
        status = tvid_innov_check(&pl->inn);
        if ((status == TVID_OK) && (pl->inn.k != pl->rls.k)) /* in lock-step with the estimator */
        {
            status = TVID_ERR_INVARIANT;
        }
    }
    return status;
}
#endif

/* The verdict is the earliest of the stages' latched first confirmations (a tie: the lower
 * stage): the first confirmation in time, derived here rather than kept by every step. */
static void consider(tvid_verdict_t *v, bool confirmed, uint32_t source, uint32_t onset, uint32_t confirmation)
{
    if (confirmed && (!v->detected || (confirmation < v->confirmation)))
    {
        v->detected = true;
        v->source = (uint8_t)source;
        v->onset = onset;
        v->confirmation = confirmation;
    }
}

tvid_status_t tvid_pipeline_verdict(const tvid_pipeline_t *pl, tvid_verdict_t *v)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((pl != NULL) && (v != NULL))
    {
        v->detected = false;
        v->source = 0U;
        v->onset = 0U;
        v->confirmation = 0U;
        for (uint32_t i = 0U; i < pl->cfg.n_detectors; i++)
        {
            const tvid_detector_t *d = &pl->det[i];
            consider(v, d->confirmed, i, d->onset, d->confirmation);
        }
#if TVID_WITH_INNOV
        if (pl->cfg.innov_enabled)
        {
            const tvid_innov_output_t *io = &pl->inn.out;
            consider(v, io->detected, TVID_VERDICT_INNOV, io->onset, io->confirmation);
        }
#endif
        status = TVID_OK;
    }
    return status;
}

tvid_status_t tvid_pipeline_innov(const tvid_pipeline_t *pl, tvid_innov_output_t *out)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
#if TVID_WITH_INNOV
    if ((pl != NULL) && (out != NULL) && pl->cfg.innov_enabled)
    {
        *out = pl->inn.out;
        status = TVID_OK;
    }
#else
    (void)pl;
    (void)out;
#endif
    return status;
}
