/* SPDX-License-Identifier: MIT */
/*
 * tvid_test.h - a deliberately tiny test harness for the libtvid C tests.
 *
 * Why self-written: the library targets bare-metal builds, and its tests must
 * build anywhere the library does with nothing but a C99 compiler and libm.
 *
 * Every CHECK prints file:line, the failing expression and the values involved,
 * and counts the failure; TT_RUN() runs one test function and reports its
 * wall time; TT_MAIN_END() returns nonzero from main() when anything failed.
 * Printing stops after TT_MAX_PRINTED failures (counting goes on), so a check
 * that fails inside a 10^7-sample loop cannot flood the ctest log.
 */
#ifndef TVID_TEST_H
#define TVID_TEST_H

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "tvid/tvid.h"

#define TT_MAX_PRINTED 60L

static long tt_failures = 0L;
static long tt_checks = 0L;

/* Machine epsilon of the real type the library under test was built with. */
#if TVID_REAL_FLOAT
#define TT_EPS ((double)FLT_EPSILON)
#define TT_PREC "f32"
#else
#define TT_EPS DBL_EPSILON
#define TT_PREC "f64"
#endif

/* Pick a tolerance by precision: TT_TOL(double_build, float_build). */
#if TVID_REAL_FLOAT
#define TT_TOL(d, f) (f)
#else
#define TT_TOL(d, f) (d)
#endif

static inline int tt_report(const char *file, int line)
{
    tt_failures++;
    if (tt_failures <= TT_MAX_PRINTED)
    {
        (void)fprintf(stdout, "%s:%d: FAILED ", file, line);
        return 1;
    }
    if (tt_failures == TT_MAX_PRINTED + 1L)
    {
        (void)fprintf(stdout, "... further failures are counted, not printed\n");
    }
    return 0;
}

/* A boolean condition. */
#define CHECK(cond)                                                                                \
    do                                                                                             \
    {                                                                                              \
        tt_checks++;                                                                               \
        if (!(cond) && tt_report(__FILE__, __LINE__))                                              \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK(%s)\n", #cond);                                           \
        }                                                                                          \
    } while (0)

/* A boolean condition with a printf-style explanation of the context. */
#define CHECK_MSG(cond, ...)                                                                       \
    do                                                                                             \
    {                                                                                              \
        tt_checks++;                                                                               \
        if (!(cond) && tt_report(__FILE__, __LINE__))                                              \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK(%s): ", #cond);                                           \
            (void)fprintf(stdout, __VA_ARGS__);                                                    \
            (void)fprintf(stdout, "\n");                                                           \
        }                                                                                          \
    } while (0)

/* Integer equality (any integer or enum type, printed as long long). */
#define CHECK_EQ_INT(a, b)                                                                         \
    do                                                                                             \
    {                                                                                              \
        const long long tt_a = (long long)(a);                                                     \
        const long long tt_b = (long long)(b);                                                     \
        tt_checks++;                                                                               \
        if ((tt_a != tt_b) && tt_report(__FILE__, __LINE__))                                       \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK_EQ_INT(%s, %s): %lld != %lld\n", #a, #b, tt_a, tt_b);    \
        }                                                                                          \
    } while (0)

/* Status equality, printed with the library's names. */
#define CHECK_STATUS(a, b)                                                                         \
    do                                                                                             \
    {                                                                                              \
        const tvid_status_t tt_a = (a);                                                            \
        const tvid_status_t tt_b = (b);                                                            \
        tt_checks++;                                                                               \
        if ((tt_a != tt_b) && tt_report(__FILE__, __LINE__))                                       \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK_STATUS(%s, %s): %d (%s) != %d (%s)\n", #a, #b, (int)tt_a, \
                          tvid_status_name(tt_a), (int)tt_b, tvid_status_name(tt_b));              \
        }                                                                                          \
    } while (0)

/* |a - b| <= tol (absolute). NaN never passes. */
#define CHECK_NEAR(a, b, tol)                                                                      \
    do                                                                                             \
    {                                                                                              \
        const double tt_a = (double)(a);                                                           \
        const double tt_b = (double)(b);                                                           \
        const double tt_t = (double)(tol);                                                         \
        tt_checks++;                                                                               \
        if (!(fabs(tt_a - tt_b) <= tt_t) && tt_report(__FILE__, __LINE__))                        \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK_NEAR(%s, %s, %s): %.17g vs %.17g, |diff| %.3g > %.3g\n", \
                          #a, #b, #tol, tt_a, tt_b, fabs(tt_a - tt_b), tt_t);                      \
        }                                                                                          \
    } while (0)

/* |a - b| <= rel |b| (relative to the reference b). NaN never passes. */
#define CHECK_REL(a, b, rel)                                                                       \
    do                                                                                             \
    {                                                                                              \
        const double tt_a = (double)(a);                                                           \
        const double tt_b = (double)(b);                                                           \
        const double tt_r = (double)(rel);                                                         \
        tt_checks++;                                                                               \
        if (!(fabs(tt_a - tt_b) <= (tt_r * fabs(tt_b))) && tt_report(__FILE__, __LINE__))         \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK_REL(%s, %s, %s): %.17g vs %.17g, rel %.3g > %.3g\n", #a, \
                          #b, #rel, tt_a, tt_b, fabs(tt_a - tt_b) / fabs(tt_b), tt_r);             \
        }                                                                                          \
    } while (0)

/* Bitwise equality of two objects (state untouched, bit-identical). */
#define CHECK_BYTES_EQ(pa, pb, n)                                                                  \
    do                                                                                             \
    {                                                                                              \
        tt_checks++;                                                                               \
        if ((memcmp((pa), (pb), (n)) != 0) && tt_report(__FILE__, __LINE__))                       \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK_BYTES_EQ(%s, %s, %s): objects differ\n", #pa, #pb, #n);  \
        }                                                                                          \
    } while (0)

/* The IEEE-754 bit pattern of a float and back (memcpy: no aliasing questions). */
static inline uint32_t tt_bits_of_f32(float f)
{
    uint32_t b;
    (void)memcpy(&b, &f, sizeof b);
    return b;
}

static inline float tt_f32_of_bits(uint32_t b)
{
    float f;
    (void)memcpy(&f, &b, sizeof f);
    return f;
}

static inline double tt_seconds(void)
{
    return (double)clock() / (double)CLOCKS_PER_SEC;
}

/* Table-driven validation tests: append to @p table (an array of @p type) a copy of @p base
 * with @p expr applied through the pointer c, and its description @p text to @p why; @p n
 * counts the entries. A full table is a failed check, never a write past its end. */
#define TT_BAD_CONFIG(type, table, why, n, base, expr, text)                                     \
    do                                                                                             \
    {                                                                                              \
        CHECK_MSG((size_t)(n) < (sizeof(table) / sizeof((table)[0])), "table full at %s", (text)); \
        if ((size_t)(n) < (sizeof(table) / sizeof((table)[0])))                                    \
        {                                                                                          \
            (table)[n] = (base);                                                                   \
            type *const c = &(table)[n];                                                           \
            expr;                                                                                  \
            (why)[n] = (text);                                                                     \
            (n)++;                                                                                 \
        }                                                                                          \
    } while (0)

/* Run one test function, print its name, failures and CPU time. */
#define TT_RUN(fn)                                                                                 \
    do                                                                                             \
    {                                                                                              \
        const long tt_before = tt_failures;                                                        \
        const double tt_t0 = tt_seconds();                                                         \
        fn();                                                                                      \
        (void)printf("[%s] %-40s %s (%.2f s)\n", TT_PREC, #fn,                                     \
                     (tt_failures == tt_before) ? "ok" : "FAILED", tt_seconds() - tt_t0);          \
        (void)fflush(stdout);                                                                      \
    } while (0)

#define TT_MAIN_END()                                                                              \
    do                                                                                             \
    {                                                                                              \
        (void)printf("[%s] %ld checks, %ld failures\n", TT_PREC, tt_checks, tt_failures);          \
        return (tt_failures == 0L) ? 0 : 1;                                                        \
    } while (0)

/* Deterministic pseudo-random numbers (64-bit LCG, Knuth's MMIX constants). */
typedef struct
{
    unsigned long long s;
} tt_rng_t;

static inline unsigned long long tt_rng_next(tt_rng_t *r)
{
    r->s = (r->s * 6364136223846793005ULL) + 1442695040888963407ULL;
    return r->s;
}

/* Uniform in [0, 1), 53 random bits from the high part of the state. */
static inline double tt_rng_uniform(tt_rng_t *r)
{
    return (double)(tt_rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

/* Uniform in [lo, hi). */
static inline double tt_rng_range(tt_rng_t *r, double lo, double hi)
{
    return lo + ((hi - lo) * tt_rng_uniform(r));
}

/* Zero-mean, unit-variance white noise (uniform, scaled). */
static inline double tt_rng_white(tt_rng_t *r)
{
    return (tt_rng_uniform(r) - 0.5) * 3.4641016151377544;
}

#endif /* TVID_TEST_H */
