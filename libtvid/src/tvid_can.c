/* SPDX-License-Identifier: MIT */
#include "tvid/tvid_can.h"

#include <float.h>
#include <string.h>

/* The wire format is IEEE-754 binary32, copied bit for bit: float must have that format. */
#if (FLT_RADIX != 2) || (FLT_MANT_DIG != 24) || (FLT_MAX_EXP != 128) || (FLT_MIN_EXP != -125)
#error "tvid_can: float must be IEEE-754 binary32"
#endif

#define F32_EXP_MASK 0x7F800000UL

const char *tvid_can_status_name(tvid_can_status_t status)
{
    const char *name = "unknown status";
    switch (status)
    {
    case TVID_CAN_OK:
        name = "ok";
        break;
    case TVID_CAN_ERR_ARGUMENT:
        name = "invalid argument";
        break;
    case TVID_CAN_ERR_NONFINITE:
        name = "non-finite value";
        break;
    case TVID_CAN_ERR_ID:
        name = "not our identifier";
        break;
    case TVID_CAN_ERR_RTR:
        name = "remote frame";
        break;
    case TVID_CAN_ERR_LENGTH:
        name = "wrong length";
        break;
    case TVID_CAN_ERR_DATA_TYPE:
        name = "wrong data type";
        break;
    case TVID_CAN_ERR_SERVICE:
        name = "wrong service code";
        break;
    case TVID_CAN_ERR_NODE:
        name = "wrong node-id";
        break;
    case TVID_CAN_ERR_VALUE:
        name = "undefined payload value";
        break;
    default:
        name = "unknown status";
        break;
    }
    return name;
}

tvid_can_status_t tvid_can_base_check(uint32_t id_base)
{
    return (id_base <= (TVID_CAN_SFF_MAX - TVID_CAN_ID_SPAN)) ? TVID_CAN_OK : TVID_CAN_ERR_ARGUMENT;
}

uint32_t tvid_can_id(uint32_t id_base, tvid_can_msg_t msg)
{
    return (id_base + (uint32_t)msg) & TVID_CAN_SFF_MAX;
}

bool tvid_can_msg_is_float(tvid_can_msg_t msg)
{
    bool is_float = false;
    switch (msg)
    {
    case TVID_CAN_MSG_E:
    case TVID_CAN_MSG_U:
    case TVID_CAN_MSG_FT:
    case TVID_CAN_MSG_KE:
    case TVID_CAN_MSG_KEDOT:
    case TVID_CAN_MSG_ZETA:
    case TVID_CAN_MSG_OMEGA:
    case TVID_CAN_MSG_SIGMA_KE:
    case TVID_CAN_MSG_SIGMA_KEDOT:
    case TVID_CAN_MSG_SIGMA_ZETA:
    case TVID_CAN_MSG_SIGMA_OMEGA:
    case TVID_CAN_MSG_INNOV:
        is_float = true;
        break;
    case TVID_CAN_MSG_DETECTION:
    case TVID_CAN_MSG_HEALTH:
    case TVID_CAN_MSG_VERDICT:
    default:
        is_float = false;
        break;
    }
    return is_float;
}

tvid_can_status_t tvid_can_classify(uint32_t id_base, uint32_t id, tvid_can_msg_t *msg)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((msg != NULL) && (tvid_can_base_check(id_base) == TVID_CAN_OK))
    {
        const uint32_t plain = id & ~TVID_CAN_FLAG_RTR;
        status = TVID_CAN_ERR_ID;
        /* An extended identifier keeps its flag in plain, so it never lies in the window. */
        if ((plain >= id_base) && ((plain - id_base) <= TVID_CAN_ID_SPAN))
        {
            const uint32_t ofs = plain - id_base;
            status = TVID_CAN_OK;
            switch (ofs)
            {
            case 0U:
                *msg = TVID_CAN_MSG_E;
                break;
            case 1U:
                *msg = TVID_CAN_MSG_U;
                break;
            case 2U:
                *msg = TVID_CAN_MSG_FT;
                break;
            case 10U:
                *msg = TVID_CAN_MSG_KE;
                break;
            case 11U:
                *msg = TVID_CAN_MSG_KEDOT;
                break;
            case 12U:
                *msg = TVID_CAN_MSG_ZETA;
                break;
            case 13U:
                *msg = TVID_CAN_MSG_OMEGA;
                break;
            case 14U:
                *msg = TVID_CAN_MSG_DETECTION;
                break;
            case 15U:
                *msg = TVID_CAN_MSG_HEALTH;
                break;
            case 16U:
                *msg = TVID_CAN_MSG_SIGMA_KE;
                break;
            case 17U:
                *msg = TVID_CAN_MSG_SIGMA_KEDOT;
                break;
            case 18U:
                *msg = TVID_CAN_MSG_SIGMA_ZETA;
                break;
            case 19U:
                *msg = TVID_CAN_MSG_SIGMA_OMEGA;
                break;
            case 20U:
                *msg = TVID_CAN_MSG_INNOV;
                break;
            case 21U:
                *msg = TVID_CAN_MSG_VERDICT;
                break;
            default:
                status = TVID_CAN_ERR_ID; /* 3..9: unassigned offsets */
                break;
            }
        }
    }
    return status;
}

static uint32_t f32_bits(float v)
{
    uint32_t bits = 0U;
    /* cppcheck-suppress misra-c2012-21.15 ; deviation D2: IEEE-754 bits through memcpy */
    (void)memcpy(&bits, &v, sizeof bits);
    return bits;
}

void tvid_can_put_f32(uint8_t dst[4], float v)
{
    const uint32_t bits = f32_bits(v);
    dst[0] = (uint8_t)(bits >> 24);
    dst[1] = (uint8_t)(bits >> 16);
    dst[2] = (uint8_t)(bits >> 8);
    dst[3] = (uint8_t)bits;
}

float tvid_can_get_f32(const uint8_t src[4])
{
    const uint32_t bits = ((uint32_t)src[0] << 24) | ((uint32_t)src[1] << 16) |
                          ((uint32_t)src[2] << 8) | (uint32_t)src[3];
    float v = 0.0F;
    /* cppcheck-suppress misra-c2012-21.15 ; deviation D2: IEEE-754 bits through memcpy */
    (void)memcpy(&v, &bits, sizeof v);
    return v;
}

/* NaN and Inf are exactly the patterns with an all-ones exponent; no libm needed. */
static bool f32_finite(float v)
{
    return (f32_bits(v) & F32_EXP_MASK) != F32_EXP_MASK;
}

static void put_header(tvid_can_frame_t *f, uint32_t id_base, tvid_can_msg_t msg, uint8_t node_id,
                       uint8_t type, uint8_t code)
{
    f->id = tvid_can_id(id_base, msg);
    f->len = (uint8_t)TVID_CAN_DLC;
    f->data[0] = node_id;
    f->data[1] = type;
    f->data[2] = (uint8_t)TVID_CAN_SERVICE_NOD;
    f->data[3] = code;
}

/* Everything up to (not including) the payload check, in the documented order. */
static tvid_can_status_t check_frame(const tvid_can_frame_t *f, uint8_t node_id, uint8_t type)
{
    tvid_can_status_t status = TVID_CAN_OK;
    if ((f->id & TVID_CAN_FLAG_RTR) != 0U)
    {
        status = TVID_CAN_ERR_RTR;
    }
    else if (f->len != TVID_CAN_DLC)
    {
        status = TVID_CAN_ERR_LENGTH;
    }
    else if (f->data[1] != type)
    {
        status = TVID_CAN_ERR_DATA_TYPE;
    }
    else if (f->data[2] != TVID_CAN_SERVICE_NOD)
    {
        status = TVID_CAN_ERR_SERVICE;
    }
    else if (f->data[0] != node_id)
    {
        status = TVID_CAN_ERR_NODE;
    }
    else
    {
        /* all header fields as expected */
    }
    return status;
}

/* Classify and check the header of a frame that must be message @p want. */
static tvid_can_status_t check_kind(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                    tvid_can_msg_t want, uint8_t type)
{
    tvid_can_msg_t msg = TVID_CAN_MSG_E;
    tvid_can_status_t status = tvid_can_classify(id_base, f->id, &msg);
    if ((status == TVID_CAN_OK) && (msg != want))
    {
        status = TVID_CAN_ERR_ID;
    }
    if (status == TVID_CAN_OK)
    {
        status = check_frame(f, node_id, type);
    }
    return status;
}

tvid_can_status_t tvid_can_encode_float(tvid_can_frame_t *f, uint32_t id_base, tvid_can_msg_t msg,
                                        uint8_t node_id, uint8_t code, float value)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (tvid_can_base_check(id_base) == TVID_CAN_OK) && tvid_can_msg_is_float(msg))
    {
        status = TVID_CAN_ERR_NONFINITE;
        if (f32_finite(value))
        {
            put_header(f, id_base, msg, node_id, (uint8_t)TVID_CAN_TYPE_FLOAT, code);
            tvid_can_put_f32(&f->data[4], value);
            status = TVID_CAN_OK;
        }
    }
    return status;
}

tvid_can_status_t tvid_can_decode_float(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                        tvid_can_msg_t *msg, uint8_t *code, float *value)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (msg != NULL) && (code != NULL) && (value != NULL))
    {
        tvid_can_msg_t kind = TVID_CAN_MSG_E;
        status = tvid_can_classify(id_base, f->id, &kind);
        if ((status == TVID_CAN_OK) && !tvid_can_msg_is_float(kind))
        {
            status = TVID_CAN_ERR_ID;
        }
        if (status == TVID_CAN_OK)
        {
            status = check_frame(f, node_id, (uint8_t)TVID_CAN_TYPE_FLOAT);
        }
        if (status == TVID_CAN_OK)
        {
            const float v = tvid_can_get_f32(&f->data[4]);
            if (f32_finite(v))
            {
                *msg = kind;
                *code = f->data[3];
                *value = v;
            }
            else
            {
                status = TVID_CAN_ERR_NONFINITE;
            }
        }
    }
    return status;
}

tvid_can_status_t tvid_can_encode_detection(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                            uint8_t code, const tvid_can_detection_t *d)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (d != NULL) && (tvid_can_base_check(id_base) == TVID_CAN_OK))
    {
        /* every bit of every byte is defined (byte 7's last one is Converging) */
        put_header(f, id_base, TVID_CAN_MSG_DETECTION, node_id, (uint8_t)TVID_CAN_TYPE_UCHAR4, code);
        f->data[4] = d->raw;
        f->data[5] = d->confirmed;
        f->data[6] = d->band_valid;
        f->data[7] = d->flags;
        status = TVID_CAN_OK;
    }
    return status;
}

tvid_can_status_t tvid_can_decode_detection(const tvid_can_frame_t *f, uint32_t id_base,
                                            uint8_t node_id, uint8_t *code, tvid_can_detection_t *d)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (code != NULL) && (d != NULL))
    {
        status = check_kind(f, id_base, node_id, TVID_CAN_MSG_DETECTION, (uint8_t)TVID_CAN_TYPE_UCHAR4);
        if (status == TVID_CAN_OK)
        {
            *code = f->data[3];
            d->raw = f->data[4];
            d->confirmed = f->data[5];
            d->band_valid = f->data[6];
            d->flags = f->data[7];
        }
    }
    return status;
}

tvid_can_status_t tvid_can_encode_health(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                         uint8_t code, const tvid_can_health_t *h)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (h != NULL) && (tvid_can_base_check(id_base) == TVID_CAN_OK))
    {
        status = TVID_CAN_ERR_VALUE;
        if (h->state < TVID_CAN_STATE_COUNT)
        {
            put_header(f, id_base, TVID_CAN_MSG_HEALTH, node_id, (uint8_t)TVID_CAN_TYPE_UCHAR4, code);
            f->data[4] = h->state;
            f->data[5] = h->rejected;
            f->data[6] = h->lost;
            f->data[7] = h->duplicate;
            status = TVID_CAN_OK;
        }
    }
    return status;
}

tvid_can_status_t tvid_can_decode_health(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                         uint8_t *code, tvid_can_health_t *h)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (code != NULL) && (h != NULL))
    {
        status = check_kind(f, id_base, node_id, TVID_CAN_MSG_HEALTH, (uint8_t)TVID_CAN_TYPE_UCHAR4);
        if ((status == TVID_CAN_OK) && (f->data[4] >= TVID_CAN_STATE_COUNT))
        {
            status = TVID_CAN_ERR_VALUE;
        }
        if (status == TVID_CAN_OK)
        {
            *code = f->data[3];
            h->state = f->data[4];
            h->rejected = f->data[5];
            h->lost = f->data[6];
            h->duplicate = f->data[7];
        }
    }
    return status;
}

/* The innovation byte's rules: defined bits only, RAW needs VALID, CONFIRMED_NOW needs
 * CONFIRMED and RAW; the direction in range, 0 without a valid statistic. */
static bool innov_ok(uint8_t innov, uint8_t direction)
{
    const bool valid = (innov & TVID_CAN_INNOV_VALID) != 0U;
    const bool raw = (innov & TVID_CAN_INNOV_RAW) != 0U;
    const bool confirmed = (innov & TVID_CAN_INNOV_CONFIRMED) != 0U;
    const bool now = (innov & TVID_CAN_INNOV_CONFIRMED_NOW) != 0U;
    return ((innov & (uint8_t)~TVID_CAN_INNOV_DEFINED) == 0U) && (!raw || valid) && (!now || (confirmed && raw)) &&
           (direction < TVID_CAN_INNOV_DIRS) && (valid || (direction == 0U));
}

/* The source and flag bytes' rules: a defined source, NONE exactly without a verdict, INNOV
 * only with the innovation detector's confirmation; defined flags only, NOW needs DETECTED. */
static bool verdict_ok(uint8_t innov, uint8_t source, uint8_t flags)
{
    const bool detected = (flags & TVID_CAN_VERDICT_DETECTED) != 0U;
    const bool now = (flags & TVID_CAN_VERDICT_NOW) != 0U;
    const bool none = source == TVID_CAN_SOURCE_NONE;
    const bool defined = (source < TVID_CAN_SOURCE_DETECTORS) || (source == TVID_CAN_SOURCE_INNOV) || none;
    return defined && ((none && !detected) || (!none && detected)) &&
           ((source != TVID_CAN_SOURCE_INNOV) || ((innov & TVID_CAN_INNOV_CONFIRMED) != 0U)) &&
           ((flags & (uint8_t)~TVID_CAN_VERDICT_DEFINED) == 0U) && (!now || detected);
}

static bool verdict_payload_ok(const tvid_can_verdict_t *v)
{
    return innov_ok(v->innov, v->direction) && verdict_ok(v->innov, v->source, v->flags);
}

tvid_can_status_t tvid_can_encode_verdict(tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                          uint8_t code, const tvid_can_verdict_t *v)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (v != NULL) && (tvid_can_base_check(id_base) == TVID_CAN_OK))
    {
        status = TVID_CAN_ERR_VALUE;
        if (verdict_payload_ok(v))
        {
            put_header(f, id_base, TVID_CAN_MSG_VERDICT, node_id, (uint8_t)TVID_CAN_TYPE_UCHAR4, code);
            f->data[4] = v->innov;
            f->data[5] = v->direction;
            f->data[6] = v->source;
            f->data[7] = v->flags;
            status = TVID_CAN_OK;
        }
    }
    return status;
}

tvid_can_status_t tvid_can_decode_verdict(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node_id,
                                          uint8_t *code, tvid_can_verdict_t *v)
{
    tvid_can_status_t status = TVID_CAN_ERR_ARGUMENT;
    if ((f != NULL) && (code != NULL) && (v != NULL))
    {
        status = check_kind(f, id_base, node_id, TVID_CAN_MSG_VERDICT, (uint8_t)TVID_CAN_TYPE_UCHAR4);
        if (status == TVID_CAN_OK)
        {
            const tvid_can_verdict_t got = {f->data[4], f->data[5], f->data[6], f->data[7]};
            if (verdict_payload_ok(&got))
            {
                *code = f->data[3];
                v->innov = got.innov; /* field by field: no memcpy call on the Cortex-M */
                v->direction = got.direction;
                v->source = got.source;
                v->flags = got.flags;
            }
            else
            {
                status = TVID_CAN_ERR_VALUE;
            }
        }
    }
    return status;
}

uint8_t tvid_can_code_delta(uint8_t a, uint8_t b)
{
    return (uint8_t)((uint32_t)a - (uint32_t)b);
}
