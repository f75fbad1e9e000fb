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
 * Two forms of the covariance update (tvid_rls_config_t.form), the same estimator in
 * exact arithmetic. Which one tvid_rls_config_default() (and so tvid_pipeline_config_default())
 * selects depends on the build, TVID_RLS_FORM_DEFAULT below:
 *
 *     tvid_real_t   TVID_WITH_RLS_UD   default form
 *     double        either             TVID_RLS_FORM_CONVENTIONAL (the paper's, bit-identical)
 *     float         1 (the default)    TVID_RLS_FORM_UD
 *     float         0                  TVID_RLS_FORM_CONVENTIONAL (the only form built)
 *
 * Why: in float the conventional update can leave P indefinite in reachable situations
 * (below), and then nothing downstream of P means anything; the UD form keeps P positive
 * definite by construction, for every input sequence, at a higher cost per step. In double
 * the conventional form is the paper's update and holds in the paper's regime, so double
 * keeps it and every double result is bit-identical to releases before this default. A
 * float build compiled without the UD form (TVID_WITH_RLS_UD 0, to leave its code out)
 * cannot select it, so its default is the conventional form, with the weakness below;
 * tvid_rls_config_check() accepts either default. Setting .form explicitly after
 * tvid_rls_config_default() overrides the default in any build.
 *
 * - TVID_RLS_FORM_CONVENTIONAL (the paper's; the default in double, and in float without
 *   the UD form): P itself is stored and updated
 *   as written above. Cheapest, and bit-identical to every earlier release. Its weakness
 *   is the subtraction P - K phi' P: it cancels once lambda / |phi|^2 is below about eps
 *   times the largest entry of P, and in float that leaves P indefinite in reachable
 *   situations (ASSURANCE.md, findings F1 and F4): inputs of amplitude ~20 in the first
 *   samples with the paper's P0 = 1e4 I; a stuck input (constant e and u), which drives
 *   the condition number of P past 1/eps; a plant that drifts (the paper's theta0 model,
 *   pole at z = 1, driven by e = +-1) after 6 000 to 20 000 samples. tvid_rls_check() then fails,
 *   and phi' P phi, hence the gain and the windup decision, lose their meaning.
 *
 * - TVID_RLS_FORM_UD (the default in float; built unless TVID_WITH_RLS_UD is 0,
 *   tvid_common.h; then this form fails the configuration check): Bierman's factorised update. P = U D U' with U unit upper
 *   triangular and D diagonal, and the update works on U and D directly (one pass over
 *   the columns of U, no subtraction of two large covariances). Each D_j is multiplied
 *   by beta_(j-1) / beta_j in (0, 1], where beta_0 = lambda and beta_j = beta_(j-1) +
 *   D_j f_j^2 (f = U' phi), and then by 1/lambda (or 1 while the windup guard holds):
 *   D stays positive because it is only ever multiplied by positive numbers, so P is
 *   positive definite by construction, whatever the conditioning. What rounding can
 *   still do is make such a product underflow; the update guards against that:
 *     - D floor: a D_j that would fall below TVID_RLS_UD_D_MIN (the smallest normal
 *       number of tvid_real_t) is set to it, and the sample is counted in ud_floors.
 *       A D_j that small means a direction known to better than 1e-38 (float): it
 *       takes inputs or factors near the overflow range, never the paper's regime.
 *     - Reset: when the update's result is not finite (an overflow of phi' P phi, of U or
 *       of theta: inputs or settings near the overflow range), or when a floored D would
 *       lift trace(P) over the cap, the result is not kept: theta keeps its value, U and D
 *       are reset to P0 (U = I, D = p0; the classical covariance reset), the sample still
 *       counts (k, delay line) but has not updated theta (tvid_rls_estimating() is false for
 *       it), and it is counted in ud_resets.
 *     Neither guard has fired in the tests of the paper's regime nor in fuzzing with inputs up
 *     to 1e4 (ASSURANCE.md); the white-box tests reach them with |u| ~ 1e19 (float).
 *   The windup guard is the same rule on trace(P) = sum_j D_j (1 + sum_(i<j) U_ij^2),
 *   taken from the updated factors: forgetting is suspended when it would lift that
 *   trace over trace_max; should rounding leave the trace above the cap, D is scaled
 *   back onto it. So in the UD form, for every sequence of accepted samples:
 *   U unit upper triangular and finite, TVID_RLS_UD_D_MIN <= D_j, theta finite,
 *   trace(P) <= trace_max to rounding -- what tvid_rls_check() verifies.
 *   Cost: 8 divisions instead of 1 and about 1.5 times the multiply-adds, straight-line
 *   code either way, and one more call level on the stack (instruction counts, code size and
 *   stack on the Cortex-M4F, for both forms: ASSURANCE.md, cost); memory:
 *   none extra (the factors live where P does), code in tvid_rls_ud.c. On well-conditioned data both forms give the same theta to a few ulps
 *   (measured against a long double oracle: 4e-15 relative in double, 1.6e-6 in float).
 *   When to choose it: whenever the estimator runs in float (hence the float default), or
 *   P0, the cap or the input range are large; it is the conventional form that F1 and F4
 *   break, not the estimator.
 *
 * Storage: in the conventional form p[][] holds P (exactly symmetric). In the UD form it
 * holds the factors: p[j][j] = D_j, p[i][j] = U_ij for i < j, and 0 below the diagonal
 * (U's unit diagonal is implied). Read P through tvid_rls_covariance() in either form.
 *
 * The instance owns the e/u delay line; call tvid_rls_step() once per sample.
 * Sample index k counts accepted samples from 0 (t = k T) and wraps after 2^32
 * samples (497 days at 100 Hz) without effect on the estimate. theta is updated
 * at every sample from k = start_sample on, once the delay line holds nk + 2 inputs.
 */
#ifndef TVID_RLS_H
#define TVID_RLS_H

#include <float.h>

#include "tvid_common.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TVID_RLS_NPARAM 4U
/** Delay-line length: e(k-nk-1) must still be held when e(k) arrives. */
#define TVID_RLS_DELAY_LEN ((uint32_t)TVID_NK_MAX + 2U)

/** Floor of the UD form's D_j: the smallest normal number of tvid_real_t. */
#if TVID_REAL_FLOAT
#define TVID_RLS_UD_D_MIN FLT_MIN
#else
#define TVID_RLS_UD_D_MIN DBL_MIN
#endif

/** How the covariance is stored and updated (see the file comment). */
typedef enum
{
    TVID_RLS_FORM_CONVENTIONAL = 0, /**< P itself, P <- (P - K phi' P) / lambda (the paper; default in double) */
    TVID_RLS_FORM_UD = 1            /**< Bierman's factors P = U D U', positive definite by construction (default in float) */
} tvid_rls_form_t;

/** The form tvid_rls_config_default() selects (see the file comment): UD in a float build
 * that has it, the paper's conventional update otherwise. */
#if TVID_REAL_FLOAT && TVID_WITH_RLS_UD
#define TVID_RLS_FORM_DEFAULT TVID_RLS_FORM_UD
#else
#define TVID_RLS_FORM_DEFAULT TVID_RLS_FORM_CONVENTIONAL
#endif

/** Estimator settings. tvid_rls_config_default() gives the paper's values. */
typedef struct
{
    tvid_real_t lambda;          /**< forgetting factor, 0 < lambda <= 1 (paper 0.99609) */
    tvid_real_t theta0[TVID_RLS_NPARAM]; /**< initial (a1 a2 b0 b1) (paper -1.85 0.85 0.08 -0.08) */
    tvid_real_t p0;              /**< initial covariance P0 = p0 I, p0 > 0 (paper 1e4) */
    tvid_real_t trace_max;       /**< windup cap on trace(P), >= tvid_rls_trace_max_default(p0) = 4 p0 (default 4 p0) */
    tvid_real_t input_limit;     /**< largest accepted |e|, |u| (default 1e4) */
    uint32_t nk;                 /**< input delay in samples, 1..TVID_NK_MAX (paper 28) */
    uint32_t start_sample;       /**< first sample index that updates theta (paper 300 = 3 s) */
    tvid_rls_form_t form;        /**< covariance update (default TVID_RLS_FORM_DEFAULT: UD in float, the paper's in double) */
} tvid_rls_config_t;

/** Estimator instance. Treat as opaque; read it through the accessors below. */
typedef struct
{
    tvid_rls_config_t cfg;
    tvid_real_t inv_lambda;                 /**< 1/lambda, so the hot path has one division */
    tvid_real_t theta[TVID_RLS_NPARAM];
    tvid_real_t p[TVID_RLS_NPARAM][TVID_RLS_NPARAM]; /**< P, or its U and D (UD form): see the file comment */
    tvid_real_t e_line[TVID_RLS_DELAY_LEN]; /**< ring buffer of past e */
    tvid_real_t u_prev[2];                  /**< u(k-1), u(k-2) */
    uint32_t e_head;                        /**< ring index where e(k) is written */
    uint32_t filled;                        /**< samples in the delay line since init/flush */
    uint32_t k;                             /**< accepted samples since init/reset */
    uint32_t updates;                       /**< theta updates since init/reset */
    uint32_t rejected;                      /**< rejected samples since init (kept by reset) */
    uint32_t windup_holds;                  /**< samples where forgetting was suspended */
    uint32_t ud_floors;                     /**< UD form: samples where a D_j was raised to TVID_RLS_UD_D_MIN */
    uint32_t ud_resets;                     /**< UD form: samples whose update failed (not finite): U, D reset to P0 */
    bool last_updated;                      /**< the last accepted sample updated theta */
    bool started;                           /**< k has reached start_sample since init/reset */
} tvid_rls_t;

/**
 * @brief Fill @p cfg with the paper's settings (lambda 0.99609, theta0
 * (-1.85 0.85 0.08 -0.08), P0 1e4 I, nk 28, start 300, trace cap 4e4, limit 1e4,
 * and the covariance form TVID_RLS_FORM_DEFAULT: the paper's conventional update in double,
 * the UD form in float, which keeps P positive definite where the conventional form in
 * float does not; the conventional form in a float build without the UD form).
 * Cost: O(1). Cannot fail.
 */
void tvid_rls_config_default(tvid_rls_config_t *cfg);

/**
 * @brief The windup cap that goes with an initial covariance p0 I: 4 p0, trace(P0). It is both
 * the default (tvid_rls_config_default() sets trace_max to it for its p0, and a caller that
 * changes p0 without choosing a cap sets trace_max = tvid_rls_trace_max_default(p0)) and the
 * smallest cap tvid_rls_config_check() accepts. Inf where 4 p0 overflows (a p0 then rejected).
 * Cost O(1). Cannot fail.
 */
tvid_real_t tvid_rls_trace_max_default(tvid_real_t p0);

/**
 * @brief The validation tvid_rls_init() applies, without an instance.
 * @return TVID_OK or TVID_ERR_ARGUMENT. Cost O(1).
 */
tvid_status_t tvid_rls_config_check(const tvid_rls_config_t *cfg);

/**
 * @brief Validate @p cfg, copy it into @p rls and reset the estimator.
 * @return TVID_OK; TVID_ERR_ARGUMENT for a null pointer, lambda outside (0, 1],
 *         p0 <= 0, trace_max < 4 p0, input_limit <= 0, nk outside 1..TVID_NK_MAX,
 *         any non-finite field, a form that is not a tvid_rls_form_t value, or the UD
 *         form with p0 < TVID_RLS_UD_D_MIN (a subnormal P0). On failure @p rls is left untouched.
 * Cost: O(TVID_NK_MAX). Memory: sizeof(tvid_rls_t), caller-owned.
 */
tvid_status_t tvid_rls_init(tvid_rls_t *rls, const tvid_rls_config_t *cfg);

/**
 * @brief Return to the just-initialised state: theta = theta0, P = p0 I (UD form:
 * U = I, D = p0), empty delay line, k = 0 and the windup and UD counters 0. The
 * rejection counter is kept. Cost: O(TVID_NK_MAX).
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
 * Cost: about 60 multiply-adds and one division, straight-line code (no loops); the
 * UD form about 90 multiply-adds and 8 divisions, straight-line too (Cortex-M4F counts of
 * both: ASSURANCE.md).
 */
tvid_status_t tvid_rls_step(tvid_rls_t *rls, tvid_real_t e, tvid_real_t u);

/** @brief true when the last accepted sample updated theta. Cost O(1). */
bool tvid_rls_estimating(const tvid_rls_t *rls);

/**
 * @brief Run-time invariant check: theta finite, ring indices in range, no update
 * before the start sample, and the covariance:
 * - conventional form: P finite, exactly symmetric, positive definite (Cholesky), trace(P)
 *   within the windup cap;
 * - UD form: U unit upper triangular (zeros below the diagonal) and finite, every D_j
 *   finite and >= TVID_RLS_UD_D_MIN, trace(U D U') within the windup cap. P is then
 *   positive definite by construction, however ill-conditioned.
 * @return TVID_OK or TVID_ERR_INVARIANT (TVID_ERR_ARGUMENT for null).
 * Cost: O(1) (a 4x4 Cholesky, or a pass over the factors). Never modifies the instance.
 */
tvid_status_t tvid_rls_check(const tvid_rls_t *rls);

/**
 * @brief The current covariance P (4x4, in the order of theta) into @p p_out, in either
 * form: a copy of P (conventional), or U D U' (UD form), computed on the upper triangle
 * and mirrored, so exactly symmetric. Its diagonal, the parameters' variances, is a sum
 * of positive terms in the UD form: positive and finite whenever tvid_rls_check() holds,
 * so sqrt(p_out[i][i]) is always a standard deviation. (The off-diagonal entries carry the
 * rounding of tvid_real_t: at extreme condition numbers p_out as a matrix need not pass a
 * Cholesky in float although the factored P is positive definite.)
 * @return TVID_OK; TVID_ERR_ARGUMENT for a null pointer (@p p_out then untouched).
 * Cost: O(1) (at most 30 multiply-adds). Never modifies the instance.
 */
tvid_status_t tvid_rls_covariance(const tvid_rls_t *rls, tvid_real_t p_out[TVID_RLS_NPARAM][TVID_RLS_NPARAM]);

#ifdef __cplusplus
}
#endif

#endif /* TVID_RLS_H */
