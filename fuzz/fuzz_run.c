/* SPDX-License-Identifier: MIT */
/*
 * fuzz_run.c - tvid_pipeline_run(), the batch form, against the loop of single steps.
 *
 * Input: a pipeline configuration (fuzz_pipeline_config.h, the format of fuzz_pipeline.c),
 * then chunks until the input ends, each: one byte h (bits 0-5: the chunk's sample count
 * 0..63; bit 6: the samples carry ft; bit 7: an argument-failure probe first), with bit 7 one
 * byte choosing the failure (null pipeline, null out, null e, null u, an n whose rows overflow
 * size_t); two bytes m whose bits 0-13 leave the output arrays out (NULL) one by one; then the
 * samples, (e, u[, ft]) drawn by fuzz_real() (any bit pattern, NaN, Inf, any decade).
 * Checked:
 *  - a failure probe returns TVID_ERR_ARGUMENT and changes nothing: the whole instance and
 *    every array compared;
 *  - a chunk returns TVID_OK and equals, bit for bit, a twin pipeline stepped one sample at a
 *    time with tvid_pipeline_step() / tvid_pipeline_step_ft(): every row of every array that
 *    was given, and the whole instance after (the step scratch aside); arrays left out and
 *    rows past the chunk are never written;
 *  - tvid_pipeline_check() gives the twin's verdict after every chunk (fuzz_pipeline.c checks
 *    the invariants themselves).
 * Built with the small capacities of the other harnesses (fuzz/CMakeLists.txt).
 */
#include "tvid/tvid.h"

#include "fuzz_common.h"
#include "fuzz_pipeline_config.h"

#define CHUNK_MAX 64U
#define FILL 0xA7U

typedef struct
{
    int8_t status[CHUNK_MAX];
    uint8_t flags[CHUNK_MAX];
    tvid_real_t theta[CHUNK_MAX * TVID_RLS_NPARAM];
    tvid_real_t params[CHUNK_MAX * TVID_RUN_PARAMS];
    uint8_t params_valid[CHUNK_MAX];
    uint8_t iv_event[CHUNK_MAX];
    tvid_real_t sigma[CHUNK_MAX * TVID_PARAM_COUNT];
    uint8_t sigma_valid[CHUNK_MAX];
    tvid_real_t det_centre[CHUNK_MAX * TVID_DETECTORS_MAX];
    uint8_t det_flags[CHUNK_MAX * TVID_DETECTORS_MAX];
    tvid_real_t innov_stat[CHUNK_MAX];
    uint8_t innov_dir[CHUNK_MAX];
    uint8_t innov_flags[CHUNK_MAX];
    uint8_t verdict[CHUNK_MAX];
} rows_t;

static tvid_pipeline_t pl;
static tvid_pipeline_t twin;
static tvid_pipeline_t saved;
static rows_t got;
static rows_t want;
static rows_t kept;

/* The run's view of @p r, with array i left out where bit i of @p mask is set. */
static tvid_pipeline_run_t view(rows_t *r, uint32_t mask)
{
    tvid_pipeline_run_t v;
    v.status = ((mask & 0x001U) != 0U) ? NULL : r->status;
    v.flags = ((mask & 0x002U) != 0U) ? NULL : r->flags;
    v.theta = ((mask & 0x004U) != 0U) ? NULL : r->theta;
    v.params = ((mask & 0x008U) != 0U) ? NULL : r->params;
    v.params_valid = ((mask & 0x010U) != 0U) ? NULL : r->params_valid;
    v.iv_event = ((mask & 0x020U) != 0U) ? NULL : r->iv_event;
    v.sigma = ((mask & 0x040U) != 0U) ? NULL : r->sigma;
    v.sigma_valid = ((mask & 0x080U) != 0U) ? NULL : r->sigma_valid;
    v.det_centre = ((mask & 0x100U) != 0U) ? NULL : r->det_centre;
    v.det_flags = ((mask & 0x200U) != 0U) ? NULL : r->det_flags;
    v.innov_stat = ((mask & 0x400U) != 0U) ? NULL : r->innov_stat;
    v.innov_dir = ((mask & 0x800U) != 0U) ? NULL : r->innov_dir;
    v.innov_flags = ((mask & 0x1000U) != 0U) ? NULL : r->innov_flags;
    v.verdict = ((mask & 0x2000U) != 0U) ? NULL : r->verdict;
    return v;
}

/* The innovation detector's and the verdict's rows after the step of @p p that returned @p s. */
static void expect_innov(const tvid_pipeline_t *p, const tvid_pipeline_output_t *o, tvid_status_t s, size_t i,
                         const tvid_pipeline_run_t *v)
{
    tvid_innov_output_t io;
    memset(&io, 0, sizeof io);
    tvid_verdict_t vd;
    (void)tvid_pipeline_innov(p, &io);
    FUZZ_ASSERT(tvid_pipeline_verdict(p, &vd) == TVID_OK);
    const bool ok = s == TVID_OK; /* a rejected sample: nothing scored, the detection latched */
    if (v->innov_stat != NULL)
    {
        v->innov_stat[i] = ok ? io.stat : (tvid_real_t)0;
    }
    if (v->innov_dir != NULL)
    {
        v->innov_dir[i] = ok ? (uint8_t)io.dir : 0U;
    }
    if (v->innov_flags != NULL)
    {
        v->innov_flags[i] = (uint8_t)(((ok && io.valid) ? TVID_RUN_INNOV_VALID : 0U) | ((ok && io.raw) ? TVID_RUN_RAW : 0U) |
                                      (io.detected ? TVID_RUN_CONFIRMED : 0U) |
                                      ((ok && io.detected && (io.confirmation == o->k)) ? TVID_RUN_CONFIRMED_NOW : 0U));
    }
    if (v->verdict != NULL)
    {
        v->verdict[i] = vd.detected ? vd.source : (uint8_t)TVID_RUN_NO_VERDICT;
    }
}

/* What the run should have written for one step's output @p o, row i, into the given arrays. */
static void expect(const tvid_pipeline_output_t *o, tvid_status_t s, size_t i, uint32_t nd, const tvid_pipeline_run_t *v)
{
    if (v->status != NULL)
    {
        v->status[i] = (int8_t)s;
    }
    if (v->flags != NULL)
    {
        v->flags[i] = (uint8_t)((o->estimating ? TVID_RUN_ESTIMATING : 0U) | (o->converging ? TVID_RUN_CONVERGING : 0U) |
                                (o->retrieved ? TVID_RUN_RETRIEVED : 0U));
    }
    if (v->theta != NULL)
    {
        memcpy(&v->theta[i * TVID_RLS_NPARAM], o->theta, sizeof o->theta);
    }
    if (v->params != NULL)
    {
        const tvid_real_t p[TVID_RUN_PARAMS] = {o->params.a1c, o->params.a2c, o->params.b0c, o->params.b1c,
                                                o->params.ke,  o->params.kedot, o->params.zeta, o->params.omega};
        memcpy(&v->params[i * TVID_RUN_PARAMS], p, sizeof p);
    }
    if (v->params_valid != NULL)
    {
        v->params_valid[i] = o->params.valid;
    }
    if (v->iv_event != NULL)
    {
        v->iv_event[i] = (uint8_t)o->iv_event;
    }
    if (v->sigma != NULL)
    {
        memcpy(&v->sigma[i * TVID_PARAM_COUNT], o->sigma, sizeof o->sigma);
    }
    if (v->sigma_valid != NULL)
    {
        v->sigma_valid[i] = o->sigma_valid;
    }
    for (uint32_t j = 0U; j < nd; j++)
    {
        const tvid_detection_t *d = &o->det[j];
        if (v->det_centre != NULL)
        {
            v->det_centre[(i * nd) + j] = d->centre;
        }
        if (v->det_flags != NULL)
        {
            v->det_flags[(i * nd) + j] =
                (uint8_t)((d->band_valid ? TVID_RUN_BAND_VALID : 0U) | (d->raw ? TVID_RUN_RAW : 0U) |
                          (d->confirmed ? TVID_RUN_CONFIRMED : 0U) | (d->confirmed_now ? TVID_RUN_CONFIRMED_NOW : 0U));
        }
    }
}

/* The instances equal bit for bit, the step scratch aside. */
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

static unsigned long chunks = 0UL;
static unsigned long probes = 0UL;
static unsigned long samples = 0UL;

static void report(void)
{
    (void)fprintf(stderr, "fuzz_run: %lu chunks, %lu samples, %lu failure probes\n", chunks, samples, probes);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size};
    tvid_pipeline_config_t cfg;
    fuzz_pipeline_config(&in, &cfg);
    if (tvid_pipeline_init(&pl, &cfg) != TVID_OK)
    {
        return 0;
    }
    /* the same bytes in both instances (padding included): whole-instance comparisons hold */
    twin = pl;
    static bool registered = false;
    if (!registered)
    {
        registered = true;
        (void)atexit(report);
    }
    const uint32_t nd = cfg.n_detectors;
    static tvid_real_t e[CHUNK_MAX];
    static tvid_real_t u[CHUNK_MAX];
    static tvid_real_t ft[CHUNK_MAX];
    while (fuzz_more(&in))
    {
        const uint8_t h = fuzz_u8(&in);
        const size_t n = (size_t)(h & 0x3FU);
        const bool with_ft = ((h >> 6) & 1U) != 0U;
        uint8_t probe = 0U;
        if (((h >> 7) & 1U) != 0U)
        {
            probe = (uint8_t)(1U + (fuzz_u8(&in) % 5U));
        }
        const uint32_t mask = ((uint32_t)fuzz_u8(&in) | ((uint32_t)fuzz_u8(&in) << 8)) & 0x3FFFU;
        for (size_t i = 0U; i < n; i++)
        {
            e[i] = fuzz_real(&in);
            u[i] = fuzz_real(&in);
            ft[i] = with_ft ? fuzz_real(&in) : (tvid_real_t)0;
        }
        memset(&got, FILL, sizeof got);
        const tvid_pipeline_run_t v = view(&got, mask);
        if (probe != 0U)
        {
            saved = pl;
            memcpy(&kept, &got, sizeof got);
            tvid_status_t s = TVID_OK;
            switch (probe)
            {
            case 1U:
                s = tvid_pipeline_run(NULL, e, u, ft, n, &v);
                break;
            case 2U:
                s = tvid_pipeline_run(&pl, e, u, ft, n, NULL);
                break;
            case 3U:
                s = tvid_pipeline_run(&pl, NULL, u, ft, n + 1U, &v);
                break;
            case 4U:
                s = tvid_pipeline_run(&pl, e, NULL, ft, n + 1U, &v);
                break;
            default:
                s = tvid_pipeline_run(&pl, e, u, ft, (SIZE_MAX / TVID_RUN_PARAMS) + 1U + n, &v);
                break;
            }
            FUZZ_ASSERT(s == TVID_ERR_ARGUMENT);
            FUZZ_ASSERT(memcmp(&saved, &pl, sizeof pl) == 0);
            FUZZ_ASSERT(memcmp(&kept, &got, sizeof got) == 0);
            probes++;
        }
        memset(&want, FILL, sizeof want);
        const tvid_pipeline_run_t w = view(&want, mask);
        for (size_t i = 0U; i < n; i++)
        {
            tvid_pipeline_output_t o;
            const tvid_status_t s = with_ft ? tvid_pipeline_step_ft(&twin, e[i], u[i], ft[i], &o)
                                            : tvid_pipeline_step(&twin, e[i], u[i], &o);
            expect(&o, s, i, nd, &w);
            expect_innov(&twin, &o, s, i, &w);
        }
        FUZZ_ASSERT(tvid_pipeline_run(&pl, e, u, with_ft ? ft : NULL, n, &v) == TVID_OK);
        FUZZ_ASSERT(memcmp(&want, &got, sizeof got) == 0); /* given rows equal, nothing else written */
        FUZZ_ASSERT(same_state(&pl, &twin));
        FUZZ_ASSERT(tvid_pipeline_check(&pl) == tvid_pipeline_check(&twin));
        chunks++;
        samples += n;
    }
    return 0;
}
