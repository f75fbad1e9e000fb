/* SPDX-License-Identifier: MIT */
/*
 * tvid_bench: per-sample cost of the libtvid pipeline and of its stages.
 *
 * Reads (e, u) samples at 100 Hz, then times, over the whole run, R times
 * (re-initialising before each repetition, outside the timed region):
 *
 *   pipeline      tvid_pipeline_step(), default config (RLS + d2c + two MA
 *                 detectors), ns per sample over all samples
 *   pipeline_est  the same repetitions, ns per sample over the estimating
 *                 samples only (k >= start_sample: every stage runs)
 *   rls           tvid_rls_step() alone, ns per sample over all samples
 *   rls_est       the same repetitions, estimating samples only
 *   d2c           tvid_d2c() alone on the thetas the pipeline identified,
 *                 ns per call (one call per estimating sample)
 *   detect2       the two tvid_detector_step() calls of the pipeline alone, on
 *                 the Ke / Kedot traces the pipeline produced, ns per sample
 *
 * Benchmarks run round-robin (one repetition of each in turn) so that load from
 * other processes on a shared machine hits all of them alike; the median over
 * the repetitions is the figure to quote, the minimum the least disturbed run.
 * Every output is folded into a checksum that is written to a volatile, and the
 * library is a separate translation unit, so nothing can be optimised away.
 *
 * Output: one JSON object per line (type "meta", then "result" per benchmark,
 * then "theta"). Build in float by linking the float library (it defines
 * TVID_REAL_FLOAT=1 publicly); the output says which precision it measured.
 *
 * C99 + POSIX clock_gettime(CLOCK_MONOTONIC).
 */
#define _POSIX_C_SOURCE 200112L

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tvid/tvid.h"

#ifndef TVID_BENCH_BUILD_TYPE
#define TVID_BENCH_BUILD_TYPE ""
#endif

#define REPS_DEFAULT 21U
#define WARMUP_DEFAULT 2U
#define REPS_MAX 10001U

enum
{
    B_PIPELINE = 0,
    B_PIPELINE_EST,
    B_RLS,
    B_RLS_EST,
    B_D2C,
    B_DETECT2,
    B_RLS_UD,     /* tvid_rls_step in the UD form (tvid_rls.h), same data */
    B_RLS_UD_EST,
    B_PIPELINE_IV, /* the pipeline with TVID_ESTIMATOR_IV (tvid_pipeline_step_ft), same e, u */
    B_PIPELINE_IV_EST,
    B_COUNT
};

static const char *const bench_names[B_COUNT] = {"pipeline", "pipeline_est", "rls", "rls_est",
                                                 "d2c", "detect2", "rls_ud", "rls_ud_est",
                                                 "pipeline_iv", "pipeline_iv_est"};
static const char *const bench_units[B_COUNT] = {"sample", "sample", "sample", "sample", "call",
                                                 "sample", "sample", "sample", "sample", "sample"};

typedef struct
{
    size_t n;        /* samples */
    tvid_real_t *e;  /* [n] */
    tvid_real_t *u;  /* [n] */
    tvid_real_t *ft; /* [n] a stand-in forcing function for the IV (a sum of four sines): its
                        step is straight-line code whose cost does not depend on the values */
    /* Produced by one untimed pipeline run, consumed by the stage benchmarks. */
    size_t n_est;         /* estimating samples */
    size_t first_est;     /* index of the first estimating sample (n when none) */
    tvid_real_t *theta;   /* [n_est][4] thetas at the estimating samples */
    tvid_real_t *trace_p; /* [n][2] the two detectors' inputs */
    bool *trace_v;        /* [n][2] their validity */
} data_t;

/* Instances are large (the MA rings) and caller-owned: static storage. */
static tvid_pipeline_t g_pl;
static tvid_rls_t g_rls;
static tvid_detector_t g_det[2];
static tvid_pipeline_config_t g_cfg;

static volatile double g_sink;

static int64_t now_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return ((int64_t)ts.tv_sec * 1000000000LL) + (int64_t)ts.tv_nsec;
}

static void usage(FILE *f)
{
    (void)fprintf(f,
                  "usage: tvid_bench [--binary] [--reps R] [--warmup W] [--theta-out FILE] "
                  "[FILE | -]\n"
                  "\n"
                  "Times libtvid on (e, u) samples: the full tvid_pipeline_step (default config:\n"
                  "RLS + d2c + two MA detectors), tvid_rls_step alone, tvid_d2c alone on the\n"
                  "identified thetas, and the two detector steps alone. Prints JSON lines.\n"
                  "\n"
                  "  FILE | -          input (default: stdin). Text: one sample per line, e and u\n"
                  "                    separated by blanks or a comma; lines that do not start\n"
                  "                    with two numbers (headers, comments) are skipped.\n"
                  "  --binary          input is raw native float64 pairs e0 u0 e1 u1 ...\n"
                  "  --reps R          timed repetitions of each benchmark (default %u)\n"
                  "  --warmup W        untimed repetitions first (default %u)\n"
                  "  --theta-out FILE  write the pipeline's theta after every sample, n x 4\n"
                  "                    native float64, for cross-checking other implementations\n"
                  "  --help            this text\n",
                  REPS_DEFAULT, WARMUP_DEFAULT);
}

static bool push_sample(double **buf, size_t *n, size_t *cap, double e, double u)
{
    bool ok = true;
    if (*n == *cap)
    {
        const size_t new_cap = (*cap == 0U) ? 16384U : (2U * *cap);
        double *p = (double *)realloc(*buf, new_cap * 2U * sizeof(double));
        if (p == NULL)
        {
            ok = false;
        }
        else
        {
            *buf = p;
            *cap = new_cap;
        }
    }
    if (ok)
    {
        (*buf)[2U * *n] = e;
        (*buf)[(2U * *n) + 1U] = u;
        (*n)++;
    }
    return ok;
}

/* Two leading numbers of a text line, separated by blanks and/or one comma. */
static bool parse_line(const char *line, double *e, double *u)
{
    char *end = NULL;
    bool ok = false;
    errno = 0;
    const double a = strtod(line, &end);
    if ((end != line) && (errno == 0))
    {
        const char *p = end;
        while ((*p == ' ') || (*p == '\t'))
        {
            p++;
        }
        if (*p == ',')
        {
            p++;
        }
        const double b = strtod(p, &end);
        if ((end != p) && (errno == 0))
        {
            *e = a;
            *u = b;
            ok = true;
        }
    }
    return ok;
}

static bool read_input(FILE *f, bool binary, double **buf, size_t *n)
{
    size_t cap = 0U;
    bool ok = true;
    *buf = NULL;
    *n = 0U;
    if (binary)
    {
        double pair[2];
        while (ok && (fread(pair, sizeof(double), 2U, f) == 2U))
        {
            ok = push_sample(buf, n, &cap, pair[0], pair[1]);
        }
    }
    else
    {
        char line[512];
        while (ok && (fgets(line, (int)sizeof line, f) != NULL))
        {
            double e = 0.0;
            double u = 0.0;
            if (parse_line(line, &e, &u))
            {
                ok = push_sample(buf, n, &cap, e, u);
            }
        }
    }
    return ok && (ferror(f) == 0);
}

static int cmp_i64(const void *a, const void *b)
{
    const int64_t x = *(const int64_t *)a;
    const int64_t y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void pipeline_init(void)
{
    if (tvid_pipeline_init(&g_pl, &g_cfg) != TVID_OK)
    {
        (void)fprintf(stderr, "tvid_bench: tvid_pipeline_init failed\n");
        exit(2);
    }
}

/* One untimed run: collects what the stage benchmarks consume and the summary. */
static bool reference_run(data_t *d, tvid_real_t theta_final[4], uint32_t *rejected,
                          const char *theta_out)
{
    FILE *tf = NULL;
    bool ok = true;
    d->theta = (tvid_real_t *)malloc(((d->n * 4U) + 4U) * sizeof(tvid_real_t));
    d->trace_p = (tvid_real_t *)malloc(((d->n * 2U) + 2U) * sizeof(tvid_real_t));
    d->trace_v = (bool *)malloc(((d->n * 2U) + 2U) * sizeof(bool));
    ok = (d->theta != NULL) && (d->trace_p != NULL) && (d->trace_v != NULL);
    if (ok && (theta_out != NULL))
    {
        tf = fopen(theta_out, "wb");
        if (tf == NULL)
        {
            (void)fprintf(stderr, "tvid_bench: cannot write %s: %s\n", theta_out, strerror(errno));
            ok = false;
        }
    }
    d->n_est = 0U;
    d->first_est = d->n;
    if (ok)
    {
        pipeline_init();
        for (size_t i = 0U; i < d->n; i++)
        {
            tvid_pipeline_output_t o;
            const uint32_t k = g_pl.rls.k;
            const tvid_status_t st = tvid_pipeline_step(&g_pl, d->e[i], d->u[i], &o);
            const bool watch = (st == TVID_OK) && (k >= g_cfg.detect_start);
            for (uint32_t j = 0U; j < 2U; j++)
            {
                const bool is_ke = g_cfg.det_param[j] == TVID_PARAM_KE;
                d->trace_p[(2U * i) + j] = is_ke ? o.params.ke : o.params.kedot;
                d->trace_v[(2U * i) + j] = watch && ((o.params.valid & TVID_D2C_VALID_GAINS) != 0U);
            }
            if (o.estimating)
            {
                if (d->first_est == d->n)
                {
                    d->first_est = i;
                }
                for (uint32_t j = 0U; j < 4U; j++)
                {
                    d->theta[(4U * d->n_est) + j] = o.theta[j];
                }
                d->n_est++;
            }
            if (tf != NULL)
            {
                double row[4];
                for (uint32_t j = 0U; j < 4U; j++)
                {
                    row[j] = (double)o.theta[j];
                }
                ok = ok && (fwrite(row, sizeof(double), 4U, tf) == 4U);
            }
        }
        for (uint32_t j = 0U; j < 4U; j++)
        {
            theta_final[j] = g_pl.rls.theta[j];
        }
        *rejected = g_pl.rls.rejected;
    }
    if (tf != NULL)
    {
        ok = (fclose(tf) == 0) && ok;
    }
    return ok;
}

/* Each timed function returns {total ns, ns of the estimating part} in t[0], t[1]. */

static double bench_pipeline(const data_t *d, int64_t t[2])
{
    double acc = 0.0;
    pipeline_init();
    const int64_t t0 = now_ns();
    size_t i = 0U;
    for (; i < d->first_est; i++)
    {
        tvid_pipeline_output_t o;
        (void)tvid_pipeline_step(&g_pl, d->e[i], d->u[i], &o);
        acc += (double)o.theta[0];
    }
    const int64_t t1 = now_ns();
    for (; i < d->n; i++)
    {
        tvid_pipeline_output_t o;
        const tvid_status_t st = tvid_pipeline_step(&g_pl, d->e[i], d->u[i], &o);
        acc += (double)o.params.kedot + (double)o.det[0].centre + (double)o.det[1].raw +
               (double)st;
    }
    const int64_t t2 = now_ns();
    t[0] = t2 - t0;
    t[1] = t2 - t1;
    return acc + (double)g_pl.rls.theta[2];
}

static double bench_pipeline_iv(const data_t *d, int64_t t[2])
{
    static tvid_pipeline_t pl_iv;
    tvid_pipeline_config_t c = g_cfg;
    c.estimator = TVID_ESTIMATOR_IV;
    if (tvid_pipeline_init(&pl_iv, &c) != TVID_OK)
    {
        (void)fprintf(stderr, "tvid_bench: tvid_pipeline_init (IV) failed\n");
        exit(2);
    }
    double acc = 0.0;
    const int64_t t0 = now_ns();
    size_t i = 0U;
    for (; i < d->first_est; i++)
    {
        tvid_pipeline_output_t o;
        (void)tvid_pipeline_step_ft(&pl_iv, d->e[i], d->u[i], d->ft[i], &o);
        acc += (double)o.theta[0];
    }
    const int64_t t1 = now_ns();
    for (; i < d->n; i++)
    {
        tvid_pipeline_output_t o;
        const tvid_status_t st = tvid_pipeline_step_ft(&pl_iv, d->e[i], d->u[i], d->ft[i], &o);
        acc += (double)o.params.kedot + (double)o.det[0].centre + (double)o.det[1].raw + (double)st;
    }
    const int64_t t2 = now_ns();
    t[0] = t2 - t0;
    t[1] = t2 - t1;
    return acc + (double)pl_iv.iv.theta[2];
}

static double bench_rls(const data_t *d, int64_t t[2], tvid_rls_form_t form)
{
    double acc = 0.0;
    tvid_rls_config_t rc = g_cfg.rls;
    rc.form = form;
    if (tvid_rls_init(&g_rls, &rc) != TVID_OK)
    {
        (void)fprintf(stderr, "tvid_bench: tvid_rls_init failed\n");
        exit(2);
    }
    const int64_t t0 = now_ns();
    size_t i = 0U;
    for (; i < d->first_est; i++)
    {
        acc += (double)tvid_rls_step(&g_rls, d->e[i], d->u[i]);
    }
    const int64_t t1 = now_ns();
    for (; i < d->n; i++)
    {
        acc += (double)tvid_rls_step(&g_rls, d->e[i], d->u[i]);
    }
    const int64_t t2 = now_ns();
    t[0] = t2 - t0;
    t[1] = t2 - t1;
    return acc + (double)g_rls.theta[0] + (double)g_rls.theta[3];
}

static double bench_d2c(const data_t *d, int64_t t[2])
{
    double acc = 0.0;
    const tvid_real_t t_s = g_cfg.t_s;
    const int64_t t0 = now_ns();
    for (size_t i = 0U; i < d->n_est; i++)
    {
        tvid_d2c_t out;
        const tvid_status_t st = tvid_d2c(&d->theta[4U * i], t_s, &out);
        acc += (double)out.kedot + (double)out.valid + (double)st;
    }
    const int64_t t1 = now_ns();
    t[0] = t1 - t0;
    t[1] = t[0];
    return acc;
}

static double bench_detect2(const data_t *d, int64_t t[2])
{
    double acc = 0.0;
    for (uint32_t j = 0U; j < 2U; j++)
    {
        if (tvid_detector_init(&g_det[j], &g_cfg.det[j]) != TVID_OK)
        {
            (void)fprintf(stderr, "tvid_bench: tvid_detector_init failed\n");
            exit(2);
        }
    }
    const int64_t t0 = now_ns();
    for (size_t i = 0U; i < d->n; i++)
    {
        tvid_detection_t o0;
        tvid_detection_t o1;
        tvid_detector_step(&g_det[0], d->trace_p[2U * i], d->trace_v[2U * i], &o0);
        tvid_detector_step(&g_det[1], d->trace_p[(2U * i) + 1U], d->trace_v[(2U * i) + 1U], &o1);
        acc += (double)o0.centre + (double)o1.raw;
    }
    const int64_t t1 = now_ns();
    t[0] = t1 - t0;
    t[1] = t[0];
    return acc;
}

static bool parse_count(const char *s, unsigned long lo, unsigned long hi, unsigned *out)
{
    char *end = NULL;
    errno = 0;
    const unsigned long v = strtoul(s, &end, 10);
    const bool ok = (end != s) && (*end == '\0') && (errno == 0) && (v >= lo) && (v <= hi);
    if (ok)
    {
        *out = (unsigned)v;
    }
    return ok;
}

static void print_result(unsigned b, int64_t *samples, unsigned reps, size_t calls)
{
    qsort(samples, reps, sizeof(int64_t), cmp_i64);
    const double c = (calls > 0U) ? (double)calls : 1.0;
    const double median = ((reps % 2U) == 1U)
                              ? (double)samples[reps / 2U]
                              : (0.5 * ((double)samples[(reps / 2U) - 1U] + (double)samples[reps / 2U]));
    (void)printf("{\"type\": \"result\", \"name\": \"%s\", \"real\": \"%s\", \"unit\": \"ns/%s\", "
                 "\"calls\": %lu, \"reps\": %u, \"median_ns\": %.4f, \"min_ns\": %.4f, "
                 "\"max_ns\": %.4f}\n",
                 bench_names[b], TVID_REAL_IS_FLOAT ? "float" : "double", bench_units[b],
                 (unsigned long)calls, reps, median / c, (double)samples[0] / c,
                 (double)samples[reps - 1U] / c);
}

int main(int argc, char **argv)
{
    bool binary = false;
    unsigned reps = REPS_DEFAULT;
    unsigned warmup = WARMUP_DEFAULT;
    const char *path = NULL;
    const char *theta_out = NULL;
    for (int i = 1; i < argc; i++)
    {
        const char *a = argv[i];
        const bool has_value = (i + 1) < argc;
        if ((strcmp(a, "--help") == 0) || (strcmp(a, "-h") == 0))
        {
            usage(stdout);
            return 0;
        }
        else if (strcmp(a, "--binary") == 0)
        {
            binary = true;
        }
        else if ((strcmp(a, "--reps") == 0) && has_value)
        {
            if (!parse_count(argv[++i], 1UL, REPS_MAX, &reps))
            {
                (void)fprintf(stderr, "tvid_bench: --reps wants 1..%u\n", REPS_MAX);
                return 2;
            }
        }
        else if ((strcmp(a, "--warmup") == 0) && has_value)
        {
            if (!parse_count(argv[++i], 0UL, 1000UL, &warmup))
            {
                (void)fprintf(stderr, "tvid_bench: --warmup wants 0..1000\n");
                return 2;
            }
        }
        else if ((strcmp(a, "--theta-out") == 0) && has_value)
        {
            theta_out = argv[++i];
        }
        else if ((a[0] != '-') || (strcmp(a, "-") == 0))
        {
            if (path != NULL)
            {
                usage(stderr);
                return 2;
            }
            path = a;
        }
        else
        {
            (void)fprintf(stderr, "tvid_bench: unknown or incomplete option %s\n", a);
            usage(stderr);
            return 2;
        }
    }

    FILE *f = stdin;
    if ((path != NULL) && (strcmp(path, "-") != 0))
    {
        f = fopen(path, binary ? "rb" : "r");
        if (f == NULL)
        {
            (void)fprintf(stderr, "tvid_bench: cannot open %s: %s\n", path, strerror(errno));
            return 2;
        }
    }
    double *raw = NULL;
    size_t n = 0U;
    const bool read_ok = read_input(f, binary, &raw, &n);
    if (f != stdin)
    {
        (void)fclose(f);
    }
    if (!read_ok || (n == 0U))
    {
        (void)fprintf(stderr, "tvid_bench: no samples read%s\n", read_ok ? "" : " (read error)");
        free(raw);
        return 2;
    }

    data_t d;
    (void)memset(&d, 0, sizeof d);
    d.n = n;
    d.e = (tvid_real_t *)malloc(n * sizeof(tvid_real_t));
    d.u = (tvid_real_t *)malloc(n * sizeof(tvid_real_t));
    d.ft = (tvid_real_t *)malloc(n * sizeof(tvid_real_t));
    int64_t *times[B_COUNT];
    bool ok = (d.e != NULL) && (d.u != NULL) && (d.ft != NULL);
    for (unsigned b = 0U; b < B_COUNT; b++)
    {
        times[b] = (int64_t *)malloc(reps * sizeof(int64_t));
        ok = ok && (times[b] != NULL);
    }
    if (!ok)
    {
        (void)fprintf(stderr, "tvid_bench: out of memory\n");
        return 2;
    }
    for (size_t i = 0U; i < n; i++)
    {
        d.e[i] = (tvid_real_t)raw[2U * i];
        d.u[i] = (tvid_real_t)raw[(2U * i) + 1U];
        const double t = 0.01 * (double)i;
        d.ft[i] = (tvid_real_t)((1.2 * sin((0.23 * t) + 0.3)) + (0.9 * sin((0.61 * t) - 1.1)) +
                                (0.5 * sin((1.7 * t) + 0.7)) + (0.2 * sin((4.1 * t) - 0.4)));
    }
    free(raw);

    tvid_pipeline_config_default(&g_cfg);
    if (g_cfg.n_detectors != 2U)
    {
        (void)fprintf(stderr, "tvid_bench: expected two detectors in the default config\n");
        return 2;
    }
    tvid_real_t theta_final[4];
    uint32_t rejected = 0U;
    if (!reference_run(&d, theta_final, &rejected, theta_out))
    {
        return 2;
    }

    double acc = 0.0;
    for (unsigned r = 0U; r < (warmup + reps); r++)
    {
        int64_t t[B_COUNT][2];
        acc += bench_pipeline(&d, t[B_PIPELINE]);
        acc += bench_rls(&d, t[B_RLS], TVID_RLS_FORM_CONVENTIONAL);
        acc += bench_rls(&d, t[B_RLS_UD], TVID_RLS_FORM_UD);
        acc += bench_pipeline_iv(&d, t[B_PIPELINE_IV]);
        acc += bench_d2c(&d, t[B_D2C]);
        acc += bench_detect2(&d, t[B_DETECT2]);
        if (r >= warmup)
        {
            const unsigned k = r - warmup;
            times[B_PIPELINE][k] = t[B_PIPELINE][0];
            times[B_PIPELINE_EST][k] = t[B_PIPELINE][1];
            times[B_RLS][k] = t[B_RLS][0];
            times[B_RLS_EST][k] = t[B_RLS][1];
            times[B_D2C][k] = t[B_D2C][0];
            times[B_DETECT2][k] = t[B_DETECT2][0];
            times[B_RLS_UD][k] = t[B_RLS_UD][0];
            times[B_RLS_UD_EST][k] = t[B_RLS_UD][1];
            times[B_PIPELINE_IV][k] = t[B_PIPELINE_IV][0];
            times[B_PIPELINE_IV_EST][k] = t[B_PIPELINE_IV][1];
        }
    }
    g_sink = acc;

    (void)printf("{\"type\": \"meta\", \"real\": \"%s\", \"real_size\": %u, \"samples\": %lu, "
                 "\"estimating\": %lu, \"first_estimating\": %lu, \"reps\": %u, \"warmup\": %u, "
                 "\"rejected\": %u, \"windup_holds\": %u, \"d2c_failures\": %u, "
                 "\"nk\": %u, \"lambda\": %.17g, \"p0\": %.17g, \"compiler\": \"%s\", "
                 "\"build_type\": \"%s\", \"clock\": \"CLOCK_MONOTONIC\"}\n",
                 TVID_REAL_IS_FLOAT ? "float" : "double", (unsigned)tvid_real_size(),
                 (unsigned long)d.n, (unsigned long)d.n_est, (unsigned long)d.first_est, reps, warmup,
                 (unsigned)rejected, (unsigned)g_pl.rls.windup_holds, (unsigned)g_pl.d2c_failures,
                 (unsigned)g_cfg.rls.nk, (double)g_cfg.rls.lambda, (double)g_cfg.rls.p0,
#ifdef __VERSION__
                 __VERSION__,
#else
                 "unknown",
#endif
                 TVID_BENCH_BUILD_TYPE);
    const size_t calls[B_COUNT] = {d.n, d.n - d.first_est, d.n, d.n - d.first_est, d.n_est, d.n,
                                   d.n, d.n - d.first_est, d.n, d.n - d.first_est};
    for (unsigned b = 0U; b < B_COUNT; b++)
    {
        print_result(b, times[b], reps, calls[b]);
    }
    (void)printf("{\"type\": \"theta\", \"real\": \"%s\", \"theta\": [%.17g, %.17g, %.17g, %.17g], "
                 "\"checksum\": %.17g}\n",
                 TVID_REAL_IS_FLOAT ? "float" : "double", (double)theta_final[0],
                 (double)theta_final[1], (double)theta_final[2], (double)theta_final[3], g_sink);
    for (unsigned b = 0U; b < B_COUNT; b++)
    {
        free(times[b]);
    }
    free(d.e);
    free(d.u);
    free(d.ft);
    free(d.theta);
    free(d.trace_p);
    free(d.trace_v);
    return (fflush(stdout) == 0) ? 0 : 1;
}
