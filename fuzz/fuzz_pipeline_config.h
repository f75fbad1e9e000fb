/* SPDX-License-Identifier: MIT */
/* Shared by fuzz_pipeline.c and fuzz_run.c: a pipeline configuration from the fuzzer's bytes
 * (the format is described at the top of fuzz_pipeline.c: nk, start sample, forgetting factor,
 * P0, cap, input limit, covariance form, detect start, the detectors, the estimator byte;
 * an odd start sample turns the uncertainty on). Every configuration it writes is one
 * tvid_pipeline_init() is expected to accept. */
#ifndef TVID_FUZZ_PIPELINE_CONFIG_H
#define TVID_FUZZ_PIPELINE_CONFIG_H

#include "tvid/tvid.h"

#include "fuzz_common.h"

static void fuzz_pipeline_config(fuzz_in_t *in, tvid_pipeline_config_t *cfg)
{
    /* The full domain (what the double harness uses), for the UD form in both precisions. */
    static const double lambdas_all[8] = {0.99609, 0.9, 1.0, 0.5, 0.999, 0.98, 1e-3, 0.99609};
    static const double p0s_all[4] = {1e4, 1.0, 1e-3, 1e8};
#if TVID_REAL_FLOAT && !defined(TVID_FUZZ_UNBOUNDED)
    /* float: the forgetting factors and initial covariances of the paper's regime (finding F4:
     * at lambda 0.9 with excitation in one direction P loses positive definiteness in float). */
    static const double lambdas[8] = {0.99609, 0.999, 1.0, 0.98, 0.995, 0.99, 0.9999, 0.99609};
    static const double p0s[4] = {1e4, 1.0, 1e-3, 1e2};
#else
    static const double lambdas[8] = {0.99609, 0.9, 1.0, 0.5, 0.999, 0.98, 1e-3, 0.99609};
    static const double p0s[4] = {1e4, 1.0, 1e-3, 1e8};
#endif
    tvid_pipeline_config_default(cfg);
    const uint8_t a = fuzz_u8(in);
    const bool ud = ((a >> 7) & 1U) != 0U;
    cfg->rls.form = ud ? TVID_RLS_FORM_UD : TVID_RLS_FORM_CONVENTIONAL;
    cfg->rls.nk = 1U + (fuzz_u8(in) % (uint32_t)TVID_NK_MAX);
    cfg->rls.start_sample = fuzz_u8(in);
    cfg->sigma.enabled = (cfg->rls.start_sample & 1U) != 0U; /* no byte of its own: the seeds keep their meaning */
    cfg->rls.lambda = (tvid_real_t)(ud ? lambdas_all : lambdas)[a & 7U];
    cfg->rls.p0 = (tvid_real_t)(ud ? p0s_all : p0s)[(a >> 3) & 3U];
    cfg->rls.trace_max = (tvid_real_t)(4.0 * (double)cfg->rls.p0 * (1.0 + (double)(fuzz_u8(in) % 8U)));
    cfg->rls.input_limit = (tvid_real_t)(((a >> 5) & 1U) ? 1e4 : 10.0);
    for (uint32_t i = 0U; i < 4U; i++)
    {
        if ((a >> 6) & 1U)
        {
            cfg->rls.theta0[i] = (tvid_real_t)((double)(int8_t)fuzz_u8(in) / 32.0);
        }
    }
#if !defined(TVID_FUZZ_UNBOUNDED)
    /* Conditioning domain (ASSURANCE.md, finding F1): the conventional covariance update loses
     * positive definiteness once lambda / |phi|^2 falls below eps times the largest entry of P,
     * so accepted inputs are kept within sqrt(lambda / (4 eps trace_max)). */
    const double eps = TVID_REAL_FLOAT ? 1.1920929e-7 : 2.220446049250313e-16;
    const double bound = sqrt((double)cfg->rls.lambda / (4.0 * eps * (double)cfg->rls.trace_max));
    if (!ud && ((double)cfg->rls.input_limit > bound)) /* the UD form: not narrowed */
    {
        cfg->rls.input_limit = (tvid_real_t)bound;
    }
#endif
    cfg->detect_start = fuzz_u8(in);
    cfg->n_detectors = fuzz_u8(in) % ((uint32_t)TVID_DETECTORS_MAX + 1U);
    for (uint32_t i = 0U; i < cfg->n_detectors; i++)
    {
        const uint8_t b = fuzz_u8(in);
        tvid_detect_config_t *d = &cfg->det[i];
        cfg->det_param[i] = (tvid_param_t)((uint32_t)b % 5U); /* Ke Kedot zeta omega TL */
        d->kind = (tvid_detect_kind_t)((b >> 2) % 3U);
        d->side = (tvid_side_t)((b >> 4) % 3U);
        d->delta = (tvid_real_t)((double)fuzz_u8(in) / 512.0);
        d->centre = (tvid_real_t)((double)(int8_t)fuzz_u8(in) / 64.0);
        d->threshold = (tvid_real_t)((double)fuzz_u8(in) / 64.0);
        d->dwell = fuzz_u8(in) % 32U;
        d->ma_len = 1U + (fuzz_u8(in) % (uint32_t)TVID_MA_LEN_MAX);
    }
    /* One more byte: bit 0 selects the closed-loop IV (tvid_iv.h), whose samples then carry
     * ft; it takes the RLS's model, start and limit (tvid_iv_init()) and is given its forgetting factor; bits 1 and 2 turn on its
     * tracking options (boost 0.98 for 300 samples, hold). */
    const uint32_t est = fuzz_u8(in);
    if ((est & 1U) != 0U)
    {
        cfg->estimator = TVID_ESTIMATOR_IV;
        cfg->iv.lambda = cfg->rls.lambda;
        cfg->iv.boost_lambda = ((est & 2U) != 0U) ? (tvid_real_t)0.98 : (tvid_real_t)0.0;
        cfg->iv.hold = (est & 4U) != 0U;
    }
    /* bits 3 and 4 of the same byte: with the uncertainty, every detector's gate (0 off) */
    static const double gates[4] = {0.0, 0.05, 0.2, 1.0};
    for (uint32_t i = 0U; cfg->sigma.enabled && (i < cfg->n_detectors); i++)
    {
        cfg->det_gate[i] = (tvid_real_t)gates[(est >> 3) & 3U];
    }
    /* bit 5: the innovation detector (tvid_innov.h), its reference the estimator's settings, one
     * direction (bit 6: a bank of two), warm-ups short enough for an input to reach the score;
     * bit 7: with no parameter detector and no uncertainty, the retrieval every 3rd sample */
    cfg->innov_enabled = ((est >> 5) & 1U) != 0U;
    cfg->innov.ref = cfg->rls;
    cfg->innov.n_dirs = 1U + ((est >> 6) & 1U);
    cfg->innov.dir[0][2] = (tvid_real_t)1.0;
    cfg->innov.dir[0][3] = (tvid_real_t)-1.0;
    cfg->innov.dir[1][0] = (tvid_real_t)0.5;
    cfg->innov.bin_len = 5U;
    cfg->innov.delay_bins = 3U;
    cfg->innov.ref_warm = 10U;
    cfg->innov.v_warm = 10U;
    cfg->innov.threshold = (tvid_real_t)2.0;
    cfg->innov.dwell = 3U;
    if (cfg->innov_enabled && (((est >> 7) & 1U) != 0U) && (cfg->n_detectors == 0U) && !cfg->sigma.enabled)
    {
        cfg->retrieve_every = 3U;
    }
}

#endif /* TVID_FUZZ_PIPELINE_CONFIG_H */
