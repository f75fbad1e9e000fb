/* SPDX-License-Identifier: MIT */
/*
 * test_rls.c - the RLS-ARX(2,2,nk) estimator (tvid_rls).
 *
 * The data are generated here from a known theta (the docs/DESIGN.md test vector)
 * by the ARX recursion itself, noise-free and driven by deterministic LCG white
 * noise, so the estimator has an exact answer to converge to. Because the data
 * are generated with the very nk under test, a wrong lag in the regressor
 * (e(k-nk), e(k-nk-1)) shows up as a wrong theta. The state-preservation
 * contracts (rejection, invalid configuration) are checked bit for bit with
 * memcmp, and the windup guard over the full 30 minutes of a released stick.
 */
#include "tvid_test.h"
#include "tvid_test_arx.h"

#include <inttypes.h>
#include <stdlib.h>

/* The docs/DESIGN.md test vector: Ke 0.09, Kedot 0.036, omega 11.25, zeta 0.35 at T = 0.01. */
static const double theta_true[4] = {-1.91211305, 0.92427096, 0.04427659, -0.04318238};
/* A second pilot (an "adapted" one): Ke lower, Kedot higher; poles still stable. */
static const double theta_other[4] = {-1.80, 0.85, 0.09, -0.085};

/* ------------------------------------------------------------------------ */
/* Helpers. */

/* The covariance form the shared tests run with: main() runs them once per form. */
static tvid_rls_form_t g_form = TVID_RLS_FORM_CONVENTIONAL;

static tvid_rls_config_t cfg_default(void)
{
    tvid_rls_config_t c;
    memset(&c, 0, sizeof(c));
    tvid_rls_config_default(&c);
    c.form = g_form;
    return c;
}

/* P of either form (tvid_rls_covariance; for the conventional form a copy of r->p). */
static void cov_of(const tvid_rls_t *r, tvid_real_t p[4][4])
{
    CHECK_STATUS(tvid_rls_covariance(r, p), TVID_OK);
}

static double max_rel_err(const tvid_real_t th[4], const double truth[4])
{
    double worst = 0.0;
    for (int i = 0; i < 4; i++)
    {
        const double r = fabs((double)th[i] - truth[i]) / fabs(truth[i]);
        worst = (r > worst) ? r : worst;
    }
    return worst;
}

static long double trace_of(const tvid_rls_t *r)
{
    tvid_real_t p[4][4];
    cov_of(r, p);
    long double t = 0.0L;
    for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
    {
        t += (long double)p[i][i];
    }
    return t;
}

/* Exact symmetry (bit patterns) and finiteness of P, checked by the test itself. */
static int p_symmetric_finite(const tvid_rls_t *r)
{
    tvid_real_t p[4][4];
    cov_of(r, p);
    for (uint32_t i = 0U; i < TVID_RLS_NPARAM; i++)
    {
        for (uint32_t j = 0U; j < TVID_RLS_NPARAM; j++)
        {
            if (!isfinite((double)p[i][j]) || (memcmp(&p[i][j], &p[j][i], sizeof(tvid_real_t)) != 0))
            {
                return 0;
            }
        }
    }
    return 1;
}

/* A byte-exact snapshot of an instance. */
typedef struct
{
    unsigned char bytes[sizeof(tvid_rls_t)];
} rls_snap_t;

static void snap(rls_snap_t *s, const tvid_rls_t *r)
{
    memcpy(s->bytes, r, sizeof(*r));
}

/* Run n generated samples, checking the invariants after each one. */
static void run_checked(tvid_rls_t *r, arx_gen_t *g, uint32_t n, long *bad_checks)
{
    for (uint32_t i = 0U; i < n; i++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(g, &e, &u);
        CHECK_STATUS(tvid_rls_step(r, e, u), TVID_OK);
        if ((tvid_rls_check(r) != TVID_OK) || !p_symmetric_finite(r))
        {
            (*bad_checks)++;
        }
    }
}

/* ------------------------------------------------------------------------ */

static void test_config_default(void)
{
    const tvid_rls_config_t c = cfg_default();
    CHECK_REL(c.lambda, 0.99609, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.theta0[0], -1.85, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.theta0[1], 0.85, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.theta0[2], 0.08, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.theta0[3], -0.08, TT_TOL(1e-15, 1e-7));
    CHECK_REL(c.p0, 1e4, 1e-15);
    CHECK_REL(c.trace_max, 4e4, 1e-15);
    CHECK(memcmp(&(tvid_real_t){tvid_rls_trace_max_default(c.p0)}, &c.trace_max, sizeof c.trace_max) == 0);
    CHECK_REL(tvid_rls_trace_max_default((tvid_real_t)2.5), 10.0, 0.0);
    CHECK_REL(c.input_limit, 1e4, 1e-15);
    CHECK_EQ_INT(c.nk, 28);
    CHECK_EQ_INT(c.start_sample, 300);
    tvid_rls_config_t paper;
    tvid_rls_config_default(&paper);
    /* The default form (tvid_rls.h): the paper's update in double, so double stays bit-identical;
     * the UD form in float, which keeps P positive definite there (test_default_form_float_holds);
     * the conventional form in a float build without the UD form, the only one it has. */
#if TVID_REAL_FLOAT && TVID_WITH_RLS_UD
    CHECK_EQ_INT(paper.form, TVID_RLS_FORM_UD);
#else
    CHECK_EQ_INT(paper.form, TVID_RLS_FORM_CONVENTIONAL);
#endif
    CHECK_EQ_INT(paper.form, TVID_RLS_FORM_DEFAULT);
    CHECK_STATUS(tvid_rls_config_check(&paper), TVID_OK);
    CHECK_STATUS(tvid_rls_config_check(&c), TVID_OK);
    tvid_rls_config_default(NULL); /* must not crash */

    /* A fresh instance: theta0, P0 = p0 I, not estimating, invariants hold. */
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    for (uint32_t i = 0U; i < 4U; i++)
    {
        CHECK(memcmp(&r.theta[i], &c.theta0[i], sizeof(tvid_real_t)) == 0);
        for (uint32_t j = 0U; j < 4U; j++)
        {
            CHECK_NEAR(r.p[i][j], (i == j) ? 1e4 : 0.0, 0.0);
        }
    }
    CHECK(!tvid_rls_estimating(&r));
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
}

/* Every invalid configuration: TVID_ERR_ARGUMENT from check and init, instance untouched. */
static void test_config_validation(void)
{
    const tvid_real_t nan = (tvid_real_t)NAN;
    const tvid_real_t inf = (tvid_real_t)INFINITY;
    tvid_rls_t r;
    arx_gen_t g;
    long bad = 0;
    tvid_rls_config_t base = cfg_default();
    base.start_sample = 0U;
    memset(&r, 0x5A, sizeof(r));
    CHECK_STATUS(tvid_rls_init(&r, &base), TVID_OK);
    gen_init(&g, theta_true, base.nk, 1ULL);
    run_checked(&r, &g, 200U, &bad); /* a used instance, not a fresh one */
    CHECK_EQ_INT(bad, 0);
    rls_snap_t before;
    snap(&before, &r);

    enum
    {
        N_BAD = 26
    };
    tvid_rls_config_t bad_cfg[N_BAD];
    const char *why[N_BAD];
    int n = 0;
#define BAD(expr, text) TT_BAD_CONFIG(tvid_rls_config_t, bad_cfg, why, n, base, expr, text)
    BAD(c->lambda = (tvid_real_t)0, "lambda 0");
    BAD(c->lambda = (tvid_real_t)-0.5, "lambda < 0");
    BAD(c->lambda = (tvid_real_t)1.0001, "lambda > 1");
    BAD(c->lambda = nan, "lambda NaN");
    BAD(c->lambda = inf, "lambda Inf");
    BAD(c->p0 = (tvid_real_t)0, "p0 0");
    BAD(c->p0 = (tvid_real_t)-1, "p0 < 0");
    BAD(c->p0 = nan, "p0 NaN");
    BAD(c->p0 = inf, "p0 Inf");
    BAD(c->trace_max = (tvid_real_t)(4.0 * (double)c->p0 * (1.0 - (4.0 * TT_EPS))), "trace_max < 4 p0");
    BAD(c->trace_max = (tvid_real_t)(3.0 * (double)c->p0), "trace_max 3 p0");
    BAD(c->trace_max = nan, "trace_max NaN");
    BAD(c->trace_max = inf, "trace_max Inf");
    BAD(c->input_limit = (tvid_real_t)0, "input_limit 0");
    BAD(c->input_limit = (tvid_real_t)-1, "input_limit < 0");
    BAD(c->input_limit = nan, "input_limit NaN");
    BAD(c->input_limit = inf, "input_limit Inf");
    BAD(c->nk = 0U, "nk 0");
    BAD(c->nk = (uint32_t)TVID_NK_MAX + 1U, "nk > TVID_NK_MAX");
    BAD(c->nk = 0xFFFFFFFFU, "nk huge");
    BAD(c->theta0[0] = nan, "theta0[0] NaN");
    BAD(c->theta0[1] = inf, "theta0[1] Inf");
    BAD(c->theta0[2] = -inf, "theta0[2] -Inf");
    BAD(c->theta0[3] = nan, "theta0[3] NaN");
    BAD((c->p0 = (tvid_real_t)(TVID_REAL_FLOAT ? 1e38 : 1e308), c->trace_max = c->p0), "4 p0 overflows");
    BAD(c->lambda = (tvid_real_t)-0.0, "lambda -0");
#undef BAD
    CHECK_EQ_INT(n, N_BAD);
    for (int i = 0; i < n; i++)
    {
        CHECK_MSG(tvid_rls_config_check(&bad_cfg[i]) == TVID_ERR_ARGUMENT, "config_check accepted: %s", why[i]);
        CHECK_MSG(tvid_rls_init(&r, &bad_cfg[i]) == TVID_ERR_ARGUMENT, "init accepted: %s", why[i]);
        CHECK_MSG(memcmp(&before, &r, sizeof(r)) == 0, "init with %s modified the instance", why[i]);
    }

    /* Boundary values are valid. */
    tvid_rls_config_t ok = base;
    ok.lambda = (tvid_real_t)1.0;
    CHECK_STATUS(tvid_rls_config_check(&ok), TVID_OK);
    ok = base;
    ok.trace_max = (tvid_real_t)4.0 * ok.p0;
    CHECK_STATUS(tvid_rls_config_check(&ok), TVID_OK);
    ok = base;
    ok.nk = 1U;
    CHECK_STATUS(tvid_rls_config_check(&ok), TVID_OK);
    ok.nk = (uint32_t)TVID_NK_MAX;
    CHECK_STATUS(tvid_rls_config_check(&ok), TVID_OK);
    ok = base;
    ok.lambda = (tvid_real_t)1e-3;
    ok.input_limit = (tvid_real_t)1e-6;
    CHECK_STATUS(tvid_rls_config_check(&ok), TVID_OK);

    /* Null pointers. */
    CHECK_STATUS(tvid_rls_config_check(NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_rls_init(NULL, &base), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_rls_init(&r, NULL), TVID_ERR_ARGUMENT);
    CHECK(memcmp(&before, &r, sizeof(r)) == 0);
    CHECK_STATUS(tvid_rls_step(NULL, (tvid_real_t)0, (tvid_real_t)0), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_rls_check(NULL), TVID_ERR_ARGUMENT);
    CHECK(!tvid_rls_estimating(NULL));
    tvid_rls_reset(NULL); /* void functions: must not crash */
    tvid_rls_flush(NULL);
}

/*
 * Convergence to the true theta for nk = 1, 28, TVID_NK_MAX on data generated
 * with that nk; an estimator whose nk is off by one on the same data does not
 * converge: the regressor lags are exactly e(k-nk) and e(k-nk-1).
 */
static void test_convergence_and_nk(void)
{
    const uint32_t nks[3] = {1U, 28U, (uint32_t)TVID_NK_MAX};
    for (int t = 0; t < 3; t++)
    {
        const uint32_t nk = nks[t];
        tvid_rls_config_t c = cfg_default();
        c.nk = nk;
        c.start_sample = 0U;
        tvid_rls_t r;
        tvid_rls_t r_lo;
        tvid_rls_t r_hi;
        CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
        tvid_rls_config_t c_lo = c;
        tvid_rls_config_t c_hi = c;
        c_lo.nk = nk - 1U;
        c_hi.nk = nk + 1U;
        const int have_lo = (nk > 1U);
        const int have_hi = (nk < (uint32_t)TVID_NK_MAX);
        if (have_lo)
        {
            CHECK_STATUS(tvid_rls_init(&r_lo, &c_lo), TVID_OK);
        }
        if (have_hi)
        {
            CHECK_STATUS(tvid_rls_init(&r_hi, &c_hi), TVID_OK);
        }
        arx_gen_t g;
        gen_init(&g, theta_true, nk, 1000ULL + nk);
        long bad = 0;
        uint32_t first_update = 0xFFFFFFFFU;
        for (uint32_t k = 0U; k < 4000U; k++)
        {
            tvid_real_t e;
            tvid_real_t u;
            gen_next(&g, &e, &u);
            CHECK_STATUS(tvid_rls_step(&r, e, u), TVID_OK);
            if (tvid_rls_estimating(&r) && (first_update == 0xFFFFFFFFU))
            {
                first_update = k;
            }
            if (have_lo)
            {
                (void)tvid_rls_step(&r_lo, e, u);
            }
            if (have_hi)
            {
                (void)tvid_rls_step(&r_hi, e, u);
            }
            if ((tvid_rls_check(&r) != TVID_OK) || !p_symmetric_finite(&r))
            {
                bad++;
            }
        }
        /* The first regressor that holds only real data is at k = nk + 1. */
        CHECK_EQ_INT(first_update, nk + 1U);
        CHECK_EQ_INT(bad, 0);
        const double err = max_rel_err(r.theta, theta_true);
        CHECK_MSG(err <= TT_TOL(1e-6, 2e-3), "nk %" PRIu32 ": theta relative error %.3g", nk, err);
        if (have_lo)
        {
            CHECK_MSG(max_rel_err(r_lo.theta, theta_true) > 0.05, "nk %" PRIu32 ": estimator with nk-1 converged too",
                      nk);
        }
        if (have_hi)
        {
            CHECK_MSG(max_rel_err(r_hi.theta, theta_true) > 0.05, "nk %" PRIu32 ": estimator with nk+1 converged too",
                      nk);
        }
        (void)printf("[%s]   nk %2" PRIu32 ": theta error %.3g after 4000 samples\n", TT_PREC, nk, err);
    }

    /* No forgetting (lambda = 1) converges too. */
    tvid_rls_config_t c = cfg_default();
    c.lambda = (tvid_real_t)1.0;
    c.start_sample = 0U;
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 5ULL);
    long bad = 0;
    run_checked(&r, &g, 20000U, &bad);
    CHECK_EQ_INT(bad, 0);
    /* Without forgetting the prior P0 = p0 I towards theta0 is never forgotten: a bias
     * of order 1/(p0 sum phi phi') remains, hence the looser bound. */
    const double err = max_rel_err(r.theta, theta_true);
    CHECK_MSG(err <= TT_TOL(1e-5, 2e-3), "lambda 1: theta error %.3g", err);
    (void)printf("[%s]   lambda 1: theta error %.3g after 20000 samples\n", TT_PREC, err);
}

/* start_sample: theta is theta0 (bit for bit) and not estimating before it. */
static void test_start_sample(void)
{
    tvid_rls_config_t c = cfg_default(); /* start 300, nk 28 */
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 7ULL);
    for (uint32_t k = 0U; k < 400U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        CHECK_STATUS(tvid_rls_step(&r, e, u), TVID_OK);
        if (k < 300U)
        {
            CHECK_MSG(!tvid_rls_estimating(&r), "estimating at k %" PRIu32 " < start_sample", k);
            CHECK_MSG(memcmp(r.theta, c.theta0, sizeof(r.theta)) == 0, "theta moved at k %" PRIu32 " < start_sample",
                      k);
        }
        else
        {
            CHECK_MSG(tvid_rls_estimating(&r), "not estimating at k %" PRIu32 " >= start_sample", k);
        }
        if (k == 300U)
        {
            CHECK(memcmp(r.theta, c.theta0, sizeof(r.theta)) != 0);
        }
    }
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);

    /* start_sample later than the delay line: the first update is exactly at start_sample;
     * earlier than it (start 5 < nk + 1): exactly at nk + 1. */
    const uint32_t starts[3] = {5U, 29U, 1000U};
    const uint32_t expect[3] = {29U, 29U, 1000U};
    for (int t = 0; t < 3; t++)
    {
        c.start_sample = starts[t];
        CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
        gen_init(&g, theta_true, c.nk, 8ULL);
        uint32_t first = 0xFFFFFFFFU;
        for (uint32_t k = 0U; k < 1100U; k++)
        {
            tvid_real_t e;
            tvid_real_t u;
            gen_next(&g, &e, &u);
            (void)tvid_rls_step(&r, e, u);
            if (tvid_rls_estimating(&r) && (first == 0xFFFFFFFFU))
            {
                first = k;
            }
        }
        CHECK_EQ_INT(first, expect[t]);
    }
}

/* Rejected samples: right code, state bit-identical except the counter, counter + 1. */
static void test_rejection(void)
{
    tvid_rls_config_t c = cfg_default();
    c.start_sample = 0U;
    tvid_rls_t r;
    (void)memset(&r, 0, sizeof(r)); /* defined padding: the state is compared byte by byte */
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 11ULL);
    long bad = 0;
    run_checked(&r, &g, 500U, &bad);

    const tvid_real_t nan = (tvid_real_t)NAN;
    const tvid_real_t inf = (tvid_real_t)INFINITY;
    const tvid_real_t lim = c.input_limit;
    const tvid_real_t above = (tvid_real_t)((double)lim * (1.0 + (4.0 * TT_EPS)));
    const tvid_real_t huge = (tvid_real_t)(TVID_REAL_FLOAT ? 1e30 : 1e300);
    struct
    {
        tvid_real_t e, u;
        tvid_status_t expect;
    } cases[] = {
        {nan, (tvid_real_t)0.1, TVID_ERR_NONFINITE},  {(tvid_real_t)0.1, nan, TVID_ERR_NONFINITE},
        {inf, (tvid_real_t)0.1, TVID_ERR_NONFINITE},  {(tvid_real_t)0.1, -inf, TVID_ERR_NONFINITE},
        {-inf, inf, TVID_ERR_NONFINITE},              {nan, nan, TVID_ERR_NONFINITE},
        {above, (tvid_real_t)0.1, TVID_ERR_RANGE},    {(tvid_real_t)0.1, -above, TVID_ERR_RANGE},
        {huge, (tvid_real_t)0.1, TVID_ERR_RANGE},     {(tvid_real_t)0.1, -huge, TVID_ERR_RANGE},
        {-huge, huge, TVID_ERR_RANGE},
    };
    const int n_cases = (int)(sizeof(cases) / sizeof(cases[0]));
    for (int i = 0; i < n_cases; i++)
    {
        rls_snap_t before;
        snap(&before, &r);
        const uint32_t rejected = r.rejected;
        CHECK_STATUS(tvid_rls_step(&r, cases[i].e, cases[i].u), cases[i].expect);
        CHECK_EQ_INT(r.rejected, rejected + 1U);
        /* Everything else bit-identical: compare with the counter put back. */
        tvid_rls_t tmp;
        memcpy(&tmp, &r, sizeof(tmp));
        tmp.rejected = rejected;
        CHECK_MSG(memcmp(&before, &tmp, sizeof(tmp)) == 0, "case %d: state changed by a rejected sample", i);
    }
    /* |x| == input_limit exactly is accepted (the limit is inclusive). */
    const uint32_t rejected = r.rejected;
    CHECK_STATUS(tvid_rls_step(&r, lim, -lim), TVID_OK);
    CHECK_EQ_INT(r.rejected, rejected);

    /* Rejections interleaved with a run do not disturb convergence (k does not advance,
     * so the delay line stays contiguous). */
    tvid_rls_t clean;
    tvid_rls_t dirty;
    CHECK_STATUS(tvid_rls_init(&clean, &c), TVID_OK);
    CHECK_STATUS(tvid_rls_init(&dirty, &c), TVID_OK);
    arx_gen_t g1;
    gen_init(&g1, theta_true, c.nk, 12ULL);
    uint32_t n_rej = 0U;
    for (uint32_t k = 0U; k < 3000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g1, &e, &u);
        CHECK_STATUS(tvid_rls_step(&clean, e, u), TVID_OK);
        if ((k % 37U) == 5U)
        {
            CHECK_STATUS(tvid_rls_step(&dirty, nan, u), TVID_ERR_NONFINITE);
            CHECK_STATUS(tvid_rls_step(&dirty, e, huge), TVID_ERR_RANGE);
            n_rej += 2U;
        }
        CHECK_STATUS(tvid_rls_step(&dirty, e, u), TVID_OK);
    }
    CHECK_EQ_INT(dirty.rejected, n_rej);
    CHECK(memcmp(clean.theta, dirty.theta, sizeof(clean.theta)) == 0);
    CHECK(memcmp(clean.p, dirty.p, sizeof(clean.p)) == 0);
    CHECK_EQ_INT(clean.k, dirty.k);
}

/* tvid_rls_check detects corruption of P and theta. */
static void test_check_detects_corruption(void)
{
    tvid_rls_config_t c = cfg_default();
    c.start_sample = 0U;
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 13ULL);
    long bad = 0;
    run_checked(&r, &g, 2000U, &bad);
    CHECK_EQ_INT(bad, 0);
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);

    tvid_rls_t x;
    /* Asymmetric by one ulp. */
    memcpy(&x, &r, sizeof(x));
#if TVID_REAL_FLOAT
    x.p[0][1] = nextafterf(r.p[0][1], 1e30f);
#else
    x.p[0][1] = nextafter(r.p[0][1], 1e300);
#endif
    CHECK(memcmp(&x.p[0][1], &r.p[0][1], sizeof(tvid_real_t)) != 0);
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
#if TVID_REAL_FLOAT
    x.p[3][2] = nextafterf(r.p[3][2], -1e30f);
#else
    x.p[3][2] = nextafter(r.p[3][2], -1e300);
#endif
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* Negative diagonal. */
    memcpy(&x, &r, sizeof(x));
    x.p[2][2] = -x.p[2][2];
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* Zero diagonal. */
    memcpy(&x, &r, sizeof(x));
    x.p[1][1] = (tvid_real_t)0;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* NaN / Inf in P, symmetric. */
    memcpy(&x, &r, sizeof(x));
    x.p[1][3] = (tvid_real_t)NAN;
    x.p[3][1] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[0][0] = (tvid_real_t)INFINITY;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* Symmetric, positive diagonal, but indefinite: |p01| > sqrt(p00 p11). */
    memcpy(&x, &r, sizeof(x));
    x.p[0][1] = (tvid_real_t)(2.0 * sqrt((double)x.p[0][0] * (double)x.p[1][1]));
    x.p[1][0] = x.p[0][1];
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* Trace above the windup cap. */
    memcpy(&x, &r, sizeof(x));
    x.p[0][0] = (tvid_real_t)(2.0 * (double)c.trace_max);
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* Non-finite theta. */
    memcpy(&x, &r, sizeof(x));
    x.theta[2] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* Counters inconsistent: updates before the start sample was ever reached. */
    memcpy(&x, &r, sizeof(x));
    x.started = false;
    x.updates = 1U;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* The check never modifies the instance. */
    memcpy(&x, &r, sizeof(x));
    (void)tvid_rls_check(&r);
    CHECK(memcmp(&x, &r, sizeof(x)) == 0);
}

/*
 * Windup: 30 minutes at 100 Hz of e = u = 0 after convergence. P may grow only
 * up to the cap: trace(P) <= trace_max at every sample, invariants hold at every
 * sample, nothing overflows. Then excitation returns: theta must stay sane with
 * the same pilot, and track a changed pilot to within 5% in 10 s.
 */
static void windup_run(const double theta_after[4], const char *what)
{
    tvid_rls_config_t c = cfg_default();
    c.start_sample = 0U;
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 17ULL);
    long bad = 0;
    run_checked(&r, &g, 3000U, &bad);
    CHECK_EQ_INT(bad, 0);
    CHECK(max_rel_err(r.theta, theta_true) <= TT_TOL(1e-6, 2e-3));
    const double trace_conv = (double)trace_of(&r);

    /* The stick is released: e = 0, and u rings down as the true ARX model says (data stay
     * consistent, so theta must not move), until it is exactly 0 too. */
    g.amplitude = 0.0;
    run_checked(&r, &g, 3000U, &bad);
    CHECK_EQ_INT(bad, 0);
    CHECK(max_rel_err(r.theta, theta_true) <= TT_TOL(1e-6, 2e-3));

    /* The UD form pulls a trace that rounding left over the cap back onto it: within the
     * 16 eps of tvid_rls_check(); the conventional form never rounds above 4 eps. */
    const long double slack = (g_form == TVID_RLS_FORM_UD) ? 16.0L : 4.0L;
    const long double cap = (long double)c.trace_max * (1.0L + (slack * (long double)TT_EPS));
    long over_cap = 0;
    long bad_check = 0;
    long double worst_trace = 0.0L;
    for (uint32_t k = 0U; k < 180000U; k++)
    {
        CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
        const long double tr = trace_of(&r);
        worst_trace = (tr > worst_trace) ? tr : worst_trace;
        if (!(tr <= cap))
        {
            over_cap++;
        }
        if ((tvid_rls_check(&r) != TVID_OK) || !p_symmetric_finite(&r))
        {
            bad_check++;
        }
    }
    CHECK_EQ_INT(over_cap, 0);
    CHECK_EQ_INT(bad_check, 0);
    /* The guard did engage: P grew from its converged size to (nearly) the cap. */
    CHECK((double)worst_trace > (0.5 * (double)c.trace_max));
    CHECK(r.windup_holds > 0U);
    CHECK(max_rel_err(r.theta, theta_true) <= TT_TOL(1e-6, 2e-3)); /* no excitation: theta still */
    (void)printf("[%s]   windup (%s): trace(P) %.3g after convergence, max %.6g (cap %.6g) over 30 min\n", TT_PREC,
                 what, trace_conv, (double)worst_trace, (double)c.trace_max);

    /* Excitation again, from rest (consistent with the zeros just fed). */
    gen_init(&g, theta_after, c.nk, 19ULL);
    gen_zero_history(&g);
    uint32_t within = 0xFFFFFFFFU;
    double worst_err = 0.0;
    for (uint32_t k = 0U; k < 1000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        CHECK_STATUS(tvid_rls_step(&r, e, u), TVID_OK);
        if ((tvid_rls_check(&r) != TVID_OK) || !p_symmetric_finite(&r))
        {
            bad_check++;
        }
        const double err = max_rel_err(r.theta, theta_after);
        worst_err = (err > worst_err) ? err : worst_err;
        if ((err <= 0.05) && (within == 0xFFFFFFFFU))
        {
            within = k;
        }
        if ((err > 0.05) && (within != 0xFFFFFFFFU))
        {
            within = 0xFFFFFFFFU; /* must stay within once there */
        }
    }
    CHECK_EQ_INT(bad_check, 0);
    CHECK_MSG(within < 1000U, "%s: theta not back within 5%% in 1000 samples (now %.3g)", what,
              max_rel_err(r.theta, theta_after));
    /* Tighter than the 5% requirement: what remains is the forgotten old pilot (lambda^1000). */
    CHECK_MSG(max_rel_err(r.theta, theta_after) <= TT_TOL(1e-3, 5e-3), "%s: theta error %.3g after 10 s", what,
              max_rel_err(r.theta, theta_after));
    (void)printf("[%s]   recovery (%s): within 5%% from sample %" PRIu32 " on, worst error during recovery %.3g\n",
                 TT_PREC, what, within, worst_err);
}

static void test_windup(void)
{
    windup_run(theta_true, "same pilot");
    windup_run(theta_other, "changed pilot");
}

/* The windup guard at a cap near the top of the range, where trace_max * denom overflows:
 * a state with most of the trace in an unexcited direction, one update along another
 * (phi = (0 1 0 0), denom = 11). Forgetting would push trace(P) over the cap, so the guard
 * must hold, and tvid_rls_check() must stay OK. */
static void test_windup_guard_near_overflow(void)
{
    tvid_rls_config_t c = cfg_default();
    c.trace_max = TVID_REAL_FLOAT ? (tvid_real_t)8e37 : (tvid_real_t)4e307;
    c.p0 = c.trace_max / (tvid_real_t)10;
    c.input_limit = (tvid_real_t)1e6;
    c.nk = 1U;
    c.start_sample = 0U;
    static tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)-1), TVID_OK);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
    for (uint32_t i = 0U; i < 4U; i++)
    {
        for (uint32_t j = 0U; j < 4U; j++)
        {
            r.p[i][j] = (tvid_real_t)0;
        }
    }
    r.p[0][0] = (tvid_real_t)(0.997 * (double)c.trace_max);
    r.p[1][1] = (tvid_real_t)10;
    r.p[2][2] = (tvid_real_t)10;
    r.p[3][3] = (tvid_real_t)10;
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    const uint32_t holds = r.windup_holds;
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
    CHECK(r.last_updated);
    CHECK_EQ_INT(r.windup_holds, holds + 1U);
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
}

/*
 * Flush after a gap: updates pause until nk + 2 fresh samples (the first update
 * is on the (nk+2)-th), theta and P are kept, and no regressor mixes the two sides
 * of the gap. Without the flush the same gap disturbs theta.
 */
static void test_flush(void)
{
    tvid_rls_config_t c = cfg_default();
    c.start_sample = 0U;
    for (int use_flush = 1; use_flush >= 0; use_flush--)
    {
        tvid_rls_t r;
        CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
        arx_gen_t g;
        gen_init(&g, theta_true, c.nk, 23ULL);
        long bad = 0;
        run_checked(&r, &g, 4000U, &bad);
        CHECK(max_rel_err(r.theta, theta_true) <= TT_TOL(1e-6, 2e-3));
        /* A gap: 57 samples are generated but never delivered. */
        for (int i = 0; i < 57; i++)
        {
            tvid_real_t e;
            tvid_real_t u;
            gen_next(&g, &e, &u);
        }
        tvid_real_t theta_before[4];
        tvid_real_t p_before[4][4];
        memcpy(theta_before, r.theta, sizeof(theta_before));
        memcpy(p_before, r.p, sizeof(p_before));
        const uint32_t k_before = r.k;
        if (use_flush)
        {
            tvid_rls_flush(&r);
            CHECK(memcmp(theta_before, r.theta, sizeof(theta_before)) == 0);
            CHECK(memcmp(p_before, r.p, sizeof(p_before)) == 0);
            CHECK_EQ_INT(r.k, k_before);
        }
        double worst = 0.0;
        for (uint32_t i = 0U; i < 300U; i++)
        {
            tvid_real_t e;
            tvid_real_t u;
            gen_next(&g, &e, &u);
            CHECK_STATUS(tvid_rls_step(&r, e, u), TVID_OK);
            if (use_flush)
            {
                if (i < (c.nk + 1U))
                {
                    CHECK_MSG(!tvid_rls_estimating(&r), "estimating %" PRIu32 " samples after the flush", i + 1U);
                    CHECK(memcmp(theta_before, r.theta, sizeof(theta_before)) == 0);
                }
                else
                {
                    CHECK_MSG(tvid_rls_estimating(&r), "not estimating %" PRIu32 " samples after the flush", i + 1U);
                }
            }
            const double err = max_rel_err(r.theta, theta_true);
            worst = (err > worst) ? err : worst;
        }
        CHECK_EQ_INT(r.k, k_before + 300U); /* k kept counting */
        if (use_flush)
        {
            CHECK_MSG(worst <= TT_TOL(1e-6, 2e-3), "flushed gap disturbed theta by %.3g", worst);
        }
        else
        {
            CHECK_MSG(worst > 1e-3, "unflushed gap did not disturb theta (%.3g): the test cannot tell", worst);
        }
        CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    }
}

/* Reset returns to the just-initialised state and keeps the rejection counter. */
static void test_reset(void)
{
    tvid_rls_config_t c = cfg_default();
    c.start_sample = 50U;
    tvid_rls_t fresh;
    tvid_rls_t r;
    memset(&fresh, 0, sizeof(fresh));
    memset(&r, 0, sizeof(r));
    CHECK_STATUS(tvid_rls_init(&fresh, &c), TVID_OK);
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 29ULL);
    long bad = 0;
    run_checked(&r, &g, 1500U, &bad);
    (void)tvid_rls_step(&r, (tvid_real_t)NAN, (tvid_real_t)0);
    (void)tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)1e20);
    CHECK_EQ_INT(r.rejected, 2);
    tvid_rls_reset(&r);
    CHECK_EQ_INT(r.rejected, 2);
    CHECK(memcmp(r.theta, c.theta0, sizeof(r.theta)) == 0);
    for (uint32_t i = 0U; i < 4U; i++)
    {
        for (uint32_t j = 0U; j < 4U; j++)
        {
            CHECK_NEAR(r.p[i][j], (i == j) ? (double)c.p0 : 0.0, 0.0);
        }
    }
    CHECK(!tvid_rls_estimating(&r));
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    /* Apart from the counter, a reset instance behaves exactly like a fresh one. */
    arx_gen_t g1;
    gen_init(&g1, theta_other, c.nk, 31ULL);
    for (uint32_t k = 0U; k < 1000U; k++)
    {
        tvid_real_t e1;
        tvid_real_t u1;
        gen_next(&g1, &e1, &u1);
        (void)tvid_rls_step(&fresh, e1, u1);
        (void)tvid_rls_step(&r, e1, u1);
        CHECK(tvid_rls_estimating(&fresh) == tvid_rls_estimating(&r));
    }
    CHECK(memcmp(fresh.theta, r.theta, sizeof(r.theta)) == 0);
    CHECK(memcmp(fresh.p, r.p, sizeof(r.p)) == 0);
    CHECK_EQ_INT(fresh.k, r.k);
    CHECK(max_rel_err(r.theta, theta_other) <= TT_TOL(1e-6, 2e-3));
}

/* Ten minutes of excitation: the invariants (exact symmetry, positive definiteness)
 * hold at every sample in both precisions; theta stays on the truth. */
static void test_long_run_invariants(void)
{
    tvid_rls_config_t c = cfg_default();
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 37ULL);
    long bad = 0;
    double worst = 0.0;
    for (uint32_t k = 0U; k < 60000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        /* Amplitude varies over four decades, as a pilot's stick activity does. */
        g.amplitude = pow(10.0, 2.0 * sin((double)k * 2.0e-4)) * 0.1;
        gen_next(&g, &e, &u);
        CHECK_STATUS(tvid_rls_step(&r, e, u), TVID_OK);
        if ((tvid_rls_check(&r) != TVID_OK) || !p_symmetric_finite(&r))
        {
            bad++;
        }
        if (k >= 5000U)
        {
            const double err = max_rel_err(r.theta, theta_true);
            worst = (err > worst) ? err : worst;
        }
    }
    CHECK_EQ_INT(bad, 0);
    CHECK_MSG(worst <= TT_TOL(1e-9, 5e-3), "theta error %.3g during a 10-minute run", worst);
    CHECK_EQ_INT(r.updates, r.k - 300U);
    (void)printf("[%s]   10-minute run: worst theta error %.3g after 50 s\n", TT_PREC, worst);
}

/*
 * Sample-index wrap (white box: k and the update counter are preset as if the
 * estimator had run for 2^32 - 50 samples, 497 days at 100 Hz). Estimation
 * must carry on through the uint32 wrap of k, and the invariant check must not
 * start failing there.
 */
static void test_index_wrap(void)
{
    tvid_rls_config_t c = cfg_default();
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 41ULL);
    long bad = 0;
    run_checked(&r, &g, 2000U, &bad);
    CHECK_EQ_INT(bad, 0);
    r.k = 0xFFFFFFFFU - 49U;
    r.updates = r.k - c.start_sample;
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    long not_estimating = 0;
    long bad_check = 0;
    for (uint32_t i = 0U; i < 400U; i++)
    {
        tvid_real_t e;
        tvid_real_t u;
        gen_next(&g, &e, &u);
        CHECK_STATUS(tvid_rls_step(&r, e, u), TVID_OK);
        not_estimating += tvid_rls_estimating(&r) ? 0 : 1;
        bad_check += (tvid_rls_check(&r) == TVID_OK) ? 0 : 1;
    }
    CHECK_MSG(not_estimating == 0, "estimation paused for %ld samples after k wrapped", not_estimating);
    CHECK_MSG(bad_check == 0, "tvid_rls_check failed on %ld samples after k wrapped", bad_check);
}

/* ------------------------------------------------------------------------ */
/* The UD form (Bierman): against an independent oracle, and the float findings F1, F4. */

#if !TVID_WITH_RLS_UD
/* Built without it (TVID_WITH_RLS_UD 0): the form is rejected, the instance left untouched. */
static void test_ud_not_built(void)
{
    /* The default falls back on the conventional form, in float too, and is accepted. */
    tvid_rls_config_t d;
    tvid_rls_config_default(&d);
    CHECK_EQ_INT(d.form, TVID_RLS_FORM_CONVENTIONAL);
    CHECK_STATUS(tvid_rls_config_check(&d), TVID_OK);
    tvid_rls_config_t c = cfg_default();
    CHECK_STATUS(tvid_rls_config_check(&c), TVID_OK);
    c.form = TVID_RLS_FORM_UD;
    CHECK_STATUS(tvid_rls_config_check(&c), TVID_ERR_ARGUMENT);
    tvid_rls_t r;
    memset(&r, 0x5A, sizeof(r));
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_ERR_ARGUMENT);
    CHECK(((const unsigned char *)&r)[0] == 0x5AU);
}
#else

/* The conventional update in long double (80-bit on x86; on Arm EABI it is double), with
 * the library's windup rule, fed the same samples: the oracle both forms are held to. */
typedef struct
{
    long double th[4];
    long double p[4][4];
    long double e_hist[TVID_RLS_DELAY_LEN];
    long double u1, u2;
    uint32_t k, nk, start;
    long double lambda, cap;
} oracle_t;

static void oracle_init(oracle_t *o, const tvid_rls_config_t *c)
{
    memset(o, 0, sizeof(*o));
    for (uint32_t i = 0U; i < 4U; i++)
    {
        o->th[i] = (long double)c->theta0[i];
        o->p[i][i] = (long double)c->p0;
    }
    o->nk = c->nk;
    o->start = c->start_sample;
    o->lambda = (long double)c->lambda;
    o->cap = (long double)c->trace_max;
}

static void oracle_step(oracle_t *o, tvid_real_t e, tvid_real_t u)
{
    o->e_hist[o->k % TVID_RLS_DELAY_LEN] = (long double)e;
    if ((o->k >= o->start) && (o->k >= (o->nk + 1U)))
    {
        const long double phi[4] = {-o->u1, -o->u2, o->e_hist[(o->k - o->nk) % TVID_RLS_DELAY_LEN],
                                    o->e_hist[(o->k - o->nk - 1U) % TVID_RLS_DELAY_LEN]};
        long double v[4] = {0.0L, 0.0L, 0.0L, 0.0L};
        long double den = o->lambda;
        long double err = (long double)u;
        long double trace = 0.0L;
        long double vv = 0.0L;
        for (int i = 0; i < 4; i++)
        {
            for (int j = 0; j < 4; j++)
            {
                v[i] += o->p[i][j] * phi[j];
            }
        }
        for (int i = 0; i < 4; i++)
        {
            den += phi[i] * v[i];
            err -= phi[i] * o->th[i];
            trace += o->p[i][i];
            vv += v[i] * v[i];
        }
        const long double scale = (((trace - (vv / den)) / o->lambda) > o->cap) ? 1.0L : 1.0L / o->lambda;
        for (int i = 0; i < 4; i++)
        {
            o->th[i] += (v[i] / den) * err;
            for (int j = 0; j < 4; j++)
            {
                o->p[i][j] = (o->p[i][j] - ((v[i] * v[j]) / den)) * scale;
            }
        }
    }
    o->u2 = o->u1;
    o->u1 = (long double)u;
    o->k++;
}

/* Largest |theta - oracle| / |oracle| and |P - oracle| / trace(oracle P). */
static void oracle_err(const oracle_t *o, const tvid_rls_t *r, double *th_err, double *p_err)
{
    tvid_real_t p[4][4];
    cov_of(r, p);
    long double tr = 0.0L;
    for (int i = 0; i < 4; i++)
    {
        tr += o->p[i][i];
    }
    for (int i = 0; i < 4; i++)
    {
        const double et = (double)(fabsl((long double)r->theta[i] - o->th[i]) / fabsl(o->th[i]));
        *th_err = (et > *th_err) ? et : *th_err;
        for (int j = 0; j < 4; j++)
        {
            const double ep = (double)(fabsl((long double)p[i][j] - o->p[i][j]) / tr);
            *p_err = (ep > *p_err) ? ep : *p_err;
        }
    }
}

/* Well-conditioned runs (the ARX data of the other tests, amplitude over two decades, the
 * paper's settings from sample 0, and lambda 1): the UD form equals the long double oracle
 * as closely as the conventional form does, and both forms agree with each other. */
static void test_ud_matches_oracle(void)
{
    const double lambdas[2] = {0.99609, 1.0};
    for (int t = 0; t < 2; t++)
    {
        tvid_rls_config_t c;
        tvid_rls_config_default(&c);
        c.start_sample = 0U;
        c.lambda = (tvid_real_t)lambdas[t];
        tvid_rls_t conv;
        tvid_rls_t ud;
        CHECK_STATUS(tvid_rls_init(&conv, &c), TVID_OK);
        c.form = TVID_RLS_FORM_UD;
        CHECK_STATUS(tvid_rls_init(&ud, &c), TVID_OK);
        oracle_t o;
        oracle_init(&o, &c);
        arx_gen_t g;
        gen_init(&g, theta_true, c.nk, 43ULL + (unsigned long long)t);
        double th_ud = 0.0;
        double p_ud = 0.0;
        double th_conv = 0.0;
        double p_conv = 0.0;
        double th_pair = 0.0;
        long bad = 0;
        for (uint32_t k = 0U; k < 20000U; k++)
        {
            tvid_real_t e;
            tvid_real_t u;
            g.amplitude = pow(10.0, sin((double)k * 3.0e-4));
            gen_next(&g, &e, &u);
            CHECK_STATUS(tvid_rls_step(&conv, e, u), TVID_OK);
            CHECK_STATUS(tvid_rls_step(&ud, e, u), TVID_OK);
            oracle_step(&o, e, u);
            bad += ((tvid_rls_check(&ud) != TVID_OK) || !p_symmetric_finite(&ud)) ? 1 : 0;
            if (k >= 100U) /* after the first updates from P0 = 1e4 I */
            {
                oracle_err(&o, &ud, &th_ud, &p_ud);
                oracle_err(&o, &conv, &th_conv, &p_conv);
                for (int i = 0; i < 4; i++)
                {
                    const double d = fabs((double)ud.theta[i] - (double)conv.theta[i]) / fabs((double)conv.theta[i]);
                    th_pair = (d > th_pair) ? d : th_pair;
                }
            }
        }
        CHECK_EQ_INT(bad, 0);
        CHECK_EQ_INT(ud.updates, conv.updates);
        CHECK_EQ_INT(ud.ud_floors, 0);
        CHECK_EQ_INT(ud.ud_resets, 0);
        CHECK_MSG(th_ud <= TT_TOL(1e-10, 2e-3), "lambda %g: UD theta off the oracle by %.3g", lambdas[t], th_ud);
        CHECK_MSG(p_ud <= TT_TOL(1e-10, 2e-3), "lambda %g: UD P off the oracle by %.3g", lambdas[t], p_ud);
        CHECK_MSG(th_pair <= TT_TOL(1e-10, 2e-3), "lambda %g: UD and conventional theta differ by %.3g", lambdas[t],
                  th_pair);
        (void)printf("[%s]   UD vs long double oracle, lambda %g, 20000 samples: theta %.3g, P %.3g (conventional "
                     "%.3g, %.3g); UD vs conventional theta %.3g\n",
                     TT_PREC, lambdas[t], th_ud, p_ud, th_conv, p_conv, th_pair);
    }
}

/* Run n samples from next(), both forms side by side; count the samples at which
 * tvid_rls_check() fails in each, and the first failure of the conventional form. */
typedef void (*sample_fn)(void *ctx, uint32_t k, tvid_real_t *e, tvid_real_t *u);

typedef struct
{
    long conv_bad;
    uint32_t conv_first;
    long ud_bad;
    double ud_min_var; /* smallest variance P_ii of the UD form seen */
} pair_run_t;

static pair_run_t run_pair(const tvid_rls_config_t *base, uint32_t n, sample_fn next, void *ctx)
{
    tvid_rls_config_t c = *base;
    static tvid_rls_t conv;
    static tvid_rls_t ud;
    c.form = TVID_RLS_FORM_CONVENTIONAL;
    CHECK_STATUS(tvid_rls_init(&conv, &c), TVID_OK);
    c.form = TVID_RLS_FORM_UD;
    CHECK_STATUS(tvid_rls_init(&ud, &c), TVID_OK);
    pair_run_t res = {0L, 0xFFFFFFFFU, 0L, 1e300};
    for (uint32_t k = 0U; k < n; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        next(ctx, k, &e, &u);
        CHECK_STATUS(tvid_rls_step(&conv, e, u), TVID_OK);
        CHECK_STATUS(tvid_rls_step(&ud, e, u), TVID_OK);
        if (tvid_rls_check(&conv) != TVID_OK)
        {
            res.conv_bad++;
            res.conv_first = (res.conv_first == 0xFFFFFFFFU) ? k : res.conv_first;
        }
        if ((tvid_rls_check(&ud) != TVID_OK) || !p_symmetric_finite(&ud))
        {
            res.ud_bad++;
        }
        tvid_real_t p[4][4];
        cov_of(&ud, p);
        for (int i = 0; i < 4; i++)
        {
            res.ud_min_var = ((double)p[i][i] < res.ud_min_var) ? (double)p[i][i] : res.ud_min_var;
        }
    }
    CHECK_EQ_INT(ud.ud_resets, 0);
    CHECK_EQ_INT(ud.ud_floors, 0);
    CHECK(ud.updates > 0U);
    return res;
}

typedef struct
{
    tt_rng_t rng;
    double amplitude;
} white_ctx_t;

static void white_pair(void *ctx, uint32_t k, tvid_real_t *e, tvid_real_t *u)
{
    white_ctx_t *w = ctx;
    (void)k;
    *e = (tvid_real_t)(w->amplitude * tt_rng_white(&w->rng));
    *u = (tvid_real_t)(w->amplitude * tt_rng_white(&w->rng));
}

/* F1: large start-up inputs, the paper's P0 = 1e4 I, white e and u from sample 0. The
 * conventional form in float loses positive definiteness (the regression: it still does);
 * the UD form passes tvid_rls_check() at every sample, in both precisions. */
static void test_ud_f1_large_inputs(void)
{
    const double amps[4] = {20.0, 100.0, 1000.0, 5000.0};
    long conv_runs_bad = 0;
    for (int t = 0; t < 4; t++)
    {
        tvid_rls_config_t c;
        tvid_rls_config_default(&c);
        c.start_sample = 0U;
        white_ctx_t w = {{1234ULL + (unsigned long long)t}, amps[t]};
        const pair_run_t r = run_pair(&c, 3000U, white_pair, &w);
        CHECK_MSG(r.ud_bad == 0, "F1 amplitude %g: UD check failed at %ld samples", amps[t], r.ud_bad);
        conv_runs_bad += (r.conv_bad > 0) ? 1 : 0;
        (void)printf("[%s]   F1 white inputs amplitude %g: conventional check failed at %ld of 3000 samples "
                     "(first %ld), UD at %ld\n",
                     TT_PREC, amps[t], r.conv_bad, (r.conv_bad > 0) ? (long)r.conv_first : -1L, r.ud_bad);
    }
#if TVID_REAL_FLOAT
    CHECK_MSG(conv_runs_bad > 0, "F1 no longer reproduces in float: the test proves nothing");
#else
    CHECK_EQ_INT(conv_runs_bad, 0);
#endif
}

/* F4: a stuck input. Normal excitation for 20 s, then constant e and u for 10 minutes: only
 * one direction is excited, forgetting inflates the others to the cap. */
typedef struct
{
    arx_gen_t g;
    double e_stuck;
    double u_stuck;
} stuck_ctx_t;

static void stuck_pair(void *ctx, uint32_t k, tvid_real_t *e, tvid_real_t *u)
{
    stuck_ctx_t *s = ctx;
    if (k < 2000U)
    {
        gen_next(&s->g, e, u);
    }
    else
    {
        *e = (tvid_real_t)s->e_stuck;
        *u = (tvid_real_t)s->u_stuck;
    }
}

static void test_ud_f4_stuck_input(void)
{
    const double stuck[3][2] = {{0.5, 0.3}, {2.0, -1.5}, {30.0, 20.0}};
    long conv_runs_bad = 0;
    for (int t = 0; t < 3; t++)
    {
        tvid_rls_config_t c;
        tvid_rls_config_default(&c);
        stuck_ctx_t s;
        gen_init(&s.g, theta_true, c.nk, 51ULL + (unsigned long long)t);
        s.e_stuck = stuck[t][0];
        s.u_stuck = stuck[t][1];
        const pair_run_t r = run_pair(&c, 62000U, stuck_pair, &s);
        CHECK_MSG(r.ud_bad == 0, "F4 stuck (%g, %g): UD check failed at %ld samples", stuck[t][0], stuck[t][1],
                  r.ud_bad);
        CHECK(r.ud_min_var > 0.0);
        conv_runs_bad += (r.conv_bad > 0) ? 1 : 0;
        (void)printf("[%s]   F4 stuck input (e %g, u %g) for 10 min: conventional check failed at %ld samples (first "
                     "%ld), UD at %ld; smallest UD variance %.3g\n",
                     TT_PREC, stuck[t][0], stuck[t][1], r.conv_bad, (r.conv_bad > 0) ? (long)r.conv_first : -1L,
                     r.ud_bad, r.ud_min_var);
    }
    (void)printf("[%s]   F4 stuck input: the conventional form failed in %ld of 3 runs\n", TT_PREC, conv_runs_bad);
}

/* F1 (review of 2026-12-13): the paper's configuration on a drifting plant, the theta0 model
 * itself (pole at z = 1; its zero at z = 1 cancels it, so one direction of the regressor is
 * never excited), driven by e = +-1, 5 minutes. The review's exact data are not recorded: here
 * the conventional float form first fails at sample 19 951 with seed 1 (seeds 2, 3: not within
 * 30 000 samples). */
typedef struct
{
    tt_rng_t rng;
    double e_hist[TVID_RLS_DELAY_LEN];
    double u1, u2;
    uint32_t nk;
} drift_ctx_t;

static void drift_pair(void *ctx, uint32_t k, tvid_real_t *e, tvid_real_t *u)
{
    drift_ctx_t *d = ctx;
    const double th[4] = {-1.85, 0.85, 0.08, -0.08};
    const double ek = (tt_rng_uniform(&d->rng) < 0.5) ? -1.0 : 1.0;
    d->e_hist[k % TVID_RLS_DELAY_LEN] = ek;
    const double e_nk = (k >= d->nk) ? d->e_hist[(k - d->nk) % TVID_RLS_DELAY_LEN] : 0.0;
    const double e_nk1 = (k > d->nk) ? d->e_hist[(k - d->nk - 1U) % TVID_RLS_DELAY_LEN] : 0.0;
    const double uk = (double)(tvid_real_t)((-th[0] * d->u1) - (th[1] * d->u2) + (th[2] * e_nk) + (th[3] * e_nk1));
    d->u2 = d->u1;
    d->u1 = uk;
    *e = (tvid_real_t)ek;
    *u = (tvid_real_t)uk;
}

static void test_ud_drifting_plant(void)
{
    long conv_runs_bad = 0;
    for (unsigned long long seed = 1ULL; seed <= 3ULL; seed++)
    {
        tvid_rls_config_t c;
        tvid_rls_config_default(&c);
        drift_ctx_t d;
        memset(&d, 0, sizeof(d));
        d.rng.s = seed;
        d.nk = c.nk;
        const pair_run_t r = run_pair(&c, 30000U, drift_pair, &d);
        CHECK_MSG(r.ud_bad == 0, "drifting plant, seed %llu: UD check failed at %ld samples", seed, r.ud_bad);
        conv_runs_bad += (r.conv_bad > 0) ? 1 : 0;
        (void)printf("[%s]   drifting plant (pole at z = 1, e = +-1), seed %llu: conventional check failed at %ld of "
                     "30000 samples (first %ld), UD at %ld\n",
                     TT_PREC, seed, r.conv_bad, (r.conv_bad > 0) ? (long)r.conv_first : -1L, r.ud_bad);
    }
#if TVID_REAL_FLOAT
    CHECK_MSG(conv_runs_bad > 0, "the drifting plant no longer breaks the conventional form in float: "
                                 "the test proves nothing");
#endif
}

/* UD configuration, storage, covariance and invariant check (white box). */
static void test_ud_contract(void)
{
    tvid_rls_config_t c;
    tvid_rls_config_default(&c);
    c.form = TVID_RLS_FORM_UD;
    c.start_sample = 0U;
    CHECK_STATUS(tvid_rls_config_check(&c), TVID_OK);
    tvid_rls_config_t bad = c;
    bad.form = (tvid_rls_form_t)2;
    CHECK_STATUS(tvid_rls_config_check(&bad), TVID_ERR_ARGUMENT);
    /* A subnormal P0 would start D below the floor: refused in the UD form only. */
    bad = c;
    bad.p0 = (tvid_real_t)((double)TVID_RLS_UD_D_MIN / 2.0);
    bad.trace_max = (tvid_real_t)4.0 * bad.p0;
    CHECK_STATUS(tvid_rls_config_check(&bad), TVID_ERR_ARGUMENT);
    bad.form = TVID_RLS_FORM_CONVENTIONAL;
    CHECK_STATUS(tvid_rls_config_check(&bad), TVID_OK);
    bad.form = TVID_RLS_FORM_UD;
    bad.p0 = TVID_RLS_UD_D_MIN;
    bad.trace_max = (tvid_real_t)1.0;
    CHECK_STATUS(tvid_rls_config_check(&bad), TVID_OK);

    tvid_rls_t r;
    tvid_real_t p[4][4];
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    CHECK_STATUS(tvid_rls_covariance(NULL, p), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_rls_covariance(&r, NULL), TVID_ERR_ARGUMENT);
    arx_gen_t g;
    gen_init(&g, theta_true, c.nk, 61ULL);
    long bad_checks = 0;
    run_checked(&r, &g, 2000U, &bad_checks);
    CHECK_EQ_INT(bad_checks, 0);
    /* Storage: D on the diagonal, U above, exact zeros below; P = U D U' from the accessor. */
    cov_of(&r, p);
    for (int i = 0; i < 4; i++)
    {
        CHECK(r.p[i][i] > (tvid_real_t)0);
        for (int j = 0; j < 4; j++)
        {
            if (i > j)
            {
                CHECK_NEAR(r.p[i][j], 0.0, 0.0);
            }
            long double want = 0.0L;
            long double mag = 0.0L; /* sum of |terms|: the rounding bound of the computed sum */
            for (int l = (i > j) ? i : j; l < 4; l++)
            {
                const long double uil = (l == i) ? 1.0L : (long double)r.p[i][l];
                const long double ujl = (l == j) ? 1.0L : (long double)r.p[j][l];
                want += uil * (long double)r.p[l][l] * ujl;
                mag += fabsl(uil * (long double)r.p[l][l] * ujl);
            }
            CHECK_MSG(fabsl((long double)p[i][j] - want) <= 8.0L * (long double)TT_EPS * mag,
                      "P[%d][%d] %.9g, U D U' %.9Lg", i, j, (double)p[i][j], want);
        }
    }

    /* Each corruption the UD check exists for. */
    tvid_rls_t x;
    memcpy(&x, &r, sizeof(x));
    x.p[2][1] = (tvid_real_t)1e-6; /* U not upper triangular */
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[3][0] = (tvid_real_t)-1e-6;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[1][1] = (tvid_real_t)0; /* D = 0: P singular */
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[3][3] = -x.p[3][3];
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[0][0] = (tvid_real_t)((double)TVID_RLS_UD_D_MIN / 2.0); /* below the floor */
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[2][2] = (tvid_real_t)INFINITY;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[1][3] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.p[0][2] = (tvid_real_t)(1e3 * sqrt((double)c.trace_max / (double)x.p[2][2])); /* trace over the cap */
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    memcpy(&x, &r, sizeof(x));
    x.theta[1] = (tvid_real_t)INFINITY;
    CHECK_STATUS(tvid_rls_check(&x), TVID_ERR_INVARIANT);
    /* An asymmetric-looking U is no corruption in the UD form: U is not symmetric. */
    memcpy(&x, &r, sizeof(x));
    x.p[0][1] = (tvid_real_t)((double)x.p[0][1] + 0.125);
    CHECK_STATUS(tvid_rls_check(&x), TVID_OK);
}

/* The UD guards (white box, inputs near the overflow range): an update that would take a D
 * below TVID_RLS_UD_D_MIN is floored and counted; one whose result is not finite leaves theta
 * alone, resets U and D to P0 and is counted; both keep tvid_rls_check() OK. */
static void test_ud_guards(void)
{
    tvid_rls_config_t c;
    tvid_rls_config_default(&c);
    c.form = TVID_RLS_FORM_UD;
    c.lambda = (tvid_real_t)1.0;
    c.p0 = (tvid_real_t)1.0;
    c.trace_max = (tvid_real_t)4.0;
    c.nk = 1U;
    c.start_sample = 0U;
    /* phi = (f0, 0, 0, 0): beta_1 = 1 + f0^2 and D_0 becomes 1 / beta_1. f0^2 just below the
     * overflow threshold takes D_0 below the smallest normal number; f0^2 above it overflows. */
    const double f_floor = TVID_REAL_FLOAT ? 1e19 : 1e154;
    const double f_over = TVID_REAL_FLOAT ? 1e20 : 1e155;
    c.input_limit = (tvid_real_t)(10.0 * f_over);
    tvid_rls_t r;
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)-f_floor), TVID_OK);
    CHECK(!tvid_rls_estimating(&r));
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
    CHECK(tvid_rls_estimating(&r));
    CHECK_EQ_INT(r.ud_floors, 1);
    CHECK_EQ_INT(r.ud_resets, 0);
    CHECK_NEAR(r.p[0][0], (double)TVID_RLS_UD_D_MIN, 0.0);
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    tvid_real_t p[4][4];
    cov_of(&r, p);
    CHECK(p[0][0] > (tvid_real_t)0);

    /* Overflow: phi' P phi is infinite. theta kept, U = I, D = p0, not estimating. */
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)-f_over), TVID_OK);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
    CHECK(!tvid_rls_estimating(&r));
    CHECK_EQ_INT(r.ud_resets, 1);
    CHECK_EQ_INT(r.updates, 0);
    CHECK(memcmp(r.theta, c.theta0, sizeof(r.theta)) == 0);
    for (int i = 0; i < 4; i++)
    {
        for (int j = 0; j < 4; j++)
        {
            CHECK_NEAR(r.p[i][j], (i == j) ? 1.0 : 0.0, 0.0);
        }
    }
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    /* The huge u is still u(k-2) for the next sample (reset once more); then it updates again. */
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0.5, (tvid_real_t)0.25), TVID_OK);
    CHECK(!tvid_rls_estimating(&r));
    CHECK_EQ_INT(r.ud_resets, 2);
    CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0.5, (tvid_real_t)0.25), TVID_OK);
    CHECK(tvid_rls_estimating(&r));
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    /* Reset clears the UD counters (the rejection counter stays). */
    tvid_rls_reset(&r);
    CHECK_EQ_INT(r.ud_resets, 0);
    CHECK_EQ_INT(r.ud_floors, 0);

    /* Windup hold with a trace that rounding left just above the cap (within the check's
     * 16 eps): the trace is scaled back onto the cap. */
    CHECK_STATUS(tvid_rls_init(&r, &c), TVID_OK);
    r.p[0][0] = (tvid_real_t)((double)r.p[0][0] * (1.0 + 8.0 * TT_EPS));
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
    for (int k = 0; k < 3; k++)
    {
        CHECK_STATUS(tvid_rls_step(&r, (tvid_real_t)0, (tvid_real_t)0), TVID_OK);
    }
    CHECK(tvid_rls_estimating(&r));
    CHECK_EQ_INT(r.windup_holds, 1);
    CHECK((double)trace_of(&r) <= (double)c.trace_max * (1.0 + 2.0 * TT_EPS));
    CHECK_STATUS(tvid_rls_check(&r), TVID_OK);
}
#endif /* TVID_WITH_RLS_UD */

int main(void)
{
    TT_RUN(test_config_default);
    TT_RUN(test_config_validation);
    TT_RUN(test_convergence_and_nk);
    TT_RUN(test_start_sample);
    TT_RUN(test_rejection);
    TT_RUN(test_check_detects_corruption);
    TT_RUN(test_windup);
    TT_RUN(test_windup_guard_near_overflow);
    TT_RUN(test_flush);
    TT_RUN(test_reset);
    TT_RUN(test_long_run_invariants);
    TT_RUN(test_index_wrap);
#if TVID_WITH_RLS_UD
    TT_RUN(test_ud_matches_oracle);
    TT_RUN(test_ud_f1_large_inputs);
    TT_RUN(test_ud_f4_stuck_input);
    TT_RUN(test_ud_drifting_plant);
    TT_RUN(test_ud_contract);
    TT_RUN(test_ud_guards);
    /* The contract tests again, in the UD form (config, convergence, start, rejection, windup
     * and its guard, flush, reset, long run, index wrap: everything but the corruption test of
     * the conventional P). */
    g_form = TVID_RLS_FORM_UD;
    TT_RUN(test_config_default);
    TT_RUN(test_config_validation);
    TT_RUN(test_convergence_and_nk);
    TT_RUN(test_start_sample);
    TT_RUN(test_rejection);
    TT_RUN(test_windup);
    TT_RUN(test_windup_guard_near_overflow);
    TT_RUN(test_flush);
    TT_RUN(test_reset);
    TT_RUN(test_long_run_invariants);
    TT_RUN(test_index_wrap);
#else
    TT_RUN(test_ud_not_built);
#endif
    TT_MAIN_END();
}
