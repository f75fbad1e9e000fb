/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_sigma.h
 * @brief First-order standard deviations of Ke, Kedot, zeta_nm and omega_nm, and the
 * converging flag. Opt-in through tvid_pipeline_config_t.sigma.
 *
 * What P means under forgetting (derivation: docs/ESTIMATORS.md, "Uncertainty of the estimate"). The RLS
 * estimate minimises sum_k lambda^(N-k) (u_k - phi_k' theta)^2, and P is the inverse of the
 * weighted information sum_k lambda^(N-k) phi_k phi_k' (the prior P0 aside). P is therefore
 * not cov(theta): with white equation error of variance s^2,
 *
 *     cov(theta) = s^2 P Q P  ~=  s^2 (W2/W1) P,   Q = sum_k lambda^(2(N-k)) phi_k phi_k'
 *
 * for stationary regressors, with W1 = sum lambda^(N-k) and W2 = sum lambda^(2(N-k)). The
 * noise variance comes from the weighted residual sum with the same forgetting,
 * V = sum lambda^(N-k) eps_k epost_k (eps the a-priori, epost the a-posteriori residual, so
 * that eps epost = eps^2 lambda / (lambda + phi' P phi) is the exact recursion of the weighted
 * LS loss), and E[V] = s^2 (W1 - tr(P Q)) ~= s^2 (W1 - 4 W2/W1). Together:
 *
 *     cov(theta) ~= P V / (N_eff - 4),   N_eff = W1^2 / W2,
 *
 * N_eff the forgetting's effective sample size ((1 + lambda)/(1 - lambda) = 511 at the
 * paper's lambda in steady state; N at lambda = 1, where this is the textbook RSS/(N - p)).
 * The parameters' variances are then J cov(theta) J', J the Jacobian of tvid_d2c() at the
 * estimate (forward differences of tvid_d2c() itself, tvid_sigma_jacobian()).
 *
 * Assumptions, to read the figures by: white equation error (the simulator's remnant is
 * coloured: docs/ESTIMATORS.md gives the measured ratio of empirical to predicted spread),
 * regressors stationary over the memory (not true in the second after a sudden change),
 * first order (a sigma comparable to the distance from a domain boundary -- a pole near
 * z = 1 -- is no longer a standard deviation). The windup guard's unforgotten samples are
 * weighted as forgotten ones (they occur without excitation, where the sigma is large anyway).
 *
 * TVID_ESTIMATOR_IV: the sigma is that of the RLS-ARX estimate (its P and residual), mapped
 * through the Jacobian at the theta the retrieval saw (the IV's where it updated). It does not
 * describe the IV's own spread, which is larger (docs/ESTIMATORS.md: IQR of Kedot 13 to 33 %
 * above ARX's): the IV's P is not symmetric and not a covariance (tvid_iv.h).
 *
 * Converging: an estimate is flagged converging (not to be trusted yet) unless every watched
 * parameter is valid, has a computed sigma and sigma_i <= level_i |p_i| (levels relative to
 * the parameter, so one setting fits pilots of any gain). With sigma off it is never set.
 * The detectors do not read the flag; each can be gated on its own parameter's sigma instead
 * (tvid_pipeline_config_t.det_gate, tvid_pipeline.h).
 *
 * Measured (tests/python/test_sigma.py, Monte Carlo, empirical sd / predicted sigma, Ke Kedot
 * zeta omega): white equation error 0.92 1.02 0.98 0.98 (calibrated); the simulator's closed
 * loop at remnant ratio 0.15, remnant nm 4.8 3.8 2.6 3.6, stick-lp3 3.3 2.6 1.6 2.5 (the
 * coloured equation error makes the sigma too small: read it as a lower bound). The demo's
 * start-up transient (Ke -10.8 .. +4.2, t = 3.0 .. 3.4 s) is flagged converging until 3.69 s.
 *
 * Cost: Cortex-M4F (float, qemu -icount, make target-cost): the pipeline step with it 3678
 * instructions per estimating sample (without: 892), about four tvid_d2c() calls more; 1824 B of
 * text (tvid_sigma.c, the detectors' gates included), measured stack 280 B for the step. Memory: sizeof(tvid_sigma_t) in the
 * pipeline instance, 232 B in float (464 B double), scratch included: no stack, no heap.
 */
#ifndef TVID_SIGMA_H
#define TVID_SIGMA_H

#include "tvid_common.h"
#include "tvid_d2c.h"
#include "tvid_rls.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Default watched parameters: Ke and Kedot (bit i is tvid_param_t i). */
#define TVID_SIGMA_WATCH_DEFAULT ((1U << (uint32_t)TVID_PARAM_KE) | (1U << (uint32_t)TVID_PARAM_KEDOT))
/** All four parameters. */
#define TVID_SIGMA_WATCH_ALL 0x0FU

/** Settings (tvid_pipeline_config_t.sigma). */
typedef struct
{
    bool enabled;                         /**< false (default): no sigma, the paper's path, bit-identical */
    uint32_t watch;                       /**< parameters that decide converging, bits of tvid_param_t,
                                               within TVID_SIGMA_WATCH_ALL (TVID_SIGMA_WATCH_DEFAULT) */
    tvid_real_t level[TVID_PARAM_COUNT];  /**< converging while sigma_i > level_i |p_i|; finite, > 0
                                               (0.2 each: see docs/ESTIMATORS.md) */
} tvid_sigma_config_t;

/** State of the noise-variance estimate, and scratch (kept here, off the stack: the bus node's
 * call chain has 512 B). Treat as opaque. */
typedef struct
{
    tvid_real_t lambda;                 /**< the estimator's forgetting factor */
    tvid_real_t v;                      /**< V = sum lambda^(N-k) eps_k epost_k */
    tvid_real_t w1;                     /**< W1 = sum lambda^(N-k) */
    tvid_real_t w2;                     /**< W2 = sum lambda^(2(N-k)) */
    tvid_real_t u2;                     /**< u_prev[1] after the last accepted sample: u(k-2) of the next */
    tvid_real_t theta_prior[TVID_RLS_NPARAM]; /**< theta after the last accepted sample: before the next update */
    tvid_real_t phi[TVID_RLS_NPARAM];   /**< regressor of the last update */
    tvid_real_t p[TVID_RLS_NPARAM][TVID_RLS_NPARAM];   /**< P of the RLS */
    tvid_real_t jac[TVID_PARAM_COUNT][TVID_RLS_NPARAM]; /**< d(Ke Kedot zeta omega)/d theta */
    tvid_real_t probe_theta[TVID_RLS_NPARAM];
    tvid_d2c_t probe;
} tvid_sigma_t;

/** @brief Defaults: disabled, watch Ke and Kedot, level 0.2 for each parameter. Null is ignored. */
void tvid_sigma_config_default(tvid_sigma_config_t *cfg);

/**
 * @brief Validation: a disabled configuration is always valid; an enabled one needs watch
 * within TVID_SIGMA_WATCH_ALL and every level finite and > 0.
 * @return TVID_OK or TVID_ERR_ARGUMENT (also for null). Cost O(1).
 */
tvid_status_t tvid_sigma_config_check(const tvid_sigma_config_t *cfg);

/** @brief Empty the noise-variance estimate (V = W1 = W2 = 0), take the forgetting factor,
 * theta and u(k-1) of @p rls (just initialised, reset or flushed). Null is ignored. Cost O(1). */
void tvid_sigma_reset(tvid_sigma_t *s, const tvid_rls_t *rls);

/**
 * @brief After a tvid_rls_step() that updated theta with stick @p u: rebuild that update's
 * regressor phi(k) = (-u(k-1) -u(k-2) e(k-nk) e(k-nk-1)) (u(k-2) from s->u2), take the a-priori
 * residual with s->theta_prior and the a-posteriori one with the new theta, add their product
 * to V (a negative product, possible only through rounding, counts as 0) and forget V, W1, W2;
 * an overflow of V empties them. Cost O(1), no division.
 */
void tvid_sigma_observe(tvid_sigma_t *s, const tvid_rls_t *rls, tvid_real_t u);

/**
 * @brief The factor c of cov(theta) ~= c P: V / (N_eff - 4), N_eff = W1^2 / W2.
 * @return TVID_OK; TVID_ERR_RANGE while N_eff < 5 (too few samples for a variance: *@p c = 0);
 *         TVID_ERR_ARGUMENT for null. Cost: one division.
 */
tvid_status_t tvid_sigma_scale(const tvid_sigma_t *s, tvid_real_t *c);

/**
 * @brief Jacobian of tvid_d2c() at @p theta: jac[i][j] = d p_i / d theta_j for p = (Ke, Kedot,
 * zeta_nm, omega_nm), by forward differences of tvid_d2c() itself.
 * Steps: a1, a2 by 2^-7 (float) / 2^-20 (double) times |1 + a1 + a2| (the distance of the
 * nearest pole product from z = 1, the scale on which Ke and the poles move), in the direction
 * that moves 1 + a1 + a2 away from 0; b0, b1 by the same fraction of |b0| + |b1| (Ke and Kedot
 * are linear in b). Each step is the exactly representable difference (theta_j + h) - theta_j.
 * Truncation error about that fraction relative (0.8 % in float, 1e-6 in double; measured
 * against scipy in tests/python/test_sigma.py).
 * @param at     tvid_d2c(theta) (the caller has it).
 * @param probe  scratch for the perturbed retrievals (@p probe_theta 4 reals of scratch too).
 * @return bit i set when row i is valid: parameter i valid at @p theta and at all four probes,
 *         every entry finite; rows not valid are 0. 0 for a null pointer or t_s <= 0.
 * Cost: four tvid_d2c() calls (Cortex-M4F: docs/ESTIMATORS.md), no state, reentrant.
 */
uint8_t tvid_sigma_jacobian(const tvid_real_t theta[TVID_RLS_NPARAM], tvid_real_t t_s, const tvid_d2c_t *at,
                            tvid_real_t jac[TVID_PARAM_COUNT][TVID_RLS_NPARAM],
                            tvid_real_t probe_theta[TVID_RLS_NPARAM], tvid_d2c_t *probe);

/**
 * @brief sigma_i = sqrt(c J_i P J_i') for the rows in @p rows, J = s->jac, P = s->p.
 * @return the rows whose c J_i P J_i' is finite and >= 0 (P indefinite in float, finding
 *         F1, can make it negative); sigma of the others is 0. Cost O(1), 4 square roots.
 */
uint8_t tvid_sigma_map(const tvid_sigma_t *s, tvid_real_t c, uint8_t rows, tvid_real_t sigma[TVID_PARAM_COUNT]);

/**
 * @brief The gate rule (tvid_pipeline_config_t.det_gate, tvid_pipeline.h): does a detector on
 * @p param with gate @p gate see a sample whose retrieval is @p params and whose uncertainty
 * is @p sigma, @p sigma_valid (as in tvid_pipeline_output_t)? Open when @p gate is not > 0
 * (the gate off); otherwise when the parameter's sigma is valid (its bit in @p sigma_valid)
 * and sigma <= gate |p|; for TVID_PARAM_TL when both Ke's and Kedot's are, each relative to
 * its own gain. The pipeline applies exactly this to each gated detector before it steps;
 * a host that re-tunes gates on stored traces calls it too (the Python binding's gate_mask).
 * @return false also for a null pointer or an unknown @p param with the gate on. Cost O(1).
 */
bool tvid_sigma_gate_open(tvid_param_t param, tvid_real_t gate, const tvid_d2c_t *params,
                          const tvid_real_t sigma[TVID_PARAM_COUNT], uint8_t sigma_valid);

#ifdef __cplusplus
}
#endif

#endif /* TVID_SIGMA_H */
