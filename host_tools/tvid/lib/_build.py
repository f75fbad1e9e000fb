# SPDX-License-Identifier: MIT
"""cffi (API mode) builders: libtvid in double and in float.

Used by setup.py through ``cffi_modules``; the C sources are compiled straight
into the extension modules, so the Python package needs no installed libtvid.
"""
from pathlib import Path

import cffi

import os

HERE = Path(__file__).resolve().parent
SETUP_DIR = HERE.parents[1]      # setuptools wants sources relative to setup.py
LIBTVID = SETUP_DIR.parent / "libtvid"


def _rel(path: Path) -> str:
    return os.path.relpath(path, SETUP_DIR)


SOURCES = sorted(_rel(p) for p in (LIBTVID / "src").glob("*.c"))

# The batch loop lives here, not in libtvid: it exists for numpy, not for firmware.
_BATCH_LOOP = r"""
#include <math.h>
#include <string.h>
#include "tvid/tvid.h"
int tvid_py_run(tvid_pipeline_t *pl, const double *e, const double *u, const double *ft, size_t n,
                double *theta, double *params, uint8_t *valid, int8_t *status,
                double *det_centre, uint8_t *det_flags, uint8_t *iv_event,
                double *sigma, uint8_t *sig_flags)
{
    const size_t nd = pl->cfg.n_detectors;
    tvid_pipeline_output_t o;
    for (size_t i = 0; i < n; i++) {
        const tvid_status_t s = (ft == NULL)
            ? tvid_pipeline_step(pl, (tvid_real_t)e[i], (tvid_real_t)u[i], &o)
            : tvid_pipeline_step_ft(pl, (tvid_real_t)e[i], (tvid_real_t)u[i], (tvid_real_t)ft[i], &o);
        status[i] = (int8_t)s;
        for (size_t j = 0; j < 4; j++) theta[4 * i + j] = (double)o.theta[j];
        const tvid_real_t v[8] = {o.params.a1c, o.params.a2c, o.params.b0c, o.params.b1c,
                                  o.params.ke, o.params.kedot, o.params.zeta, o.params.omega};
        for (size_t j = 0; j < 8; j++) params[8 * i + j] = (double)v[j];
        valid[i] = o.params.valid;
        iv_event[i] = (uint8_t)o.iv_event;
        for (size_t j = 0; j < 4; j++) sigma[4 * i + j] = (double)o.sigma[j];
        sig_flags[i] = (uint8_t)(o.sigma_valid | (o.converging ? 0x80u : 0u));
        for (size_t j = 0; j < nd; j++) {
            const tvid_detection_t *d = &o.det[j];
            det_centre[nd * i + j] = (double)d->centre;
            det_flags[nd * i + j] = (uint8_t)((d->band_valid ? 1u : 0u) | (d->raw ? 2u : 0u) |
                                              (d->confirmed ? 4u : 0u));
        }
    }
    return 0;
}

int tvid_py_detect(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n,
                   double *centre, uint8_t *flags)
{
    tvid_detection_t d;
    for (size_t i = 0; i < n; i++) {
        tvid_detector_step(det, (tvid_real_t)p[i], valid[i] != 0, &d);
        centre[i] = (double)d.centre;
        flags[i] = (uint8_t)((d.band_valid ? 1u : 0u) | (d.raw ? 2u : 0u) | (d.confirmed ? 4u : 0u));
    }
    return 0;
}

/* tvid_py_detect's outcome alone: samples are fed until the first confirmation, which the
 * detector latches (onset, confirmation), or the end. Returns the number of samples fed. */
size_t tvid_py_detect_first(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n)
{
    tvid_detection_t d;
    for (size_t i = 0; i < n; i++) {
        tvid_detector_step(det, (tvid_real_t)p[i], valid[i] != 0, &d);
        if (d.confirmed) {
            return i + 1u;
        }
    }
    return n;
}

/* The tuner's fast path (tvid.experiment.tune): the detector's own decision statistics per
 * sample, so that numpy only compares them with thresholds and never recomputes them in another
 * order (or with another rounding). flags as tvid_py_detect's (1 band_valid, 2 raw); scale[i]:
 * the spread s that the step of sample i decided with (tvid_detector_scale before the step, NaN
 * where it has none); g_up[i], g_down[i]: the CUSUM sums after the step, chg_up[i], chg_down[i]:
 * their change-time estimates (the sample after each was last zero), as cusum_update() gives
 * them. Any output but flags may be NULL. */
int tvid_py_detect_stats(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n,
                         uint8_t *flags, double *scale, double *g_up, double *g_down,
                         uint32_t *chg_up, uint32_t *chg_down)
{
    tvid_detection_t d;
    for (size_t i = 0; i < n; i++) {
        if (scale != NULL) {
            tvid_real_t s = 0;
            scale[i] = (tvid_detector_scale(det, &s) == TVID_OK) ? (double)s : NAN;
        }
        tvid_detector_step(det, (tvid_real_t)p[i], valid[i] != 0, &d);
        flags[i] = (uint8_t)((d.band_valid ? 1u : 0u) | (d.raw ? 2u : 0u) | (d.confirmed ? 4u : 0u));
        if (g_up != NULL) {
            g_up[i] = (double)det->g_up;
        }
        if (g_down != NULL) {
            g_down[i] = (double)det->g_down;
        }
        if (chg_up != NULL) {
            chg_up[i] = det->zero_up + 1u;
        }
        if (chg_down != NULL) {
            chg_down[i] = det->zero_down + 1u;
        }
    }
    return 0;
}

/* The bus node for Python: the emit callback appends to a fixed-size out-buffer that Python
 * reads (out[0 .. n_out)) and empties (n_out = 0, or tvid_py_node_drain); frames that do not
 * fit are counted in dropped, never written past the buffer. */
#define TVID_PY_NODE_OUT_MAX 4096
typedef struct {
    tvid_node_t node;
    tvid_can_frame_t out[TVID_PY_NODE_OUT_MAX];
    size_t n_out;
    uint64_t dropped;
    uint64_t emits;
} tvid_py_node_t;

void tvid_py_node_emit(void *ctx, const tvid_can_frame_t *frames, size_t n)
{
    tvid_py_node_t *pn = (tvid_py_node_t *)ctx;
    pn->emits++;
    for (size_t i = 0; i < n; i++) {
        if (pn->n_out < TVID_PY_NODE_OUT_MAX) {
            pn->out[pn->n_out++] = frames[i];
        } else {
            pn->dropped++;
        }
    }
}

tvid_status_t tvid_py_node_init(tvid_py_node_t *pn, const tvid_node_config_t *cfg)
{
    if (pn == NULL) {
        return TVID_ERR_ARGUMENT;
    }
    pn->n_out = 0;
    pn->dropped = 0;
    pn->emits = 0;
    return tvid_node_init(&pn->node, cfg, tvid_py_node_emit, pn);
}

/* n frames with their receive times, in order; @return the frames now in the out-buffer. */
size_t tvid_py_node_rx(tvid_py_node_t *pn, const tvid_can_frame_t *frames, const uint64_t *t_us, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        tvid_node_rx(&pn->node, &frames[i], t_us[i]);
    }
    return pn->n_out;
}

size_t tvid_py_node_finish(tvid_py_node_t *pn)
{
    tvid_node_finish(&pn->node);
    return pn->n_out;
}

/* Move up to max frames from the front of the out-buffer to dst; @return how many. */
size_t tvid_py_node_drain(tvid_py_node_t *pn, tvid_can_frame_t *dst, size_t max)
{
    const size_t n = (pn->n_out < max) ? pn->n_out : max;
    memcpy(dst, pn->out, n * sizeof *dst);
    memmove(pn->out, pn->out + n, (pn->n_out - n) * sizeof *dst);
    pn->n_out -= n;
    return n;
}
"""


def _libtvid(module, use_float):
    ffi = cffi.FFI()
    ffi.cdef((HERE / "_cdef.h").read_text())
    ffi.set_source(
        module,
        _BATCH_LOOP,
        sources=SOURCES,
        include_dirs=[str(LIBTVID / "include")],
        define_macros=[("TVID_REAL_FLOAT", "1" if use_float else "0")],
        extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra"],
        libraries=["m"],
    )
    return ffi


ffi_f64 = _libtvid("tvid.lib._libtvid_f64", use_float=False)
ffi_f32 = _libtvid("tvid.lib._libtvid_f32", use_float=True)
