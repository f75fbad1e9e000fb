/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_detect.h
 * @brief Adaptation detectors on one parameter trace: moving-average (MA) and
 * time-invariant condition average (TICA) bands, and a CUSUM on the deviation
 * from the moving average, each with a dwell time; and their scale-free
 * counterparts (bands relative to the centre or to the trace's own spread).
 *
 * For a trace p(k) and band centre c(k):
 * - TICA: c(k) = a fixed a-priori value;
 * - MA, CUSUM: c(k) = mean of the previous ma_len *valid* samples (p(k) itself
 *         excluded). The band exists once ma_len valid samples have been seen.
 *
 * A *raw* detection at sample k is, for TICA and MA, |p(k) - c(k)| > delta
 * (TVID_SIDE_BOTH), or p(k) - c(k) > delta (TVID_SIDE_ABOVE), or c(k) - p(k) > delta
 * (TVID_SIDE_BELOW). For CUSUM (Page's two one-sided sums, d(k) = p(k) - c(k)):
 *     g+(k) = max(0, g+(k-1) + d(k) - delta),  g-(k) = max(0, g-(k-1) - d(k) - delta)
 * and raw is g+ > threshold (ABOVE), g- > threshold (BELOW), either (BOTH). delta
 * is the slack (half the smallest shift worth detecting), threshold the decision
 * interval h. A CUSUM run's onset is the change-time estimate: the sample after
 * the sum that raised the alarm was last zero.
 * A *confirmed* detection is the first run of raw detections that lasts dwell
 * samples: raw at sample `onset`, raw at every valid sample since, and raw at
 * sample onset + dwell, which is the confirmation index (onset + dT: the
 * earliest moment an online system can act). For CUSUM the dwell runs from the
 * alarm, and the reported onset is the earlier change-time estimate. With dwell = 0 the first raw
 * sample confirms at once. The first confirmation is latched until reset; raw
 * detections keep being reported after it.
 *
 * Invalid samples (valid == false) are ignored: they do not enter the MA window,
 * do not raise or end a run; time (the sample index) still advances. The MA sum
 * is compensated (Neumaier), so the mean stays exact to a few ulps however long
 * the detector runs; there is no periodic re-sum and so no cost spike.
 *
 * Scale-free kinds (appended; the three above are unchanged). Their bands move
 * with the trace's own scale, so one delta serves traces of any level or noise:
 * multiplying the trace by a constant a > 0 leaves raw, onset and confirmation
 * unchanged (exactly for a power of two; otherwise up to the rounding of samples
 * that lie within a few ulps of the band edge).
 * - TVID_DETECT_TICA_REL: c = centre (fixed, non-zero), band half-width delta |c|:
 *         raw is |d| > delta |c| (BOTH), d > delta |c| (ABOVE), -d > delta |c|
 *         (BELOW), with d = p - c. (For a *fixed* centre the invariance holds when
 *         the centre is scaled with the trace.)
 * - TVID_DETECT_MA_REL: the same with the MA centre c(k); delta is a fraction of
 *         the moving average (0.1: 10 %). Meant for a trace whose mean stays away
 *         from zero (Ke); near c = 0 the band shrinks to nothing.
 * - TVID_DETECT_MA_SIGMA: c(k) the MA centre and s(k) the population standard
 *         deviation of the same ma_len previous valid samples,
 *             s^2 = (1/n) sum_i (p_i - c)^2   (n = ma_len, i.e. ddof = 0);
 *         raw is |d| > delta s (BOTH), d > delta s (ABOVE), -d > delta s (BELOW):
 *         delta is in units of the trace's own recent spread.
 * - TVID_DETECT_CUSUM_SIGMA: Page's CUSUM, as for TVID_DETECT_CUSUM, on the
 *         normalised deviation z(k) = (p(k) - c(k)) / s(k) (c, s as for MA_SIGMA):
 *             g+(k) = max(0, g+(k-1) + z(k) - delta), g-(k) = max(0, g-(k-1) - z(k) - delta)
 *         slack delta and decision interval h = threshold in units of sigma (e.g.
 *         delta 0.5, h 5: for white Gaussian noise a one-sigma shift is found
 *         after about 10 samples, and a false alarm comes once in about 900
 *         samples per side). Sides, onset
 *         (change-time estimate) and dwell as for CUSUM. A CUSUM rather than a
 *         GLR: the GLR maximises over every candidate change time, which costs
 *         O(window) per sample or unbounded memory; Page's CUSUM is the O(1),
 *         fixed-memory recursion and is optimal (Lorden) for the shift 2 delta.
 *         |z| is clipped at TVID_DETECT_Z_MAX so the sums stay finite.
 * Degenerate spread (sigma kinds): the band exists only when s is finite and
 * s > TVID_DETECT_SIGMA_FLOOR_ULPS eps |c| (and s > 0), eps the
 * precision's machine epsilon. A constant or nearly constant
 * window (s at the level of the rounding of c) thus gives band_valid == false
 * and no CUSUM update; the sample counts as a valid non-detection (it ends a raw
 * run, as before the window is full) and enters the window. Any change out of
 * a truly constant window is, by this definition, a change of many sigmas.
 * There is no division by zero: z is formed only when s > 0. The floor is
 * relative, so it scales with the trace.
 * Numerics of s: the window keeps, next to the compensated sum, a compensated
 * (Neumaier) sum M2 of squared deviations about the running mean, updated for each
 * valid sample x entering (and x_old leaving a full window), with m and m' the
 * means before and after:
 *     fill:   M2 += (x - m)(x - m')
 *     slide:  M2 += (x - x_old)((x - m') + (x_old - m))
 * (Welford's updates: no sum of raw squares, so no cancellation between large
 * terms when |c| >> s). Each update is formed with its rounding errors: the means
 * as hi + lo (lo from an fma), the differences by TwoSum, the product's error by
 * an fma; errors to second order go into M2's compensation. A running update can
 * still keep a residue of past large terms (a jump of J sigma and back), so a
 * shadow accumulator rebuilds M2 from nothing (fill updates, its own compensated
 * sum) over every ma_len valid samples and replaces it each time it has seen
 * exactly the current window: no error comes from more than 2 ma_len updates, and
 * a window constant for 2 ma_len valid samples gives s = 0 exactly. Bound checked
 * by tvid_detector_check: |M2 - M2_exact| <= 8 (n+2) eps (M2_exact + U), U the sum
 * over the updates since the rebuild of |x - x_old| (|x - m'| + |x_old - m| + |m| + |m'|).
 * Measured (tests/c/test_detect.c, 10^6 samples, n 1500, 1 % invalid, against a
 * long double two-pass reference): |c|/s up to 100 and jumps of 20 sd, worst
 * relative error of s 1e-7 in float, 2e-16 in double; |c|/s up to 1e5 and jumps of
 * 2000 sd, 1.8e-4 in float during the 2 n samples after a jump, 1e-7 after, 2e-16
 * in double. No periodic O(n) re-sum: the cost stays O(1) per sample.
 */
#ifndef TVID_DETECT_H
#define TVID_DETECT_H

#include "tvid_common.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum
{
    TVID_DETECT_TICA = 0,        /**< fixed centre */
    TVID_DETECT_MA = 1,          /**< moving average of the trace itself */
    TVID_DETECT_CUSUM = 2,       /**< CUSUM of the deviation from the moving average */
    /* The scale-free kinds, a block of their own from 16: 3..15 stay unknown (rejected), as
     * they were before these kinds existed (configurations and tests rely on that). Built
     * unless TVID_WITH_SCALE_FREE is 0 (tvid_common.h): then they are rejected too. */
    TVID_DETECT_TICA_REL = 16,   /**< fixed centre, band delta * |centre| */
    TVID_DETECT_MA_REL = 17,     /**< moving average, band delta * |mean| */
    TVID_DETECT_MA_SIGMA = 18,   /**< moving average, band delta * s (window's std) */
    TVID_DETECT_CUSUM_SIGMA = 19 /**< CUSUM of z = (p - mean) / s, delta and h in sigmas */
} tvid_detect_kind_t;

/** Sigma kinds: the band exists only when s > TVID_DETECT_SIGMA_FLOOR_ULPS * eps * |centre|
 *  and s > 0, eps the precision's machine epsilon (2^-52 double, 2^-23 float). */
#define TVID_DETECT_SIGMA_FLOOR_ULPS 64U
/** CUSUM_SIGMA: |z| is clipped at this many sigmas before it enters the sums. */
#define TVID_DETECT_Z_MAX 1.0e6

typedef enum
{
    TVID_SIDE_BOTH = 0,  /**< two-sided band */
    TVID_SIDE_ABOVE = 1, /**< only p above the band counts (Kedot expected up) */
    TVID_SIDE_BELOW = 2  /**< only p below the band counts (Ke expected down) */
} tvid_side_t;

/** Detector settings. */
typedef struct
{
    tvid_detect_kind_t kind;
    tvid_side_t side;
    tvid_real_t delta;     /**< band half-width, >= 0 (paper: Ke 0.06, Kedot 0.02); CUSUM slack;
                                *   *_REL: fraction of |centre|; *_SIGMA: in units of s */
    tvid_real_t centre;    /**< TICA / TICA_REL centre (TICA_REL: non-zero; ignored otherwise) */
    tvid_real_t threshold; /**< CUSUM decision interval h, >= 0 (CUSUM_SIGMA: in sigmas;
                                *   ignored otherwise) */
    uint32_t dwell;        /**< dT in samples (paper 3 s = 300) */
    uint32_t ma_len;       /**< window n_s, 1..TVID_MA_LEN_MAX (paper 1500; ignored by TICA,
                                *   TICA_REL; MA_SIGMA and CUSUM_SIGMA need >= 2) */
} tvid_detect_config_t;

/** Detector instance; treat as opaque. */
typedef struct
{
    tvid_detect_config_t cfg;
    tvid_real_t window[TVID_MA_LEN_MAX]; /**< MA ring of past valid samples */
    tvid_real_t sum;                     /**< MA running sum ... */
    tvid_real_t sum_comp;                /**< ... and its compensation term */
    uint32_t head;                       /**< ring index of the oldest sample */
    uint32_t count;                      /**< valid samples in the ring */
    uint32_t k;                          /**< index of the next sample */
    tvid_real_t g_up;                    /**< CUSUM sums g+ and g- */
    tvid_real_t g_down;
    uint32_t zero_up;                    /**< last index at which g+ (g-) was zero */
    uint32_t zero_down;
    uint32_t run_start;                  /**< first sample of the current raw run */
    uint32_t run_onset;                  /**< its reported onset (CUSUM: change estimate) */
    uint32_t onset;                      /**< latched onset of the confirmed run */
    uint32_t confirmation;               /**< latched confirmation index */
    bool in_run;
    bool confirmed;
    /* Sigma kinds only (zero otherwise): sum of squared deviations of the ring about its
     * mean, compensated, with the magnitude of its updates since it was last rebuilt ... */
    tvid_real_t m2;
    tvid_real_t m2_comp;
    tvid_real_t m2_mag;
    /* ... and the shadow that rebuilds it over each ma_len valid samples. */
    tvid_real_t sh_sum;
    tvid_real_t sh_sum_comp;
    tvid_real_t sh_m2;
    tvid_real_t sh_m2_comp;
    tvid_real_t sh_mag;
    uint32_t sh_count;
} tvid_detector_t;

/** What one detector step reports. */
typedef struct
{
    tvid_real_t centre;    /**< band centre used at this sample (0 when !band_valid) */
    bool band_valid;       /**< a centre existed and the sample was valid (sigma kinds: and
                                *   s was above the floor) */
    bool raw;              /**< raw detection at this sample */
    bool confirmed;        /**< a confirmed detection exists (latched) */
    bool confirmed_now;    /**< it was confirmed at this very sample */
    uint32_t onset;        /**< sample index of the confirmed run's start (valid if confirmed) */
    uint32_t confirmation; /**< sample index of its confirmation (valid if confirmed) */
} tvid_detection_t;

/**
 * @brief The validation tvid_detector_init() applies, without an instance.
 * @return TVID_OK or TVID_ERR_ARGUMENT. Cost O(1).
 */
tvid_status_t tvid_detect_config_check(const tvid_detect_config_t *cfg);

/**
 * @brief Validate @p cfg, copy it and reset the detector.
 * @return TVID_OK; TVID_ERR_ARGUMENT for null pointers, a non-finite or negative
 *         delta, a non-finite centre, a non-finite or negative threshold (CUSUM,
 *         CUSUM_SIGMA), an unknown kind/side, ma_len outside 1..TVID_MA_LEN_MAX
 *         (MA, CUSUM, MA_REL) or 2..TVID_MA_LEN_MAX (MA_SIGMA, CUSUM_SIGMA: one
 *         sample has no spread), or a zero centre (TICA_REL: no relative band).
 *         On failure @p det is untouched.
 * Cost: O(1). Memory: sizeof(tvid_detector_t), about TVID_MA_LEN_MAX reals, and 8
 * reals and a count for the sigma kinds' state (every kind has the same size).
 */
tvid_status_t tvid_detector_init(tvid_detector_t *det, const tvid_detect_config_t *cfg);

/** @brief Forget the trace and any detection; keep the configuration. Cost O(1). */
void tvid_detector_reset(tvid_detector_t *det);

/**
 * @brief Process sample p of the trace; valid == false marks it as missing.
 * Writes @p out when it is not NULL. A non-finite p counts as invalid.
 * Cost: O(1), about 20 flops (compensated add and remove; CUSUM 6 more; *_REL 2
 * more; MA_SIGMA and CUSUM_SIGMA about 110 more: the means as hi + lo (4 divisions,
 * 4 fma), the M2 update and its shadow's with their TwoSum/fma error terms, a
 * square root; CUSUM_SIGMA one more division). Constant time: no loop over the window,
 * whatever ma_len. Instructions per step of each kind on the Cortex-M4F: ASSURANCE.md, the
 * cost table (written by make target-cost). Cannot fail.
 */
void tvid_detector_step(tvid_detector_t *det, tvid_real_t p, bool valid, tvid_detection_t *out);

/**
 * @brief Current MA mean (TICA: the centre) in @p mean.
 * @return TVID_OK, or TVID_ERR_RANGE while the MA/CUSUM window is not yet full
 *         (@p mean then holds the mean of what it has, 0 when empty);
 *         TVID_ERR_ARGUMENT for null pointers. Cost O(1).
 */
tvid_status_t tvid_detector_centre(const tvid_detector_t *det, tvid_real_t *mean);

/**
 * @brief Current spread s of the window (sigma kinds: the population standard
 * deviation of the ring, the s of the next step's band) in @p s.
 * @return TVID_OK; TVID_ERR_RANGE while the window is not yet full (@p s then
 *         holds the spread of what it has, 0 when empty) or for a kind without s
 *         (@p s = 0); TVID_ERR_ARGUMENT for null pointers. Cost O(1).
 */
tvid_status_t tvid_detector_scale(const tvid_detector_t *det, tvid_real_t *s);

/**
 * @brief Invariant check: ring indices in range, MA sum finite and equal to the
 * exact sum of the ring within a small relative bound (O(ma_len) re-sum),
 * latched indices ordered; sigma kinds: M2 and its shadow finite, the shadow
 * count below ma_len, M2 equal to a two-pass sum of squared deviations of the
 * ring within 8 (n+2) eps (M2 + its update magnitude). @return TVID_OK, TVID_ERR_INVARIANT, or
 * TVID_ERR_ARGUMENT for null. Cost O(ma_len); never modifies the instance.
 */
tvid_status_t tvid_detector_check(const tvid_detector_t *det);

#ifdef __cplusplus
}
#endif

#endif /* TVID_DETECT_H */
