/* SPDX-License-Identifier: MIT */
/* cffi declarations of libtvid (API mode: cffi checks them against the real
 * headers when it compiles, and fills in the parts written as "..."). */
typedef float... tvid_real_t;

#define TVID_DETECTORS_MAX ...
#define TVID_MA_LEN_MAX ...
#define TVID_NK_MAX ...
#define TVID_D2C_VALID_CT ...
#define TVID_D2C_VALID_GAINS ...
#define TVID_D2C_VALID_NM ...

typedef enum {
    TVID_OK, TVID_ERR_ARGUMENT, TVID_ERR_NONFINITE, TVID_ERR_RANGE, TVID_ERR_POLE_NEGATIVE,
    TVID_ERR_POLE_ZERO, TVID_ERR_INTEGRATOR, TVID_ERR_UNSTABLE_NM, TVID_ERR_INVARIANT, ...
} tvid_status_t;
typedef enum { TVID_PARAM_KE, TVID_PARAM_KEDOT, TVID_PARAM_ZETA, TVID_PARAM_OMEGA, TVID_PARAM_TL, ... } tvid_param_t;
typedef enum { TVID_DETECT_TICA, TVID_DETECT_MA, TVID_DETECT_CUSUM, TVID_DETECT_TICA_REL, TVID_DETECT_MA_REL,
               TVID_DETECT_MA_SIGMA, TVID_DETECT_CUSUM_SIGMA, ... } tvid_detect_kind_t;
#define TVID_DETECT_SIGMA_FLOOR_ULPS ...
typedef enum { TVID_SIDE_BOTH, TVID_SIDE_ABOVE, TVID_SIDE_BELOW, ... } tvid_side_t;

const char *tvid_status_name(tvid_status_t status);
uint32_t tvid_real_size(void);

typedef struct {
    tvid_real_t a1c, a2c, b0c, b1c, ke, kedot, zeta, omega;
    uint8_t valid;
} tvid_d2c_t;
tvid_status_t tvid_d2c(const tvid_real_t theta[4], tvid_real_t t_s, tvid_d2c_t *out);

typedef enum { TVID_RLS_FORM_CONVENTIONAL, TVID_RLS_FORM_UD, ... } tvid_rls_form_t;
typedef struct {
    tvid_real_t lambda;
    tvid_real_t theta0[4];
    tvid_real_t p0;
    tvid_real_t trace_max;
    tvid_real_t input_limit;
    uint32_t nk;
    uint32_t start_sample;
    tvid_rls_form_t form;
} tvid_rls_config_t;
typedef struct {
    tvid_real_t theta[4];
    tvid_real_t p[4][4];
    uint32_t k, updates, rejected, windup_holds, ud_floors, ud_resets;
    ...;
} tvid_rls_t;
void tvid_rls_config_default(tvid_rls_config_t *cfg);
tvid_real_t tvid_rls_trace_max_default(tvid_real_t p0);
tvid_status_t tvid_rls_config_check(const tvid_rls_config_t *cfg);
tvid_status_t tvid_rls_init(tvid_rls_t *rls, const tvid_rls_config_t *cfg);
void tvid_rls_reset(tvid_rls_t *rls);
void tvid_rls_flush(tvid_rls_t *rls);
tvid_status_t tvid_rls_step(tvid_rls_t *rls, tvid_real_t e, tvid_real_t u);
bool tvid_rls_estimating(const tvid_rls_t *rls);
tvid_status_t tvid_rls_check(const tvid_rls_t *rls);
tvid_status_t tvid_rls_covariance(const tvid_rls_t *rls, tvid_real_t p_out[4][4]);

typedef struct {
    tvid_detect_kind_t kind;
    tvid_side_t side;
    tvid_real_t delta;
    tvid_real_t centre;
    tvid_real_t threshold;
    uint32_t dwell;
    uint32_t ma_len;
} tvid_detect_config_t;
typedef struct { uint32_t k, onset, confirmation; bool confirmed; ...; } tvid_detector_t;
typedef struct {
    tvid_real_t centre;
    bool band_valid, raw, confirmed, confirmed_now;
    uint32_t onset, confirmation;
} tvid_detection_t;
tvid_status_t tvid_detect_config_check(const tvid_detect_config_t *cfg);
tvid_status_t tvid_detector_init(tvid_detector_t *det, const tvid_detect_config_t *cfg);
void tvid_detector_reset(tvid_detector_t *det);
void tvid_detector_step(tvid_detector_t *det, tvid_real_t p, bool valid, tvid_detection_t *out);
tvid_status_t tvid_detector_centre(const tvid_detector_t *det, tvid_real_t *mean);
tvid_status_t tvid_detector_scale(const tvid_detector_t *det, tvid_real_t *s);
tvid_status_t tvid_detector_check(const tvid_detector_t *det);

/* tvid_iv.h: closed-loop recursive IV (the pipeline's TVID_ESTIMATOR_IV; tests/python/test_iv.py). */
typedef enum { TVID_IV_IDLE, TVID_IV_UPDATED, TVID_IV_DEGENERATE, TVID_IV_RESET, ... } tvid_iv_event_t;
typedef struct {
    tvid_real_t lambda;
    tvid_real_t theta0[4];
    tvid_real_t p0;
    tvid_real_t p_max;
    tvid_real_t theta_limit;
    tvid_real_t z_min;
    tvid_real_t theta_aux0[4];
    tvid_real_t lambda_ce;
    tvid_real_t p0_ce;
    tvid_real_t ce0[3];
    tvid_real_t guard;
    tvid_real_t boost_lambda;
    uint32_t boost_samples;
    bool hold;
} tvid_iv_config_t;
typedef struct {
    tvid_real_t theta[4];
    tvid_real_t p[4][4];
    tvid_real_t aux[4];
    tvid_real_t ce[3];
    uint32_t k, updates, degenerate, resets, holds, aux_restarts, rejected;
    uint32_t boost_left, boosted, held;
    ...;
} tvid_iv_t;
typedef struct { tvid_real_t theta[4]; tvid_iv_event_t event; bool estimating; } tvid_iv_output_t;
void tvid_iv_config_default(tvid_iv_config_t *cfg);
tvid_status_t tvid_iv_config_check(const tvid_iv_config_t *cfg);
tvid_status_t tvid_iv_init(tvid_iv_t *iv, const tvid_iv_config_t *cfg, const tvid_rls_config_t *arx);
void tvid_iv_reset(tvid_iv_t *iv);
void tvid_iv_flush(tvid_iv_t *iv);
tvid_status_t tvid_iv_step(tvid_iv_t *iv, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                           const tvid_real_t fallback[4], tvid_iv_output_t *out);
bool tvid_iv_plausible(const tvid_real_t theta[4]);
tvid_status_t tvid_iv_check(const tvid_iv_t *iv);

/* ---- tvid_sigma.h: standard deviations of the parameters, the converging flag ---- */
#define TVID_SIGMA_WATCH_DEFAULT ...
#define TVID_SIGMA_WATCH_ALL ...
typedef struct {
    bool enabled;
    uint32_t watch;
    tvid_real_t level[4];
} tvid_sigma_config_t;
typedef struct {
    tvid_real_t lambda;
    tvid_real_t v;
    tvid_real_t w1;
    tvid_real_t w2;
    ...;
} tvid_sigma_t;
void tvid_sigma_config_default(tvid_sigma_config_t *cfg);
tvid_status_t tvid_sigma_config_check(const tvid_sigma_config_t *cfg);
bool tvid_sigma_gate_open(tvid_param_t param, tvid_real_t gate, const tvid_d2c_t *params,
                          const tvid_real_t sigma[4], uint8_t sigma_valid);
uint8_t tvid_sigma_jacobian(const tvid_real_t theta[4], tvid_real_t t_s, const tvid_d2c_t *at,
                            tvid_real_t jac[4][4], tvid_real_t probe_theta[4], tvid_d2c_t *probe);

/* ---- tvid_innov.h: adaptation detection in a reference model's innovations ---- */
#define TVID_INNOV_DIRS_MAX ...
#define TVID_INNOV_DELAY_MAX ...
typedef struct {
    tvid_rls_config_t ref;
    tvid_real_t dir[...][4];
    uint32_t n_dirs, bin_len, delay_bins, ref_warm, v_warm;
    tvid_real_t lambda_s, lambda_v, threshold;
    uint32_t dwell, detect_start;
} tvid_innov_config_t;
typedef struct {
    tvid_real_t stat;
    uint32_t dir;
    bool valid, raw, detected;
    uint32_t onset, confirmation;
} tvid_innov_output_t;
typedef struct {
    tvid_innov_config_t cfg;
    tvid_rls_t ref;
    uint32_t k, rejected;
    tvid_innov_output_t out;
    ...;
} tvid_innov_t;
void tvid_innov_config_default(tvid_innov_config_t *cfg);
tvid_status_t tvid_innov_config_check(const tvid_innov_config_t *cfg);
tvid_status_t tvid_innov_init(tvid_innov_t *inn, const tvid_innov_config_t *cfg);
void tvid_innov_reset(tvid_innov_t *inn);
void tvid_innov_flush(tvid_innov_t *inn);
tvid_status_t tvid_innov_step(tvid_innov_t *inn, tvid_real_t e, tvid_real_t u, tvid_innov_output_t *out);
tvid_status_t tvid_innov_check(const tvid_innov_t *inn);

typedef enum { TVID_ESTIMATOR_ARX, TVID_ESTIMATOR_IV, ... } tvid_estimator_t;
typedef struct {
    tvid_rls_config_t rls;
    tvid_estimator_t estimator;
    tvid_iv_config_t iv;
    tvid_real_t t_s;
    uint32_t detect_start;
    uint32_t n_detectors;
    tvid_param_t det_param[...];
    tvid_detect_config_t det[...];
    tvid_sigma_config_t sigma;
    tvid_real_t det_gate[...];
    bool innov_enabled;
    tvid_innov_config_t innov;
    uint32_t retrieve_every;
} tvid_pipeline_config_t;
#define TVID_VERDICT_INNOV ...
typedef struct {
    bool detected;
    uint8_t source;
    uint32_t onset, confirmation;
} tvid_verdict_t;
typedef struct {
    tvid_pipeline_config_t cfg;
    tvid_rls_t rls;
    tvid_detector_t det[...];
    uint32_t d2c_failures;
    tvid_iv_t iv;
    uint32_t ft_held;
    tvid_sigma_t sig;
    ...;
} tvid_pipeline_t;
typedef struct {
    uint32_t k;
    bool estimating;
    tvid_real_t theta[4];
    tvid_d2c_t params;
    tvid_status_t d2c_status;
    tvid_iv_event_t iv_event;
    tvid_detection_t det[...];
    tvid_real_t sigma[4];
    uint8_t sigma_valid;
    bool converging;
    bool retrieved;
} tvid_pipeline_output_t;
tvid_status_t tvid_pipeline_verdict(const tvid_pipeline_t *pl, tvid_verdict_t *v);
tvid_status_t tvid_pipeline_innov(const tvid_pipeline_t *pl, tvid_innov_output_t *out);
void tvid_pipeline_config_default(tvid_pipeline_config_t *cfg);
tvid_status_t tvid_pipeline_init(tvid_pipeline_t *pl, const tvid_pipeline_config_t *cfg);
void tvid_pipeline_reset(tvid_pipeline_t *pl);
void tvid_pipeline_flush(tvid_pipeline_t *pl);
tvid_status_t tvid_pipeline_step(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u,
                                 tvid_pipeline_output_t *out);
tvid_status_t tvid_pipeline_step_ft(tvid_pipeline_t *pl, tvid_real_t e, tvid_real_t u, tvid_real_t ft,
                                    tvid_pipeline_output_t *out);
uint32_t tvid_pipeline_ft_held(const tvid_pipeline_t *pl);
tvid_status_t tvid_pipeline_ft(const tvid_pipeline_t *pl, uint32_t lag, tvid_real_t *ft);
#define TVID_PIPELINE_FT_LEN ...
tvid_status_t tvid_pipeline_check(const tvid_pipeline_t *pl);

/* tvid_pipeline_run(): n samples in one call into caller-owned arrays (tvid_pipeline.h). */
#define TVID_RUN_ESTIMATING ...
#define TVID_RUN_CONVERGING ...
#define TVID_RUN_RETRIEVED ...
#define TVID_RUN_INNOV_VALID ...
#define TVID_RUN_NO_VERDICT ...
#define TVID_RUN_BAND_VALID ...
#define TVID_RUN_RAW ...
#define TVID_RUN_CONFIRMED ...
#define TVID_RUN_CONFIRMED_NOW ...
#define TVID_RUN_PARAMS ...
typedef struct {
    int8_t *status;
    uint8_t *flags;
    tvid_real_t *theta;
    tvid_real_t *params;
    uint8_t *params_valid;
    uint8_t *iv_event;
    tvid_real_t *sigma;
    uint8_t *sigma_valid;
    tvid_real_t *det_centre;
    uint8_t *det_flags;
    tvid_real_t *innov_stat;
    uint8_t *innov_dir;
    uint8_t *innov_flags;
    uint8_t *verdict;
} tvid_pipeline_run_t;
tvid_status_t tvid_pipeline_run(tvid_pipeline_t *pl, const tvid_real_t *e, const tvid_real_t *u,
                                const tvid_real_t *ft, size_t n, const tvid_pipeline_run_t *out);

/* Binding-only helpers (tvid_py.h, tvid_py.c beside this file): a detector over a stored trace;
 * flags are the TVID_RUN_* detector bits. */
int tvid_py_detect(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n,
                   double *centre, uint8_t *flags);
size_t tvid_py_detect_first(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n);
/* The tuner's fast path: per sample the band flags, the spread s decided with (NaN: none), the
 * CUSUM sums after the step and their change-time estimates; outputs but flags may be NULL. */
int tvid_py_detect_stats(tvid_detector_t *det, const double *p, const uint8_t *valid, size_t n,
                         uint8_t *flags, double *scale, double *g_up, double *g_down,
                         uint32_t *chg_up, uint32_t *chg_down);
/* The gate rule (tvid_sigma_gate_open) over stored traces (sigma valid where not NaN). */
void tvid_py_gate_mask(tvid_param_t param, double gate, const double *const value[4],
                       const double *const sigma[4], size_t n, uint8_t *open);

/* Binding-only (tvid_py.h): the detector over stored e, u; per sample T, the direction, the
 * step's status and the flags TVID_PY_INNOV_VALID, _RAW, _DETECTED. */
#define TVID_PY_INNOV_VALID ...
#define TVID_PY_INNOV_RAW ...
#define TVID_PY_INNOV_DETECTED ...
void tvid_py_innov_run(tvid_innov_t *inn, const double *e, const double *u, size_t n, double *stat,
                       uint8_t *dir, int8_t *status, uint8_t *flags);

/* ---- tvid_can.h: CAN frame codec of the bus protocol (protocol/tvid.dbc) ---- */
#define TVID_CAN_DLC ...
#define TVID_CAN_ID_BASE_DEFAULT ...
#define TVID_CAN_ID_SPAN ...
#define TVID_CAN_SFF_MAX ...
#define TVID_CAN_FLAG_EXT ...
#define TVID_CAN_FLAG_RTR ...
#define TVID_CAN_NODE_PLANT_DEFAULT ...
#define TVID_CAN_NODE_ASC_DEFAULT ...
#define TVID_CAN_TYPE_FLOAT ...
#define TVID_CAN_TYPE_UCHAR4 ...
#define TVID_CAN_SERVICE_NOD ...
#define TVID_CAN_DET_CT_VALID ...
#define TVID_CAN_DET_GAINS_VALID ...
#define TVID_CAN_DET_NM_VALID ...
#define TVID_CAN_DET_ESTIMATING ...
#define TVID_CAN_DET_STALE ...
#define TVID_CAN_DET_BRIDGED ...
#define TVID_CAN_DET_INPUT_REJECTED ...
#define TVID_CAN_DET_CONVERGING ...
#define TVID_CAN_STATE_COUNT ...
#define TVID_CAN_INNOV_VALID ...
#define TVID_CAN_INNOV_RAW ...
#define TVID_CAN_INNOV_CONFIRMED ...
#define TVID_CAN_INNOV_CONFIRMED_NOW ...
#define TVID_CAN_INNOV_DEFINED ...
#define TVID_CAN_INNOV_DIRS ...
#define TVID_CAN_SOURCE_DETECTORS ...
#define TVID_CAN_SOURCE_INNOV ...
#define TVID_CAN_SOURCE_NONE ...
#define TVID_CAN_VERDICT_DETECTED ...
#define TVID_CAN_VERDICT_NOW ...
#define TVID_CAN_VERDICT_RETRIEVED ...
#define TVID_CAN_VERDICT_DEFINED ...
typedef enum {
    TVID_CAN_OK, TVID_CAN_ERR_ARGUMENT, TVID_CAN_ERR_NONFINITE, TVID_CAN_ERR_ID, TVID_CAN_ERR_RTR,
    TVID_CAN_ERR_LENGTH, TVID_CAN_ERR_DATA_TYPE, TVID_CAN_ERR_SERVICE, TVID_CAN_ERR_NODE,
    TVID_CAN_ERR_VALUE, ...
} tvid_can_status_t;
typedef enum {
    TVID_CAN_MSG_E, TVID_CAN_MSG_U, TVID_CAN_MSG_FT, TVID_CAN_MSG_KE, TVID_CAN_MSG_KEDOT, TVID_CAN_MSG_ZETA,
    TVID_CAN_MSG_OMEGA, TVID_CAN_MSG_DETECTION, TVID_CAN_MSG_HEALTH,
    TVID_CAN_MSG_SIGMA_KE, TVID_CAN_MSG_SIGMA_KEDOT, TVID_CAN_MSG_SIGMA_ZETA, TVID_CAN_MSG_SIGMA_OMEGA,
    TVID_CAN_MSG_INNOV, TVID_CAN_MSG_VERDICT, ...
} tvid_can_msg_t;
typedef enum {
    TVID_CAN_STATE_WAITING, TVID_CAN_STATE_ESTIMATING, TVID_CAN_STATE_STALE,
    TVID_CAN_STATE_INPUT_REJECTED, ...
} tvid_can_state_t;
typedef struct { uint32_t id; uint8_t len; uint8_t data[8]; } tvid_can_frame_t;
typedef struct { uint8_t raw; uint8_t confirmed; uint8_t band_valid; uint8_t flags; } tvid_can_detection_t;
typedef struct { uint8_t state; uint8_t rejected; uint8_t lost; uint8_t duplicate; } tvid_can_health_t;
typedef struct { uint8_t innov; uint8_t direction; uint8_t source; uint8_t flags; } tvid_can_verdict_t;
const char *tvid_can_status_name(tvid_can_status_t status);
tvid_can_status_t tvid_can_base_check(uint32_t id_base);
uint32_t tvid_can_id(uint32_t id_base, tvid_can_msg_t msg);
tvid_can_status_t tvid_can_classify(uint32_t id_base, uint32_t id, tvid_can_msg_t *msg);
bool tvid_can_msg_is_float(tvid_can_msg_t msg);
void tvid_can_put_f32(uint8_t dst[4], float v);
float tvid_can_get_f32(const uint8_t src[4]);
tvid_can_status_t tvid_can_encode_float(tvid_can_frame_t *f, uint32_t id_base, tvid_can_msg_t msg,
                                        uint8_t node_id, uint8_t code, float value);
tvid_can_status_t tvid_can_decode_float(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                        tvid_can_msg_t *msg, uint8_t *code, float *value);
tvid_can_status_t tvid_can_encode_detection(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                            uint8_t code, const tvid_can_detection_t *d);
tvid_can_status_t tvid_can_decode_detection(const tvid_can_frame_t *f, uint32_t id_base,
                                            uint8_t node_id, uint8_t *code, tvid_can_detection_t *d);
tvid_can_status_t tvid_can_encode_health(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                         uint8_t code, const tvid_can_health_t *h);
tvid_can_status_t tvid_can_decode_health(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                         uint8_t *code, tvid_can_health_t *h);
tvid_can_status_t tvid_can_encode_verdict(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                          uint8_t code, const tvid_can_verdict_t *v);
tvid_can_status_t tvid_can_decode_verdict(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                          uint8_t *code, tvid_can_verdict_t *v);
uint8_t tvid_can_code_delta(uint8_t a, uint8_t b);

/* ---- tvid_node.h: the support computer's bus node (receive policy -> pipeline -> bursts) ---- */
#define TVID_NODE_BURST_LEN ...
#define TVID_NODE_BURST_SIGMA_LEN ...
#define TVID_NODE_BURST_INNOV_LEN ...
#define TVID_NODE_BURST_MAX ...
#define TVID_NODE_REORDER_MAX ...
#define TVID_NODE_HOLD_MAX ...
#define TVID_NODE_PAST_RESYNC ...
#define TVID_NODE_HEALTH_GUARD ...
typedef struct {
    uint32_t id_base;
    uint8_t plant_node;
    uint8_t node_id;
    uint32_t reorder;
    uint32_t max_hold;
    uint64_t gap_timeout_us;
    bool ft;
    tvid_pipeline_config_t pipeline;
} tvid_node_config_t;
typedef struct {
    uint64_t frames, foreign, rejected;
    uint64_t rej_rtr, rej_length, rej_data_type, rej_service, rej_node, rej_nonfinite;
    uint64_t duplicate, late, samples, lost, bridged, gaps, resyncs, input_rejected;
    uint64_t bursts, health_extra;
} tvid_node_counters_t;
typedef void (*tvid_node_emit_fn)(void *ctx, const tvid_can_frame_t *frames, size_t n);
typedef struct { tvid_node_config_t cfg; tvid_pipeline_t pl; tvid_node_counters_t cnt; ...; } tvid_node_t;
void tvid_node_config_default(tvid_node_config_t *cfg);
tvid_status_t tvid_node_init(tvid_node_t *node, const tvid_node_config_t *cfg, tvid_node_emit_fn emit,
                             void *emit_ctx);
void tvid_node_rx(tvid_node_t *node, const tvid_can_frame_t *frame, uint64_t t_us);
void tvid_node_finish(tvid_node_t *node);
const tvid_node_counters_t *tvid_node_counters(const tvid_node_t *node);
bool tvid_node_stale(const tvid_node_t *node);
size_t tvid_node_burst_len(const tvid_node_config_t *cfg);

/* Binding-only (tvid_py.c): the node with its emit callback writing into a fixed
 * out-buffer; Python reads out[0 .. n_out) and empties it (n_out = 0 or tvid_py_node_drain).
 * Frames beyond TVID_PY_NODE_OUT_MAX are counted in dropped. tvid_py_node_emit may also be
 * given to tvid_node_init directly (ffi.addressof(lib, "tvid_py_node_emit")) with a
 * tvid_py_node_t as its context. */
#define TVID_PY_NODE_OUT_MAX ...
typedef struct {
    tvid_node_t node;
    tvid_can_frame_t out[...];
    size_t n_out;
    uint64_t dropped;
    uint64_t emits;
} tvid_py_node_t;
void tvid_py_node_emit(void *ctx, const tvid_can_frame_t *frames, size_t n);
tvid_status_t tvid_py_node_init(tvid_py_node_t *pn, const tvid_node_config_t *cfg);
size_t tvid_py_node_rx(tvid_py_node_t *pn, const tvid_can_frame_t *frames, const uint64_t *t_us, size_t n);
size_t tvid_py_node_finish(tvid_py_node_t *pn);
size_t tvid_py_node_drain(tvid_py_node_t *pn, tvid_can_frame_t *dst, size_t max);
