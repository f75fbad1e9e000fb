/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_rls.h
 * @brief Recursive least squares for the ARX(2,2,nk) pilot model, exponential forgetting.
 *
 * Model (MATLAB arx([2 2 nk]) convention, B starts at lag nk):
 *
 *     u(k) = -a1 u(k-1) - a2 u(k-2) + b0 e(k-nk) + b1 e(k-nk-1) + eps(k)
 *     theta = (a1 a2 b0 b1),  phi(k) = (-u(k-1) -u(k-2) e(k-nk) e(k-nk-1))
 *
 * Update, with forgetting factor lambda:
 *
 *     K = P phi / (lambda + phi' P phi);  theta += K (u - phi' theta);
 *     P = (P - K phi' P) / lambda
 *
 * Numerics that are part of the contract:
 * - P is kept exactly symmetric: one triangle is computed and mirrored.
 * - Windup guard: with no excitation P grows by 1/lambda per sample. When the
 *   trace of the forgotten P would exceed trace_max, forgetting is suspended for
 *   that sample (P is not divided by lambda), so trace(P) <= trace_max forever.
 * - Input samples that are NaN/Inf, or beyond input_limit in magnitude, are
 *   rejected before anything is touched: the state is bit-identical afterwards
 *   and only the rejection counter moves.
 *
 * The instance owns the e/u delay line; call tvid_rls_step() once per sample.
 * Sample index k counts accepted samples from 0 (t = k T) and wraps after 2^32
 * samples (497 days at 100 Hz) without effect on the estimate. theta is updated
 * at every sample from k = start_sample on, once the delay line holds nk + 2 inputs.
 */
#ifndef TVID_RLS_H
#define TVID_RLS_H

#include "tvid_common.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TVID_RLS_NPARAM 4U
/** Delay-line length: e(k-nk-1) must still be held when e(k) arrives. */
#define TVID_RLS_DELAY_LEN ((uint32_t)TVID_NK_MAX + 2U)

/** Estimator settings. tvid_rls_config_default() gives the paper's values. */
typedef struct
{
    tvid_real_t lambda;          /**< forgetting factor, 0 < lambda <= 1 (paper 0.99609) */
    tvid_real_t theta0[TVID_RLS_NPARAM]; /**< initial (a1 a2 b0 b1) (paper -1.85 0.85 0.08 -0.08) */
    tvid_real_t p0;              /**< initial covariance P0 = p0 I, p0 > 0 (paper 1e4) */
    tvid_real_t trace_max;       /**< windup cap on trace(P), >= 4 p0 (default 4 p0) */
    tvid_real_t input_limit;     /**< largest accepted |e|, |u| (default 1e4) */
    uint32_t nk;                 /**< input delay in samples, 1..TVID_NK_MAX (paper 28) */
    uint32_t start_sample;       /**< first sample index that updates theta (paper 300 = 3 s) */
} tvid_rls_config_t;

/** Estimator instance. Treat as opaque; read it through the accessors below. */
typedef struct
{
    tvid_rls_config_t cfg;
    tvid_real_t inv_lambda;                 /**< 1/lambda, so the hot path has one division */
    tvid_real_t theta[TVID_RLS_NPARAM];
    tvid_real_t p[TVID_RLS_NPARAM][TVID_RLS_NPARAM];
    tvid_real_t e_line[TVID_RLS_DELAY_LEN]; /**< ring buffer of past e */
    tvid_real_t u_prev[2];                  /**< u(k-1), u(k-2) */
    uint32_t e_head;                        /**< ring index where e(k) is written */
    uint32_t filled;                        /**< samples in the delay line since init/flush */
    uint32_t k;                             /**< accepted samples since init/reset */
    uint32_t updates;                       /**< theta updates since init/reset */
    uint32_t rejected;                      /**< rejected samples since init (kept by reset) */
    uint32_t windup_holds;                  /**< samples where forgetting was suspended */
    bool last_updated;                      /**< the last accepted sample updated theta */
    bool started;                           /**< k has reached start_sample since init/reset */
} tvid_rls_t;

/**
 * @brief Fill @p cfg with the paper's settings (lambda 0.99609, theta0
 * (-1.85 0.85 0.08 -0.08), P0 1e4 I, nk 28, start 300, trace cap 4e4, limit 1e4).
 * Cost: O(1). Cannot fail.
 */
void tvid_rls_config_default(tvid_rls_config_t *cfg);

/**
 * @brief The validation tvid_rls_init() applies, without an instance.
 * @return TVID_OK or TVID_ERR_ARGUMENT. Cost O(1).
 */
tvid_status_t tvid_rls_config_check(const tvid_rls_config_t *cfg);

/**
 * @brief Validate @p cfg, copy it into @p rls and reset the estimator.
 * @return TVID_OK; TVID_ERR_ARGUMENT for a null pointer, lambda outside (0, 1],
 *         p0 <= 0, trace_max < 4 p0, input_limit <= 0, nk outside 1..TVID_NK_MAX,
 *         or any non-finite field. On failure @p rls is left untouched.
 * Cost: O(TVID_NK_MAX). Memory: sizeof(tvid_rls_t), caller-owned.
 */
tvid_status_t tvid_rls_init(tvid_rls_t *rls, const tvid_rls_config_t *cfg);

/**
 * @brief Return to the just-initialised state: theta = theta0, P = p0 I, empty
 * delay line, k = 0. The rejection counter is kept. Cost: O(TVID_NK_MAX).
 */
void tvid_rls_reset(tvid_rls_t *rls);

/**
 * @brief Empty the delay line but keep theta and P: updates pause until nk + 2
 * fresh samples have arrived. Use it after a gap in the input stream so that no
 * regressor mixes samples from both sides of the gap. k keeps counting.
 * Cost: O(1).
 */
void tvid_rls_flush(tvid_rls_t *rls);

/**
 * @brief Take sample k: e(k) (tracking error) and u(k) (stick), update theta.
 * @return TVID_OK when accepted (whether or not theta was updated);
 *         TVID_ERR_NONFINITE or TVID_ERR_RANGE when rejected (state untouched,
 *         rejection counter incremented); TVID_ERR_ARGUMENT for a null @p rls.
 * Cost: about 60 multiply-adds and one division, straight-line code (no loops).
 */
tvid_status_t tvid_rls_step(tvid_rls_t *rls, tvid_real_t e, tvid_real_t u);

/** @brief true when the last accepted sample updated theta. Cost O(1). */
bool tvid_rls_estimating(const tvid_rls_t *rls);

/**
 * @brief Run-time invariant check: theta and P finite, P exactly symmetric,
 * P positive definite (Cholesky), trace(P) within the windup cap, ring
 * indices in range, no update before the start sample. @return TVID_OK or TVID_ERR_INVARIANT (TVID_ERR_ARGUMENT for null).
 * Cost: O(1) (a 4x4 Cholesky). Never modifies the instance.
 */
tvid_status_t tvid_rls_check(const tvid_rls_t *rls);

#ifdef __cplusplus
}
#endif

#endif /* TVID_RLS_H */
