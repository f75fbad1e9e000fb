/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_common.h
 * @brief libtvid build configuration, the real type and the status codes.
 *
 * Configuration is compile-time only. Define any of the macros below on the
 * compiler command line, or put them in a header and define
 * TVID_CONFIG_HEADER="my_tvid_config.h" to have it included first.
 *
 * | macro                | default | range     | meaning                                   |
 * |----------------------|---------|-----------|-------------------------------------------|
 * | TVID_REAL_FLOAT      | 0       | 0, 1      | 1: tvid_real_t is float, else double      |
 * | TVID_NK_MAX          | 64      | 1..1024   | largest ARX input delay nk, in samples    |
 * | TVID_MA_LEN_MAX      | 1500    | 1..65535  | largest moving-average window n_s         |
 * | TVID_DETECTORS_MAX   | 4       | 1..8      | detectors in one pipeline's bank          |
 * | TVID_WITH_SCALE_FREE | 1       | 0, 1      | the scale-free detector kinds             |
 * | TVID_WITH_SIGMA      | 1       | 0, 1      | the pipeline's uncertainty (cfg.sigma)    |
 * | TVID_WITH_RLS_UD     | 1       | 0, 1      | the RLS's UD form (TVID_RLS_FORM_UD)      |
 * | TVID_WITH_INNOV      | 1       | 0, 1      | the pipeline's innovation detector        |
 *
 * The capacities size the caller-owned instance structs; nothing is allocated
 * at run time. The library holds no global state and makes no OS calls.
 *
 * The TVID_WITH_ options trim an image, not the API (CMake: -DTVID_SCALE_FREE=OFF,
 * -DTVID_SIGMA=OFF, -DTVID_RLS_UD=OFF, -DTVID_INNOV=OFF; the exported target carries the definition to
 * its users). At 0 the library's own entry points never reach that option's code, so
 * an application linked with --gc-sections carries none of it, and a configuration
 * that asks for it fails its check with TVID_ERR_ARGUMENT: a scale-free kind in
 * tvid_detect_config_check(), TVID_RLS_FORM_UD in tvid_rls_config_check(),
 * cfg.sigma.enabled or cfg.innov_enabled in tvid_pipeline_init(). Types, sizes and the option's own
 * functions (tvid_sigma.h, tvid_innov.h, tvid_rls_covariance()) are unchanged. What the bias-free image
 * with the CAN codec and all three at 0 links on the Cortex-M4F, against its 12 KB target:
 * ASSURANCE.md, the cost table (written by make target-cost).
 */
#ifndef TVID_COMMON_H
#define TVID_COMMON_H

#ifdef TVID_CONFIG_HEADER
#include TVID_CONFIG_HEADER
#endif

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifndef TVID_REAL_FLOAT
#define TVID_REAL_FLOAT 0
#endif
#ifndef TVID_NK_MAX
#define TVID_NK_MAX 64
#endif
#ifndef TVID_MA_LEN_MAX
#define TVID_MA_LEN_MAX 1500
#endif
#ifndef TVID_DETECTORS_MAX
#define TVID_DETECTORS_MAX 4
#endif
#ifndef TVID_WITH_SCALE_FREE
#define TVID_WITH_SCALE_FREE 1
#endif
#ifndef TVID_WITH_SIGMA
#define TVID_WITH_SIGMA 1
#endif
#ifndef TVID_WITH_RLS_UD
#define TVID_WITH_RLS_UD 1
#endif
#ifndef TVID_WITH_INNOV
#define TVID_WITH_INNOV 1
#endif

#if (TVID_REAL_FLOAT != 0) && (TVID_REAL_FLOAT != 1)
#error "TVID_REAL_FLOAT must be 0 or 1"
#endif
#if (TVID_NK_MAX < 1) || (TVID_NK_MAX > 1024)
#error "TVID_NK_MAX must be within 1..1024"
#endif
#if (TVID_MA_LEN_MAX < 1) || (TVID_MA_LEN_MAX > 65535)
#error "TVID_MA_LEN_MAX must be within 1..65535"
#endif
#if (TVID_DETECTORS_MAX < 1) || (TVID_DETECTORS_MAX > 8)
#error "TVID_DETECTORS_MAX must be within 1..8"
#endif
#if ((TVID_WITH_SCALE_FREE != 0) && (TVID_WITH_SCALE_FREE != 1)) || \
    ((TVID_WITH_SIGMA != 0) && (TVID_WITH_SIGMA != 1)) || ((TVID_WITH_RLS_UD != 0) && (TVID_WITH_RLS_UD != 1)) || \
    ((TVID_WITH_INNOV != 0) && (TVID_WITH_INNOV != 1))
#error "TVID_WITH_SCALE_FREE, TVID_WITH_SIGMA, TVID_WITH_RLS_UD and TVID_WITH_INNOV must be 0 or 1"
#endif

#ifdef __cplusplus
extern "C" {
#endif

#if TVID_REAL_FLOAT
typedef float tvid_real_t;
#else
typedef double tvid_real_t;
#endif

/** 1 when the library was built with float as tvid_real_t (at run time: tvid_real_size()). */
/* cppcheck-suppress misra-c2012-2.5 ; deviation D1: public API macro, used by applications */
#define TVID_REAL_IS_FLOAT TVID_REAL_FLOAT

/**
 * Status codes: TVID_OK is zero, every failure is negative. A function that
 * returns void cannot fail by contract.
 */
typedef enum
{
    TVID_OK = 0,
    TVID_ERR_ARGUMENT = -1,     /**< null pointer or configuration out of range */
    TVID_ERR_NONFINITE = -2,    /**< an input sample is NaN or infinite; rejected */
    TVID_ERR_RANGE = -3,        /**< an input sample exceeds the configured limit; rejected */
    TVID_ERR_POLE_NEGATIVE = -4, /**< d2c: a discrete pole on the negative real axis */
    TVID_ERR_POLE_ZERO = -5,    /**< d2c: a discrete pole at (or numerically at) z = 0 */
    TVID_ERR_INTEGRATOR = -6,   /**< d2c: a continuous pole at s = 0 (a2c == 0): no gains */
    TVID_ERR_UNSTABLE_NM = -7,  /**< d2c: a2c < 0 or a1c <= 0 (a pole at |z| >= 1): no omega_nm / zeta_nm */
    TVID_ERR_INVARIANT = -8     /**< a run-time invariant check failed */
} tvid_status_t;

/** Which identified parameter a detector watches. */
typedef enum
{
    TVID_PARAM_KE = 0,
    TVID_PARAM_KEDOT = 1,
    TVID_PARAM_ZETA = 2,
    TVID_PARAM_OMEGA = 3,
    /** Lead time constant TL = Kedot / Ke [s], derived for the detectors: valid where Ke and
     *  Kedot are and Ke > 0. Not one of the TVID_PARAM_COUNT identified parameters (no
     *  uncertainty, no sigma row or watch bit). */
    TVID_PARAM_TL = 4
} tvid_param_t;

/** Number of identified parameters, TVID_PARAM_KE .. TVID_PARAM_OMEGA (the rows of the
 *  uncertainty, tvid_sigma.h); TVID_PARAM_TL, derived from two of them, is not counted. */
/* cppcheck-suppress misra-c2012-2.5 ; deviation D1: public API macro, used by applications */
#define TVID_PARAM_COUNT 4U

/**
 * @brief Short human-readable name of a status code ("ok", "non-finite input", ...).
 * Never returns NULL; unknown codes give "unknown status". Cost: O(1).
 */
const char *tvid_status_name(tvid_status_t status);

/** @brief Size in bytes of tvid_real_t this library was compiled with (4 or 8). */
uint32_t tvid_real_size(void);

#ifdef __cplusplus
}
#endif

#endif /* TVID_COMMON_H */
