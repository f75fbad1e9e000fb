/* SPDX-License-Identifier: MIT */
/* Private: the pipeline step split across two translation units, so that the uncertainty costs the
 * paper's path one test (tvid_pipeline.c steps; tvid_sigma.c adds the uncertainty and the gates). */
#ifndef TVID_PIPELINE_IMPL_H
#define TVID_PIPELINE_IMPL_H

#include "tvid/tvid_pipeline.h"

/* cfg.sigma.enabled (tvid_sigma.c), in the step after the retrieval and before the detectors,
 * with the estimator's @p status of this sample (the stick u(k) is read back from the
 * estimator: rls.u_prev[0] once accepted): the uncertainty into o's sigma fields. Returns
 * bit i set for each detector whose gate is shut (det_gate[i] > 0 and its parameter's sigma
 * missing or above det_gate[i] |p|): it is to see this sample as missing. */
uint32_t tvid_pipeline_sigma(tvid_pipeline_t *pl, tvid_status_t status, tvid_pipeline_output_t *o);

#endif /* TVID_PIPELINE_IMPL_H */
