/* SPDX-License-Identifier: MIT */
/* Private: the UD (Bierman) form of the RLS covariance update (tvid_rls.h explains it), kept
 * in its own translation unit: an image that runs the paper's conventional form needs it only
 * for the dispatch, and it is compiled without the 4x4 loop peeling of tvid_rls.c. */
#ifndef TVID_RLS_UD_H
#define TVID_RLS_UD_H

#include "tvid/tvid_rls.h"

#include "tvid_math.h"

/* e(k - lag) from the ring; lag <= nk + 1 < TVID_RLS_DELAY_LEN (tvid_rls.c, tvid_rls_ud.c). e_head points
 * at the slot that e(k) was just written to. */
static inline tvid_real_t tvid_rls_delayed_e(const tvid_rls_t *rls, uint32_t lag)
{
    return rls->e_line[tvid_ring_wrap((rls->e_head + TVID_RLS_DELAY_LEN) - lag, TVID_RLS_DELAY_LEN)];
}

/* One Bierman update of U, D and theta from the current delay line and u(k); false when it
 * was not committed (result not finite, or a floored D above the cap: ud_skips counted). */
bool tvid_rls_ud_update(tvid_rls_t *rls, tvid_real_t u);

/* The UD invariants of tvid_rls_check(): theta and the factors finite, zeros below the
 * diagonal, D_j >= TVID_RLS_UD_D_MIN, trace(U D U') within the cap. */
bool tvid_rls_ud_factors_ok(const tvid_rls_t *rls);

#endif /* TVID_RLS_UD_H */
