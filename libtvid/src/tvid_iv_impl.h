/* SPDX-License-Identifier: MIT */
/* Private: the IV step for a caller that has validated the sample itself (tvid_pipeline.c:
 * tvid_rls accepted e and u, and ft passed the RLS input limit, which is <= the IV's). */
#ifndef TVID_IV_IMPL_H
#define TVID_IV_IMPL_H

#include "tvid/tvid_iv.h"

/* tvid_iv_step() of an accepted sample, without its input checks and its output copy: e, u, ft
 * finite and within cfg.input_limit (the caller's guarantee), @p iv, @p fallback and @p event not
 * null (a non-finite fallback entry: theta0 is used in the IV's state, as in tvid_iv_step()).
 * Stores the event in @p event and iv->last_event, and returns the estimate to retrieve from:
 * on UPDATED iv->theta (iv->aux where the hold option holds it), on any other event @p fallback. */
const tvid_real_t *tvid_iv_step_valid(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                      const tvid_real_t fallback[TVID_IV_NPARAM], tvid_iv_event_t *event);

#endif /* TVID_IV_IMPL_H */
