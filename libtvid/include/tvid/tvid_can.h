/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_can.h
 * @brief CAN frame codec of the libtvid bus protocol (CANaerospace v1.7 general
 * message format). Pure functions: no OS, no state, no heap; reentrant.
 *
 * The single source of truth for identifiers, layouts, units and cycle times is
 * protocol/tvid.dbc; this codec is tested against it with cantools. Every frame
 * is a classic CAN data frame with an 11-bit identifier and 8 data bytes:
 *
 * | byte | field                                                              |
 * |------|--------------------------------------------------------------------|
 * | 0    | node-id of the transmitter (plant 10, support computer 20 default) |
 * | 1    | CANaerospace data type: FLOAT (2) or UCHAR4 (16)                   |
 * | 2    | service code: 0 (normal operation data)                            |
 * | 3    | message code: per-sample rolling counter 0..255                    |
 * | 4..7 | payload, big-endian (FLOAT: IEEE-754 single)                       |
 *
 * Identifiers are id_base + offset (id_base 200 by default: the CANaerospace
 * user-defined high-priority range is 200..299):
 *
 * | offset | message       | sender   | data type | payload                         |
 * |--------|---------------|----------|-----------|---------------------------------|
 * | 0      | e             | plant    | FLOAT     | tracking error [deg]            |
 * | 1      | u             | plant    | FLOAT     | stick deflection [stick units]  |
 * | 2      | ft            | plant    | FLOAT     | forcing function [deg], optional|
 * | 10     | Ke            | support  | FLOAT     | [stick/deg]                     |
 * | 11     | Kedot         | support  | FLOAT     | [stick s/deg]                   |
 * | 12     | zeta_nm       | support  | FLOAT     | [-]                             |
 * | 13     | omega_nm      | support  | FLOAT     | [rad/s]                         |
 * | 14     | detection     | support  | UCHAR4    | tvid_can_detection_t            |
 * | 15     | health        | support  | UCHAR4    | tvid_can_health_t               |
 * | 16     | sigma Ke      | support  | FLOAT     | sd of Ke [stick/deg], optional  |
 * | 17     | sigma Kedot   | support  | FLOAT     | sd of Kedot [stick s/deg], opt. |
 * | 18     | sigma zeta_nm | support  | FLOAT     | sd of zeta_nm [-], optional     |
 * | 19     | sigma omega_nm| support  | FLOAT     | sd of omega_nm [rad/s], optional|
 * | 20     | innovation    | support  | FLOAT     | statistic T [-], optional       |
 * | 21     | verdict       | support  | UCHAR4    | tvid_can_verdict_t, optional    |
 *
 * The sigma frames (tvid_sigma.h) are sent only by a node whose pipeline has the
 * uncertainty enabled; each is one FLOAT like the parameter it qualifies, so a
 * receiver decodes them with the same call and cantools with the same DBC rules
 * (four float32 frames rather than packed half floats: CANaerospace has no
 * half-float type, and the general message format leaves 4 payload bytes).
 * The innovation and verdict frames (tvid_innov.h, tvid_pipeline.h's verdict) are sent only
 * by a node whose pipeline has the innovation detector enabled: the statistic T as one FLOAT,
 * then one UCHAR4 with the detector's flags, the direction that gave T, the verdict's source
 * and the verdict's flags (tvid_can_verdict_t). Unlike the detection frame, whose every bit
 * is defined, the verdict frame has reserved bits and cross-field rules (a raw detection
 * needs a valid statistic, a source needs a verdict, ...): the encoder and the decoder both
 * check them, so a frame that breaks one never reaches the bus nor a receiver's state.
 * Decoders validate in a fixed order and report the first failure: identifier
 * (not one of ours, or not of the kind asked for; extended identifiers are never
 * ours), remote frame, length, data type, service code, node-id, then the payload
 * (non-finite float, unknown state, an undefined or inconsistent verdict). Encoders refuse what a
 * decoder would reject, so no conforming node puts an invalid frame on the bus.
 * Floats are packed through memcpy into a uint32_t (no type punning through
 * pointers or unions); float must be IEEE-754 binary32, which tvid_can.c
 * checks at compile time from <float.h> (#error otherwise). No libm is used.
 *
 * Optional: a libtvid configured with -DTVID_CAN=OFF (CMake) has neither this codec nor
 * the bus node (tvid_node.h), for an image with no bus of its own (the codec's text on the
 * Cortex-M4F: ASSURANCE.md, the cost table). This header stays installed; its functions
 * are absent from such a library.
 */
#ifndef TVID_CAN_H
#define TVID_CAN_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Data bytes of every frame of the protocol. */
#define TVID_CAN_DLC 8U
/** Default identifier base (CANaerospace user-defined high-priority range 200..299). */
#define TVID_CAN_ID_BASE_DEFAULT 200U
/** Largest offset of a message from the base: id_base + 21 must be an 11-bit identifier
 * (15 before the sigma frames, 19 before the innovation frames: bases 2027..2032 are no
 * longer accepted, whether or not a node sends the optional frames). */
#define TVID_CAN_ID_SPAN 21U
/** Largest 11-bit identifier. */
#define TVID_CAN_SFF_MAX 0x7FFU
/** Flag bits in tvid_can_frame_t.id, the values SocketCAN uses (CAN_EFF_FLAG, CAN_RTR_FLAG). */
#define TVID_CAN_FLAG_EXT 0x80000000U /**< 29-bit identifier (never one of ours) */
#define TVID_CAN_FLAG_RTR 0x40000000U /**< remote transmission request */

/** Default CANaerospace node-ids. */
#define TVID_CAN_NODE_PLANT_DEFAULT 10U
#define TVID_CAN_NODE_ASC_DEFAULT 20U

/** CANaerospace v1.7 data-type codes used here, and the service code of normal operation data. */
#define TVID_CAN_TYPE_FLOAT 2U
#define TVID_CAN_TYPE_UCHAR4 16U
#define TVID_CAN_SERVICE_NOD 0U

/** Flag bits of tvid_can_detection_t.flags (byte 7 of the detection frame). */
#define TVID_CAN_DET_CT_VALID 0x01U       /**< continuous model valid (TVID_D2C_VALID_CT) */
#define TVID_CAN_DET_GAINS_VALID 0x02U    /**< Ke, Kedot valid (TVID_D2C_VALID_GAINS) */
#define TVID_CAN_DET_NM_VALID 0x04U       /**< zeta_nm, omega_nm valid (TVID_D2C_VALID_NM) */
#define TVID_CAN_DET_ESTIMATING 0x08U     /**< theta was updated at this sample */
#define TVID_CAN_DET_STALE 0x10U          /**< paused after a long gap, re-filling */
#define TVID_CAN_DET_BRIDGED 0x20U        /**< lost samples just before were bridged by hold */
#define TVID_CAN_DET_INPUT_REJECTED 0x40U /**< the estimator rejected this sample */
#define TVID_CAN_DET_CONVERGING 0x80U     /**< the estimate is converging, not to be trusted
                                               (tvid_pipeline_output_t.converging; 0 with the
                                               uncertainty off). Was reserved (always 0). */

/** Bits of tvid_can_verdict_t.innov (byte 4 of the verdict frame): the innovation detector's
 * output (tvid_innov_output_t) at this sample. */
#define TVID_CAN_INNOV_VALID 0x01U         /**< T is defined (the statistic frame holds it) */
#define TVID_CAN_INNOV_RAW 0x02U           /**< T above the threshold; needs VALID */
#define TVID_CAN_INNOV_CONFIRMED 0x04U     /**< a confirmed detection exists (latched) */
#define TVID_CAN_INNOV_CONFIRMED_NOW 0x08U /**< confirmed at this sample; needs CONFIRMED and RAW */
#define TVID_CAN_INNOV_DEFINED 0x0FU       /**< every defined bit; bits 4..7 are reserved (0) */
/** Directions the verdict frame's byte 5 can name: 0 .. TVID_CAN_INNOV_DIRS - 1. */
#define TVID_CAN_INNOV_DIRS 8U

/** tvid_can_verdict_t.source (byte 6): parameter detector i is i (0 .. TVID_CAN_SOURCE_DETECTORS
 * - 1, bit i of the detection frame); the innovation detector and "no verdict yet" are fixed
 * codes, independent of the transmitter's capacities (TVID_DETECTORS_MAX). Others are undefined. */
#define TVID_CAN_SOURCE_DETECTORS 8U
#define TVID_CAN_SOURCE_INNOV 0x80U
#define TVID_CAN_SOURCE_NONE 0xFFU

/** Bits of tvid_can_verdict_t.flags (byte 7). */
#define TVID_CAN_VERDICT_DETECTED 0x01U  /**< the bank has a verdict (latched) */
#define TVID_CAN_VERDICT_NOW 0x02U       /**< ... reached at this sample; needs DETECTED */
#define TVID_CAN_VERDICT_RETRIEVED 0x04U /**< the parameters were retrieved at this sample
                                              (tvid_pipeline_output_t.retrieved) */
#define TVID_CAN_VERDICT_DEFINED 0x07U   /**< every defined bit; bits 3..7 are reserved (0) */

/** Codec status: 0 is success, every failure is negative and distinct. */
typedef enum
{
    TVID_CAN_OK = 0,
    TVID_CAN_ERR_ARGUMENT = -1,   /**< null pointer, id_base out of range, wrong kind for the call */
    TVID_CAN_ERR_NONFINITE = -2,  /**< FLOAT payload is NaN or infinite */
    TVID_CAN_ERR_ID = -32,        /**< identifier is not one of ours (or not the kind asked for) */
    TVID_CAN_ERR_RTR = -33,       /**< remote frame on one of our identifiers */
    TVID_CAN_ERR_LENGTH = -34,    /**< data length is not 8 */
    TVID_CAN_ERR_DATA_TYPE = -35, /**< byte 1 is not the data type of that message */
    TVID_CAN_ERR_SERVICE = -36,   /**< byte 2 is not 0 (normal operation data) */
    TVID_CAN_ERR_NODE = -37,      /**< byte 0 is not the expected transmitter's node-id */
    TVID_CAN_ERR_VALUE = -38      /**< an undefined health state, or a verdict payload that breaks
                                       a rule of tvid_can_verdict_t */
} tvid_can_status_t;

/** Messages of the protocol; the value is the identifier offset from id_base. */
typedef enum
{
    TVID_CAN_MSG_E = 0,
    TVID_CAN_MSG_U = 1,
    TVID_CAN_MSG_FT = 2, /**< forcing function (PlantFt), read by a node configured to expect it */
    TVID_CAN_MSG_KE = 10,
    TVID_CAN_MSG_KEDOT = 11,
    TVID_CAN_MSG_ZETA = 12,
    TVID_CAN_MSG_OMEGA = 13,
    TVID_CAN_MSG_DETECTION = 14,
    TVID_CAN_MSG_HEALTH = 15,
    TVID_CAN_MSG_SIGMA_KE = 16,    /**< sd of Ke (with the uncertainty enabled) */
    TVID_CAN_MSG_SIGMA_KEDOT = 17,
    TVID_CAN_MSG_SIGMA_ZETA = 18,
    TVID_CAN_MSG_SIGMA_OMEGA = 19,
    TVID_CAN_MSG_INNOV = 20,   /**< innovation statistic T (with the innovation detector enabled) */
    TVID_CAN_MSG_VERDICT = 21  /**< innovation flags and the verdict (tvid_can_verdict_t) */
} tvid_can_msg_t;

/** Estimator state carried by the health frame (byte 4). */
typedef enum
{
    TVID_CAN_STATE_WAITING = 0,       /**< warming up: before start_sample, delay line filling */
    TVID_CAN_STATE_ESTIMATING = 1,    /**< theta updated at the last sample */
    TVID_CAN_STATE_STALE = 2,         /**< paused after a long gap, re-filling */
    TVID_CAN_STATE_INPUT_REJECTED = 3 /**< the last sample was rejected by the estimator */
} tvid_can_state_t;

#define TVID_CAN_STATE_COUNT 4U

/**
 * One classic CAN frame. id: the 11-bit identifier, optionally OR-ed with
 * TVID_CAN_FLAG_EXT (then a 29-bit identifier) or TVID_CAN_FLAG_RTR; len: the
 * data length 0..8; data: bytes beyond len are don't-care.
 */
typedef struct
{
    uint32_t id;
    uint8_t len;
    uint8_t data[8];
} tvid_can_frame_t;

/** Payload of the detection frame; bit i of raw/confirmed/band_valid is detector i. */
typedef struct
{
    uint8_t raw;        /**< byte 4: raw detection at this sample */
    uint8_t confirmed;  /**< byte 5: a confirmed detection exists (latched) */
    uint8_t band_valid; /**< byte 6: a band centre existed and the sample was valid */
    uint8_t flags;      /**< byte 7: TVID_CAN_DET_* (every bit defined) */
} tvid_can_detection_t;

/** Payload of the health frame. The counters are rolling: the true count mod 256. */
typedef struct
{
    uint8_t state;     /**< byte 4: tvid_can_state_t, < TVID_CAN_STATE_COUNT */
    uint8_t rejected;  /**< byte 5: input frames rejected */
    uint8_t lost;      /**< byte 6: samples lost */
    uint8_t duplicate; /**< byte 7: duplicate or late frames discarded */
} tvid_can_health_t;

/**
 * Payload of the verdict frame. The rules the codec enforces (TVID_CAN_ERR_VALUE otherwise):
 * - innov has only TVID_CAN_INNOV_DEFINED bits; RAW needs VALID; CONFIRMED_NOW needs
 *   CONFIRMED and RAW (the confirming sample is a raw one);
 * - direction < TVID_CAN_INNOV_DIRS, and 0 without VALID;
 * - source is a detector index (< TVID_CAN_SOURCE_DETECTORS), TVID_CAN_SOURCE_INNOV or
 *   TVID_CAN_SOURCE_NONE; NONE exactly when flags has no DETECTED; INNOV needs innov CONFIRMED
 *   (both are latched: the innovation detector's confirmation stays with its verdict);
 * - flags has only TVID_CAN_VERDICT_DEFINED bits; NOW needs DETECTED.
 */
typedef struct
{
    uint8_t innov;     /**< byte 4: TVID_CAN_INNOV_* */
    uint8_t direction; /**< byte 5: the direction that gave T (tvid_innov_output_t.dir) */
    uint8_t source;    /**< byte 6: which stage gave the verdict (TVID_CAN_SOURCE_*) */
    uint8_t flags;     /**< byte 7: TVID_CAN_VERDICT_* */
} tvid_can_verdict_t;

/**
 * @brief Short human-readable name of a codec status ("ok", "wrong length", ...).
 * Never returns NULL; unknown codes give "unknown status". Cost O(1).
 */
const char *tvid_can_status_name(tvid_can_status_t status);

/**
 * @brief Check an identifier base: id_base + TVID_CAN_ID_SPAN must not exceed 0x7FF.
 * @return TVID_CAN_OK or TVID_CAN_ERR_ARGUMENT. Cost O(1).
 */
tvid_can_status_t tvid_can_base_check(uint32_t id_base);

/**
 * @brief The 11-bit identifier of @p msg: id_base + msg. The caller checks
 * id_base with tvid_can_base_check(); the result is masked to 11 bits. Cost O(1). Cannot fail.
 */
uint32_t tvid_can_id(uint32_t id_base, tvid_can_msg_t msg);

/**
 * @brief Which message of the protocol frame identifier @p id is.
 * @return TVID_CAN_OK with *msg set; TVID_CAN_ERR_ID when @p id (flags included,
 *         TVID_CAN_FLAG_RTR ignored) is not id_base + one of the offsets;
 *         TVID_CAN_ERR_ARGUMENT for a null @p msg or a bad id_base. Cost O(1).
 */
tvid_can_status_t tvid_can_classify(uint32_t id_base, uint32_t id, tvid_can_msg_t *msg);

/**
 * @brief true when @p msg carries a FLOAT payload (e, u, ft, Ke, Kedot, zeta_nm, omega_nm, their
 * sigmas, the innovation statistic).
 * Cost O(1).
 */
bool tvid_can_msg_is_float(tvid_can_msg_t msg);

/**
 * @brief Store @p v as IEEE-754 binary32, big-endian, in dst[0..3]. Any bit
 * pattern (NaN, Inf, -0) is stored as is. Cost O(1). Cannot fail.
 */
void tvid_can_put_f32(uint8_t dst[4], float v);

/** @brief Read a big-endian IEEE-754 binary32 from src[0..3], bit-exact. Cost O(1). */
float tvid_can_get_f32(const uint8_t src[4]);

/**
 * @brief Encode a FLOAT message (e, u, ft, Ke, Kedot, zeta_nm, omega_nm, their sigmas, the
 * innovation statistic).
 * @param f        written in full on success (id without flags, len 8); untouched on failure.
 * @param node_id  the transmitter's node-id, byte 0.
 * @param code     message code, byte 3.
 * @return TVID_CAN_OK; TVID_CAN_ERR_ARGUMENT (null @p f, bad id_base, @p msg not a
 *         FLOAT message); TVID_CAN_ERR_NONFINITE when @p value is NaN or infinite.
 * Cost O(1).
 */
tvid_can_status_t tvid_can_encode_float(tvid_can_frame_t *f, uint32_t id_base, tvid_can_msg_t msg,
                                        uint8_t node_id, uint8_t code, float value);

/**
 * @brief Decode and validate a FLOAT message of any of the twelve kinds.
 * @param node_id  the node-id the transmitter must have.
 * @param msg      which of the FLOAT messages it is; written on success only.
 * @param code     message code (byte 3); written on success only.
 * @param value    the payload; written on success only.
 * @return TVID_CAN_OK; TVID_CAN_ERR_ARGUMENT (null pointer, bad id_base);
 *         TVID_CAN_ERR_ID (not one of our FLOAT messages); TVID_CAN_ERR_RTR;
 *         TVID_CAN_ERR_LENGTH (len != 8); TVID_CAN_ERR_DATA_TYPE (byte 1 != 2);
 *         TVID_CAN_ERR_SERVICE (byte 2 != 0); TVID_CAN_ERR_NODE (byte 0 != node_id);
 *         TVID_CAN_ERR_NONFINITE — in this order of precedence. Cost O(1).
 */
tvid_can_status_t tvid_can_decode_float(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                        tvid_can_msg_t *msg, uint8_t *code, float *value);

/**
 * @brief Encode the detection frame (UCHAR4).
 * @return TVID_CAN_OK; TVID_CAN_ERR_ARGUMENT (null pointer, bad id_base; @p f untouched).
 *         Every payload value is defined. Cost O(1).
 */
tvid_can_status_t tvid_can_encode_detection(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                            uint8_t code, const tvid_can_detection_t *d);

/**
 * @brief Decode and validate the detection frame. Failures as tvid_can_decode_float()
 * (data type must be 16), without a payload check (every bit is defined).
 * @p code and @p d are written on success only. Cost O(1).
 */
tvid_can_status_t tvid_can_decode_detection(const tvid_can_frame_t *f, uint32_t id_base,
                                            uint8_t node_id, uint8_t *code, tvid_can_detection_t *d);

/**
 * @brief Encode the health frame (UCHAR4).
 * @return TVID_CAN_OK; TVID_CAN_ERR_ARGUMENT (null pointer, bad id_base);
 *         TVID_CAN_ERR_VALUE for h->state >= TVID_CAN_STATE_COUNT. Cost O(1).
 */
tvid_can_status_t tvid_can_encode_health(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                         uint8_t code, const tvid_can_health_t *h);

/**
 * @brief Decode and validate the health frame. Failures as tvid_can_decode_detection(),
 * TVID_CAN_ERR_VALUE for an undefined state. Written on success only. Cost O(1).
 */
tvid_can_status_t tvid_can_decode_health(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                         uint8_t *code, tvid_can_health_t *h);

/**
 * @brief Encode the verdict frame (UCHAR4).
 * @return TVID_CAN_OK; TVID_CAN_ERR_ARGUMENT (null pointer, bad id_base); TVID_CAN_ERR_VALUE
 *         for a payload that breaks a rule of tvid_can_verdict_t. @p f untouched on failure.
 *         Cost O(1).
 */
tvid_can_status_t tvid_can_encode_verdict(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                          uint8_t code, const tvid_can_verdict_t *v);

/**
 * @brief Decode and validate the verdict frame. Failures as tvid_can_decode_detection(), then
 * TVID_CAN_ERR_VALUE for a payload that breaks a rule of tvid_can_verdict_t. @p code and @p v
 * are written on success only. Cost O(1).
 */
tvid_can_status_t tvid_can_decode_verdict(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                          uint8_t *code, tvid_can_verdict_t *v);

/**
 * @brief Difference a - b of two rolling 8-bit values, as the unsigned count
 * 0..255 of increments from b to a: how a host unwraps the health counters and
 * how a receiver measures the distance between message codes. Cost O(1).
 */
uint8_t tvid_can_code_delta(uint8_t a, uint8_t b);

#ifdef __cplusplus
}
#endif

#endif /* TVID_CAN_H */
