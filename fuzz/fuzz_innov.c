/* SPDX-License-Identifier: MIT */
/*
 * fuzz_innov.c - the innovation detector (tvid_innov.h) on arbitrary configurations and samples.
 * Input: a configuration (the reference's lambda, p0, form, nk, start; n_dirs and each direction
 * by fuzz_real(), so also zero or non-finite ones; bin_len, delay_bins, warm-ups, lambda_s,
 * lambda_v, threshold, dwell, detect_start), then (e, u) pairs by fuzz_real().
 * Invariants: init succeeds exactly when tvid_innov_config_check() does and a failed init
 * leaves the instance untouched; after every step tvid_innov_check(); a rejected sample
 * (status as the RLS documents) changes nothing but the two rejection counters; the output
 * is the instance's; not valid means T = 0 and no raw; raw means valid, T above the threshold
 * and k >= detect_start; a detection, once confirmed, keeps its onset and confirmation.
 */
#include "tvid/tvid.h"

#include "fuzz_common.h"

static tvid_real_t unit_from(uint8_t b, double lo)
{
    /* lo .. just below 1 in 256 steps, never 1 (the lambdas' open interval) except for 255 -> 1 */
    return (b == 255U) ? (tvid_real_t)1.0 : (tvid_real_t)(lo + ((1.0 - lo) * (double)b / 256.0));
}

static unsigned long f4_ends = 0UL;

static void report(void)
{
    (void)fprintf(stderr, "fuzz_innov: %lu inputs ended by the reference RLS's finding F4\n", f4_ends);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static bool registered = false;
    if (!registered)
    {
        registered = (atexit(report) == 0);
    }
    fuzz_in_t in = {data, size};
    tvid_innov_config_t c;
    tvid_innov_config_default(&c);
    const uint8_t a = fuzz_u8(&in);
    c.ref.lambda = unit_from(fuzz_u8(&in), 0.9);
    c.ref.p0 = (tvid_real_t)((a & 1U) ? 1e4 : 10.0);
    c.ref.trace_max = tvid_rls_trace_max_default(c.ref.p0);
    c.ref.form = ((a & 2U) != 0U) ? TVID_RLS_FORM_UD : TVID_RLS_FORM_CONVENTIONAL;
#if TVID_REAL_FLOAT
    /* float: the reference in the float default's UD form; the conventional form's float finding
     * (ASSURANCE.md F1/F4, P indefinite under reachable inputs) is the RLS's, fuzzed by fuzz_pipeline */
    c.ref.form = TVID_RLS_FORM_UD;
#endif
    c.ref.nk = 1U + (fuzz_u8(&in) % TVID_NK_MAX);
    c.ref.start_sample = fuzz_u8(&in) % 64U;
    c.n_dirs = fuzz_u8(&in) % (TVID_INNOV_DIRS_MAX + 1U);
    for (uint32_t j = 0U; j < c.n_dirs; j++)
    {
        for (uint32_t i = 0U; i < 4U; i++)
        {
            c.dir[j][i] = fuzz_real(&in);
        }
    }
    c.bin_len = fuzz_u8(&in) % 17U;
    c.delay_bins = fuzz_u8(&in) % (TVID_INNOV_DELAY_MAX + 2U);
    c.ref_warm = fuzz_u8(&in) % 64U;
    c.v_warm = fuzz_u8(&in) % 64U;
    c.lambda_s = unit_from(fuzz_u8(&in), 0.0);
    c.lambda_v = unit_from(fuzz_u8(&in), 0.5);
    c.threshold = (tvid_real_t)((double)fuzz_u8(&in) / 16.0);
    c.dwell = fuzz_u8(&in) % 17U;
    c.detect_start = fuzz_u8(&in);

    tvid_innov_t inn;
    memset(&inn, 0x5A, sizeof inn);
    tvid_innov_t untouched = inn;
    const bool ok = tvid_innov_config_check(&c) == TVID_OK;
    FUZZ_ASSERT((tvid_innov_init(&inn, &c) == TVID_OK) == ok);
    if (!ok)
    {
        FUZZ_ASSERT(memcmp(&inn, &untouched, sizeof inn) == 0);
        return 0;
    }
    FUZZ_ASSERT(tvid_innov_check(&inn) == TVID_OK);
    bool detected = false;
    uint32_t onset = 0U;
    uint32_t confirmation = 0U;
    for (uint32_t n = 0U; fuzz_more(&in) && (n < 4096U); n++)
    {
        const tvid_real_t e = fuzz_real(&in);
        const tvid_real_t u = fuzz_real(&in);
        const tvid_innov_t before = inn;
        tvid_innov_output_t o;
        const tvid_status_t s = tvid_innov_step(&inn, e, u, &o);
        if ((tvid_innov_check(&inn) != TVID_OK) && (tvid_rls_check(&inn.ref) != TVID_OK) &&
            (c.ref.form == TVID_RLS_FORM_CONVENTIONAL))
        {
            /* the reference's own finding F4 (double, a stuck input): its check's Cholesky fails at a
             * condition number past 1/eps; fuzz_pipeline asserts what holds then. Counted, the input ends. */
            f4_ends++;
            return 0;
        }
        FUZZ_ASSERT(tvid_innov_check(&inn) == TVID_OK);
        FUZZ_ASSERT((memcmp(&o.stat, &inn.out.stat, sizeof o.stat) == 0) && (o.dir == inn.out.dir) &&
                    (o.valid == inn.out.valid) && (o.raw == inn.out.raw) && (o.detected == inn.out.detected) &&
                    (o.onset == inn.out.onset) && (o.confirmation == inn.out.confirmation)); /* fields: no padding */
        if (!isfinite(e) || !isfinite(u))
        {
            FUZZ_ASSERT(s == TVID_ERR_NONFINITE);
        }
        else if ((fabs((double)e) > (double)c.ref.input_limit) || (fabs((double)u) > (double)c.ref.input_limit))
        {
            FUZZ_ASSERT(s == TVID_ERR_RANGE);
        }
        else
        {
            FUZZ_ASSERT(s == TVID_OK);
        }
        if (s != TVID_OK)
        {
            tvid_innov_t fixed = inn;
            FUZZ_ASSERT((fixed.rejected == before.rejected + 1U) && (fixed.ref.rejected == before.ref.rejected + 1U));
            fixed.rejected = before.rejected;
            fixed.ref.rejected = before.ref.rejected;
            FUZZ_ASSERT(memcmp(&fixed, &before, sizeof fixed) == 0);
            continue;
        }
        FUZZ_ASSERT(o.valid || (real_is_zero(o.stat) && !o.raw));
        FUZZ_ASSERT(!o.raw || (o.valid && (o.stat > c.threshold) && (before.k >= c.detect_start)));
        if (detected)
        {
            FUZZ_ASSERT(o.detected && (o.onset == onset) && (o.confirmation == confirmation));
        }
        else if (o.detected)
        {
            detected = true;
            onset = o.onset;
            confirmation = o.confirmation;
            FUZZ_ASSERT(confirmation == before.k);
        }
    }
    return 0;
}
