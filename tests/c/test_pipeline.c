/* SPDX-License-Identifier: MIT */
/*
 * test_pipeline.c - the per-sample chain RLS -> inverse ZOH -> detectors.
 *
 * An ARX process with known pilot parameters (the docs/DESIGN.md test vector, and
 * pilots built from parameters with the tests' own forward ZOH) is run through
 * the pipeline: after convergence the outputs must be the pilot's; outputs must
 * be invalid where the contract says so (before start_sample, on a rejected
 * sample); every detector must watch the parameter it was given, which is
 * shown by changing one parameter at a time and seeing only its detector fire.
 * tvid_pipeline_check runs after every sample.
 */
#include "tvid_test.h"
#include "tvid_test_arx.h"
#include "tvid_test_zoh.h"

#include <inttypes.h>

#define T_S 0.01

/* The docs/DESIGN.md test vector: Ke 0.09, Kedot 0.036, omega 11.25, zeta 0.35. */
static const double theta_vec[4] = {-1.91211305, 0.92427096, 0.04427659, -0.04318238};
/* Those 8 digits carry Ke to 1.7e-6 relative only (see test_d2c.c). */
#define TV_KE 0.09
#define TV_KEDOT 0.036
#define TV_ZETA 0.35
#define TV_OMEGA 11.25

static tvid_pipeline_config_t cfg_default(void)
{
    tvid_pipeline_config_t c;
    memset(&c, 0, sizeof(c));
    tvid_pipeline_config_default(&c);
    return c;
}

static int params_all_zero(const tvid_d2c_t *d)
{
    const tvid_real_t f[8] = {d->a1c, d->a2c, d->b0c, d->b1c, d->ke, d->kedot, d->zeta, d->omega};
    for (int i = 0; i < 8; i++)
    {
        if (!((f[i] >= (tvid_real_t)0) && (f[i] <= (tvid_real_t)0)))
        {
            return 0;
        }
    }
    return d->valid == 0U;
}

static int detection_cleared(const tvid_detection_t *d)
{
    return !d->band_valid && !d->raw && !d->confirmed_now && (d->centre >= (tvid_real_t)0) &&
           (d->centre <= (tvid_real_t)0);
}

/* ------------------------------------------------------------------------ */

static void test_defaults(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    CHECK_REL(c.rls.lambda, 0.99609, TT_TOL(1e-15, 1e-7));
    CHECK_EQ_INT(c.rls.nk, 28);
    CHECK_EQ_INT(c.rls.start_sample, 300);
    CHECK_REL(c.rls.p0, 1e4, 0.0);
    CHECK_REL(c.rls.theta0[0], -1.85, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.rls.theta0[1], 0.85, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.rls.theta0[2], 0.08, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.rls.theta0[3], -0.08, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.t_s, 0.01, TT_TOL(1e-15, 1e-7));
    CHECK_EQ_INT(c.detect_start, 0);
    CHECK_EQ_INT(c.n_detectors, 2);
    CHECK_EQ_INT(c.det_param[0], TVID_PARAM_KE);
    CHECK_EQ_INT(c.det_param[1], TVID_PARAM_KEDOT);
    for (int i = 0; i < 2; i++)
    {
        CHECK_EQ_INT(c.det[i].kind, TVID_DETECT_MA);
        CHECK_EQ_INT(c.det[i].side, TVID_SIDE_BOTH);
        CHECK_EQ_INT(c.det[i].dwell, 300);
        CHECK_EQ_INT(c.det[i].ma_len, 1500);
    }
    CHECK_REL(c.det[0].delta, 0.06, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.det[1].delta, 0.02, TT_TOL(1e-15, 1e-7));
    tvid_pipeline_config_default(NULL); /* must not crash */
    static tvid_pipeline_t pl;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
}

/*
 * The paper's configuration on the test-vector pilot. Outputs are invalid (and
 * zero) before start_sample, the pilot's parameters after convergence; the MA
 * band appears exactly after 1500 valid samples of the watched parameter; the
 * failure counter counts the estimating samples whose retrieval failed.
 */
static void test_arx_run(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    static tvid_pipeline_t pl;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 2024ULL);
    uint32_t valid_gains = 0U; /* samples with valid Ke so far */
    uint32_t d2c_failed = 0U;
    long bad_check = 0;
    long bad_band = 0;
    long raw_late = 0;
    for (uint32_t k = 0U; k < 12000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        tvid_pipeline_output_t o;
        memset(&o, 0xA5, sizeof(o));
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        CHECK_EQ_INT(o.k, k);
        if (tvid_pipeline_check(&pl) != TVID_OK)
        {
            bad_check++;
        }
        CHECK(memcmp(o.theta, pl.rls.theta, sizeof(o.theta)) == 0);
        if (k < c.rls.start_sample)
        {
            CHECK_MSG(!o.estimating, "k %" PRIu32 ": estimating before start_sample", k);
            CHECK_MSG(params_all_zero(&o.params), "k %" PRIu32 ": params not invalid/zero before start_sample", k);
            CHECK_STATUS(o.d2c_status, TVID_OK);
            CHECK(detection_cleared(&o.det[0]) && detection_cleared(&o.det[1]));
        }
        else
        {
            CHECK_MSG(o.estimating, "k %" PRIu32 ": not estimating", k);
            if (o.d2c_status != TVID_OK)
            {
                d2c_failed++;
            }
        }
        /* MA band on Ke: valid exactly when 1500 valid Ke samples precede this one. */
        const bool gains = (o.params.valid & TVID_D2C_VALID_GAINS) != 0U;
        if (o.det[0].band_valid != (gains && (valid_gains >= 1500U)))
        {
            bad_band++;
        }
        valid_gains += gains ? 1U : 0U;
        for (uint32_t i = 2U; i < TVID_DETECTORS_MAX; i++)
        {
            CHECK(detection_cleared(&o.det[i]) && !o.det[i].confirmed); /* unused slots */
        }
        if (k >= 4000U) /* from theta0 with P0 = 1e4 I the error falls ~40x per 10 s */
        {
            CHECK_EQ_INT(o.params.valid, TVID_D2C_VALID_ALL);
            CHECK_REL(o.params.ke, TV_KE, TT_TOL(1e-5, 1e-3));
            CHECK_REL(o.params.kedot, TV_KEDOT, TT_TOL(1e-5, 1e-3));
            CHECK_REL(o.params.zeta, TV_ZETA, TT_TOL(1e-5, 1e-3));
            CHECK_REL(o.params.omega, TV_OMEGA, TT_TOL(1e-5, 1e-3));
        }
        if ((k >= 5000U) && (o.det[0].raw || o.det[1].raw))
        {
            raw_late++; /* constant pilot, converged, band from converged samples only */
        }
    }
    CHECK_EQ_INT(bad_check, 0);
    CHECK_EQ_INT(bad_band, 0);
    CHECK_EQ_INT(raw_late, 0);
    CHECK_EQ_INT(pl.d2c_failures, d2c_failed);
    CHECK_EQ_INT(pl.rls.k, 12000U);
    /* The MA centres have converged onto the pilot. */
    tvid_real_t mean;
    CHECK_STATUS(tvid_detector_centre(&pl.det[0], &mean), TVID_OK);
    CHECK_REL(mean, TV_KE, TT_TOL(1e-5, 1e-3));
    CHECK_STATUS(tvid_detector_centre(&pl.det[1], &mean), TVID_OK);
    CHECK_REL(mean, TV_KEDOT, TT_TOL(1e-5, 1e-3));
    (void)printf("[%s]   %" PRIu32 " of %" PRIu32
                 " estimating samples had a failed retrieval (the theta0 transient)\n",
                 TT_PREC, d2c_failed, 12000U - c.rls.start_sample);

    /* out may be NULL. */
    tvid_real_t e;
    tvid_real_t u;
    gen_next(&g, &e, &u);
    CHECK_STATUS(tvid_pipeline_step(&pl, e, u, NULL), TVID_OK);
    CHECK_EQ_INT(pl.rls.k, 12001U);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
}

/*
 * A rejected sample: the status of the estimator, k unchanged (the next accepted
 * sample carries the same k), params invalid and zero, detections cleared, the
 * pipeline bit-identical apart from the rejection counter.
 */
static void test_rejected_sample(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    static tvid_pipeline_t pl;
    static tvid_pipeline_t before;
    static tvid_pipeline_t tmp;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 77ULL);
    tvid_pipeline_output_t o;
    for (uint32_t k = 0U; k < 4000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
    }
    CHECK(o.det[0].band_valid);
    const struct
    {
        double e, u;
        tvid_status_t expect;
    } cases[4] = {{(double)NAN, 0.1, TVID_ERR_NONFINITE},
                  {0.1, (double)INFINITY, TVID_ERR_NONFINITE},
                  {2e4, 0.1, TVID_ERR_RANGE},
                  {0.1, -1e30, TVID_ERR_RANGE}};
    for (int i = 0; i < 4; i++)
    {
        memcpy(&before, &pl, sizeof(pl));
        memset(&o, 0xA5, sizeof(o));
        CHECK_STATUS(tvid_pipeline_step(&pl, (tvid_real_t)cases[i].e, (tvid_real_t)cases[i].u, &o), cases[i].expect);
        CHECK_EQ_INT(o.k, 4000U);
        CHECK(!o.estimating);
        CHECK(params_all_zero(&o.params));
        for (uint32_t d = 0U; d < TVID_DETECTORS_MAX; d++)
        {
            CHECK_MSG(detection_cleared(&o.det[d]), "case %d: detection %" PRIu32 " not cleared", i, d);
        }
        CHECK_EQ_INT(pl.rls.rejected, before.rls.rejected + 1U);
        memcpy(&tmp, &pl, sizeof(pl));
        tmp.rls.rejected = before.rls.rejected;
        CHECK_MSG(memcmp(&tmp, &before, sizeof(tmp)) == 0, "case %d: pipeline state changed by a rejected sample", i);
        CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
    }
    tvid_real_t e;
    tvid_real_t u;
    gen_next(&g, &e, &u);
    CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
    CHECK_EQ_INT(o.k, 4000U); /* the rejected samples did not count */
    CHECK(o.estimating);
    CHECK_EQ_INT(o.params.valid, TVID_D2C_VALID_ALL);
    CHECK(o.det[0].band_valid);

    CHECK_STATUS(tvid_pipeline_step(NULL, e, u, &o), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_check(NULL), TVID_ERR_ARGUMENT);
}

/* Detectors ignore every sample before detect_start (their windows stay empty). */
static void test_detect_start(void)
{
    tvid_pipeline_config_t c = cfg_default();
    c.detect_start = 2500U;
    c.det[0].ma_len = 200U;
    c.det[1] = c.det[0];
    c.det[1].delta = (tvid_real_t)0.02;
    static tvid_pipeline_t pl;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 55ULL);
    for (uint32_t k = 0U; k < 4000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        tvid_pipeline_output_t o;
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
        if (k < c.detect_start)
        {
            CHECK(detection_cleared(&o.det[0]) && detection_cleared(&o.det[1]));
            CHECK(!o.det[0].confirmed && !o.det[1].confirmed);
            CHECK_EQ_INT(pl.det[0].count, 0U);
            if (k >= 1000U)
            {
                CHECK_EQ_INT(o.params.valid, TVID_D2C_VALID_ALL); /* params valid, detectors blind */
            }
        }
        /* The band needs 200 watched samples: from detect_start + 200 on. */
        CHECK_MSG(o.det[0].band_valid == (k >= (c.detect_start + 200U)), "k %" PRIu32 ": band_valid %d", k,
                  (int)o.det[0].band_valid);
    }
}

/*
 * A detector on each of the four parameters (TICA, centred on the pilot). Then,
 * in four runs, one parameter at a time changes at 80 s: exactly that
 * parameter's detector confirms, with onset after the change and confirmation
 * = onset + dwell; the other three stay silent. The dwell is 25 s here, not the
 * paper's 3 s: after a pilot change the RLS transient drags all four retrieved
 * parameters through wide excursions for up to ~20 s (Ke is the most sensitive),
 * which is estimator physics, not detector wiring.
 */
static void test_four_detectors(void)
{
    const double base[4] = {TV_KE, TV_KEDOT, TV_ZETA, TV_OMEGA};
    const double changed[4] = {0.06, 0.07, 0.6, 16.0};
    const double delta[4] = {0.01, 0.01, 0.1, 2.0};
    const tvid_param_t which[4] = {TVID_PARAM_KE, TVID_PARAM_KEDOT, TVID_PARAM_ZETA, TVID_PARAM_OMEGA};
    const uint32_t k_change = 8000U;
    for (int run = 0; run < 4; run++)
    {
        tvid_pipeline_config_t c = cfg_default();
        c.n_detectors = 4U;
        c.detect_start = 2000U;
        for (uint32_t i = 0U; i < 4U; i++)
        {
            c.det_param[i] = which[i];
            c.det[i].kind = TVID_DETECT_TICA;
            c.det[i].side = TVID_SIDE_BOTH;
            c.det[i].centre = (tvid_real_t)base[i];
            c.det[i].delta = (tvid_real_t)delta[i];
            c.det[i].dwell = 2500U;
            c.det[i].ma_len = 1U;
        }
        static tvid_pipeline_t pl;
        CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
        double after[4];
        memcpy(after, base, sizeof(after));
        after[run] = changed[run];
        const ct_t c_before = ct_of_pilot(base[0], base[1], base[2], base[3]);
        const ct_t c_after = ct_of_pilot(after[0], after[1], after[2], after[3]);
        double th_before[4];
        double th_after[4];
        zoh_forward(&c_before, T_S, th_before);
        zoh_forward(&c_after, T_S, th_after);
        arx_gen_t g;
        gen_init(&g, th_before, c.rls.nk, 300ULL + (unsigned long long)run);
        tvid_pipeline_output_t o;
        long bad_check = 0;
        for (uint32_t k = 0U; k < 16000U; k++)
        {
            if (k == k_change)
            {
                memcpy(g.theta, th_after, sizeof(g.theta)); /* the pilot adapts */
            }
            tvid_real_t e;
            tvid_real_t u;
            gen_next(&g, &e, &u);
            CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
            bad_check += (tvid_pipeline_check(&pl) == TVID_OK) ? 0 : 1;
            if ((k >= 3000U) && (k < k_change))
            {
                for (uint32_t i = 0U; i < 4U; i++)
                {
                    CHECK_MSG(o.det[i].band_valid && !o.det[i].raw,
                              "run %d k %" PRIu32 " det %" PRIu32 ": raw before the change", run, k, i);
                }
            }
        }
        CHECK_EQ_INT(bad_check, 0);
        for (uint32_t i = 0U; i < 4U; i++)
        {
            if ((int)i == run)
            {
                CHECK_MSG(o.det[i].confirmed, "run %d: detector on parameter %" PRIu32 " did not confirm", run, i);
                CHECK_MSG((o.det[i].onset >= k_change) && (o.det[i].onset < (k_change + 3000U)),
                          "run %d: onset %" PRIu32, run, o.det[i].onset);
                CHECK_EQ_INT(o.det[i].confirmation, o.det[i].onset + 2500U);
                CHECK(o.det[i].raw);
            }
            else
            {
                CHECK_MSG(!o.det[i].confirmed,
                          "run %d: detector %" PRIu32 " confirmed though its parameter is unchanged"
                          " (onset %" PRIu32 ")",
                          run, i, o.det[i].onset);
            }
        }
        /* And the pipeline's parameters are the adapted pilot's. */
        CHECK_REL(o.params.ke, after[0], TT_TOL(1e-7, 1e-3));
        CHECK_REL(o.params.kedot, after[1], TT_TOL(1e-7, 1e-3));
        CHECK_REL(o.params.zeta, after[2], TT_TOL(1e-7, 1e-3));
        CHECK_REL(o.params.omega, after[3], TT_TOL(1e-7, 1e-3));
    }
}

/* Every field of two detections equal (the centre bit for bit). */
static bool same_detection(const tvid_detection_t *a, const tvid_detection_t *b)
{
    return (memcmp(&a->centre, &b->centre, sizeof(a->centre)) == 0) && (a->band_valid == b->band_valid) &&
           (a->raw == b->raw) && (a->confirmed == b->confirmed) && (a->confirmed_now == b->confirmed_now) &&
           (a->onset == b->onset) && (a->confirmation == b->confirmation);
}

/*
 * TVID_PARAM_TL: a detector on TL = Kedot / Ke sees exactly that ratio, valid where the gains
 * are and Ke > 0. A standalone detector fed o.params.kedot / o.params.ke must agree with the
 * pipeline's sample for sample (bit-identical: same division, same detector); with a
 * negative-gain pilot (Ke < 0, gains valid) the TL detector never has a band. Pilot 1 doubles
 * Kedot at 80 s (TL x 2): the MA detector on TL above confirms after the change.
 */
static void test_tl_param(void)
{
    const double ke_of_run[2] = {TV_KE, -TV_KE};
    for (int run = 0; run < 2; run++)
    {
        tvid_pipeline_config_t c = cfg_default();
        c.n_detectors = 1U;
        c.detect_start = 2000U;
        c.det_param[0] = TVID_PARAM_TL;
        c.det[0].kind = TVID_DETECT_MA;
        c.det[0].side = TVID_SIDE_ABOVE;
        c.det[0].delta = (tvid_real_t)0.1; /* [s] on TL = 0.43 s before, 0.86 s after */
        c.det[0].dwell = 100U;
        c.det[0].ma_len = 1500U;
        static tvid_pipeline_t pl;
        CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
        static tvid_detector_t ref;
        CHECK_STATUS(tvid_detector_init(&ref, &c.det[0]), TVID_OK);
        const ct_t c_before = ct_of_pilot(ke_of_run[run], TV_KEDOT, TV_ZETA, TV_OMEGA);
        const ct_t c_after = ct_of_pilot(ke_of_run[run], 2.0 * TV_KEDOT, TV_ZETA, TV_OMEGA);
        double th_before[4];
        double th_after[4];
        zoh_forward(&c_before, T_S, th_before);
        zoh_forward(&c_after, T_S, th_after);
        arx_gen_t g;
        gen_init(&g, th_before, c.rls.nk, 700ULL + (unsigned long long)run);
        tvid_pipeline_output_t o;
        tvid_detection_t want;
        long differ = 0;
        long gains = 0;
        long bands = 0;
        for (uint32_t k = 0U; k < 12000U; k++)
        {
            if (k == 8000U)
            {
                memcpy(g.theta, th_after, sizeof(g.theta));
            }
            tvid_real_t e;
            tvid_real_t u;
            gen_next(&g, &e, &u);
            CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
            const bool gv = (o.params.valid & TVID_D2C_VALID_GAINS) != 0U;
            const bool ok = gv && (o.params.ke > (tvid_real_t)0);
            gains += gv ? 1 : 0;
            bands += o.det[0].band_valid ? 1 : 0;
            tvid_detector_step(&ref, ok ? (o.params.kedot / o.params.ke) : (tvid_real_t)0,
                               ok && (k >= c.detect_start), &want);
            const tvid_detection_t *got = &o.det[0];
            differ += same_detection(&want, got) ? 0 : 1;
        }
        CHECK_EQ_INT(differ, 0);
        CHECK(gains > 10000L);
        if (run == 0)
        {
            CHECK(bands > 0L);
            CHECK_MSG(o.det[0].confirmed && (o.det[0].onset >= 8000U), "TL: onset %" PRIu32, o.det[0].onset);
            CHECK_REL(o.params.kedot / o.params.ke, 2.0 * TV_KEDOT / TV_KE, 1e-3); /* still converging */
        }
        else
        {
            CHECK(o.params.ke < (tvid_real_t)0);
            CHECK_EQ_INT(bands, 0L);
            CHECK(!o.det[0].confirmed);
        }
    }
}

/* Invalid configurations: TVID_ERR_ARGUMENT, the pipeline untouched (memcmp). */
static void test_config_validation(void)
{
    const tvid_pipeline_config_t good = cfg_default();
    static tvid_pipeline_t pl;
    static tvid_pipeline_t before;
    static tvid_pipeline_config_t bad[20];
    CHECK_STATUS(tvid_pipeline_init(&pl, &good), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, good.rls.nk, 3ULL);
    for (uint32_t k = 0U; k < 2000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        (void)tvid_pipeline_step(&pl, e, u, NULL);
    }
    memcpy(&before, &pl, sizeof(pl));
    const char *why[20];
    int n = 0;
#define BAD(expr, text) TT_BAD_CONFIG(tvid_pipeline_config_t, bad, why, n, good, expr, text)
    BAD(c->t_s = (tvid_real_t)0, "t_s 0");
    BAD(c->t_s = (tvid_real_t)-0.01, "t_s < 0");
    BAD(c->t_s = (tvid_real_t)NAN, "t_s NaN");
    BAD(c->t_s = (tvid_real_t)INFINITY, "t_s Inf");
    BAD(c->n_detectors = (uint32_t)TVID_DETECTORS_MAX + 1U, "n_detectors > TVID_DETECTORS_MAX");
    BAD(c->det_param[1] = (tvid_param_t)5, "unknown parameter 5");
    BAD(c->det_param[0] = (tvid_param_t)-1, "unknown parameter -1");
    BAD(c->det[0].ma_len = 0U, "detector 0 ma_len 0");
    BAD(c->det[1].delta = (tvid_real_t)-1, "detector 1 delta < 0");
    BAD(c->det[1].kind = (tvid_detect_kind_t)5, "detector 1 unknown kind");
    BAD(c->rls.lambda = (tvid_real_t)0, "rls lambda 0");
    BAD(c->rls.nk = 0U, "rls nk 0");
    BAD(c->rls.p0 = (tvid_real_t)NAN, "rls p0 NaN");
    BAD((c->n_detectors = 4U, c->det[3].ma_len = 0U), "detector 3 of 4 invalid");
    BAD(c->estimator = (tvid_estimator_t)2, "unknown estimator");
    BAD((c->estimator = TVID_ESTIMATOR_IV, c->iv.lambda = (tvid_real_t)0), "IV lambda 0");
#undef BAD
    for (int i = 0; i < n; i++)
    {
        CHECK_MSG(tvid_pipeline_init(&pl, &bad[i]) == TVID_ERR_ARGUMENT, "init accepted: %s", why[i]);
        CHECK_MSG(memcmp(&before, &pl, sizeof(pl)) == 0, "init with %s modified the pipeline", why[i]);
    }
    CHECK_STATUS(tvid_pipeline_init(NULL, &good), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_init(&pl, NULL), TVID_ERR_ARGUMENT);
    CHECK(memcmp(&before, &pl, sizeof(pl)) == 0);
    /* Valid: zero detectors; an invalid detector slot beyond n_detectors is ignored. */
    tvid_pipeline_config_t ok = good;
    ok.n_detectors = 0U;
    CHECK_STATUS(tvid_pipeline_init(&pl, &ok), TVID_OK);
    ok = good;
    ok.det[3].ma_len = 0U;
    ok.det_param[3] = (tvid_param_t)99;
    CHECK_STATUS(tvid_pipeline_init(&pl, &ok), TVID_OK);
    tvid_pipeline_output_t o;
    CHECK_STATUS(tvid_pipeline_step(&pl, (tvid_real_t)0.1, (tvid_real_t)0.0, &o), TVID_OK);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
}

/* Flush after a gap: the next nk + 1 samples refill the delay line and are not estimating
 * (theta and P frozen, parameters invalid, detectors see them as missing); the one after
 * updates again. Detectors keep their state; k keeps counting. */
static void test_flush(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    static tvid_pipeline_t pl;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 11ULL);
    tvid_real_t e;
    tvid_real_t u;
    for (uint32_t k = 0U; k < 2500U; k++)
    {
        gen_next(&g, &e, &u);
        (void)tvid_pipeline_step(&pl, e, u, NULL);
    }
    static tvid_rls_t rls_before;
    rls_before = pl.rls;
    const uint32_t det_count = pl.det[1].count;
    tvid_pipeline_flush(&pl);
    tvid_pipeline_flush(NULL);
    CHECK(memcmp(rls_before.theta, pl.rls.theta, sizeof(rls_before.theta)) == 0);
    tvid_pipeline_output_t o;
    for (uint32_t i = 0U; i < (c.rls.nk + 1U); i++)
    {
        gen_next(&g, &e, &u);
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        CHECK_MSG(!o.estimating && params_all_zero(&o.params) && !o.det[1].band_valid,
                  "refill sample %" PRIu32 " of %" PRIu32 " estimated", i + 1U, c.rls.nk + 1U);
    }
    CHECK(memcmp(rls_before.theta, pl.rls.theta, sizeof(rls_before.theta)) == 0);
    CHECK(memcmp(rls_before.p, pl.rls.p, sizeof(rls_before.p)) == 0);
    CHECK_EQ_INT(pl.det[1].count, det_count); /* nothing entered the window */
    gen_next(&g, &e, &u);
    CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
    CHECK(o.estimating && (o.params.valid == TVID_D2C_VALID_ALL) && o.det[1].band_valid);
    CHECK_EQ_INT(o.k, 2500U + c.rls.nk + 1U);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
}

/* Reset: every stage back to the start, configuration and rejection count kept. */
static void test_reset(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    static tvid_pipeline_t pl;
    static tvid_pipeline_t fresh;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    CHECK_STATUS(tvid_pipeline_init(&fresh, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 8ULL);
    for (uint32_t k = 0U; k < 3000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        (void)tvid_pipeline_step(&pl, e, u, NULL);
    }
    CHECK_STATUS(tvid_pipeline_step(&pl, (tvid_real_t)NAN, (tvid_real_t)0, NULL), TVID_ERR_NONFINITE);
    tvid_pipeline_reset(&pl);
    tvid_pipeline_reset(NULL);
    CHECK_EQ_INT(pl.rls.rejected, 1U);
    CHECK_EQ_INT(pl.rls.k, 0U);
    CHECK(memcmp(&pl.cfg, &c, sizeof(c)) == 0);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
    arx_gen_t g1;
    gen_init(&g1, theta_vec, c.rls.nk, 9ULL);
    for (uint32_t k = 0U; k < 2000U; k++)
    {
        tvid_real_t e1;
        tvid_real_t u1;
        gen_next(&g1, &e1, &u1);
        tvid_pipeline_output_t a;
        tvid_pipeline_output_t b;
        memset(&a, 0, sizeof(a));
        memset(&b, 0, sizeof(b));
        CHECK_STATUS(tvid_pipeline_step(&pl, e1, u1, &a), TVID_OK);
        CHECK_STATUS(tvid_pipeline_step(&fresh, e1, u1, &b), TVID_OK);
        CHECK_EQ_INT(a.k, b.k);
        CHECK(a.estimating == b.estimating);
        CHECK(memcmp(a.theta, b.theta, sizeof(a.theta)) == 0);
        CHECK(memcmp(&a.params.ke, &b.params.ke, sizeof(tvid_real_t)) == 0);
        CHECK_EQ_INT(a.params.valid, b.params.valid);
        CHECK(a.det[0].band_valid == b.det[0].band_valid);
        CHECK(a.det[1].raw == b.det[1].raw);
    }
    CHECK_EQ_INT(pl.d2c_failures, fresh.d2c_failures);
}

/* The pipeline check notices a detector out of step with the estimator. */
static void test_check_detects_corruption(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    static tvid_pipeline_t pl;
    static tvid_pipeline_t x;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 10ULL);
    for (uint32_t k = 0U; k < 2500U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        (void)tvid_pipeline_step(&pl, e, u, NULL);
    }
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
    memcpy(&x, &pl, sizeof(x));
    x.det[1].k++;
    CHECK_STATUS(tvid_pipeline_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &pl, sizeof(x));
    /* Below the diagonal of the covariance storage: P's mirror (the conventional form, the
     * default in double: now asymmetric) or zeros (the UD form, the default in float: no longer
     * a unit upper triangular U); either form's invariant fails. (Negating p[0][1] did it for
     * the conventional form only: in the UD form it is U_01, any finite value is valid.) */
    x.rls.p[1][0] = x.rls.p[1][0] + (tvid_real_t)1.0;
    CHECK_STATUS(tvid_pipeline_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &pl, sizeof(x));
    x.det[0].sum = (tvid_real_t)INFINITY;
    CHECK_STATUS(tvid_pipeline_check(&x), TVID_ERR_INVARIANT);
}

/* A deterministic forcing function for the ft tests (not used by the estimator). */
static tvid_real_t ft_of(uint32_t k)
{
    return (tvid_real_t)(0.5 * sin(0.0123 * (double)k) + 1e-3 * (double)(k % 7U));
}

/*
 * ft is carried, not used: the same e, u with and without ft give bit-identical outputs
 * and estimator/detector state; the delay line holds ft(k - lag) for lag < held.
 */
static void test_ft_carried(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    static tvid_pipeline_t a;
    static tvid_pipeline_t b;
    CHECK_STATUS(tvid_pipeline_init(&a, &c), TVID_OK);
    CHECK_STATUS(tvid_pipeline_init(&b, &c), TVID_OK);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&b), 0U);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 4242ULL);
    long diff_out = 0;
    long bad_held = 0;
    long bad_value = 0;
    static tvid_real_t fts[4000]; /* ft_of() once per sample: sin() is slow in soft-float double */
    for (uint32_t k = 0U; k < 4000U; k++)
    {
        fts[k] = ft_of(k);
    }
    for (uint32_t k = 0U; k < 4000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        tvid_pipeline_output_t oa;
        tvid_pipeline_output_t ob;
        memset(&oa, 0, sizeof(oa));
        memset(&ob, 0, sizeof(ob));
        CHECK_STATUS(tvid_pipeline_step(&a, e, u, &oa), TVID_OK);
        CHECK_STATUS(tvid_pipeline_step_ft(&b, e, u, fts[k], &ob), TVID_OK);
        if (memcmp(&oa, &ob, sizeof(oa)) != 0)
        {
            diff_out++;
        }
        const uint32_t held = tvid_pipeline_ft_held(&b);
        const uint32_t expect = (k + 1U < TVID_PIPELINE_FT_LEN) ? (k + 1U) : TVID_PIPELINE_FT_LEN;
        if (held != expect)
        {
            bad_held++;
        }
        for (uint32_t lag = 0U; ((k < 200U) || ((k % 61U) == 0U)) && (lag < held); lag++)
        {
            tvid_real_t v = (tvid_real_t)-1;
            if ((tvid_pipeline_ft(&b, lag, &v) != TVID_OK) || (memcmp(&v, &fts[k - lag], sizeof(v)) != 0))
            {
                bad_value++;
            }
        }
        tvid_real_t v = (tvid_real_t)7;
        CHECK_STATUS(tvid_pipeline_ft(&b, held, &v), TVID_ERR_ARGUMENT);
        CHECK(v > (tvid_real_t)6.5); /* untouched */
    }
    CHECK_EQ_INT(diff_out, 0);
    CHECK_EQ_INT(bad_held, 0);
    CHECK_EQ_INT(bad_value, 0);
    CHECK(memcmp(&a.rls, &b.rls, sizeof(a.rls)) == 0);
    CHECK(memcmp(a.det, b.det, sizeof(a.det)) == 0);
    CHECK_EQ_INT(a.d2c_failures, b.d2c_failures);
    CHECK_STATUS(tvid_pipeline_check(&b), TVID_OK);
    /* The aligned lags of the ARX regressor: ft(k - nk), ft(k - nk - 1) with k = 3999. */
    tvid_real_t v;
    CHECK_STATUS(tvid_pipeline_ft(&b, c.rls.nk + 1U, &v), TVID_OK);
    CHECK(memcmp(&v, &fts[3999U - c.rls.nk - 1U], sizeof(v)) == 0);

    /* A sample without ft empties the line (the held values stay consecutive). */
    tvid_real_t e;
    tvid_real_t u;
    gen_next(&g, &e, &u);
    CHECK_STATUS(tvid_pipeline_step(&b, e, u, NULL), TVID_OK);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&b), 0U);
    CHECK_STATUS(tvid_pipeline_ft(&b, 0U, &v), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_step_ft(&b, e, u, (tvid_real_t)0.25, NULL), TVID_OK);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&b), 1U);
    CHECK_STATUS(tvid_pipeline_ft(&b, 0U, &v), TVID_OK);
    CHECK(v == (tvid_real_t)0.25);
    CHECK_STATUS(tvid_pipeline_check(&b), TVID_OK);
    /* flush and reset empty it too; reset equals a fresh init. */
    tvid_pipeline_flush(&b);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&b), 0U);
    CHECK_STATUS(tvid_pipeline_step_ft(&b, e, u, (tvid_real_t)0.5, NULL), TVID_OK);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&b), 1U);
    tvid_pipeline_reset(&b);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&b), 0U);
    /* Null arguments. */
    CHECK_EQ_INT(tvid_pipeline_ft_held(NULL), 0U);
    CHECK_STATUS(tvid_pipeline_ft(NULL, 0U, &v), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_ft(&b, 0U, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_step_ft(NULL, e, u, (tvid_real_t)0, NULL), TVID_ERR_ARGUMENT);
}

/* TVID_ESTIMATOR_IV is tvid_rls and tvid_iv composed as the header says: the retrieval sees
 * the IV theta where the IV updated and the RLS theta elsewhere; a sample without ft flushes
 * the IV; the RLS itself is the default estimator's, bit for bit. */
static void test_iv_estimator(void)
{
    tvid_pipeline_config_t c = cfg_default();
    c.estimator = TVID_ESTIMATOR_IV;
    static tvid_pipeline_t pl;
    static tvid_pipeline_t arx;
    static tvid_rls_t rls;
    static tvid_iv_t iv;
    const tvid_pipeline_config_t c_arx = cfg_default();
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    CHECK_STATUS(tvid_pipeline_init(&arx, &c_arx), TVID_OK);
    CHECK_STATUS(tvid_rls_init(&rls, &c.rls), TVID_OK);
    CHECK_STATUS(tvid_iv_init(&iv, &c.iv, &c.rls), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 77ULL);
    long bad_theta = 0;
    long bad_params = 0;
    long bad_arx = 0;
    long updated = 0;
    for (uint32_t k = 0U; k < 3000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        const bool with_ft = (k < 1500U) || (k >= 1600U); /* 100 samples without ft */
        const tvid_real_t ft = ft_of(k);
        tvid_pipeline_output_t o;
        tvid_pipeline_output_t oa;
        CHECK_STATUS(with_ft ? tvid_pipeline_step_ft(&pl, e, u, ft, &o) : tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        CHECK_STATUS(tvid_pipeline_step(&arx, e, u, &oa), TVID_OK);
        CHECK_STATUS(tvid_rls_step(&rls, e, u), TVID_OK);
        tvid_iv_output_t io;
        io.event = TVID_IV_IDLE;
        if (with_ft)
        {
            CHECK_STATUS(tvid_iv_step(&iv, e, u, ft, rls.theta, &io), TVID_OK);
        }
        else
        {
            tvid_iv_flush(&iv);
        }
        const tvid_real_t *want = (io.event == TVID_IV_UPDATED) ? io.theta : rls.theta;
        updated += (o.iv_event == TVID_IV_UPDATED) ? 1 : 0;
        if ((o.iv_event != io.event) || (memcmp(o.theta, want, sizeof(o.theta)) != 0))
        {
            bad_theta++;
        }
        if (o.estimating)
        {
            tvid_d2c_t d;
            (void)tvid_d2c(want, c.t_s, &d);
            const tvid_real_t got[4] = {o.params.ke, o.params.kedot, o.params.zeta, o.params.omega};
            const tvid_real_t exp[4] = {d.ke, d.kedot, d.zeta, d.omega};
            bad_params += ((memcmp(got, exp, sizeof(got)) != 0) || (o.params.valid != d.valid)) ? 1 : 0;
        }
        bad_arx += (memcmp(pl.rls.theta, arx.rls.theta, sizeof(pl.rls.theta)) != 0) ? 1 : 0;
    }
    CHECK_EQ_INT(bad_theta, 0);
    CHECK_EQ_INT(bad_params, 0);
    CHECK_EQ_INT(bad_arx, 0);
    CHECK(updated > 2000);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
    /* flush and reset reach the IV. */
    tvid_pipeline_flush(&pl);
    CHECK_EQ_INT(pl.iv.filled, 0U);
    tvid_pipeline_reset(&pl);
    CHECK_EQ_INT(pl.iv.k, 0U);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
}

/* ft is validated like e and u: rejected, counted, state untouched. */
static void test_ft_rejected(void)
{
    const tvid_pipeline_config_t c = cfg_default();
    static tvid_pipeline_t pl;
    static tvid_pipeline_t before;
    static tvid_pipeline_t tmp;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 78ULL);
    tvid_pipeline_output_t o;
    for (uint32_t k = 0U; k < 800U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        CHECK_STATUS(tvid_pipeline_step_ft(&pl, e, u, (tvid_real_t)(0.001 * (double)k), &o), TVID_OK);
    }
    const struct
    {
        double e, u, ft;
        tvid_status_t expect;
    } cases[7] = {{0.1, 0.1, (double)NAN, TVID_ERR_NONFINITE},
                  {0.1, 0.1, (double)-INFINITY, TVID_ERR_NONFINITE},
                  {0.1, 0.1, 2e4, TVID_ERR_RANGE},
                  {(double)NAN, 0.1, 2e4, TVID_ERR_NONFINITE}, /* non-finite takes precedence */
                  {0.1, (double)INFINITY, -2e4, TVID_ERR_NONFINITE},
                  {(double)NAN, 0.1, 0.1, TVID_ERR_NONFINITE}, /* e and u as before */
                  {0.1, 3e4, 0.1, TVID_ERR_RANGE}};
    for (int i = 0; i < 7; i++)
    {
        memcpy(&before, &pl, sizeof(pl));
        memset(&o, 0xA5, sizeof(o));
        CHECK_STATUS(tvid_pipeline_step_ft(&pl, (tvid_real_t)cases[i].e, (tvid_real_t)cases[i].u,
                                           (tvid_real_t)cases[i].ft, &o),
                     cases[i].expect);
        CHECK_EQ_INT(o.k, 800U);
        CHECK(!o.estimating);
        CHECK(params_all_zero(&o.params));
        CHECK_EQ_INT(pl.rls.rejected, before.rls.rejected + 1U);
        memcpy(&tmp, &pl, sizeof(pl));
        tmp.rls.rejected = before.rls.rejected;
        CHECK_MSG(memcmp(&tmp, &before, sizeof(tmp)) == 0, "case %d: pipeline state changed by a rejected sample", i);
        CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
    }
    CHECK_EQ_INT(pl.rls.rejected, 7U);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&pl), TVID_PIPELINE_FT_LEN);
    /* The limit itself is accepted. */
    CHECK_STATUS(tvid_pipeline_step_ft(&pl, (tvid_real_t)0.1, (tvid_real_t)0.1, c.rls.input_limit, &o), TVID_OK);
    CHECK_EQ_INT(o.k, 800U);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
    /* The check notices a corrupted ft line. */
    memcpy(&tmp, &pl, sizeof(pl));
    tmp.ft_held = TVID_PIPELINE_FT_LEN + 1U;
    CHECK_STATUS(tvid_pipeline_check(&tmp), TVID_ERR_INVARIANT);
    memcpy(&tmp, &pl, sizeof(pl));
    tmp.ft_held = TVID_PIPELINE_FT_LEN;
    CHECK_STATUS(tvid_pipeline_check(&tmp), TVID_OK);
}

/* ---- uncertainty (tvid_sigma.h) ------------------------------------------ */

#if !TVID_WITH_SIGMA
/* Built without it (TVID_WITH_SIGMA 0): an enabled uncertainty is rejected and the instance
 * left untouched; with it off the outputs carry no sigma. */
static void test_sigma_not_built(void)
{
    static tvid_pipeline_t pl;
    tvid_pipeline_config_t c = cfg_default();
    c.sigma.enabled = true;
    memset(&pl, 0x5A, sizeof(pl));
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_ERR_ARGUMENT);
    CHECK(((const unsigned char *)&pl)[0] == 0x5AU);
    c.sigma.enabled = false;
    c.det_gate[0] = (tvid_real_t)0.2; /* a gate needs the uncertainty */
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_ERR_ARGUMENT);
    c.det_gate[0] = (tvid_real_t)0;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    tvid_pipeline_output_t o;
    for (uint32_t k = 0U; k < 400U; k++)
    {
        CHECK_STATUS(tvid_pipeline_step(&pl, (tvid_real_t)((k % 7U) * 0.01), (tvid_real_t)((k % 5U) * 0.02), &o),
                     TVID_OK);
        CHECK((o.sigma_valid == 0U) && !o.converging && (o.sigma[0] == (tvid_real_t)0));
    }
}
#else

/* ARX data with white equation error of standard deviation sd: the case the sigma is derived for. */
typedef struct
{
    double e_hist[64];
    double u1, u2;
    uint32_t k;
    tt_rng_t rng;
    double sd;
} noisy_gen_t;

static void noisy_next(noisy_gen_t *g, tvid_real_t *e_out, tvid_real_t *u_out)
{
    const double e = (double)(tvid_real_t)tt_rng_white(&g->rng);
    g->e_hist[g->k % 64U] = e;
    const double e1 = (g->k >= 28U) ? g->e_hist[(g->k - 28U) % 64U] : 0.0;
    const double e2 = (g->k >= 29U) ? g->e_hist[(g->k - 29U) % 64U] : 0.0;
    const double u = (double)(tvid_real_t)((-theta_vec[0] * g->u1) - (theta_vec[1] * g->u2) + (theta_vec[2] * e1) +
                                           (theta_vec[3] * e2) + (g->sd * tt_rng_white(&g->rng)));
    g->u2 = g->u1;
    g->u1 = u;
    g->k++;
    *e_out = (tvid_real_t)e;
    *u_out = (tvid_real_t)u;
}

static void test_sigma_off_is_the_paper(void)
{
    static tvid_pipeline_t a;
    static tvid_pipeline_t b;
    tvid_pipeline_config_t c = cfg_default();
    CHECK(!c.sigma.enabled);
    CHECK_STATUS(tvid_pipeline_init(&a, &c), TVID_OK);
    c.sigma.enabled = true;
    CHECK_STATUS(tvid_pipeline_init(&b, &c), TVID_OK);
    noisy_gen_t g;
    memset(&g, 0, sizeof g);
    g.rng.s = 77ULL;
    g.sd = 0.01;
    long differ = 0;
    long sigma_set = 0;
    for (uint32_t k = 0U; k < 4000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        noisy_next(&g, &e, &u);
        tvid_pipeline_output_t oa;
        tvid_pipeline_output_t ob;
        memset(&oa, 0xA5, sizeof oa); /* the same fill: padding compares equal */
        memset(&ob, 0xA5, sizeof ob);
        CHECK_STATUS(tvid_pipeline_step(&a, e, u, &oa), TVID_OK);
        CHECK_STATUS(tvid_pipeline_step(&b, e, u, &ob), TVID_OK);
        /* the uncertainty changes no other output, bit for bit */
        if ((memcmp(oa.theta, ob.theta, sizeof oa.theta) != 0) || (memcmp(&oa.params, &ob.params, sizeof oa.params) != 0) ||
            (oa.det[0].raw != ob.det[0].raw) || (oa.det[1].centre < ob.det[1].centre) || (oa.det[1].centre > ob.det[1].centre))
        {
            differ++;
        }
        /* sigma off: zeros, never converging */
        if ((oa.sigma_valid != 0U) || oa.converging || (oa.sigma[0] > (tvid_real_t)0) || (oa.sigma[3] > (tvid_real_t)0))
        {
            sigma_set++;
        }
        if (k < c.rls.start_sample)
        {
            CHECK(ob.converging && (ob.sigma_valid == 0U)); /* no estimate yet: not to be trusted */
        }
    }
    CHECK_EQ_INT(differ, 0);
    CHECK_EQ_INT(sigma_set, 0);
}

/* The gate (cfg.det_gate): detector i equals a standalone detector fed the same samples,
 * with a sample missing unless its parameter's sigma is valid and <= gate |p| (TL: Ke's and
 * Kedot's both); a gate of 0 is the ungated detector. */
static bool gate_open_ref(const tvid_pipeline_output_t *o, uint32_t p, tvid_real_t g)
{
    const tvid_real_t v = (p == 0U) ? o->params.ke : o->params.kedot;
    return ((o->sigma_valid & (1U << p)) != 0U) && (o->sigma[p] <= (g * ((v < (tvid_real_t)0) ? -v : v)));
}

static void test_gate(void)
{
    static tvid_pipeline_t pl;
    static tvid_detector_t ref[4];
    tvid_pipeline_config_t c = cfg_default();
    c.sigma.enabled = true;
    c.n_detectors = 4U;
    c.det_param[2] = TVID_PARAM_TL;
    c.det_param[3] = TVID_PARAM_KEDOT;
    for (uint32_t i = 0U; i < 4U; i++)
    {
        c.det[i].dwell = 20U;
        c.det[i].ma_len = 200U;
    }
    c.det[0].delta = (tvid_real_t)0.002;
    c.det[1].delta = (tvid_real_t)0.002;
    c.det[2].delta = (tvid_real_t)0.02;
    c.det[3].delta = (tvid_real_t)0.002;
    const tvid_real_t gate[4] = {(tvid_real_t)0.4, (tvid_real_t)0.2, (tvid_real_t)0.2, (tvid_real_t)0};
    for (uint32_t i = 0U; i < 4U; i++)
    {
        c.det_gate[i] = gate[i];
        CHECK_STATUS(tvid_detector_init(&ref[i], &c.det[i]), TVID_OK);
    }
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    noisy_gen_t g;
    memset(&g, 0, sizeof g);
    g.rng.s = 91ULL;
    g.sd = 0.001;
    long differ = 0;
    long shut[4] = {0, 0, 0, 0};
    long passed[4] = {0, 0, 0, 0};
    long raws = 0;
    for (uint32_t k = 0U; k < 6000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        noisy_next(&g, &e, &u);
        tvid_pipeline_output_t o;
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        const bool gains = (o.params.valid & TVID_D2C_VALID_GAINS) != 0U;
        for (uint32_t i = 0U; i < 4U; i++)
        {
            bool valid = gains;
            tvid_real_t v = (i == 0U) ? o.params.ke : o.params.kedot;
            if (i == 2U)
            {
                valid = gains && (o.params.ke > (tvid_real_t)0);
                v = valid ? (o.params.kedot / o.params.ke) : (tvid_real_t)0;
            }
            bool open = true;
            if (gate[i] > (tvid_real_t)0)
            {
                open = (i == 2U) ? (gate_open_ref(&o, 0U, gate[i]) && gate_open_ref(&o, 1U, gate[i]))
                                 : gate_open_ref(&o, i, gate[i]);
            }
            shut[i] += (valid && !open) ? 1 : 0;
            passed[i] += (valid && open) ? 1 : 0;
            tvid_detection_t want;
            tvid_detector_step(&ref[i], v, valid && open, &want);
            const tvid_detection_t *got = &o.det[i];
            raws += got->raw ? 1 : 0;
            differ += same_detection(&want, got) ? 0 : 1;
        }
    }
    CHECK_EQ_INT(differ, 0);
    for (uint32_t i = 0U; i < 3U; i++)
    {
        /* every gate both shuts (the start-up transient at least) and passes samples */
        CHECK_MSG((shut[i] > 0L) && (passed[i] > 1000L), "gate %u: shut %ld passed %ld", (unsigned)i, shut[i],
                  passed[i]);
    }
    CHECK_EQ_INT(shut[3], 0L);
    CHECK(raws > 0L);
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);

    /* a gate needs the uncertainty, and must be finite and >= 0; a failure leaves pl untouched */
    static tvid_pipeline_t tmp;
    const tvid_real_t bad[3] = {(tvid_real_t)-0.1, (tvid_real_t)NAN, (tvid_real_t)INFINITY};
    for (uint32_t j = 0U; j < 3U; j++)
    {
        tvid_pipeline_config_t b = c;
        b.det_gate[1] = bad[j];
        memset(&tmp, 0x5A, sizeof(tmp));
        CHECK_STATUS(tvid_pipeline_init(&tmp, &b), TVID_ERR_ARGUMENT);
        CHECK(((const unsigned char *)&tmp)[0] == 0x5AU);
    }
    tvid_pipeline_config_t b = c;
    b.sigma.enabled = false;
    CHECK_STATUS(tvid_pipeline_init(&tmp, &b), TVID_ERR_ARGUMENT);
    b.det_gate[0] = (tvid_real_t)0;
    b.det_gate[1] = (tvid_real_t)0;
    b.det_gate[2] = (tvid_real_t)0;
    CHECK_STATUS(tvid_pipeline_init(&tmp, &b), TVID_OK);
    b.n_detectors = 1U; /* the gates of unused slots are not read */
    b.det_gate[3] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_pipeline_init(&tmp, &b), TVID_OK);
}

static void test_sigma_white_noise(void)
{
    static tvid_pipeline_t pl;
    tvid_pipeline_config_t c = cfg_default();
    c.sigma.enabled = true;
    c.rls.start_sample = 0U;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    noisy_gen_t g;
    memset(&g, 0, sizeof g);
    g.rng.s = 5ULL;
    g.sd = 0.0005; /* white e has little power where Ke lives: a small noise */
    uint32_t first_sigma = 0U;
    uint32_t last_converging = 0U;
    long bad = 0;
    tvid_pipeline_output_t o;
    for (uint32_t k = 0U; k < 20000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        noisy_next(&g, &e, &u);
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        if ((o.sigma_valid != 0U) && (first_sigma == 0U))
        {
            first_sigma = k;
        }
        if (o.converging)
        {
            last_converging = k;
        }
        for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
        {
            const bool has = (o.sigma_valid & (1U << i)) != 0U;
            /* valid: positive and finite; not valid: exactly 0 */
            if (has ? !((o.sigma[i] > (tvid_real_t)0) && (o.sigma[i] < (tvid_real_t)1e30)) : (o.sigma[i] != (tvid_real_t)0))
            {
                bad++;
            }
        }
    }
    CHECK_EQ_INT(bad, 0);
    /* the first estimating sample is k = nk + 1 = 29; N_eff >= 5 takes 6 updates (after 5 the
     * forgetting leaves it at 4.98) */
    CHECK_EQ_INT(first_sigma, 34U);
    CHECK_MSG(last_converging < 2000U, "still converging at k %" PRIu32, last_converging);
    CHECK_EQ_INT(o.sigma_valid, TVID_SIGMA_WATCH_ALL);
    /* the noise variance with the forgetting's effective sample size: V/(W1 - 4 W2/W1) -> sd^2 */
    const double w1 = (double)pl.sig.w1;
    const double w2 = (double)pl.sig.w2;
    const double lam = (double)c.rls.lambda;
    CHECK_REL(w1 * w1 / w2, (1.0 + lam) / (1.0 - lam), 1e-3);
    CHECK_REL((double)pl.sig.v / (w1 - 4.0 * w2 / w1), 0.0005 * 0.0005, 0.25);
    /* steady state: cov(theta) ~= sd^2 P / (1 + lambda); the sigma of Ke follows from J P J' */
    tvid_real_t scale = (tvid_real_t)0;
    CHECK_STATUS(tvid_sigma_scale(&pl.sig, &scale), TVID_OK);
    CHECK_REL((double)scale, 0.0005 * 0.0005 / (1.0 + lam), 0.25);
    /* sigmas are a few percent of the parameters at this noise */
    CHECK(o.sigma[0] < (tvid_real_t)(0.2 * TV_KE));
    CHECK(o.sigma[3] < (tvid_real_t)(0.2 * TV_OMEGA));

    /* reset empties the noise estimate, flush keeps it */
    const tvid_real_t v = pl.sig.v;
    tvid_pipeline_flush(&pl);
    CHECK(pl.sig.v >= v && pl.sig.v <= v);
    tvid_pipeline_reset(&pl);
    CHECK(pl.sig.v <= (tvid_real_t)0 && pl.sig.w1 <= (tvid_real_t)0 && pl.sig.w2 <= (tvid_real_t)0);
}

static void test_sigma_levels(void)
{
    static tvid_pipeline_t pl;
    tvid_pipeline_config_t c = cfg_default();
    c.sigma.enabled = true;
    for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
    {
        c.sigma.level[i] = (tvid_real_t)1e-9; /* unreachable: always converging */
    }
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    noisy_gen_t g;
    memset(&g, 0, sizeof g);
    g.rng.s = 9ULL;
    g.sd = 0.02;
    long converging = 0;
    tvid_pipeline_output_t o;
    for (uint32_t k = 0U; k < 3000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        noisy_next(&g, &e, &u);
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        converging += o.converging ? 1 : 0;
    }
    CHECK_EQ_INT(converging, 3000);
    /* watching nothing: never converging once estimating */
    c.sigma.watch = 0U;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    converging = 0;
    for (uint32_t k = 0U; k < 3000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        noisy_next(&g, &e, &u);
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        converging += o.converging ? 1 : 0;
    }
    CHECK_EQ_INT(converging, 0);
    /* a rejected sample: nothing advances, no sigma, converging */
    const tvid_real_t w1 = pl.sig.w1;
    CHECK_STATUS(tvid_pipeline_step(&pl, (tvid_real_t)NAN, (tvid_real_t)0, &o), TVID_ERR_NONFINITE);
    CHECK(o.sigma_valid == 0U && (pl.sig.w1 >= w1) && (pl.sig.w1 <= w1));

    /* validation: only an enabled configuration is checked */
    tvid_pipeline_config_t bad = cfg_default();
    bad.sigma.level[2] = (tvid_real_t)0;
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_OK);
    bad.sigma.enabled = true;
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    bad.sigma.level[2] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    bad.sigma.level[2] = (tvid_real_t)0.2;
    bad.sigma.watch = 0x10U;
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_sigma_config_check(NULL), TVID_ERR_ARGUMENT);
    tvid_sigma_config_default(NULL);
    tvid_sigma_reset(NULL, &pl.rls);
}

static void test_sigma_jacobian(void)
{
    tvid_real_t th[4];
    for (uint32_t i = 0U; i < 4U; i++)
    {
        th[i] = (tvid_real_t)theta_vec[i];
    }
    tvid_d2c_t at;
    tvid_d2c_t probe;
    tvid_real_t pt[4];
    tvid_real_t jac[4][4];
    CHECK_STATUS(tvid_d2c(th, (tvid_real_t)T_S, &at), TVID_OK);
    CHECK_EQ_INT(tvid_sigma_jacobian(th, (tvid_real_t)T_S, &at, jac, pt, &probe), TVID_SIGMA_WATCH_ALL);
    /* Ke = (b0 + b1)/D, D = 1 + a1 + a2: linear in b (exact), -Ke/D in a (forward difference) */
    const double d = 1.0 + (double)th[0] + (double)th[1];
    const double tol_a = (TVID_REAL_IS_FLOAT != 0) ? 2e-2 : 1e-5;
    CHECK_REL((double)jac[0][2], 1.0 / d, (TVID_REAL_IS_FLOAT != 0) ? 1e-3 : 1e-7);
    CHECK_REL((double)jac[0][3], 1.0 / d, (TVID_REAL_IS_FLOAT != 0) ? 1e-3 : 1e-7);
    CHECK_REL((double)jac[0][0], -(double)at.ke / d, tol_a);
    CHECK_REL((double)jac[0][1], -(double)at.ke / d, tol_a);
    /* zeta and omega do not depend on the numerator */
    CHECK(fabs((double)jac[2][2]) + fabs((double)jac[3][3]) <= 0.0);
    /* a pole pair next to the unit circle: the probe of a2 leaves the NM domain, the gains stay */
    tvid_real_t edge[4] = {(tvid_real_t)-1.9, (tvid_real_t)(1.0 - 5.9604644775390625e-08), (tvid_real_t)0.04,
                           (tvid_real_t)-0.039};
    CHECK_STATUS(tvid_d2c(edge, (tvid_real_t)T_S, &at), TVID_OK);
    CHECK_EQ_INT(tvid_sigma_jacobian(edge, (tvid_real_t)T_S, &at, jac, pt, &probe), 0x03U);
    CHECK(fabs((double)jac[2][0]) + fabs((double)jac[3][1]) <= 0.0); /* invalid rows are 0 */
    /* D < 0 (a real pole beyond z = 1): the a-steps go the other way, the gains still have rows */
    tvid_real_t beyond[4] = {(tvid_real_t)-2.02, (tvid_real_t)1.01, (tvid_real_t)0.04, (tvid_real_t)-0.039};
    (void)tvid_d2c(beyond, (tvid_real_t)T_S, &at);
    CHECK_EQ_INT(tvid_sigma_jacobian(beyond, (tvid_real_t)T_S, &at, jac, pt, &probe) & 0x03U,
                 (at.valid & TVID_D2C_VALID_GAINS) != 0U ? 0x03U : 0U);
    /* a derivative that overflows clears its row (white box: an `at` far from the probe's value) */
    CHECK_STATUS(tvid_d2c(th, (tvid_real_t)T_S, &at), TVID_OK);
    at.ke = (TVID_REAL_IS_FLOAT != 0) ? (tvid_real_t)-3e38 : (tvid_real_t)-1.7e308;
    CHECK_EQ_INT(tvid_sigma_jacobian(th, (tvid_real_t)T_S, &at, jac, pt, &probe), 0x0EU);
    CHECK(fabs((double)jac[0][0]) + fabs((double)jac[0][3]) <= 0.0);
    CHECK_EQ_INT(tvid_sigma_jacobian(NULL, (tvid_real_t)T_S, &at, jac, pt, &probe), 0U);
    CHECK_EQ_INT(tvid_sigma_jacobian(th, (tvid_real_t)0, &at, jac, pt, &probe), 0U);
    CHECK_EQ_INT(tvid_sigma_jacobian(th, (tvid_real_t)T_S, NULL, jac, pt, &probe), 0U);
    CHECK_EQ_INT(tvid_sigma_jacobian(th, (tvid_real_t)T_S, &at, NULL, pt, &probe), 0U);
    CHECK_EQ_INT(tvid_sigma_jacobian(th, (tvid_real_t)T_S, &at, jac, NULL, &probe), 0U);
    CHECK_EQ_INT(tvid_sigma_jacobian(th, (tvid_real_t)T_S, &at, jac, pt, NULL), 0U);
}

static void test_sigma_guards(void)
{
    static tvid_sigma_t s;
    static tvid_rls_t r;
    memset(&s, 0, sizeof s);
    memset(&r, 0, sizeof r);
    r.cfg.lambda = (tvid_real_t)0.99609;
    r.cfg.nk = 1U;
    tvid_sigma_reset(&s, &r);
    tvid_real_t c = (tvid_real_t)1;
    CHECK_STATUS(tvid_sigma_scale(&s, &c), TVID_ERR_RANGE); /* no sample yet */
    CHECK(c <= (tvid_real_t)0);
    CHECK_STATUS(tvid_sigma_scale(NULL, &c), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_sigma_scale(&s, NULL), TVID_ERR_ARGUMENT);
    /* an overflowing residual restarts the estimate instead of poisoning it for good */
    r.u_prev[0] = (tvid_real_t)2;
    r.u_prev[1] = (tvid_real_t)2;
    r.e_line[0] = (tvid_real_t)-2; /* e(k+1-nk) with nk 1: phi = (-2 -2 -2 -2), no cancellation */
    r.e_line[TVID_RLS_DELAY_LEN - 1U] = (tvid_real_t)-2;
    CHECK_STATUS(tvid_rls_regressor(&r, s.phi), TVID_OK); /* what tvid_sigma_step() keeps */
    CHECK((s.phi[0] <= (tvid_real_t)-2) && (s.phi[1] <= (tvid_real_t)-2) && (s.phi[2] <= (tvid_real_t)-2) &&
          (s.phi[3] <= (tvid_real_t)-2));
    CHECK_STATUS(tvid_rls_regressor(NULL, s.phi), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_rls_regressor(&r, NULL), TVID_ERR_ARGUMENT);
    for (uint32_t i = 0U; i < 4U; i++)
    {
        s.theta_prior[i] = (tvid_real_t)1e30;
        r.theta[i] = (tvid_real_t)1e30;
    }
    /* residuals of opposite sign (possible only through rounding) add nothing to V */
    r.theta[0] = (tvid_real_t)-1e30;
    r.theta[1] = (tvid_real_t)-1e30;
    r.theta[2] = (tvid_real_t)-1e30;
    r.theta[3] = (tvid_real_t)-1e30;
    tvid_sigma_observe(&s, &r, (tvid_real_t)0);
    CHECK((s.v <= (tvid_real_t)0) && (s.w1 >= (tvid_real_t)1) && (s.w1 <= (tvid_real_t)1));
    tvid_sigma_reset(&s, &r);
    tvid_sigma_reset(&s, NULL); /* ignored */
    for (uint32_t i = 0U; i < 4U; i++)
    {
        s.theta_prior[i] = (tvid_real_t)1e30;
        r.theta[i] = (tvid_real_t)1e30;
    }
    tvid_sigma_observe(&s, &r, (tvid_real_t)0);
    tvid_sigma_observe(&s, &r, (tvid_real_t)0);
    CHECK(isfinite(s.v));
    if (TVID_REAL_IS_FLOAT == 0)
    {
        CHECK(s.w1 > (tvid_real_t)1.9); /* (8e30)^2 is finite in double: kept */
        for (uint32_t i = 0U; i < 4U; i++)
        {
            s.theta_prior[i] = (tvid_real_t)1e200;
            r.theta[i] = (tvid_real_t)1e200;
        }
        tvid_sigma_observe(&s, &r, (tvid_real_t)0);
    }
    CHECK(isfinite(s.v) && (s.w1 <= (tvid_real_t)0)); /* the overflow restarted V, W1, W2 */
    /* a negative quadratic form (P indefinite: finding F1 in float) gives no sigma */
    for (uint32_t i = 0U; i < 4U; i++)
    {
        for (uint32_t j = 0U; j < 4U; j++)
        {
            s.p[i][j] = (i == j) ? (tvid_real_t)-1 : (tvid_real_t)0;
            s.jac[i][j] = (tvid_real_t)1;
        }
    }
    tvid_real_t sig[4];
    CHECK_EQ_INT(tvid_sigma_map(&s, (tvid_real_t)1, 0x0FU, sig), 0U);
    CHECK(sig[0] <= (tvid_real_t)0 && sig[3] >= (tvid_real_t)0);
    s.p[0][0] = (tvid_real_t)1;
    s.p[1][1] = (tvid_real_t)1;
    s.p[2][2] = (tvid_real_t)1;
    s.p[3][3] = (tvid_real_t)1;
    CHECK_EQ_INT(tvid_sigma_map(&s, (tvid_real_t)1, 0x05U, sig), 0x05U);
    CHECK_REL((double)sig[0], 2.0, 1e-6);
    CHECK(sig[1] <= (tvid_real_t)0);
    /* an overflowing quadratic form gives no sigma either */
    CHECK_EQ_INT(tvid_sigma_map(&s, (TVID_REAL_IS_FLOAT != 0) ? (tvid_real_t)3e38 : (tvid_real_t)1.7e308, 0x01U, sig),
                 0U);
    /* the rule of the converging flag and the gates: valid, and sigma <= rel |p| */
    tvid_d2c_t at;
    memset(&at, 0, sizeof at);
    at.kedot = (tvid_real_t)-4;
    sig[1] = (tvid_real_t)2;
    CHECK(tvid_sigma_within(sig, 0x02U, &at, 1U, (tvid_real_t)0.5));
    CHECK(!tvid_sigma_within(sig, 0x02U, &at, 1U, (tvid_real_t)0.25));
    CHECK(!tvid_sigma_within(sig, 0x01U, &at, 1U, (tvid_real_t)1)); /* no value */
    CHECK(!tvid_sigma_within(NULL, 0x02U, &at, 1U, (tvid_real_t)1));
    CHECK(!tvid_sigma_within(sig, 0x02U, NULL, 1U, (tvid_real_t)1));
    CHECK(!tvid_sigma_within(sig, 0xFFU, &at, TVID_PARAM_COUNT, (tvid_real_t)1));
    /* a null argument of the step: nothing written, no sigma */
    tvid_sigma_config_t sc;
    tvid_sigma_config_default(&sc);
    bool conv = false;
    const tvid_real_t th[4] = {(tvid_real_t)0, (tvid_real_t)0, (tvid_real_t)0, (tvid_real_t)0};
    CHECK_EQ_INT(tvid_sigma_step(NULL, &sc, &r, true, th, (tvid_real_t)0.01, &at, sig, &conv), 0U);
    CHECK_EQ_INT(tvid_sigma_step(&s, NULL, &r, true, th, (tvid_real_t)0.01, &at, sig, &conv), 0U);
    CHECK_EQ_INT(tvid_sigma_step(&s, &sc, NULL, true, th, (tvid_real_t)0.01, &at, sig, &conv), 0U);
    CHECK_EQ_INT(tvid_sigma_step(&s, &sc, &r, true, NULL, (tvid_real_t)0.01, &at, sig, &conv), 0U);
    CHECK_EQ_INT(tvid_sigma_step(&s, &sc, &r, true, th, (tvid_real_t)0.01, NULL, sig, &conv), 0U);
    CHECK_EQ_INT(tvid_sigma_step(&s, &sc, &r, true, th, (tvid_real_t)0.01, &at, NULL, &conv), 0U);
    CHECK_EQ_INT(tvid_sigma_step(&s, &sc, &r, true, th, (tvid_real_t)0.01, &at, sig, NULL), 0U);
    CHECK(!conv);
}
#endif /* TVID_WITH_SIGMA */

/* ------------------------------------------------------------------------ */
/* The default covariance form keeps P positive definite, checked at every sample
 * (tvid_rls.h, TVID_RLS_FORM_DEFAULT), in the situations where the conventional form in
 * float does not (ASSURANCE.md F1, F4): a start-up with white e and u of rms 10, 20 and 33
 * from sample 0 (start_sample 0, the paper's P0 = 1e4 I), and a stuck input (20 s of ARX
 * data, then constant e and u for 10 minutes, the paper's start). Each run goes through
 * tvid_pipeline_config_default() as given and, beside it, the same configuration with the
 * conventional form (the default before it was TVID_RLS_FORM_DEFAULT), so the test shows
 * that its scenarios break the old float default. */
typedef struct
{
    int stuck;        /* 0: white start-up of rms amplitude; 1: ARX data, then stuck */
    double amplitude; /* start-up rms */
    double e_stuck, u_stuck;
    arx_gen_t g;
    tt_rng_t rng;
} pd_scenario_t;

static void pd_next(pd_scenario_t *s, uint32_t k, tvid_real_t *e, tvid_real_t *u)
{
    if (!s->stuck)
    {
        *e = (tvid_real_t)(s->amplitude * tt_rng_white(&s->rng));
        *u = (tvid_real_t)(s->amplitude * tt_rng_white(&s->rng));
    }
    else if (k < 2000U)
    {
        gen_next(&s->g, e, u);
    }
    else
    {
        *e = (tvid_real_t)s->e_stuck;
        *u = (tvid_real_t)s->u_stuck;
    }
}

/* Samples of @p c's run of @p s at which tvid_pipeline_check() failed; the first in @p first. */
static long pd_run(const tvid_pipeline_config_t *c, pd_scenario_t s, uint32_t n, long *first)
{
    static tvid_pipeline_t pl;
    CHECK_STATUS(tvid_pipeline_init(&pl, c), TVID_OK);
    long bad = 0;
    *first = -1L;
    for (uint32_t k = 0U; k < n; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        tvid_pipeline_output_t o;
        pd_next(&s, k, &e, &u);
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        if (tvid_pipeline_check(&pl) != TVID_OK)
        {
            *first = (bad == 0) ? (long)k : *first;
            bad++;
        }
    }
    CHECK(pl.rls.updates > 0U);
    CHECK_EQ_INT(pl.rls.ud_resets, 0);
    CHECK_EQ_INT(pl.rls.ud_floors, 0);
    return bad;
}

static void test_default_form_holds(void)
{
    const tvid_pipeline_config_t d = cfg_default();
    CHECK_EQ_INT(d.rls.form, TVID_RLS_FORM_DEFAULT);
    tvid_pipeline_config_t conv = d;
    conv.rls.form = TVID_RLS_FORM_CONVENTIONAL;
    long conv_runs_bad = 0;
    long default_bad = 0;
    for (int t = 0; t < 12; t++)
    {
        pd_scenario_t s;
        memset(&s, 0, sizeof(s));
        const double amps[3] = {10.0, 20.0, 33.0};
        const double stuck[3][2] = {{0.5, 0.3}, {2.0, -1.5}, {30.0, 20.0}};
        tvid_pipeline_config_t cd = d;
        tvid_pipeline_config_t cc = conv;
        uint32_t n;
        if (t < 9) /* three seeds per amplitude */
        {
            s.amplitude = amps[t % 3];
            s.rng.s = 1234ULL + (unsigned long long)t;
            cd.rls.start_sample = 0U;
            cc.rls.start_sample = 0U;
            n = 3000U;
        }
        else
        {
            s.stuck = 1;
            s.e_stuck = stuck[t - 9][0];
            s.u_stuck = stuck[t - 9][1];
            gen_init(&s.g, theta_vec, d.rls.nk, 51ULL + (unsigned long long)(t - 9));
            n = 62000U; /* 20 s of ARX data, then 10 minutes stuck */
        }
        long first_d;
        long first_c;
        const long bad_d = pd_run(&cd, s, n, &first_d);
        const long bad_c = pd_run(&cc, s, n, &first_c);
        default_bad += bad_d;
        conv_runs_bad += (bad_c > 0) ? 1 : 0;
        (void)printf("[%s]   %s %g%s: the default form (%s) failed tvid_pipeline_check at %ld of %u samples "
                     "(first %ld), the conventional form at %ld (first %ld)\n",
                     TT_PREC, (t < 9) ? "start-up, rms" : "stuck input, e", (t < 9) ? amps[t % 3] : stuck[t - 9][0],
                     (t < 9) ? "" : " (and u)", (d.rls.form == TVID_RLS_FORM_UD) ? "UD" : "conventional", bad_d,
                     (unsigned)n, first_d, bad_c, first_c);
    }
#if TVID_REAL_FLOAT
    /* The scenarios break the conventional form in float: without that the test proves nothing. */
    CHECK_MSG(conv_runs_bad > 0, "the scenarios no longer break the conventional form in float");
#if TVID_WITH_RLS_UD
    CHECK_MSG(default_bad == 0, "the float default failed the check at %ld samples", default_bad);
#else
    /* Without the UD form the float default is the conventional one, with its weakness. */
    CHECK_EQ_INT(d.rls.form, TVID_RLS_FORM_CONVENTIONAL);
    CHECK(default_bad > 0);
#endif
#else
    /* Double: the default is the paper's form, and these scenarios do not break it. */
    CHECK_EQ_INT(d.rls.form, TVID_RLS_FORM_CONVENTIONAL);
    CHECK_EQ_INT(conv_runs_bad, 0);
    CHECK_MSG(default_bad == 0, "the double default failed the check at %ld samples", default_bad);
#endif
}

/*
 * tvid_pipeline_run(): n samples in one call equal n single steps bit for bit (every output
 * row and the state after), with ft and without, rejected samples included, in chunks of any
 * size (1, 7, the rest) and with outputs left out (NULL); an argument failure processes
 * nothing and writes nothing.
 */
#define RUN_N 2500U
#define RUN_ND 4U
typedef struct
{
    int8_t status[RUN_N];
    uint8_t flags[RUN_N];
    tvid_real_t theta[RUN_N * TVID_RLS_NPARAM];
    tvid_real_t params[RUN_N * TVID_RUN_PARAMS];
    uint8_t params_valid[RUN_N];
    uint8_t iv_event[RUN_N];
    tvid_real_t sigma[RUN_N * TVID_PARAM_COUNT];
    uint8_t sigma_valid[RUN_N];
    tvid_real_t det_centre[RUN_N * RUN_ND];
    uint8_t det_flags[RUN_N * RUN_ND];
    tvid_real_t innov_stat[RUN_N];
    uint8_t innov_dir[RUN_N];
    uint8_t innov_flags[RUN_N];
    uint8_t verdict[RUN_N];
} run_rows_t;

static tvid_pipeline_run_t run_view(run_rows_t *r, size_t at)
{
    tvid_pipeline_run_t v;
    v.status = &r->status[at];
    v.flags = &r->flags[at];
    v.theta = &r->theta[at * TVID_RLS_NPARAM];
    v.params = &r->params[at * TVID_RUN_PARAMS];
    v.params_valid = &r->params_valid[at];
    v.iv_event = &r->iv_event[at];
    v.sigma = &r->sigma[at * TVID_PARAM_COUNT];
    v.sigma_valid = &r->sigma_valid[at];
    v.det_centre = &r->det_centre[at * RUN_ND];
    v.det_flags = &r->det_flags[at * RUN_ND];
    v.innov_stat = &r->innov_stat[at];
    v.innov_dir = &r->innov_dir[at];
    v.innov_flags = &r->innov_flags[at];
    v.verdict = &r->verdict[at];
    return v;
}

/* The pipelines' states equal, bit for bit, apart from the step scratch. */
static bool same_state(const tvid_pipeline_t *a, const tvid_pipeline_t *b)
{
    static tvid_pipeline_t x;
    static tvid_pipeline_t y;
    x = *a;
    y = *b;
    memset(&x.scratch, 0, sizeof x.scratch);
    memset(&y.scratch, 0, sizeof y.scratch);
    return memcmp(&x, &y, sizeof x) == 0;
}

static void test_run(void)
{
    static tvid_pipeline_t a;
    static tvid_pipeline_t b;
    static run_rows_t want;
    static run_rows_t got;
    static tvid_real_t e[RUN_N];
    static tvid_real_t u[RUN_N];
    static tvid_real_t ft[RUN_N];
    tvid_pipeline_config_t c = cfg_default();
    c.n_detectors = RUN_ND;
    c.det_param[2] = TVID_PARAM_TL;
    c.det_param[3] = TVID_PARAM_KE;
    c.det[3].kind = TVID_DETECT_CUSUM;
    c.det[3].threshold = (tvid_real_t)0.01;
    for (uint32_t i = 0U; i < RUN_ND; i++)
    {
        c.det[i].dwell = 10U;
        c.det[i].ma_len = 100U;
        c.det[i].delta = (tvid_real_t)0.001;
    }
#if TVID_WITH_SIGMA
    c.sigma.enabled = true;
    c.det_gate[1] = (tvid_real_t)0.2;
#endif
#if TVID_WITH_INNOV
    /* short warm-ups, so that the statistic is valid and confirms within the run */
    c.innov_enabled = true;
    c.innov.n_dirs = 2U;
    c.innov.dir[0][2] = (tvid_real_t)1.0;
    c.innov.dir[1][0] = (tvid_real_t)-1.0;
    c.innov.bin_len = 20U;
    c.innov.delay_bins = 3U;
    c.innov.ref_warm = 100U;
    c.innov.v_warm = 100U;
    c.innov.threshold = (tvid_real_t)0.5;
    c.innov.dwell = 5U;
#endif
    arx_gen_t g;
    gen_init(&g, theta_vec, c.rls.nk, 5ULL);
    for (uint32_t k = 0U; k < RUN_N; k++)
    {
        gen_next(&g, &e[k], &u[k]);
        ft[k] = (tvid_real_t)(0.5 * (double)e[k]);
    }
    e[700] = (tvid_real_t)NAN;               /* rejected: non-finite */
    u[701] = (tvid_real_t)2.0e4;             /* rejected: beyond input_limit */
    ft[1200] = (tvid_real_t)INFINITY;        /* rejected with ft only */
    for (int with_ft = 0; with_ft < 2; with_ft++)
    {
        memset(&a, 0, sizeof a);
        memset(&b, 0, sizeof b);
        CHECK_STATUS(tvid_pipeline_init(&a, &c), TVID_OK);
        CHECK_STATUS(tvid_pipeline_init(&b, &c), TVID_OK);
        memset(&want, 0x5A, sizeof want);
        memset(&got, 0x5A, sizeof got);
        long confirmed_now = 0;
        long innov_now = 0;
        for (uint32_t k = 0U; k < RUN_N; k++)
        {
            tvid_pipeline_output_t o;
            const tvid_status_t s = with_ft ? tvid_pipeline_step_ft(&a, e[k], u[k], ft[k], &o)
                                            : tvid_pipeline_step(&a, e[k], u[k], &o);
            const tvid_pipeline_run_t v = run_view(&want, k);
            v.status[0] = (int8_t)s;
            v.flags[0] = (uint8_t)((o.estimating ? TVID_RUN_ESTIMATING : 0U) | (o.converging ? TVID_RUN_CONVERGING : 0U) |
                                   (o.retrieved ? TVID_RUN_RETRIEVED : 0U));
            tvid_innov_output_t io;
            memset(&io, 0, sizeof io);
#if TVID_WITH_INNOV
            CHECK_STATUS(tvid_pipeline_innov(&a, &io), TVID_OK);
#else
            CHECK_STATUS(tvid_pipeline_innov(&a, &io), TVID_ERR_ARGUMENT);
#endif
            const bool ok = s == TVID_OK; /* a rejected sample: nothing scored, the detection latched */
            v.innov_stat[0] = ok ? io.stat : (tvid_real_t)0.0;
            v.innov_dir[0] = ok ? (uint8_t)io.dir : 0U;
            v.innov_flags[0] = (uint8_t)(((ok && io.valid) ? TVID_RUN_INNOV_VALID : 0U) |
                                         ((ok && io.raw) ? TVID_RUN_RAW : 0U) | (io.detected ? TVID_RUN_CONFIRMED : 0U) |
                                         ((ok && io.detected && (io.confirmation == o.k)) ? TVID_RUN_CONFIRMED_NOW : 0U));
            tvid_verdict_t vd;
            CHECK_STATUS(tvid_pipeline_verdict(&a, &vd), TVID_OK);
            v.verdict[0] = vd.detected ? vd.source : (uint8_t)TVID_RUN_NO_VERDICT;
            innov_now += ((v.innov_flags[0] & TVID_RUN_CONFIRMED_NOW) != 0U) ? 1 : 0;
            for (uint32_t j = 0U; j < TVID_RLS_NPARAM; j++)
            {
                v.theta[j] = o.theta[j];
            }
            const tvid_real_t p[TVID_RUN_PARAMS] = {o.params.a1c, o.params.a2c, o.params.b0c, o.params.b1c,
                                                    o.params.ke,  o.params.kedot, o.params.zeta, o.params.omega};
            memcpy(v.params, p, sizeof p);
            v.params_valid[0] = o.params.valid;
            v.iv_event[0] = (uint8_t)o.iv_event;
            memcpy(v.sigma, o.sigma, sizeof o.sigma);
            v.sigma_valid[0] = o.sigma_valid;
            for (uint32_t j = 0U; j < RUN_ND; j++)
            {
                const tvid_detection_t *d = &o.det[j];
                v.det_centre[j] = d->centre;
                v.det_flags[j] = (uint8_t)((d->band_valid ? TVID_RUN_BAND_VALID : 0U) | (d->raw ? TVID_RUN_RAW : 0U) |
                                           (d->confirmed ? TVID_RUN_CONFIRMED : 0U) |
                                           (d->confirmed_now ? TVID_RUN_CONFIRMED_NOW : 0U));
                confirmed_now += d->confirmed_now ? 1 : 0;
            }
        }
        const size_t chunk[3] = {1U, 7U, RUN_N - 8U};
        size_t at = 0U;
        for (uint32_t j = 0U; j < 3U; j++)
        {
            const tvid_pipeline_run_t v = run_view(&got, at);
            CHECK_STATUS(tvid_pipeline_run(&b, &e[at], &u[at], with_ft ? &ft[at] : NULL, chunk[j], &v), TVID_OK);
            at += chunk[j];
        }
        CHECK(memcmp(&want, &got, sizeof want) == 0);
        CHECK(same_state(&a, &b));
        CHECK(confirmed_now > 0L); /* the detector flags were exercised */
#if TVID_WITH_INNOV
        CHECK(innov_now == 1L);    /* ... and the innovation detector's */
        CHECK(want.verdict[RUN_N - 1U] != (uint8_t)TVID_RUN_NO_VERDICT);
#endif
        CHECK_EQ_INT(want.status[700], TVID_ERR_NONFINITE);
        CHECK_EQ_INT(want.status[701], TVID_ERR_RANGE);
        CHECK_EQ_INT(want.status[1200], with_ft ? TVID_ERR_NONFINITE : TVID_OK);
#if TVID_WITH_SIGMA
        CHECK((want.flags[0] & TVID_RUN_CONVERGING) != 0U);
#endif
        CHECK((want.flags[RUN_N - 1U] & TVID_RUN_ESTIMATING) != 0U);
        CHECK_STATUS(tvid_pipeline_check(&b), TVID_OK);
    }

    /* no outputs at all: the state advances as with them */
    tvid_pipeline_run_t none;
    memset(&none, 0, sizeof none);
    CHECK_STATUS(tvid_pipeline_init(&a, &c), TVID_OK);
    CHECK_STATUS(tvid_pipeline_init(&b, &c), TVID_OK);
    const tvid_pipeline_run_t v = run_view(&got, 0U);
    CHECK_STATUS(tvid_pipeline_run(&a, e, u, ft, RUN_N, &v), TVID_OK);
    CHECK_STATUS(tvid_pipeline_run(&b, e, u, ft, RUN_N, &none), TVID_OK);
    CHECK(same_state(&a, &b));

    /* argument failures: nothing processed, nothing written */
    static tvid_pipeline_t before;
    before = b;
    memset(&got, 0x5A, sizeof got);
    memcpy(&want, &got, sizeof got);
    const tvid_pipeline_run_t w = run_view(&got, 0U);
    CHECK_STATUS(tvid_pipeline_run(NULL, e, u, ft, 4U, &w), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_run(&b, e, u, ft, 4U, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_run(&b, NULL, u, ft, 4U, &w), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_run(&b, e, NULL, NULL, 4U, &w), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_run(&b, e, u, ft, SIZE_MAX, &w), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_run(&b, e, u, ft, (SIZE_MAX / TVID_RUN_PARAMS) + 1U, &w), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_run(&b, NULL, NULL, NULL, 0U, &w), TVID_OK); /* n = 0: nothing to do */
    CHECK(memcmp(&before, &b, sizeof b) == 0);
    CHECK(memcmp(&want, &got, sizeof got) == 0);
}

#if TVID_WITH_SIGMA
/* tvid_sigma_gate_open(), the rule the pipeline's gates apply (test_gate checks it there). */
static void test_gate_rule(void)
{
    tvid_d2c_t d;
    memset(&d, 0, sizeof d);
    d.ke = (tvid_real_t)-0.1;
    d.kedot = (tvid_real_t)0.05;
    d.zeta = (tvid_real_t)0.3;
    d.omega = (tvid_real_t)10;
    const tvid_real_t s[4] = {(tvid_real_t)0.01, (tvid_real_t)0.02, (tvid_real_t)0.03, (tvid_real_t)2};
    const tvid_real_t g = (tvid_real_t)0.2;
    CHECK(tvid_sigma_gate_open(TVID_PARAM_KE, g, &d, s, 0x0FU));      /* 0.01 <= 0.2 * 0.1 (|Ke|) */
    CHECK(!tvid_sigma_gate_open(TVID_PARAM_KEDOT, g, &d, s, 0x0FU));  /* 0.02 > 0.01 */
    CHECK(tvid_sigma_gate_open(TVID_PARAM_ZETA, g, &d, s, 0x0FU));
    CHECK(tvid_sigma_gate_open(TVID_PARAM_OMEGA, g, &d, s, 0x0FU));   /* at the limit: <= */
    CHECK(!tvid_sigma_gate_open(TVID_PARAM_KE, g, &d, s, 0x0EU));     /* no sigma: shut */
    CHECK(!tvid_sigma_gate_open(TVID_PARAM_TL, g, &d, s, 0x0FU));     /* Kedot's shuts TL's */
    CHECK(tvid_sigma_gate_open(TVID_PARAM_TL, (tvid_real_t)0.5, &d, s, 0x03U));
    CHECK(!tvid_sigma_gate_open(TVID_PARAM_TL, (tvid_real_t)0.5, &d, s, 0x02U));
    /* the gate off: open, whatever the rest */
    CHECK(tvid_sigma_gate_open(TVID_PARAM_KE, (tvid_real_t)0, NULL, NULL, 0U));
    CHECK(tvid_sigma_gate_open((tvid_param_t)99, (tvid_real_t)-1, &d, s, 0U));
    /* on: null pointers and unknown parameters shut */
    CHECK(!tvid_sigma_gate_open(TVID_PARAM_KE, g, NULL, s, 0x0FU));
    CHECK(!tvid_sigma_gate_open(TVID_PARAM_KE, g, &d, NULL, 0x0FU));
    CHECK(!tvid_sigma_gate_open((tvid_param_t)5, g, &d, s, 0x0FU));
}
#endif

int main(void)
{
    TT_RUN(test_defaults);
    TT_RUN(test_arx_run);
    TT_RUN(test_rejected_sample);
    TT_RUN(test_detect_start);
    TT_RUN(test_four_detectors);
    TT_RUN(test_tl_param);
    TT_RUN(test_config_validation);
    TT_RUN(test_flush);
    TT_RUN(test_reset);
    TT_RUN(test_check_detects_corruption);
    TT_RUN(test_ft_carried);
    TT_RUN(test_ft_rejected);
    TT_RUN(test_iv_estimator);
    TT_RUN(test_default_form_holds);
    TT_RUN(test_run);
#if TVID_WITH_SIGMA
    TT_RUN(test_sigma_off_is_the_paper);
    TT_RUN(test_sigma_white_noise);
    TT_RUN(test_gate);
    TT_RUN(test_gate_rule);
    TT_RUN(test_sigma_levels);
    TT_RUN(test_sigma_jacobian);
    TT_RUN(test_sigma_guards);
#else
    TT_RUN(test_sigma_not_built);
#endif
    TT_MAIN_END();
}
