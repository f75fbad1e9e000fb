/* SPDX-License-Identifier: MIT */
/* Private: the pipeline's innovation stage (tvid_pipeline.h, "Innovation detector" and
 * "Verdict"), kept in its own translation unit beside the paper's chain: its configuration
 * rules, its state's lifecycle and its readers. tvid_pipeline.c calls these; the step itself
 * calls tvid_innov_step() directly. */
#ifndef TVID_PIPELINE_INNOV_H
#define TVID_PIPELINE_INNOV_H

#include "tvid/tvid_pipeline.h"

#if TVID_WITH_INNOV
/* The stage's part of tvid_pipeline_init()'s validation: the innovation detector (built,
 * valid, an input limit no lower than the estimator's) and retrieve_every. */
bool tvid_pipeline_innov_config_ok(const tvid_pipeline_config_t *cfg);

/* init (after pl->cfg is set) and reset: the innovation detector's, when enabled */
void tvid_pipeline_innov_init(tvid_pipeline_t *pl);
void tvid_pipeline_innov_reset(tvid_pipeline_t *pl);

/* tvid_pipeline_flush()'s part: the reference's delay line emptied, when enabled */
void tvid_pipeline_innov_flush(tvid_pipeline_t *pl);

/* tvid_pipeline_check()'s part: the detector's own invariants and its lock-step with the
 * estimator (TVID_OK when not enabled) */
tvid_status_t tvid_pipeline_innov_check(const tvid_pipeline_t *pl);
#endif

#endif /* TVID_PIPELINE_INNOV_H */
