/* SPDX-License-Identifier: MIT */
/*
 * test_pipeline_innov.c - the pipeline's innovation detector, its verdict and its sparse
 * retrieval (tvid_pipeline.h).
 *
 * The pipeline's innovation output must be that of a tvid_innov_t of its own fed the samples
 * the pipeline accepted (rejections and a flush included), and every other output that of the
 * pipeline without it; the verdict the first confirmation of the bank, latched until reset; a
 * retrieval every n-th sample the full retrieval's on those samples and its hold between them.
 * An ARX pilot whose b0 jumps at CHANGE_K gives something to detect; white noise on u keeps the
 * reference's residual from being rounding alone.
 */
#include "tvid_test.h"

#define N_SAMPLES 12000U
#define CHANGE_K 7000U

/* The docs/DESIGN.md test vector, and the pilot after the change: b0 and b1 up by 60 %. */
static const double theta_before[4] = {-1.91211305, 0.92427096, 0.04427659, -0.04318238};
static const double theta_after[4] = {-1.91211305, 0.92427096, 0.07084254, -0.06909181};

typedef struct
{
    double e_hist[4];
    double u1, u2;
    uint32_t k;
    tt_rng_t rng;
} pilot_t;

/* nk = 1 (the tests' small model): u(k) = -a1 u(k-1) - a2 u(k-2) + b0 e(k-1) + b1 e(k-2) + n(k). */
static void pilot_next(pilot_t *p, tvid_real_t *e_out, tvid_real_t *u_out)
{
    const double *th = (p->k < CHANGE_K) ? theta_before : theta_after;
    const double e = (double)(tvid_real_t)tt_rng_white(&p->rng);
    const double n = 0.002 * tt_rng_white(&p->rng);
    const double u = (double)(tvid_real_t)((-th[0] * p->u1) - (th[1] * p->u2) + (th[2] * p->e_hist[0]) +
                                           (th[3] * p->e_hist[1]) + n);
    p->e_hist[1] = p->e_hist[0];
    p->e_hist[0] = e;
    p->u2 = p->u1;
    p->u1 = u;
    p->k++;
    *e_out = (tvid_real_t)e;
    *u_out = (tvid_real_t)u;
}

static void pilot_init(pilot_t *p, unsigned long long seed)
{
    memset(p, 0, sizeof *p);
    p->rng.s = seed;
}

/* The paper's pipeline on nk = 1, with the innovation detector along b0 and b1 (and a bank
 * direction along a1 that the change does not move). */
static tvid_pipeline_config_t cfg_innov(void)
{
    tvid_pipeline_config_t c;
    memset(&c, 0, sizeof c);
    tvid_pipeline_config_default(&c);
    c.rls.nk = 1U;
    c.rls.start_sample = 10U;
    c.innov.ref.nk = 1U;
    c.innov.ref.start_sample = 10U;
    c.innov.n_dirs = 2U;
    c.innov.dir[0][2] = (tvid_real_t)1.0;
    c.innov.dir[0][3] = (tvid_real_t)-1.0;
    c.innov.dir[1][0] = (tvid_real_t)1.0;
    c.innov.threshold = (tvid_real_t)8.0;
    c.innov_enabled = true;
    return c;
}

#if TVID_WITH_INNOV
static bool same_innov(const tvid_innov_output_t *a, const tvid_innov_output_t *b)
{
    return (memcmp(&a->stat, &b->stat, sizeof a->stat) == 0) && (a->dir == b->dir) && (a->valid == b->valid) &&
           (a->raw == b->raw) && (a->detected == b->detected) && (a->onset == b->onset) &&
           (a->confirmation == b->confirmation);
}

/* Everything but the innovation detector and the verdict. */
static bool same_paper_output(const tvid_pipeline_output_t *a, const tvid_pipeline_output_t *b, uint32_t nd)
{
    bool same = (a->k == b->k) && (a->estimating == b->estimating) && (a->retrieved == b->retrieved) &&
                (memcmp(a->theta, b->theta, sizeof a->theta) == 0) &&
                (memcmp(&a->params, &b->params, sizeof a->params) == 0) && (a->d2c_status == b->d2c_status);
    for (uint32_t i = 0U; same && (i < nd); i++)
    {
        const tvid_detection_t *x = &a->det[i];
        const tvid_detection_t *y = &b->det[i];
        same = (memcmp(&x->centre, &y->centre, sizeof x->centre) == 0) && (x->band_valid == y->band_valid) &&
               (x->raw == y->raw) && (x->confirmed == y->confirmed) && (x->confirmed_now == y->confirmed_now) &&
               (x->onset == y->onset) && (x->confirmation == y->confirmation);
    }
    return same;
}

/* Inputs with a non-finite e, a u beyond the input limit and a gap (flushed) among them. */
static void sample_at(pilot_t *p, uint32_t k, tvid_real_t *e, tvid_real_t *u)
{
    pilot_next(p, e, u);
    if (k == 3000U)
    {
        *e = (tvid_real_t)NAN;
    }
    if (k == 3001U)
    {
        *u = (tvid_real_t)2.0e4;
    }
}

static void test_innov_is_its_own_detector(void)
{
    static tvid_pipeline_t pl;
    static tvid_pipeline_t paper;
    static tvid_innov_t inn;
    const tvid_pipeline_config_t c = cfg_innov();
    tvid_pipeline_config_t c_paper = c;
    c_paper.innov_enabled = false;
    memset(&pl, 0, sizeof pl);
    memset(&paper, 0, sizeof paper);
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    CHECK_STATUS(tvid_pipeline_init(&paper, &c_paper), TVID_OK);
    CHECK_STATUS(tvid_innov_init(&inn, &c.innov), TVID_OK);
    pilot_t p;
    pilot_init(&p, 11ULL);
    long rejected = 0;
    long differ = 0;
    long valid = 0;
    for (uint32_t k = 0U; k < N_SAMPLES; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        sample_at(&p, k, &e, &u);
        if (k == 5000U)
        {
            tvid_pipeline_flush(&pl);
            tvid_pipeline_flush(&paper);
            tvid_innov_flush(&inn);
        }
        tvid_pipeline_output_t o;
        tvid_pipeline_output_t o_paper;
        tvid_innov_output_t want;
        const tvid_status_t s = tvid_pipeline_step(&pl, e, u, &o);
        CHECK_STATUS(tvid_pipeline_step(&paper, e, u, &o_paper), s);
        if (s == TVID_OK)
        {
            CHECK_STATUS(tvid_innov_step(&inn, e, u, &want), TVID_OK);
        }
        else
        {
            rejected++;
            want = inn.out; /* a rejected sample: the last accepted sample's output */
        }
        tvid_innov_output_t got;
        CHECK_STATUS(tvid_pipeline_innov(&pl, &got), TVID_OK);
        differ += same_innov(&got, &want) ? 0 : 1;
        differ += same_paper_output(&o, &o_paper, c.n_detectors) ? 0 : 1;
        valid += got.valid ? 1 : 0;
        if ((k % 500U) == 0U)
        {
            CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
        }
    }
    CHECK_EQ_INT(rejected, 2L);
    CHECK_EQ_INT(differ, 0L);
    CHECK(valid > 3000L);       /* the statistic was exercised, not only its warm-up */
    CHECK(inn.out.detected);    /* ... up to a detection */
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
}

static void test_verdict(void)
{
    static tvid_pipeline_t pl;
    tvid_pipeline_config_t c = cfg_innov();
    memset(&pl, 0, sizeof pl);
    for (int pass = 0; pass < 3; pass++)
    {
        /* pass 0: MA detectors and the innovation detector; 1: the innovation detector alone;
         * 2: the same pipeline as 1 after a reset */
        if (pass == 1)
        {
            c.n_detectors = 0U;
        }
        if (pass < 2)
        {
            CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
        }
        else
        {
            tvid_pipeline_reset(&pl);
        }
        pilot_t p;
        pilot_init(&p, 23ULL);
        uint32_t first = UINT32_MAX;
        uint8_t first_source = 0xFFU;
        uint32_t first_onset = 0U;
        long now = 0;
        long wrong = 0;
        for (uint32_t k = 0U; k < N_SAMPLES; k++)
        {
            tvid_real_t e;
            tvid_real_t u;
            pilot_next(&p, &e, &u);
            tvid_pipeline_output_t o;
            tvid_innov_output_t io;
            tvid_verdict_t v;
            CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
            CHECK_STATUS(tvid_pipeline_innov(&pl, &io), TVID_OK);
            CHECK_STATUS(tvid_pipeline_verdict(&pl, &v), TVID_OK);
            /* the test's own rule: the first confirmation, detectors first, then innov */
            for (uint32_t i = 0U; (first == UINT32_MAX) && (i < c.n_detectors); i++)
            {
                if (o.det[i].confirmed_now)
                {
                    first = k;
                    first_source = (uint8_t)i;
                    first_onset = o.det[i].onset;
                }
            }
            if ((first == UINT32_MAX) && io.detected)
            {
                first = k;
                first_source = (uint8_t)TVID_VERDICT_INNOV;
                first_onset = io.onset;
            }
            now += (v.detected && (v.confirmation == o.k)) ? 1 : 0;
            wrong += (v.detected != (first != UINT32_MAX)) ? 1 : 0;
            if (v.detected)
            {
                wrong += ((v.confirmation != first) || (v.source != first_source) || (v.onset != first_onset)) ? 1 : 0;
            }
        }
        CHECK_EQ_INT(now, 1L);
        CHECK_EQ_INT(wrong, 0L);
        CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
        if (pass > 0)
        {
            /* the innovation detector alone sees the change, after it, not before */
            CHECK_EQ_INT(first_source, (uint8_t)TVID_VERDICT_INNOV);
            CHECK(first >= CHANGE_K);
            CHECK(first < (CHANGE_K + 1500U));
        }
    }
    /* the invariant check sees the innovation detector: its own invariants, its lock-step */
    pl.inn.k++;
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_ERR_INVARIANT);
    pl.inn.k--;
    const tvid_real_t decay = pl.inn.decay;
    pl.inn.decay = (tvid_real_t)2.0;
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_ERR_INVARIANT);
    pl.inn.decay = decay;
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
    tvid_pipeline_reset(&pl); /* the verdict goes with the stages' detections */
    tvid_verdict_t v;
    CHECK_STATUS(tvid_pipeline_verdict(&pl, &v), TVID_OK);
    CHECK(!v.detected && (v.source == 0U) && (v.confirmation == 0U));
    CHECK_STATUS(tvid_pipeline_check(&pl), TVID_OK);
}

static void test_sparse_retrieval(void)
{
    static tvid_pipeline_t every;
    static tvid_pipeline_t sparse;
    tvid_pipeline_config_t c = cfg_innov();
    c.n_detectors = 0U;
    CHECK_STATUS(tvid_pipeline_init(&every, &c), TVID_OK);
    c.retrieve_every = 10U;
    CHECK_STATUS(tvid_pipeline_init(&sparse, &c), TVID_OK);
    pilot_t p;
    pilot_init(&p, 5ULL);
    tvid_d2c_t none;
    memset(&none, 0, sizeof none);
    long wrong = 0;
    long retrieved = 0;
    for (uint32_t k = 0U; k < 3000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        pilot_next(&p, &e, &u);
        tvid_pipeline_output_t a;
        tvid_pipeline_output_t b;
        CHECK_STATUS(tvid_pipeline_step(&every, e, u, &a), TVID_OK);
        CHECK_STATUS(tvid_pipeline_step(&sparse, e, u, &b), TVID_OK);
        wrong += (memcmp(a.theta, b.theta, sizeof a.theta) == 0) ? 0 : 1;
        tvid_innov_output_t ia;
        tvid_innov_output_t ib;
        CHECK_STATUS(tvid_pipeline_innov(&every, &ia), TVID_OK);
        CHECK_STATUS(tvid_pipeline_innov(&sparse, &ib), TVID_OK);
        wrong += same_innov(&ia, &ib) ? 0 : 1;
        wrong += (a.retrieved == a.estimating) ? 0 : 1;
        wrong += (b.retrieved == (b.estimating && ((k % 10U) == 0U))) ? 0 : 1;
        retrieved += b.retrieved ? 1 : 0;
        /* retrieved: the full retrieval's; between: not valid */
        wrong += (memcmp(&b.params, b.retrieved ? &a.params : &none, sizeof none) == 0) ? 0 : 1;
    }
    CHECK_EQ_INT(wrong, 0L);
    CHECK(retrieved > 250L);
    CHECK_STATUS(tvid_pipeline_check(&sparse), TVID_OK);
}

static void test_validation(void)
{
    static tvid_pipeline_t pl;
    static tvid_pipeline_t before;
    tvid_pipeline_config_t c = cfg_innov();
    memset(&pl, 0x5A, sizeof pl);
    before = pl;
    tvid_pipeline_config_t bad = c;
    bad.retrieve_every = 0U;
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    bad = c;
    bad.retrieve_every = 2U; /* with the two MA detectors */
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    bad.n_detectors = 0U;
    bad.sigma.enabled = true; /* the uncertainty needs every retrieval */
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    bad.sigma.enabled = false;
    bad.innov_enabled = false; /* a sparse retrieval is for the innovation detector's bank */
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    bad = c;
    bad.innov.ref.input_limit = c.rls.input_limit * (tvid_real_t)0.5; /* would reject what rls takes */
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    bad = c;
    bad.innov.dir[0][2] = (tvid_real_t)0.0;
    bad.innov.dir[0][3] = (tvid_real_t)0.0; /* a zero direction: tvid_innov_config_check() */
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_ERR_ARGUMENT);
    CHECK(memcmp(&pl, &before, sizeof pl) == 0); /* every failure left it untouched */
    bad.innov_enabled = false;                   /* ... and an unused innov is not checked */
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_OK);
    tvid_innov_output_t io;
    tvid_verdict_t v;
    CHECK_STATUS(tvid_pipeline_innov(&pl, &io), TVID_ERR_ARGUMENT); /* no innovation detector */
    CHECK_STATUS(tvid_pipeline_innov(NULL, &io), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_verdict(&pl, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_pipeline_verdict(&pl, &v), TVID_OK);
    CHECK(!v.detected);
    bad = c;
    bad.innov.ref.input_limit = c.rls.input_limit * (tvid_real_t)2.0; /* higher: fine */
    CHECK_STATUS(tvid_pipeline_init(&pl, &bad), TVID_OK);
}

#else
static void test_not_built(void)
{
    static tvid_pipeline_t pl;
    tvid_pipeline_config_t c = cfg_innov();
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_ERR_ARGUMENT); /* TVID_WITH_INNOV 0 */
    c.innov_enabled = false;
    CHECK_STATUS(tvid_pipeline_init(&pl, &c), TVID_OK);
    pilot_t p;
    pilot_init(&p, 3ULL);
    long wrong = 0;
    for (uint32_t k = 0U; k < 2000U; k++)
    {
        tvid_real_t e;
        tvid_real_t u;
        pilot_next(&p, &e, &u);
        tvid_pipeline_output_t o;
        CHECK_STATUS(tvid_pipeline_step(&pl, e, u, &o), TVID_OK);
        tvid_innov_output_t io;
        wrong += (tvid_pipeline_innov(&pl, &io) == TVID_ERR_ARGUMENT) ? 0 : 1; /* not built */
        wrong += (o.retrieved == o.estimating) ? 0 : 1;
    }
    CHECK_EQ_INT(wrong, 0L);
}
#endif

int main(void)
{
#if TVID_WITH_INNOV
    TT_RUN(test_innov_is_its_own_detector);
    TT_RUN(test_verdict);
    TT_RUN(test_sparse_retrieval);
    TT_RUN(test_validation);
#else
    TT_RUN(test_not_built);
#endif
    TT_MAIN_END();
}
