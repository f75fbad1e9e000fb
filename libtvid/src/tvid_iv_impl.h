/* SPDX-License-Identifier: MIT */
/* Private: the IV step for a caller that has validated the sample itself (tvid_pipeline.c:
 * tvid_rls accepted e and u, and ft passed the RLS input limit, which is <= the IV's). */
#ifndef TVID_IV_IMPL_H
#define TVID_IV_IMPL_H

#include "tvid/tvid_iv.h"

/* tvid_iv_step() of an accepted sample, without its input checks and its output: e, u, ft
 * finite and within cfg.input_limit (the caller's guarantee), @p iv and @p fallback not null
 * (a non-finite fallback entry: theta0 is used, as in tvid_iv_step()). Returns the event, also
 * kept in iv->last_event; the estimate is iv->theta on UPDATED, the fallback otherwise. */
tvid_iv_event_t tvid_iv_step_valid(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                   const tvid_real_t fallback[TVID_IV_NPARAM]);

#endif /* TVID_IV_IMPL_H */
