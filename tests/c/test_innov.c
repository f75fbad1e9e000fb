/* SPDX-License-Identifier: MIT */
/* Tests of the innovation detector (tvid_innov.h): its configuration contract, when its
 * statistic becomes valid (the header's formula), silence on a stationary ARX pilot, detection
 * of a change along its direction (and not against it), rejection, reset and the invariant
 * check. The statistic's values against an independent oracle (scipy, the RLS through the
 * pipeline): tests/python/test_innov.py. */
#include "tvid_test.h"

/* A stationary or switching ARX(2,2,28) "pilot" with white equation noise: the reference model
 * is then the true one, and the score is centred until theta moves. */
typedef struct
{
    double theta[4];
    double e_hist[64];
    double u1, u2;
    uint32_t k;
    tt_rng_t rng;
} pilot_t;

static const double theta_before[4] = {-1.85, 0.86, 0.08, -0.078};

static void pilot_init(pilot_t *p, unsigned long long seed)
{
    memset(p, 0, sizeof(*p));
    memcpy(p->theta, theta_before, sizeof(p->theta));
    p->rng.s = seed;
}

static void pilot_next(pilot_t *p, tvid_real_t *e, tvid_real_t *u)
{
    const double en = (double)(tvid_real_t)tt_rng_white(&p->rng);
    const uint32_t nk = 28U;
    p->e_hist[p->k % 64U] = en;
    const double e_nk = (p->k >= nk) ? p->e_hist[(p->k - nk) % 64U] : 0.0;
    const double e_nk1 = (p->k > nk) ? p->e_hist[(p->k - nk - 1U) % 64U] : 0.0;
    const double un = (double)(tvid_real_t)(-(p->theta[0] * p->u1) - (p->theta[1] * p->u2) +
                                            (p->theta[2] * e_nk) + (p->theta[3] * e_nk1) +
                                            (0.01 * tt_rng_white(&p->rng)));
    p->u2 = p->u1;
    p->u1 = un;
    p->k++;
    *e = (tvid_real_t)en;
    *u = (tvid_real_t)un;
}

/* The adaptation moves b0 up and b1 down (a lead); the direction of the test is that change. */
static const tvid_real_t lead[4] = {0.0, 0.0, 0.7071, -0.7071};

static tvid_innov_config_t cfg_lead(void)
{
    tvid_innov_config_t c;
    memset(&c, 0, sizeof(c)); /* padding too: init copies the struct, and the tests compare instances whole */
    tvid_innov_config_default(&c);
    for (uint32_t i = 0U; i < 4U; i++)
    {
        c.dir[0][i] = lead[i];
    }
    return c;
}

static void test_defaults_and_validation(void)
{
    tvid_innov_config_t c;
    tvid_innov_config_default(&c);
    CHECK_STATUS(tvid_innov_config_check(&c), TVID_ERR_ARGUMENT); /* the direction is left to the caller */
    c = cfg_lead();
    CHECK_STATUS(tvid_innov_config_check(&c), TVID_OK);
    CHECK_NEAR(c.ref.lambda, 0.9995, TT_TOL(1e-15, 1e-7));
    CHECK_EQ_INT(c.n_dirs, 1);
    CHECK_EQ_INT(c.bin_len, 100);
    CHECK_EQ_INT(c.delay_bins, 6);
    CHECK_EQ_INT(c.dwell, 50);
    tvid_innov_config_default(NULL);
    CHECK_STATUS(tvid_innov_config_check(NULL), TVID_ERR_ARGUMENT);

    const tvid_real_t inf = (tvid_real_t)INFINITY;
    const tvid_real_t nan = (tvid_real_t)NAN;
    for (int i = 0; i < 19; i++)
    {
        tvid_innov_config_t b = cfg_lead();
        switch (i)
        {
        case 0: b.ref.lambda = (tvid_real_t)1.5; break;
        case 1: b.n_dirs = 0U; break;
        case 2: b.n_dirs = TVID_INNOV_DIRS_MAX + 1U; break;
        case 3: b.n_dirs = 2U; break; /* dir[1] is all zero */
        case 4: b.dir[0][2] = nan; break;
        case 5: b.bin_len = 0U; break;
        case 6: b.delay_bins = 0U; break;
        case 7: b.delay_bins = TVID_INNOV_DELAY_MAX + 1U; break;
        case 8: b.v_warm = 0U; break;
        case 9: b.dwell = 0U; break;
        case 10: b.lambda_s = (tvid_real_t)0.0; break;
        case 11: b.lambda_s = (tvid_real_t)1.0; break;
        case 12: b.lambda_v = (tvid_real_t)0.0; break;
        case 13: b.lambda_v = (tvid_real_t)1.0; break;
        case 14: b.threshold = (tvid_real_t)0.0; break;
        case 15: b.threshold = inf; break;
        case 16: b.threshold = nan; break;
        case 17: b.lambda_v = nan; break;
        default: b.dir[0][0] = inf; break;
        }
        CHECK_MSG(tvid_innov_config_check(&b) == TVID_ERR_ARGUMENT, "case %d", i);
        tvid_innov_t inn;
        memset(&inn, 0xA5, sizeof(inn));
        tvid_innov_t before = inn;
        CHECK_STATUS(tvid_innov_init(&inn, &b), TVID_ERR_ARGUMENT);
        CHECK_MSG(memcmp(&inn, &before, sizeof(inn)) == 0, "case %d: a failed init wrote the instance", i);
    }
    c = cfg_lead();
    CHECK_STATUS(tvid_innov_init(NULL, &c), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_innov_step(NULL, (tvid_real_t)0.0, (tvid_real_t)0.0, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_innov_check(NULL), TVID_ERR_ARGUMENT);
    tvid_innov_reset(NULL);
}

/* The first valid sample, from the header: the first estimating sample (start_sample), then
 * ref_warm samples, delay_bins bins to fill the ring, the bins until a snapshot has seen v_warm
 * scored samples, and delay_bins - 1 bins until that snapshot is the oldest. */
static uint32_t first_valid(const tvid_innov_config_t *c)
{
    const uint32_t v_bins = (c->v_warm + c->bin_len - 1U) / c->bin_len;
    return c->ref.start_sample + c->ref_warm + ((c->delay_bins + v_bins + c->delay_bins - 1U) * c->bin_len);
}

static void test_stationary_pilot_is_silent(void)
{
    const tvid_innov_config_t c = cfg_lead();
    tvid_innov_t inn;
    CHECK_STATUS(tvid_innov_init(&inn, &c), TVID_OK);
    pilot_t p;
    pilot_init(&p, 11ULL);
    const uint32_t k_valid = first_valid(&c);
    uint32_t first = UINT32_MAX;
    uint32_t bad = 0U;
    double t_max = 0.0;
    for (uint32_t k = 0U; k < 60000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        tvid_innov_output_t o;
        pilot_next(&p, &e, &u);
        CHECK_STATUS(tvid_innov_step(&inn, e, u, &o), TVID_OK);
        if (o.valid && (first == UINT32_MAX))
        {
            first = k;
        }
        bad += (tvid_innov_check(&inn) == TVID_OK) ? 0U : 1U;
        t_max = (o.stat > t_max) ? (double)o.stat : t_max;
        CHECK(!o.detected);
    }
    CHECK_EQ_INT(first, k_valid);
    CHECK_EQ_INT(bad, 0);
    /* A centred score in units of its own sd: well inside the threshold over 10 minutes. */
    CHECK_MSG((t_max > 1.0) && (t_max < (double)c.threshold), "max T %g", t_max);
}

/* theta moves along `sign` x lead at `k_change`: detected (direction index `want_dir`) or not. */
static void run_change(const tvid_innov_config_t *c, double sign, uint32_t k_change, tvid_innov_output_t *last)
{
    tvid_innov_t inn;
    CHECK_STATUS(tvid_innov_init(&inn, c), TVID_OK);
    pilot_t p;
    pilot_init(&p, 5ULL);
    for (uint32_t k = 0U; k < (k_change + 3000U); k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        if (k == k_change)
        {
            p.theta[2] += sign * 0.04; /* b0 0.08 -> 0.12 (or 0.04) */
            p.theta[3] -= sign * 0.04;
        }
        pilot_next(&p, &e, &u);
        CHECK_STATUS(tvid_innov_step(&inn, e, u, last), TVID_OK);
    }
    CHECK_STATUS(tvid_innov_check(&inn), TVID_OK);
}

static void test_change_along_the_direction(void)
{
    tvid_innov_config_t c = cfg_lead();
    const uint32_t k_change = first_valid(&c) + 1000U;
    tvid_innov_output_t o;
    run_change(&c, 1.0, k_change, &o);
    CHECK(o.detected);
    CHECK_MSG((o.onset >= k_change) && (o.onset < (k_change + 500U)), "onset %u, change %u", (unsigned)o.onset, (unsigned)k_change);
    CHECK_EQ_INT(o.confirmation, (o.onset + c.dwell) - 1U);

    run_change(&c, -1.0, k_change, &o); /* one-sided: the opposite change is not this adaptation */
    CHECK(!o.detected);

    /* A bank: the second direction is the opposite one and takes it. */
    c.n_dirs = 2U;
    for (uint32_t i = 0U; i < 4U; i++)
    {
        c.dir[1][i] = -lead[i];
    }
    run_change(&c, -1.0, k_change, &o);
    CHECK(o.detected);
    CHECK_EQ_INT(o.dir, 1);

    /* Nothing raised before detect_start; then the run counts from there. */
    c.n_dirs = 1U;
    c.detect_start = k_change + 200U;
    run_change(&c, 1.0, k_change, &o);
    CHECK(o.detected);
    CHECK_MSG(o.onset == c.detect_start, "onset %u, detect_start %u", (unsigned)o.onset, (unsigned)c.detect_start);
}

/* Field by field: the step copies the output fields, not the struct's padding. */
static bool same_output(const tvid_innov_output_t *a, const tvid_innov_output_t *b)
{
    return (memcmp(&a->stat, &b->stat, sizeof(a->stat)) == 0) && (a->dir == b->dir) && (a->valid == b->valid) &&
           (a->raw == b->raw) && (a->detected == b->detected) && (a->onset == b->onset) &&
           (a->confirmation == b->confirmation);
}

static void test_rejection_reset_and_null_output(void)
{
    const tvid_innov_config_t c = cfg_lead();
    tvid_innov_t inn;
    tvid_innov_t fresh;
    memset(&inn, 0, sizeof(inn)); /* padding alike, so that whole instances compare */
    memset(&fresh, 0, sizeof(fresh));
    CHECK_STATUS(tvid_innov_init(&inn, &c), TVID_OK);
    pilot_t p;
    pilot_init(&p, 3ULL);
    for (uint32_t k = 0U; k < 5000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        pilot_next(&p, &e, &u);
        CHECK_STATUS(tvid_innov_step(&inn, e, u, NULL), TVID_OK);
    }
    tvid_innov_t before = inn;
    tvid_innov_output_t o;
    CHECK_STATUS(tvid_innov_step(&inn, (tvid_real_t)NAN, (tvid_real_t)0.0, &o), TVID_ERR_NONFINITE);
    CHECK_STATUS(tvid_innov_step(&inn, (tvid_real_t)0.0, (tvid_real_t)1e5, &o), TVID_ERR_RANGE);
    CHECK_EQ_INT(inn.rejected, 2);
    CHECK_EQ_INT(inn.ref.rejected, 2);
    CHECK(same_output(&o, &before.out)); /* the previous sample's output */
    inn.rejected = before.rejected;
    inn.ref.rejected = before.ref.rejected;
    CHECK(memcmp(&inn, &before, sizeof(inn)) == 0);

    inn.rejected = 7U;
    tvid_innov_reset(&inn);
    CHECK_STATUS(tvid_innov_init(&fresh, &c), TVID_OK);
    CHECK_EQ_INT(inn.rejected, 7);
    fresh.rejected = 7U;
    fresh.ref.rejected = inn.ref.rejected;
    CHECK(memcmp(&inn, &fresh, sizeof(inn)) == 0);
}

/* Scores that would overflow are not kept; a scale near the underflow range saturates T. */
static void test_overflow_guards(void)
{
    tvid_innov_config_t c = cfg_lead();
    c.dir[0][2] = (tvid_real_t)TT_TOL(1e300, 1e36);
    tvid_innov_t inn;
    CHECK_STATUS(tvid_innov_init(&inn, &c), TVID_OK);
    pilot_t p;
    pilot_init(&p, 9ULL);
    uint32_t valid = 0U;
    for (uint32_t k = 0U; k < 6000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        tvid_innov_output_t o;
        pilot_next(&p, &e, &u);
        CHECK_STATUS(tvid_innov_step(&inn, e, u, &o), TVID_OK);
        valid += o.valid ? 1U : 0U;
    }
    CHECK_EQ_INT(valid, 0);
    CHECK_EQ_INT(inn.scored, 0);
    CHECK_STATUS(tvid_innov_check(&inn), TVID_OK);

    c = cfg_lead();
    CHECK_STATUS(tvid_innov_init(&inn, &c), TVID_OK);
    tvid_innov_output_t o;
    o.valid = false;
    for (uint32_t k = 0U; (k < 6000U) && !o.valid; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        pilot_next(&p, &e, &u);
        CHECK_STATUS(tvid_innov_step(&inn, e, u, &o), TVID_OK);
    }
    CHECK(o.valid);
    inn.ring_v[inn.head][0] = (tvid_real_t)TT_TOL(1e-320, 1e-44); /* white box: a subnormal scale */
    inn.s[0] = (tvid_real_t)1.0;
    tvid_real_t e;
    tvid_real_t u;
    pilot_next(&p, &e, &u);
    CHECK_STATUS(tvid_innov_step(&inn, e, u, &o), TVID_OK);
    CHECK(o.valid && isfinite((double)o.stat) && (o.stat > (tvid_real_t)1e18));
    CHECK_STATUS(tvid_innov_check(&inn), TVID_OK);
}

static void test_check_detects_corruption(void)
{
    const tvid_innov_config_t c = cfg_lead();
    tvid_innov_t good;
    CHECK_STATUS(tvid_innov_init(&good, &c), TVID_OK);
    tvid_innov_output_t o;
    uint32_t change = first_valid(&c) + 500U;
    pilot_t p;
    pilot_init(&p, 21ULL);
    for (uint32_t k = 0U; k < (change + 1500U); k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        if (k == change)
        {
            p.theta[2] += 0.04;
            p.theta[3] -= 0.04;
        }
        pilot_next(&p, &e, &u);
        (void)tvid_innov_step(&good, e, u, &o);
    }
    CHECK(o.detected);
    CHECK_STATUS(tvid_innov_check(&good), TVID_OK);
    for (int i = 0; i < 16; i++)
    {
        tvid_innov_t b = good;
        switch (i)
        {
        case 0: b.head = c.delay_bins; break;
        case 1: b.snapshots = c.delay_bins + 1U; break;
        case 2: b.ref_updates = c.ref_warm + 1U; break;
        case 3: b.in_bin = c.bin_len; break;
        case 4: b.decay = (tvid_real_t)1.5; break;
        case 5: b.decay = (tvid_real_t)NAN; break;
        case 6: b.out.stat = (tvid_real_t)-1.0; break;
        case 7: b.out.dir = c.n_dirs; break;
        case 8: b.out.confirmation += 1U; break;
        case 9: b.out.onset = 0U; b.out.confirmation = c.dwell - 1U; b.cfg.detect_start = 1U; break;
        case 10: b.s[0] = (tvid_real_t)INFINITY; break;
        case 11: b.v2[0] = (tvid_real_t)-1.0; break;
        case 12: b.ring_theta[2][1] = (tvid_real_t)NAN; break;
        case 13: b.ring_v[3][0] = (tvid_real_t)-1.0; break;
        case 14: b.ring_n[1] = b.scored + 1U; break;
        default: b.ref.theta[0] = (tvid_real_t)NAN; break;
        }
        CHECK_MSG(tvid_innov_check(&b) == TVID_ERR_INVARIANT, "corruption %d not found", i);
    }
}

int main(void)
{
    TT_RUN(test_defaults_and_validation);
    TT_RUN(test_stationary_pilot_is_silent);
    TT_RUN(test_change_along_the_direction);
    TT_RUN(test_rejection_reset_and_null_output);
    TT_RUN(test_overflow_guards);
    TT_RUN(test_check_detects_corruption);
    TT_MAIN_END();
}
