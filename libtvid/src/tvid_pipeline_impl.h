/* SPDX-License-Identifier: MIT */
/* Private: the pipeline step split across two translation units, so that the uncertainty costs the
 * paper's path one test (tvid_pipeline.c steps; tvid_sigma.c adds the uncertainty and the gates). */
#ifndef TVID_PIPELINE_IMPL_H
#define TVID_PIPELINE_IMPL_H

#include "tvid/tvid_pipeline.h"

/* cfg.sigma.enabled (tvid_sigma.c), in the step after the retrieval, in place of the detectors:
 * tvid_sigma_step() into o's sigma fields, then tvid_pipeline_detect() with bit i set for each
 * detector whose gate is shut (det_gate[i] > 0 and its parameter's sigma missing or above
 * det_gate[i] |p|). Returns @p status, the estimator's of this sample. */
tvid_status_t tvid_pipeline_sigma(tvid_pipeline_t *pl, tvid_real_t u, tvid_status_t status, tvid_pipeline_output_t *o);

/* The detector bank of the step (tvid_pipeline.c): bit i of @p gated set, detector i sees the
 * sample as missing. */
void tvid_pipeline_detect(tvid_pipeline_t *pl, tvid_status_t status, tvid_pipeline_output_t *o, uint32_t gated);

#endif /* TVID_PIPELINE_IMPL_H */
