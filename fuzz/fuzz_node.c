/* SPDX-License-Identifier: MIT */
/*
 * fuzz_node.c - the support computer's bus node (tvid_node.h) on arbitrary frame sequences.
 *
 * Input: a configuration (reorder 0..16, max_hold 0..100, gap timeout off or 10 ms..2.55 s,
 * id base and plant node default or arbitrary, nk, start sample, 0..2 detectors), then
 * operations until the input ends, each selected by one byte:
 *   e / u frame   a valid frame of the plant with a message code near the running code (or
 *                 any code), a value of any bit pattern or small, at times that advance by one
 *                 sample, not at all, or by a jump past the gap timeout; sometimes with a wrong
 *                 node-id, service code, data type, length or remote flag;
 *   raw frame     any identifier (flags too), length and 8 data bytes;
 *   finish        tvid_node_finish() in the middle of the stream.
 * tvid_node_finish() always ends the stream (twice: it is idempotent).
 *
 * Invariants, after every call:
 * - every frame is accounted for in exactly one bucket: exactly one of foreign, rejected,
 *   duplicate, late advances by one, or none does and the frame is stored for its sample (its
 *   e/u slot bit is set); foreign exactly when tvid_can_classify() says it is not an e/u
 *   frame, rejected exactly when tvid_can_decode_float() refuses it;
 * - stored frames are conserved: 2 samples + pending <= stored <= 2 samples + pending + lost
 *   (a lost sample held at most one frame); rejected is the sum of its reasons;
 * - bursts == samples; bridged <= lost; input_rejected <= samples; gaps <= lost + resyncs;
 * - the callback gets exactly 6 frames (ids base+10..base+15 ascending, one code, each
 *   decodable by the codec with our node-id, floats finite; with the uncertainty, on when the
 *   start sample is odd, 10: the four sigma frames base+16..19 before detection and health;
 *   off, Converging is never set) or 1 health frame (guard); every
 *   health frame carries the exact counters mod 256, and no carried counter advances by more
 *   than 255 between two health frames; health frames == bursts + health_extra;
 * - tvid_node_finish() twice: the second call emits nothing and changes no counter.
 */
#include "tvid/tvid_node.h"

#include "fuzz_common.h"

#define MAX_OPS 4096U

static tvid_node_t node;
static tvid_node_t before;

typedef struct
{
    uint32_t id_base;
    uint8_t node_id;
    uint64_t health_frames;
    uint64_t calls;
    uint64_t last[3]; /* rejected, lost, duplicate + late at the last health frame */
} sink_t;

static sink_t sink;

static void check_health(const tvid_can_frame_t *f, uint8_t want_code, bool check_code)
{
    tvid_can_health_t h;
    uint8_t code = 0U;
    FUZZ_ASSERT(tvid_can_decode_health(f, sink.id_base, sink.node_id, &code, &h) == TVID_CAN_OK);
    if (check_code)
    {
        FUZZ_ASSERT(code == want_code);
    }
    const tvid_node_counters_t *c = tvid_node_counters(&node);
    const uint64_t now[3] = {c->rejected, c->lost, c->duplicate + c->late};
    FUZZ_ASSERT(h.rejected == (uint8_t)(now[0] & 0xFFU));
    FUZZ_ASSERT(h.lost == (uint8_t)(now[1] & 0xFFU));
    FUZZ_ASSERT(h.duplicate == (uint8_t)(now[2] & 0xFFU));
    for (int i = 0; i < 3; i++)
    {
        FUZZ_ASSERT((now[i] >= sink.last[i]) && ((now[i] - sink.last[i]) <= 255U));
        sink.last[i] = now[i];
    }
    sink.health_frames++;
}

static void emit(void *ctx, const tvid_can_frame_t *frames, size_t n)
{
    FUZZ_ASSERT(ctx == &sink);
    sink.calls++;
    const bool sig = node.cfg.pipeline.sigma.enabled;
    const bool inn = node.cfg.pipeline.innov_enabled;
    FUZZ_ASSERT((n == tvid_node_burst_len(&node.cfg)) || (n == 1U));
    FUZZ_ASSERT(tvid_node_burst_len(&node.cfg) == (TVID_NODE_BURST_LEN + (sig ? 4U : 0U) + (inn ? 2U : 0U)));
    if (n == 1U)
    {
        check_health(&frames[0], 0U, false);
        return;
    }
    uint8_t code0 = 0U;
    const uint32_t n_float = sig ? 8U : 4U; /* Ke..omega, then their sigmas at ids base + 16..19 */
    for (uint32_t i = 0U; i < n_float; i++)
    {
        tvid_can_msg_t m = TVID_CAN_MSG_E;
        uint8_t code = 0U;
        float v = 0.0F;
        FUZZ_ASSERT(frames[i].id == (sink.id_base + ((i < 4U) ? 10U : 12U) + i));
        FUZZ_ASSERT(tvid_can_decode_float(&frames[i], sink.id_base, sink.node_id, &m, &code, &v) == TVID_CAN_OK);
        FUZZ_ASSERT(isfinite(v));
        if (i == 0U)
        {
            code0 = code;
        }
        FUZZ_ASSERT(code == code0);
    }
    uint32_t n_before = n_float;
    uint8_t code = 0U;
    if (inn) /* the innovation statistic (>= 0) and a verdict frame the decoder accepts */
    {
        tvid_can_msg_t m = TVID_CAN_MSG_E;
        float v = -1.0F;
        tvid_can_verdict_t vd;
        FUZZ_ASSERT(tvid_can_decode_float(&frames[n_float], sink.id_base, sink.node_id, &m, &code, &v) == TVID_CAN_OK);
        FUZZ_ASSERT(m == TVID_CAN_MSG_INNOV && code == code0 && v >= 0.0F);
        FUZZ_ASSERT(tvid_can_decode_verdict(&frames[n_float + 1U], sink.id_base, sink.node_id, &code, &vd) == TVID_CAN_OK);
        FUZZ_ASSERT(code == code0);
        FUZZ_ASSERT((vd.source == TVID_CAN_SOURCE_NONE) || (vd.source == TVID_CAN_SOURCE_INNOV) ||
                    (vd.source < node.cfg.pipeline.n_detectors));
        FUZZ_ASSERT(vd.direction < node.cfg.pipeline.innov.n_dirs);
        n_before += 2U;
    }
    tvid_can_detection_t d;
    FUZZ_ASSERT(tvid_can_decode_detection(&frames[n_before], sink.id_base, sink.node_id, &code, &d) == TVID_CAN_OK);
    FUZZ_ASSERT(code == code0);
    FUZZ_ASSERT((d.raw >> node.cfg.pipeline.n_detectors) == 0U);
    FUZZ_ASSERT(sig || ((d.flags & TVID_CAN_DET_CONVERGING) == 0U));
    check_health(&frames[n_before + 1U], code0, true);
}

static uint64_t buckets(const tvid_node_counters_t *c)
{
    return c->foreign + c->rejected + c->duplicate + c->late;
}

/* Frames stored in the slots of samples neither processed nor given up. */
static uint64_t pending(void)
{
    uint64_t n = 0U;
    if (node.synced)
    {
        for (uint32_t d = 0U; d < 128U; d++)
        {
            const uint8_t s = node.slot[(uint8_t)(node.expect + d)];
            if ((s & 0x0CU) == 0U) /* neither done nor lost */
            {
                n += (uint64_t)(s & 1U) + (uint64_t)((s >> 1) & 1U);
            }
        }
    }
    return n;
}

static uint64_t stored;

static void check_counters(void)
{
    const tvid_node_counters_t *c = tvid_node_counters(&node);
    FUZZ_ASSERT(c->rejected ==
                c->rej_rtr + c->rej_length + c->rej_data_type + c->rej_service + c->rej_node + c->rej_nonfinite);
    FUZZ_ASSERT(c->frames == buckets(c) + stored);
    const uint64_t p = pending();
    FUZZ_ASSERT(stored >= (2U * c->samples) + p);
    FUZZ_ASSERT(stored <= (2U * c->samples) + p + c->lost);
    FUZZ_ASSERT(c->bursts == c->samples);
    FUZZ_ASSERT(c->bridged <= c->lost);
    FUZZ_ASSERT(c->input_rejected <= c->samples);
    FUZZ_ASSERT(c->gaps <= (c->lost + c->resyncs));
    FUZZ_ASSERT(sink.health_frames == (c->bursts + c->health_extra));
    FUZZ_ASSERT(tvid_node_stale(&node) == (node.refill > 0U));
}

static void rx(const tvid_can_frame_t *f, uint64_t t)
{
    const tvid_node_counters_t *c = tvid_node_counters(&node);
    const tvid_node_counters_t b = *c;
    tvid_can_msg_t kind = TVID_CAN_MSG_E;
    uint8_t code = 0U;
    float v = 0.0F;
    const bool ours = (tvid_can_classify(node.cfg.id_base, f->id, &kind) == TVID_CAN_OK) &&
                      ((kind == TVID_CAN_MSG_E) || (kind == TVID_CAN_MSG_U));
    const bool valid =
        ours && (tvid_can_decode_float(f, node.cfg.id_base, node.cfg.plant_node, &kind, &code, &v) == TVID_CAN_OK);
    tvid_node_rx(&node, f, t);
    FUZZ_ASSERT(c->frames == (b.frames + 1U));
    FUZZ_ASSERT(c->foreign == (b.foreign + (ours ? 0U : 1U)));
    FUZZ_ASSERT(c->rejected == (b.rejected + ((ours && !valid) ? 1U : 0U)));
    const uint64_t moved = buckets(c) - buckets(&b);
    FUZZ_ASSERT(moved <= 1U);
    if (moved == 0U)
    {
        const uint8_t bit = (kind == TVID_CAN_MSG_E) ? 1U : 2U;
        FUZZ_ASSERT(valid && ((node.slot[code] & bit) != 0U));
        stored++;
    }
    check_counters();
}

static void finish(void)
{
    tvid_node_finish(&node);
    check_counters();
    for (uint32_t d = 0U; node.synced && (d < 128U); d++) /* nothing complete is left waiting */
    {
        FUZZ_ASSERT((node.slot[(uint8_t)(node.expect + d)] & 0x07U) != 0x03U);
    }
}

static void read_config(fuzz_in_t *in, tvid_node_config_t *cfg)
{
    tvid_node_config_default(cfg);
    cfg->reorder = fuzz_u8(in) % (TVID_NODE_REORDER_MAX + 1U);
    cfg->max_hold = fuzz_u8(in) % (TVID_NODE_HOLD_MAX + 1U);
    const uint8_t gap = fuzz_u8(in);
    cfg->gap_timeout_us = (uint64_t)gap * 10000U;
    const uint8_t sel = fuzz_u8(in);
    if ((sel & 1U) != 0U)
    {
        cfg->id_base = (uint32_t)fuzz_u8(in) * 8U; /* 0..2040: some beyond 2026 (init refuses) */
    }
    if ((sel & 2U) != 0U)
    {
        cfg->plant_node = fuzz_u8(in);
    }
    if ((sel & 4U) != 0U)
    {
        cfg->node_id = fuzz_u8(in);
    }
    cfg->pipeline.rls.nk = 1U + (fuzz_u8(in) % (uint32_t)TVID_NK_MAX);
    cfg->pipeline.rls.start_sample = fuzz_u8(in);
    cfg->pipeline.sigma.enabled = (cfg->pipeline.rls.start_sample & 1U) != 0U; /* no byte of its own */
    cfg->pipeline.n_detectors = (uint32_t)((sel >> 3) % 3U);
    /* the innovation detector, quickly warmed up so that short inputs reach its statistic: no
     * byte of its own either (the existing corpus keeps its meaning) */
    cfg->pipeline.innov_enabled = (TVID_WITH_INNOV != 0) && ((cfg->pipeline.rls.start_sample & 2U) != 0U);
    cfg->pipeline.innov.ref.nk = cfg->pipeline.rls.nk;
    cfg->pipeline.innov.ref.start_sample = cfg->pipeline.rls.start_sample;
    cfg->pipeline.innov.n_dirs = 2U;
    cfg->pipeline.innov.dir[0][2] = (tvid_real_t)1.0;
    cfg->pipeline.innov.dir[0][3] = (tvid_real_t)-1.0;
    cfg->pipeline.innov.dir[1][0] = (tvid_real_t)1.0;
    cfg->pipeline.innov.bin_len = 4U;
    cfg->pipeline.innov.delay_bins = 2U;
    cfg->pipeline.innov.ref_warm = 20U;
    cfg->pipeline.innov.v_warm = 8U;
    cfg->pipeline.innov.threshold = (tvid_real_t)1.0;
    cfg->pipeline.innov.dwell = 3U;
    for (uint32_t i = 0U; i < cfg->pipeline.n_detectors; i++)
    {
        const uint8_t d = fuzz_u8(in);
        cfg->pipeline.det_param[i] = (tvid_param_t)((uint32_t)d % 5U); /* Ke Kedot zeta omega TL */
        cfg->pipeline.det[i].kind = ((d & 4U) != 0U) ? TVID_DETECT_TICA : TVID_DETECT_MA;
        cfg->pipeline.det[i].centre = (tvid_real_t)0.036;
        cfg->pipeline.det[i].ma_len = 1U + (fuzz_u8(in) % (uint32_t)TVID_MA_LEN_MAX);
        cfg->pipeline.det[i].dwell = fuzz_u8(in);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_in_t in = {data, size};
    tvid_node_config_t cfg;
    read_config(&in, &cfg);
    (void)memset(&sink, 0, sizeof sink);
    sink.id_base = cfg.id_base;
    sink.node_id = cfg.node_id;
    if (tvid_node_init(&node, &cfg, emit, &sink) != TVID_OK)
    {
        FUZZ_ASSERT(tvid_can_base_check(cfg.id_base) != TVID_CAN_OK);
        return 0;
    }
    stored = 0U;
    check_counters();
    uint64_t t = 1000000U;
    uint8_t run = 0U; /* running message code */
    for (uint32_t n = 0U; fuzz_more(&in) && (n < MAX_OPS); n++)
    {
        const uint8_t op = fuzz_u8(&in);
        tvid_can_frame_t f;
        switch (op & 3U)
        {
        case 0U:
        case 1U:
        {
            const tvid_can_msg_t m = ((op & 1U) != 0U) ? TVID_CAN_MSG_U : TVID_CAN_MSG_E;
            const uint8_t c = fuzz_u8(&in);
            uint8_t code = 0U;
            if ((op & 4U) != 0U)
            {
                code = c; /* any code */
            }
            else
            {
                code = (uint8_t)(run + (uint8_t)((c & 7U) - 2U)); /* near the running code */
            }
            if ((op & 8U) != 0U)
            {
                run = (uint8_t)(code + 1U);
            }
            const float v = ((op & 16U) != 0U) ? fuzz_f32_bits(&in) : (float)(int8_t)fuzz_u8(&in) / 16.0F;
            if (tvid_can_encode_float(&f, node.cfg.id_base, m, node.cfg.plant_node, code, v) != TVID_CAN_OK)
            {
                /* a non-finite value: the encoder refuses it; send the bits raw instead */
                (void)tvid_can_encode_float(&f, node.cfg.id_base, m, node.cfg.plant_node, code, 0.0F);
                uint32_t bits = 0U;
                (void)memcpy(&bits, &v, sizeof bits);
                f.data[4] = (uint8_t)(bits >> 24);
                f.data[5] = (uint8_t)(bits >> 16);
                f.data[6] = (uint8_t)(bits >> 8);
                f.data[7] = (uint8_t)bits;
            }
            if ((op & 0xE0U) == 0xE0U) /* corrupt one field */
            {
                const uint8_t w = fuzz_u8(&in);
                switch (w & 7U)
                {
                case 0U:
                    f.data[0] = (uint8_t)(f.data[0] ^ (w | 1U));
                    break;
                case 1U:
                    f.data[1] = w;
                    break;
                case 2U:
                    f.data[2] = (uint8_t)(w | 1U);
                    break;
                case 3U:
                    f.len = (uint8_t)(w >> 4);
                    break;
                default:
                    f.id |= TVID_CAN_FLAG_RTR;
                    break;
                }
            }
            break;
        }
        case 2U:
            f.id = fuzz_u32(&in);
            if ((op & 4U) != 0U)
            {
                f.id = (f.id & 0x0FU) + node.cfg.id_base; /* near our identifiers */
            }
            f.len = fuzz_u8(&in);
            for (uint32_t i = 0U; i < 8U; i++)
            {
                f.data[i] = fuzz_u8(&in);
            }
            break;
        default:
            if ((op & 4U) != 0U)
            {
                finish();
            }
            else
            {
                t += (uint64_t)fuzz_u8(&in) * 100000U; /* up to 25.5 s of silence */
            }
            continue;
        }
        switch ((op >> 5) & 3U)
        {
        case 0U:
        case 1U:
            t += 10000U;
            break;
        case 2U:
            break;
        default:
            t += 5000U;
            break;
        }
        rx(&f, t);
    }
    finish();
    (void)memcpy(&before, &node, sizeof node);
    const uint64_t calls = sink.calls;
    tvid_node_finish(&node);
    FUZZ_ASSERT(sink.calls == calls);
    FUZZ_ASSERT(memcmp(&before.cnt, &node.cnt, sizeof node.cnt) == 0);
    FUZZ_ASSERT(memcmp(before.slot, node.slot, sizeof node.slot) == 0);
    FUZZ_ASSERT(before.expect == node.expect);
    return 0;
}
