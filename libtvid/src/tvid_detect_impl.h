/* SPDX-License-Identifier: MIT */
/* Private: what tvid_detect.c (the paper's kinds) and tvid_detect_sf.c (the scale-free kinds)
 * share. Static inline, so each translation unit compiles its own copy and the paper's
 * detector step keeps its code (and its cost on the target) whatever the other kinds add. */
#ifndef TVID_DETECT_IMPL_H
#define TVID_DETECT_IMPL_H

#include "tvid/tvid_detect.h"

#include "tvid_math.h"

static inline bool uses_window(const tvid_detect_config_t *cfg)
{
    return (cfg->kind != TVID_DETECT_TICA) && (cfg->kind != TVID_DETECT_TICA_REL);
}

/* The kinds that keep the window's spread s (sum of squared deviations). */
static inline bool uses_sigma(const tvid_detect_config_t *cfg)
{
    return (cfg->kind == TVID_DETECT_MA_SIGMA) || (cfg->kind == TVID_DETECT_CUSUM_SIGMA);
}

/* Neumaier's compensated addition: the rounding error of every add lands in
 * *comp, so sum + comp stays exact to a few ulps over any number of adds and removes. */
static inline void compensated_add(tvid_real_t *sum, tvid_real_t *comp, tvid_real_t x)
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

static inline void window_push(tvid_detector_t *det, tvid_real_t p)
{
    const uint32_t len = det->cfg.ma_len;
    if (det->count == len)
    {
        compensated_add(&det->sum, &det->sum_comp, -det->window[det->head]);
        det->window[det->head] = p;
        det->head = tvid_ring_wrap(det->head + 1U, len);
    }
    else
    {
        det->window[tvid_ring_wrap(det->head + det->count, len)] = p;
        det->count++;
    }
    compensated_add(&det->sum, &det->sum_comp, p);
}

static inline tvid_real_t window_mean(const tvid_detector_t *det)
{
    return (det->count == 0U) ? TVID_R(0.0) : ((det->sum + det->sum_comp) / (tvid_real_t)det->count);
}

static inline bool outside_band(tvid_side_t side, tvid_real_t dev, tvid_real_t width)
{
    bool out = false;
    switch (side)
    {
    case TVID_SIDE_ABOVE: out = dev > width; break;
    case TVID_SIDE_BELOW: out = -dev > width; break;
    case TVID_SIDE_BOTH:
    default: out = TVID_FABS(dev) > width; break;
    }
    return out;
}

static inline tvid_real_t clamp_at_zero(tvid_real_t x)
{
    return (x > TVID_R(0.0)) ? x : TVID_R(0.0);
}

/* Page's CUSUM on dev; returns the raw decision and, in *change, the change-time
 * estimate of the sum that decided (the sample after it was last zero). */
static inline bool cusum_update(tvid_detector_t *det, tvid_real_t dev, uint32_t *change)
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
static inline bool track_run(tvid_detector_t *det, bool raw, uint32_t change)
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

/* The paper's kinds (TICA, MA, CUSUM); MA, the default, decides with one comparison. */
/* The step's result into *out (when given): the latched detection and this sample's band. */
static inline void write_detection(const tvid_detector_t *det, tvid_detection_t *out, bool band_valid,
                                   tvid_real_t centre, bool raw, bool now)
{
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
}

static inline bool paper_kind(const tvid_detect_config_t *cfg)
{
    return (cfg->kind == TVID_DETECT_MA) || (cfg->kind == TVID_DETECT_TICA) || (cfg->kind == TVID_DETECT_CUSUM);
}

/* tvid_detect_sf.c: the validation of a kind that is not one of the paper's (false for an
 * unknown kind); delta, centre and side are checked by the caller. */
bool tvid_detect_sf_config_ok(const tvid_detect_config_t *cfg);

/* tvid_detect_sf.c: zero the sigma kinds' state (every kind: the instance is the same). */
void tvid_detect_sf_reset(tvid_detector_t *det);

/* tvid_detect_sf.c: the step of a scale-free kind (TICA_REL, MA_REL, MA_SIGMA, CUSUM_SIGMA). */
void tvid_detect_sf_step(tvid_detector_t *det, tvid_real_t p, bool valid, tvid_detection_t *out);

/* tvid_detect_sf.c: the sigma kinds' part of tvid_detector_check (M2 against a re-sum;
 * true for every other kind). */
bool tvid_detect_sf_state_ok(const tvid_detector_t *det);

#endif /* TVID_DETECT_IMPL_H */
