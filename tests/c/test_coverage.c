/* SPDX-License-Identifier: MIT */
/*
 * test_coverage.c - the paths the module tests leave out, each with its contract checked
 * (ASSURANCE.md: the ctest suite alone covers 100 % of libtvid's lines).
 *
 * - CUSUM detectors in C: a mean shift whose alarm sample, change-time estimate and
 *   confirmation are known exactly, on every side; CUSUM configuration checks.
 * - Invariant checks fed each kind of corruption they exist to catch: asymmetric and
 *   indefinite P, ring indices out of range, a started flag that contradicts the update count,
 *   non-finite or negative detector sums.
 * - A moving-average ring that wraps while it is still filling (a valid ring state the API
 *   reaches only through the instance's own fields).
 * - tvid_d2c at the edges of the floating-point range: sweeps of the sample time and of the
 *   numerator's magnitude until the results overflow; the contract (never a non-finite value:
 *   TVID_ERR_RANGE with every field 0, or a valid finite result) at every point; a pole that
 *   rounds onto the origin.
 */
#include "tvid_test.h"

#include <stdlib.h>

static tvid_detect_config_t cusum_cfg(tvid_side_t side, double delta, double h, uint32_t dwell, uint32_t len)
{
    tvid_detect_config_t c;
    memset(&c, 0, sizeof(c));
    c.kind = TVID_DETECT_CUSUM;
    c.side = side;
    c.delta = (tvid_real_t)delta;
    c.centre = (tvid_real_t)0;
    c.threshold = (tvid_real_t)h;
    c.dwell = dwell;
    c.ma_len = len;
    return c;
}

/* Ten samples at `base` fill the window, ten more keep g+ and g- at zero, then a step to
 * `after`. Returns the first confirmed output (or the last one). */
static tvid_detection_t cusum_run(tvid_side_t side, double after, uint32_t dwell, uint32_t *confirmed_at)
{
    tvid_detector_t d;
    tvid_detection_t out;
    memset(&out, 0, sizeof(out));
    const tvid_detect_config_t c = cusum_cfg(side, 0.1, 0.5, dwell, 10U);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    *confirmed_at = 0U;
    for (uint32_t k = 0U; k < 60U; k++)
    {
        const double p = (k < 20U) ? 1.0 : after;
        tvid_detector_step(&d, (tvid_real_t)p, true, &out);
        CHECK_EQ_INT(out.band_valid, k >= 10U);
        CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
        if (out.confirmed_now)
        {
            *confirmed_at = k;
            break;
        }
    }
    return out;
}

static void test_cusum(void)
{
    uint32_t at = 0U;
    /* Up: g+ = 0.4 at k = 20 (dev 0.5 - slack 0.1), 0.75 > h at k = 21; g+ was last zero at
     * k = 19, so the change-time estimate is 20. */
    tvid_detection_t o = cusum_run(TVID_SIDE_ABOVE, 1.5, 0U, &at);
    CHECK_EQ_INT(at, 21);
    CHECK(o.confirmed && o.raw);
    CHECK_EQ_INT(o.onset, 20);
    CHECK_EQ_INT(o.confirmation, 21);
    o = cusum_run(TVID_SIDE_BOTH, 1.5, 0U, &at);
    CHECK_EQ_INT(at, 21);
    CHECK_EQ_INT(o.onset, 20);
    /* Down, on the two sides that watch it: the estimate comes from g-. */
    o = cusum_run(TVID_SIDE_BELOW, 0.5, 0U, &at);
    CHECK_EQ_INT(at, 21);
    CHECK_EQ_INT(o.onset, 20);
    o = cusum_run(TVID_SIDE_BOTH, 0.5, 0U, &at);
    CHECK_EQ_INT(at, 21);
    CHECK_EQ_INT(o.onset, 20);
    /* The wrong side never fires. */
    o = cusum_run(TVID_SIDE_BELOW, 1.5, 0U, &at);
    CHECK(!o.confirmed && !o.raw);
    CHECK_EQ_INT(at, 0);
    o = cusum_run(TVID_SIDE_ABOVE, 0.5, 0U, &at);
    CHECK(!o.confirmed);
    /* A dwell counts from the alarm (k = 21); the onset stays the change estimate. */
    o = cusum_run(TVID_SIDE_ABOVE, 1.5, 5U, &at);
    CHECK_EQ_INT(at, 26);
    CHECK_EQ_INT(o.onset, 20);
    CHECK_EQ_INT(o.confirmation, 26);

    /* Configuration: the decision interval must be finite and >= 0. */
    tvid_detector_t d;
    tvid_detect_config_t c = cusum_cfg(TVID_SIDE_BOTH, 0.1, -0.5, 0U, 10U);
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_ERR_ARGUMENT);
    c.threshold = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.threshold = (tvid_real_t)0;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.ma_len = 0U;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    /* The CUSUM's centre is its moving average: reported as such. */
    c = cusum_cfg(TVID_SIDE_BOTH, 0.1, 0.5, 0U, 4U);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    tvid_real_t m = (tvid_real_t)-1;
    CHECK_STATUS(tvid_detector_centre(&d, &m), TVID_ERR_RANGE);
    for (int k = 0; k < 4; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)2, true, NULL);
    }
    CHECK_STATUS(tvid_detector_centre(&d, &m), TVID_OK);
    CHECK_NEAR(m, 2.0, 0.0);
}

static void test_detector_check_corruption(void)
{
    tvid_detector_t d;
    tvid_detector_t bad;
    const tvid_detect_config_t c = cusum_cfg(TVID_SIDE_BOTH, 0.1, 0.5, 0U, 8U);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    for (int k = 0; k < 20; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)(0.5 + (0.01 * (double)(k % 3))), true, NULL);
    }
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    bad = d;
    bad.sum = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_detector_check(&bad), TVID_ERR_INVARIANT);
    bad = d;
    bad.sum_comp = (tvid_real_t)INFINITY;
    CHECK_STATUS(tvid_detector_check(&bad), TVID_ERR_INVARIANT);
    bad = d;
    bad.g_up = (tvid_real_t)-1;
    CHECK_STATUS(tvid_detector_check(&bad), TVID_ERR_INVARIANT);
    bad = d;
    bad.g_down = (tvid_real_t)-1;
    CHECK_STATUS(tvid_detector_check(&bad), TVID_ERR_INVARIANT);
    bad = d;
    bad.head = 8U;
    CHECK_STATUS(tvid_detector_check(&bad), TVID_ERR_INVARIANT);
    bad = d;
    bad.sum += (tvid_real_t)1;
    CHECK_STATUS(tvid_detector_check(&bad), TVID_ERR_INVARIANT);
}

/* A ring whose oldest sample sits in the last slot wraps its next write to slot 0. */
static void test_ring_wrap_while_filling(void)
{
    tvid_detector_t d;
    tvid_detection_t out;
    tvid_detect_config_t c = cusum_cfg(TVID_SIDE_BOTH, 0.1, 0.5, 0U, 4U);
    c.kind = TVID_DETECT_MA;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    d.head = 3U;
    d.count = 1U;
    d.window[3] = (tvid_real_t)1;
    d.sum = (tvid_real_t)1;
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    tvid_detector_step(&d, (tvid_real_t)3, true, &out);
    CHECK(!out.band_valid);
    CHECK_EQ_INT(d.count, 2);
    CHECK_NEAR(d.window[0], 3.0, 0.0);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    tvid_real_t m = (tvid_real_t)0;
    CHECK_STATUS(tvid_detector_centre(&d, &m), TVID_ERR_RANGE);
    CHECK_NEAR(m, 2.0, 0.0);
}

static void test_rls_check_corruption(void)
{
    tvid_rls_t r;
    tvid_rls_t bad;
    tvid_rls_config_t c;
    tvid_rls_config_default(&c);
    c.start_sample = 0U;
    c.nk = 2U;
    /* The conventional form's check (P symmetric, Cholesky): the float default is the UD form,
     * whose storage these corruptions do not apply to (test_rls.c test_ud_contract has its own). */
    c.form = TVID_RLS_FORM_CONVENTIONAL;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    tt_rng_t rng = {7ULL};
    for (int k = 0; k < 200; k++)
    {
        CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)tt_rng_white(&rng), (tvid_real_t)tt_rng_white(&rng)), TVID_OK);
    }
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    /* Asymmetric, upper triangle larger. */
    bad = r;
    bad.p[0][1] = bad.p[1][0] + (tvid_real_t)1;
    CHECK_STATUS(tvid_rls_check(&bad), TVID_ERR_INVARIANT);
    /* Symmetric and finite but indefinite: the second Cholesky pivot is 1 - 4 < 0. */
    bad = r;
    for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
    {
        for (uint32_t j = 0U; j < TVID_RLS_NPARAM; j++)
        {
            bad.p[i][j] = (tvid_real_t)((i == j) ? 1.0 : 0.0);
        }
    }
    CHECK_STATUS(tvid_rls_check(&bad), TVID_OK);
    bad.p[0][1] = (tvid_real_t)2;
    bad.p[1][0] = (tvid_real_t)2;
    CHECK_STATUS(tvid_rls_check(&bad), TVID_ERR_INVARIANT);
    /* Ring indices out of range. */
    bad = r;
    bad.e_head = TVID_RLS_DELAY_LEN;
    CHECK_STATUS(tvid_rls_check(&bad), TVID_ERR_INVARIANT);
    bad = r;
    bad.filled = TVID_RLS_DELAY_LEN + 1U;
    CHECK_STATUS(tvid_rls_check(&bad), TVID_ERR_INVARIANT);
    /* Updates without having started. */
    bad = r;
    bad.started = false;
    CHECK_STATUS(tvid_rls_check(&bad), TVID_ERR_INVARIANT);
    bad.updates = 0U;
    CHECK_STATUS(tvid_rls_check(&bad), TVID_OK);
    /* A non-finite theta. */
    bad = r;
    bad.theta[2] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_rls_check(&bad), TVID_ERR_INVARIANT);
}

/* The d2c contract where it matters most: no input makes it return a non-finite value. */
static int d2c_contract_ok(const tvid_d2c_t *o, tvid_status_t s)
{
    const tvid_real_t f[8] = {o->a1c, o->a2c, o->b0c, o->b1c, o->ke, o->kedot, o->zeta, o->omega};
    int finite = 1;
    int zero = 1;
    for (int i = 0; i < 8; i++)
    {
        finite = finite && isfinite(f[i]);
        zero = zero && !((f[i] < (tvid_real_t)0) || (f[i] > (tvid_real_t)0));
    }
    if (s == TVID_ERR_RANGE)
    {
        return zero && (o->valid == 0U);
    }
    return finite;
}

static void test_d2c_overflow_sweeps(void)
{
    /* The docs/DESIGN.md vector, a slow real pair and a fast complex pair. */
    static const double shapes[3][4] = {{-1.91211305, 0.92427096, 0.04427659, -0.04318238},
                                        {-1.96, 0.9603, 0.02, -0.019},
                                        {-0.2, 0.9, 0.1, 0.05}};
    int ranges = 0;
    int oks = 0;
    for (int s = 0; s < 3; s++)
    {
        /* Shrinking sample times: a1c ~ 1/T, a2c ~ 1/T^2 overflow one after the other. */
        for (int e10 = 0; e10 <= 330; e10 += 3)
        {
            const tvid_real_t t_s = (tvid_real_t)pow(10.0, -(double)e10);
            tvid_real_t th[4];
            for (int i = 0; i < 4; i++)
            {
                th[i] = (tvid_real_t)shapes[s][i];
            }
            tvid_d2c_t o;
            const tvid_status_t st = tvid_d2c(th, t_s, &o);
            CHECK_MSG(d2c_contract_ok(&o, st), "shape %d T 1e-%d: status %d", s, e10, (int)st);
            ranges += st == TVID_ERR_RANGE;
            oks += st == TVID_OK;
        }
        /* Growing numerators, one sign pattern at a time: b0c, b1c, ke, kedot in turn. */
        for (int pattern = 0; pattern < 3; pattern++)
        {
            for (int e10 = 0; e10 <= 320; e10 += 2)
            {
                const double g = pow(10.0, (double)e10);
                tvid_real_t th[4];
                th[0] = (tvid_real_t)shapes[s][0];
                th[1] = (tvid_real_t)shapes[s][1];
                th[2] = (tvid_real_t)((pattern == 1) ? 0.0 : (shapes[s][2] * g));
                th[3] = (tvid_real_t)((pattern == 0) ? (-shapes[s][2] * g) : (shapes[s][3] * g));
                tvid_d2c_t o;
                const tvid_status_t st = tvid_d2c(th, (tvid_real_t)0.01, &o);
                CHECK_MSG(d2c_contract_ok(&o, st), "shape %d pattern %d g 1e%d: status %d", s, pattern, e10,
                          (int)st);
                ranges += st == TVID_ERR_RANGE;
                oks += st == TVID_OK;
            }
        }
    }
    CHECK(ranges > 0);
    CHECK(oks > 0);

    /* Poles 2.5 and 1e-20/2.5: in w = 1 - z the small pole rounds onto the origin. */
    tvid_real_t th[4] = {(tvid_real_t)-2.5, (tvid_real_t)1e-20, (tvid_real_t)0.05, (tvid_real_t)-0.04};
    tvid_d2c_t o;
    CHECK_STATUS(tvid_d2c(th, (tvid_real_t)0.01, &o), TVID_ERR_POLE_NEGATIVE);
    CHECK_EQ_INT(o.valid, 0);
}

int main(void)
{
    TT_RUN(test_cusum);
    TT_RUN(test_detector_check_corruption);
    TT_RUN(test_ring_wrap_while_filling);
    TT_RUN(test_rls_check_corruption);
    TT_RUN(test_d2c_overflow_sweeps);
    TT_MAIN_END();
}
