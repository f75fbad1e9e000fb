/* SPDX-License-Identifier: MIT */
/* Shared by the libFuzzer harnesses: a byte reader over the fuzzer's input and the assertion
 * that ends the run (abort: libFuzzer saves the input as a crash artefact). */
#ifndef TVID_FUZZ_COMMON_H
#define TVID_FUZZ_COMMON_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tvid/tvid_common.h"

#define FUZZ_ASSERT(cond)                                                                          \
    do                                                                                             \
    {                                                                                              \
        if (!(cond))                                                                               \
        {                                                                                          \
            (void)fprintf(stderr, "%s:%d: invariant violated: %s\n", __FILE__, __LINE__, #cond);  \
            abort();                                                                               \
        }                                                                                          \
    } while (0)

typedef struct
{
    const uint8_t *p;
    size_t n;
} fuzz_in_t;

static inline bool fuzz_more(const fuzz_in_t *in)
{
    return in->n > 0U;
}

/* Next byte, 0 once the input is exhausted. */
static inline uint8_t fuzz_u8(fuzz_in_t *in)
{
    uint8_t b = 0U;
    if (in->n > 0U)
    {
        b = in->p[0];
        in->p++;
        in->n--;
    }
    return b;
}

static inline uint32_t fuzz_u32(fuzz_in_t *in)
{
    uint32_t v = 0U;
    for (int i = 0; i < 4; i++)
    {
        v = (v << 8) | fuzz_u8(in);
    }
    return v;
}

static inline float fuzz_f32_bits(fuzz_in_t *in)
{
    const uint32_t b = fuzz_u32(in);
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

static inline double fuzz_f64_bits(fuzz_in_t *in)
{
    const uint64_t hi = fuzz_u32(in);
    const uint64_t b = (hi << 32) | fuzz_u32(in);
    double d;
    memcpy(&d, &b, sizeof d);
    return d;
}

/* A real of the library's precision: any bit pattern (selector 0), a small signed value
 * in steps of 1/64 (1), a value of the decade selected by the next byte (2), or a special (3). */
static inline tvid_real_t fuzz_real(fuzz_in_t *in)
{
    const uint8_t sel = fuzz_u8(in);
    tvid_real_t x;
    switch (sel & 3U)
    {
    case 0U:
#if TVID_REAL_FLOAT
        x = fuzz_f32_bits(in);
#else
        x = (tvid_real_t)fuzz_f64_bits(in);
#endif
        break;
    case 1U:
        x = (tvid_real_t)((double)(int8_t)fuzz_u8(in) / 64.0);
        break;
    case 2U:
    {
        const int e = (int)(int8_t)fuzz_u8(in);
        const double m = (double)(int16_t)((uint16_t)((uint16_t)fuzz_u8(in) << 8) | fuzz_u8(in)) / 32768.0;
        x = (tvid_real_t)(m * pow(10.0, (double)(e % 40)));
        break;
    }
    default:
    {
        static const double specials[8] = {0.0, -0.0, 1.0, -1.0, 1e-30, 1e30, INFINITY, NAN};
        x = (tvid_real_t)specials[(sel >> 2) & 7U];
        break;
    }
    }
    return x;
}

static inline bool real_is_zero(tvid_real_t x)
{
    return !((x < (tvid_real_t)0) || (x > (tvid_real_t)0));
}

#endif
