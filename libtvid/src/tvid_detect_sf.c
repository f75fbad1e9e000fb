/* SPDX-License-Identifier: MIT */
/* The scale-free detector kinds (tvid_detect.h): TICA_REL and MA_REL (band delta |c|), MA_SIGMA
 * (band delta s) and CUSUM_SIGMA (Page's CUSUM of z = (p - c) / s), with the window's spread s
 * kept exact (the header's "Numerics of s"). Reached through tvid_detector_step(). */
#include "tvid/tvid_detect.h"

#include <float.h>

#include "tvid_detect_impl.h"
#include "tvid_math.h"

#if TVID_REAL_FLOAT
#define TVID_REAL_MIN FLT_MIN
#else
#define TVID_REAL_MIN DBL_MIN
#endif

bool tvid_detect_sf_config_ok(const tvid_detect_config_t *cfg)
{
    bool ok = (cfg->kind == TVID_DETECT_TICA_REL) || (cfg->kind == TVID_DETECT_MA_REL) || uses_sigma(cfg);
    if (ok && (cfg->kind == TVID_DETECT_TICA_REL))
    {
        ok = TVID_FABS(cfg->centre) > TVID_R(0.0); /* a zero centre has no relative band */
    }
    else if (ok)
    {
        const uint32_t len_min = uses_sigma(cfg) ? 2U : 1U; /* one sample has no spread */
        ok = (cfg->ma_len >= len_min) && (cfg->ma_len <= (uint32_t)TVID_MA_LEN_MAX);
    }
    else
    {
        /* unknown kind */
    }
    if (ok && (cfg->kind == TVID_DETECT_CUSUM_SIGMA))
    {
        ok = tvid_finite(cfg->threshold) && (cfg->threshold >= TVID_R(0.0));
    }
    return ok;
}

void tvid_detect_sf_reset(tvid_detector_t *det)
{
    det->m2 = TVID_R(0.0);
    det->m2_comp = TVID_R(0.0);
    det->m2_mag = TVID_R(0.0);
    det->sh_sum = TVID_R(0.0);
    det->sh_sum_comp = TVID_R(0.0);
    det->sh_m2 = TVID_R(0.0);
    det->sh_m2_comp = TVID_R(0.0);
    det->sh_mag = TVID_R(0.0);
    det->sh_count = 0U;
}

/* x - y and, in *err, its rounding error exactly (Knuth's TwoSum: x - y = result + *err). */
static tvid_real_t two_diff(tvid_real_t x, tvid_real_t y, tvid_real_t *err)
{
    const tvid_real_t d = x - y;
    const tvid_real_t yv = x - d; /* the part of y that made it into d */
    *err = (x - (d + yv)) + (yv - y);
    return d;
}

/* x + y and its exact rounding error (TwoSum). */
static tvid_real_t two_sum(tvid_real_t x, tvid_real_t y, tvid_real_t *err)
{
    const tvid_real_t s = x + y;
    const tvid_real_t yv = s - x;
    *err = (x - (s - yv)) + (y - yv);
    return s;
}

/* The mean (sum + comp) / n as hi, and in *lo what rounding hi left out:
 * (sum - hi n) is exact by the fma (the remainder of a correctly rounded quotient). */
static tvid_real_t mean_split(tvid_real_t sum, tvid_real_t comp, uint32_t n, tvid_real_t *lo)
{
    tvid_real_t hi = TVID_R(0.0);
    *lo = TVID_R(0.0);
    if (n != 0U)
    {
        const tvid_real_t nr = (tvid_real_t)n;
        hi = (sum + comp) / nr;
        *lo = (TVID_FMA(-hi, nr, sum) + comp) / nr;
    }
    return hi;
}

/* (p - m_old)(p - m_new) with the means as hi + lo: Welford's fill update of M2, in *corr the
 * rounding of the differences and of the product (first and second order). */
static tvid_real_t fill_update(tvid_real_t p, tvid_real_t m_old, tvid_real_t m_old_lo, tvid_real_t m_new,
                               tvid_real_t m_new_lo, tvid_real_t *corr)
{
    tvid_real_t ea = TVID_R(0.0);
    tvid_real_t eb = TVID_R(0.0);
    const tvid_real_t a = two_diff(p, m_old, &ea);
    const tvid_real_t b = two_diff(p, m_new, &eb);
    const tvid_real_t prod = a * b;
    const tvid_real_t da = ea - m_old_lo;
    const tvid_real_t db = eb - m_new_lo;
    *corr = TVID_FMA(a, b, -prod) + (((da * b) + (a * db)) + (da * db));
    return prod;
}

/* Sigma kinds: push p into the ring and update M2, the compensated sum of squared
 * deviations about the (compensated) mean, by Welford's fill or slide update, each computed
 * with its rounding errors (TwoSum, fma) folded into the compensation; then the shadow,
 * which rebuilds M2 from nothing over every ma_len pushes and, having seen exactly the ring,
 * replaces it (so no residue outlives two windows). */
static void sigma_push(tvid_detector_t *det, tvid_real_t p)
{
    const uint32_t len = det->cfg.ma_len;
    const bool full = det->count == len;
    const tvid_real_t x_old = full ? det->window[det->head] : TVID_R(0.0);
    tvid_real_t m_old_lo = TVID_R(0.0);
    tvid_real_t m_new_lo = TVID_R(0.0);
    const tvid_real_t m_old = mean_split(det->sum, det->sum_comp, det->count, &m_old_lo);
    window_push(det, p);
    const tvid_real_t m_new = mean_split(det->sum, det->sum_comp, det->count, &m_new_lo);
    tvid_real_t inc = TVID_R(0.0);
    tvid_real_t corr = TVID_R(0.0);
    tvid_real_t mag = TVID_R(0.0);
    if (full)
    {
        /* (p - x_old)((p - m_new) + (x_old - m_old)) */
        tvid_real_t e1 = TVID_R(0.0);
        tvid_real_t e2 = TVID_R(0.0);
        tvid_real_t e3 = TVID_R(0.0);
        tvid_real_t e4 = TVID_R(0.0);
        const tvid_real_t dx = two_diff(p, x_old, &e1);
        const tvid_real_t a = two_diff(p, m_new, &e2);
        const tvid_real_t b = two_diff(x_old, m_old, &e3);
        const tvid_real_t t = two_sum(a, b, &e4);
        inc = dx * t;
        const tvid_real_t dt = ((e2 - m_new_lo) + (e3 - m_old_lo)) + e4;
        corr = TVID_FMA(dx, t, -inc) + (((e1 * t) + (dx * dt)) + (e1 * dt));
        /* the update's own size, and what the means' rounding (an ulp or so) can move it by */
        mag = TVID_FABS(dx) * (((TVID_FABS(a) + TVID_FABS(b)) + TVID_FABS(m_old)) + TVID_FABS(m_new));
    }
    else
    {
        inc = fill_update(p, m_old, m_old_lo, m_new, m_new_lo, &corr); /* 0 for the first sample */
        mag = TVID_FABS(p - m_old) * ((TVID_FABS(p - m_new) + TVID_FABS(m_old)) + TVID_FABS(m_new));
    }
    compensated_add(&det->m2, &det->m2_comp, inc);
    det->m2_comp += corr;
    det->m2_mag += mag;

    tvid_real_t sh_old_lo = TVID_R(0.0);
    tvid_real_t sh_new_lo = TVID_R(0.0);
    const tvid_real_t sh_old = mean_split(det->sh_sum, det->sh_sum_comp, det->sh_count, &sh_old_lo);
    compensated_add(&det->sh_sum, &det->sh_sum_comp, p);
    det->sh_count++;
    const tvid_real_t sh_new = mean_split(det->sh_sum, det->sh_sum_comp, det->sh_count, &sh_new_lo);
    tvid_real_t sh_corr = TVID_R(0.0);
    const tvid_real_t sh_inc = fill_update(p, sh_old, sh_old_lo, sh_new, sh_new_lo, &sh_corr);
    compensated_add(&det->sh_m2, &det->sh_m2_comp, sh_inc);
    det->sh_m2_comp += sh_corr;
    det->sh_mag += TVID_FABS(p - sh_old) * ((TVID_FABS(p - sh_new) + TVID_FABS(sh_old)) + TVID_FABS(sh_new));
    if (det->sh_count == len)
    {
        det->m2 = det->sh_m2;
        det->m2_comp = det->sh_m2_comp;
        det->m2_mag = det->sh_mag;
        det->sh_sum = TVID_R(0.0);
        det->sh_sum_comp = TVID_R(0.0);
        det->sh_m2 = TVID_R(0.0);
        det->sh_m2_comp = TVID_R(0.0);
        det->sh_mag = TVID_R(0.0);
        det->sh_count = 0U;
    }
}

/* Population standard deviation of the ring (0 when empty; M2 clamped at 0 against rounding). */
static tvid_real_t window_scale(const tvid_detector_t *det)
{
    tvid_real_t s = TVID_R(0.0);
    const tvid_real_t m2 = det->m2 + det->m2_comp;
    if ((det->count != 0U) && (m2 > TVID_R(0.0)))
    {
        s = TVID_SQRT(m2 / (tvid_real_t)det->count);
    }
    return s;
}

/* The sigma kinds' band exists only for a finite spread above the relative floor. */
static bool scale_usable(tvid_real_t s, tvid_real_t centre)
{
    const tvid_real_t s_min = ((tvid_real_t)TVID_DETECT_SIGMA_FLOOR_ULPS * TVID_EPS) * TVID_FABS(centre);
    return tvid_finite(s) && (s > TVID_R(0.0)) && (s > s_min);
}

static tvid_real_t clip_z(tvid_real_t z)
{
    const tvid_real_t z_max = TVID_R(TVID_DETECT_Z_MAX);
    tvid_real_t out = z;
    if (z > z_max)
    {
        out = z_max;
    }
    else if (z < -z_max)
    {
        out = -z_max;
    }
    else
    {
        /* within the clip */
    }
    return out;
}

/* The raw decision of one sample inside an existing band (centre, and s for the sigma kinds). */
static bool raw_decision(tvid_detector_t *det, tvid_real_t dev, tvid_real_t centre, tvid_real_t s,
                         uint32_t *change)
{
    const tvid_detect_config_t *cfg = &det->cfg;
    bool raw = false;
    switch (cfg->kind)
    {
    case TVID_DETECT_CUSUM_SIGMA: raw = cusum_update(det, clip_z(dev / s), change); break;
    case TVID_DETECT_MA_SIGMA: raw = outside_band(cfg->side, dev, cfg->delta * s); break;
    case TVID_DETECT_TICA_REL:
    case TVID_DETECT_MA_REL:
    case TVID_DETECT_TICA: /* the paper's kinds step in tvid_detect.c, never here */
    case TVID_DETECT_MA:
    case TVID_DETECT_CUSUM:
    default: raw = outside_band(cfg->side, dev, cfg->delta * TVID_FABS(centre)); break;
    }
    return raw;
}

void tvid_detect_sf_step(tvid_detector_t *det, tvid_real_t p, bool valid, tvid_detection_t *out)
{
    /* det is not NULL: tvid_detector_step checked it (TICA_REL, MA_REL: no s; sigma kinds: s) */
    const bool ok = valid && tvid_finite(p);
    const bool windowed = uses_window(&det->cfg);
    const bool sigma = uses_sigma(&det->cfg);
    const tvid_real_t centre = windowed ? window_mean(det) : det->cfg.centre;
    bool band_valid = ok && (!windowed || (det->count == det->cfg.ma_len));
    tvid_real_t s = TVID_R(0.0);
    if (band_valid && sigma)
    {
        s = window_scale(det);
        band_valid = scale_usable(s, centre);
    }
    uint32_t change = det->k;
    bool raw = false;
    if (band_valid)
    {
        raw = raw_decision(det, p - centre, centre, s, &change);
    }
    bool now = false;
    if (ok)
    {
        now = track_run(det, raw, change);
        if (sigma)
        {
            sigma_push(det, p); /* after use, like the plain window */
        }
        else if (windowed)
        {
            window_push(det, p); /* after use: the band is built from previous samples */
        }
        else
        {
            /* TICA kinds keep no window */
        }
    }
    write_detection(det, out, band_valid, centre, raw, now);
    det->k++;
}

tvid_status_t tvid_detector_scale(const tvid_detector_t *det, tvid_real_t *s)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((det != NULL) && (s != NULL))
    {
        if (uses_sigma(&det->cfg))
        {
            *s = window_scale(det);
            status = (det->count == det->cfg.ma_len) ? TVID_OK : TVID_ERR_RANGE;
        }
        else
        {
            *s = TVID_R(0.0);
            status = TVID_ERR_RANGE;
        }
    }
    return status;
}

/* Sigma kinds: M2 against a two-pass sum of squared deviations of the ring about its
 * (compensated, already checked) mean, within 8 (n + 2) eps (exact M2 + the magnitude of
 * M2's updates) plus (n + 2) times the smallest normal real (underflow of the squares). */
static bool sigma_state_ok(const tvid_detector_t *det)
{
    bool ok = tvid_finite(det->m2) && tvid_finite(det->m2_comp) && tvid_finite(det->m2_mag) &&
              tvid_finite(det->sh_sum) && tvid_finite(det->sh_sum_comp) && tvid_finite(det->sh_m2) &&
              tvid_finite(det->sh_m2_comp) && tvid_finite(det->sh_mag) && (det->sh_count < det->cfg.ma_len);
    if (ok && (det->count != 0U))
    {
        const tvid_real_t mean = window_mean(det);
        tvid_real_t exact = TVID_R(0.0);
        for (uint32_t i = 0U; i < det->count; i++)
        {
            const uint32_t idx = tvid_ring_wrap(det->head + i, det->cfg.ma_len);
            const tvid_real_t d = det->window[idx] - mean;
            exact += d * d;
        }
        const uint32_t terms = det->count + 2U;
        const tvid_real_t bound = ((TVID_R(8.0) * (tvid_real_t)terms) * TVID_EPS * (exact + det->m2_mag)) +
                                  ((tvid_real_t)terms * TVID_REAL_MIN);
        ok = TVID_FABS((det->m2 + det->m2_comp) - exact) <= bound;
    }
    return ok;
}

/* tvid_detector_check's part for the sigma kinds (true for the other kinds). */
bool tvid_detect_sf_state_ok(const tvid_detector_t *det)
{
    bool ok = !uses_sigma(&det->cfg);
    if (!ok)
    {
        ok = sigma_state_ok(det);
    }
    return ok;
}
