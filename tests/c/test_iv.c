/* SPDX-License-Identifier: MIT */
/*
 * test_iv.c - the closed-loop recursive IV estimator (tvid_iv).
 *
 * The data come from a closed loop simulated here: the docs/DESIGN.md test pilot as an exact
 * ARX(2,2,28) process, the pre-change controlled element Kc/(s^2 + wc s) (Kc 90, wc 6) under
 * ZOH, a sum-of-sines forcing function, and optionally a remnant at the stick through
 * 1/(0.2 s + 1) (deterministic LCG noise). The exactness oracle: whatever instruments the
 * auxiliary loop produced, the recursive IV must equal the exponentially weighted batch IV
 * solution on the same (phi, z, u), computed here in long double from the instruments read
 * out of the instance before each step. The rest: configuration validation, rejection
 * (bit-identical state), fall-back on a degenerate instrument, and invariants under stuck
 * inputs, a released stick, huge inputs, NaN inputs, flush and reset.
 */
#include "tvid_test.h"

#include <stdlib.h>

#define TVID_R(x) ((tvid_real_t)(x))

static const double theta_true[4] = {-1.91211305, 0.92427096, 0.04427659, -0.04318238};

/* ------------------------------------------------------------------------ */
/* A closed loop: pilot (ARX, nk 28) + CE (Kc/(s^2 + wc s), ZOH) + remnant at the stick. */

#define LOOP_NK 28U
#define LOOP_HIST 64U

typedef struct
{
    double e_hist[LOOP_HIST]; /* e(k - i) at (k - i) mod LOOP_HIST */
    double up1;
    double up2;
    double y;
    double yd;
    double n_f;   /* remnant filter state */
    double kn;    /* remnant gain */
    double E, g, h1, h2;
    double theta[4];
    unsigned long long lcg;
    uint32_t k;
} loop_t;

static double lcg_uniform(unsigned long long *s)
{
    *s = (*s * 6364136223846793005ULL) + 1442695040888963407ULL;
    return ((double)(*s >> 11) / 9007199254740992.0) - 0.5;
}

static void loop_init(loop_t *L, double kn, unsigned long long seed)
{
    memset(L, 0, sizeof(*L));
    const double kc = 90.0;
    const double wc = 6.0;
    const double T = 0.01;
    L->E = exp(-wc * T);
    L->g = (1.0 - L->E) / wc;
    L->h1 = kc * L->g;
    L->h2 = kc * (T - L->g) / wc;
    L->kn = kn;
    L->lcg = seed;
    for (int i = 0; i < 4; i++)
    {
        L->theta[i] = theta_true[i];
    }
}

static double loop_ft(uint32_t k)
{
    const double t = 0.01 * (double)k;
    return (1.2 * sin(0.23 * t + 0.3)) + (0.9 * sin(0.61 * t - 1.1)) + (0.5 * sin(1.7 * t + 0.7)) +
           (0.2 * sin(4.1 * t - 0.4)) + (0.05 * sin(10.3 * t + 1.9));
}

/* The vehicle of the loop becomes Kc/(s^2 + wc s) from the next sample on (its state kept). */
static void loop_set_ce(loop_t *L, double kc, double wc)
{
    const double T = 0.01;
    L->E = exp(-wc * T);
    L->g = (1.0 - L->E) / wc;
    L->h1 = kc * L->g;
    L->h2 = kc * (T - L->g) / wc;
}

/* One sample: writes e(k), u(k), ft(k); u_override (if not NULL) replaces the stick. */
static void loop_next(loop_t *L, double *e, double *u, double *ft, const double *u_override)
{
    const uint32_t k = L->k;
    const double f = loop_ft(k);
    const double ek = f - L->y;
    L->e_hist[k % LOOP_HIST] = ek;
    const double e0 = (k >= LOOP_NK) ? L->e_hist[(k - LOOP_NK) % LOOP_HIST] : 0.0;
    const double e1 = (k >= (LOOP_NK + 1U)) ? L->e_hist[(k - LOOP_NK - 1U) % LOOP_HIST] : 0.0;
    const double up = (-L->theta[0] * L->up1) - (L->theta[1] * L->up2) + (L->theta[2] * e0) + (L->theta[3] * e1);
    L->up2 = L->up1;
    L->up1 = up;
    double w = 0.0;
    for (int i = 0; i < 4; i++)
    {
        w += lcg_uniform(&L->lcg);
    }
    const double p = exp(-0.01 / 0.2);
    L->n_f = (p * L->n_f) + ((1.0 - p) * w * 1.7320508);
    double uk = up + (L->kn * L->n_f);
    if (u_override != NULL)
    {
        uk = *u_override;
    }
    const double y_next = L->y + (L->g * L->yd) + (L->h2 * uk);
    L->yd = (L->E * L->yd) + (L->h1 * uk);
    L->y = y_next;
    L->k++;
    *e = ek;
    *u = uk;
    *ft = f;
}

/* The RLS-ARX configuration the IV takes its model, start and limit from: the paper's. */
static const tvid_rls_config_t *arx(void)
{
    static tvid_rls_config_t c;
    static bool done = false;
    if (!done)
    {
        tvid_rls_config_default(&c);
        done = true;
    }
    return &c;
}

static tvid_iv_config_t cfg_default(void)
{
    tvid_iv_config_t c;
    memset(&c, 0, sizeof(c));
    tvid_iv_config_default(&c);
    return c;
}

static int theta_finite(const tvid_iv_t *iv)
{
    int ok = 1;
    for (uint32_t i = 0U; i < TVID_IV_NPARAM; i++)
    {
        ok = ok && isfinite((double)iv->theta[i]);
        for (uint32_t j = 0U; j < TVID_IV_NPARAM; j++)
        {
            ok = ok && isfinite((double)iv->p[i][j]);
        }
    }
    return ok;
}

/* ------------------------------------------------------------------------ */

static void test_config_default(void)
{
    const tvid_iv_config_t c = cfg_default();
    CHECK_STATUS(tvid_iv_config_check(&c), TVID_OK);
    CHECK_NEAR(c.lambda, 0.99609, TT_TOL(1e-15, 1e-7));
    CHECK_NEAR(c.p0, 100.0, 0.0);
    CHECK_NEAR(c.boost_lambda, 0.0, 0.0); /* the tracking options are off by default */
    CHECK_EQ_INT(c.boost_samples, 300);
    CHECK(!c.hold);
    CHECK(tvid_iv_plausible(c.theta_aux0));
    CHECK(!tvid_iv_plausible(c.theta0)); /* theta0 has a pole at z = 1 */
    CHECK_STATUS(tvid_iv_config_check(NULL), TVID_ERR_ARGUMENT);
    tvid_iv_t iv;
    CHECK_STATUS(tvid_iv_init(NULL, &c, arx()), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_iv_init(&iv, NULL, arx()), TVID_ERR_ARGUMENT);
    tvid_rls_config_t bad_arx = *arx();
    bad_arx.nk = 0U;
    CHECK_STATUS(tvid_iv_init(&iv, &c, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_iv_init(&iv, &c, &bad_arx), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    /* the model, the start and the limit are the RLS configuration's */
    CHECK_EQ_INT(iv.nk, 28);
    CHECK_EQ_INT(iv.start_sample, 300);
    CHECK_NEAR(iv.input_limit, 1e4, 0.0);
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
    CHECK_STATUS(tvid_iv_check(NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_iv_step(NULL, 0, 0, 0, NULL, NULL), TVID_ERR_ARGUMENT);
    tvid_iv_reset(NULL);
    tvid_iv_flush(NULL);
    CHECK(!tvid_iv_plausible(NULL));
}

static void test_config_validation(void)
{
    const tvid_iv_config_t base = cfg_default();
    tvid_iv_config_t bad[32];
    const char *why[32];
    size_t n = 0U;
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->lambda = TVID_R(0.0), "lambda 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->lambda = TVID_R(1.01), "lambda > 1");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->lambda = (tvid_real_t)NAN, "lambda NaN");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->lambda_ce = TVID_R(0.0), "lambda_ce 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->p0 = TVID_R(0.0), "p0 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->p_max = TVID_R(399.0), "p_max < 4 p0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->p0_ce = TVID_R(-1.0), "p0_ce < 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->theta_limit = TVID_R(0.0), "theta_limit 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->z_min = TVID_R(-1.0), "z_min < 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->guard = TVID_R(0.0), "guard 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->theta0[2] = (tvid_real_t)INFINITY, "theta0 inf");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->ce0[1] = (tvid_real_t)NAN, "ce0 NaN");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->theta_aux0[1] = TVID_R(1.0), "aux0 unstable");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->theta_aux0[2] = TVID_R(-1.0), "aux0 negative gain");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->boost_lambda = TVID_R(-0.5), "boost_lambda < 0");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->boost_lambda = TVID_R(1.01), "boost_lambda > 1");
    TT_BAD_CONFIG(tvid_iv_config_t, bad, why, n, base, c->boost_lambda = (tvid_real_t)NAN, "boost_lambda NaN");
    for (size_t i = 0U; i < n; i++)
    {
        tvid_iv_t iv;
        tvid_iv_t before;
        memset(&iv, 0xA5, sizeof(iv));
        before = iv;
        CHECK_MSG(tvid_iv_config_check(&bad[i]) == TVID_ERR_ARGUMENT, "%s accepted", why[i]);
        CHECK_MSG(tvid_iv_init(&iv, &bad[i], arx()) == TVID_ERR_ARGUMENT, "%s initialised", why[i]);
        CHECK_BYTES_EQ(&iv, &before, sizeof(iv));
    }
}

/* Noise-free closed loop: any instrument gives the exact theta. */
static void test_convergence_noise_free(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.0, 1ULL);
    tvid_iv_output_t o;
    uint32_t idle = 0U;
    for (uint32_t k = 0U; k < 6000U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        CHECK_STATUS(tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, &o), TVID_OK);
        idle += (o.event == TVID_IV_IDLE) ? 1U : 0U;
        CHECK(o.estimating == (k >= 300U));
    }
    CHECK_EQ_INT(idle, 300);
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
    for (int i = 0; i < 4; i++)
    {
        CHECK_REL(iv.theta[i], theta_true[i], TT_TOL(1e-6, 5e-2));
        CHECK_REL(o.theta[i], iv.theta[i], 0.0);
    }
    CHECK_EQ_INT(iv.resets, 0);
    CHECK_EQ_INT(iv.degenerate, 0);
}

/* ft(k - lag) style read of a ring relative to the pre-step head (sample k-1 there). */
static double ring_before(const tvid_iv_t *iv, const tvid_real_t *line, uint32_t lag)
{
    uint32_t idx = (iv->head + TVID_IV_DELAY_LEN) - lag;
    if (idx >= TVID_IV_DELAY_LEN)
    {
        idx -= TVID_IV_DELAY_LEN;
    }
    return (double)line[idx];
}

/* Solve the 4x4 A x = b in long double (partial pivoting). */
static void solve4(long double A[4][4], long double b[4], long double x[4])
{
    for (int col = 0; col < 4; col++)
    {
        int piv = col;
        for (int r = col + 1; r < 4; r++)
        {
            if (fabsl(A[r][col]) > fabsl(A[piv][col]))
            {
                piv = r;
            }
        }
        for (int j = 0; j < 4; j++)
        {
            const long double t = A[col][j];
            A[col][j] = A[piv][j];
            A[piv][j] = t;
        }
        const long double tb = b[col];
        b[col] = b[piv];
        b[piv] = tb;
        for (int r = col + 1; r < 4; r++)
        {
            const long double m = A[r][col] / A[col][col];
            for (int j = col; j < 4; j++)
            {
                A[r][j] -= m * A[col][j];
            }
            b[r] -= m * b[col];
        }
    }
    for (int r = 3; r >= 0; r--)
    {
        long double s = b[r];
        for (int j = r + 1; j < 4; j++)
        {
            s -= A[r][j] * x[j];
        }
        x[r] = s / A[r][r];
    }
}

/* The oracle: recursive IV == batch weighted IV on the instruments it used. */
static void test_batch_oracle(void)
{
    tvid_iv_config_t c = cfg_default();
    c.p_max = TVID_R(1.0e30); /* no forgetting holds: the pure recursion */
    c.theta_limit = TVID_R(1.0e30);
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 7ULL);
    /* Weighted sums, scaled by lambda each sample: R = lambda^N P0^-1 + sum lambda^(N-k) z phi'. */
    long double R[4][4];
    long double r[4];
    const long double lam = (long double)c.lambda;
    for (int i = 0; i < 4; i++)
    {
        r[i] = (long double)c.theta0[i] / (long double)c.p0;
        for (int j = 0; j < 4; j++)
        {
            R[i][j] = (i == j) ? 1.0L / (long double)c.p0 : 0.0L;
        }
    }
    double u1 = 0.0;
    double u2 = 0.0;
    double e_hist[LOOP_HIST];
    memset(e_hist, 0, sizeof(e_hist));
    uint32_t compared = 0U;
    double worst = 0.0;
    for (uint32_t k = 0U; k < 4300U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        e_hist[k % LOOP_HIST] = (double)(tvid_real_t)e; /* what the estimator holds */
        /* the instrument of this sample, from the pre-step state: uh(k-1), uh(k-2), eh(k-nk), eh(k-nk-1) */
        const double z[4] = {-(double)iv.uh_prev[0], -(double)iv.uh_prev[1],
                             ring_before(&iv, iv.eh_line, LOOP_NK - 1U), ring_before(&iv, iv.eh_line, LOOP_NK)};
        const double phi[4] = {-u1, -u2, (k >= LOOP_NK) ? e_hist[(k - LOOP_NK) % LOOP_HIST] : 0.0,
                               (k >= LOOP_NK + 1U) ? e_hist[(k - LOOP_NK - 1U) % LOOP_HIST] : 0.0};
        const uint32_t restarts = iv.aux_restarts;
        tvid_iv_output_t o;
        CHECK_STATUS(tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, &o), TVID_OK);
        if (o.event == TVID_IV_UPDATED)
        {
            CHECK_EQ_INT(iv.aux_restarts, restarts); /* z read before the step is the one used */
            for (int i = 0; i < 4; i++)
            {
                r[i] = (lam * r[i]) + ((long double)z[i] * (long double)(tvid_real_t)u);
                for (int j = 0; j < 4; j++)
                {
                    R[i][j] = (lam * R[i][j]) + ((long double)z[i] * (long double)phi[j]);
                }
            }
        }
        else
        {
            CHECK_EQ_INT(o.event, TVID_IV_IDLE);
        }
        if ((k == 400U) || (k == 1000U) || (k == 2500U) || (k == 4299U))
        {
            long double A[4][4];
            long double b[4];
            long double x[4];
            memcpy(A, R, sizeof(A));
            memcpy(b, r, sizeof(b));
            solve4(A, b, x);
            for (int i = 0; i < 4; i++)
            {
                const double rel = fabs((double)iv.theta[i] - (double)x[i]) / fabs((double)x[i]);
                worst = (rel > worst) ? rel : worst;
            }
            compared++;
        }
        u2 = u1;
        u1 = (double)(tvid_real_t)u;
    }
    CHECK_EQ_INT(compared, 4);
    CHECK_EQ_INT(iv.holds, 0);
    CHECK_EQ_INT(iv.resets, 0);
    CHECK_EQ_INT(iv.degenerate, 0);
    CHECK_MSG(worst <= TT_TOL(1e-7, 2e-2), "recursive vs batch IV: worst relative difference %.3g", worst);
    (void)printf("    recursive vs batch IV (long double): worst relative difference %.3g\n", worst);
}

/* A restart from a fallback beyond theta_limit clamps it: the state stays one tvid_iv_check()
 * accepts (fuzz_pipeline found the unclamped restart). */
static void test_restart_clamps_the_fallback(void)
{
    tvid_iv_config_t c = cfg_default();
    c.theta_limit = TVID_R(0.5); /* below |a1|, |a2| of the test pilot: every update breaks it */
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 3ULL);
    const tvid_real_t fb[4] = {TVID_R(-5.0e3), TVID_R(5.0e3), TVID_R(0.25), TVID_R(-0.25)};
    uint32_t resets = 0U;
    for (uint32_t k = 0U; k < 600U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        tvid_iv_output_t o;
        CHECK_STATUS(tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, fb, &o), TVID_OK);
        if (o.event == TVID_IV_RESET)
        {
            resets++;
            CHECK(iv.theta[0] == -c.theta_limit && iv.theta[1] == c.theta_limit);
            CHECK(iv.theta[2] == fb[2] && iv.theta[3] == fb[3]); /* within the limit: as given */
        }
        CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
    }
    CHECK(resets > 0U);
}

static void test_rejection(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    (void)memset(&iv, 0, sizeof(iv)); /* defined padding: the state is compared byte by byte */
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 3ULL);
    for (uint32_t k = 0U; k < 700U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
    }
    const tvid_real_t nan = (tvid_real_t)NAN;
    const tvid_real_t inf = (tvid_real_t)INFINITY;
    const tvid_real_t big = TVID_R(2.0e4);
    const tvid_real_t in[][3] = {{nan, 0, 0}, {0, nan, 0}, {0, 0, nan}, {inf, 0, 0}, {0, -inf, 0},
                                 {0, 0, inf}, {big, 0, 0}, {0, big, 0}, {0, 0, -big}};
    const tvid_status_t want[] = {TVID_ERR_NONFINITE, TVID_ERR_NONFINITE, TVID_ERR_NONFINITE,
                                  TVID_ERR_NONFINITE, TVID_ERR_NONFINITE, TVID_ERR_NONFINITE,
                                  TVID_ERR_RANGE,     TVID_ERR_RANGE,     TVID_ERR_RANGE};
    for (size_t i = 0U; i < sizeof(want) / sizeof(want[0]); i++)
    {
        tvid_iv_t before;
        (void)memcpy(&before, &iv, sizeof(iv));
        tvid_iv_output_t o;
        CHECK_STATUS(tvid_iv_step(&iv, in[i][0], in[i][1], in[i][2], NULL, &o), want[i]);
        CHECK_EQ_INT(iv.rejected, before.rejected + 1U);
        before.rejected = iv.rejected;
        CHECK_BYTES_EQ(&iv, &before, sizeof(iv));
        CHECK_EQ_INT(o.event, TVID_IV_IDLE);
        CHECK(!o.estimating);
    }
}

/* ft held at zero: the instrument dies out, the update is skipped and counted, and the
 * output is the caller's fallback; with ft back, the IV resumes. */
static void test_degenerate_fallback(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 5ULL);
    const tvid_real_t fb[4] = {TVID_R(-1.9), TVID_R(0.91), TVID_R(0.05), TVID_R(-0.049)};
    tvid_iv_output_t o;
    uint32_t degenerate_seen = 0U;
    for (uint32_t k = 0U; k < 20000U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        const bool no_ft = (k >= 3000U) && (k < 13000U);
        CHECK_STATUS(tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, no_ft ? TVID_R(0.0) : (tvid_real_t)ft, fb, &o),
                     TVID_OK);
        if (o.event == TVID_IV_DEGENERATE)
        {
            degenerate_seen++;
            for (int i = 0; i < 4; i++)
            {
                CHECK_NEAR(o.theta[i], fb[i], 0.0);
            }
        }
        if ((k % 500U) == 0U)
        {
            CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
        }
    }
    CHECK_MSG(degenerate_seen > 5000U, "only %u degenerate samples without ft", (unsigned)degenerate_seen);
    CHECK_EQ_INT(iv.degenerate, degenerate_seen);
    CHECK_EQ_INT(o.event, TVID_IV_UPDATED);
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
}

/* Stuck inputs for 30 minutes: P stays bounded (holds), no NaN, invariants hold. */
static void test_stuck_inputs(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 9ULL);
    double e = 0.0;
    double u = 0.0;
    double ft = 0.0;
    for (uint32_t k = 0U; k < 2000U; k++)
    {
        loop_next(&L, &e, &u, &ft, NULL);
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
    }
    long bad = 0;
    for (uint32_t k = 0U; k < 180000U; k++)
    {
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
        if ((k % 1000U) == 0U)
        {
            bad += ((tvid_iv_check(&iv) == TVID_OK) && theta_finite(&iv)) ? 0 : 1;
        }
    }
    CHECK_MSG(bad == 0, "invariants broken on %ld checks under stuck inputs", bad);
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
}

/* White box: a vehicle model gone non-finite (it cannot from inputs within the limit; a
 * corrupted instance can) restarts at ce0 on the next sample, and the invariants hold again. */
static void test_ce_nonfinite_restarts(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 21ULL);
    double e = 0.0;
    double u = 0.0;
    double ft = 0.0;
    for (uint32_t k = 0U; k < 500U; k++)
    {
        loop_next(&L, &e, &u, &ft, NULL);
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
    }
    iv.ce[1] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_iv_check(&iv), TVID_ERR_INVARIANT);
    loop_next(&L, &e, &u, &ft, NULL);
    CHECK_STATUS(tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL), TVID_OK);
    CHECK(iv.ce[0] == c.ce0[0]);
    CHECK(iv.ce[1] == c.ce0[1]);
    CHECK(iv.ce[2] == c.ce0[2]);
    for (uint32_t k = 0U; k < 500U; k++)
    {
        loop_next(&L, &e, &u, &ft, NULL);
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
    }
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
    CHECK(theta_finite(&iv));
}

/* The pilot lets go of the stick (u = 0) for 5 s, twice, then takes over again. */
static void test_stick_release(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 11ULL);
    const double zero = 0.0;
    long bad = 0;
    for (uint32_t k = 0U; k < 12000U; k++)
    {
        double e;
        double u;
        double ft;
        const bool released = ((k >= 3000U) && (k < 3500U)) || ((k >= 6000U) && (k < 6500U));
        loop_next(&L, &e, &u, &ft, released ? &zero : NULL);
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
        bad += ((tvid_iv_check(&iv) == TVID_OK) && theta_finite(&iv)) ? 0 : 1;
    }
    CHECK_MSG(bad == 0, "invariants broken on %ld samples around a stick release", bad);
}

/* Huge (accepted) inputs: alternating near the input limit, then white noise of that size. */
static void test_huge_inputs(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    unsigned long long s = 99ULL;
    long bad = 0;
    for (uint32_t k = 0U; k < 20000U; k++)
    {
        const double a = (k < 5000U) ? (((k % 2U) == 0U) ? 9999.0 : -9999.0) : (19998.0 * lcg_uniform(&s));
        const double b = (k < 5000U) ? 9999.0 : (19998.0 * lcg_uniform(&s));
        const double f = (k < 10000U) ? -a : (19998.0 * lcg_uniform(&s));
        CHECK_STATUS(tvid_iv_step(&iv, (tvid_real_t)a, (tvid_real_t)b, (tvid_real_t)f, NULL, NULL), TVID_OK);
        if ((k % 100U) == 0U)
        {
            bad += ((tvid_iv_check(&iv) == TVID_OK) && theta_finite(&iv)) ? 0 : 1;
        }
    }
    CHECK_MSG(bad == 0, "invariants broken on %ld checks under huge inputs", bad);
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
}

/* NaN inputs mixed into a run: rejected, the run otherwise identical to one without them. */
static void test_nan_inputs_interleaved(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t a;
    tvid_iv_t b;
    loop_t L;
    memset(&a, 0, sizeof(a)); /* padding bytes equal too */
    memset(&b, 0, sizeof(b));
    CHECK_STATUS(tvid_iv_init(&a, &c, arx()), TVID_OK);
    CHECK_STATUS(tvid_iv_init(&b, &c, arx()), TVID_OK);
    loop_init(&L, 0.004, 13ULL);
    for (uint32_t k = 0U; k < 3000U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        (void)tvid_iv_step(&a, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
        if ((k % 7U) == 0U)
        {
            CHECK_STATUS(tvid_iv_step(&b, (tvid_real_t)NAN, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL),
                         TVID_ERR_NONFINITE);
        }
        (void)tvid_iv_step(&b, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, NULL);
    }
    CHECK(b.rejected > 400U);
    b.rejected = a.rejected;
    CHECK_BYTES_EQ(&a, &b, sizeof(a));
}

static void test_flush_and_reset(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    tvid_iv_t fresh;
    (void)memset(&iv, 0, sizeof(iv)); /* defined padding: the state is compared byte by byte */
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    (void)memcpy(&fresh, &iv, sizeof(iv));
    loop_init(&L, 0.004, 17ULL);
    tvid_iv_output_t o;
    for (uint32_t k = 0U; k < 1000U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, &o);
    }
    CHECK(o.estimating);
    tvid_real_t theta[4];
    memcpy(theta, iv.theta, sizeof(theta));
    tvid_iv_flush(&iv);
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
    CHECK_BYTES_EQ(theta, iv.theta, sizeof(theta));
    uint32_t idle = 0U;
    for (uint32_t k = 0U; k < 100U; k++)
    {
        double e;
        double u;
        double ft;
        loop_next(&L, &e, &u, &ft, NULL);
        (void)tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, &o);
        idle += (o.event == TVID_IV_IDLE) ? 1U : 0U;
    }
    CHECK_EQ_INT(idle, LOOP_NK + 1U); /* updates resume once nk + 2 fresh samples are held */
    iv.rejected = 5U;
    tvid_iv_reset(&iv);
    CHECK_EQ_INT(iv.rejected, 5U);
    iv.rejected = 0U;
    CHECK_BYTES_EQ(&iv, &fresh, sizeof(iv));
}

static void test_check_detects_corruption(void)
{
    const tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv;
    CHECK_STATUS(tvid_iv_init(&iv, &c, arx()), TVID_OK);
    tvid_iv_t x = iv;
    x.p[1][2] = (tvid_real_t)NAN;
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
    x = iv;
    x.p[0][0] = TVID_R(1.0e8);
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
    x = iv;
    x.theta[3] = TVID_R(2.0e3);
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
    x = iv;
    x.aux[1] = TVID_R(1.5);
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
    x = iv;
    x.pce[0][1] = TVID_R(1.0);
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
    x = iv;
    x.pce[2][2] = TVID_R(-1.0);
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
    x = iv;
    x.head = TVID_IV_DELAY_LEN;
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
    x = iv;
    x.updates = 1U;
    CHECK_STATUS(tvid_iv_check(&x), TVID_ERR_INVARIANT);
}

/* Tracking option boost: a noise-free loop whose vehicle changes at sample 6000 (Kc 90 -> 30,
 * wc 6 -> 0.2) and whose pilot changes b0, b1 only (A kept: Kedot 0.036 -> 0.08 at the same Ke)
 * 150 samples later. Nothing is boosted before the change (the CE model is exact), the boost
 * runs after it, the invariants hold, and Kedot (tvid_d2c) 3 s after the pilot's change is much
 * closer to the new pilot's than with the plain forgetting factor; both end at the exact new theta
 * (the boost has moved the B estimate fast while A, perturbed by the change, recovers slowly). */
static double run_change(const tvid_iv_config_t *c, uint32_t *boosted, uint32_t *boosted_before, double *err_at)
{
    static const double b_new[2] = {0.09768467, -0.09659942}; /* Kedot 0.08, same Ke and A */
    tvid_iv_t iv;
    loop_t L;
    CHECK_STATUS(tvid_iv_init(&iv, c, arx()), TVID_OK);
    loop_init(&L, 0.0, 3ULL);
    tvid_iv_output_t o;
    *err_at = 0.0;
    for (uint32_t k = 0U; k < 14000U; k++)
    {
        double e;
        double u;
        double ft;
        if (k == 6000U)
        {
            loop_set_ce(&L, 30.0, 0.2);
            *boosted_before = iv.boosted;
        }
        if (k == 6150U)
        {
            L.theta[2] = b_new[0];
            L.theta[3] = b_new[1];
        }
        loop_next(&L, &e, &u, &ft, NULL);
        CHECK_STATUS(tvid_iv_step(&iv, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, &o), TVID_OK);
        CHECK(iv.boost_left <= iv.cfg.boost_samples);
        if ((k % 250U) == 0U)
        {
            CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
        }
        if (k == 6450U) /* 3 s after the pilot's change */
        {
            tvid_d2c_t d;
            (void)tvid_d2c(iv.theta, TVID_R(0.01), &d);
            *err_at = fabs((double)d.kedot - 0.08) / 0.08;
        }
    }
    CHECK_STATUS(tvid_iv_check(&iv), TVID_OK);
    CHECK_REL(iv.theta[2], b_new[0], TT_TOL(1e-5, 5e-2));
    CHECK_REL(iv.theta[3], b_new[1], TT_TOL(1e-5, 5e-2));
    CHECK_REL(iv.theta[1], theta_true[1], TT_TOL(1e-6, 1e-2));
    *boosted = iv.boosted;
    return (double)iv.theta[2];
}

static void test_tracking_boost(void)
{
    tvid_iv_config_t c = cfg_default();
    uint32_t boosted = 0U;
    uint32_t before = 0U;
    double err_plain = 0.0;
    double err_boost = 0.0;
    (void)run_change(&c, &boosted, &before, &err_plain);
    CHECK_EQ_INT(boosted, 0);
    c.boost_lambda = TVID_R(0.98);
    CHECK_STATUS(tvid_iv_config_check(&c), TVID_OK);
    (void)run_change(&c, &boosted, &before, &err_boost);
    CHECK_EQ_INT(before, 0);
    CHECK_MSG(boosted >= c.boost_samples, "only %u boosted updates after the change", (unsigned)boosted);
    CHECK_MSG(err_boost < (0.5 * err_plain), "boost: Kedot error %.4f 3 s after the change, plain %.4f", err_boost,
              err_plain);
    CHECK_MSG(err_boost < 0.06, "boost: Kedot error %.4f 3 s after the change", err_boost);
}

/* Tracking option hold: an update that leaves theta implausible outputs the auxiliary pilot (the
 * last plausible estimate); without hold it outputs the implausible theta; the state is the same. */
static void test_tracking_hold(void)
{
    tvid_iv_config_t c = cfg_default();
    tvid_iv_t iv[2];
    loop_t L;
    c.p0 = TVID_R(1.0e-6); /* a small P: one update cannot undo the corruption below */
    c.p_max = TVID_R(1.0e-5);
    for (int i = 0; i < 4; i++)
    {
        c.theta0[i] = (tvid_real_t)theta_true[i]; /* plausible from the start */
    }
    CHECK_STATUS(tvid_iv_init(&iv[0], &c, arx()), TVID_OK);
    c.hold = true;
    CHECK_STATUS(tvid_iv_init(&iv[1], &c, arx()), TVID_OK);
    loop_init(&L, 0.0, 4ULL);
    for (uint32_t k = 0U; k < 400U; k++)
    {
        double e;
        double u;
        double ft;
        tvid_iv_output_t o[2];
        if (k == 350U) /* an implausible estimate (a2 > 1) in the state of both instances */
        {
            iv[0].theta[1] = TVID_R(1.2);
            iv[1].theta[1] = TVID_R(1.2);
        }
        loop_next(&L, &e, &u, &ft, NULL);
        for (int j = 0; j < 2; j++)
        {
            CHECK_STATUS(tvid_iv_step(&iv[j], (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, NULL, &o[j]), TVID_OK);
            CHECK_BYTES_EQ(o[j].theta, (k >= 350U) && (j == 1) ? iv[j].aux : iv[j].theta, sizeof(o[j].theta));
        }
        CHECK_BYTES_EQ(iv[0].theta, iv[1].theta, sizeof(iv[0].theta)); /* hold leaves the state alone */
        if (k >= 350U)
        {
            CHECK(!tvid_iv_plausible(iv[0].theta));
            CHECK(tvid_iv_plausible(o[1].theta));
            CHECK_EQ_INT(o[1].event, TVID_IV_UPDATED);
        }
    }
    CHECK_EQ_INT(iv[0].held, 0);
    CHECK_EQ_INT(iv[1].held, 50);
    CHECK_STATUS(tvid_iv_check(&iv[1]), TVID_OK);
}

int main(void)
{
    TT_RUN(test_config_default);
    TT_RUN(test_config_validation);
    TT_RUN(test_convergence_noise_free);
    TT_RUN(test_batch_oracle);
    TT_RUN(test_restart_clamps_the_fallback);
    TT_RUN(test_rejection);
    TT_RUN(test_degenerate_fallback);
    TT_RUN(test_stuck_inputs);
    TT_RUN(test_stick_release);
    TT_RUN(test_ce_nonfinite_restarts);
    TT_RUN(test_huge_inputs);
    TT_RUN(test_nan_inputs_interleaved);
    TT_RUN(test_flush_and_reset);
    TT_RUN(test_check_detects_corruption);
    TT_RUN(test_tracking_boost);
    TT_RUN(test_tracking_hold);
    TT_MAIN_END();
}
