/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_detect.h"

#include "tvid_math.h"

static bool uses_window(const tvid_detect_config_t *cfg)
{
    return cfg->kind != TVID_DETECT_TICA;
}

static bool detect_config_valid(const tvid_detect_config_t *cfg)
{
    bool ok = tvid_finite(cfg->delta) && (cfg->delta >= TVID_R(0.0)) && tvid_finite(cfg->centre);
    ok = ok && ((cfg->side == TVID_SIDE_BOTH) || (cfg->side == TVID_SIDE_ABOVE) ||
                (cfg->side == TVID_SIDE_BELOW));
    ok = ok && ((cfg->kind == TVID_DETECT_TICA) || (cfg->kind == TVID_DETECT_MA) ||
                (cfg->kind == TVID_DETECT_CUSUM));
    if (ok && uses_window(cfg))
    {
        ok = (cfg->ma_len >= 1U) && (cfg->ma_len <= (uint32_t)TVID_MA_LEN_MAX);
    }
    if (ok && (cfg->kind == TVID_DETECT_CUSUM))
    {
        ok = tvid_finite(cfg->threshold) && (cfg->threshold >= TVID_R(0.0));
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
    }
}

/* Neumaier's compensated addition: the rounding error of every add lands in
 * *comp, so sum + comp stays exact to a few ulps over any number of adds and removes. */
static void compensated_add(tvid_real_t *sum, tvid_real_t *comp, tvid_real_t x)
{
    const tvid_real_t t = *sum + x;
    if (TVID_FABS(*sum) >= TVID_FABS(x))
    {
        *comp += (*sum - t) + x;
    }
    else
    {
        *comp += (x - t) + *sum;
    }
    *sum = t;
}

static void window_push(tvid_detector_t *det, tvid_real_t p)
{
    const uint32_t len = det->cfg.ma_len;
    if (det->count == len)
    {
        compensated_add(&det->sum, &det->sum_comp, -det->window[det->head]);
        det->window[det->head] = p;
        det->head = ((det->head + 1U) == len) ? 0U : (det->head + 1U);
    }
    else
    {
        uint32_t idx = det->head + det->count;
        if (idx >= len)
        {
            idx -= len;
        }
        det->window[idx] = p;
        det->count++;
    }
    compensated_add(&det->sum, &det->sum_comp, p);
}

static tvid_real_t window_mean(const tvid_detector_t *det)
{
    return (det->count == 0U) ? TVID_R(0.0) : ((det->sum + det->sum_comp) / (tvid_real_t)det->count);
}

static bool outside_band(const tvid_detect_config_t *cfg, tvid_real_t dev)
{
    bool out = false;
    switch (cfg->side)
    {
    case TVID_SIDE_ABOVE: out = dev > cfg->delta; break;
    case TVID_SIDE_BELOW: out = -dev > cfg->delta; break;
    case TVID_SIDE_BOTH:
    default: out = TVID_FABS(dev) > cfg->delta; break;
    }
    return out;
}

static tvid_real_t clamp_at_zero(tvid_real_t x)
{
    return (x > TVID_R(0.0)) ? x : TVID_R(0.0);
}

/* Page's CUSUM on dev; returns the raw decision and, in *change, the change-time
 * estimate of the sum that decided (the sample after it was last zero). */
static bool cusum_update(tvid_detector_t *det, tvid_real_t dev, uint32_t *change)
{
    const tvid_detect_config_t *cfg = &det->cfg;
    /* A sum that is zero now was last zero at the previous step at the latest (the
     * first update included: the sums start from zero when the band appears). */
    if (!(det->g_up > TVID_R(0.0)))
    {
        det->zero_up = det->k - 1U;
    }
    if (!(det->g_down > TVID_R(0.0)))
    {
        det->zero_down = det->k - 1U;
    }
    det->g_up = clamp_at_zero((det->g_up + dev) - cfg->delta);
    det->g_down = clamp_at_zero((det->g_down - dev) - cfg->delta);
    if (!(det->g_up > TVID_R(0.0)))
    {
        det->zero_up = det->k;
    }
    if (!(det->g_down > TVID_R(0.0)))
    {
        det->zero_down = det->k;
    }
    const bool up = (cfg->side != TVID_SIDE_BELOW) && (det->g_up > cfg->threshold);
    const bool down = (cfg->side != TVID_SIDE_ABOVE) && (det->g_down > cfg->threshold);
    *change = (up ? det->zero_up : det->zero_down) + 1U;
    return up || down;
}

/* Raw-run bookkeeping of one valid sample; true when this sample confirms the detection. */
static bool track_run(tvid_detector_t *det, bool raw, uint32_t change)
{
    bool now = false;
    if (!raw)
    {
        det->in_run = false;
    }
    else
    {
        if (!det->in_run)
        {
            det->in_run = true;
            det->run_start = det->k;
            det->run_onset = change; /* k itself, except CUSUM's change-time estimate */
        }
        if (!det->confirmed && ((det->k - det->run_start) >= det->cfg.dwell))
        {
            det->confirmed = true;
            det->onset = det->run_onset;
            det->confirmation = det->k;
            now = true;
        }
    }
    return now;
}

void tvid_detector_step(tvid_detector_t *det, tvid_real_t p, bool valid, tvid_detection_t *out)
{
    if (det != NULL)
    {
        const bool ok = valid && tvid_finite(p);
        const bool windowed = uses_window(&det->cfg);
        const tvid_real_t centre = windowed ? window_mean(det) : det->cfg.centre;
        const bool band_valid = ok && (!windowed || (det->count == det->cfg.ma_len));
        uint32_t change = det->k;
        bool raw = false;
        if (band_valid)
        {
            raw = (det->cfg.kind == TVID_DETECT_CUSUM) ? cusum_update(det, p - centre, &change)
                                                       : outside_band(&det->cfg, p - centre);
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
        if (out != NULL)
        {
            out->centre = band_valid ? centre : TVID_R(0.0);
            out->band_valid = band_valid;
            out->raw = raw;
            out->confirmed = det->confirmed;
            out->confirmed_now = now;
            out->onset = det->onset;
            out->confirmation = det->confirmation;
        }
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
                uint32_t idx = det->head + i;
                if (idx >= det->cfg.ma_len)
                {
                    idx -= det->cfg.ma_len;
                }
                resum += det->window[idx];
                magnitude += TVID_FABS(det->window[idx]);
            }
            const uint32_t terms = det->count + 1U;
            const tvid_real_t bound = (TVID_R(4.0) * (tvid_real_t)terms) * TVID_EPS * magnitude;
            ok = ok && (TVID_FABS((det->sum + det->sum_comp) - resum) <= bound);
        }
        status = ok ? TVID_OK : TVID_ERR_INVARIANT;
    }
    return status;
}
