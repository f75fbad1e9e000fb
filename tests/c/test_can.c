/* SPDX-License-Identifier: MIT */
/*
 * test_can.c - the CAN frame codec (tvid_can.h) against the protocol of
 * protocol/tvid.dbc: byte layouts (vectors produced by cantools from the DBC),
 * every boundary of the payloads, bit-exact float round trips, and each
 * rejection with its own status in the documented order of precedence.
 * tests/python/test_codec.py checks the same codec against cantools itself.
 */
#include "tvid_test.h"

#include "tvid/tvid_can.h"

#define BASE TVID_CAN_ID_BASE_DEFAULT
#define PLANT ((uint8_t)TVID_CAN_NODE_PLANT_DEFAULT)
#define ASC ((uint8_t)TVID_CAN_NODE_ASC_DEFAULT)

#define CHECK_CAN(a, b)                                                                            \
    do                                                                                             \
    {                                                                                              \
        const tvid_can_status_t tc_a = (a);                                                        \
        const tvid_can_status_t tc_b = (b);                                                        \
        tt_checks++;                                                                               \
        if ((tc_a != tc_b) && tt_report(__FILE__, __LINE__))                                       \
        {                                                                                          \
            (void)fprintf(stdout, "CHECK_CAN(%s, %s): %d (%s) != %d (%s)\n", #a, #b, (int)tc_a,    \
                          tvid_can_status_name(tc_a), (int)tc_b, tvid_can_status_name(tc_b));      \
        }                                                                                          \
    } while (0)

static tvid_can_frame_t frame_of(uint32_t id, uint8_t len, const uint8_t bytes[8])
{
    tvid_can_frame_t f;
    f.id = id;
    f.len = len;
    (void)memcpy(f.data, bytes, 8U);
    return f;
}

/* ------------------------------------------------------------------------ */

static void test_ids_and_base(void)
{
    CHECK_CAN(tvid_can_base_check(0U), TVID_CAN_OK);
    CHECK_CAN(tvid_can_base_check(200U), TVID_CAN_OK);
    CHECK_CAN(tvid_can_base_check(0x7FFU - 21U), TVID_CAN_OK); /* the innovation frames end at base + 21 */
    CHECK_CAN(tvid_can_base_check(0x7FFU - 20U), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_base_check(0x7FFU - 19U), TVID_CAN_ERR_ARGUMENT); /* accepted before them */
    CHECK_CAN(tvid_can_base_check(0xFFFFFFFFU), TVID_CAN_ERR_ARGUMENT);

    /* The DBC's identifiers at the default base. */
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_E), 200);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_U), 201);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_FT), 202);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_KE), 210);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_KEDOT), 211);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_ZETA), 212);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_OMEGA), 213);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_DETECTION), 214);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_HEALTH), 215);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_SIGMA_KE), 216);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_SIGMA_OMEGA), 219);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_INNOV), 220);
    CHECK_EQ_INT(tvid_can_id(BASE, TVID_CAN_MSG_VERDICT), 221);

    /* the FLOAT messages first (12 of them), then the three UCHAR4 ones */
    static const tvid_can_msg_t all[15] = {TVID_CAN_MSG_E,          TVID_CAN_MSG_U,           TVID_CAN_MSG_FT,
                                           TVID_CAN_MSG_KE,         TVID_CAN_MSG_KEDOT,       TVID_CAN_MSG_ZETA,
                                           TVID_CAN_MSG_OMEGA,      TVID_CAN_MSG_SIGMA_KE,    TVID_CAN_MSG_SIGMA_KEDOT,
                                           TVID_CAN_MSG_SIGMA_ZETA, TVID_CAN_MSG_SIGMA_OMEGA, TVID_CAN_MSG_INNOV,
                                           TVID_CAN_MSG_DETECTION,  TVID_CAN_MSG_HEALTH,      TVID_CAN_MSG_VERDICT};
    static const uint32_t bases[4] = {0U, 200U, 1000U, 0x7FFU - 21U};
    for (uint32_t b = 0U; b < 4U; b++)
    {
        uint32_t ours = 0U;
        for (uint32_t id = 0U; id <= 0x7FFU; id++)
        {
            tvid_can_msg_t m = TVID_CAN_MSG_E;
            const tvid_can_status_t s = tvid_can_classify(bases[b], id, &m);
            if (s == TVID_CAN_OK)
            {
                ours++;
                CHECK_EQ_INT(tvid_can_id(bases[b], m), id);
                /* a remote frame classifies the same; an extended identifier never */
                tvid_can_msg_t m2 = TVID_CAN_MSG_E;
                CHECK_CAN(tvid_can_classify(bases[b], id | TVID_CAN_FLAG_RTR, &m2), TVID_CAN_OK);
                CHECK_EQ_INT(m2, m);
            }
            else
            {
                CHECK_CAN(s, TVID_CAN_ERR_ID);
            }
            CHECK_CAN(tvid_can_classify(bases[b], id | TVID_CAN_FLAG_EXT, &m), TVID_CAN_ERR_ID);
        }
        CHECK_EQ_INT(ours, 15U);
        for (uint32_t i = 0U; i < 15U; i++)
        {
            tvid_can_msg_t m = TVID_CAN_MSG_E;
            CHECK_CAN(tvid_can_classify(bases[b], tvid_can_id(bases[b], all[i]), &m), TVID_CAN_OK);
            CHECK_EQ_INT(m, all[i]);
            CHECK(tvid_can_msg_is_float(all[i]) == (i < 12U));
        }
    }
    tvid_can_msg_t m = TVID_CAN_MSG_E;
    CHECK_CAN(tvid_can_classify(BASE, 200U, NULL), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_classify(0x7FFU, 200U, &m), TVID_CAN_ERR_ARGUMENT);
}

static void test_code_delta(void)
{
    CHECK_EQ_INT(tvid_can_code_delta(0U, 0U), 0);
    CHECK_EQ_INT(tvid_can_code_delta(0U, 255U), 1);
    CHECK_EQ_INT(tvid_can_code_delta(255U, 0U), 255);
    CHECK_EQ_INT(tvid_can_code_delta(3U, 250U), 9);
    for (uint32_t a = 0U; a < 256U; a++)
    {
        for (uint32_t d = 0U; d < 256U; d++)
        {
            CHECK_EQ_INT(tvid_can_code_delta((uint8_t)((a + d) & 0xFFU), (uint8_t)a), d);
        }
    }
}

/* Vectors: cantools.database.load_file('protocol/tvid.dbc').encode_message(...). */
static void test_wire_vectors(void)
{
    tvid_can_frame_t f;
    static const uint8_t e_one[8] = {0x0A, 0x02, 0x00, 0x0C, 0x3F, 0x80, 0x00, 0x00};
    CHECK_CAN(tvid_can_encode_float(&f, BASE, TVID_CAN_MSG_E, PLANT, 12U, 1.0F), TVID_CAN_OK);
    CHECK_EQ_INT(f.id, 0x0C8);
    CHECK_EQ_INT(f.len, 8);
    CHECK_BYTES_EQ(f.data, e_one, 8U);

    static const uint8_t ke_max[8] = {0x14, 0x02, 0x00, 0xFF, 0x7F, 0x7F, 0xFF, 0xFF};
    CHECK_CAN(tvid_can_encode_float(&f, BASE, TVID_CAN_MSG_KE, ASC, 255U, FLT_MAX), TVID_CAN_OK);
    CHECK_EQ_INT(f.id, 0x0D2);
    CHECK_BYTES_EQ(f.data, ke_max, 8U);

    /* Det0Raw, Det1Confirmed, Det7BandValid, CtValid */
    static const uint8_t det[8] = {0x14, 0x10, 0x00, 0x00, 0x01, 0x02, 0x80, 0x01};
    const tvid_can_detection_t d = {0x01U, 0x02U, 0x80U, 0x01U};
    CHECK_CAN(tvid_can_encode_detection(&f, BASE, ASC, 0U, &d), TVID_CAN_OK);
    CHECK_EQ_INT(f.id, 0x0D6);
    CHECK_BYTES_EQ(f.data, det, 8U);

    static const uint8_t health[8] = {0x14, 0x10, 0x00, 0x07, 0x02, 0x01, 0xFE, 0xFF};
    const tvid_can_health_t h = {2U, 1U, 254U, 255U};
    CHECK_CAN(tvid_can_encode_health(&f, BASE, ASC, 7U, &h), TVID_CAN_OK);
    CHECK_EQ_INT(f.id, 0x0D7);
    CHECK_BYTES_EQ(f.data, health, 8U);

    /* A shifted base moves every identifier, nothing else. */
    CHECK_CAN(tvid_can_encode_float(&f, 1000U, TVID_CAN_MSG_U, PLANT, 12U, 1.0F), TVID_CAN_OK);
    CHECK_EQ_INT(f.id, 1001);
}

static void roundtrip_bits(tvid_can_msg_t msg, uint32_t bits, uint8_t code)
{
    tvid_can_frame_t f;
    const float v = tt_f32_of_bits(bits);
    CHECK_CAN(tvid_can_encode_float(&f, BASE, msg, PLANT, code, v), TVID_CAN_OK);
    /* big-endian on the wire */
    CHECK_EQ_INT(f.data[4], (bits >> 24) & 0xFFU);
    CHECK_EQ_INT(f.data[5], (bits >> 16) & 0xFFU);
    CHECK_EQ_INT(f.data[6], (bits >> 8) & 0xFFU);
    CHECK_EQ_INT(f.data[7], bits & 0xFFU);
    tvid_can_msg_t m = TVID_CAN_MSG_HEALTH;
    uint8_t c = 0U;
    float back = 0.0F;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &back), TVID_CAN_OK);
    CHECK_EQ_INT(m, msg);
    CHECK_EQ_INT(c, code);
    CHECK_EQ_INT(tt_bits_of_f32(back), bits);
}

static void test_float_boundaries(void)
{
    static const uint32_t patterns[] = {
        0x00000000U, /* +0 */
        0x80000000U, /* -0 */
        0x00000001U, /* smallest subnormal */
        0x80000001U,
        0x007FFFFFU, /* largest subnormal */
        0x00800000U, /* FLT_MIN */
        0x80800000U,
        0x3F800000U, /* 1 */
        0xBF800000U, /* -1 */
        0x3F7FFFFFU, /* 1 - ulp */
        0x3F800001U, /* 1 + ulp */
        0x461C4000U, /* 1e4, the input limit */
        0x7F7FFFFFU, /* FLT_MAX */
        0xFF7FFFFFU, /* -FLT_MAX */
        0x7F000000U, 0x01000000U, 0x55555555U, 0xAAAAAAAAU & 0xFF7FFFFFU};
    static const tvid_can_msg_t floats[7] = {TVID_CAN_MSG_E,    TVID_CAN_MSG_U,     TVID_CAN_MSG_FT,
                                             TVID_CAN_MSG_KE,   TVID_CAN_MSG_KEDOT, TVID_CAN_MSG_ZETA,
                                             TVID_CAN_MSG_OMEGA};
    static const uint8_t codes[4] = {0U, 1U, 128U, 255U};
    for (size_t i = 0U; i < (sizeof patterns / sizeof patterns[0]); i++)
    {
        for (uint32_t k = 0U; k < 7U; k++)
        {
            roundtrip_bits(floats[k], patterns[i], codes[(i + k) % 4U]);
        }
    }
    CHECK_EQ_INT(tt_bits_of_f32(FLT_MAX), 0x7F7FFFFFU);
    CHECK_EQ_INT(tt_bits_of_f32(FLT_MIN), 0x00800000U);
    /* every finite exponent, random mantissas and signs */
    tt_rng_t rng = {20240601ULL};
    for (uint32_t i = 0U; i < 200000U; i++)
    {
        uint32_t bits = (uint32_t)(tt_rng_next(&rng) >> 32);
        if ((bits & 0x7F800000U) == 0x7F800000U)
        {
            bits &= 0xFF7FFFFFU; /* keep it finite */
        }
        roundtrip_bits(floats[i % 7U], bits, (uint8_t)(i & 0xFFU));
    }
    uint8_t buf[4];
    tvid_can_put_f32(buf, tt_f32_of_bits(0x7FC00001U)); /* the raw packer stores any pattern */
    CHECK_EQ_INT(tt_bits_of_f32(tvid_can_get_f32(buf)), 0x7FC00001U);
}

static void test_nonfinite(void)
{
    static const uint32_t bad[] = {0x7F800000U, 0xFF800000U, 0x7FC00000U, 0xFFC00000U,
                                   0x7F800001U, 0x7FFFFFFFU, 0xFFFFFFFFU};
    tvid_can_frame_t f;
    tvid_can_frame_t keep;
    (void)memset(&f, 0x5A, sizeof f);
    keep = f;
    for (size_t i = 0U; i < (sizeof bad / sizeof bad[0]); i++)
    {
        CHECK_CAN(tvid_can_encode_float(&f, BASE, TVID_CAN_MSG_E, PLANT, 0U, tt_f32_of_bits(bad[i])),
                  TVID_CAN_ERR_NONFINITE);
        CHECK_BYTES_EQ(&f, &keep, sizeof f); /* untouched */

        const uint8_t bytes[8] = {PLANT, 2U, 0U, 9U, (uint8_t)(bad[i] >> 24), (uint8_t)(bad[i] >> 16),
                                  (uint8_t)(bad[i] >> 8), (uint8_t)bad[i]};
        const tvid_can_frame_t in = frame_of(201U, 8U, bytes);
        tvid_can_msg_t m = TVID_CAN_MSG_HEALTH;
        uint8_t c = 77U;
        float v = 3.0F;
        CHECK_CAN(tvid_can_decode_float(&in, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_NONFINITE);
        CHECK_EQ_INT(m, TVID_CAN_MSG_HEALTH); /* outputs untouched */
        CHECK_EQ_INT(c, 77);
        CHECK_EQ_INT(tt_bits_of_f32(v), tt_bits_of_f32(3.0F));
    }
}

static void test_float_rejections(void)
{
    const uint8_t good[8] = {PLANT, 2U, 0U, 5U, 0x3F, 0x80, 0x00, 0x00};
    tvid_can_msg_t m = TVID_CAN_MSG_E;
    uint8_t c = 0U;
    float v = 0.0F;
    tvid_can_frame_t f = frame_of(200U, 8U, good);
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_OK);

    /* identifiers: unassigned offsets, outside the window, extended, non-FLOAT messages */
    static const uint32_t not_float[] = {199U, 203U, 205U, 209U, 214U, 215U, 221U, 222U, 0U, 0x7FFU,
                                         200U | TVID_CAN_FLAG_EXT};
    for (size_t i = 0U; i < (sizeof not_float / sizeof not_float[0]); i++)
    {
        f = frame_of(not_float[i], 8U, good);
        CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_ID);
    }
    f = frame_of(200U | TVID_CAN_FLAG_RTR, 8U, good);
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_RTR);
    for (uint8_t len = 0U; len <= 15U; len++)
    {
        f = frame_of(200U, len, good);
        CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v),
                  (len == 8U) ? TVID_CAN_OK : TVID_CAN_ERR_LENGTH);
    }
    for (uint32_t t = 0U; t < 256U; t++)
    {
        uint8_t b[8];
        (void)memcpy(b, good, 8U);
        b[1] = (uint8_t)t;
        f = frame_of(200U, 8U, b);
        CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v),
                  (t == 2U) ? TVID_CAN_OK : TVID_CAN_ERR_DATA_TYPE);
        b[1] = 2U;
        b[2] = (uint8_t)t;
        f = frame_of(200U, 8U, b);
        CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v),
                  (t == 0U) ? TVID_CAN_OK : TVID_CAN_ERR_SERVICE);
        b[2] = 0U;
        b[0] = (uint8_t)t;
        f = frame_of(200U, 8U, b);
        CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v),
                  (t == PLANT) ? TVID_CAN_OK : TVID_CAN_ERR_NODE);
        b[0] = PLANT;
        b[3] = (uint8_t)t; /* every message code is fine */
        f = frame_of(200U, 8U, b);
        CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_OK);
        CHECK_EQ_INT(c, t);
    }
    /* precedence: id, RTR, length, data type, service, node, value */
    const uint8_t all_bad[8] = {99U, 16U, 3U, 0U, 0x7F, 0x80, 0x00, 0x00};
    f = frame_of(203U | TVID_CAN_FLAG_RTR, 4U, all_bad);
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_ID);
    f.id = 200U | TVID_CAN_FLAG_RTR;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_RTR);
    f.id = 200U;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_LENGTH);
    f.len = 8U;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_DATA_TYPE);
    f.data[1] = 2U;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_SERVICE);
    f.data[2] = 0U;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_NODE);
    f.data[0] = PLANT;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_NONFINITE);

    /* arguments */
    f = frame_of(200U, 8U, good);
    CHECK_CAN(tvid_can_decode_float(NULL, BASE, PLANT, &m, &c, &v), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, NULL, &c, &v), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, NULL, &v), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_float(&f, BASE, PLANT, &m, &c, NULL), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_float(&f, 0x7F1U, PLANT, &m, &c, &v), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_encode_float(NULL, BASE, TVID_CAN_MSG_E, PLANT, 0U, 1.0F), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_encode_float(&f, 0x7F1U, TVID_CAN_MSG_E, PLANT, 0U, 1.0F), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_encode_float(&f, BASE, TVID_CAN_MSG_DETECTION, PLANT, 0U, 1.0F),
              TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_encode_float(&f, BASE, TVID_CAN_MSG_HEALTH, PLANT, 0U, 1.0F), TVID_CAN_ERR_ARGUMENT);
}

static void test_detection(void)
{
    tvid_can_frame_t f;
    tvid_can_detection_t d;
    uint8_t code = 0U;
    /* every bit of every byte, alone, both directions */
    for (uint32_t byte = 0U; byte < 4U; byte++)
    {
        for (uint32_t bit = 0U; bit < 8U; bit++)
        {
            tvid_can_detection_t in = {0U, 0U, 0U, 0U};
            uint8_t *fields[4] = {&in.raw, &in.confirmed, &in.band_valid, &in.flags};
            *fields[byte] = (uint8_t)(1U << bit);
            CHECK_CAN(tvid_can_encode_detection(&f, BASE, ASC, (uint8_t)(byte * 8U + bit), &in), TVID_CAN_OK);
            for (uint32_t j = 0U; j < 4U; j++)
            {
                CHECK_EQ_INT(f.data[4U + j], (j == byte) ? (1U << bit) : 0U);
            }
            CHECK_EQ_INT(f.data[0], ASC);
            CHECK_EQ_INT(f.data[1], TVID_CAN_TYPE_UCHAR4);
            CHECK_EQ_INT(f.data[2], 0);
            CHECK_EQ_INT(f.data[3], byte * 8U + bit);
            CHECK_CAN(tvid_can_decode_detection(&f, BASE, ASC, &code, &d), TVID_CAN_OK);
            CHECK_BYTES_EQ(&d, &in, sizeof d);
            CHECK_EQ_INT(code, byte * 8U + bit);
        }
    }
    /* byte 7 bit 7 is Converging (was reserved) */
    const tvid_can_detection_t conv = {0U, 0U, 0U, TVID_CAN_DET_CONVERGING};
    CHECK_CAN(tvid_can_encode_detection(&f, BASE, ASC, 1U, &conv), TVID_CAN_OK);
    CHECK_EQ_INT(f.data[7], 0x80U);
    const tvid_can_detection_t ones = {0xFFU, 0xFFU, 0xFFU, 0xFFU};
    CHECK_CAN(tvid_can_encode_detection(&f, BASE, ASC, 255U, &ones), TVID_CAN_OK);
    CHECK_CAN(tvid_can_decode_detection(&f, BASE, ASC, &code, &d), TVID_CAN_OK);
    CHECK_BYTES_EQ(&d, &ones, sizeof d);
    CHECK_EQ_INT(code, 255);
    /* header rejections */
    tvid_can_frame_t g = f;
    g.id = 215U;
    CHECK_CAN(tvid_can_decode_detection(&g, BASE, ASC, &code, &d), TVID_CAN_ERR_ID);
    g.id = 210U;
    CHECK_CAN(tvid_can_decode_detection(&g, BASE, ASC, &code, &d), TVID_CAN_ERR_ID);
    g = f;
    g.id |= TVID_CAN_FLAG_RTR;
    CHECK_CAN(tvid_can_decode_detection(&g, BASE, ASC, &code, &d), TVID_CAN_ERR_RTR);
    g = f;
    g.len = 7U;
    CHECK_CAN(tvid_can_decode_detection(&g, BASE, ASC, &code, &d), TVID_CAN_ERR_LENGTH);
    g = f;
    g.data[1] = 2U;
    CHECK_CAN(tvid_can_decode_detection(&g, BASE, ASC, &code, &d), TVID_CAN_ERR_DATA_TYPE);
    g = f;
    g.data[2] = 1U;
    CHECK_CAN(tvid_can_decode_detection(&g, BASE, ASC, &code, &d), TVID_CAN_ERR_SERVICE);
    CHECK_CAN(tvid_can_decode_detection(&f, BASE, PLANT, &code, &d), TVID_CAN_ERR_NODE);
    /* the detection frame is no FLOAT message */
    tvid_can_msg_t m = TVID_CAN_MSG_E;
    float v = 0.0F;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, ASC, &m, &code, &v), TVID_CAN_ERR_ID);
    CHECK_CAN(tvid_can_encode_detection(&f, BASE, ASC, 0U, NULL), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_detection(&f, BASE, ASC, NULL, &d), TVID_CAN_ERR_ARGUMENT);
}

static void test_health(void)
{
    tvid_can_frame_t f;
    tvid_can_health_t h;
    uint8_t code = 0U;
    for (uint32_t state = 0U; state < 256U; state++)
    {
        const tvid_can_health_t in = {(uint8_t)state, (uint8_t)(255U - state), (uint8_t)state, 0U};
        const bool ok = state < TVID_CAN_STATE_COUNT;
        CHECK_CAN(tvid_can_encode_health(&f, BASE, ASC, (uint8_t)state, &in),
                  ok ? TVID_CAN_OK : TVID_CAN_ERR_VALUE);
        const uint8_t raw[8] = {ASC, 16U, 0U, 1U, (uint8_t)state, 0U, 0U, 0U};
        const tvid_can_frame_t g = frame_of(215U, 8U, raw);
        CHECK_CAN(tvid_can_decode_health(&g, BASE, ASC, &code, &h), ok ? TVID_CAN_OK : TVID_CAN_ERR_VALUE);
    }
    /* counters: 0 and 255 in every position */
    static const uint8_t vals[2] = {0U, 255U};
    for (uint32_t i = 0U; i < 8U; i++)
    {
        const tvid_can_health_t in = {(uint8_t)TVID_CAN_STATE_STALE, vals[i & 1U], vals[(i >> 1) & 1U],
                                      vals[(i >> 2) & 1U]};
        CHECK_CAN(tvid_can_encode_health(&f, BASE, ASC, (uint8_t)(i * 37U), &in), TVID_CAN_OK);
        CHECK_EQ_INT(f.data[4], 2);
        CHECK_EQ_INT(f.data[5], in.rejected);
        CHECK_EQ_INT(f.data[6], in.lost);
        CHECK_EQ_INT(f.data[7], in.duplicate);
        CHECK_CAN(tvid_can_decode_health(&f, BASE, ASC, &code, &h), TVID_CAN_OK);
        CHECK_BYTES_EQ(&h, &in, sizeof h);
        CHECK_EQ_INT(code, (i * 37U) & 0xFFU);
    }
    tvid_can_frame_t g = f;
    g.id = 214U;
    CHECK_CAN(tvid_can_decode_health(&g, BASE, ASC, &code, &h), TVID_CAN_ERR_ID);
    g = f;
    g.len = 0U;
    CHECK_CAN(tvid_can_decode_health(&g, BASE, ASC, &code, &h), TVID_CAN_ERR_LENGTH);
    g = f;
    g.data[1] = 4U;
    CHECK_CAN(tvid_can_decode_health(&g, BASE, ASC, &code, &h), TVID_CAN_ERR_DATA_TYPE);
    g = f;
    g.data[2] = 255U;
    CHECK_CAN(tvid_can_decode_health(&g, BASE, ASC, &code, &h), TVID_CAN_ERR_SERVICE);
    CHECK_CAN(tvid_can_decode_health(&f, BASE, 0U, &code, &h), TVID_CAN_ERR_NODE);
    CHECK_CAN(tvid_can_encode_health(NULL, BASE, ASC, 0U, &h), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_health(&f, BASE, ASC, &code, NULL), TVID_CAN_ERR_ARGUMENT);
}

/* The verdict frame's rules (tvid_can_verdict_t), checked by brute force: every value of each
 * byte against a rule written here independently, with the other bytes at a valid baseline;
 * the encoder and the decoder agree on every one, and a refused frame leaves the outputs alone. */
static bool verdict_rule(const tvid_can_verdict_t *v)
{
    const unsigned in = v->innov;
    const unsigned fl = v->flags;
    bool ok = (in < 16U) && (fl < 8U) && (v->direction < 8U);
    ok = ok && (((in & 2U) == 0U) || ((in & 1U) != 0U));        /* raw -> valid */
    ok = ok && (((in & 8U) == 0U) || ((in & 6U) == 6U));        /* now -> confirmed, raw */
    ok = ok && (((in & 1U) != 0U) || (v->direction == 0U));     /* no T -> direction 0 */
    ok = ok && ((v->source < 8U) || (v->source == 128U) || (v->source == 255U));
    ok = ok && ((v->source == 255U) == ((fl & 1U) == 0U));      /* none <-> no verdict */
    ok = ok && ((v->source != 128U) || ((in & 4U) != 0U));      /* innov -> its confirmation */
    ok = ok && (((fl & 2U) == 0U) || ((fl & 1U) != 0U));        /* now -> detected */
    return ok;
}

static void verdict_both_ways(const tvid_can_verdict_t *in, uint8_t code)
{
    const bool ok = verdict_rule(in);
    tvid_can_frame_t f;
    (void)memset(&f, 0xA5, sizeof f);
    const tvid_can_frame_t before = f;
    CHECK_CAN(tvid_can_encode_verdict(&f, BASE, ASC, code, in), ok ? TVID_CAN_OK : TVID_CAN_ERR_VALUE);
    if (ok)
    {
        const uint8_t want[8] = {ASC, 16U, 0U, code, in->innov, in->direction, in->source, in->flags};
        CHECK_EQ_INT(f.id, 221U);
        CHECK_EQ_INT(f.len, 8U);
        CHECK_BYTES_EQ(f.data, want, 8U);
    }
    else
    {
        CHECK_BYTES_EQ(&f, &before, sizeof f); /* untouched */
    }
    const uint8_t raw[8] = {ASC, 16U, 0U, code, in->innov, in->direction, in->source, in->flags};
    const tvid_can_frame_t g = frame_of(221U, 8U, raw);
    tvid_can_verdict_t out = {0x11U, 0x22U, 0x33U, 0x44U};
    uint8_t c = 0x55U;
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &c, &out), ok ? TVID_CAN_OK : TVID_CAN_ERR_VALUE);
    if (ok)
    {
        CHECK_BYTES_EQ(&out, in, sizeof out);
        CHECK_EQ_INT(c, code);
    }
    else
    {
        const tvid_can_verdict_t untouched = {0x11U, 0x22U, 0x33U, 0x44U};
        CHECK_BYTES_EQ(&out, &untouched, sizeof out);
        CHECK_EQ_INT(c, 0x55U);
    }
}

static void test_verdict(void)
{
    /* a baseline per case: no verdict yet; an innovation verdict confirmed now */
    static const tvid_can_verdict_t base[3] = {
        {0U, 0U, (uint8_t)TVID_CAN_SOURCE_NONE, 0U},
        {0x0FU, 3U, (uint8_t)TVID_CAN_SOURCE_INNOV, 0x07U},
        {0x01U, 1U, 2U, 0x01U}};
    uint32_t accepted = 0U;
    uint32_t refused = 0U;
    for (uint32_t b = 0U; b < 3U; b++)
    {
        CHECK(verdict_rule(&base[b]));
        for (uint32_t byte = 0U; byte < 4U; byte++)
        {
            for (uint32_t x = 0U; x < 256U; x++)
            {
                tvid_can_verdict_t v = base[b];
                uint8_t *fields[4] = {&v.innov, &v.direction, &v.source, &v.flags};
                *fields[byte] = (uint8_t)x;
                verdict_both_ways(&v, (uint8_t)((x + byte) & 0xFFU));
                if (verdict_rule(&v))
                {
                    accepted++;
                }
                else
                {
                    refused++;
                }
            }
        }
    }
    CHECK(accepted > 30U);
    CHECK(refused > 2000U);
    /* every combination of the defined bits of bytes 4 and 7 with each kind of source */
    static const uint8_t sources[5] = {0U, 7U, 8U, (uint8_t)TVID_CAN_SOURCE_INNOV, (uint8_t)TVID_CAN_SOURCE_NONE};
    for (uint32_t in = 0U; in < 16U; in++)
    {
        for (uint32_t fl = 0U; fl < 8U; fl++)
        {
            for (uint32_t s = 0U; s < 5U; s++)
            {
                const tvid_can_verdict_t v = {(uint8_t)in, 0U, sources[s], (uint8_t)fl};
                verdict_both_ways(&v, 9U);
            }
        }
    }
    /* the constants are the DBC's bit positions and codes */
    CHECK_EQ_INT(TVID_CAN_INNOV_VALID | TVID_CAN_INNOV_RAW | TVID_CAN_INNOV_CONFIRMED | TVID_CAN_INNOV_CONFIRMED_NOW,
                 TVID_CAN_INNOV_DEFINED);
    CHECK_EQ_INT(TVID_CAN_VERDICT_DETECTED | TVID_CAN_VERDICT_NOW | TVID_CAN_VERDICT_RETRIEVED,
                 TVID_CAN_VERDICT_DEFINED);
    /* header rejections, in the documented order */
    tvid_can_frame_t f;
    tvid_can_verdict_t v;
    uint8_t code = 0U;
    CHECK_CAN(tvid_can_encode_verdict(&f, BASE, ASC, 77U, &base[1]), TVID_CAN_OK);
    CHECK_CAN(tvid_can_decode_verdict(&f, BASE, ASC, &code, &v), TVID_CAN_OK);
    tvid_can_frame_t g = f;
    g.id = 214U;
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_ID);
    g.id = 220U;
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_ID);
    g = f;
    g.id |= TVID_CAN_FLAG_RTR;
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_RTR);
    g = f;
    g.id |= TVID_CAN_FLAG_EXT;
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_ID);
    g = f;
    g.len = 7U;
    g.data[7] = 0xFFU; /* the length is checked before the payload */
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_LENGTH);
    g = f;
    g.data[1] = 2U;
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_DATA_TYPE);
    g = f;
    g.data[2] = 3U;
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_SERVICE);
    CHECK_CAN(tvid_can_decode_verdict(&f, BASE, PLANT, &code, &v), TVID_CAN_ERR_NODE);
    g = f;
    g.data[0] = PLANT;
    g.data[7] = 0xF0U; /* the node-id is checked before the payload */
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_NODE);
    /* the verdict frame is no FLOAT message nor a detection frame; the statistic is a FLOAT one */
    tvid_can_msg_t m = TVID_CAN_MSG_E;
    float x = 0.0F;
    tvid_can_detection_t d;
    CHECK_CAN(tvid_can_decode_float(&f, BASE, ASC, &m, &code, &x), TVID_CAN_ERR_ID);
    CHECK_CAN(tvid_can_decode_detection(&f, BASE, ASC, &code, &d), TVID_CAN_ERR_ID);
    CHECK_CAN(tvid_can_encode_float(&g, BASE, TVID_CAN_MSG_VERDICT, ASC, 0U, 1.0F), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_encode_float(&g, BASE, TVID_CAN_MSG_INNOV, ASC, 5U, 6.5F), TVID_CAN_OK);
    CHECK_EQ_INT(g.id, 220U);
    CHECK_CAN(tvid_can_decode_float(&g, BASE, ASC, &m, &code, &x), TVID_CAN_OK);
    CHECK_EQ_INT(m, TVID_CAN_MSG_INNOV);
    CHECK(tt_bits_of_f32(x) == tt_bits_of_f32(6.5F));
    CHECK_CAN(tvid_can_decode_verdict(&g, BASE, ASC, &code, &v), TVID_CAN_ERR_ID);
    /* arguments */
    CHECK_CAN(tvid_can_encode_verdict(NULL, BASE, ASC, 0U, &base[0]), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_encode_verdict(&f, BASE, ASC, 0U, NULL), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_encode_verdict(&f, 0x7FFU - 20U, ASC, 0U, &base[0]), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_verdict(NULL, BASE, ASC, &code, &v), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_verdict(&f, BASE, ASC, NULL, &v), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_verdict(&f, BASE, ASC, &code, NULL), TVID_CAN_ERR_ARGUMENT);
    CHECK_CAN(tvid_can_decode_verdict(&f, 0x7FFU, ASC, &code, &v), TVID_CAN_ERR_ARGUMENT);
}

static void test_status_names(void)
{
    static const tvid_can_status_t all[] = {
        TVID_CAN_OK,         TVID_CAN_ERR_ARGUMENT,  TVID_CAN_ERR_NONFINITE, TVID_CAN_ERR_ID,
        TVID_CAN_ERR_RTR,    TVID_CAN_ERR_LENGTH,    TVID_CAN_ERR_DATA_TYPE, TVID_CAN_ERR_SERVICE,
        TVID_CAN_ERR_NODE,   TVID_CAN_ERR_VALUE};
    const size_t n = sizeof all / sizeof all[0];
    for (size_t i = 0U; i < n; i++)
    {
        CHECK(tvid_can_status_name(all[i]) != NULL);
        CHECK(strcmp(tvid_can_status_name(all[i]), "unknown status") != 0);
        CHECK((i == 0U) == ((int)all[i] == 0));
        CHECK((int)all[i] <= 0);
        for (size_t j = 0U; j < i; j++)
        {
            CHECK(all[i] != all[j]);
            CHECK(strcmp(tvid_can_status_name(all[i]), tvid_can_status_name(all[j])) != 0);
        }
    }
    CHECK(strcmp(tvid_can_status_name((tvid_can_status_t)-99), "unknown status") == 0);
}

int main(void)
{
    TT_RUN(test_ids_and_base);
    TT_RUN(test_code_delta);
    TT_RUN(test_wire_vectors);
    TT_RUN(test_float_boundaries);
    TT_RUN(test_nonfinite);
    TT_RUN(test_float_rejections);
    TT_RUN(test_detection);
    TT_RUN(test_health);
    TT_RUN(test_verdict);
    TT_RUN(test_status_names);
    TT_MAIN_END();
}
