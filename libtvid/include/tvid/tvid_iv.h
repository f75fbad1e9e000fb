/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_iv.h
 * @brief Closed-loop recursive instrumental variables (IV) for the ARX(2,2,nk) pilot model:
 * a bias-free companion of tvid_rls.
 *
 * Why. In closed loop the pilot's remnant reaches e through the vehicle, and with a
 * coloured remnant it is correlated with u(k-1), u(k-2) directly: RLS-ARX is biased
 * (studies/iv_study.py, remnant at the stick through a first-order low-pass, r = 0.15:
 * zeta_nm about x10, Ke -120 % after the change). IV replaces the regressor phi in the
 * gain by an instrument z that is correlated with phi but not with the remnant.
 *
 * Model (as tvid_rls.h): u(k) = phi(k)' theta + eps(k),
 *     theta = (a1 a2 b0 b1),  phi(k) = (-u(k-1) -u(k-2) e(k-nk) e(k-nk-1)).
 *
 * Instrument: the same regressor rebuilt from an auxiliary closed loop that is driven by
 * the forcing function ft alone, so it carries none of the remnant:
 *     z(k) = (-uh(k-1) -uh(k-2) eh(k-nk) eh(k-nk-1)),
 *     eh(k) = ft(k) - yh(k),
 *     uh(k) = -a1' uh(k-1) - a2' uh(k-2) + b0' eh(k-nk) + b1' eh(k-nk-1)   (auxiliary pilot),
 *     yh(k) = yh(k-1) + E (yh(k-1) - yh(k-2)) + d1 uh(k-1) + d2 uh(k-2)   (auxiliary CE).
 * The auxiliary pilot (a1' a2' b0' b1') is the latest plausible IV estimate (tvid_iv_plausible():
 * stable, both poles in the right half of the unit disc, positive static gain), theta_aux0
 * until there is one. The auxiliary controlled element is identified online, without bias,
 * by a 3-parameter RLS on the measured signals: in a target-tracking task y = ft - e is the
 * CE's output, a noise-free function of u (the remnant is inside u, not added to y), and
 * for Hc = Kc/(s^2 + wc s) under ZOH
 *     dy(k) = E dy(k-1) + d1 u(k-1) + d2 u(k-2),  dy(k) = y(k) - y(k-1),  E = exp(-wc T)
 * holds exactly. What the support computer must know, therefore: ft(k) at every sample
 * (the command shown to the pilot), that y = ft - e (a tracking task), and the CE's
 * structure (one integrator plus one real pole, one-sample input delay from the ZOH);
 * Kc and wc themselves are learnt (lambda_ce, about 1 s to re-converge after a sudden change).
 *
 * IV update (P is not symmetric):
 *     g = P z / (lambda + phi' P z);  theta += g (u - phi' theta);  P = (P - g phi' P) / lambda
 * With fixed instruments this equals the exponentially weighted batch IV solution
 *     theta = (sum_k lambda^(N-k) z phi' + lambda^N P0^-1)^-1 (sum_k lambda^(N-k) z u + lambda^N P0^-1 theta0)
 * (tests/c/test_iv.c checks it against long double).
 *
 * Guards, all counted (tvid_iv_t counters):
 * - degenerate instrument: the update is skipped when |lambda + phi' P z| <= 1e-6 (lambda +
 *   |phi| |P z|) or z'z <= z_min (no ft, or ft held at 0): event TVID_IV_DEGENERATE, theta and
 *   P untouched, the output is the caller's fallback estimate (the ARX theta);
 * - covariance bound, on |P| = sum_ij |P_ij|: no forgetting on a sample when the last update
 *   left |P| / lambda above p_max (decided before P is touched; P cannot wind up: with ft but
 *   no excitation |P| grows to about p_max and stays);
 * - reset: a non-finite update, |theta_i| > theta_limit or |P| > 10 p_max restarts the IV
 *   from the fallback theta (each entry clamped to +-theta_limit) with P = p0 I (event
 *   TVID_IV_RESET);
 * - auxiliary loop: when |uh| > guard RMS(u) + 1e-3 or |eh| > max(guard RMS(e) + 1e-3,
 *   2 |ft| + 1e-3) (RMS: running, 10 s time constant) the auxiliary loop restarts from rest;
 * - CE identification: trace(Pce) <= 3 p0_ce by the tvid_rls windup rule; when rounding
 *   takes Pce out of the positive-definite cone (float, inputs near the limit) it restarts
 *   at p0_ce I (leading principal minors tested per sample, counted in ce_resets).
 * - input samples that are NaN/Inf or beyond input_limit are rejected before anything is
 *   touched (state bit-identical, only the rejection counter moves).
 *
 * Measured (studies/iv_study.py, its numpy prototype of this algorithm; tests/python/test_iv.py
 * holds the C step to an independent oracle, tests/python/iv_oracle.py): remnant ratio 0.15,
 * 4 + 4 pilots (tune / holdout sets) x TV12F, TV12S, median over pilots of the window-median
 * error vs the simulator's truth, 20 s before the change / last 20 s; worst case over both sets:
 *     remnant       Ke        Kedot     zeta_nm   omega_nm  invalid   (RLS-ARX, same runs)
 *     nm + lp1      10.4 %    6.3 %     30 %      4.9 %     0.25 %    (Ke 18 %, Kedot 22 %, zeta 69 %, omega 26 %, 4.0 %)
 *     stick + lp3   12.1 %    4.9 %     15 %      1.8 %     0.38 %    (16 %, 18 %, 55 %, 21 %, 3.5 %)
 *     stick + lp1   8.3 %     14.7 %    310 %     137 %     16 %      (111 %, 52 %, 1046 %, 297 %, 21 %)
 * the stick + lp1 NM figures are the pre-change window (after the change: zeta 7 %, omega 4 %);
 * Kedot t90 after the adaptation midpoint 3.5 - 8.4 s (RLS-ARX 3.8 - 7.3 s), Ke t90 <= 1.04 s;
 * no divergence. Issue 11's targets (5 %, 20 %, t90 3 s, 2 % invalid) are not all met.
 *
 * Tracking options (opt-in; off, every output is bit-identical to a build without them;
 * studies/forgetting_study.py chose them, docs/ESTIMATORS.md measures them as "IV-T"):
 * - boost (boost_lambda > 0): the pilot's adaptation changes his gains, i.e. b0 and b1 with the
 *   neuromuscular A fixed, about 1.5 s after the vehicle changes. While the identified vehicle's
 *   one-step error exceeds 1 % of RMS(dy) (running, 10 s; not in the first 1000 samples, the CE
 *   model's own start-up) and for boost_samples after, P is scaled after the update by
 *   s_i s_j, s = (1/sqrt(lambda), 1/sqrt(lambda), 1/sqrt(boost_lambda), 1/sqrt(boost_lambda)):
 *   per-parameter forgetting of B only, a congruence with a positive diagonal (it keeps a
 *   symmetric P positive definite; here it is the vector-forgetting recursion of P/lambda).
 *   The p_max rule holds it as it holds lambda (decided with the largest s_i s_j).
 * - hold: an UPDATED sample whose theta is not tvid_iv_plausible() outputs the auxiliary pilot
 *   (the last plausible IV theta, once there has been one) instead; the IV's own state is not
 *   changed (counted in held). A held estimate is stale by construction: its share is the
 *   invalid share of the IV without hold (docs/ESTIMATORS.md).
 *
 * In the pipeline (tvid_pipeline.h, cfg.estimator = TVID_ESTIMATOR_IV): every accepted sample
 * that came with ft steps the IV after tvid_rls_step(), with the ARX theta of the same sample
 * as the fallback; the IV takes nk, start_sample and input_limit from the RLS's configuration
 * (tvid_iv_init()), so it never rejects what the RLS accepted. A sample without ft and tvid_pipeline_flush() call tvid_iv_flush() (the
 * instrument needs consecutive ft); tvid_pipeline_reset() calls tvid_iv_reset(). The IV keeps
 * its own e and instrument delay lines: only ft(k) enters, the delays act on eh.
 *
 * Cost: tvid_iv_step is straight-line apart from the auxiliary-loop restart (a bounded loop
 * over TVID_IV_DELAY_LEN, rare): about 200 multiply-adds and 2 divisions per sample, no square
 * root, independent of the data otherwise; the pipeline steps it through tvid_iv_step_valid(),
 * without the input checks it has already made. Instruction counts and code size on the
 * Cortex-M4F: ASSURANCE.md, the cost table (written by make target-cost); on the host:
 * BENCHMARKS.md. Memory: sizeof(tvid_iv_t), 2 (TVID_NK_MAX + 2) + 88 reals, 15 words and
 * 3 bools, padded; caller-owned.
 */
#ifndef TVID_IV_H
#define TVID_IV_H

#include "tvid_common.h"
#include "tvid_rls.h"

#ifdef __cplusplus
extern "C" {
#endif

#define TVID_IV_NPARAM 4U
/** Parameters of the auxiliary controlled element: (E d1 d2). */
#define TVID_IV_NCE 3U
/** Delay-line length of e and eh: lag nk + 1 must still be held when sample k arrives. */
#define TVID_IV_DELAY_LEN ((uint32_t)TVID_NK_MAX + 2U)

/** What one accepted sample did (tvid_iv_output_t.event). */
typedef enum
{
    TVID_IV_IDLE = 0,       /**< no update: before start_sample or while the delay line fills */
    TVID_IV_UPDATED = 1,    /**< theta updated; the output is the IV estimate */
    TVID_IV_DEGENERATE = 2, /**< instrument degenerate: update skipped, output = fallback */
    TVID_IV_RESET = 3       /**< an invariant broke: the IV restarted from the fallback, output = fallback */
} tvid_iv_event_t;

/** Estimator settings. tvid_iv_config_default() gives the values the IV was chosen with
 * (studies/iv_study.py). The model and the sample bookkeeping are not here: the IV takes them
 * from the RLS-ARX configuration it falls back on (tvid_iv_init(): nk, start_sample,
 * input_limit of a tvid_rls_config_t). */
typedef struct
{
    tvid_real_t lambda;                    /**< forgetting of theta, 0 < lambda <= 1 (0.99609) */
    tvid_real_t theta0[TVID_IV_NPARAM];    /**< initial theta (paper -1.85 0.85 0.08 -0.08) */
    tvid_real_t p0;                        /**< initial/reset P = p0 I, > 0 (1e2) */
    tvid_real_t p_max;                     /**< bound on |P| = sum |P_ij|, >= 4 p0 (1e6) */
    tvid_real_t theta_limit;               /**< |theta_i| beyond it resets the IV, > 0 (1e3) */
    tvid_real_t z_min;                     /**< z'z at or below it is a degenerate instrument, >= 0 (1e-12) */
    tvid_real_t theta_aux0[TVID_IV_NPARAM]; /**< auxiliary pilot until an estimate is plausible; must
                                                be plausible (Ke 0.09, Kedot 0.036, zeta 0.35,
                                                omega 11.25: -1.91211305 0.92427096 0.04427659 -0.04318238) */
    tvid_real_t lambda_ce;                 /**< forgetting of the CE identification, 0 < . <= 1 (0.995) */
    tvid_real_t p0_ce;                     /**< its initial covariance p0_ce I, > 0 (1e4) */
    tvid_real_t ce0[TVID_IV_NCE];          /**< initial (E d1 d2) (0.9 0 0) */
    tvid_real_t guard;                     /**< auxiliary-loop bound in running RMS, > 0 (20) */
    tvid_real_t boost_lambda;              /**< tracking option: forgetting of b0, b1 while the identified
                                                vehicle changes and boost_samples after; 0 = off (default),
                                                else 0 < . <= 1 (studies/forgetting_study.py: 0.98) */
    uint32_t boost_samples;                /**< length of the boost after the last trigger (300) */
    bool hold;                             /**< tracking option: an update that leaves theta implausible
                                                outputs the last plausible IV theta instead (false) */
} tvid_iv_config_t;

/** Estimator instance. Treat as opaque; read it through the accessors below. */
typedef struct
{
    tvid_iv_config_t cfg;
    uint32_t nk;                                   /**< input delay: the RLS configuration's nk */
    uint32_t start_sample;                         /**< first sample that updates theta: the RLS's */
    tvid_real_t input_limit;                       /**< largest accepted |e|, |u|, |ft|: the RLS's */
    tvid_real_t inv_lambda;
    tvid_real_t inv_lambda_ce;
    tvid_real_t theta[TVID_IV_NPARAM];
    tvid_real_t p[TVID_IV_NPARAM][TVID_IV_NPARAM]; /**< IV covariance, not symmetric */
    tvid_real_t p_norm;                            /**< |P| = sum |P_ij| after the last update/restart */
    tvid_real_t aux[TVID_IV_NPARAM];               /**< the auxiliary loop's pilot */
    tvid_real_t ce[TVID_IV_NCE];                   /**< (E d1 d2) of the auxiliary CE */
    tvid_real_t pce[TVID_IV_NCE][TVID_IV_NCE];     /**< its RLS covariance, exactly symmetric */
    tvid_real_t e_line[TVID_IV_DELAY_LEN];         /**< ring of past e */
    tvid_real_t eh_line[TVID_IV_DELAY_LEN];        /**< ring of past eh, same index as e_line */
    tvid_real_t u_prev[2];                         /**< u(k-1), u(k-2) */
    tvid_real_t y_prev[2];                         /**< y(k-1), y(k-2), y = ft - e */
    tvid_real_t uh_prev[2];                        /**< uh(k-1), uh(k-2) */
    tvid_real_t yh_prev[2];                        /**< yh(k-1), yh(k-2) */
    tvid_real_t ms_e;                              /**< running mean square of e */
    tvid_real_t ms_u;                              /**< running mean square of u */
    uint32_t head;                                 /**< ring index of sample k */
    uint32_t filled;                               /**< samples in the delay lines since init/flush */
    uint32_t k;                                    /**< accepted samples since init/reset */
    uint32_t updates;                              /**< theta updates since init/reset */
    uint32_t degenerate;                           /**< samples with a degenerate instrument */
    uint32_t resets;                               /**< IV restarts from the fallback */
    uint32_t holds;                                /**< samples where forgetting was suspended (p_max) */
    uint32_t aux_restarts;                         /**< auxiliary-loop restarts (guard) */
    uint32_t ce_resets;                            /**< Pce restarts (lost positive definiteness) */
    uint32_t rejected;                             /**< rejected samples since init (kept by reset) */
    tvid_iv_event_t last_event;
    bool started;
    tvid_real_t inv_boost_ab;                      /**< 1/sqrt(lambda boost_lambda) (boost on) */
    tvid_real_t inv_boost_b;                       /**< 1/boost_lambda (boost on) */
    tvid_real_t ms_dy;                             /**< running mean square of dy (boost on) */
    uint32_t boost_left;                           /**< samples of boost still to run */
    uint32_t boosted;                              /**< updates made with the boost */
    uint32_t held;                                 /**< UPDATED samples whose output was the held theta */
    bool aux_estimated;                            /**< aux holds an IV estimate (not theta_aux0) */
} tvid_iv_t;

/** One sample's result. */
typedef struct
{
    tvid_real_t theta[TVID_IV_NPARAM]; /**< the estimate to use: the IV theta, or the fallback
                                            on a DEGENERATE or RESET sample */
    tvid_iv_event_t event;
    bool estimating;                   /**< event is UPDATED, DEGENERATE or RESET (a retrieval is due) */
} tvid_iv_output_t;

/** @brief Fill @p cfg with the defaults listed in tvid_iv_config_t. Cost O(1). Cannot fail. */
void tvid_iv_config_default(tvid_iv_config_t *cfg);

/**
 * @brief The validation tvid_iv_init() applies, without an instance.
 * @return TVID_OK or TVID_ERR_ARGUMENT (null, a non-finite field, a range in
 *         tvid_iv_config_t violated, theta_aux0 not plausible). Cost O(1).
 */
tvid_status_t tvid_iv_config_check(const tvid_iv_config_t *cfg);

/**
 * @brief Validate @p cfg and @p arx, copy @p cfg and reset. @p arx is the configuration of the
 * RLS-ARX estimator the IV runs beside and falls back on (tvid_pipeline_init() passes its own
 * cfg.rls): the IV takes from it the model structure nk, start_sample and input_limit (it accepts
 * exactly the e and u the RLS accepts, and ft within the same limit), so the two cannot disagree;
 * the rest of @p arx (its forgetting, P0, theta0, form) is the RLS's own and is not used.
 * @return TVID_OK or TVID_ERR_ARGUMENT (a null pointer, @p cfg failing tvid_iv_config_check(),
 *         @p arx failing tvid_rls_config_check()); @p iv untouched on failure.
 * Cost O(TVID_NK_MAX). Memory: sizeof(tvid_iv_t), caller-owned.
 */
tvid_status_t tvid_iv_init(tvid_iv_t *iv, const tvid_iv_config_t *cfg, const tvid_rls_config_t *arx);

/**
 * @brief Back to the just-initialised state (theta0, P = p0 I, theta_aux0, ce0, empty
 * delay lines, counters zero except rejected). Cost O(TVID_NK_MAX). Null is ignored.
 */
void tvid_iv_reset(tvid_iv_t *iv);

/**
 * @brief After a gap, or a sample that came without ft: empty the delay lines and
 * restart the auxiliary loop from rest; theta, P, the CE model and the counters are kept.
 * Updates pause until nk + 2 fresh samples have arrived. Cost O(TVID_NK_MAX). Null is ignored.
 */
void tvid_iv_flush(tvid_iv_t *iv);

/**
 * @brief Take sample k: tracking error e(k), stick u(k), forcing function ft(k) (same unit
 * as e), and the fallback estimate (the ARX theta of the same sample; NULL or a non-finite
 * entry: theta0 is used).
 * @param out written in full when not NULL (on rejection: event IDLE, not estimating,
 *            theta = the current IV theta).
 * @return TVID_OK when accepted; TVID_ERR_NONFINITE (any of e, u, ft NaN/Inf) or
 *         TVID_ERR_RANGE (beyond input_limit) when rejected, state untouched but the
 *         rejection counter; TVID_ERR_ARGUMENT for a null @p iv.
 * Cost: see the file comment.
 */
tvid_status_t tvid_iv_step(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                           const tvid_real_t fallback[TVID_IV_NPARAM], tvid_iv_output_t *out);

/**
 * @brief tvid_iv_step() of a sample the caller has validated itself, without the input checks
 * and without the output copy (tvid_pipeline.c: tvid_rls has accepted e and u, and ft has passed
 * the RLS input limit, which is the IV's).
 * Preconditions (not checked): @p iv initialised, @p fallback and @p event not null, e, u, ft
 * finite and within the input limit. A non-finite @p fallback entry: theta0 is used in the IV's
 * state, as in tvid_iv_step().
 * Stores the event in *@p event and iv->last_event.
 * @return the estimate to retrieve from: on UPDATED iv->theta (iv->aux where the hold option
 *         holds it), on any other event @p fallback. Cost: tvid_iv_step()'s less its checks.
 */
const tvid_real_t *tvid_iv_step_valid(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                      const tvid_real_t fallback[TVID_IV_NPARAM], tvid_iv_event_t *event);

/**
 * @brief The auxiliary loop's acceptance test of a pilot estimate: a1 < 0 < a2 < 0.999,
 * -a1 < 1 + a2 - 1e-4 (stable, poles in the right half of the unit disc), b0 + b1 > 0.
 * false for a null or non-finite @p theta. Cost O(1).
 */
bool tvid_iv_plausible(const tvid_real_t theta[TVID_IV_NPARAM]);

/**
 * @brief Run-time invariant check: theta, P, aux, CE model finite; Pce exactly symmetric,
 * positive definite, trace <= 3 p0_ce (rounding margin); |P| = sum |P_ij| <= 10 p_max and
 * equal to p_norm; aux plausible;
 * |theta_i| <= theta_limit; ring indices in range; no update before the start sample.
 * @return TVID_OK, TVID_ERR_INVARIANT, or TVID_ERR_ARGUMENT for null. Never modifies @p iv.
 * Cost O(1).
 */
tvid_status_t tvid_iv_check(const tvid_iv_t *iv);

#ifdef __cplusplus
}
#endif

#endif /* TVID_IV_H */
