/* SPDX-License-Identifier: MIT */
/* The support-computer application: pairing, policies, counters, pipeline, output burst.
 * The policy is written down in protocol/README.md; the numbers below refer to it. */
#include "tvid/tvid_node.h"

#include <float.h>
#include <math.h>
#include <string.h>

#define SLOT_E 0x01U
#define SLOT_U 0x02U
#define SLOT_PAIR (SLOT_E | SLOT_U)
#define SLOT_DONE 0x04U /* processed */
#define SLOT_LOST 0x08U /* given up */
#define SLOT_FT 0x10U   /* ft stored (cfg.ft) */
#define HALF 128U /* codes less than HALF ahead of expect are the future */

/* The verdict frame names at most TVID_CAN_INNOV_DIRS directions and TVID_CAN_SOURCE_DETECTORS
 * detectors (the detection frame's bits): the capacities must fit. */
#if TVID_INNOV_DIRS_MAX > TVID_CAN_INNOV_DIRS
#error "tvid_node: TVID_INNOV_DIRS_MAX exceeds the directions the verdict frame can name"
#endif
#if (TVID_DETECTORS_MAX > TVID_CAN_SOURCE_DETECTORS) || (TVID_VERDICT_INNOV > 0x7F)
#error "tvid_node: TVID_DETECTORS_MAX exceeds the detectors the bus frames can name"
#endif

void tvid_node_config_default(tvid_node_config_t *cfg)
{
    if (cfg != NULL)
    {
        (void)memset(cfg, 0, sizeof(*cfg)); /* every field defined, the unused detector ones too */
        cfg->id_base = TVID_CAN_ID_BASE_DEFAULT;
        cfg->plant_node = (uint8_t)TVID_CAN_NODE_PLANT_DEFAULT;
        cfg->node_id = (uint8_t)TVID_CAN_NODE_ASC_DEFAULT;
        cfg->reorder = 0U;
        cfg->max_hold = 2U;
        cfg->gap_timeout_us = 1000000U;
        tvid_pipeline_config_default(&cfg->pipeline);
    }
}

size_t tvid_node_burst_len(const tvid_node_config_t *cfg)
{
    size_t n = 0U;
    if (cfg != NULL)
    {
        n = (size_t)TVID_NODE_BURST_LEN + (cfg->pipeline.sigma.enabled ? 4U : 0U) +
            (cfg->pipeline.innov_enabled ? 2U : 0U);
    }
    return n;
}

tvid_status_t tvid_node_init(tvid_node_t *node, const tvid_node_config_t *cfg, tvid_node_emit_fn emit, void *emit_ctx)
{
    tvid_status_t status = TVID_ERR_ARGUMENT;
    if ((node != NULL) && (cfg != NULL) && (emit != NULL) &&
        (tvid_can_base_check(cfg->id_base) == TVID_CAN_OK) && (cfg->reorder <= TVID_NODE_REORDER_MAX) &&
        (cfg->max_hold <= TVID_NODE_HOLD_MAX))
    {
        /* tvid_pipeline_init leaves node->pl untouched when it fails. */
        status = tvid_pipeline_init(&node->pl, &cfg->pipeline);
        if (status == TVID_OK)
        {
            node->cfg = *cfg;
            (void)memset(&node->cnt, 0, sizeof(node->cnt));
            node->emit = emit;
            node->emit_ctx = emit_ctx;
            (void)memset(node->e, 0, sizeof(node->e));
            (void)memset(node->u, 0, sizeof(node->u));
            (void)memset(node->ft, 0, sizeof(node->ft));
            (void)memset(node->slot, 0, sizeof(node->slot));
            node->synced = false;
            node->flush_pending = false;
            node->expect = 0U;
            node->last_code = 0U;
            node->last_state = (uint8_t)TVID_CAN_STATE_WAITING;
            node->past_run = 0U;
            node->lost_run = 0U;
            node->refill = 0U;
            node->t_last = 0U;
            node->have_time = false;
            node->have_hold = false;
            node->hold_e = 0.0F;
            node->hold_u = 0.0F;
            node->hold_ft = 0.0F;
            (void)memset(node->health_ref, 0, sizeof(node->health_ref));
        }
    }
    return status;
}

const tvid_node_counters_t *tvid_node_counters(const tvid_node_t *node)
{
    const tvid_node_counters_t *c = NULL;
    if (node != NULL)
    {
        c = &node->cnt;
    }
    return c;
}

bool tvid_node_stale(const tvid_node_t *node)
{
    return (node != NULL) && (node->refill > 0U);
}

/* ---- output ------------------------------------------------------------ */

static float to_wire(tvid_real_t v)
{
    float f = 0.0F; /* NaN cannot come out of the pipeline (invalid fields are 0); be safe anyway */
    if (v > (tvid_real_t)FLT_MAX)
    {
        f = FLT_MAX;
    }
    else if (v < -(tvid_real_t)FLT_MAX)
    {
        f = -FLT_MAX;
    }
    else if (!isnan(v))
    {
        f = (float)v; /* round to nearest, as numpy's float32() of the double */
    }
    else
    {
        /* keep 0 */
    }
    return f;
}

static void health_values(const tvid_node_t *node, uint64_t v[3])
{
    v[0] = node->cnt.rejected;
    v[1] = node->cnt.lost;
    v[2] = node->cnt.duplicate + node->cnt.late;
}

static void encode_health(tvid_node_t *node, tvid_can_frame_t *f)
{
    uint64_t v[3];
    tvid_can_health_t h;
    health_values(node, v);
    h.state = node->last_state;
    h.rejected = (uint8_t)(v[0] & 0xFFU);
    h.lost = (uint8_t)(v[1] & 0xFFU);
    h.duplicate = (uint8_t)(v[2] & 0xFFU);
    (void)tvid_can_encode_health(f, node->cfg.id_base, node->cfg.node_id, node->last_code, &h);
    for (uint32_t i = 0U; i < 3U; i++)
    {
        node->health_ref[i] = v[i];
    }
}

/* Counter guard: no carried counter may advance by more than 255 between two health frames. */
static void guard(tvid_node_t *node)
{
    uint64_t v[3];
    bool due = false;
    health_values(node, v);
    for (uint32_t i = 0U; i < 3U; i++)
    {
        due = due || ((v[i] - node->health_ref[i]) >= TVID_NODE_HEALTH_GUARD);
    }
    if (due)
    {
        tvid_can_frame_t f;
        encode_health(node, &f);
        node->cnt.health_extra++;
        node->emit(node->emit_ctx, &f, 1U);
    }
}

/* The verdict frame's payload of one sample (accepted or not): the innovation detector's flags
 * and direction (a rejected sample is not scored: only its latched confirmation), the pipeline's
 * verdict with its source in the protocol's codes, the retrieved flag. */
static void verdict_payload(const tvid_innov_output_t *io, const tvid_verdict_t *vd, bool accepted,
                            const tvid_pipeline_output_t *out, tvid_can_verdict_t *v)
{
    const bool scored = accepted && io->valid;
    const bool raw = accepted && io->raw;
    const bool now = raw && io->detected && (io->confirmation == out->k);
    uint8_t source = (uint8_t)TVID_CAN_SOURCE_NONE;
    if (vd->detected)
    {
        source = (vd->source == (uint8_t)TVID_VERDICT_INNOV) ? (uint8_t)TVID_CAN_SOURCE_INNOV : vd->source;
    }
    v->innov = (uint8_t)(scored ? TVID_CAN_INNOV_VALID : 0U);
    v->innov |= (uint8_t)(raw ? TVID_CAN_INNOV_RAW : 0U);
    v->innov |= (uint8_t)(io->detected ? TVID_CAN_INNOV_CONFIRMED : 0U);
    v->innov |= (uint8_t)(now ? TVID_CAN_INNOV_CONFIRMED_NOW : 0U);
    v->direction = scored ? (uint8_t)io->dir : 0U;
    v->source = source;
    v->flags = (uint8_t)(vd->detected ? TVID_CAN_VERDICT_DETECTED : 0U);
    v->flags |= (uint8_t)((accepted && vd->detected && (vd->confirmation == out->k)) ? TVID_CAN_VERDICT_NOW : 0U);
    v->flags |= (uint8_t)(out->retrieved ? TVID_CAN_VERDICT_RETRIEVED : 0U);
}

/* The innovation frames at burst[0..1]: the statistic T (0 where not scored) and the verdict,
 * read from the pipeline (tvid_pipeline_innov(), tvid_pipeline_verdict()). */
static void encode_innov(tvid_node_t *node, uint8_t code, const tvid_pipeline_output_t *out, bool accepted,
                         tvid_can_frame_t burst[2])
{
    tvid_innov_output_t *const io = &node->innov_out; /* in the instance, not on the stack */
    tvid_verdict_t vd;
    tvid_can_verdict_t v;
    (void)tvid_pipeline_innov(&node->pl, io); /* enabled: the caller's test */
    (void)tvid_pipeline_verdict(&node->pl, &vd);
    verdict_payload(io, &vd, accepted, out, &v);
    const tvid_real_t t = ((v.innov & TVID_CAN_INNOV_VALID) != 0U) ? io->stat : (tvid_real_t)0.0;
    (void)tvid_can_encode_float(&burst[0], node->cfg.id_base, TVID_CAN_MSG_INNOV, node->cfg.node_id, code, to_wire(t));
    (void)tvid_can_encode_verdict(&burst[1], node->cfg.id_base, node->cfg.node_id, code, &v);
}

static void emit_burst(tvid_node_t *node, uint8_t code, const tvid_pipeline_output_t *out, bool accepted,
                       bool bridged)
{
    static const tvid_can_msg_t floats[8] = {TVID_CAN_MSG_KE,       TVID_CAN_MSG_KEDOT,
                                             TVID_CAN_MSG_ZETA,     TVID_CAN_MSG_OMEGA,
                                             TVID_CAN_MSG_SIGMA_KE, TVID_CAN_MSG_SIGMA_KEDOT,
                                             TVID_CAN_MSG_SIGMA_ZETA, TVID_CAN_MSG_SIGMA_OMEGA};
    const tvid_real_t vals[4] = {out->params.ke, out->params.kedot, out->params.zeta, out->params.omega};
    tvid_can_frame_t *const burst = node->burst; /* in the instance, not on the stack */
    tvid_can_detection_t det = {0U, 0U, 0U, 0U};
    const bool stale = node->refill > 0U;
    /* the sigma and innovation frames, when sent, sit before detection and health: health
     * still ends a burst */
    const uint32_t n_float = node->cfg.pipeline.sigma.enabled ? 8U : 4U;
    const uint32_t n_before = n_float + (node->cfg.pipeline.innov_enabled ? 2U : 0U);

    for (uint32_t i = 0U; i < 4U; i++)
    {
        (void)tvid_can_encode_float(&burst[i], node->cfg.id_base, floats[i], node->cfg.node_id, code,
                                    to_wire(vals[i]));
    }
    for (uint32_t i = 4U; i < n_float; i++)
    {
        (void)tvid_can_encode_float(&burst[i], node->cfg.id_base, floats[i], node->cfg.node_id, code,
                                    to_wire(out->sigma[i - 4U]));
    }
    if (node->cfg.pipeline.innov_enabled)
    {
        encode_innov(node, code, out, accepted, &burst[n_float]);
    }
    for (uint32_t i = 0U; i < node->cfg.pipeline.n_detectors; i++)
    {
        const uint8_t bit = (uint8_t)(1U << i);
        det.raw = (uint8_t)(det.raw | (out->det[i].raw ? bit : 0U));
        det.confirmed = (uint8_t)(det.confirmed | (out->det[i].confirmed ? bit : 0U));
        det.band_valid = (uint8_t)(det.band_valid | (out->det[i].band_valid ? bit : 0U));
    }
    det.flags = (uint8_t)(((out->params.valid & TVID_D2C_VALID_CT) != 0U) ? TVID_CAN_DET_CT_VALID : 0U);
    det.flags |= (uint8_t)(((out->params.valid & TVID_D2C_VALID_GAINS) != 0U) ? TVID_CAN_DET_GAINS_VALID : 0U);
    det.flags |= (uint8_t)(((out->params.valid & TVID_D2C_VALID_NM) != 0U) ? TVID_CAN_DET_NM_VALID : 0U);
    det.flags |= (uint8_t)(out->estimating ? TVID_CAN_DET_ESTIMATING : 0U);
    det.flags |= (uint8_t)(stale ? TVID_CAN_DET_STALE : 0U);
    det.flags |= (uint8_t)(bridged ? TVID_CAN_DET_BRIDGED : 0U);
    det.flags |= (uint8_t)(accepted ? 0U : TVID_CAN_DET_INPUT_REJECTED);
    det.flags |= (uint8_t)(out->converging ? TVID_CAN_DET_CONVERGING : 0U);
    (void)tvid_can_encode_detection(&burst[n_before], node->cfg.id_base, node->cfg.node_id, code, &det);

    if (stale)
    {
        node->last_state = (uint8_t)TVID_CAN_STATE_STALE;
    }
    else if (!accepted)
    {
        node->last_state = (uint8_t)TVID_CAN_STATE_INPUT_REJECTED;
    }
    else if (out->estimating)
    {
        node->last_state = (uint8_t)TVID_CAN_STATE_ESTIMATING;
    }
    else
    {
        node->last_state = (uint8_t)TVID_CAN_STATE_WAITING;
    }
    node->last_code = code;
    encode_health(node, &burst[n_before + 1U]);
    node->cnt.bursts++;
    node->emit(node->emit_ctx, burst, (size_t)n_before + 2U);
}

/* ---- samples ----------------------------------------------------------- */

/* The input bits a sample needs: e and u, and ft when the node expects it. */
static uint8_t inputs(const tvid_node_t *node)
{
    return (uint8_t)(node->cfg.ft ? (SLOT_PAIR | SLOT_FT) : SLOT_PAIR);
}

/* One pipeline step on float32 inputs, converted to tvid_real_t exactly (float -> double is
 * exact), as the offline binding does; ft only when the node expects it. */
static tvid_status_t step(tvid_node_t *node, float e, float u, float ft, tvid_pipeline_output_t *out)
{
    tvid_status_t s = TVID_OK;
    if (node->cfg.ft)
    {
        s = tvid_pipeline_step_ft(&node->pl, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, out);
    }
    else
    {
        s = tvid_pipeline_step(&node->pl, (tvid_real_t)e, (tvid_real_t)u, out);
    }
    return s;
}

static void feed_accepted(tvid_node_t *node, float e, float u, float ft)
{
    node->have_hold = true;
    node->hold_e = e;
    node->hold_u = u;
    node->hold_ft = ft;
    if (node->refill > 0U)
    {
        node->refill--;
    }
}

/* Policy 7 and 8: bridge a short run of lost samples, flush after a long one. */
static bool close_gap(tvid_node_t *node)
{
    bool bridged = false;
    /* before the first sample there is nothing to protect */
    if (node->cnt.samples > 0U)
    {
        if (node->flush_pending || (node->lost_run > node->cfg.max_hold) ||
            ((node->lost_run > 0U) && !node->have_hold))
        {
            tvid_pipeline_flush(&node->pl);
            node->refill = node->cfg.pipeline.rls.nk + 2U;
            node->cnt.gaps++;
        }
        else if (node->lost_run > 0U)
        {
            for (uint32_t i = 0U; i < node->lost_run; i++)
            {
                /* the held sample was accepted once, so it is accepted again */
                if (step(node, node->hold_e, node->hold_u, node->hold_ft, NULL) == TVID_OK)
                {
                    feed_accepted(node, node->hold_e, node->hold_u, node->hold_ft);
                }
            }
            node->cnt.bridged += node->lost_run;
            bridged = true;
        }
        else
        {
            /* no gap */
        }
    }
    node->lost_run = 0U;
    node->flush_pending = false;
    return bridged;
}

static void process(tvid_node_t *node, uint8_t code)
{
    tvid_pipeline_output_t *const out = &node->out; /* in the instance, not on the stack */
    const bool bridged = close_gap(node);
    const float e = node->e[code];
    const float u = node->u[code];
    const float ft = node->ft[code];
    const bool accepted = step(node, e, u, ft, out) == TVID_OK;
    if (accepted)
    {
        feed_accepted(node, e, u, ft);
    }
    else
    {
        node->cnt.input_rejected++;
    }
    node->slot[code] = (uint8_t)(node->slot[code] | SLOT_DONE);
    node->cnt.samples++;
    emit_burst(node, code, out, accepted, bridged);
}

static void advance(tvid_node_t *node)
{
    /* The code HALF ahead of the old expect leaves the past and enters the future. */
    node->slot[(uint8_t)(node->expect + HALF)] = 0U;
    node->expect = (uint8_t)(node->expect + 1U);
}

static bool complete(const tvid_node_t *node, uint8_t code)
{
    const uint8_t need = inputs(node);
    return ((node->slot[code] & need) == need) && ((node->slot[code] & SLOT_DONE) == 0U);
}

/* Resolve every code before @p stop: process the complete ones, give up the others (policy 6). */
static void give_up_until(tvid_node_t *node, uint8_t stop)
{
    while (node->expect != stop)
    {
        const uint8_t c = node->expect;
        if (complete(node, c))
        {
            process(node, c);
        }
        else
        {
            node->slot[c] = (uint8_t)(node->slot[c] | SLOT_LOST);
            node->cnt.lost++;
            node->lost_run++;
        }
        advance(node);
    }
}

static void drain(tvid_node_t *node)
{
    while (complete(node, node->expect))
    {
        process(node, node->expect);
        advance(node);
    }
}

/* Policy 9: resolve what is pending in the window, then restart the sequence at the next frame. */
static void resync(tvid_node_t *node)
{
    uint32_t span = 0U;
    for (uint32_t d = 0U; d < HALF; d++)
    {
        if ((node->slot[(uint8_t)(node->expect + d)] & inputs(node)) != 0U)
        {
            span = d + 1U;
        }
    }
    give_up_until(node, (uint8_t)(node->expect + span));
    guard(node);
    (void)memset(node->slot, 0, sizeof(node->slot));
    node->synced = false;
    node->past_run = 0U;
    node->flush_pending = node->cnt.samples > 0U;
    node->cnt.resyncs++;
}

static void count_reject(tvid_node_t *node, tvid_can_status_t s)
{
    node->cnt.rejected++;
    switch (s)
    {
    case TVID_CAN_ERR_RTR:
        node->cnt.rej_rtr++;
        break;
    case TVID_CAN_ERR_LENGTH:
        node->cnt.rej_length++;
        break;
    case TVID_CAN_ERR_DATA_TYPE:
        node->cnt.rej_data_type++;
        break;
    case TVID_CAN_ERR_SERVICE:
        node->cnt.rej_service++;
        break;
    case TVID_CAN_ERR_NODE:
        node->cnt.rej_node++;
        break;
    case TVID_CAN_ERR_NONFINITE:
    case TVID_CAN_OK:
    case TVID_CAN_ERR_ARGUMENT:
    case TVID_CAN_ERR_ID:
    case TVID_CAN_ERR_VALUE:
    default:
        /* NONFINITE, the decoder's last check; the others cannot come for an e/u identifier (the
         * classifier ran first), and counting them here keeps rejected the sum of its reasons. */
        node->cnt.rej_nonfinite++;
        break;
    }
}

/* A frame of a sample behind expect (policies 4, 5, 9). @return true when it restarts the sequence. */
static bool past_frame(tvid_node_t *node, uint8_t code)
{
    bool restart = false;
    node->past_run++;
    if (node->past_run >= TVID_NODE_PAST_RESYNC)
    {
        resync(node);
        restart = true;
    }
    else if ((node->slot[code] & SLOT_DONE) != 0U)
    {
        node->cnt.duplicate++;
    }
    else
    {
        node->cnt.late++;
    }
    return restart;
}

/* Store one value of a sample (policies 3, 4), and process what it completes (policy 6). */
static void store(tvid_node_t *node, tvid_can_msg_t kind, uint8_t code, float v)
{
    uint8_t bit = (uint8_t)SLOT_U;
    float *dst = &node->u[code];
    if (kind == TVID_CAN_MSG_E)
    {
        bit = (uint8_t)SLOT_E;
        dst = &node->e[code];
    }
    else if (kind == TVID_CAN_MSG_FT)
    {
        bit = (uint8_t)SLOT_FT;
        dst = &node->ft[code];
    }
    else
    {
        /* u */
    }
    if ((node->slot[code] & bit) != 0U)
    {
        node->cnt.duplicate++; /* policy 4: keep the first value */
    }
    else
    {
        node->slot[code] = (uint8_t)(node->slot[code] | bit);
        *dst = v;
        if ((node->slot[code] & inputs(node)) == inputs(node))
        {
            const uint8_t dd = tvid_can_code_delta(code, node->expect);
            if (dd > node->cfg.reorder)
            {
                give_up_until(node, (uint8_t)(code - node->cfg.reorder));
                guard(node);
            }
            drain(node);
        }
    }
}

/* A valid e/u frame: timeout (policy 9), past or future (policies 4, 5, 9), then store it. */
static void accept_frame(tvid_node_t *node, tvid_can_msg_t kind, uint8_t code, float v, uint64_t t_us)
{
    bool take = true;
    /* Policy 9: a silence longer than the timeout, by the frames' own time. */
    if (node->synced && node->have_time && (node->cfg.gap_timeout_us > 0U) && (t_us > node->t_last) &&
        ((t_us - node->t_last) > node->cfg.gap_timeout_us))
    {
        resync(node);
    }
    node->t_last = t_us;
    node->have_time = true;
    if (!node->synced)
    {
        node->synced = true;
        node->expect = code;
        node->past_run = 0U;
    }
    if (tvid_can_code_delta(code, node->expect) >= HALF)
    {
        if (past_frame(node, code))
        {
            node->synced = true; /* restart at this frame's code */
            node->expect = code;
        }
        else
        {
            take = false; /* counted as duplicate or late */
        }
    }
    if (take)
    {
        node->past_run = 0U;
        store(node, kind, code, v);
    }
    guard(node);
}

void tvid_node_rx(tvid_node_t *node, const tvid_can_frame_t *frame, uint64_t t_us)
{
    if ((node != NULL) && (frame != NULL))
    {
        tvid_can_msg_t kind = TVID_CAN_MSG_E;
        uint8_t code = 0U;
        float v = 0.0F;
        node->cnt.frames++;
        if ((tvid_can_classify(node->cfg.id_base, frame->id, &kind) != TVID_CAN_OK) ||
            ((kind != TVID_CAN_MSG_E) && (kind != TVID_CAN_MSG_U) && ((kind != TVID_CAN_MSG_FT) || !node->cfg.ft)))
        {
            node->cnt.foreign++; /* policy 1 */
        }
        else
        {
            const tvid_can_status_t s =
                tvid_can_decode_float(frame, node->cfg.id_base, node->cfg.plant_node, &kind, &code, &v);
            if (s != TVID_CAN_OK)
            {
                count_reject(node, s); /* policy 2 */
                guard(node);
            }
            else
            {
                accept_frame(node, kind, code, v, t_us);
            }
        }
    }
}

/* End of input or stop: process the complete samples still waiting in the reorder window, in
 * code order; the incomplete samples before the last complete one are given up as lost. */
void tvid_node_finish(tvid_node_t *node)
{
    if ((node != NULL) && node->synced)
    {
        uint32_t span = 0U;
        for (uint32_t d = 0U; d < HALF; d++)
        {
            if (complete(node, (uint8_t)(node->expect + d)))
            {
                span = d + 1U;
            }
        }
        give_up_until(node, (uint8_t)(node->expect + span));
        guard(node);
    }
}
