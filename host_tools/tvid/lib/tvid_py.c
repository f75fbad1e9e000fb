/* SPDX-License-Identifier: MIT */
/* The Python binding's own helpers (tvid_py.h says what and why). */
#include "tvid_py.h"

#include <math.h>
#include <string.h>

static uint8_t detection_flags(const tvid_detection_t *d)
{
    return (uint8_t)((d->band_valid ? TVID_RUN_BAND_VALID : 0u) | (d->raw ? TVID_RUN_RAW : 0u) |
                     (d->confirmed ? TVID_RUN_CONFIRMED : 0u) | (d->confirmed_now ? TVID_RUN_CONFIRMED_NOW : 0u));
}

int tvid_py_detect(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n, double *centre,
                   uint8_t *flags)
{
    tvid_detection_t d;
    for (size_t i = 0; i < n; i++) {
        tvid_detector_step(det, (tvid_real_t)p[i], valid[i] != 0, &d);
        centre[i] = (double)d.centre;
        flags[i] = detection_flags(&d);
    }
    return 0;
}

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

int tvid_py_detect_stats(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n, uint8_t *flags,
                         double *scale, double *g_up, double *g_down, uint32_t *chg_up, uint32_t *chg_down)
{
    tvid_detection_t d;
    for (size_t i = 0; i < n; i++) {
        if (scale != NULL) {
            tvid_real_t s = 0;
            scale[i] = (tvid_detector_scale(det, &s) == TVID_OK) ? (double)s : NAN;
        }
        tvid_detector_step(det, (tvid_real_t)p[i], valid[i] != 0, &d);
        flags[i] = detection_flags(&d);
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

void tvid_py_gate_mask(tvid_param_t param, double gate, const double *const value[TVID_PARAM_COUNT],
                       const double *const sigma[TVID_PARAM_COUNT], size_t n, uint8_t *open)
{
    tvid_d2c_t d;
    memset(&d, 0, sizeof d);
    for (size_t i = 0; i < n; i++) {
        tvid_real_t v[TVID_PARAM_COUNT] = {0, 0, 0, 0};
        tvid_real_t s[TVID_PARAM_COUNT] = {0, 0, 0, 0};
        uint8_t valid = 0;
        for (uint32_t j = 0; j < TVID_PARAM_COUNT; j++) {
            if (value[j] != NULL) {
                v[j] = (tvid_real_t)value[j][i];
            }
            if ((sigma[j] != NULL) && !isnan(sigma[j][i])) {
                s[j] = (tvid_real_t)sigma[j][i];
                valid |= (uint8_t)(1u << j);
            }
        }
        d.ke = v[TVID_PARAM_KE];
        d.kedot = v[TVID_PARAM_KEDOT];
        d.zeta = v[TVID_PARAM_ZETA];
        d.omega = v[TVID_PARAM_OMEGA];
        open[i] = tvid_sigma_gate_open(param, (tvid_real_t)gate, &d, s, valid) ? 1u : 0u;
    }
}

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

size_t tvid_py_node_drain(tvid_py_node_t *pn, tvid_can_frame_t *dst, size_t max)
{
    const size_t n = (pn->n_out < max) ? pn->n_out : max;
    memcpy(dst, pn->out, n * sizeof *dst);
    memmove(pn->out, pn->out + n, (pn->n_out - n) * sizeof *dst);
    pn->n_out -= n;
    return n;
}

void tvid_py_innov_run(tvid_innov_t *inn, const double *e, const double *u, size_t n, double *stat, uint8_t *dir,
                       int8_t *status, uint8_t *flags)
{
    tvid_innov_output_t o;
    for (size_t i = 0; i < n; i++) {
        status[i] = (int8_t)tvid_innov_step(inn, (tvid_real_t)e[i], (tvid_real_t)u[i], &o);
        stat[i] = (double)o.stat;
        dir[i] = (uint8_t)o.dir;
        flags[i] = (uint8_t)((o.valid ? TVID_PY_INNOV_VALID : 0u) | (o.raw ? TVID_PY_INNOV_RAW : 0u) |
                             (o.detected ? TVID_PY_INNOV_DETECTED : 0u));
    }
}
