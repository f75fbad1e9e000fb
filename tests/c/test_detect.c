/* SPDX-License-Identifier: MIT */
/*
 * test_detect.c - MA and TICA band detectors with dwell time (tvid_detect), and the
 * scale-free kinds (TICA_REL, MA_REL, MA_SIGMA, CUSUM_SIGMA): dyadic hand-computed windows,
 * sides, dwell across invalid samples, s = 0 and s at rounding level, the 10^6-sample
 * exactness of s against a long double two-pass reference.
 *
 * Traces are constructed so that every answer is known exactly: onset and
 * confirmation indices of a step for dwell 0, 1 and 300, a run broken one
 * sample before confirmation, one-sided bands, invalid samples in the middle
 * of a run. The moving average is compared at every sample of a 10^7-sample
 * run (10^6 through an emulator) against a long double reference that is
 * re-summed exactly from its own copy of the window every 10007 samples, so
 * neither side's drift can hide.
 */
#include "tvid_test.h"

#include <inttypes.h>
#include <stdlib.h>

/* The long run's length. Under an emulator (qemu on the Cortex-M builds, valgrind: the
 * test tree defines TVID_TEST_EMULATED there) 10^6 samples, still 666 passes of the
 * 1500-sample window through the same code: memcheck and the target's arithmetic see every
 * path; the 10^7 run's drift bound is held natively (test-c, coverage, sanitizers). */
#ifdef TVID_TEST_EMULATED
#define TT_LONG_RUN 1000000U
#else
#define TT_LONG_RUN 10000000U
#endif

static tvid_detect_config_t tica_cfg(tvid_side_t side, double delta, double centre, uint32_t dwell)
{
    tvid_detect_config_t c;
    memset(&c, 0, sizeof(c));
    c.kind = TVID_DETECT_TICA;
    c.side = side;
    c.delta = (tvid_real_t)delta;
    c.centre = (tvid_real_t)centre;
    c.dwell = dwell;
    c.ma_len = 0U; /* ignored by TICA */
    return c;
}

static tvid_detect_config_t ma_cfg(tvid_side_t side, double delta, uint32_t dwell, uint32_t ma_len)
{
    tvid_detect_config_t c;
    memset(&c, 0, sizeof(c));
    c.kind = TVID_DETECT_MA;
    c.side = side;
    c.delta = (tvid_real_t)delta;
    c.centre = (tvid_real_t)0;
    c.dwell = dwell;
    c.ma_len = ma_len;
    return c;
}

/* ------------------------------------------------------------------------ */

static void test_config_validation(void)
{
    tvid_detector_t d;
    tvid_detector_t before;
    tvid_detection_t out;
    const tvid_detect_config_t good = ma_cfg(TVID_SIDE_BOTH, 0.02, 300U, 100U);
    CHECK_STATUS(tvid_detector_init(&d, &good), TVID_OK);
    for (int k = 0; k < 250; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)(0.1 + (0.001 * (double)(k % 7))), true, &out);
    }
    memcpy(&before, &d, sizeof(d));

    const tvid_real_t nan = (tvid_real_t)NAN;
    const tvid_real_t inf = (tvid_real_t)INFINITY;
    tvid_detect_config_t bad[20];
    const char *why[20];
    int n = 0;
#define BAD(expr, text) TT_BAD_CONFIG(tvid_detect_config_t, bad, why, n, good, expr, text)
    BAD(c->delta = (tvid_real_t)-0.01, "delta < 0");
    BAD(c->delta = nan, "delta NaN");
    BAD(c->delta = inf, "delta Inf");
    BAD(c->centre = nan, "centre NaN");
    BAD(c->centre = -inf, "centre -Inf");
    BAD(c->ma_len = 0U, "MA ma_len 0");
    BAD(c->ma_len = (uint32_t)TVID_MA_LEN_MAX + 1U, "MA ma_len > TVID_MA_LEN_MAX");
    BAD(c->ma_len = 0xFFFFFFFFU, "MA ma_len huge");
    BAD(c->kind = (tvid_detect_kind_t)3, "unknown kind 3");
    BAD((c->kind = TVID_DETECT_CUSUM, c->threshold = (tvid_real_t)-1), "CUSUM threshold < 0");
    BAD((c->kind = TVID_DETECT_CUSUM, c->threshold = nan), "CUSUM threshold NaN");
    BAD(c->kind = (tvid_detect_kind_t)-1, "unknown kind -1");
    BAD(c->side = (tvid_side_t)3, "unknown side 3");
    BAD(c->side = (tvid_side_t)-1, "unknown side -1");
    BAD((c->kind = TVID_DETECT_TICA, c->centre = nan), "TICA centre NaN");
    BAD((c->kind = TVID_DETECT_TICA, c->side = (tvid_side_t)9), "TICA unknown side");
#undef BAD
    for (int i = 0; i < n; i++)
    {
        CHECK_MSG(tvid_detect_config_check(&bad[i]) == TVID_ERR_ARGUMENT, "config_check accepted: %s", why[i]);
        CHECK_MSG(tvid_detector_init(&d, &bad[i]) == TVID_ERR_ARGUMENT, "init accepted: %s", why[i]);
        CHECK_MSG(memcmp(&before, &d, sizeof(d)) == 0, "init with %s modified the detector", why[i]);
    }
    /* Valid edges: delta 0, ma_len 1 and TVID_MA_LEN_MAX, TICA ignores ma_len (0 or huge). */
    tvid_detect_config_t ok = good;
    ok.delta = (tvid_real_t)0;
    CHECK_STATUS(tvid_detect_config_check(&ok), TVID_OK);
    ok = good;
    ok.ma_len = 1U;
    CHECK_STATUS(tvid_detect_config_check(&ok), TVID_OK);
    ok.ma_len = (uint32_t)TVID_MA_LEN_MAX;
    CHECK_STATUS(tvid_detect_config_check(&ok), TVID_OK);
    ok = tica_cfg(TVID_SIDE_BELOW, 0.06, 0.09, 300U);
    CHECK_STATUS(tvid_detect_config_check(&ok), TVID_OK);
    ok.ma_len = 0xFFFFFFFFU;
    CHECK_STATUS(tvid_detect_config_check(&ok), TVID_OK);

    /* Null pointers. */
    CHECK_STATUS(tvid_detect_config_check(NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_detector_init(NULL, &good), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_detector_init(&d, NULL), TVID_ERR_ARGUMENT);
    CHECK(memcmp(&before, &d, sizeof(d)) == 0);
    tvid_real_t mean = (tvid_real_t)1;
    CHECK_STATUS(tvid_detector_centre(NULL, &mean), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_detector_centre(&d, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_detector_check(NULL), TVID_ERR_ARGUMENT);
    tvid_detector_step(NULL, (tvid_real_t)1, true, &out); /* void: must not crash */
    tvid_detector_reset(NULL);
    tvid_detector_step(&d, (tvid_real_t)0.1, true, NULL); /* out may be NULL */
    CHECK_EQ_INT(d.k, before.k + 1U);
}

/*
 * A TICA step: p = centre for k < K0, centre + 2 delta from K0 on. Exact onset
 * K0 and confirmation K0 + dwell for dwell 0, 1, 300; confirmed_now only there.
 */
static void test_tica_step(void)
{
    const uint32_t K0 = 1000U;
    const uint32_t dwells[3] = {0U, 1U, 300U};
    for (int t = 0; t < 3; t++)
    {
        const uint32_t dwell = dwells[t];
        const tvid_detect_config_t c = tica_cfg(TVID_SIDE_BOTH, 0.02, 0.04, dwell);
        tvid_detector_t d;
        CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
        uint32_t n_now = 0U;
        for (uint32_t k = 0U; k < 2000U; k++)
        {
            const double p = (k < K0) ? 0.04 : 0.08;
            tvid_detection_t o;
            memset(&o, 0xFF, sizeof(o));
            tvid_detector_step(&d, (tvid_real_t)p, true, &o);
            CHECK(o.band_valid);
            CHECK_NEAR(o.centre, (tvid_real_t)0.04, 0.0);
            CHECK_MSG(o.raw == (k >= K0), "dwell %" PRIu32 " k %" PRIu32 ": raw %d", dwell, k, (int)o.raw);
            const bool conf = k >= (K0 + dwell);
            CHECK_MSG(o.confirmed == conf, "dwell %" PRIu32 " k %" PRIu32 ": confirmed %d", dwell, k, (int)o.confirmed);
            CHECK_MSG(o.confirmed_now == (k == (K0 + dwell)), "dwell %" PRIu32 " k %" PRIu32 ": confirmed_now", dwell,
                      k);
            n_now += o.confirmed_now ? 1U : 0U;
            if (conf)
            {
                CHECK_EQ_INT(o.onset, K0);
                CHECK_EQ_INT(o.confirmation, K0 + dwell);
            }
        }
        CHECK_EQ_INT(n_now, 1U);
        CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
        tvid_real_t mean;
        CHECK_STATUS(tvid_detector_centre(&d, &mean), TVID_OK);
        CHECK_NEAR(mean, (tvid_real_t)0.04, 0.0);
    }
}

/*
 * A run broken one sample before confirmation restarts: raw on K0 .. K0+dwell-1
 * (dwell samples), not raw at K0+dwell, raw again from K0+dwell+1: the confirmed
 * run is the second one. A later, longer run does not move the latch.
 */
static void test_interrupted_run(void)
{
    const uint32_t dwells[3] = {1U, 5U, 300U};
    for (int t = 0; t < 3; t++)
    {
        const uint32_t dwell = dwells[t];
        const uint32_t K0 = 500U;
        const uint32_t K1 = K0 + dwell + 1U; /* restart */
        const tvid_detect_config_t c = tica_cfg(TVID_SIDE_BOTH, 0.06, 0.09, dwell);
        tvid_detector_t d;
        CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
        for (uint32_t k = 0U; k < 3000U; k++)
        {
            double p = 0.09;
            if (((k >= K0) && (k < (K0 + dwell))) || ((k >= K1) && (k < 2000U)) || (k >= 2100U))
            {
                p = (k & 1U) ? 0.20 : -0.02; /* outside on either side: still one run (BOTH) */
            }
            tvid_detection_t o;
            tvid_detector_step(&d, (tvid_real_t)p, true, &o);
            CHECK_MSG(o.confirmed == (k >= (K1 + dwell)), "dwell %" PRIu32 " k %" PRIu32 ": confirmed %d", dwell, k,
                      (int)o.confirmed);
            if (o.confirmed)
            {
                CHECK_EQ_INT(o.onset, K1);
                CHECK_EQ_INT(o.confirmation, K1 + dwell);
            }
            /* raw keeps being reported after the confirmation */
            if (k >= 2100U)
            {
                CHECK(o.raw);
                CHECK(!o.confirmed_now);
            }
        }
        CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    }
}

/* One-sided bands ignore the other side; the band edge itself is not a detection (strict >). */
static void test_one_sided(void)
{
    const tvid_side_t sides[3] = {TVID_SIDE_BOTH, TVID_SIDE_ABOVE, TVID_SIDE_BELOW};
    for (int s = 0; s < 3; s++)
    {
        const tvid_detect_config_t c = tica_cfg(sides[s], 0.5, 0.0, 0U);
        tvid_detector_t d;
        CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
        const tvid_real_t edge = (tvid_real_t)0.5; /* exact in binary: p - centre == delta */
#if TVID_REAL_FLOAT
        const tvid_real_t just_above = nextafterf(edge, 1.0f);
#else
        const tvid_real_t just_above = nextafter(edge, 1.0);
#endif
        const tvid_real_t ps[6] = {edge, -edge, just_above, -just_above, (tvid_real_t)3, (tvid_real_t)-3};
        const bool up[6] = {false, false, true, false, true, false};
        const bool down[6] = {false, false, false, true, false, true};
        for (int i = 0; i < 6; i++)
        {
            tvid_detection_t o;
            tvid_detector_step(&d, ps[i], true, &o);
            const bool expect = (sides[s] == TVID_SIDE_BOTH)    ? (up[i] || down[i])
                                : (sides[s] == TVID_SIDE_ABOVE) ? up[i]
                                                                : down[i];
            CHECK_MSG(o.raw == expect, "side %d p %.9g: raw %d", (int)sides[s], (double)ps[i], (int)o.raw);
        }
    }
    /* A long excursion on the ignored side never confirms. */
    const tvid_detect_config_t c = tica_cfg(TVID_SIDE_BELOW, 0.06, 0.09, 10U);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    tvid_detection_t o;
    for (uint32_t k = 0U; k < 1000U; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)0.5, true, &o);
        CHECK(!o.raw);
    }
    CHECK(!o.confirmed);
    /* An MA band is one-sided the same way. */
    const tvid_detect_config_t cm = ma_cfg(TVID_SIDE_ABOVE, 0.02, 0U, 10U);
    CHECK_STATUS(tvid_detector_init(&d, &cm), TVID_OK);
    for (uint32_t k = 0U; k < 10U; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)0.04, true, &o);
    }
    tvid_detector_step(&d, (tvid_real_t)0.0, true, &o);
    CHECK(o.band_valid);
    CHECK(!o.raw);
    tvid_detector_step(&d, (tvid_real_t)0.1, true, &o);
    CHECK(o.raw);
}

/*
 * Invalid samples (valid == false, or a non-finite p) neither break nor extend
 * a run: the confirmation is still at onset + dwell; they are never raw and
 * never start a run.
 */
static void test_invalid_samples_in_run(void)
{
    const uint32_t K0 = 200U;
    const uint32_t dwell = 50U;
    const tvid_detect_config_t c = tica_cfg(TVID_SIDE_BOTH, 0.02, 0.04, dwell);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    for (uint32_t k = 0U; k < 400U; k++)
    {
        double p = (k >= K0) ? 0.5 : 0.04;
        bool valid = true;
        if ((k >= (K0 + 10U)) && (k < (K0 + 30U)))
        {
            valid = false; /* inside the run */
            p = 0.04;      /* an in-band value that would break the run if it were used */
        }
        if ((k >= 100U) && (k < 120U))
        {
            valid = false; /* before the run: huge values that would start one */
            p = 1e3;
        }
        if ((k == (K0 + 35U)) || (k == 130U))
        {
            p = (double)NAN; /* non-finite counts as invalid */
        }
        if (k == (K0 + 36U))
        {
            p = (double)INFINITY;
        }
        tvid_detection_t o;
        tvid_detector_step(&d, (tvid_real_t)p, valid, &o);
        const bool usable = valid && isfinite(p);
        if (!usable)
        {
            CHECK_MSG(!o.raw && !o.band_valid, "k %" PRIu32 ": invalid sample raw %d band_valid %d", k, (int)o.raw,
                      (int)o.band_valid);
            CHECK_NEAR(o.centre, 0.0, 0.0);
        }
        else
        {
            CHECK_MSG(o.raw == (k >= K0), "k %" PRIu32 ": raw %d", k, (int)o.raw);
        }
        CHECK_MSG(o.confirmed == (k >= (K0 + dwell)), "k %" PRIu32 ": confirmed %d", k, (int)o.confirmed);
        if (o.confirmed)
        {
            CHECK_EQ_INT(o.onset, K0);
            CHECK_EQ_INT(o.confirmation, K0 + dwell);
        }
    }
}

/*
 * MA: no band until ma_len valid samples; the centre is the mean of the previous
 * ma_len valid samples (p(k) itself excluded); invalid samples do not enter the
 * window: a detector fed extra invalid garbage matches one that never saw it.
 */
static void test_ma_window(void)
{
    const uint32_t len = 10U;
    const tvid_detect_config_t c = ma_cfg(TVID_SIDE_BOTH, 0.3, 0U, len);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    tvid_real_t mean = (tvid_real_t)5;
    CHECK_STATUS(tvid_detector_centre(&d, &mean), TVID_ERR_RANGE);
    CHECK_NEAR(mean, 0.0, 0.0); /* empty: 0 */
    /* Integers: every mean is exact in both precisions. */
    double hist[64];
    uint32_t n_valid = 0U;
    for (uint32_t k = 0U; k < 40U; k++)
    {
        const double p = (double)((k * 7U) % 11U);
        tvid_detection_t o;
        tvid_detector_step(&d, (tvid_real_t)p, true, &o);
        if (n_valid < len)
        {
            CHECK_MSG(!o.band_valid && !o.raw, "k %" PRIu32 ": band valid with %" PRIu32 " samples", k, n_valid);
            tvid_real_t partial;
            CHECK_STATUS(tvid_detector_centre(&d, &partial), (n_valid + 1U < len) ? TVID_ERR_RANGE : TVID_OK);
        }
        else
        {
            double ref = 0.0;
            for (uint32_t i = n_valid - len; i < n_valid; i++)
            {
                ref += hist[i];
            }
            ref /= (double)len;
            CHECK_MSG(o.band_valid, "k %" PRIu32 ": no band with %" PRIu32 " samples", k, n_valid);
            CHECK_REL(o.centre, ref, TT_EPS);
            CHECK_MSG(o.raw == (fabs(p - ref) > 0.3), "k %" PRIu32 ": raw %d p %g centre %g", k, (int)o.raw, p, ref);
        }
        hist[n_valid] = p;
        n_valid++;
        CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    }
    CHECK_STATUS(tvid_detector_centre(&d, &mean), TVID_OK);

    /* Interleaved invalid samples change nothing but time. */
    const tvid_detect_config_t c2 = ma_cfg(TVID_SIDE_BOTH, 0.01, 3U, 25U);
    tvid_detector_t clean;
    tvid_detector_t dirty;
    CHECK_STATUS(tvid_detector_init(&clean, &c2), TVID_OK);
    CHECK_STATUS(tvid_detector_init(&dirty, &c2), TVID_OK);
    tt_rng_t r = {99ULL};
    uint32_t k_clean = 0U;
    for (uint32_t k = 0U; k < 5000U; k++)
    {
        const tvid_real_t p = (tvid_real_t)(0.1 + (0.02 * tt_rng_white(&r)));
        while (tt_rng_uniform(&r) < 0.2)
        {
            tvid_detection_t od;
            tvid_detector_step(&dirty, (tvid_real_t)1e6, false, &od);
            CHECK(!od.raw && !od.band_valid);
            tvid_detector_step(&dirty, (tvid_real_t)NAN, true, &od);
            CHECK(!od.raw && !od.band_valid);
        }
        tvid_detection_t oc;
        tvid_detection_t od;
        tvid_detector_step(&clean, p, true, &oc);
        tvid_detector_step(&dirty, p, true, &od);
        k_clean++;
        CHECK(oc.band_valid == od.band_valid);
        CHECK(memcmp(&oc.centre, &od.centre, sizeof(tvid_real_t)) == 0);
        CHECK(oc.raw == od.raw);
        CHECK(oc.confirmed == od.confirmed);
    }
    CHECK_EQ_INT(clean.k, k_clean);
    CHECK(dirty.k > clean.k);
    CHECK_STATUS(tvid_detector_check(&dirty), TVID_OK);
    /* ma_len = 1: the centre is the previous valid sample. */
    const tvid_detect_config_t c1 = ma_cfg(TVID_SIDE_BOTH, 0.5, 0U, 1U);
    CHECK_STATUS(tvid_detector_init(&d, &c1), TVID_OK);
    tvid_detection_t o;
    tvid_detector_step(&d, (tvid_real_t)3, true, &o);
    CHECK(!o.band_valid);
    tvid_detector_step(&d, (tvid_real_t)5, false, &o);
    tvid_detector_step(&d, (tvid_real_t)4, true, &o);
    CHECK(o.band_valid);
    CHECK_NEAR(o.centre, 3.0, 0.0);
    CHECK(o.raw);
}

/*
 * The MA centre over TT_LONG_RUN samples (10^7: 28 hours at 100 Hz): values 0.1 + small
 * noise, occasional outliers up to +-1000, 1% invalid samples. At every sample
 * the centre must equal the mean of the previous ma_len valid samples to 1e-13
 * relative (float: 1e-6) of the window's mean magnitude. The reference is a
 * long double running sum, re-summed exactly from its own ring every 10007
 * samples (and its drift in between is far below the bound).
 */
static void test_ma_exact_long_run(void)
{
    const uint32_t len = (uint32_t)TVID_MA_LEN_MAX < 1500U ? (uint32_t)TVID_MA_LEN_MAX : 1500U;
    const tvid_detect_config_t c = ma_cfg(TVID_SIDE_BOTH, 0.05, 300U, len);
    static tvid_detector_t d;
    static long double ring[1500];
    static long double ring_abs[1500];
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    const double rel_tol = TT_TOL(1e-13, 1e-6);
    tt_rng_t r = {424242ULL};
    long double sum = 0.0L;
    long double sum_abs = 0.0L;
    uint32_t head = 0U;
    uint32_t count = 0U;
    long bad_centre = 0;
    long bad_raw = 0;
    long bad_check = 0;
    long bad_resum = 0;
    double worst = 0.0;
    long n_raw = 0;
    const uint32_t n_samples = TT_LONG_RUN;
    for (uint32_t k = 0U; k < n_samples; k++)
    {
        double x = 0.1 + (1e-3 * tt_rng_white(&r));
        const double u = tt_rng_uniform(&r);
        if (u < 2e-4)
        {
            x = (tt_rng_uniform(&r) - 0.5) * 2000.0; /* outlier */
        }
        const bool valid = !((u > 0.5) && (u < 0.51));
        const tvid_real_t p = (tvid_real_t)x;
        tvid_detection_t o;
        tvid_detector_step(&d, p, valid, &o);
        if (!valid)
        {
            if (o.band_valid || o.raw)
            {
                bad_raw++;
            }
            continue;
        }
        if (count == len)
        {
            const long double mean = sum / (long double)len;
            const long double mag = sum_abs / (long double)len;
            const double err = (double)(fabsl((long double)o.centre - mean) / mag);
            worst = (err > worst) ? err : worst;
            if (!o.band_valid || !(err <= rel_tol))
            {
                bad_centre++;
                CHECK_MSG(bad_centre > 3, "k %" PRIu32 ": centre %.17g, exact mean %.17Lg, rel err %.3g", k,
                          (double)o.centre, mean, err);
            }
            /* raw follows the exact mean, except within the tolerance of the band edge */
            const long double dev = fabsl((long double)p - mean);
            const long double slack = (long double)(4.0 * rel_tol) * mag + (long double)(4.0 * TT_EPS) * fabsl((long double)p);
            if (((dev > ((long double)c.delta + slack)) && !o.raw) || ((dev < ((long double)c.delta - slack)) && o.raw))
            {
                bad_raw++;
            }
            n_raw += o.raw ? 1 : 0;
            sum -= ring[head];
            sum_abs -= ring_abs[head];
            ring[head] = (long double)p;
            ring_abs[head] = fabsl((long double)p);
            sum += ring[head];
            sum_abs += ring_abs[head];
            head = (head + 1U == len) ? 0U : (head + 1U);
        }
        else
        {
            if (o.band_valid)
            {
                bad_centre++;
            }
            ring[count] = (long double)p;
            ring_abs[count] = fabsl((long double)p);
            sum += ring[count];
            sum_abs += ring_abs[count];
            count++;
        }
        if ((k % 10007U) == 0U)
        {
            /* Exact re-sum of the reference's own window, and the library's own check. */
            long double s = 0.0L;
            long double sa = 0.0L;
            for (uint32_t i = 0U; i < count; i++)
            {
                s += ring[i];
                sa += ring_abs[i];
            }
            if (fabsl(s - sum) > (1e-16L * sa))
            {
                bad_resum++;
            }
            sum = s;
            sum_abs = sa;
            if (tvid_detector_check(&d) != TVID_OK)
            {
                bad_check++;
            }
        }
    }
    CHECK_EQ_INT(bad_centre, 0);
    CHECK_EQ_INT(bad_raw, 0);
    CHECK_EQ_INT(bad_check, 0);
    CHECK_EQ_INT(bad_resum, 0);
    CHECK(n_raw > 1000);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    (void)printf("[%s]   MA over %" PRIu32 " samples: worst centre error %.3g of the mean magnitude (bound %.0e)\n",
                 TT_PREC, n_samples, worst, rel_tol);
}

/* tvid_detector_check: OK on real runs, INVARIANT on corrupted instances. */
static void test_check_detects_corruption(void)
{
    const tvid_detect_config_t c = ma_cfg(TVID_SIDE_BOTH, 0.02, 5U, 50U);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    tvid_detection_t o;
    for (uint32_t k = 0U; k < 300U; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)((k < 200U) ? 0.1 : 0.5), true, &o);
        CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    }
    CHECK(o.confirmed);
    tvid_detector_t x;
    memcpy(&x, &d, sizeof(x));
    x.sum = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.sum += (tvid_real_t)1.0; /* running sum disagrees with the ring */
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.head = c.ma_len;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.count = c.ma_len + 1U;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.onset = x.confirmation + 1U;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.confirmation = x.onset + c.dwell - 1U; /* shorter than the dwell */
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    (void)tvid_detector_check(&d);
    CHECK(memcmp(&x, &d, sizeof(x)) == 0);
}

/* Reset forgets the trace and the detection, keeps the configuration. */
static void test_reset(void)
{
    const tvid_detect_config_t c = ma_cfg(TVID_SIDE_BOTH, 0.02, 2U, 20U);
    tvid_detector_t d;
    tvid_detector_t fresh;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    CHECK_STATUS(tvid_detector_init(&fresh, &c), TVID_OK);
    tvid_detection_t o;
    for (uint32_t k = 0U; k < 100U; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)((k < 50U) ? 0.1 : 0.9), true, &o);
    }
    CHECK(o.confirmed);
    tvid_detector_reset(&d);
    CHECK(memcmp(&d.cfg, &c, sizeof(c)) == 0);
    tvid_real_t mean;
    CHECK_STATUS(tvid_detector_centre(&d, &mean), TVID_ERR_RANGE);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    /* Same behaviour as a fresh detector from here on, sample for sample. */
    tt_rng_t r = {5ULL};
    for (uint32_t k = 0U; k < 500U; k++)
    {
        const tvid_real_t p = (tvid_real_t)(0.1 + ((k > 300U) ? 0.1 : 0.0) + (0.003 * tt_rng_white(&r)));
        tvid_detection_t a;
        tvid_detection_t b;
        tvid_detector_step(&d, p, true, &a);
        tvid_detector_step(&fresh, p, true, &b);
        CHECK(a.band_valid == b.band_valid);
        CHECK(a.raw == b.raw);
        CHECK(a.confirmed == b.confirmed);
        CHECK(a.confirmed_now == b.confirmed_now);
        CHECK_EQ_INT(a.onset, b.onset);
        CHECK_EQ_INT(a.confirmation, b.confirmation);
        CHECK(memcmp(&a.centre, &b.centre, sizeof(tvid_real_t)) == 0);
    }
}

/*
 * Sample-index wrap (white box: k is preset as if the detector had run for
 * 2^32 - 100 samples, 497 days at 100 Hz). A run that straddles the uint32
 * wrap must still confirm after exactly dwell samples, and the invariant check
 * must keep passing on the confirmed state.
 */
static void test_index_wrap(void)
{
    const tvid_detect_config_t c = tica_cfg(TVID_SIDE_BOTH, 0.02, 0.04, 300U);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    d.k = 0xFFFFFFFFU - 99U;
    tvid_detection_t o;
    uint32_t confirmed_after = 0U;
    for (uint32_t i = 0U; i < 500U; i++)
    {
        tvid_detector_step(&d, (tvid_real_t)0.5, true, &o);
        if (o.confirmed_now)
        {
            confirmed_after = i;
        }
    }
    CHECK(o.confirmed);
    CHECK_EQ_INT(confirmed_after, 300U);
    CHECK_EQ_INT(o.confirmation - o.onset, 300U);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
}


/* ======================================================================== */
/* Scale-free kinds: TICA_REL, MA_REL, MA_SIGMA, CUSUM_SIGMA.                */

#if !TVID_WITH_SCALE_FREE
/* Built without them (TVID_WITH_SCALE_FREE 0): each kind, otherwise valid, is rejected and
 * tvid_detector_init() leaves the instance untouched. */
static void test_scale_free_not_built(void)
{
    const tvid_detect_kind_t kinds[] = {TVID_DETECT_TICA_REL, TVID_DETECT_MA_REL, TVID_DETECT_MA_SIGMA,
                                        TVID_DETECT_CUSUM_SIGMA};
    for (uint32_t i = 0U; i < 4U; i++)
    {
        tvid_detect_config_t c = ma_cfg(TVID_SIDE_BOTH, 1.0, 0U, 10U);
        CHECK_EQ_INT(tvid_detect_config_check(&c), TVID_OK);
        c.kind = kinds[i];
        CHECK_EQ_INT(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
        tvid_detector_t d;
        memset(&d, 0x5A, sizeof(d));
        CHECK_EQ_INT(tvid_detector_init(&d, &c), TVID_ERR_ARGUMENT);
        CHECK(((const unsigned char *)&d)[0] == 0x5AU);
        CHECK(((const unsigned char *)&d)[sizeof(d) - 1U] == 0x5AU);
    }
}
#else

static bool tvid_finite_test(tvid_real_t x)
{
    return isfinite(x) != 0;
}

/* The next representable value above x in the test's precision. */
static tvid_real_t nextafter_real(tvid_real_t x)
{
#if TVID_REAL_FLOAT
    return nextafterf(x, INFINITY);
#else
    return nextafter(x, INFINITY);
#endif
}

static tvid_detect_config_t sf_cfg(tvid_detect_kind_t kind, tvid_side_t side, double delta, uint32_t dwell,
                                   uint32_t ma_len)
{
    tvid_detect_config_t c = ma_cfg(side, delta, dwell, ma_len);
    c.kind = kind;
    return c;
}

/* Feed the values of xs (all valid) and return the last step's output. */
static tvid_detection_t feed(tvid_detector_t *d, const double *xs, uint32_t n)
{
    tvid_detection_t o;
    memset(&o, 0, sizeof(o));
    for (uint32_t i = 0U; i < n; i++)
    {
        tvid_detector_step(d, (tvid_real_t)xs[i], true, &o);
    }
    return o;
}

static void test_scale_free_config(void)
{
    tvid_detect_config_t c = sf_cfg(TVID_DETECT_MA_SIGMA, TVID_SIDE_BOTH, 3.0, 10U, 100U);
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.ma_len = 2U;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.ma_len = 1U; /* one sample has no spread */
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.ma_len = (uint32_t)TVID_MA_LEN_MAX + 1U;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c = sf_cfg(TVID_DETECT_CUSUM_SIGMA, TVID_SIDE_BOTH, 0.5, 0U, 50U);
    c.threshold = (tvid_real_t)5;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.ma_len = 1U;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.ma_len = 50U;
    c.threshold = (tvid_real_t)-1;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.threshold = (tvid_real_t)INFINITY;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.threshold = (tvid_real_t)5;
    c.delta = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c = sf_cfg(TVID_DETECT_MA_REL, TVID_SIDE_BELOW, 0.1, 0U, 1U); /* MA_REL: ma_len 1 is fine */
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.ma_len = 0U;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.ma_len = 10U;
    c.delta = (tvid_real_t)-0.1;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c = tica_cfg(TVID_SIDE_BOTH, 0.1, 2.0, 0U);
    c.kind = TVID_DETECT_TICA_REL;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.ma_len = 0xFFFFFFFFU; /* ignored, like TICA */
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.centre = (tvid_real_t)-2;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_OK);
    c.centre = (tvid_real_t)0; /* a zero centre has no relative band */
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.centre = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_detect_config_check(&c), TVID_ERR_ARGUMENT);
    c.centre = (tvid_real_t)2;
    const int unknown[] = {3, 4, 5, 6, 7, 15, 20, -1};
    for (uint32_t u = 0U; u < (sizeof unknown / sizeof unknown[0]); u++)
    {
        c.kind = (tvid_detect_kind_t)unknown[u];
        CHECK_MSG(tvid_detect_config_check(&c) == TVID_ERR_ARGUMENT, "kind %d accepted", unknown[u]);
    }
    tvid_detector_t d;
    c.kind = TVID_DETECT_TICA_REL;
    c.side = (tvid_side_t)3;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_ERR_ARGUMENT);

    /* tvid_detector_scale: null pointers, kinds without s, a window not yet full. */
    tvid_real_t sc = (tvid_real_t)1;
    c = sf_cfg(TVID_DETECT_MA_SIGMA, TVID_SIDE_BOTH, 1.0, 0U, 4U);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    CHECK_STATUS(tvid_detector_scale(NULL, &sc), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_detector_scale(&d, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_ERR_RANGE);
    CHECK(sc == (tvid_real_t)0);
    const double two[] = {1.0, 3.0};
    (void)feed(&d, two, 2U);
    CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_ERR_RANGE);
    CHECK(sc == (tvid_real_t)1); /* std of {1, 3} */
    c = ma_cfg(TVID_SIDE_BOTH, 0.1, 0U, 4U);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    (void)feed(&d, two, 2U);
    sc = (tvid_real_t)1;
    CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_ERR_RANGE);
    CHECK(sc == (tvid_real_t)0);
}

/* TICA_REL and MA_REL, exact dyadic cases: band delta |c|. */
static void test_relative_bands(void)
{
    /* TICA_REL, centre -4, delta 0.125: band half-width 0.5 about -4. */
    tvid_detect_config_t c = tica_cfg(TVID_SIDE_BOTH, 0.125, -4.0, 0U);
    c.kind = TVID_DETECT_TICA_REL;
    const double xs[] = {-4.0, -3.5, -3.25, -4.5, -4.75, -4.0};
    const bool want_both[] = {false, false, true, false, true, false};
    const bool want_above[] = {false, false, true, false, false, false};
    const bool want_below[] = {false, false, false, false, true, false};
    const tvid_side_t sides[] = {TVID_SIDE_BOTH, TVID_SIDE_ABOVE, TVID_SIDE_BELOW};
    const bool *wants[] = {want_both, want_above, want_below};
    for (uint32_t sd = 0U; sd < 3U; sd++)
    {
        c.side = sides[sd];
        tvid_detector_t d;
        CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
        for (uint32_t i = 0U; i < 6U; i++)
        {
            tvid_detection_t o;
            tvid_detector_step(&d, (tvid_real_t)xs[i], true, &o);
            CHECK(o.band_valid);
            CHECK(o.centre == (tvid_real_t)-4);
            CHECK_MSG(o.raw == wants[sd][i], "TICA_REL side %u sample %u", (unsigned)sd, (unsigned)i);
        }
        tvid_real_t m;
        CHECK_STATUS(tvid_detector_centre(&d, &m), TVID_OK);
        CHECK(m == (tvid_real_t)-4);
    }
    /* MA_REL, window 4, delta 0.25: window {2, 2, 2, 2} -> band 2 +- 0.5. */
    c = sf_cfg(TVID_DETECT_MA_REL, TVID_SIDE_BOTH, 0.25, 1U, 4U);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    const double fill[] = {2.0, 2.0, 2.0, 2.0};
    tvid_detection_t o = feed(&d, fill, 4U);
    CHECK(!o.band_valid);
    tvid_detector_step(&d, (tvid_real_t)2.5, true, &o); /* |0.5| > 0.5: no */
    CHECK(o.band_valid && !o.raw && (o.centre == (tvid_real_t)2));
    /* window {2, 2, 2, 2.5}: mean 2.125, band 0.53125; 1.5 is 0.625 below */
    tvid_detector_step(&d, (tvid_real_t)1.5, true, &o);
    CHECK(o.raw && (o.centre == (tvid_real_t)2.125) && !o.confirmed);
    /* window {2, 2, 2.5, 1.5}: mean 2, band 0.5; 1.25 is 0.75 below: confirms (dwell 1) */
    tvid_detector_step(&d, (tvid_real_t)1.25, true, &o);
    CHECK(o.raw && o.confirmed_now);
    CHECK_EQ_INT(o.onset, 5U);
    CHECK_EQ_INT(o.confirmation, 6U);
    /* a negative mean: the band is delta |c| */
    c = sf_cfg(TVID_DETECT_MA_REL, TVID_SIDE_ABOVE, 0.25, 0U, 2U);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    const double neg[] = {-2.0, -2.0, -1.25};
    o = feed(&d, neg, 3U); /* 0.75 above -2, band 0.5 */
    CHECK(o.raw);
}

/* MA_SIGMA, exact dyadic cases: window {0, 2, 0, 2} has mean 1 and s 1. */
static void test_sigma_band(void)
{
    const double base[] = {0.0, 2.0, 0.0, 2.0};
    const tvid_side_t sides[] = {TVID_SIDE_BOTH, TVID_SIDE_ABOVE, TVID_SIDE_BELOW};
    const double probe[] = {2.25, 2.75, -0.25, -0.75};
    /* delta 1.5: raw when |p - 1| > 1.5 */
    const bool want[3][4] = {{false, true, false, true}, {false, true, false, false}, {false, false, false, true}};
    for (uint32_t sd = 0U; sd < 3U; sd++)
    {
        for (uint32_t j = 0U; j < 4U; j++)
        {
            const tvid_detect_config_t c = sf_cfg(TVID_DETECT_MA_SIGMA, sides[sd], 1.5, 0U, 4U);
            tvid_detector_t d;
            CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
            tvid_detection_t o = feed(&d, base, 4U);
            CHECK(!o.band_valid);
            tvid_real_t sc;
            CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_OK);
            CHECK(sc == (tvid_real_t)1);
            tvid_detector_step(&d, (tvid_real_t)probe[j], true, &o);
            CHECK(o.band_valid && (o.centre == (tvid_real_t)1));
            CHECK_MSG(o.raw == want[sd][j], "MA_SIGMA side %u probe %g", (unsigned)sd, probe[j]);
            CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
        }
    }
    /*
     * Dwell across invalid samples, delta 1, dwell 2: after {0, 2, 0, 2}, 4 is raw (dev 3,
     * s 1); then window {2, 0, 2, 4}: mean 2, s sqrt 2, 4 raw (dev 2 > 1.414); then window
     * {0, 2, 4, 4}: mean 2.5, s sqrt 2.75 = 1.658, 4 not raw (dev 1.5). With an invalid
     * sample after each 4 the run spans onset k = 4 .. 6 = onset + dwell: confirmed.
     */
    const tvid_detect_config_t c = sf_cfg(TVID_DETECT_MA_SIGMA, TVID_SIDE_BOTH, 1.0, 2U, 4U);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    tvid_detection_t o = feed(&d, base, 4U);
    tvid_detector_step(&d, (tvid_real_t)4, true, &o); /* k 4 */
    CHECK(o.raw && !o.confirmed);
    tvid_detector_step(&d, (tvid_real_t)100, false, &o); /* k 5, invalid */
    CHECK(!o.band_valid && !o.raw && !o.confirmed);
    tvid_detector_step(&d, (tvid_real_t)4, true, &o); /* k 6 */
    CHECK(o.raw && o.confirmed_now);
    CHECK_EQ_INT(o.onset, 4U);
    CHECK_EQ_INT(o.confirmation, 6U);
    tvid_detector_step(&d, (tvid_real_t)NAN, true, &o); /* k 7, non-finite: invalid */
    CHECK(!o.band_valid);
    tvid_detector_step(&d, (tvid_real_t)4, true, &o); /* k 8 */
    CHECK(o.band_valid && !o.raw && o.confirmed);
    tvid_real_t sc;
    CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_OK);
    CHECK_NEAR((double)sc, sqrt(0.75), 4.0 * TT_EPS); /* window {2, 4, 4, 4}: mean 3.5, M2 3 */
    /* Without the invalid samples the same run ends one sample short of the dwell. */
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    const double dense[] = {0.0, 2.0, 0.0, 2.0, 4.0, 4.0, 4.0};
    o = feed(&d, dense, 7U);
    CHECK(!o.confirmed && !o.raw);
}

/* CUSUM_SIGMA, exact: window {0, 2, 0, 2} alternating keeps mean 1, s 1, z = +-1. */
static void test_sigma_cusum(void)
{
    tvid_detect_config_t c = sf_cfg(TVID_DETECT_CUSUM_SIGMA, TVID_SIDE_BOTH, 0.5, 0U, 4U);
    c.threshold = (tvid_real_t)2;
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    const double alt[] = {0.0, 2.0, 0.0, 2.0, 0.0, 2.0, 0.0, 2.0, 0.0, 2.0};
    tvid_detection_t o = feed(&d, alt, 10U);
    /* k 4..9: z alternates -1, +1: g+ 0, 0.5, 0, 0.5, ...; g- 0.5, 0, ... */
    CHECK(!o.raw && o.band_valid);
    CHECK(d.g_up == (tvid_real_t)0.5);
    CHECK(d.g_down == (tvid_real_t)0);
    /* k 10: p = 3, z = 2: g+ = 0.5 + 2 - 0.5 = 2, not > 2 */
    tvid_detector_step(&d, (tvid_real_t)3, true, &o);
    CHECK(!o.raw && (d.g_up == (tvid_real_t)2));
    /* k 11: window {2, 0, 2, 3}: mean 1.75, M2 = 0.0625 + 3.0625 + 0.0625 + 1.5625 = 4.75,
     * s = 1.0897; p = 4.5: z = 2.75 / 1.0897 = 2.524: g+ = 2 + 2.524 - 0.5 > 2: raw; onset 9
     * (g+ was last zero at k 8: z = -1 there), confirmation 11 (dwell 0). */
    tvid_detector_step(&d, (tvid_real_t)4.5, true, &o);
    CHECK(o.raw && o.confirmed_now);
    CHECK_EQ_INT(o.onset, 9U);
    CHECK_EQ_INT(o.confirmation, 11U);
    CHECK_NEAR((double)d.g_up, 1.5 + (2.75 / sqrt(4.75 / 4.0)), 16.0 * TT_EPS);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);

    /* BELOW only: the same rise raises nothing; a fall does. */
    c.side = TVID_SIDE_BELOW;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    o = feed(&d, alt, 10U);
    tvid_detector_step(&d, (tvid_real_t)5, true, &o);
    CHECK(!o.raw);
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    o = feed(&d, alt, 10U);
    tvid_detector_step(&d, (tvid_real_t)-3, true, &o); /* z = -4: g- = 0 + 4 - 0.5 = 3.5 */
    CHECK(o.raw && o.confirmed_now && (d.g_down == (tvid_real_t)3.5));
    CHECK_EQ_INT(o.onset, 10U); /* g- was zero at k 9 (z = +1) */

    /* z is clipped at TVID_DETECT_Z_MAX: a tiny but usable spread and a huge deviation. */
    c.side = TVID_SIDE_ABOVE;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    const double tiny[] = {0.0, 1e-15, 0.0, 1e-15};
    o = feed(&d, tiny, 4U);
    tvid_detector_step(&d, (tvid_real_t)1e10, true, &o);
    CHECK(o.raw && o.band_valid);
    CHECK(d.g_up == ((tvid_real_t)TVID_DETECT_Z_MAX - (tvid_real_t)0.5));
    tvid_detector_step(&d, (tvid_real_t)-1e10, true, &o);
    CHECK(tvid_finite_test(d.g_up) && tvid_finite_test(d.g_down));
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    /* and from below: z clipped at -TVID_DETECT_Z_MAX */
    c.side = TVID_SIDE_BELOW;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    o = feed(&d, tiny, 4U);
    tvid_detector_step(&d, (tvid_real_t)-1e10, true, &o);
    CHECK(o.raw && o.band_valid);
    CHECK(d.g_down == ((tvid_real_t)TVID_DETECT_Z_MAX - (tvid_real_t)0.5));
    CHECK(d.g_up == (tvid_real_t)0);
}

/*
 * s = 0 (constant window) and s at rounding level: no band, no division by zero, no alarm;
 * after a level change back to a constant, s returns to exactly 0 within 2 ma_len samples
 * (the shadow rebuild), and the band disappears again.
 */
static void test_sigma_degenerate(void)
{
    const tvid_detect_kind_t kinds[] = {TVID_DETECT_MA_SIGMA, TVID_DETECT_CUSUM_SIGMA};
    for (uint32_t kk = 0U; kk < 2U; kk++)
    {
        const double levels[] = {0.3, -1e6, 1e-20};
        for (uint32_t lv = 0U; lv < 3U; lv++)
        {
            tvid_detect_config_t c = sf_cfg(kinds[kk], TVID_SIDE_BOTH, 0.0, 0U, 100U);
            tvid_detector_t d;
            CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
            const tvid_real_t x = (tvid_real_t)levels[lv];
            const tvid_real_t x_up = nextafter_real(x);
            long n_band = 0;
            long n_raw = 0;
            for (uint32_t k = 0U; k < 3000U; k++)
            {
                /* constant, then 1-ulp dither (s about half an ulp of |c|) */
                const tvid_real_t p = ((k > 1000U) && ((k % 2U) == 0U)) ? x_up : x;
                tvid_detection_t o;
                tvid_detector_step(&d, p, true, &o);
                n_band += o.band_valid ? 1 : 0;
                n_raw += o.raw ? 1 : 0;
                CHECK(!o.confirmed);
            }
            CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
            CHECK_MSG(n_band == 0, "kind %u level %g: %ld band samples", (unsigned)kinds[kk], levels[lv], n_band);
            CHECK(n_raw == 0);
            CHECK((d.g_up == (tvid_real_t)0) && (d.g_down == (tvid_real_t)0));
        }
    }
    /* A constant zero trace: s = 0, centre 0, floor 0: s > 0 fails, no band. */
    {
        const tvid_detect_config_t cz = sf_cfg(TVID_DETECT_CUSUM_SIGMA, TVID_SIDE_BOTH, 0.0, 0U, 10U);
        tvid_detector_t dz;
        CHECK_STATUS(tvid_detector_init(&dz, &cz), TVID_OK);
        for (uint32_t k = 0U; k < 100U; k++)
        {
            tvid_detection_t oz;
            tvid_detector_step(&dz, (tvid_real_t)0, true, &oz);
            CHECK(!oz.band_valid && !oz.raw);
        }
    }
    /* Step from one constant to another: the jump sample has no band (s = 0 before it), the
     * next one sees s > 0 and alarms; 2 ma_len samples later s is exactly 0 again. */
    const tvid_detect_config_t c = sf_cfg(TVID_DETECT_MA_SIGMA, TVID_SIDE_BOTH, 3.0, 0U, 100U);
    tvid_detector_t d;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    tvid_detection_t o;
    for (uint32_t k = 0U; k < 150U; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)0.3, true, &o);
    }
    tvid_real_t sc = (tvid_real_t)1;
    CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_OK);
    CHECK(sc == (tvid_real_t)0);
    tvid_detector_step(&d, (tvid_real_t)0.5, true, &o);
    CHECK(!o.band_valid && !o.raw);
    tvid_detector_step(&d, (tvid_real_t)0.5, true, &o); /* z = 0.198/0.0199 = 9.95 */
    CHECK(o.band_valid && o.raw && o.confirmed_now);
    CHECK_EQ_INT(o.onset, 151U);
    for (uint32_t k = 0U; k < 200U; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)0.5, true, &o);
    }
    CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_OK);
    CHECK(sc == (tvid_real_t)0);
    CHECK(!o.band_valid && !o.raw);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
}

/*
 * Long-run exactness of s: 10^6 samples of level + sd * white noise, the level moving by up to
 * `jump` sd and sd drawn from 0.01..1 every 50 000 samples, 1 % invalid; every `every`-th
 * sample s against a two-pass long double reference on a copy of the window. Two bounds:
 * everywhere, and 2 ma_len samples or more after a change (when the shadow has rebuilt M2 from
 * the new samples only). The error does not grow with the run's length.
 */
/* On the emulated core (tests/c on qemu, `make target`) long double is a soft double: the
 * two-pass reference is the cost, so it runs on fewer of the same 10^6 samples. */
#if defined(__arm__) && !defined(__linux__)
#define SIGMA_EVERY_SCALE 50U
#else
#define SIGMA_EVERY_SCALE 1U
#endif

static void sigma_long_run(double level0, double jump, uint32_t every, double rel_tol, double rel_tol_settled)
{
    const uint32_t len = (uint32_t)TVID_MA_LEN_MAX < 1500U ? (uint32_t)TVID_MA_LEN_MAX : 1500U;
    const tvid_detect_config_t c = sf_cfg(TVID_DETECT_MA_SIGMA, TVID_SIDE_BOTH, 3.0, 300U, len);
    static tvid_detector_t d;
    static long double ring[1500];
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    tt_rng_t r = {777ULL};
    uint32_t head = 0U;
    uint32_t count = 0U;
    double worst = 0.0;
    double worst_settled = 0.0;
    long compared = 0;
    long bad_check = 0;
    double level = level0;
    double sd = 0.01;
    every *= SIGMA_EVERY_SCALE;
    for (uint32_t k = 0U; k < 1000000U; k++)
    {
        if ((k % 50000U) == 0U)
        {
            level += jump * sd * ((2.0 * tt_rng_uniform(&r)) - 1.0);
            sd = pow(10.0, -2.0 * tt_rng_uniform(&r));
        }
        const tvid_real_t p = (tvid_real_t)(level + (sd * tt_rng_white(&r)));
        const bool valid = tt_rng_uniform(&r) > 0.01;
        tvid_detector_step(&d, p, valid, NULL);
        if (valid)
        {
            if (count == len)
            {
                ring[head] = (long double)p;
                head = (head + 1U) % len;
            }
            else
            {
                ring[(head + count) % len] = (long double)p;
                count++;
            }
        }
        if (((k % every) == 0U) && (count == len))
        {
            long double m = 0.0L;
            for (uint32_t i = 0U; i < len; i++)
            {
                m += ring[i];
            }
            m /= (long double)len;
            long double m2 = 0.0L;
            for (uint32_t i = 0U; i < len; i++)
            {
                m2 += (ring[i] - m) * (ring[i] - m);
            }
            const long double exact = sqrtl(m2 / (long double)len);
            tvid_real_t sc;
            CHECK_STATUS(tvid_detector_scale(&d, &sc), TVID_OK);
            const double err = (double)(fabsl((long double)sc - exact) / exact);
            worst = (err > worst) ? err : worst;
            if ((k % 50000U) > (2U * len + 100U))
            {
                worst_settled = (err > worst_settled) ? err : worst_settled;
            }
            compared++;
            if ((compared % (long)(100U / SIGMA_EVERY_SCALE)) == 0)
            {
                bad_check += (tvid_detector_check(&d) == TVID_OK) ? 0 : 1;
            }
        }
    }
    CHECK(compared > (long)(900000U / every));
    CHECK_EQ_INT(bad_check, 0);
    CHECK_MSG(worst <= rel_tol, "worst relative error of s %.3g > %.3g", worst, rel_tol);
    CHECK_MSG(worst_settled <= rel_tol_settled, "settled: worst relative error of s %.3g > %.3g", worst_settled,
              rel_tol_settled);
    (void)printf("  s over 10^6 samples (" TT_PREC ", level %g, jumps %g sd): worst relative error %.3g, settled "
                 "%.3g (%ld comparisons)\n",
                 level0, jump, worst, worst_settled, compared);
}

static void test_sigma_exact_long_run(void)
{
    /* a Ke-like trace: |c| / s up to about 100, changes of up to 20 sd */
    sigma_long_run(0.5, 20.0, 97U, TT_TOL(1e-14, 2e-6), TT_TOL(1e-14, 2e-6));
    /* hostile: |c| / s up to 1e5 (float samples then carry 1e-2 s of rounding), jumps of up
     * to 2000 sd; the transient after a jump is visible in float, gone once settled */
    sigma_long_run(1000.0, 2000.0, 199U, TT_TOL(1e-14, 5e-4), TT_TOL(1e-14, 2e-6));
}

/* tvid_detector_check catches corrupted sigma state; reset clears it. */
static void test_sigma_check_and_reset(void)
{
    tvid_detect_config_t c = sf_cfg(TVID_DETECT_CUSUM_SIGMA, TVID_SIDE_BOTH, 0.5, 3U, 40U);
    c.threshold = (tvid_real_t)4;
    tvid_detector_t d;
    tvid_detector_t fresh;
    CHECK_STATUS(tvid_detector_init(&d, &c), TVID_OK);
    CHECK_STATUS(tvid_detector_init(&fresh, &c), TVID_OK);
    tt_rng_t r = {99ULL};
    tvid_detection_t o;
    for (uint32_t k = 0U; k < 200U; k++)
    {
        tvid_detector_step(&d, (tvid_real_t)(((k > 120U) ? 0.5 : 0.1) + (0.01 * tt_rng_white(&r))), true, &o);
        CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    }
    CHECK(o.confirmed);
    tvid_detector_t x;
    memcpy(&x, &d, sizeof(x));
    x.m2 += (tvid_real_t)1;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.m2_comp = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.sh_mag = (tvid_real_t)INFINITY;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.sh_count = c.ma_len;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &d, sizeof(x));
    x.g_down = (tvid_real_t)-1;
    CHECK_STATUS(tvid_detector_check(&x), TVID_ERR_INVARIANT);
    /* an empty window passes whatever M2 holds of rounding (nothing to compare) */
    tvid_detector_reset(&d);
    CHECK_STATUS(tvid_detector_check(&d), TVID_OK);
    for (uint32_t k = 0U; k < 300U; k++)
    {
        const tvid_real_t p = (tvid_real_t)(0.2 + ((k > 150U) ? 0.1 : 0.0) + (0.003 * tt_rng_white(&r)));
        tvid_detection_t a;
        tvid_detection_t b;
        tvid_detector_step(&d, p, (k % 17U) != 3U, &a);
        tvid_detector_step(&fresh, p, (k % 17U) != 3U, &b);
        CHECK(a.band_valid == b.band_valid);
        CHECK(a.raw == b.raw);
        CHECK(a.confirmed == b.confirmed);
        CHECK_EQ_INT(a.onset, b.onset);
        CHECK_EQ_INT(a.confirmation, b.confirmation);
    }
    CHECK(memcmp(&d.m2, &fresh.m2, sizeof(tvid_real_t)) == 0);
    CHECK(memcmp(&d.g_up, &fresh.g_up, sizeof(tvid_real_t)) == 0);
}
#endif /* TVID_WITH_SCALE_FREE */

int main(void)
{
    TT_RUN(test_config_validation);
    TT_RUN(test_tica_step);
    TT_RUN(test_interrupted_run);
    TT_RUN(test_one_sided);
    TT_RUN(test_invalid_samples_in_run);
    TT_RUN(test_ma_window);
    TT_RUN(test_ma_exact_long_run);
    TT_RUN(test_check_detects_corruption);
    TT_RUN(test_reset);
    TT_RUN(test_index_wrap);
#if TVID_WITH_SCALE_FREE
    TT_RUN(test_scale_free_config);
    TT_RUN(test_relative_bands);
    TT_RUN(test_sigma_band);
    TT_RUN(test_sigma_cusum);
    TT_RUN(test_sigma_degenerate);
    TT_RUN(test_sigma_exact_long_run);
    TT_RUN(test_sigma_check_and_reset);
#else
    TT_RUN(test_scale_free_not_built);
#endif
    TT_MAIN_END();
}
