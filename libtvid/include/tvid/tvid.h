/* SPDX-License-Identifier: MIT */
/**
 * @file tvid.h
 * @brief libtvid: online identification of pilot adaptation (RLS-ARX, inverse
 * ZOH, MA/TICA detection). Include this one header to get the whole library.
 *
 * Modules, each an instance struct + init + step in the CMSIS-DSP style:
 * - tvid_rls.h      recursive least squares ARX(2,2,nk) with forgetting
 * - tvid_iv.h       closed-loop recursive instrumental variables, the bias-free companion of tvid_rls
 * - tvid_d2c.h      discrete -> continuous model, Ke Kedot zeta_nm omega_nm
 * - tvid_detect.h   MA and TICA band detectors with dwell time
 * - tvid_sigma.h    standard deviations of the parameters, the converging flag (opt-in)
 * - tvid_innov.h    adaptation detection in a reference model's innovations (no gains)
 * - tvid_pipeline.h the per-sample chain of the three
 * - tvid_can.h      CAN frame codec of the bus protocol (protocol/tvid.dbc)
 * - tvid_node.h     the support computer's bus node: receive policy, pipeline, output bursts
 *
 * Fixed memory, no heap, no OS calls, no global state: every instance is
 * caller-owned and sized by the compile-time maxima in tvid_common.h.
 */
#ifndef TVID_H
#define TVID_H

#include "tvid_can.h"
#include "tvid_common.h"
#include "tvid_d2c.h"
#include "tvid_detect.h"
#include "tvid_innov.h"
#include "tvid_iv.h"
#include "tvid_node.h"
#include "tvid_pipeline.h"
#include "tvid_rls.h"
#include "tvid_sigma.h"

#define TVID_VERSION_MAJOR 0
#define TVID_VERSION_MINOR 1
#define TVID_VERSION_PATCH 0

#endif /* TVID_H */
