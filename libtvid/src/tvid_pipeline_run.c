/* SPDX-License-Identifier: MIT */
/* tvid_pipeline_run(): the pipeline's batch form (tvid_pipeline.h). A translation unit of its
 * own, not tvid_pipeline.c: it is for hosts and replay tools, so a firmware that steps sample
 * by sample links none of it (its text is outside the estimation chain's budget, ASSURANCE.md
 * "cost"), and the step keeps its one inlined core. It calls the
 * public steps only; of the instance it reads the detector count and uses the step scratch
 * that tvid_pipeline_step() writes when given no output. */
#include "tvid/tvid_pipeline.h"

/* A detection as TVID_RUN_* bits. */
static uint8_t run_det_flags(const tvid_detection_t *d)
{
    return (uint8_t)((d->band_valid ? TVID_RUN_BAND_VALID : 0U) | (d->raw ? TVID_RUN_RAW : 0U) |
                     (d->confirmed ? TVID_RUN_CONFIRMED : 0U) | (d->confirmed_now ? TVID_RUN_CONFIRMED_NOW : 0U));
}

/* The detector bank of one sample into row i of out's detector arrays (nd detectors a row). */
static void run_store_det(const tvid_pipeline_output_t *o, size_t i, uint32_t nd, const tvid_pipeline_run_t *out)
{
    for (uint32_t j = 0U; j < nd; j++)
    {
        const size_t at = (i * (size_t)nd) + j;
        if (out->det_centre != NULL)
        {
            out->det_centre[at] = o->det[j].centre;
        }
        if (out->det_flags != NULL)
        {
            out->det_flags[at] = run_det_flags(&o->det[j]);
        }
    }
}

/* The uncertainty of one sample into row i. */
static void run_store_sigma(const tvid_pipeline_output_t *o, size_t i, const tvid_pipeline_run_t *out)
{
    if (out->sigma != NULL)
    {
        for (uint32_t j = 0U; j < TVID_PARAM_COUNT; j++)
        {
            out->sigma[(i * TVID_PARAM_COUNT) + j] = o->sigma[j];
        }
    }
    if (out->sigma_valid != NULL)
    {
        out->sigma_valid[i] = o->sigma_valid;
    }
}

/* The retrieval of one sample into row i: params in tvid_d2c_t's field order. */
static void run_store_params(const tvid_d2c_t *p, size_t i, const tvid_pipeline_run_t *out)
{
    if (out->params != NULL)
    {
        tvid_real_t *const row = &out->params[i * TVID_RUN_PARAMS];
        row[0] = p->a1c;
        row[1] = p->a2c;
        row[2] = p->b0c;
        row[3] = p->b1c;
        row[4] = p->ke;
        row[5] = p->kedot;
        row[6] = p->zeta;
        row[7] = p->omega;
    }
    if (out->params_valid != NULL)
    {
        out->params_valid[i] = p->valid;
    }
}

/* The innovation detector and the verdict after sample i (status @p s) into row i. */
static void run_store_innov(const tvid_pipeline_t *pl, const tvid_pipeline_output_t *o, tvid_status_t s, size_t i,
                            const tvid_pipeline_run_t *out)
{
    tvid_innov_output_t inn = {(tvid_real_t)0.0, 0U, false, false, false, 0U, 0U};
    tvid_verdict_t v = {false, 0U, 0U, 0U};
    if ((out->innov_stat != NULL) || (out->innov_dir != NULL) || (out->innov_flags != NULL))
    {
        (void)tvid_pipeline_innov(pl, &inn); /* without the detector: all 0 */
    }
    if (out->verdict != NULL)
    {
        (void)tvid_pipeline_verdict(pl, &v); /* O(n_detectors): only when asked for */
    }
    if (s != TVID_OK)
    {
        inn.stat = (tvid_real_t)0.0; /* a rejected sample: nothing scored, the detection latched */
        inn.dir = 0U;
        inn.valid = false;
        inn.raw = false;
    }
    const tvid_innov_output_t *io = &inn;
    if (out->innov_stat != NULL)
    {
        out->innov_stat[i] = io->stat;
    }
    if (out->innov_dir != NULL)
    {
        out->innov_dir[i] = (uint8_t)io->dir;
    }
    if (out->innov_flags != NULL)
    {
        const bool now = io->detected && io->raw && (io->confirmation == o->k);
        out->innov_flags[i] = (uint8_t)((io->valid ? TVID_RUN_INNOV_VALID : 0U) | (io->raw ? TVID_RUN_RAW : 0U) |
                                        (io->detected ? TVID_RUN_CONFIRMED : 0U) | (now ? TVID_RUN_CONFIRMED_NOW : 0U));
    }
    if (out->verdict != NULL)
    {
        out->verdict[i] = v.detected ? v.source : (uint8_t)TVID_RUN_NO_VERDICT;
    }
}

/* One sample's output into row i of the non-null arrays of @p out (nd detectors a row). */
static void run_store(const tvid_pipeline_t *pl, const tvid_pipeline_output_t *o, tvid_status_t status, size_t i,
                      uint32_t nd, const tvid_pipeline_run_t *out)
{
    if (out->status != NULL)
    {
        out->status[i] = (int8_t)status;
    }
    if (out->flags != NULL)
    {
        out->flags[i] = (uint8_t)((o->estimating ? TVID_RUN_ESTIMATING : 0U) | (o->converging ? TVID_RUN_CONVERGING : 0U) |
                                  (o->retrieved ? TVID_RUN_RETRIEVED : 0U));
    }
    if (out->theta != NULL)
    {
        for (uint32_t j = 0U; j < TVID_RLS_NPARAM; j++)
        {
            out->theta[(i * TVID_RLS_NPARAM) + j] = o->theta[j];
        }
    }
    if (out->iv_event != NULL)
    {
        out->iv_event[i] = (uint8_t)o->iv_event;
    }
    run_store_params(&o->params, i, out);
    run_store_sigma(o, i, out);
    run_store_det(o, i, nd, out);
    run_store_innov(pl, o, status, i, out);
}

tvid_status_t tvid_pipeline_run(tvid_pipeline_t *pl, const tvid_real_t *e, const tvid_real_t *u,
                                const tvid_real_t *ft, size_t n, const tvid_pipeline_run_t *out)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    /* The longest row has TVID_RUN_PARAMS elements (TVID_DETECTORS_MAX <= 8, tvid_common.h). */
    if ((pl != NULL) && (out != NULL) && ((n == 0U) || ((e != NULL) && (u != NULL))) && (n <= (SIZE_MAX / (size_t)TVID_RUN_PARAMS)))
    {
        const uint32_t nd = pl->cfg.n_detectors;
        tvid_pipeline_output_t *const o = &pl->scratch; /* off the stack, as a step with a null output */
        for (size_t i = 0U; i < n; i++)
        {
            /* the public steps: the loop of single steps, exactly */
            const tvid_status_t s = (ft != NULL) ? tvid_pipeline_step_ft(pl, e[i], u[i], ft[i], o)
                                                 : tvid_pipeline_step(pl, e[i], u[i], o);
            run_store(pl, o, s, i, nd, out);
        }
        status = TVID_OK;
    }
    return status;
}
