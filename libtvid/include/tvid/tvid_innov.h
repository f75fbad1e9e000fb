/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_innov.h
 * @brief Adaptation detection in the innovations of a reference ARX model: a directional,
 * self-normalised score test that never forms Ke or Kedot.
 *
 * The parameter detectors (tvid_detect.h) watch a gain retrieved from the fast estimate; its
 * spread is mostly estimation noise, amplified by an ill-conditioned retrieval. This detector
 * tests the ARX model itself. At sample k, with phi(k) the regressor of tvid_rls.h:
 *
 *     reference   theta_r(k)  the theta of a slow reference RLS (cfg.ref: the same model with
 *                             a long memory), as it was `delay_bins` bin ends ago: a snapshot
 *                             is taken every `bin_len` estimating samples into a ring, so the
 *                             reference has not yet seen a change younger than that delay
 *     innovation  eps(k)    = u(k) - phi(k)' theta_r(k)
 *     score       S_j(k)    = lambda_s S_j(k-1) + (d_j' phi(k)) eps(k),   j = 0 .. n_dirs-1
 *     its scale   V_j(k)    = sum_i (1 - lambda_v) lambda_v^(k-i) S_j(i)^2 / W(k),
 *                 W(k)      = 1 - lambda_v^n(k)    (n(k): scored samples; unbiased from the start)
 *     statistic   T(k)      = max_j S_j(k) / sqrt(V_j(k - delay))   over the directions with S_j > 0
 *
 * S_j is the gradient of the reference model's exponentially weighted squared error in the
 * direction d_j of theta space: it drifts away from zero when the pilot's ARX parameters move
 * along d_j, and stays centred while the reference still fits. V_j is its own mean square,
 * taken from the ring too, as it was `delay_bins` bin ends ago (so a change does not inflate
 * the scale it is judged by for that long). Dividing by it makes T free of the units of e and
 * u, of the pilot's gain and of the residual's colour (V_j is the variance of the windowed
 * score itself, autocorrelation included), so one threshold transfers between pilots. The
 * test is one-sided along each d_j: d_j points the way an adaptation moves theta (the mean
 * change of the identified theta over a training cohort; a bank of up to TVID_INNOV_DIRS_MAX
 * directions covers pilots unlike the training ones).
 *
 * Decision, as the parameter detectors: raw(k) = valid(k) && T(k) > threshold; an onset is
 * the first sample of a run of raw samples, confirmed after `dwell` consecutive ones;
 * latched: after a confirmation the detector keeps reporting it until reset. Nothing is
 * raised before sample `detect_start`. valid(k) needs the ring full (delay_bins snapshots
 * after `ref_warm` estimating samples of the reference) and a delayed scale that has seen
 * `v_warm` scored samples: with every sample estimating from ref.start_sample on, the first
 * valid sample is
 *     ref.start_sample + ref_warm + (2 delay_bins - 1 + ceil(v_warm / bin_len)) bin_len
 * (4400, 44 s at 100 Hz, with the defaults), silent before by design.
 *
 * The reference RLS is this module's own instance (tvid_rls.h), stepped with the same e and
 * u, so the detector is independent of the pipeline's estimator and of its settings; a
 * sample the reference rejects is rejected here too, with nothing changed but the counter.
 *
 * Memory: sizeof(tvid_innov_t), caller-owned, no heap: the reference tvid_rls_t plus
 * TVID_INNOV_DELAY_MAX x (TVID_RLS_NPARAM + TVID_INNOV_DIRS_MAX) reals of ring.
 * Cost per sample: one tvid_rls_step() of the reference (its form's cost) and, while
 * scoring, 4 multiply-adds for the innovation, then per direction 7 multiply-adds and one
 * division, and one square root; at a bin end, one snapshot (TVID_RLS_NPARAM + n_dirs
 * copies and a division per direction). Constant time, no loop over the ring.
 * Cortex-M4F counts: ASSURANCE.md, the cost table.
 */
#ifndef TVID_INNOV_H
#define TVID_INNOV_H

#include "tvid_common.h"
#include "tvid_rls.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifndef TVID_INNOV_DIRS_MAX
#define TVID_INNOV_DIRS_MAX 4U /**< directions in one detector's bank */
#endif
#ifndef TVID_INNOV_DELAY_MAX
#define TVID_INNOV_DELAY_MAX 32U /**< largest delay_bins: the ring's length */
#endif

/** Settings; tvid_innov_config_default() fills them (one direction, which the caller sets). */
typedef struct
{
    tvid_rls_config_t ref;    /**< the reference RLS (default: the paper's, lambda 0.9995: a 20 s memory) */
    tvid_real_t dir[TVID_INNOV_DIRS_MAX][TVID_RLS_NPARAM]; /**< d_j in theta order (a1 a2 b0 b1), finite, not 0 */
    uint32_t n_dirs;          /**< directions in use, 1..TVID_INNOV_DIRS_MAX (default 1; dir[0] = 0: set it) */
    uint32_t bin_len;         /**< estimating samples between snapshots, >= 1 (default 100: 1 s at 100 Hz) */
    uint32_t delay_bins;      /**< snapshots between the reference and the test, 1..TVID_INNOV_DELAY_MAX (6) */
    uint32_t ref_warm;        /**< reference estimating samples before the first snapshot (1500) */
    uint32_t v_warm;          /**< scored samples before the scale counts, >= 1 (1500) */
    tvid_real_t lambda_s;     /**< score window, 0 < lambda_s < 1 (0.99: a 1 s memory) */
    tvid_real_t lambda_v;     /**< scale memory, 0 < lambda_v < 1 (0.9998: 50 s) */
    tvid_real_t threshold;    /**< on T, > 0 and finite, in units of the score's own sd (6) */
    uint32_t dwell;           /**< consecutive raw samples to confirm, >= 1 (50: 0.5 s) */
    uint32_t detect_start;    /**< first sample index (of accepted samples) that may raise (0) */
} tvid_innov_config_t;

/** What one sample produced. */
typedef struct
{
    tvid_real_t stat;         /**< T(k); 0 where not valid */
    uint32_t dir;             /**< the direction that gave T (0 where not valid) */
    bool valid;               /**< T is defined at this sample */
    bool raw;                 /**< valid and T above the threshold, from detect_start on */
    bool detected;            /**< a confirmed detection exists (latched) */
    uint32_t onset;           /**< sample index of the confirmed run's first raw sample */
    uint32_t confirmation;    /**< sample index where it was confirmed (onset + dwell - 1) */
} tvid_innov_output_t;

/** Instance. Treat as opaque; read it through tvid_innov_step()'s output. */
typedef struct
{
    tvid_innov_config_t cfg;
    tvid_rls_t ref;                                        /**< the reference estimator */
    tvid_real_t ring_theta[TVID_INNOV_DELAY_MAX][TVID_RLS_NPARAM]; /**< reference snapshots */
    tvid_real_t ring_v[TVID_INNOV_DELAY_MAX][TVID_INNOV_DIRS_MAX]; /**< V_j at each snapshot */
    uint32_t ring_n[TVID_INNOV_DELAY_MAX];                 /**< scored samples at each snapshot */
    tvid_real_t s[TVID_INNOV_DIRS_MAX];                    /**< scores S_j */
    tvid_real_t v2[TVID_INNOV_DIRS_MAX];                   /**< sum of (1 - lambda_v) lambda_v^. S_j^2 */
    tvid_real_t decay;                                     /**< lambda_v^n, for W = 1 - decay */
    uint32_t head;                                         /**< ring slot of the oldest snapshot */
    uint32_t snapshots;                                    /**< snapshots taken, saturating at delay_bins */
    uint32_t ref_updates;                                  /**< reference estimating samples, saturating */
    uint32_t in_bin;                                       /**< estimating samples since the last snapshot */
    uint32_t scored;                                       /**< samples scored since the ring filled */
    uint32_t run;                                          /**< consecutive raw samples */
    uint32_t k;                                            /**< accepted samples since init/reset */
    uint32_t rejected;                                     /**< rejected samples (kept by reset) */
    tvid_innov_output_t out;                               /**< the last sample's output */
} tvid_innov_t;

/**
 * @brief Fill @p cfg with the defaults above: the paper's RLS with lambda 0.9995 as the
 * reference, one direction left at 0 (tvid_innov_config_check() rejects it until set).
 * Cost O(1). Cannot fail.
 */
void tvid_innov_config_default(tvid_innov_config_t *cfg);

/**
 * @brief The validation tvid_innov_init() applies.
 * @return TVID_OK, or TVID_ERR_ARGUMENT for a null pointer, a reference the RLS rejects
 *         (tvid_rls_config_check()), n_dirs outside 1..TVID_INNOV_DIRS_MAX, a direction in
 *         use that is all zero or not finite, bin_len 0, delay_bins outside
 *         1..TVID_INNOV_DELAY_MAX, v_warm or dwell 0, lambda_s or lambda_v outside (0, 1),
 *         a threshold not > 0 or not finite. Cost O(TVID_INNOV_DIRS_MAX).
 */
tvid_status_t tvid_innov_config_check(const tvid_innov_config_t *cfg);

/**
 * @brief Validate @p cfg, copy it into @p inn and reset. On failure @p inn is untouched.
 * @return TVID_OK or TVID_ERR_ARGUMENT (as tvid_innov_config_check(), or a null @p inn).
 * Cost O(TVID_NK_MAX + TVID_INNOV_DELAY_MAX).
 */
tvid_status_t tvid_innov_init(tvid_innov_t *inn, const tvid_innov_config_t *cfg);

/**
 * @brief Back to the just-initialised state (the reference RLS reset, the ring emptied, no
 * detection); the rejection counter is kept. Cost O(TVID_NK_MAX + TVID_INNOV_DELAY_MAX).
 */
void tvid_innov_reset(tvid_innov_t *inn);

/**
 * @brief After a gap in the input stream: empty the reference's delay line (tvid_rls_flush()),
 * keep its theta, the ring, the scores and the detection. The next nk + 1 samples refill it
 * and are not scored (their statistic is not valid), so no innovation mixes samples from
 * both sides of the gap. Cost O(1). A null @p inn is ignored.
 */
void tvid_innov_flush(tvid_innov_t *inn);

/**
 * @brief Take sample k: e(k) and u(k), as given to the pipeline's estimator.
 * @param out  optional (NULL: not written): this sample's output.
 * @return TVID_OK when accepted; TVID_ERR_NONFINITE or TVID_ERR_RANGE when the reference
 *         rejects the sample (nothing changes but the rejection counter; @p out then holds
 *         the previous sample's output); TVID_ERR_ARGUMENT for a null @p inn.
 * Cost: see the file comment; constant time.
 */
tvid_status_t tvid_innov_step(tvid_innov_t *inn, tvid_real_t e, tvid_real_t u, tvid_innov_output_t *out);

/**
 * @brief Run-time invariant check: the reference's own (tvid_rls_check()), ring indices and
 * counters in range, every score, scale and snapshot finite, scales >= 0, decay in [0, 1],
 * a detection consistent (confirmation = onset + dwell - 1, not before detect_start).
 * @return TVID_OK, TVID_ERR_INVARIANT, or TVID_ERR_ARGUMENT for null. Cost
 * O(TVID_INNOV_DELAY_MAX). Never modifies the instance.
 */
tvid_status_t tvid_innov_check(const tvid_innov_t *inn);

#ifdef __cplusplus
}
#endif

#endif /* TVID_INNOV_H */
