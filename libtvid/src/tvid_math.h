/* SPDX-License-Identifier: MIT */
/* Private, the leaf of libtvid (every module may include it; it includes only tvid_common.h):
 * the libm functions of the selected precision, and small helpers. */
#ifndef TVID_MATH_H
#define TVID_MATH_H

#include <math.h>

#include "tvid/tvid_common.h"

#if TVID_REAL_FLOAT
#define TVID_LOG(x) logf(x)
#define TVID_SQRT(x) sqrtf(x)
#define TVID_LOG1P(x) log1pf(x)
#define TVID_FABS(x) fabsf(x)
#define TVID_FMA(x, y, z) fmaf((x), (y), (z))
#define TVID_EPS 1.1920929e-07F
#else
#define TVID_LOG(x) log(x)
#define TVID_SQRT(x) sqrt(x)
#define TVID_LOG1P(x) log1p(x)
#define TVID_FABS(x) fabs(x)
#define TVID_FMA(x, y, z) fma((x), (y), (z))
#define TVID_EPS 2.220446049250313e-16
#endif

/* A real constant of the selected precision. A cast rather than token pasting (x##F, MISRA
 * advisory rule 20.10); the compiler folds it. Every literal in libtvid converts to the same
 * float through double as written with an F suffix (checked by tools/misra/literals.py). */
#define TVID_R(x) ((tvid_real_t)(x))

/* The ring-buffer index of libtvid, its one wrap: slot index @p i of a ring of @p len slots
 * that has run past the end by less than one turn (head + 1, head + offset, head + len - lag:
 * i < 2 len) brought back into 0 .. len - 1. Every ring (the RLS and IV delay lines, the
 * pipeline's ft line, the detectors' windows) advances and looks back through it. */
static inline uint32_t tvid_ring_wrap(uint32_t i, uint32_t len)
{
    uint32_t j = i;
    if (j >= len)
    {
        j -= len;
    }
    return j;
}

/* isfinite() is a macro on every C99 libm; wrap it so call sites read as bool. */
static inline bool tvid_finite(tvid_real_t x)
{
    return isfinite(x) != 0;
}

#endif /* TVID_MATH_H */
