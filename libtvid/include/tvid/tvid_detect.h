/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_detect.h
 * @brief Adaptation detectors on one parameter trace: moving-average (MA) and
 * time-invariant condition average (TICA) bands, and a CUSUM on the deviation
 * from the moving average, each with a dwell time.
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
 */
#ifndef TVID_DETECT_H
#define TVID_DETECT_H

#include "tvid_common.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum
{
    TVID_DETECT_TICA = 0, /**< fixed centre */
    TVID_DETECT_MA = 1,   /**< moving average of the trace itself */
    TVID_DETECT_CUSUM = 2 /**< CUSUM of the deviation from the moving average */
} tvid_detect_kind_t;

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
    tvid_real_t delta;     /**< band half-width, >= 0 (paper: Ke 0.06, Kedot 0.02); CUSUM slack */
    tvid_real_t centre;    /**< TICA centre (ignored otherwise) */
    tvid_real_t threshold; /**< CUSUM decision interval h, >= 0 (ignored otherwise) */
    uint32_t dwell;        /**< dT in samples (paper 3 s = 300) */
    uint32_t ma_len;       /**< window n_s, 1..TVID_MA_LEN_MAX (paper 1500; ignored by TICA) */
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
} tvid_detector_t;

/** What one detector step reports. */
typedef struct
{
    tvid_real_t centre;    /**< band centre used at this sample (0 when !band_valid) */
    bool band_valid;       /**< a centre existed and the sample was valid */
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
 *         delta, a non-finite centre, a non-finite or negative threshold (CUSUM),
 *         an unknown kind/side, or ma_len outside 1..TVID_MA_LEN_MAX (MA, CUSUM).
 *         On failure @p det is untouched.
 * Cost: O(1). Memory: sizeof(tvid_detector_t), about TVID_MA_LEN_MAX reals.
 */
tvid_status_t tvid_detector_init(tvid_detector_t *det, const tvid_detect_config_t *cfg);

/** @brief Forget the trace and any detection; keep the configuration. Cost O(1). */
void tvid_detector_reset(tvid_detector_t *det);

/**
 * @brief Process sample p of the trace; valid == false marks it as missing.
 * Writes @p out when it is not NULL. A non-finite p counts as invalid.
 * Cost: O(1), about 20 flops (compensated add and remove; CUSUM 6 more). Cannot fail.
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
 * @brief Invariant check: ring indices in range, MA sum finite and equal to the
 * exact sum of the ring within a small relative bound (O(ma_len) re-sum),
 * latched indices ordered. @return TVID_OK, TVID_ERR_INVARIANT, or
 * TVID_ERR_ARGUMENT for null. Cost O(ma_len); never modifies the instance.
 */
tvid_status_t tvid_detector_check(const tvid_detector_t *det);

#ifdef __cplusplus
}
#endif

#endif /* TVID_DETECT_H */
