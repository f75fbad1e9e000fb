/* SPDX-License-Identifier: MIT */
/*
 * fuzz_can.c - the CAN frame decoders on arbitrary frames.
 *
 * Input: identifier (with any flag bits), length byte, 8 data bytes, the identifier base and
 * the expected node-id (each either the default or arbitrary). All four decoders and the
 * classifier run on every frame. Their statuses must equal those of a reference decoder
 * written here from tvid_can.h alone (the documented order: identifier, remote frame,
 * length, data type, service code, node-id, payload). Outputs are written on success only.
 * A decoded frame re-encodes to the same identifier and data bytes, and decodes again to the
 * same values; at most one decoder accepts a frame.
 */
#include "tvid/tvid_can.h"

#include "fuzz_common.h"

#define SENTINEL 0x5AU

/* Which message an identifier is, per the header's table; -1 when none. */
static int ref_msg(uint32_t id_base, uint32_t id)
{
    static const int offsets[15] = {0, 1, 2, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21};
    const uint32_t plain = id & ~TVID_CAN_FLAG_RTR;
    for (int i = 0; i < 15; i++)
    {
        if (plain == id_base + (uint32_t)offsets[i])
        {
            return offsets[i];
        }
    }
    return -1;
}

static bool ref_float_kind(int m)
{
    return (m >= 0) && ((m <= 13) || ((m >= 16) && (m <= 20))); /* 14, 15, 21: the UCHAR4 messages */
}

/* The verdict payload's rules, from the list in tvid_can.h's tvid_can_verdict_t. */
static bool ref_verdict_ok(const uint8_t p[4])
{
    const uint8_t in = p[0], dir = p[1], src = p[2], fl = p[3];
    const bool valid = (in & 1U) != 0U, raw = (in & 2U) != 0U, conf = (in & 4U) != 0U, now = (in & 8U) != 0U;
    const bool det = (fl & 1U) != 0U, vnow = (fl & 2U) != 0U;
    return (in <= 15U) && (!raw || valid) && (!now || (conf && raw)) && (dir <= 7U) && (valid || (dir == 0U)) &&
           ((src <= 7U) || (src == 128U) || (src == 255U)) && ((src == 255U) == !det) && ((src != 128U) || conf) &&
           (fl <= 7U) && (!vnow || det);
}

/* The documented precedence for one decoder: kind is "float" (-1), 14, 15 or 21. */
static tvid_can_status_t ref_decode(const tvid_can_frame_t *f, uint32_t id_base, uint8_t node, int kind)
{
    if ((id_base + TVID_CAN_ID_SPAN) > TVID_CAN_SFF_MAX)
    {
        return TVID_CAN_ERR_ARGUMENT;
    }
    const int m = ref_msg(id_base, f->id);
    const bool right_kind = (kind < 0) ? ref_float_kind(m) : (m == kind);
    if (!right_kind)
    {
        return TVID_CAN_ERR_ID;
    }
    if ((f->id & TVID_CAN_FLAG_RTR) != 0U)
    {
        return TVID_CAN_ERR_RTR;
    }
    if (f->len != TVID_CAN_DLC)
    {
        return TVID_CAN_ERR_LENGTH;
    }
    if (f->data[1] != ((kind < 0) ? TVID_CAN_TYPE_FLOAT : TVID_CAN_TYPE_UCHAR4))
    {
        return TVID_CAN_ERR_DATA_TYPE;
    }
    if (f->data[2] != TVID_CAN_SERVICE_NOD)
    {
        return TVID_CAN_ERR_SERVICE;
    }
    if (f->data[0] != node)
    {
        return TVID_CAN_ERR_NODE;
    }
    if (kind < 0)
    {
        const uint32_t bits = ((uint32_t)f->data[4] << 24) | ((uint32_t)f->data[5] << 16) |
                              ((uint32_t)f->data[6] << 8) | (uint32_t)f->data[7];
        return ((bits & 0x7F800000U) == 0x7F800000U) ? TVID_CAN_ERR_NONFINITE : TVID_CAN_OK;
    }
    if (kind == TVID_CAN_MSG_DETECTION)
    {
        return TVID_CAN_OK; /* every bit defined (bit 7 of byte 7: Converging) */
    }
    if (kind == TVID_CAN_MSG_VERDICT)
    {
        return ref_verdict_ok(&f->data[4]) ? TVID_CAN_OK : TVID_CAN_ERR_VALUE;
    }
    return (f->data[4] >= TVID_CAN_STATE_COUNT) ? TVID_CAN_ERR_VALUE : TVID_CAN_OK;
}

static void same_bytes(const tvid_can_frame_t *a, const tvid_can_frame_t *b)
{
    FUZZ_ASSERT(b->len == TVID_CAN_DLC && (a->id & 0x7FFU) == b->id && (a->id & ~0x7FFU) == 0U);
    FUZZ_ASSERT(memcmp(a->data, b->data, 8U) == 0);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size};
    const uint8_t sel = fuzz_u8(&in);
    const uint32_t id_base = ((sel & 1U) != 0U) ? (fuzz_u32(&in) & 0xFFFU) : TVID_CAN_ID_BASE_DEFAULT;
    const uint8_t node = ((sel & 2U) != 0U) ? fuzz_u8(&in) : (uint8_t)TVID_CAN_NODE_PLANT_DEFAULT;
    tvid_can_frame_t f;
    const uint32_t raw_id = fuzz_u32(&in);
    /* Mostly identifiers near ours, so the deeper checks are reached. */
    f.id = ((sel & 4U) != 0U) ? raw_id : ((id_base + (raw_id & 31U)) | (raw_id & 0xC0000000U & ((sel & 8U) ? ~0U : 0U)));
    f.len = ((sel & 16U) != 0U) ? fuzz_u8(&in) : (uint8_t)TVID_CAN_DLC;
    for (int i = 0; i < 8; i++)
    {
        f.data[i] = fuzz_u8(&in);
    }
    if ((sel & 32U) == 0U) /* a well-formed header under the fuzzed payload, most of the time */
    {
        f.data[0] = node;
        f.data[2] = 0U;
    }
    const tvid_can_frame_t orig = f;

    tvid_can_msg_t msg = (tvid_can_msg_t)SENTINEL;
    const tvid_can_status_t cs = tvid_can_classify(id_base, f.id, &msg);
    const int m = ref_msg(id_base, f.id);
    if (tvid_can_base_check(id_base) != TVID_CAN_OK)
    {
        FUZZ_ASSERT(cs == TVID_CAN_ERR_ARGUMENT && (id_base + TVID_CAN_ID_SPAN) > TVID_CAN_SFF_MAX);
    }
    else
    {
        FUZZ_ASSERT((cs == TVID_CAN_OK) == (m >= 0));
        FUZZ_ASSERT((cs == TVID_CAN_OK) ? ((int)msg == m) : (cs == TVID_CAN_ERR_ID && (int)msg == SENTINEL));
    }

    int accepted = 0;
    uint8_t code = SENTINEL;
    float value = 1.5f;
    msg = (tvid_can_msg_t)SENTINEL;
    tvid_can_status_t s = tvid_can_decode_float(&f, id_base, node, &msg, &code, &value);
    FUZZ_ASSERT(s == ref_decode(&f, id_base, node, -1));
    if (s == TVID_CAN_OK)
    {
        accepted++;
        FUZZ_ASSERT(tvid_can_msg_is_float(msg) && (int)msg == m && code == f.data[3] && isfinite(value));
        FUZZ_ASSERT(memcmp(&value, (float[]){tvid_can_get_f32(&f.data[4])}, sizeof value) == 0);
        tvid_can_frame_t g;
        FUZZ_ASSERT(tvid_can_encode_float(&g, id_base, msg, node, code, value) == TVID_CAN_OK);
        same_bytes(&f, &g);
    }
    else
    {
        FUZZ_ASSERT((int)msg == SENTINEL && code == SENTINEL && value == 1.5f);
    }

    tvid_can_detection_t d;
    memset(&d, SENTINEL, sizeof d);
    code = SENTINEL;
    s = tvid_can_decode_detection(&f, id_base, node, &code, &d);
    FUZZ_ASSERT(s == ref_decode(&f, id_base, node, TVID_CAN_MSG_DETECTION));
    if (s == TVID_CAN_OK)
    {
        accepted++;
        FUZZ_ASSERT(code == f.data[3] && d.raw == f.data[4] && d.confirmed == f.data[5] &&
                    d.band_valid == f.data[6] && d.flags == f.data[7]);
        tvid_can_frame_t g;
        FUZZ_ASSERT(tvid_can_encode_detection(&g, id_base, node, code, &d) == TVID_CAN_OK);
        same_bytes(&f, &g);
    }
    else
    {
        FUZZ_ASSERT(code == SENTINEL && d.raw == SENTINEL && d.flags == SENTINEL);
    }

    tvid_can_health_t h;
    memset(&h, SENTINEL, sizeof h);
    code = SENTINEL;
    s = tvid_can_decode_health(&f, id_base, node, &code, &h);
    FUZZ_ASSERT(s == ref_decode(&f, id_base, node, TVID_CAN_MSG_HEALTH));
    if (s == TVID_CAN_OK)
    {
        accepted++;
        FUZZ_ASSERT(code == f.data[3] && h.state < TVID_CAN_STATE_COUNT && h.state == f.data[4] &&
                    h.rejected == f.data[5] && h.lost == f.data[6] && h.duplicate == f.data[7]);
        tvid_can_frame_t g;
        FUZZ_ASSERT(tvid_can_encode_health(&g, id_base, node, code, &h) == TVID_CAN_OK);
        same_bytes(&f, &g);
    }
    else
    {
        FUZZ_ASSERT(code == SENTINEL && h.state == SENTINEL);
    }
    tvid_can_verdict_t v;
    memset(&v, SENTINEL, sizeof v);
    code = SENTINEL;
    s = tvid_can_decode_verdict(&f, id_base, node, &code, &v);
    FUZZ_ASSERT(s == ref_decode(&f, id_base, node, TVID_CAN_MSG_VERDICT));
    if (s == TVID_CAN_OK)
    {
        accepted++;
        FUZZ_ASSERT(code == f.data[3] && v.innov == f.data[4] && v.direction == f.data[5] &&
                    v.source == f.data[6] && v.flags == f.data[7]);
        tvid_can_frame_t g;
        FUZZ_ASSERT(tvid_can_encode_verdict(&g, id_base, node, code, &v) == TVID_CAN_OK);
        same_bytes(&f, &g);
    }
    else
    {
        FUZZ_ASSERT(code == SENTINEL && v.innov == SENTINEL && v.flags == SENTINEL);
        /* the encoder refuses exactly the payloads the decoder refuses */
        const tvid_can_verdict_t w = {f.data[4], f.data[5], f.data[6], f.data[7]};
        tvid_can_frame_t g;
        if (tvid_can_base_check(id_base) == TVID_CAN_OK)
        {
            FUZZ_ASSERT((tvid_can_encode_verdict(&g, id_base, node, 0U, &w) == TVID_CAN_OK) == ref_verdict_ok(&f.data[4]));
        }
    }
    FUZZ_ASSERT(accepted <= 1);
    /* The decoders never write the frame. */
    FUZZ_ASSERT(f.id == orig.id && f.len == orig.len && memcmp(f.data, orig.data, 8U) == 0);
    FUZZ_ASSERT(tvid_can_code_delta(f.data[3], (uint8_t)(f.data[3] - f.data[5])) == f.data[5]);
    return 0;
}
