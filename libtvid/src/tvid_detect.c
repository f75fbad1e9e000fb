/* SPDX-License-Identifier: MIT */
/* The detectors' configuration, reset, centre and check, and the step of the paper's kinds
 * (TICA, MA, CUSUM); the scale-free kinds step in tvid_detect_sf.c. */
#include "tvid/tvid_detect.h"

#include "tvid_detect_impl.h"
#include "tvid_math.h"

static bool detect_config_valid(const tvid_detect_config_t *cfg)
{
    bool ok = tvid_finite(cfg->delta) && (cfg->delta >= TVID_R(0.0)) && tvid_finite(cfg->centre);
    ok = ok && ((cfg->side == TVID_SIDE_BOTH) || (cfg->side == TVID_SIDE_ABOVE) ||
                (cfg->side == TVID_SIDE_BELOW));
    if (ok && paper_kind(cfg))
    {
        if (cfg->kind != TVID_DETECT_TICA)
        {
            ok = (cfg->ma_len >= 1U) && (cfg->ma_len <= (uint32_t)TVID_MA_LEN_MAX);
        }
        if (ok && (cfg->kind == TVID_DETECT_CUSUM))
        {
            ok = tvid_finite(cfg->threshold) && (cfg->threshold >= TVID_R(0.0));
        }
    }
    else
    {
#if TVID_WITH_SCALE_FREE
        ok = ok && tvid_detect_sf_config_ok(cfg); /* unknown kinds fail there */
#else
        ok = false; /* the scale-free kinds are not built (tvid_common.h) */
#endif
    }
    return ok;
}

tvid_status_t tvid_detect_config_check(const tvid_detect_config_t *cfg)
{
    return ((cfg != NULL) && detect_config_valid(cfg)) ? TVID_OK : TVID_ERR_ARGUMENT;
}

tvid_status_t tvid_detector_init(tvid_detector_t *det, const tvid_detect_config_t *cfg)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((det != NULL) && (cfg != NULL) && detect_config_valid(cfg))
    {
        det->cfg = *cfg;
        tvid_detector_reset(det);
        status = TVID_OK;
    }
    return status;
}

void tvid_detector_reset(tvid_detector_t *det)
{
    if (det != NULL)
    {
        /* The ring needs no clearing: only its first `count` slots are ever read. */
        det->sum = TVID_R(0.0);
        det->sum_comp = TVID_R(0.0);
        det->g_up = TVID_R(0.0);
        det->g_down = TVID_R(0.0);
        det->zero_up = 0U;
        det->zero_down = 0U;
        det->head = 0U;
        det->count = 0U;
        det->k = 0U;
        det->run_start = 0U;
        det->run_onset = 0U;
        det->onset = 0U;
        det->confirmation = 0U;
        det->in_run = false;
        det->confirmed = false;
        tvid_detect_sf_reset(det);
    }
}

void tvid_detector_step(tvid_detector_t *det, tvid_real_t p, bool valid, tvid_detection_t *out)
{
    if (det == NULL)
    {
        /* nothing to do */
    }
#if TVID_WITH_SCALE_FREE
    else if (!paper_kind(&det->cfg))
    {
        tvid_detect_sf_step(det, p, valid, out);
    }
#endif
    else
    {
        /* The paper's kinds: TICA, MA, CUSUM. */
        const bool ok = valid && tvid_finite(p);
        const bool windowed = det->cfg.kind != TVID_DETECT_TICA;
        const tvid_real_t centre = windowed ? window_mean(det) : det->cfg.centre;
        const bool band_valid = ok && (!windowed || (det->count == det->cfg.ma_len));
        uint32_t change = det->k;
        bool raw = false;
        if (band_valid)
        {
            raw = (det->cfg.kind == TVID_DETECT_CUSUM) ? cusum_update(det, p - centre, &change)
                                                       : outside_band(det->cfg.side, p - centre, det->cfg.delta);
        }
        bool now = false;
        if (ok)
        {
            now = track_run(det, raw, change);
            if (windowed)
            {
                window_push(det, p); /* after use: the band is built from previous samples */
            }
        }
        write_detection(det, out, band_valid, centre, raw, now);
        det->k++;
    }
}

tvid_status_t tvid_detector_centre(const tvid_detector_t *det, tvid_real_t *mean)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((det != NULL) && (mean != NULL))
    {
        if (uses_window(&det->cfg))
        {
            *mean = window_mean(det);
            status = (det->count == det->cfg.ma_len) ? TVID_OK : TVID_ERR_RANGE;
        }
        else
        {
            *mean = det->cfg.centre;
            status = TVID_OK;
        }
    }
    return status;
}

/* confirmation - onset in modular arithmetic (the index wraps after 2^32
 * samples): at least the dwell, and far below half the range. */
static bool confirmation_span_ok(const tvid_detector_t *det)
{
    const uint32_t span = det->confirmation - det->onset;
    return (span >= det->cfg.dwell) && (span < 0x80000000U);
}

tvid_status_t tvid_detector_check(const tvid_detector_t *det)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if (det != NULL)
    {
        const bool is_ma = uses_window(&det->cfg);
        bool ok = tvid_finite(det->sum) && tvid_finite(det->sum_comp) && (det->g_up >= TVID_R(0.0)) &&
                  (det->g_down >= TVID_R(0.0)) &&
                  (!det->confirmed || confirmation_span_ok(det));
        if (is_ma)
        {
            ok = ok && (det->count <= det->cfg.ma_len) && (det->head < det->cfg.ma_len);
            /* Plain re-sum of the ring against the compensated running sum. */
            tvid_real_t resum = TVID_R(0.0);
            tvid_real_t magnitude = TVID_R(0.0);
            for (uint32_t i = 0U; ok && (i < det->count); i++)
            {
                const uint32_t idx = tvid_ring_wrap(det->head + i, det->cfg.ma_len);
                resum += det->window[idx];
                magnitude += TVID_FABS(det->window[idx]);
            }
            const uint32_t terms = det->count + 1U;
            const tvid_real_t bound = (TVID_R(4.0) * (tvid_real_t)terms) * TVID_EPS * magnitude;
            ok = ok && (TVID_FABS((det->sum + det->sum_comp) - resum) <= bound);
            ok = ok && tvid_detect_sf_state_ok(det);
        }
        status = ok ? TVID_OK : TVID_ERR_INVARIANT;
    }
    return status;
}
