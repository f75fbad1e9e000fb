/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_pipeline.h
 * @brief The per-sample chain: RLS-ARX estimate -> inverse ZOH -> detector bank.
 *
 * One call per 100 Hz sample:
 *
 *     tvid_pipeline_t pl;                 // caller-owned, e.g. static
 *     tvid_pipeline_config_t cfg;
 *     tvid_pipeline_config_default(&cfg); // paper settings, MA on Ke and Kedot
 *     (void)tvid_pipeline_init(&pl, &cfg);
 *     for (;;) {
 *         tvid_pipeline_output_t out;
 *         if (tvid_pipeline_step(&pl, e, u, &out) == TVID_OK && out.det[1].confirmed_now) { ... }
 *     }
 *
 * Parameters are valid only while the estimator is updating (k >= start_sample)
 * and the retrieval succeeded; detectors receive invalid samples as missing.
 * Detectors also ignore samples before detect_start.
 *
 * Forcing function (optional third input). On an aircraft ft is the command the
 * pilot follows; it is uncorrelated with the pilot's remnant, which makes it the
 * instrument of a closed-loop instrumental-variable estimator. A caller that has
 * it steps with tvid_pipeline_step_ft() instead of tvid_pipeline_step():
 * ft is validated like e and u, and the pipeline keeps the last
 * TVID_PIPELINE_FT_LEN accepted values in a delay line aligned with the
 * estimator's e delay line (read them with tvid_pipeline_ft()). With the default
 * estimator (TVID_ESTIMATOR_ARX) ft is carried, not used: the RLS estimate, the
 * parameters and the detections are bit-identical whether a sample came with ft
 * or not, and a caller that never passes ft sees exactly the behaviour of a
 * pipeline without this feature.
 *
 * Bias-free option (cfg.estimator = TVID_ESTIMATOR_IV, docs/ESTIMATORS.md). The
 * RLS-ARX estimator runs as always; every accepted sample that came with ft also
 * steps the closed-loop IV estimator (tvid_iv.h), with the ARX theta of the same
 * sample as its fallback, and the retrieval and the detectors see the IV estimate
 * on the samples where the IV updated (output iv_event UPDATED). On every other
 * estimating sample -- before the IV's delay line is full, a degenerate instrument,
 * an IV restart -- they see the ARX estimate and iv_event says why. A sample
 * without ft (tvid_pipeline_step()) flushes the IV: its instrument needs ft at
 * consecutive samples. The RLS-ARX outputs are those of the default estimator.
 *
 * Uncertainty (cfg.sigma.enabled, tvid_sigma.h; off by default, and then every other output
 * is bit-identical to a pipeline without it): every estimating sample also yields the
 * first-order standard deviations of Ke, Kedot, zeta_nm, omega_nm (output sigma, sigma_valid)
 * from the RLS covariance and an online noise-variance estimate, and the converging flag,
 * set while a watched sigma is above its level relative to its parameter: the start-up
 * transient is then flagged instead of published as an estimate. The detectors are not
 * affected unless gated. Cost: four more tvid_d2c() per estimating sample (tvid_sigma.h;
 * instruction counts on the Cortex-M4F: ASSURANCE.md, the cost table); memory
 * sizeof(tvid_sigma_t) in the instance, no stack for it.
 * Built unless TVID_WITH_SIGMA is 0 (tvid_common.h): then tvid_pipeline_init() rejects
 * cfg.sigma.enabled (and so any gate) with TVID_ERR_ARGUMENT.
 *
 * Gate (cfg.det_gate[i] > 0, needs cfg.sigma.enabled): detector i sees a sample as missing
 * unless the sigma of its parameter is valid and sigma <= det_gate[i] |p| (TL: both Ke's and
 * Kedot's, each relative to its own gain), so an estimate that the uncertainty calls loose
 * neither moves a moving average nor counts towards a dwell. The sigma is computed before
 * the detectors step; with every det_gate 0 (default) the detections are those without
 * the uncertainty, bit for bit. Why and how much it buys: EXPERIMENT.md, "Gating on the
 * uncertainty".
 *
 * Innovation detector (cfg.innov_enabled, tvid_innov.h; off by default, and then every other
 * output is bit-identical to a pipeline without it): every accepted sample also steps a
 * tvid_innov_t with the same e and u (its reference needs cfg.innov.ref.input_limit no lower
 * than cfg.rls.input_limit, so that it accepts every sample the estimator does);
 * tvid_pipeline_innov() reads its output.
 * It watches the ARX model's innovations, not a retrieved gain: it needs no retrieval.
 * Built unless TVID_WITH_INNOV is 0: then tvid_pipeline_init() rejects cfg.innov_enabled.
 *
 * Retrieval every n-th sample (cfg.retrieve_every = n > 1; default 1, the paper's every sample):
 * for a bank that watches no retrieved parameter (the innovation detector, n_detectors 0), the
 * retrieval runs only on the estimating samples whose index k is a multiple of n, for display
 * and the bus; on the other samples the params are not valid and output retrieved is false (a
 * display holds the last retrieved). Needs innov_enabled, n_detectors 0 and the uncertainty
 * off (its noise estimate needs every sample's retrieval). Cost: one tvid_d2c() per n samples.
 *
 * Verdict (tvid_pipeline_verdict()): the support computer's one answer, the first confirmation
 * in the configured bank -- parameter detectors in index order, then the innovation detector --
 * at the first sample where any confirms; latched until reset. With the defaults it is the
 * first of the two MA detectors' confirmations. It is derived from the stages' latched
 * confirmations when asked for, and the innovation detector's output read the same way: the
 * step writes neither, so the paper's step pays nothing for them.
 */
#ifndef TVID_PIPELINE_H
#define TVID_PIPELINE_H

#include "tvid_common.h"
#include "tvid_d2c.h"
#include "tvid_detect.h"
#include "tvid_innov.h"
#include "tvid_iv.h"
#include "tvid_rls.h"
#include "tvid_sigma.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Which estimate the retrieval and the detectors see. */
typedef enum
{
    TVID_ESTIMATOR_ARX = 0, /**< the paper's RLS-ARX (tvid_rls), default */
    TVID_ESTIMATOR_IV = 1   /**< closed-loop recursive IV (tvid_iv) on samples that come with ft,
                                 the RLS-ARX estimate wherever the IV has none (see below) */
} tvid_estimator_t;

/** tvid_verdict_t.source of a verdict given by the innovation detector (0 .. n_detectors - 1:
 * parameter detector i). */
#define TVID_VERDICT_INNOV TVID_DETECTORS_MAX

/** The pipeline's verdict: the first confirmation in its bank (see the file comment). */
typedef struct
{
    bool detected;         /**< an adaptation was confirmed (latched until reset) */
    uint8_t source;        /**< which stage: detector index, or TVID_VERDICT_INNOV (0 while not detected) */
    uint32_t onset;        /**< that stage's onset (sample index) */
    uint32_t confirmation; /**< sample index of the confirmation (= the step output's k: confirmed now) */
} tvid_verdict_t;

/** Pipeline settings. */
typedef struct
{
    tvid_rls_config_t rls;
    tvid_estimator_t estimator;                      /**< TVID_ESTIMATOR_ARX (default) or _IV */
    tvid_iv_config_t iv;                             /**< IV settings (used with TVID_ESTIMATOR_IV;
                                                          default: tvid_iv_config_default()); its
                                                          model (nk), start and input limit are rls's */
    tvid_real_t t_s;                                 /**< sample time [s], > 0 (0.01) */
    uint32_t detect_start;                           /**< first sample index the detectors see */
    uint32_t n_detectors;                            /**< 0..TVID_DETECTORS_MAX */
    tvid_param_t det_param[TVID_DETECTORS_MAX];      /**< parameter watched by detector i */
    tvid_detect_config_t det[TVID_DETECTORS_MAX];    /**< settings of detector i */
    tvid_sigma_config_t sigma;                       /**< uncertainty and converging flag (tvid_sigma.h);
                                                          off by default */
    tvid_real_t det_gate[TVID_DETECTORS_MAX];        /**< gate of detector i (see the file comment):
                                                          0 (default) off; > 0 and finite needs
                                                          sigma.enabled */
    bool innov_enabled;                              /**< step the innovation detector (false) */
    tvid_innov_config_t innov;                       /**< its settings (default: tvid_innov_config_default(),
                                                          with ref = rls and ref.lambda 0.9995; the
                                                          directions are the caller's to set) */
    uint32_t retrieve_every;                         /**< retrieval on every n-th estimating sample, >= 1
                                                          (1; > 1 needs innov_enabled, n_detectors 0,
                                                          sigma off) */
} tvid_pipeline_config_t;

/**
 * Length of the forcing-function delay line: ft(k) .. ft(k - TVID_PIPELINE_FT_LEN + 1),
 * the span of the estimator's e delay line (TVID_RLS_DELAY_LEN = TVID_NK_MAX + 2),
 * so every lag the ARX regressor takes of e (nk and nk + 1) is also held of ft.
 */
#define TVID_PIPELINE_FT_LEN TVID_RLS_DELAY_LEN

/** Everything one sample produces. */
typedef struct
{
    uint32_t k;                   /**< sample index (accepted samples since init) */
    bool estimating;              /**< theta was updated at this sample */
    tvid_real_t theta[TVID_RLS_NPARAM]; /**< (a1 a2 b0 b1) after this sample */
    tvid_d2c_t params;            /**< continuous model and Ke Kedot zeta omega; .valid is
                                       0 while not estimating */
    tvid_status_t d2c_status;     /**< status of the retrieval (TVID_OK when not estimating) */
    tvid_iv_event_t iv_event;     /**< TVID_ESTIMATOR_IV: what the IV did (UPDATED: theta is the
                                       IV estimate; otherwise the RLS-ARX one); IDLE with ARX */
    tvid_detection_t det[TVID_DETECTORS_MAX]; /**< detector i's result (first n_detectors) */
    tvid_real_t sigma[TVID_PARAM_COUNT]; /**< cfg.sigma.enabled: first-order standard deviation of
                                              Ke, Kedot, zeta_nm, omega_nm (tvid_param_t order) where
                                              sigma_valid has the bit, else 0; always 0 with sigma off */
    uint8_t sigma_valid;          /**< bit i: sigma[i] holds a value (tvid_sigma.h) */
    bool converging;              /**< cfg.sigma.enabled: a watched parameter is invalid, has no sigma
                                       or sigma above its level: not to be trusted yet; false with sigma off */
    bool retrieved;               /**< params were retrieved at this sample (with retrieve_every 1: estimating) */
} tvid_pipeline_output_t;

/** Pipeline instance; treat as opaque. */
typedef struct
{
    tvid_pipeline_config_t cfg;
    tvid_rls_t rls;
    tvid_detector_t det[TVID_DETECTORS_MAX];
    uint32_t d2c_failures; /**< estimating samples whose retrieval was not fully valid */
    tvid_iv_t iv;          /**< the IV estimator (initialised and used with TVID_ESTIMATOR_IV only) */
    tvid_pipeline_output_t scratch; /**< where a step with a null output writes (not on the
                                         stack: the bus node's call chain has 512 B) */
    tvid_real_t ft_line[TVID_PIPELINE_FT_LEN]; /**< ring of past ft; ft(k) sits at the slot
                                                    of e(k) in rls.e_line (index rls.e_head);
                                                    slots not held are never read */
    uint32_t ft_held; /**< latest accepted samples, in a row, that carried ft (<= FT_LEN) */
    tvid_sigma_t sig; /**< noise variance and scratch of the uncertainty (cfg.sigma.enabled only) */
#if TVID_WITH_INNOV
    tvid_innov_t inn; /**< the innovation detector (cfg.innov_enabled only) */
#endif
} tvid_pipeline_t;


/**
 * @brief Paper defaults: tvid_rls_config_default() (so the covariance form
 * TVID_RLS_FORM_DEFAULT: the paper's in double, the UD form in float, tvid_rls.h), t_s 0.01, detect_start 0,
 * two MA detectors (n_s 1500, dT 300 samples, two-sided): Ke (delta 0.06) and
 * Kedot (delta 0.02); the uncertainty off (tvid_sigma_config_default()), no gates; the
 * innovation detector off (innov: tvid_innov_config_default(); left as it is when TVID_WITH_INNOV
 * is 0); retrieval every sample. Cost O(1).
 * Cannot fail.
 */
void tvid_pipeline_config_default(tvid_pipeline_config_t *cfg);

/**
 * @brief Validate @p cfg and initialise every stage.
 * @return TVID_OK or TVID_ERR_ARGUMENT (null pointer, t_s not > 0 or non-finite,
 *         n_detectors too large, unknown parameter, a det_gate negative, non-finite or
 *         > 0 without sigma.enabled, innov_enabled with innov.ref.input_limit below that of
 *         rls (or without TVID_WITH_INNOV), retrieve_every 0, or > 1 without innov_enabled or
 *         with detectors or the uncertainty, or any stage's own check);
 *         on failure @p pl is untouched.
 * Cost: O(TVID_NK_MAX). Memory: sizeof(tvid_pipeline_t), caller-owned; about
 * TVID_DETECTORS_MAX * TVID_MA_LEN_MAX reals, plus TVID_PIPELINE_FT_LEN reals for ft.
 */
tvid_status_t tvid_pipeline_init(tvid_pipeline_t *pl, const tvid_pipeline_config_t *cfg);

/** @brief Reset every stage, keep the configuration and the rejection count; the ft delay
 * line is emptied (tvid_pipeline_ft_held() is 0). Cost O(TVID_NK_MAX). */
void tvid_pipeline_reset(tvid_pipeline_t *pl);

/**
 * @brief After a gap in the input stream (lost samples): empty the estimator's delay
 * line (tvid_rls_flush()), keep theta, P and the detectors. The next nk + 1 samples
 * refill it without updating theta, so no regressor mixes samples from both sides of
 * the gap; they are not estimating, so their parameters are invalid and the
 * detectors see them as missing. k keeps counting. The ft delay line is emptied too
 * (tvid_pipeline_ft_held() is 0), and the innovation detector's reference (tvid_innov_flush()).
 * Cost O(1). A null @p pl is ignored.
 */
void tvid_pipeline_flush(tvid_pipeline_t *pl);

/**
 * @brief Process one sample (tracking error e, stick u).
 * @param out  written in full when not NULL.
 * @return TVID_OK when the sample was accepted; TVID_ERR_NONFINITE or
 *         TVID_ERR_RANGE when rejected: nothing advances (k included), out->params
 *         are invalid, the detections not raw (a latched confirmation is still
 *         reported), only the rejection counter moves; TVID_ERR_ARGUMENT for a null @p pl.
 * Cost: one tvid_rls_step, one tvid_d2c while estimating (every retrieve_every-th), n_detectors
 * tvid_detector_step, one tvid_innov_step when enabled. O(1), no allocation.
 */
tvid_status_t tvid_pipeline_step(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u,
                                 tvid_pipeline_output_t *out);

/**
 * @brief Process one sample that comes with the forcing function ft (the target
 * signal the pilot follows, same unit as e).
 *
 * Exactly tvid_pipeline_step(pl, e, u, out), and in addition ft is validated and
 * kept: a sample is rejected when any of e, u, ft is NaN/Inf (TVID_ERR_NONFINITE,
 * which takes precedence) or beyond cfg.rls.input_limit in magnitude
 * (TVID_ERR_RANGE); a rejected sample leaves the state untouched apart from the
 * rejection counter (rls.rejected), as in tvid_pipeline_step(), and writes @p out as
 * any rejected sample does. An accepted sample stores ft as ft(k), in the slot of
 * e(k), and extends tvid_pipeline_ft_held() by one (up to TVID_PIPELINE_FT_LEN). An
 * accepted tvid_pipeline_step() (no ft) sets tvid_pipeline_ft_held() to 0: the held
 * values are always consecutive samples.
 * ft is not used by the estimator: for the same e, u the outputs equal those of
 * tvid_pipeline_step() bit for bit.
 * @return as tvid_pipeline_step().
 * Cost: tvid_pipeline_step() plus one comparison and one store. O(1).
 */
tvid_status_t tvid_pipeline_step_ft(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                    tvid_pipeline_output_t *out);

/**
 * @brief The bank's verdict so far (see the file comment): *@p v written (not detected: all 0).
 * @return TVID_OK, or TVID_ERR_ARGUMENT for a null pointer. Cost O(n_detectors).
 */
tvid_status_t tvid_pipeline_verdict(const tvid_pipeline_t *pl, tvid_verdict_t *v);

/**
 * @brief The innovation detector's output at the last accepted sample (tvid_innov_step()'s;
 * all 0 before the first): *@p out written.
 * @return TVID_OK, or TVID_ERR_ARGUMENT for a null pointer or a pipeline without the
 * innovation detector (cfg.innov_enabled false). Cost O(1).
 */
tvid_status_t tvid_pipeline_innov(const tvid_pipeline_t *pl, tvid_innov_output_t *out);

/**
 * @brief How many of the latest accepted samples have their ft held: 0 after init,
 * reset, flush or an accepted sample without ft; then one more per accepted tvid_pipeline_step_ft(), up to
 * TVID_PIPELINE_FT_LEN. 0 for a null @p pl. Cost O(1).
 */
uint32_t tvid_pipeline_ft_held(const tvid_pipeline_t *pl);

/**
 * @brief The forcing function @p lag samples before the last accepted sample k:
 * ft(k - lag), on the time base of the estimator's e(k - lag) (the ARX regressor
 * uses e(k - nk) and e(k - nk - 1); the same lags of ft are held).
 * @return TVID_OK and *@p ft written; TVID_ERR_ARGUMENT for a null pointer or
 *         lag >= tvid_pipeline_ft_held() (*@p ft untouched). Cost O(1).
 */
tvid_status_t tvid_pipeline_ft(const tvid_pipeline_t *pl, uint32_t lag, tvid_real_t *ft);

/** @name tvid_pipeline_run() per-sample flags (tvid_pipeline_run_t.flags)
 * @{ */
#define TVID_RUN_ESTIMATING 0x01U  /**< the sample updated theta (output estimating) */
#define TVID_RUN_CONVERGING 0x02U  /**< cfg.sigma.enabled: the output's converging flag */
#define TVID_RUN_RETRIEVED 0x04U   /**< the output's retrieved flag */
/** @} */

/** @name tvid_pipeline_run() per-detector flags (tvid_pipeline_run_t.det_flags)
 * @{ */
#define TVID_RUN_BAND_VALID 0x01U     /**< the detection's band_valid (det_centre holds the centre) */
#define TVID_RUN_RAW 0x02U            /**< raw: the parameter is outside the band */
#define TVID_RUN_CONFIRMED 0x04U      /**< confirmed (latched) */
#define TVID_RUN_CONFIRMED_NOW 0x08U  /**< confirmed_now: confirmed at this sample */
#define TVID_RUN_INNOV_VALID 0x01U    /**< innov_flags: the innovation statistic is valid (with _RAW,
                                           _CONFIRMED, _CONFIRMED_NOW as above) */
/** @} */

/** tvid_pipeline_run_t.verdict of a sample without a verdict yet (else the verdict's source). */
#define TVID_RUN_NO_VERDICT 0xFFU

/** Columns of tvid_pipeline_run_t.params: the fields of tvid_d2c_t in their order. */
#define TVID_RUN_PARAMS 8U

/**
 * Where tvid_pipeline_run() writes, row i for input sample i: caller-owned arrays of at
 * least the stated number of elements for n samples. Any pointer may be NULL: that output is
 * not written (a caller that wants only the detections passes only det_flags). Row-major.
 */
typedef struct
{
    int8_t *status;           /**< n: the step's tvid_status_t (TVID_OK or a rejection) */
    uint8_t *flags;           /**< n: TVID_RUN_ESTIMATING | TVID_RUN_CONVERGING bits */
    tvid_real_t *theta;       /**< n x TVID_RLS_NPARAM: output theta (a1 a2 b0 b1) */
    tvid_real_t *params;      /**< n x TVID_RUN_PARAMS: a1c a2c b0c b1c ke kedot zeta omega */
    uint8_t *params_valid;    /**< n: output params.valid (TVID_D2C_VALID_* bits) */
    uint8_t *iv_event;        /**< n: output iv_event (a tvid_iv_event_t) */
    tvid_real_t *sigma;       /**< n x TVID_PARAM_COUNT: output sigma (0 where not valid) */
    uint8_t *sigma_valid;     /**< n: output sigma_valid bits */
    tvid_real_t *det_centre;  /**< n x cfg.n_detectors: detection centre of detector j */
    uint8_t *det_flags;       /**< n x cfg.n_detectors: TVID_RUN_BAND_VALID | _RAW | _CONFIRMED |
                                   _CONFIRMED_NOW of detector j */
    tvid_real_t *innov_stat;  /**< n: tvid_pipeline_innov()'s stat after the sample (0 without it) */
    uint8_t *innov_dir;       /**< n: ... its dir */
    uint8_t *innov_flags;     /**< n: TVID_RUN_INNOV_VALID | _RAW | _CONFIRMED | _CONFIRMED_NOW of it (a
                                   rejected sample: 0 but _CONFIRMED) */
    uint8_t *verdict;         /**< n: tvid_pipeline_verdict()'s source after the sample, TVID_RUN_NO_VERDICT
                                   before it */
} tvid_pipeline_run_t;

/**
 * @brief Process @p n samples, exactly as n calls of tvid_pipeline_step() (@p ft NULL) or of
 * tvid_pipeline_step_ft() (ft[i] with sample i) in order, and write each sample's output into
 * the rows of @p out. The batch form for hosts (the Python binding's Pipeline.run), logs and
 * replay tools; the state after the call is that after those n steps, bit for bit.
 *
 * Preconditions: e, u (and ft when not NULL) hold n values; each non-NULL array of @p out has
 * room for n rows (n x n_detectors for the detector arrays); no array overlaps another or the
 * pipeline. n = 0 is a valid call that does nothing.
 *
 * A rejected sample (NaN/Inf, beyond input_limit) is not a failure of the call: its row gets
 * its status (TVID_ERR_NONFINITE or TVID_ERR_RANGE) and the output a rejected step writes, and
 * the run goes on with the next sample, as the loop of single steps would.
 *
 * @return TVID_OK when all n samples were processed (whatever their own status);
 *         TVID_ERR_ARGUMENT for a null @p pl or @p out, or null e or u with n > 0, or an n
 *         whose longest row count, n x TVID_RUN_PARAMS, would overflow size_t:
 *         then nothing is processed and nothing written (the pipeline and every array are
 *         untouched).
 * Cost: n times the step's (O(n), no allocation); memory: one tvid_pipeline_output_t in the
 * instance (the scratch), no stack beyond the step's. Code: a translation unit of its own
 * (tvid_pipeline_run.c), outside the estimation chain: an image that only steps links none of it.
 */
tvid_status_t tvid_pipeline_run(tvid_pipeline_t *pl, const tvid_real_t *e, const tvid_real_t *u,
                                const tvid_real_t *ft, size_t n, const tvid_pipeline_run_t *out);

/**
 * @brief Invariant check of every stage (see tvid_rls_check(), tvid_innov_check()), of the
 * detectors' bookkeeping and of the ft held count (<= TVID_PIPELINE_FT_LEN).
 * @return TVID_OK or TVID_ERR_INVARIANT.
 * Cost: O(n_detectors * ma_len) (each MA ring is re-summed), about 3000 adds
 * with the defaults: call it from a background task, not every sample.
 */
tvid_status_t tvid_pipeline_check(const tvid_pipeline_t *pl);

#ifdef __cplusplus
}
#endif

#endif /* TVID_PIPELINE_H */
