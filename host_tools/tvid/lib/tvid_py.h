/* SPDX-License-Identifier: MIT */
/*
 * tvid_py.h - helpers of the Python binding only (compiled into the cffi modules by _build.py,
 * declared to cffi in _cdef.h). Not libtvid: they exist for numpy, not for firmware. The
 * pipeline's batch form is libtvid's own tvid_pipeline_run() (tvid_pipeline.h); what stays
 * here are loops over a stored trace for the tuner and the bus node's output buffer.
 *
 * Arrays are double (numpy's), converted to tvid_real_t per sample as a C cast. Detector flag
 * bits are tvid_pipeline.h's TVID_RUN_BAND_VALID, TVID_RUN_RAW, TVID_RUN_CONFIRMED and
 * TVID_RUN_CONFIRMED_NOW.
 */
#ifndef TVID_PY_H
#define TVID_PY_H

#include "tvid/tvid.h"

/* One detector over a stored trace: per sample the centre and the flags. */
int tvid_py_detect(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n, double *centre,
                   uint8_t *flags);

/* tvid_py_detect's outcome alone: samples are fed until the first confirmation, which the
 * detector latches (onset, confirmation), or the end. Returns the number of samples fed. */
size_t tvid_py_detect_first(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n);

/* The tuner's fast path (tvid.experiment.tune): the detector's own decision statistics per
 * sample, so that numpy only compares them with thresholds and never recomputes them in another
 * order (or with another rounding). flags as tvid_py_detect's; scale[i]: the spread s that the
 * step of sample i decided with (tvid_detector_scale before the step, NaN where it has none);
 * g_up[i], g_down[i]: the CUSUM sums after the step, chg_up[i], chg_down[i]: their change-time
 * estimates (the sample after each was last zero), as cusum_update() gives them. Any output but
 * flags may be NULL. */
int tvid_py_detect_stats(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n, uint8_t *flags,
                         double *scale, double *g_up, double *g_down, uint32_t *chg_up, uint32_t *chg_down);

/* The gate rule (tvid_sigma_gate_open) over stored traces: open[i] = 1 where a detector on
 * param with this gate sees sample i. value[j], sigma[j] (j = tvid_param_t Ke Kedot zeta
 * omega): per-sample arrays or NULL (the rule then never reads them); a sigma is valid where
 * it is not NaN. Values are cast to tvid_real_t first, as the pipeline holds them. */
void tvid_py_gate_mask(tvid_param_t param, double gate, const double *const value[TVID_PARAM_COUNT],
                       const double *const sigma[TVID_PARAM_COUNT], size_t n, uint8_t *open);

/* The bus node for Python: the emit callback appends to a fixed-size out-buffer that Python
 * reads (out[0 .. n_out)) and empties (n_out = 0, or tvid_py_node_drain); frames that do not
 * fit are counted in dropped, never written past the buffer. */
#define TVID_PY_NODE_OUT_MAX 4096
typedef struct
{
    tvid_node_t node;
    tvid_can_frame_t out[TVID_PY_NODE_OUT_MAX];
    size_t n_out;
    uint64_t dropped;
    uint64_t emits;
} tvid_py_node_t;

void tvid_py_node_emit(void *ctx, const tvid_can_frame_t *frames, size_t n);
tvid_status_t tvid_py_node_init(tvid_py_node_t *pn, const tvid_node_config_t *cfg);
/* n frames with their receive times, in order; @return the frames now in the out-buffer. */
size_t tvid_py_node_rx(tvid_py_node_t *pn, const tvid_can_frame_t *frames, const uint64_t *t_us, size_t n);
size_t tvid_py_node_finish(tvid_py_node_t *pn);
/* Move up to max frames from the front of the out-buffer to dst; @return how many. */
size_t tvid_py_node_drain(tvid_py_node_t *pn, tvid_can_frame_t *dst, size_t max);

/* The innovation detector (tvid_innov.h) over stored e, u: per sample its statistic T, the
 * direction that gave it, the step's status and the flags below (nothing written past n). */
#define TVID_PY_INNOV_VALID 1u
#define TVID_PY_INNOV_RAW 2u
#define TVID_PY_INNOV_DETECTED 4u
void tvid_py_innov_run(tvid_innov_t *inn, const double *e, const double *u, size_t n, double *stat, uint8_t *dir,
                       int8_t *status, uint8_t *flags);

#endif /* TVID_PY_H */
