/* SPDX-License-Identifier: MIT */
/* Private: the pipeline step split across two translation units, so that the uncertainty costs the
 * paper's path one test and no stack frame (tvid_pipeline.c dispatches; tvid_sigma.c wraps). */
#ifndef TVID_PIPELINE_IMPL_H
#define TVID_PIPELINE_IMPL_H

#include "tvid/tvid_pipeline.h"

/* One step without the uncertainty (tvid_pipeline.c): every field of o, the sigma ones zeroed. */
tvid_status_t tvid_pipeline_step_core(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                      bool has_ft, tvid_pipeline_output_t *o);

/* cfg.sigma.enabled (tvid_sigma.c): tvid_pipeline_step_core(), then tvid_sigma_step(). */
tvid_status_t tvid_pipeline_step_sigma(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                       bool has_ft, tvid_pipeline_output_t *o);

#endif /* TVID_PIPELINE_IMPL_H */
