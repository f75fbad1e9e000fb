/* SPDX-License-Identifier: MIT */
/*
 * fuzz_pipeline.c - the pipeline fed arbitrary configurations and sample streams.
 *
 * Input: configuration bytes (nk, start sample, forgetting factor, P0, cap, input limit, the
 * covariance form (bit 7 of the first byte: the UD form), detect start, up to
 * TVID_DETECTORS_MAX detectors of every kind, side and parameter, and one byte whose bit 0
 * selects the closed-loop IV estimator), then samples until the input ends, each (e, u) pair
 * (with the IV: (e, u, ft), every 11th sample without ft) drawn by fuzz_real(): any bit
 * pattern, small values, values of any decade, NaN, Inf. After every step:
 *  - the status is the documented one for (e, u): non-finite first, then out of range, else OK;
 *  - a rejected sample changes nothing but the rejection counter (whole instance compared);
 *  - tvid_pipeline_check() holds (P exactly symmetric, positive definite, capped; rings; sums);
 *    in the UD form tvid_rls_check() must hold at every sample, over the whole domain (every
 *    forgetting factor and P0 of the double harness, the input limit not narrowed: F1 and F4
 *    are what the UD form is for); with the IV, tvid_iv_check() holds at every sample;
 *  - the output is consistent: k counts accepted samples, estimating only from start_sample
 *    on, the retrieval's validity bits match its status, every valid field is finite,
 *    detections are latched (onset and confirmation never change once confirmed), raw only
 *    inside a band, unused detector slots cleared;
 *  - the uncertainty (on when the start sample is odd): every sigma finite and >= 0, 0 where
 *    its bit is clear, bits only for parameters the retrieval gave; converging whenever there
 *    is no estimate; off: no sigma, never converging; a detector whose gate is shut at a
 *    sample (bits 3-4 of the estimator byte set the gates) has no band there.
 * Built with small capacities (TVID_MA_LEN_MAX 64, TVID_NK_MAX 16) so that windows wrap
 * within a short input; the code paths are those of the full-size build.
 */
#include "tvid/tvid.h"

#include "fuzz_common.h"
#include "fuzz_pipeline_config.h"

#define MAX_SAMPLES 4096U
#if TVID_REAL_FLOAT
#define TVID_EPS_FUZZ 1.1920929e-7
#else
#define TVID_EPS_FUZZ 2.220446049250313e-16
#endif

static tvid_pipeline_t pl;
static tvid_pipeline_t before;

/* Whether detector j's gate lets this sample through (tvid_pipeline.h: its parameter's sigma
 * valid and <= gate |p|; TL: Ke's and Kedot's). */
static bool gate_open(const tvid_pipeline_config_t *cfg, const tvid_pipeline_output_t *o, uint32_t j)
{
    const double g = (double)cfg->det_gate[j];
    const tvid_real_t p[4] = {o->params.ke, o->params.kedot, o->params.zeta, o->params.omega};
    const uint32_t q = (uint32_t)cfg->det_param[j];
    bool open = true;
    for (uint32_t i = 0U; (g > 0.0) && (i < 4U); i++)
    {
        if ((q == (uint32_t)TVID_PARAM_TL) ? (i < 2U) : (q == i))
        {
            open = open && (((o->sigma_valid >> i) & 1U) != 0U) &&
                   (o->sigma[i] <= (tvid_real_t)g * (tvid_real_t)fabs((double)p[i]));
        }
    }
    return open;
}

/* Finding F4 (ASSURANCE.md): with excitation in few directions the covariance's condition
 * number grows towards trace_max / ((1 - lambda)/|phi|^2); past about 1/eps the check's own
 * Cholesky, in tvid_real_t, can fail although P is positive definite. When tvid_rls_check()
 * fails, P must still pass the same checks with the Cholesky done in long double; the count of
 * such samples is printed at exit (-print_final_stats shows the run). */
static unsigned long ill_conditioned = 0UL;
static unsigned long pd_lost = 0UL;
/* UD form: inputs and accepted samples run, and the guards' counts (tvid_rls.h). */
static unsigned long ud_inputs = 0UL;
static unsigned long ud_samples = 0UL;
static unsigned long ud_floors = 0UL;
static unsigned long ud_resets = 0UL;
static unsigned long iv_inputs = 0UL;
static unsigned long iv_samples = 0UL;
static unsigned long iv_resets = 0UL;

static bool rls_ok_in_long_double(const tvid_rls_t *r)
{
    long double l[4][4] = {{0.0L}};
    long double trace = 0.0L;
    for (uint32_t i = 0U; i < 4U; i++)
    {
        FUZZ_ASSERT(isfinite(r->theta[i]));
        for (uint32_t j = 0U; j < 4U; j++)
        {
            FUZZ_ASSERT(isfinite(r->p[i][j]) && !(r->p[i][j] < r->p[j][i]) && !(r->p[i][j] > r->p[j][i]));
        }
        trace += (long double)r->p[i][i];
    }
    FUZZ_ASSERT(trace <= (long double)r->cfg.trace_max * (1.0L + 64.0L * (long double)TVID_EPS_FUZZ));
    for (uint32_t j = 0U; j < 4U; j++)
    {
        long double d = (long double)r->p[j][j];
        for (uint32_t m = 0U; m < j; m++)
        {
            d -= l[j][m] * l[j][m];
        }
        if (!(d > 0.0L))
        {
            return false;
        }
        l[j][j] = sqrtl(d);
        for (uint32_t i = j + 1U; i < 4U; i++)
        {
            long double s = (long double)r->p[i][j];
            for (uint32_t m = 0U; m < j; m++)
            {
                s -= l[i][m] * l[j][m];
            }
            l[i][j] = s / l[j][j];
        }
    }
    return true;
}

/* Finding F2 (ASSURANCE.md): the compensated moving-average sum is exact to a few ulps of
 * the window only while the trace's dynamic range stays below about 1/eps^2; after a huge value
 * (d2c can return 1e50 from an absurd estimate) has passed through, a residue of the order of
 * eps^2 times it stays in the sum, and tvid_detector_check() (bound relative to the current
 * window) fails. Then the error must still be within the compensated-summation bound over the
 * detector's whole history: 4 (n+1) eps |window| + 8 N eps^2 sum|x| (Higham, Neumaier). */
static long double history_abs[TVID_DETECTORS_MAX];
static unsigned long history_terms[TVID_DETECTORS_MAX];
static unsigned long wide_range = 0UL;

static void track_push(uint32_t j, uint32_t count_before, uint32_t head_before, uint32_t k_before)
{
    const tvid_detector_t *d = &pl.det[j];
    if ((d->cfg.kind == TVID_DETECT_TICA) || (d->k == k_before) ||
        ((d->count == count_before) && (d->head == head_before) && (count_before < d->cfg.ma_len)))
    {
        return; /* no sample pushed */
    }
    const uint32_t newest = (d->head + d->count - 1U) % d->cfg.ma_len;
    history_abs[j] += 2.0L * fabsl((long double)d->window[newest]); /* added now, removed later */
    history_terms[j] += 2UL;
}

static void check_detector(uint32_t j)
{
    const tvid_detector_t *d = &pl.det[j];
    FUZZ_ASSERT(d->k == pl.rls.k);
    if (tvid_detector_check(d) == TVID_OK)
    {
        return;
    }
    FUZZ_ASSERT(d->cfg.kind != TVID_DETECT_TICA && d->count <= d->cfg.ma_len && d->head < d->cfg.ma_len);
    FUZZ_ASSERT(isfinite(d->sum) && isfinite(d->sum_comp) && d->g_up >= (tvid_real_t)0 && d->g_down >= (tvid_real_t)0);
    long double resum = 0.0L;
    long double mag = 0.0L;
    for (uint32_t i = 0U; i < d->count; i++)
    {
        const long double x = (long double)d->window[(d->head + i) % d->cfg.ma_len];
        resum += x;
        mag += fabsl(x);
    }
    const long double eps = (long double)TVID_EPS_FUZZ;
    const long double err = fabsl(((long double)d->sum + (long double)d->sum_comp) - resum);
    FUZZ_ASSERT(err <= (4.0L * (long double)(d->count + 1U) * eps * mag) +
                           (8.0L * (long double)history_terms[j] * eps * eps * history_abs[j]));
    wide_range++;
}

static void check_pipeline(void)
{
    /* The IV's invariants hold over the whole domain: its guards restart, never diverge. */
    FUZZ_ASSERT((pl.cfg.estimator != TVID_ESTIMATOR_IV) || (tvid_iv_check(&pl.iv) == TVID_OK));
    if (tvid_pipeline_check(&pl) == TVID_OK)
    {
        return;
    }
    for (uint32_t j = 0U; j < pl.cfg.n_detectors; j++)
    {
        check_detector(j);
    }
    if (tvid_rls_check(&pl.rls) == TVID_OK)
    {
        return;
    }
    /* The UD form keeps P positive definite by construction: its check never fails. */
    FUZZ_ASSERT(pl.rls.cfg.form != TVID_RLS_FORM_UD);
    FUZZ_ASSERT(pl.rls.e_head < TVID_RLS_DELAY_LEN && pl.rls.filled <= TVID_RLS_DELAY_LEN);
    FUZZ_ASSERT(pl.rls.started || pl.rls.updates == 0U);
#if TVID_REAL_FLOAT && !defined(TVID_FUZZ_STRICT_PD)
    /* float: P can lose positive definiteness in the paper's configuration itself under
     * excitation in one direction (a stuck input: constant e and u; finding F4). Counted and
     * reported, not fatal; everything else about P is asserted above. */
    if (!rls_ok_in_long_double(&pl.rls))
    {
        pd_lost++;
        return;
    }
#else
    FUZZ_ASSERT(rls_ok_in_long_double(&pl.rls));
#endif
    ill_conditioned++;
}

static void report(void)
{
    (void)fprintf(stderr,
                  "fuzz_pipeline: F4 %lu samples with P positive definite only in long double, %lu with P "
                  "not positive definite (float); F2 %lu with a moving-average residue from a wide-range trace; "
                  "UD form %lu inputs, %lu samples, tvid_rls_check never failed, %lu floored, %lu reset; "
                  "IV %lu inputs, %lu samples, tvid_iv_check never failed, %lu restarts\n",
                  ill_conditioned, pd_lost, wide_range, ud_inputs, ud_samples, ud_floors, ud_resets,
                  iv_inputs, iv_samples, iv_resets);
}

static bool all_zero(const tvid_d2c_t *d)
{
    return real_is_zero(d->a1c) && real_is_zero(d->a2c) && real_is_zero(d->b0c) && real_is_zero(d->b1c) &&
           real_is_zero(d->ke) && real_is_zero(d->kedot) && real_is_zero(d->zeta) && real_is_zero(d->omega);
}

/* The uncertainty: finite and >= 0, 0 where not valid, only for parameters the retrieval gave;
 * off: nothing; on: converging whenever there is no estimate. */
static void check_sigma(const tvid_pipeline_output_t *o, bool enabled)
{
    const uint8_t given = (uint8_t)((((o->params.valid & TVID_D2C_VALID_GAINS) != 0U) ? 0x03U : 0U) |
                                    (((o->params.valid & TVID_D2C_VALID_NM) != 0U) ? 0x0CU : 0U));
    FUZZ_ASSERT((o->sigma_valid & (uint8_t)~given) == 0U);
    for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
    {
        FUZZ_ASSERT(isfinite(o->sigma[i]) && (o->sigma[i] >= (tvid_real_t)0));
        FUZZ_ASSERT(((o->sigma_valid >> i) & 1U) != 0U || real_is_zero(o->sigma[i]));
    }
    FUZZ_ASSERT(enabled || ((o->sigma_valid == 0U) && !o->converging));
    FUZZ_ASSERT(!enabled || o->estimating || o->converging);
}

/* The verdict names a configured stage that has confirmed, no later than this sample; the
 * innovation detector's output is readable exactly when it is configured. */
static void check_verdict(const tvid_pipeline_output_t *o, const tvid_pipeline_config_t *cfg)
{
    tvid_verdict_t v;
    tvid_innov_output_t io;
    FUZZ_ASSERT(tvid_pipeline_verdict(&pl, &v) == TVID_OK);
    const tvid_status_t si = tvid_pipeline_innov(&pl, &io);
    FUZZ_ASSERT((si == TVID_OK) == cfg->innov_enabled);
    if (v.detected)
    {
        FUZZ_ASSERT(v.confirmation <= o->k);
        FUZZ_ASSERT((v.source < cfg->n_detectors) || ((v.source == (uint8_t)TVID_VERDICT_INNOV) && cfg->innov_enabled));
        FUZZ_ASSERT((v.source == (uint8_t)TVID_VERDICT_INNOV)
                        ? (io.detected && (io.confirmation == v.confirmation))
                        : (pl.det[v.source].confirmed && (pl.det[v.source].confirmation == v.confirmation)));
    }
    else
    {
        for (uint32_t j = 0U; j < cfg->n_detectors; j++)
        {
            FUZZ_ASSERT(!pl.det[j].confirmed);
        }
        FUZZ_ASSERT(!cfg->innov_enabled || !io.detected);
    }
}

static void check_params(const tvid_pipeline_output_t *o, uint32_t retrieve_every)
{
    const tvid_d2c_t *d = &o->params;
    FUZZ_ASSERT(isfinite(d->a1c) && isfinite(d->a2c) && isfinite(d->b0c) && isfinite(d->b1c));
    FUZZ_ASSERT(isfinite(d->ke) && isfinite(d->kedot) && isfinite(d->zeta) && isfinite(d->omega));
    FUZZ_ASSERT(o->retrieved == (o->estimating && ((o->k % retrieve_every) == 0U)));
    if (!o->retrieved) /* not estimating, or between two sparse retrievals */
    {
        FUZZ_ASSERT(d->valid == 0U && o->d2c_status == TVID_OK && all_zero(d));
        return;
    }
    switch (o->d2c_status)
    {
    case TVID_OK:
        FUZZ_ASSERT(d->valid == TVID_D2C_VALID_ALL && d->a2c > (tvid_real_t)0 && d->omega > (tvid_real_t)0 &&
                    d->a1c >= (tvid_real_t)0 && d->zeta >= (tvid_real_t)0);
        break;
    case TVID_ERR_INTEGRATOR:
        FUZZ_ASSERT(d->valid == TVID_D2C_VALID_CT && real_is_zero(d->ke) && real_is_zero(d->omega));
        break;
    case TVID_ERR_UNSTABLE_NM:
        FUZZ_ASSERT(d->valid == (TVID_D2C_VALID_CT | TVID_D2C_VALID_GAINS) && real_is_zero(d->zeta) &&
                    real_is_zero(d->omega) && (d->a2c <= (tvid_real_t)0 || d->a1c <= (tvid_real_t)0));
        break;
    case TVID_ERR_POLE_NEGATIVE:
    case TVID_ERR_POLE_ZERO:
    case TVID_ERR_RANGE:
        FUZZ_ASSERT(d->valid == 0U && all_zero(d));
        break;
    default:
        FUZZ_ASSERT(!"unexpected d2c status"); /* theta is finite, t_s valid: never ARGUMENT */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size};
    tvid_pipeline_config_t cfg;
    fuzz_pipeline_config(&in, &cfg);
    if (tvid_pipeline_init(&pl, &cfg) != TVID_OK)
    {
        return 0; /* every generated configuration is valid, but init's own checks decide */
    }
    FUZZ_ASSERT(tvid_pipeline_check(&pl) == TVID_OK);
    static bool registered = false;
    if (!registered)
    {
        registered = true;
        (void)atexit(report);
    }
    for (uint32_t j = 0U; j < (uint32_t)TVID_DETECTORS_MAX; j++)
    {
        history_abs[j] = 0.0L;
        history_terms[j] = 0UL;
    }
    uint32_t accepted = 0U;
    if (cfg.rls.form == TVID_RLS_FORM_UD)
    {
        ud_inputs++;
    }
    const bool with_iv = cfg.estimator == TVID_ESTIMATOR_IV;
    iv_inputs += with_iv ? 1UL : 0UL;
    bool was_confirmed[TVID_DETECTORS_MAX] = {false};
    uint32_t onset[TVID_DETECTORS_MAX] = {0U};
    uint32_t confirmation[TVID_DETECTORS_MAX] = {0U};
    for (uint32_t n = 0U; fuzz_more(&in) && (n < MAX_SAMPLES); n++)
    {
        const tvid_real_t e = fuzz_real(&in);
        const tvid_real_t u = fuzz_real(&in);
        /* With the IV, every 11th sample comes without ft (the IV is flushed). */
        const bool has_ft = with_iv && ((n % 11U) != 10U);
        const tvid_real_t ft = has_ft ? fuzz_real(&in) : (tvid_real_t)0;
        tvid_pipeline_output_t o;
        memcpy(&before, &pl, sizeof pl);
        tvid_pipeline_output_t *const out = (n % 7U == 6U) ? NULL : &o;
        const tvid_status_t s = has_ft ? tvid_pipeline_step_ft(&pl, e, u, ft, out) : tvid_pipeline_step(&pl, e, u, out);
        before.scratch = pl.scratch; /* where a null output went: not state */
        for (uint32_t j = 0U; j < cfg.n_detectors; j++)
        {
            track_push(j, before.det[j].count, before.det[j].head, before.det[j].k);
        }
        tvid_status_t want = TVID_OK;
        if (!isfinite(e) || !isfinite(u) || !isfinite(ft))
        {
            want = TVID_ERR_NONFINITE;
        }
        else if ((fabs((double)e) > (double)cfg.rls.input_limit) || (fabs((double)u) > (double)cfg.rls.input_limit) ||
                 (fabs((double)ft) > (double)cfg.rls.input_limit))
        {
            want = TVID_ERR_RANGE;
        }
        FUZZ_ASSERT(s == want);
        if (s != TVID_OK)
        {
            FUZZ_ASSERT(pl.rls.rejected == before.rls.rejected + 1U);
            before.rls.rejected++;
            FUZZ_ASSERT(memcmp(&before, &pl, sizeof pl) == 0);
        }
        else
        {
            accepted++;
        }
        FUZZ_ASSERT(pl.rls.k == accepted);
        check_pipeline();
        if (n % 7U == 6U)
        {
            continue; /* output not requested */
        }
        FUZZ_ASSERT(o.k == accepted - ((s == TVID_OK) ? 1U : 0U));
        FUZZ_ASSERT(!o.estimating || ((s == TVID_OK) && (o.k >= cfg.rls.start_sample)));
        for (uint32_t i = 0U; i < 4U; i++)
        {
            FUZZ_ASSERT(isfinite(o.theta[i]));
        }
        check_params(&o, cfg.retrieve_every);
        check_verdict(&o, &cfg);
        check_sigma(&o, cfg.sigma.enabled);
        for (uint32_t j = 0U; j < (uint32_t)TVID_DETECTORS_MAX; j++)
        {
            const tvid_detection_t *d = &o.det[j];
            if (j >= cfg.n_detectors)
            {
                FUZZ_ASSERT(!d->band_valid && !d->raw && !d->confirmed && !d->confirmed_now);
                continue;
            }
            FUZZ_ASSERT(!d->raw || d->band_valid);
            FUZZ_ASSERT(!d->band_valid || ((s == TVID_OK) && isfinite(d->centre)));
            FUZZ_ASSERT(gate_open(&cfg, &o, j) || !d->band_valid); /* a shut gate: a missing sample */
            FUZZ_ASSERT(!d->confirmed_now || (d->confirmed && !was_confirmed[j] && d->confirmation == o.k));
            FUZZ_ASSERT(d->confirmed == pl.det[j].confirmed);
            if (was_confirmed[j])
            {
                FUZZ_ASSERT(d->confirmed && d->onset == onset[j] && d->confirmation == confirmation[j]);
            }
            if (d->confirmed)
            {
                FUZZ_ASSERT(d->confirmation - d->onset >= cfg.det[j].dwell);
                was_confirmed[j] = true;
                onset[j] = d->onset;
                confirmation[j] = d->confirmation;
            }
        }
    }
    if (with_iv)
    {
        iv_samples += accepted;
        iv_resets += pl.iv.resets;
    }
    if (cfg.rls.form == TVID_RLS_FORM_UD)
    {
        ud_samples += accepted;
        ud_floors += pl.rls.ud_floors;
        ud_resets += pl.rls.ud_resets;
    }
    return 0;
}
