/* SPDX-License-Identifier: MIT */
/*
 * test_node.c - the support computer's bus node (libtvid/src/tvid_node.c) with a
 * fake port: frames go in through tvid_node_rx(), every emitted frame is captured.
 *
 * The oracle is a plain tvid_pipeline_t stepped by the test itself with what
 * the documented policy (protocol/README.md) says it must see: the received
 * float samples converted to tvid_real_t, held samples for a bridged gap, a
 * tvid_rls_flush() after a long gap. Outputs must be bit-identical to it.
 * Counters are checked exactly, and the health frames are unwrapped the way a
 * host would unwrap them.
 */
#include "tvid_test.h"

#include "tvid/tvid_node.h"

#define MAX_FRAMES 50000U
#define BASE TVID_CAN_ID_BASE_DEFAULT
#define PLANT ((uint8_t)TVID_CAN_NODE_PLANT_DEFAULT)
#define NODE ((uint8_t)TVID_CAN_NODE_ASC_DEFAULT)
#define T_US 10000U /* 100 Hz */

/* ---- fake port ----------------------------------------------------------- */

typedef struct
{
    tvid_can_frame_t f[MAX_FRAMES];
    size_t n;
    size_t calls;
    size_t bursts;
    size_t singles;
} capture_t;

static capture_t cap;

static void capture(void *ctx, const tvid_can_frame_t *frames, size_t n)
{
    capture_t *c = ctx;
    c->calls++;
    if ((n == TVID_NODE_BURST_LEN) || (n == TVID_NODE_BURST_SIGMA_LEN) || (n == TVID_NODE_BURST_INNOV_LEN) ||
        (n == TVID_NODE_BURST_MAX))
    {
        c->bursts++;
    }
    else
    {
        c->singles++;
    }
    for (size_t i = 0U; (i < n) && (c->n < MAX_FRAMES); i++)
    {
        c->f[c->n] = frames[i];
        c->n++;
    }
}

static tvid_node_t node;

static void start(const tvid_node_config_t *cfg)
{
    (void)memset(&cap, 0, sizeof cap);
    CHECK_STATUS(tvid_node_init(&node, cfg, capture, &cap), TVID_OK);
}

static tvid_node_config_t defaults(void)
{
    tvid_node_config_t c;
    tvid_node_config_default(&c);
    return c;
}

static void rx_float(tvid_can_msg_t msg, uint8_t code, float v, uint64_t t)
{
    tvid_can_frame_t f;
    CHECK_EQ_INT(tvid_can_encode_float(&f, BASE, msg, PLANT, code, v), TVID_CAN_OK);
    tvid_node_rx(&node, &f, t);
}

static void rx_e(uint8_t code, float v, uint64_t t)
{
    rx_float(TVID_CAN_MSG_E, code, v, t);
}

static void rx_u(uint8_t code, float v, uint64_t t)
{
    rx_float(TVID_CAN_MSG_U, code, v, t);
}

static void rx_raw(uint32_t id, uint8_t len, const uint8_t d[8], uint64_t t)
{
    tvid_can_frame_t f;
    f.id = id;
    f.len = len;
    (void)memcpy(f.data, d, 8U);
    tvid_node_rx(&node, &f, t);
}

/* ---- input data: an ARX(2,2,28) pilot driven by white noise, as float ----------- */

#define NS 4000U
static float in_e[NS];
static float in_u[NS];

static void make_inputs(void)
{
    /* Ke 0.09, Kedot 0.036, omega 11.25, zeta 0.35 (docs/DESIGN.md test vector) */
    const double th[4] = {-1.91211305, 0.92427096, 0.04427659, -0.04318238};
    tt_rng_t rng = {12345ULL};
    for (uint32_t k = 0U; k < NS; k++)
    {
        in_e[k] = (float)tt_rng_white(&rng);
        double u = 0.01 * tt_rng_white(&rng);
        if (k >= 2U)
        {
            u += -th[0] * (double)in_u[k - 1U] - th[1] * (double)in_u[k - 2U];
        }
        if (k >= 29U)
        {
            u += th[2] * (double)in_e[k - 28U] + th[3] * (double)in_e[k - 29U];
        }
        in_u[k] = (float)u;
    }
}

/* ---- the oracle ------------------------------------------------------------------ */

typedef struct
{
    tvid_pipeline_t pl;
    uint32_t refill;
} oracle_t;

static oracle_t ora;

static void oracle_init(const tvid_node_config_t *cfg)
{
    CHECK_STATUS(tvid_pipeline_init(&ora.pl, &cfg->pipeline), TVID_OK);
    ora.refill = 0U;
}

static tvid_status_t oracle_step(float e, float u, tvid_pipeline_output_t *o)
{
    const tvid_status_t s = tvid_pipeline_step(&ora.pl, (tvid_real_t)e, (tvid_real_t)u, o);
    if ((s == TVID_OK) && (ora.refill > 0U))
    {
        ora.refill--;
    }
    return s;
}

static void oracle_flush(void)
{
    tvid_rls_flush(&ora.pl.rls);
    ora.refill = ora.pl.cfg.rls.nk + 2U;
}

/* Check the burst starting at cap.f[at], its detection frame at cap.f[det_at] (health right
 * after), against oracle output @p o; @return the flags byte. */
static uint8_t check_burst_at(size_t at, size_t det_at, uint8_t code, const tvid_pipeline_output_t *o,
                              tvid_status_t st)
{
    const tvid_real_t vals[4] = {o->params.ke, o->params.kedot, o->params.zeta, o->params.omega};
    uint8_t flags = 0U;
    CHECK_MSG(cap.n >= (det_at + 2U), "burst at %zu missing (have %zu frames)", at, cap.n);
    if (cap.n < (det_at + 2U))
    {
        return 0U;
    }
    for (uint32_t i = 0U; i < 4U; i++)
    {
        tvid_can_msg_t m = TVID_CAN_MSG_E;
        uint8_t c = 0U;
        float v = 0.0F;
        CHECK_EQ_INT(tvid_can_decode_float(&cap.f[at + i], BASE, NODE, &m, &c, &v), TVID_CAN_OK);
        CHECK_EQ_INT(m, TVID_CAN_MSG_KE + (int)i);
        CHECK_EQ_INT(c, code);
        CHECK_MSG(tt_bits_of_f32(v) == tt_bits_of_f32((float)vals[i]), "code %u param %u: %.9g vs %.9g", code, (unsigned)i,
                  (double)v, (double)vals[i]);
    }
    tvid_can_detection_t d;
    uint8_t c = 0U;
    CHECK_EQ_INT(tvid_can_decode_detection(&cap.f[det_at], BASE, NODE, &c, &d), TVID_CAN_OK);
    CHECK_EQ_INT(c, code);
    for (uint32_t i = 0U; i < ora.pl.cfg.n_detectors; i++)
    {
        CHECK_EQ_INT((d.raw >> i) & 1U, o->det[i].raw ? 1 : 0);
        CHECK_EQ_INT((d.confirmed >> i) & 1U, o->det[i].confirmed ? 1 : 0);
        CHECK_EQ_INT((d.band_valid >> i) & 1U, o->det[i].band_valid ? 1 : 0);
    }
    CHECK_EQ_INT(d.raw >> ora.pl.cfg.n_detectors, 0);
    CHECK_EQ_INT(d.flags & 0x07U, o->params.valid); /* CT, GAINS, NM bits line up with TVID_D2C_VALID_* */
    CHECK_EQ_INT((d.flags & TVID_CAN_DET_ESTIMATING) != 0U, o->estimating);
    CHECK_EQ_INT((d.flags & TVID_CAN_DET_INPUT_REJECTED) != 0U, st != TVID_OK);
    CHECK_EQ_INT((d.flags & TVID_CAN_DET_STALE) != 0U, ora.refill > 0U);
    CHECK_EQ_INT((d.flags & TVID_CAN_DET_CONVERGING) != 0U, o->converging); /* 0 with the uncertainty off */
    flags = d.flags;
    tvid_can_health_t h;
    CHECK_EQ_INT(tvid_can_decode_health(&cap.f[det_at + 1U], BASE, NODE, &c, &h), TVID_CAN_OK);
    CHECK_EQ_INT(c, code);
    const uint8_t want_state = (ora.refill > 0U)  ? (uint8_t)TVID_CAN_STATE_STALE
                               : (st != TVID_OK) ? (uint8_t)TVID_CAN_STATE_INPUT_REJECTED
                               : o->estimating   ? (uint8_t)TVID_CAN_STATE_ESTIMATING
                                                 : (uint8_t)TVID_CAN_STATE_WAITING;
    CHECK_EQ_INT(h.state, want_state);
    const tvid_node_counters_t *k = tvid_node_counters(&node);
    CHECK_EQ_INT(h.rejected, k->rejected & 0xFFU);
    CHECK_EQ_INT(h.lost, k->lost & 0xFFU);
    CHECK_EQ_INT(h.duplicate, (k->duplicate + k->late) & 0xFFU);
    return flags;
}

static uint8_t check_burst(size_t at, uint8_t code, const tvid_pipeline_output_t *o, tvid_status_t st)
{
    return check_burst_at(at, at + 4U, code, o, st);
}

/* Feed sample k in order (e then u) and check its burst against the oracle. @return flags. */
static uint8_t sample(uint32_t k, bool u_first)
{
    const size_t at = cap.n;
    const uint8_t code = (uint8_t)(k & 0xFFU);
    const uint64_t t = (uint64_t)k * T_US;
    if (u_first)
    {
        rx_u(code, in_u[k], t);
    }
    else
    {
        rx_e(code, in_e[k], t);
    }
    CHECK_EQ_INT(cap.n, at); /* half a pair: nothing yet */
    if (u_first)
    {
        rx_e(code, in_e[k], t);
    }
    else
    {
        rx_u(code, in_u[k], t);
    }
    CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN); /* the completing frame: exactly one burst, at once */
    tvid_pipeline_output_t o;
    const tvid_status_t st = oracle_step(in_e[k], in_u[k], &o);
    return check_burst(at, code, &o, st);
}

static void check_counts(uint64_t samples, uint64_t lost, uint64_t bridged, uint64_t gaps,
                         uint64_t dup, uint64_t late, uint64_t rejected)
{
    const tvid_node_counters_t *k = tvid_node_counters(&node);
    CHECK_EQ_INT(k->samples, samples);
    CHECK_EQ_INT(k->bursts, samples);
    CHECK_EQ_INT(k->lost, lost);
    CHECK_EQ_INT(k->bridged, bridged);
    CHECK_EQ_INT(k->gaps, gaps);
    CHECK_EQ_INT(k->duplicate, dup);
    CHECK_EQ_INT(k->late, late);
    CHECK_EQ_INT(k->rejected, rejected);
}

/* ------------------------------------------------------------------------ */

static void test_config(void)
{
    tvid_node_config_t c = defaults();
    CHECK_EQ_INT(c.id_base, 200);
    CHECK_EQ_INT(c.plant_node, 10);
    CHECK_EQ_INT(c.node_id, 20);
    CHECK_EQ_INT(c.reorder, 0);
    CHECK_EQ_INT(c.max_hold, 2);
    CHECK_EQ_INT(c.gap_timeout_us, 1000000);
    CHECK_STATUS(tvid_node_init(&node, &c, NULL, NULL), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_node_init(NULL, &c, capture, &cap), TVID_ERR_ARGUMENT);
    CHECK_STATUS(tvid_node_init(&node, NULL, capture, &cap), TVID_ERR_ARGUMENT);
    c.id_base = 0x7F1U;
    CHECK_STATUS(tvid_node_init(&node, &c, capture, &cap), TVID_ERR_ARGUMENT);
    c = defaults();
    c.reorder = TVID_NODE_REORDER_MAX + 1U;
    CHECK_STATUS(tvid_node_init(&node, &c, capture, &cap), TVID_ERR_ARGUMENT);
    c = defaults();
    c.max_hold = TVID_NODE_HOLD_MAX + 1U;
    CHECK_STATUS(tvid_node_init(&node, &c, capture, &cap), TVID_ERR_ARGUMENT);
    c = defaults();
    c.pipeline.rls.nk = 0U;
    CHECK_STATUS(tvid_node_init(&node, &c, capture, &cap), TVID_ERR_ARGUMENT);
    c = defaults();
    CHECK_STATUS(tvid_node_init(&node, &c, capture, &cap), TVID_OK);
}

/* No loss: bit-identical to the offline pipeline, whatever the order inside and across samples. */
static void test_equivalence_in_order(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    uint32_t estimating = 0U;
    for (uint32_t k = 0U; k < NS; k++)
    {
        const uint8_t flags = sample(k, (k % 3U) == 1U);
        estimating += ((flags & TVID_CAN_DET_ESTIMATING) != 0U) ? 1U : 0U;
        CHECK_EQ_INT(flags & (TVID_CAN_DET_STALE | TVID_CAN_DET_BRIDGED), 0);
    }
    CHECK_EQ_INT(estimating, NS - 300U); /* from t = 3 s on */
    check_counts(NS, 0U, 0U, 0U, 0U, 0U, 0U);
    CHECK_EQ_INT(tvid_node_counters(&node)->frames, 2U * NS);
    CHECK_EQ_INT(cap.singles, 0U);
    CHECK_STATUS(tvid_pipeline_check(&node.pl), TVID_OK);
    /* the outputs are the identified pilot, through float32 */
    tvid_can_msg_t m = TVID_CAN_MSG_E;
    uint8_t code = 0U;
    float ke = 0.0F;
    CHECK_EQ_INT(tvid_can_decode_float(&cap.f[cap.n - 6U], BASE, NODE, &m, &code, &ke), TVID_CAN_OK);
    CHECK_NEAR(ke, 0.09, 0.01);
}

/* e(k+1) before u(k): pairs still complete in code order, nothing is lost. */
static void test_interleaved(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    rx_e(0U, in_e[0], 0U);
    for (uint32_t k = 0U; k + 1U < 600U; k++)
    {
        const size_t at = cap.n;
        rx_e((uint8_t)(k + 1U), in_e[k + 1U], (k + 1U) * T_US);
        CHECK_EQ_INT(cap.n, at);
        rx_u((uint8_t)k, in_u[k], (k + 1U) * T_US);
        tvid_pipeline_output_t o;
        const tvid_status_t st = oracle_step(in_e[k], in_u[k], &o);
        (void)check_burst(at, (uint8_t)k, &o, st);
    }
    check_counts(599U, 0U, 0U, 0U, 0U, 0U, 0U);
}

static void test_duplicates(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 400U; k++)
    {
        if (k == 100U)
        {
            /* a second e with another value before the pair completes: the first is kept */
            rx_e((uint8_t)k, in_e[k], k * T_US);
            rx_e((uint8_t)k, 1234.0F, k * T_US);
            const size_t at = cap.n;
            rx_u((uint8_t)k, in_u[k], k * T_US);
            tvid_pipeline_output_t o;
            const tvid_status_t st = oracle_step(in_e[k], in_u[k], &o);
            (void)check_burst(at, (uint8_t)k, &o, st);
            /* and both again after it was processed */
            rx_e((uint8_t)k, in_e[k], k * T_US);
            rx_u((uint8_t)k, in_u[k], k * T_US);
            CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
        }
        else
        {
            (void)sample(k, false);
        }
    }
    check_counts(400U, 0U, 0U, 0U, 3U, 0U, 0U);
}

/* Lost samples: up to max_hold bridged by hold, more flush the estimator (stale until refilled). */
static void test_loss_bridge_and_gap(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    uint32_t k = 0U;
    float hold_e = 0.0F;
    float hold_u = 0.0F;
    uint64_t lost = 0U;
    uint64_t bridged = 0U;
    uint64_t gaps = 0U;
    uint64_t samples = 0U;
    /* runs of 1, 2 (bridged), 3, 40 (gap) lost samples, each after 500 good ones */
    static const uint32_t runs[4] = {1U, 2U, 3U, 40U};
    for (uint32_t r = 0U; r < 4U; r++)
    {
        for (uint32_t i = 0U; i < 500U; i++, k++)
        {
            const uint8_t flags = sample(k, false);
            samples++;
            hold_e = in_e[k];
            hold_u = in_u[k];
            CHECK_EQ_INT((flags & TVID_CAN_DET_STALE) != 0U, ora.refill > 0U);
            CHECK_EQ_INT(tvid_node_stale(&node), ora.refill > 0U);
        }
        /* lose the run: the first sample only gets its e, the rest nothing */
        rx_e((uint8_t)k, in_e[k], k * T_US);
        k += runs[r];
        lost += runs[r];
        const bool bridge = runs[r] <= c.max_hold;
        if (bridge)
        {
            for (uint32_t i = 0U; i < runs[r]; i++)
            {
                tvid_pipeline_output_t o;
                (void)oracle_step(hold_e, hold_u, &o);
            }
            bridged += runs[r];
        }
        else
        {
            oracle_flush();
            gaps++;
        }
        const uint8_t flags = sample(k, false);
        k++;
        samples++;
        CHECK_EQ_INT((flags & TVID_CAN_DET_BRIDGED) != 0U, bridge);
        CHECK_EQ_INT((flags & TVID_CAN_DET_STALE) != 0U, !bridge);
        CHECK_EQ_INT((flags & TVID_CAN_DET_ESTIMATING) != 0U, bridge);
        check_counts(samples, lost, bridged, gaps, 0U, 0U, 0U);
    }
    /* stale for exactly nk + 1 samples after the gap sample, then estimating again */
    uint32_t stale_samples = 1U;
    for (uint32_t i = 0U; i < 100U; i++, k++)
    {
        const uint8_t flags = sample(k, false);
        stale_samples += ((flags & TVID_CAN_DET_STALE) != 0U) ? 1U : 0U;
        if ((flags & TVID_CAN_DET_STALE) == 0U)
        {
            CHECK((flags & TVID_CAN_DET_ESTIMATING) != 0U);
        }
    }
    CHECK_EQ_INT(stale_samples, c.pipeline.rls.nk + 1U);
    CHECK_STATUS(tvid_pipeline_check(&node.pl), TVID_OK);
}

/* R = 0: a sample completing late is given up (lost, then its frame is late); R = 2 waits. */
static void test_reorder(void)
{
    tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 50U; k++)
    {
        (void)sample(k, false);
    }
    rx_e(50U, in_e[50], 50U * T_US);
    rx_e(51U, in_e[51], 51U * T_US);
    size_t at = cap.n;
    rx_u(51U, in_u[51], 51U * T_US); /* 51 completes first: 50 is given up and bridged */
    CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
    tvid_pipeline_output_t o;
    (void)oracle_step(in_e[49], in_u[49], &o); /* hold of 49 for 50 */
    tvid_status_t st = oracle_step(in_e[51], in_u[51], &o);
    const uint8_t flags = check_burst(at, 51U, &o, st);
    CHECK((flags & TVID_CAN_DET_BRIDGED) != 0U);
    rx_u(50U, in_u[50], 51U * T_US); /* too late */
    CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
    check_counts(51U, 1U, 1U, 0U, 0U, 1U, 0U);

    c.reorder = 2U;
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 50U; k++)
    {
        (void)sample(k, false);
    }
    rx_e(50U, in_e[50], 50U * T_US);
    rx_e(51U, in_e[51], 51U * T_US);
    rx_e(52U, in_e[52], 52U * T_US);
    at = cap.n;
    rx_u(52U, in_u[52], 52U * T_US);
    rx_u(51U, in_u[51], 52U * T_US);
    CHECK_EQ_INT(cap.n, at); /* both wait for 50 */
    rx_u(50U, in_u[50], 52U * T_US);
    CHECK_EQ_INT(cap.n, at + 3U * TVID_NODE_BURST_LEN); /* three bursts in code order */
    for (uint32_t k = 50U; k <= 52U; k++)
    {
        st = oracle_step(in_e[k], in_u[k], &o);
        (void)check_burst(at + (k - 50U) * TVID_NODE_BURST_LEN, (uint8_t)k, &o, st);
    }
    /* beyond the window: 53 incomplete, 56 completes (3 ahead > R): 53 lost, 54, 55 lost too */
    rx_e(53U, in_e[53], 53U * T_US);
    rx_e(56U, in_e[56], 56U * T_US);
    at = cap.n;
    rx_u(56U, in_u[56], 56U * T_US);
    CHECK_EQ_INT(cap.n, at); /* 56 is 3 ahead of 53: give up 53 only, then wait for 54, 55 */
    rx_e(57U, in_e[57], 57U * T_US);
    rx_u(57U, in_u[57], 57U * T_US); /* 4 ahead of 53: 53, 54 given up; 55 still in the window */
    CHECK_EQ_INT(cap.n, at);
    rx_e(58U, in_e[58], 58U * T_US);
    rx_u(58U, in_u[58], 58U * T_US); /* 55 given up; 56, 57, 58 processed after a 3-sample gap */
    CHECK_EQ_INT(cap.n, at + 3U * TVID_NODE_BURST_LEN);
    oracle_flush();
    for (uint32_t k = 56U; k <= 58U; k++)
    {
        st = oracle_step(in_e[k], in_u[k], &o);
        (void)check_burst(at + (k - 56U) * TVID_NODE_BURST_LEN, (uint8_t)k, &o, st);
    }
    check_counts(56U, 3U, 0U, 1U, 0U, 0U, 0U);
}

/* End of stream with a reorder window: the complete samples waiting behind a missing one are
 * processed by tvid_node_finish() in code order, the missing one counted lost (and bridged);
 * a trailing half sample stays uncounted; a second call does nothing. */
static void test_finish(void)
{
    tvid_node_config_t c = defaults();
    c.reorder = 3U;
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 50U; k++)
    {
        (void)sample(k, false);
    }
    /* 50 has its e only; 51 and 52 complete; 53 has its u only: nothing can be processed */
    rx_e(50U, in_e[50], 50U * T_US);
    rx_u(51U, in_u[51], 51U * T_US);
    rx_e(51U, in_e[51], 51U * T_US);
    rx_e(52U, in_e[52], 52U * T_US);
    rx_u(52U, in_u[52], 52U * T_US);
    rx_u(53U, in_u[53], 53U * T_US);
    size_t at = cap.n;
    CHECK_EQ_INT(at, 50U * TVID_NODE_BURST_LEN);
    check_counts(50U, 0U, 0U, 0U, 0U, 0U, 0U);
    tvid_node_finish(&node);
    CHECK_EQ_INT(cap.n, at + 2U * TVID_NODE_BURST_LEN); /* 51 and 52, in code order */
    tvid_pipeline_output_t o;
    (void)oracle_step(in_e[49], in_u[49], &o); /* 50 bridged by the hold of 49 */
    for (uint32_t k = 51U; k <= 52U; k++)
    {
        const tvid_status_t st = oracle_step(in_e[k], in_u[k], &o);
        const uint8_t flags = check_burst(at + ((k - 51U) * TVID_NODE_BURST_LEN), (uint8_t)k, &o, st);
        CHECK_EQ_INT((flags & TVID_CAN_DET_BRIDGED) != 0U, k == 51U);
    }
    check_counts(52U, 1U, 1U, 0U, 0U, 0U, 0U); /* 53 (u only) is after the last complete one */
    CHECK_EQ_INT(tvid_node_counters(&node)->frames, 100U + 6U);
    /* idempotent */
    tvid_node_finish(&node);
    CHECK_EQ_INT(cap.n, at + 2U * TVID_NODE_BURST_LEN);
    check_counts(52U, 1U, 1U, 0U, 0U, 0U, 0U);
    /* the stream may go on: 50's u is late now, 53 completes and is processed at once */
    rx_u(50U, in_u[50], 53U * T_US);
    at = cap.n;
    rx_e(53U, in_e[53], 53U * T_US);
    CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
    const tvid_status_t st = oracle_step(in_e[53], in_u[53], &o);
    (void)check_burst(at, 53U, &o, st);
    check_counts(53U, 1U, 1U, 0U, 0U, 1U, 0U);

    /* a gap longer than max_hold before the pending samples: the estimator is flushed */
    c.max_hold = 0U;
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 40U; k++)
    {
        (void)sample(k, false);
    }
    rx_e(42U, in_e[42], 42U * T_US);
    rx_u(42U, in_u[42], 42U * T_US);
    at = cap.n;
    tvid_node_finish(&node);
    CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
    oracle_flush();
    const tvid_status_t st2 = oracle_step(in_e[42], in_u[42], &o);
    const uint8_t flags = check_burst(at, 42U, &o, st2);
    CHECK((flags & TVID_CAN_DET_STALE) != 0U);
    check_counts(41U, 2U, 0U, 1U, 0U, 0U, 0U);

    /* nothing pending, or never synchronised, or no instance: nothing happens */
    tvid_node_finish(&node);
    CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
    start(&c);
    tvid_node_finish(&node);
    CHECK_EQ_INT(cap.n, 0U);
    tvid_node_finish(NULL);
}

static void test_rejects_and_foreign(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 10U; k++)
    {
        (void)sample(k, false);
    }
    const uint8_t good[8] = {PLANT, 2U, 0U, 10U, 0x3F, 0x80, 0x00, 0x00};
    uint8_t b[8];
    const size_t at = cap.n;
    rx_raw(200U, 7U, good, 0U); /* length */
    rx_raw(200U, 0U, good, 0U);
    rx_raw(201U | TVID_CAN_FLAG_RTR, 8U, good, 0U); /* remote */
    (void)memcpy(b, good, 8U);
    b[1] = 16U;
    rx_raw(200U, 8U, b, 0U); /* data type */
    (void)memcpy(b, good, 8U);
    b[2] = 2U;
    rx_raw(201U, 8U, b, 0U); /* service code */
    (void)memcpy(b, good, 8U);
    b[0] = NODE;
    rx_raw(200U, 8U, b, 0U); /* node-id */
    (void)memcpy(b, good, 8U);
    b[4] = 0x7FU;
    b[5] = 0xC0U;
    rx_raw(200U, 8U, b, 0U); /* NaN */
    b[5] = 0x80U;
    rx_raw(201U, 8U, b, 0U); /* +Inf */
    b[4] = 0xFFU;
    rx_raw(201U, 8U, b, 0U); /* -Inf */
    /* foreign: our own outputs, unassigned, other ids, extended */
    rx_raw(210U, 8U, good, 0U);
    rx_raw(215U, 8U, good, 0U);
    rx_raw(205U, 8U, good, 0U);
    rx_raw(0x123U, 8U, good, 0U);
    rx_raw(200U | TVID_CAN_FLAG_EXT, 8U, good, 0U);
    CHECK_EQ_INT(cap.n, at); /* nothing sent */
    const tvid_node_counters_t *k = tvid_node_counters(&node);
    CHECK_EQ_INT(k->rejected, 9U);
    CHECK_EQ_INT(k->rej_length, 2U);
    CHECK_EQ_INT(k->rej_rtr, 1U);
    CHECK_EQ_INT(k->rej_data_type, 1U);
    CHECK_EQ_INT(k->rej_service, 1U);
    CHECK_EQ_INT(k->rej_node, 1U);
    CHECK_EQ_INT(k->rej_nonfinite, 3U);
    CHECK_EQ_INT(k->foreign, 5U);
    /* nothing of it touched the sample stream */
    for (uint32_t s = 10U; s < 20U; s++)
    {
        (void)sample(s, false);
    }
    check_counts(20U, 0U, 0U, 0U, 0U, 0U, 9U);
    CHECK_EQ_INT(k->frames, 40U + 9U + 5U);
}

static void test_input_rejected(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 600U; k++)
    {
        if ((k == 400U) || (k == 401U))
        {
            in_e[k] = (k == 400U) ? 2.0e4F : in_e[k];
            in_u[k] = (k == 401U) ? -1.0e5F : in_u[k];
        }
        const uint8_t flags = sample(k, false);
        CHECK_EQ_INT((flags & TVID_CAN_DET_INPUT_REJECTED) != 0U, (k == 400U) || (k == 401U));
    }
    CHECK_EQ_INT(tvid_node_counters(&node)->input_rejected, 2U);
    check_counts(600U, 0U, 0U, 0U, 0U, 0U, 0U);
    make_inputs(); /* restore */
}

/* A silence longer than the timeout, with the code sequence looking continuous (256 samples). */
static void test_timeout_resync(void)
{
    tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 500U; k++)
    {
        (void)sample(k, false);
    }
    /* the next sample, 256 samples (2.56 s) later, has the code that was expected anyway */
    const uint32_t k2 = 500U + 256U;
    const size_t at = cap.n;
    rx_e((uint8_t)k2, in_e[500], (uint64_t)k2 * T_US);
    rx_u((uint8_t)k2, in_u[500], (uint64_t)k2 * T_US);
    oracle_flush();
    tvid_pipeline_output_t o;
    const tvid_status_t st = oracle_step(in_e[500], in_u[500], &o);
    const uint8_t flags = check_burst(at, (uint8_t)k2, &o, st);
    CHECK((flags & TVID_CAN_DET_STALE) != 0U);
    CHECK_EQ_INT(tvid_node_counters(&node)->resyncs, 1U);
    CHECK_EQ_INT(tvid_node_counters(&node)->gaps, 1U);
    CHECK_EQ_INT(tvid_node_counters(&node)->lost, 0U); /* unknowable from the codes: not counted */

    /* with the timeout off the same silence goes unnoticed */
    c.gap_timeout_us = 0U;
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 500U; k++)
    {
        (void)sample(k, false);
    }
    rx_e((uint8_t)k2, in_e[500], (uint64_t)k2 * T_US);
    rx_u((uint8_t)k2, in_u[500], (uint64_t)k2 * T_US);
    CHECK_EQ_INT(tvid_node_counters(&node)->resyncs, 0U);
    CHECK_EQ_INT(tvid_node_counters(&node)->gaps, 0U);

    /* an incomplete sample pending at the timeout is lost */
    c = defaults();
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 100U; k++)
    {
        (void)sample(k, false);
    }
    rx_e(100U, in_e[100], 100U * T_US);
    rx_e(101U, in_e[101], 100U * T_US + 2000000U);
    CHECK_EQ_INT(tvid_node_counters(&node)->lost, 1U);
    CHECK_EQ_INT(tvid_node_counters(&node)->resyncs, 1U);
}

/* A restarted plant node: codes jump into the past; after TVID_NODE_PAST_RESYNC frames the sequence restarts. */
static void test_past_resync(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 200U; k++) /* codes 0..199; next expected 200 */
    {
        (void)sample(k, false);
    }
    /* the node restarts at code 100 (100 behind: the past). Frames 1..7 are discarded, the 8th restarts. */
    uint64_t t = 200U * T_US;
    for (uint32_t i = 0U; i < TVID_NODE_PAST_RESYNC - 1U; i++)
    {
        const uint32_t k = 100U + (i / 2U);
        if ((i & 1U) == 0U)
        {
            rx_e((uint8_t)k, in_e[k], t);
        }
        else
        {
            rx_u((uint8_t)k, in_u[k], t);
        }
        t += T_US / 2U;
    }
    /* codes 100..102 were processed before: duplicates; 103's e (frame 7) too */
    const tvid_node_counters_t *k = tvid_node_counters(&node);
    CHECK_EQ_INT(k->duplicate, TVID_NODE_PAST_RESYNC - 1U);
    CHECK_EQ_INT(k->resyncs, 0U);
    const size_t at = cap.n;
    rx_u(103U, in_u[103], t); /* 8th: restart at 103, waits for its e */
    CHECK_EQ_INT(k->resyncs, 1U);
    CHECK_EQ_INT(cap.n, at);
    rx_e(103U, in_e[103], t);
    CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
    oracle_flush();
    tvid_pipeline_output_t o;
    const tvid_status_t st = oracle_step(in_e[103], in_u[103], &o);
    (void)check_burst(at, 103U, &o, st);
    CHECK_EQ_INT(k->gaps, 1U);
}

/* Exact counts through rolling 8-bit counters: unwrap every health frame, as a host would. */
static void test_health_unwrap(void)
{
    const tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    const uint8_t bad[8] = {PLANT, 2U, 1U, 0U, 0U, 0U, 0U, 0U}; /* service code 1 */
    uint32_t k = 0U;
    for (uint32_t round = 0U; round < 6U; round++)
    {
        for (uint32_t i = 0U; i < 50U; i++, k++)
        {
            rx_e((uint8_t)k, in_e[k], k * T_US);
            rx_u((uint8_t)k, in_u[k], k * T_US);
        }
        /* a flood of rejected frames and duplicates of a pending sample ... */
        rx_e((uint8_t)k, in_e[k], k * T_US);
        for (uint32_t i = 0U; i < 700U + 97U * round; i++)
        {
            rx_raw(200U, 8U, bad, k * T_US);
            rx_e((uint8_t)k, 0.0F, k * T_US);
        }
        rx_u((uint8_t)k, in_u[k], k * T_US);
        k++;
        /* ... and a jump of 127 lost samples */
        rx_e((uint8_t)(k + 127U), in_e[k], k * T_US);
        rx_u((uint8_t)(k + 127U), in_u[k], k * T_US);
        k += 128U;
    }
    uint64_t rej = 0U;
    uint64_t lost = 0U;
    uint64_t dup = 0U;
    uint8_t prev[3] = {0U, 0U, 0U};
    size_t health_frames = 0U;
    for (size_t i = 0U; i < cap.n; i++)
    {
        tvid_can_health_t h;
        uint8_t code = 0U;
        if (tvid_can_decode_health(&cap.f[i], BASE, NODE, &code, &h) == TVID_CAN_OK)
        {
            rej += tvid_can_code_delta(h.rejected, prev[0]);
            lost += tvid_can_code_delta(h.lost, prev[1]);
            dup += tvid_can_code_delta(h.duplicate, prev[2]);
            prev[0] = h.rejected;
            prev[1] = h.lost;
            prev[2] = h.duplicate;
            health_frames++;
        }
    }
    const tvid_node_counters_t *n = tvid_node_counters(&node);
    CHECK(n->health_extra > 0U);
    CHECK_EQ_INT(health_frames, n->bursts + n->health_extra);
    CHECK_EQ_INT(cap.singles, n->health_extra);
    CHECK_EQ_INT(rej, n->rejected);
    CHECK_EQ_INT(lost, n->lost);
    CHECK_EQ_INT(dup, n->duplicate + n->late);
    CHECK_EQ_INT(n->lost, 6U * 127U);
    CHECK(n->rejected > 4000U);
}

/* Null arguments are ignored; a timestamp stepping backwards is no time elapsed; a loss after
 * samples that were all rejected by the estimator has no hold to bridge with: a gap. */
static void test_edges(void)
{
    tvid_node_config_default(NULL);
    /* The node (and tvid-fw, which starts from it) runs libtvid's default covariance form:
     * UD in float, the paper's in double (tvid_rls.h, TVID_RLS_FORM_DEFAULT). */
    tvid_node_config_t d;
    tvid_node_config_default(&d);
    CHECK_EQ_INT(d.pipeline.rls.form, TVID_RLS_FORM_DEFAULT);
    CHECK_EQ_INT(d.pipeline.rls.form,
                 (TVID_REAL_FLOAT && TVID_WITH_RLS_UD) ? TVID_RLS_FORM_UD : TVID_RLS_FORM_CONVENTIONAL);
    CHECK(tvid_node_counters(NULL) == NULL);
    CHECK(!tvid_node_stale(NULL));
    tvid_node_config_t c = defaults();
    start(&c);
    oracle_init(&c);
    tvid_can_frame_t f;
    (void)tvid_can_encode_float(&f, BASE, TVID_CAN_MSG_E, PLANT, 0U, 1.0F);
    tvid_node_rx(NULL, &f, 0U);
    tvid_node_rx(&node, NULL, 0U);
    CHECK_EQ_INT(tvid_node_counters(&node)->frames, 0U);
    /* the clock steps back by 5 s, then on by less than the timeout: no resync */
    for (uint32_t k = 0U; k < 20U; k++)
    {
        (void)sample(k, false);
    }
    rx_e(20U, in_e[20], 100U);
    rx_u(20U, in_u[20], 100U + T_US);
    tvid_pipeline_output_t o;
    tvid_status_t st = oracle_step(in_e[20], in_u[20], &o);
    (void)check_burst(cap.n - TVID_NODE_BURST_LEN, 20U, &o, st);
    CHECK_EQ_INT(tvid_node_counters(&node)->resyncs, 0U);

    /* every sample so far rejected by the estimator, then one lost: nothing to hold, a gap */
    start(&c);
    oracle_init(&c);
    rx_e(0U, 2.0e4F, 0U);
    rx_u(0U, 0.0F, 0U);
    st = oracle_step(2.0e4F, 0.0F, &o);
    CHECK_STATUS(st, TVID_ERR_RANGE);
    (void)check_burst(0U, 0U, &o, st);
    rx_e(2U, in_e[2], 2U * T_US);
    rx_u(2U, in_u[2], 2U * T_US);
    oracle_flush();
    st = oracle_step(in_e[2], in_u[2], &o);
    const uint8_t flags = check_burst(TVID_NODE_BURST_LEN, 2U, &o, st);
    CHECK((flags & TVID_CAN_DET_STALE) != 0U);
    CHECK((flags & TVID_CAN_DET_BRIDGED) == 0U);
    check_counts(2U, 1U, 0U, 1U, 0U, 0U, 0U);
}

/* Parameters beyond the float range go out as +-FLT_MAX (double build: an absurd estimate). */
static void test_wire_clamp(void)
{
    for (int sign = -1; sign <= 1; sign += 2)
    {
        tvid_node_config_t c = defaults();
        /* theta0: the docs/DESIGN.md vector with numerators 1e40 times larger, Ke ~ 9e38, Kedot ~ 3.6e38
         * (float: 1e30, within range). With e = u = 0 the regressor is 0: theta stays theta0. */
#if TVID_REAL_FLOAT
        const double scale = 1e30;
#else
        const double scale = 1e40;
#endif
        c.pipeline.rls.theta0[0] = (tvid_real_t)-1.91211305;
        c.pipeline.rls.theta0[1] = (tvid_real_t)0.92427096;
        c.pipeline.rls.theta0[2] = (tvid_real_t)((double)sign * 0.04427659 * scale);
        c.pipeline.rls.theta0[3] = (tvid_real_t)((double)sign * -0.04318238 * scale);
        c.pipeline.rls.start_sample = 0U;
        c.pipeline.n_detectors = 0U;
        start(&c);
        for (uint32_t k = 0U; k < 40U; k++)
        {
            rx_e((uint8_t)k, 0.0F, k * T_US);
            rx_u((uint8_t)k, 0.0F, k * T_US);
        }
        CHECK_EQ_INT(cap.n, 40U * TVID_NODE_BURST_LEN);
        tvid_can_msg_t m = TVID_CAN_MSG_E;
        uint8_t code = 0U;
        float ke = 0.0F;
        float kedot = 0.0F;
        CHECK_EQ_INT(tvid_can_decode_float(&cap.f[cap.n - 6U], BASE, NODE, &m, &code, &ke), TVID_CAN_OK);
        CHECK_EQ_INT(tvid_can_decode_float(&cap.f[cap.n - 5U], BASE, NODE, &m, &code, &kedot), TVID_CAN_OK);
#if TVID_REAL_FLOAT
        CHECK_REL(ke, (double)sign * 0.09 * scale, 1e-3); /* tvid_real_t is float: never beyond */
        CHECK_REL(kedot, (double)sign * 0.036 * scale, 1e-3);
#else
        CHECK(ke == ((sign > 0) ? FLT_MAX : -FLT_MAX));
        CHECK(kedot == ((sign > 0) ? FLT_MAX : -FLT_MAX));
#endif
    }
}

static void test_id_base_and_nodes(void)
{
    tvid_node_config_t c = defaults();
    c.id_base = 1000U;
    c.plant_node = 1U;
    c.node_id = 2U;
    start(&c);
    tvid_can_frame_t f;
    /* frames at the default base and node are foreign / rejected now */
    (void)tvid_can_encode_float(&f, 200U, TVID_CAN_MSG_E, 1U, 0U, 1.0F);
    tvid_node_rx(&node, &f, 0U);
    (void)tvid_can_encode_float(&f, 1000U, TVID_CAN_MSG_E, PLANT, 0U, 1.0F);
    tvid_node_rx(&node, &f, 0U);
    CHECK_EQ_INT(tvid_node_counters(&node)->foreign, 1U);
    CHECK_EQ_INT(tvid_node_counters(&node)->rej_node, 1U);
    (void)tvid_can_encode_float(&f, 1000U, TVID_CAN_MSG_E, 1U, 0U, 1.0F);
    tvid_node_rx(&node, &f, 0U);
    (void)tvid_can_encode_float(&f, 1000U, TVID_CAN_MSG_U, 1U, 0U, 0.5F);
    tvid_node_rx(&node, &f, 0U);
    CHECK_EQ_INT(cap.n, TVID_NODE_BURST_LEN);
    for (uint32_t i = 0U; i < TVID_NODE_BURST_LEN; i++)
    {
        CHECK_EQ_INT(cap.f[i].id, 1010U + i);
        CHECK_EQ_INT(cap.f[i].data[0], 2U);
        CHECK_EQ_INT(cap.f[i].len, 8U);
    }
}

/* ---- the forcing function ft (PlantFt) ----------------------------------------------- */

static float ft_of(uint32_t k)
{
    return (float)(0.5 * sin(0.02 * (double)k));
}

/* ft off (the default): PlantFt frames, good or bad, are foreign; the outputs are unchanged. */
static void test_ft_off_is_foreign(void)
{
    const tvid_node_config_t c = defaults();
    CHECK(!c.ft);
    start(&c);
    oracle_init(&c);
    uint8_t bad[8] = {PLANT, 2U, 0U, 3U, 0x7FU, 0xC0U, 0x00U, 0x00U};
    for (uint32_t k = 0U; k < 600U; k++)
    {
        const size_t at = cap.n;
        rx_float(TVID_CAN_MSG_FT, (uint8_t)k, ft_of(k), k * T_US);
        rx_raw(202U | TVID_CAN_FLAG_RTR, 8U, bad, k * T_US);
        rx_raw(202U, 8U, bad, k * T_US);
        CHECK_EQ_INT(cap.n, at);
        (void)sample(k, (k % 2U) == 0U);
    }
    check_counts(600U, 0U, 0U, 0U, 0U, 0U, 0U);
    CHECK_EQ_INT(tvid_node_counters(&node)->foreign, 3U * 600U);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&node.pl), 0U);
}

static tvid_status_t oracle_step_ft(float e, float u, float ft, tvid_pipeline_output_t *o)
{
    const tvid_status_t s = tvid_pipeline_step_ft(&ora.pl, (tvid_real_t)e, (tvid_real_t)u, (tvid_real_t)ft, o);
    if ((s == TVID_OK) && (ora.refill > 0U))
    {
        ora.refill--;
    }
    return s;
}

/* ft on: a sample needs e, u and ft, in any order; the pipeline gets ft (held in its line). */
static void test_ft_pairing(void)
{
    tvid_node_config_t c = defaults();
    c.ft = true;
    start(&c);
    oracle_init(&c);
    static const tvid_can_msg_t orders[6][3] = {
        {TVID_CAN_MSG_E, TVID_CAN_MSG_U, TVID_CAN_MSG_FT}, {TVID_CAN_MSG_E, TVID_CAN_MSG_FT, TVID_CAN_MSG_U},
        {TVID_CAN_MSG_U, TVID_CAN_MSG_E, TVID_CAN_MSG_FT}, {TVID_CAN_MSG_U, TVID_CAN_MSG_FT, TVID_CAN_MSG_E},
        {TVID_CAN_MSG_FT, TVID_CAN_MSG_E, TVID_CAN_MSG_U}, {TVID_CAN_MSG_FT, TVID_CAN_MSG_U, TVID_CAN_MSG_E}};
    long bad_ft = 0;
    for (uint32_t k = 0U; k < 1200U; k++)
    {
        const size_t at = cap.n;
        const uint8_t code = (uint8_t)(k & 0xFFU);
        float ft = ft_of(k);
        if (k == 700U)
        {
            ft = 2e4F; /* beyond the input limit: the estimator rejects the sample */
        }
        for (uint32_t i = 0U; i < 3U; i++)
        {
            const tvid_can_msg_t m = orders[k % 6U][i];
            const float v = (m == TVID_CAN_MSG_E) ? in_e[k] : ((m == TVID_CAN_MSG_U) ? in_u[k] : ft);
            CHECK_EQ_INT(cap.n, at); /* nothing before the third input */
            rx_float(m, code, v, k * T_US);
            if ((k == 501U) && (m == TVID_CAN_MSG_FT)) /* ft second: before the burst */
            {
                rx_float(TVID_CAN_MSG_FT, code, 99.0F, k * T_US); /* a duplicate ft: first kept */
            }
        }
        CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
        tvid_pipeline_output_t o;
        const tvid_status_t st = oracle_step_ft(in_e[k], in_u[k], ft, &o);
        const uint8_t flags = check_burst(at, code, &o, st);
        CHECK_EQ_INT((flags & TVID_CAN_DET_INPUT_REJECTED) != 0U, k == 700U);
        tvid_real_t held = (tvid_real_t)0;
        if ((k != 700U) && ((tvid_pipeline_ft(&node.pl, 0U, &held) != TVID_OK) || (held != (tvid_real_t)ft)))
        {
            bad_ft++;
        }
    }
    CHECK_EQ_INT(bad_ft, 0);
    check_counts(1200U, 0U, 0U, 0U, 1U, 0U, 0U);
    CHECK_EQ_INT(tvid_node_counters(&node)->input_rejected, 1U);
    CHECK(memcmp(&node.pl.rls, &ora.pl.rls, sizeof(ora.pl.rls)) == 0);
    CHECK_EQ_INT(tvid_pipeline_ft_held(&node.pl), TVID_PIPELINE_FT_LEN);

    /* Bad ft frames are rejected like bad e/u frames. */
    const uint8_t nan_ft[8] = {PLANT, 2U, 0U, 0U, 0x7FU, 0xC0U, 0x00U, 0x00U};
    rx_raw(202U, 8U, nan_ft, 1200U * T_US);
    rx_raw(202U, 5U, nan_ft, 1200U * T_US);
    CHECK_EQ_INT(tvid_node_counters(&node)->rejected, 2U);
    CHECK_EQ_INT(tvid_node_counters(&node)->rej_nonfinite, 1U);
    CHECK_EQ_INT(tvid_node_counters(&node)->rej_length, 1U);
}

/* ft on: a sample without its ft is incomplete (lost when a later one completes); lost samples
 * are bridged with the held (e, u, ft). */
static void test_ft_loss_and_bridge(void)
{
    tvid_node_config_t c = defaults();
    c.ft = true;
    start(&c);
    oracle_init(&c);
    for (uint32_t k = 0U; k < 800U; k++)
    {
        const size_t at = cap.n;
        const uint8_t code = (uint8_t)(k & 0xFFU);
        rx_e(code, in_e[k], k * T_US);
        rx_u(code, in_u[k], k * T_US);
        if ((k == 400U) || (k == 401U))
        {
            CHECK_EQ_INT(cap.n, at); /* no ft: waits, then given up */
            continue;
        }
        rx_float(TVID_CAN_MSG_FT, code, ft_of(k), k * T_US);
        CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_LEN);
        if (k == 402U)
        {
            for (uint32_t j = 0U; j < 2U; j++)
            {
                (void)oracle_step_ft(in_e[399], in_u[399], ft_of(399U), NULL); /* bridged by hold */
            }
        }
        tvid_pipeline_output_t o;
        const tvid_status_t st = oracle_step_ft(in_e[k], in_u[k], ft_of(k), &o);
        const uint8_t flags = check_burst(at, code, &o, st);
        CHECK_EQ_INT((flags & TVID_CAN_DET_BRIDGED) != 0U, k == 402U);
    }
    check_counts(798U, 2U, 2U, 0U, 0U, 0U, 0U);
    CHECK(memcmp(&node.pl.rls, &ora.pl.rls, sizeof(ora.pl.rls)) == 0);
    CHECK(memcmp(node.pl.ft_line, ora.pl.ft_line, sizeof(ora.pl.ft_line)) == 0);
    CHECK_EQ_INT(node.pl.ft_held, ora.pl.ft_held);
    /* finish with a trailing e-only sample: nothing complete pending, nothing emitted */
    const size_t at = cap.n;
    rx_e((uint8_t)(800U & 0xFFU), in_e[800], 800U * T_US);
    tvid_node_finish(&node);
    CHECK_EQ_INT(cap.n, at);
}

/* The uncertainty enabled: ten frames per burst -- the parameters, their four sigmas, detection,
 * health last -- every sigma the float32 of the reference pipeline's, Converging its flag. */
static void test_sigma_burst(void)
{
    tvid_node_config_t c = defaults();
    c.pipeline.sigma.enabled = true;
    for (uint32_t i = 0U; i < TVID_PARAM_COUNT; i++)
    {
        c.pipeline.sigma.level[i] = 1.0F; /* white e and 1 % noise: Ke is known to tens of percent */
    }
    start(&c);
    oracle_init(&c);
    static const tvid_can_msg_t order[8] = {TVID_CAN_MSG_KE,       TVID_CAN_MSG_KEDOT,       TVID_CAN_MSG_ZETA,
                                            TVID_CAN_MSG_OMEGA,    TVID_CAN_MSG_SIGMA_KE,    TVID_CAN_MSG_SIGMA_KEDOT,
                                            TVID_CAN_MSG_SIGMA_ZETA, TVID_CAN_MSG_SIGMA_OMEGA};
    uint32_t converging = 0U;
    uint32_t with_sigma = 0U;
    long bad = 0;
    for (uint32_t k = 0U; k < NS; k++)
    {
        const size_t at = cap.n;
        const uint8_t code = (uint8_t)(k & 0xFFU);
        rx_e(code, in_e[k], (uint64_t)k * T_US);
        rx_u(code, in_u[k], (uint64_t)k * T_US);
        CHECK_EQ_INT(cap.n, at + TVID_NODE_BURST_SIGMA_LEN);
        tvid_pipeline_output_t o;
        CHECK_STATUS(oracle_step(in_e[k], in_u[k], &o), TVID_OK);
        const tvid_real_t vals[8] = {o.params.ke, o.params.kedot, o.params.zeta, o.params.omega,
                                     o.sigma[0],  o.sigma[1],     o.sigma[2],    o.sigma[3]};
        for (uint32_t i = 0U; i < 8U; i++)
        {
            tvid_can_msg_t m = TVID_CAN_MSG_E;
            uint8_t cd = 0U;
            float v = 0.0F;
            if ((tvid_can_decode_float(&cap.f[at + i], BASE, NODE, &m, &cd, &v) != TVID_CAN_OK) || (m != order[i]) ||
                (cd != code) || (tt_bits_of_f32(v) != tt_bits_of_f32((float)vals[i])))
            {
                bad++;
            }
        }
        tvid_can_detection_t d;
        tvid_can_health_t h;
        uint8_t cd = 0U;
        CHECK_EQ_INT(tvid_can_decode_detection(&cap.f[at + 8U], BASE, NODE, &cd, &d), TVID_CAN_OK);
        CHECK_EQ_INT(tvid_can_decode_health(&cap.f[at + 9U], BASE, NODE, &cd, &h), TVID_CAN_OK);
        CHECK_EQ_INT((d.flags & TVID_CAN_DET_CONVERGING) != 0U, o.converging);
        converging += o.converging ? 1U : 0U;
        with_sigma += (o.sigma_valid != 0U) ? 1U : 0U;
    }
    CHECK_EQ_INT(bad, 0);
    CHECK_EQ_INT(cap.bursts, NS);
    CHECK(converging >= 300U);           /* at least every sample before the start */
    CHECK_MSG(converging < NS - 1000U, "converging %u", (unsigned)converging); /* and it ends */
    CHECK(with_sigma > NS - 400U);
    /* without the uncertainty the burst stays six frames and Converging 0 (test_equivalence_in_order) */
}

/* ---- the innovation detector on the bus --------------------------------------------- */

/* The innovation detector on the test's pilot (nk 28), warmed up quickly: valid from about
 * sample 830, a low threshold so that it raises and confirms within NS samples. */
static tvid_node_config_t innov_config(void)
{
    tvid_node_config_t c = defaults();
    c.pipeline.innov_enabled = true;
    c.pipeline.innov.n_dirs = 2U;
    c.pipeline.innov.dir[0][2] = (tvid_real_t)1.0;
    c.pipeline.innov.dir[0][3] = (tvid_real_t)-1.0;
    c.pipeline.innov.dir[1][0] = (tvid_real_t)1.0;
    c.pipeline.innov.bin_len = 10U;
    c.pipeline.innov.delay_bins = 2U;
    c.pipeline.innov.ref_warm = 300U;
    c.pipeline.innov.v_warm = 200U;
    c.pipeline.innov.lambda_v = (tvid_real_t)0.999;
    c.pipeline.innov.threshold = (tvid_real_t)2.0;
    c.pipeline.innov.dwell = 5U;
    return c;
}

typedef struct
{
    uint32_t valid;       /* samples with InnovValid */
    uint32_t raw;         /* ... InnovRaw */
    uint32_t dir1;        /* ... T from the second direction */
    uint32_t innov_now;   /* ... InnovConfirmedNow */
    uint32_t verdict_now; /* ... VerdictNow */
    uint32_t retrieved;   /* ... Retrieved */
    uint8_t source;       /* the last verdict source seen */
} innov_seen_t;

/* The verdict frame the test expects from oracle output @p o, written from the protocol's
 * definitions (tvid_can.h), not from the node's code. */
static tvid_can_verdict_t want_verdict(const tvid_pipeline_output_t *o, tvid_status_t st)
{
    tvid_can_verdict_t v = {0U, 0U, 0xFFU, 0U};
    tvid_innov_output_t io;
    tvid_verdict_t vd;
    CHECK_STATUS(tvid_pipeline_innov(&ora.pl, &io), TVID_OK);
    CHECK_STATUS(tvid_pipeline_verdict(&ora.pl, &vd), TVID_OK);
    const bool ok = st == TVID_OK; /* a rejected sample: not scored, the confirmation latched */
    if (ok && io.valid)
    {
        v.innov = 0x01U;
        v.direction = (uint8_t)io.dir;
    }
    v.innov = (uint8_t)(v.innov | ((ok && io.raw) ? 0x02U : 0U) | (io.detected ? 0x04U : 0U));
    if (ok && io.detected && io.raw && (io.confirmation == o->k))
    {
        v.innov = (uint8_t)(v.innov | 0x08U);
    }
    if (vd.detected)
    {
        v.source = (vd.source == (uint8_t)TVID_VERDICT_INNOV) ? 0x80U : vd.source;
        v.flags = (uint8_t)(0x01U | ((ok && (vd.confirmation == o->k)) ? 0x02U : 0U));
    }
    v.flags = (uint8_t)(v.flags | (o->retrieved ? 0x04U : 0U));
    return v;
}

/* The innovation statistic the node sends: T where scored, else 0. */
static float want_t(tvid_status_t st)
{
    tvid_innov_output_t io;
    CHECK_STATUS(tvid_pipeline_innov(&ora.pl, &io), TVID_OK);
    return ((st == TVID_OK) && io.valid) ? (float)io.stat : 0.0F;
}

/* Feed the test's pilot to a node configured with @p c and check every burst, frame by frame,
 * against the oracle pipeline: the parameters (and sigmas), then T and the verdict frame, then
 * detection and health. */
static innov_seen_t run_innov(const tvid_node_config_t *c, size_t burst_len)
{
    innov_seen_t seen;
    (void)memset(&seen, 0, sizeof seen);
    start(c);
    oracle_init(c);
    CHECK_EQ_INT(tvid_node_burst_len(c), burst_len);
    const uint32_t n_float = c->pipeline.sigma.enabled ? 8U : 4U;
    long bad = 0;
    for (uint32_t k = 0U; k < NS; k++)
    {
        const size_t at = cap.n;
        const uint8_t code = (uint8_t)(k & 0xFFU);
        rx_e(code, in_e[k], (uint64_t)k * T_US);
        rx_u(code, in_u[k], (uint64_t)k * T_US);
        CHECK_EQ_INT(cap.n, at + burst_len);
        tvid_pipeline_output_t o;
        const tvid_status_t st = oracle_step(in_e[k], in_u[k], &o);
        (void)check_burst_at(at, at + n_float + 2U, code, &o, st);
        for (uint32_t i = 4U; i < n_float; i++)
        {
            tvid_can_msg_t m = TVID_CAN_MSG_E;
            uint8_t cd = 0U;
            float v = 0.0F;
            bad += ((tvid_can_decode_float(&cap.f[at + i], BASE, NODE, &m, &cd, &v) != TVID_CAN_OK) ||
                    (m != (tvid_can_msg_t)(TVID_CAN_MSG_SIGMA_KE + (int)(i - 4U))) ||
                    (tt_bits_of_f32(v) != tt_bits_of_f32((float)o.sigma[i - 4U])))
                       ? 1
                       : 0;
        }
        tvid_can_msg_t m = TVID_CAN_MSG_E;
        uint8_t cd = 0U;
        float t = -1.0F;
        CHECK_EQ_INT(tvid_can_decode_float(&cap.f[at + n_float], BASE, NODE, &m, &cd, &t), TVID_CAN_OK);
        CHECK_EQ_INT(m, TVID_CAN_MSG_INNOV);
        CHECK_EQ_INT(cd, code);
        bad += (tt_bits_of_f32(t) != tt_bits_of_f32(want_t(st))) ? 1 : 0; /* 0 where not valid */
        tvid_can_verdict_t v;
        CHECK_EQ_INT(tvid_can_decode_verdict(&cap.f[at + n_float + 1U], BASE, NODE, &cd, &v), TVID_CAN_OK);
        CHECK_EQ_INT(cd, code);
        const tvid_can_verdict_t want = want_verdict(&o, st);
        bad += (memcmp(&v, &want, sizeof v) != 0) ? 1 : 0;
        seen.valid += ((v.innov & TVID_CAN_INNOV_VALID) != 0U) ? 1U : 0U;
        seen.raw += ((v.innov & TVID_CAN_INNOV_RAW) != 0U) ? 1U : 0U;
        seen.dir1 += (v.direction == 1U) ? 1U : 0U;
        seen.innov_now += ((v.innov & TVID_CAN_INNOV_CONFIRMED_NOW) != 0U) ? 1U : 0U;
        seen.verdict_now += ((v.flags & TVID_CAN_VERDICT_NOW) != 0U) ? 1U : 0U;
        seen.retrieved += ((v.flags & TVID_CAN_VERDICT_RETRIEVED) != 0U) ? 1U : 0U;
        seen.source = v.source;
    }
    CHECK_EQ_INT(bad, 0);
    CHECK_EQ_INT(cap.bursts, NS);
    CHECK_EQ_INT(cap.singles, 0U);
    return seen;
}

/* The innovation detector enabled: eight frames a burst (Ke .. omega, T, verdict, detection,
 * health), T the float32 of the pipeline's statistic, the flags, direction and verdict its own;
 * the detector warms up, raises, confirms once, and gives the verdict (the MA detectors do not
 * confirm on this stationary pilot). */
static void test_innov_burst(void)
{
    const tvid_node_config_t c = innov_config();
    const innov_seen_t s = run_innov(&c, TVID_NODE_BURST_INNOV_LEN);
    CHECK_MSG((s.valid > 2500U) && (s.valid < NS - 700U), "valid %u", (unsigned)s.valid);
    CHECK_MSG(s.raw > 20U, "raw %u", (unsigned)s.raw);
    CHECK_MSG(s.dir1 > 0U, "direction 1 never gave T");
    CHECK_EQ_INT(s.innov_now, 1U);
    CHECK_EQ_INT(s.verdict_now, 1U);
    CHECK_EQ_INT(s.source, TVID_CAN_SOURCE_INNOV);
    CHECK_EQ_INT(s.retrieved, NS - c.pipeline.rls.start_sample); /* every estimating sample */
    /* the ids: 210..213, 220, 221, 214, 215 */
    static const uint32_t ids[8] = {210U, 211U, 212U, 213U, 220U, 221U, 214U, 215U};
    for (uint32_t i = 0U; i < 8U; i++)
    {
        CHECK_EQ_INT(cap.f[cap.n - 8U + i].id, ids[i]);
    }
}

/* Both the uncertainty and the innovation detector: twelve frames a burst, the sigmas before T. */
static void test_innov_sigma_burst(void)
{
    tvid_node_config_t c = innov_config();
    c.pipeline.sigma.enabled = true;
    const innov_seen_t s = run_innov(&c, TVID_NODE_BURST_MAX);
    CHECK_EQ_INT(s.innov_now, 1U);
    CHECK_EQ_INT(s.verdict_now, 1U);
    CHECK_EQ_INT(tvid_node_burst_len(&c), 12U);
    CHECK_EQ_INT(tvid_node_burst_len(NULL), 0U);
    c.pipeline.innov_enabled = false;
    CHECK_EQ_INT(tvid_node_burst_len(&c), TVID_NODE_BURST_SIGMA_LEN);
    c.pipeline.sigma.enabled = false;
    CHECK_EQ_INT(tvid_node_burst_len(&c), TVID_NODE_BURST_LEN);
}

/* The innovation detector alone (no parameter detectors) with the retrieval on every 7th
 * estimating sample: Retrieved marks exactly those, the held parameters are the oracle's; a
 * detector in the bank that confirms first gives the verdict instead. */
static void test_innov_sparse_retrieval(void)
{
    tvid_node_config_t c = innov_config();
    c.pipeline.n_detectors = 0U;
    c.pipeline.retrieve_every = 7U;
    innov_seen_t s = run_innov(&c, TVID_NODE_BURST_INNOV_LEN);
    const uint32_t est = NS - c.pipeline.rls.start_sample;
    CHECK_MSG((s.retrieved >= (est / 7U)) && (s.retrieved <= (est / 7U) + 1U), "retrieved %u", (unsigned)s.retrieved);
    CHECK_EQ_INT(s.source, TVID_CAN_SOURCE_INNOV);
    /* a hair-trigger MA detector on Kedot confirms long before the innovation detector is valid */
    c = innov_config();
    c.pipeline.n_detectors = 2U;
    c.pipeline.det[1].delta = (tvid_real_t)1e-6;
    c.pipeline.det[1].dwell = 2U;
    c.pipeline.det[1].ma_len = 10U;
    s = run_innov(&c, TVID_NODE_BURST_INNOV_LEN);
    CHECK_EQ_INT(s.source, 1U);
    CHECK_EQ_INT(s.verdict_now, 1U);
    CHECK_EQ_INT(s.innov_now, 1U); /* it still confirms, and says so; the verdict stays the first */
}

int main(void)
{
    make_inputs();
    TT_RUN(test_config);
    TT_RUN(test_equivalence_in_order);
    TT_RUN(test_interleaved);
    TT_RUN(test_duplicates);
    TT_RUN(test_loss_bridge_and_gap);
    TT_RUN(test_reorder);
    TT_RUN(test_finish);
    TT_RUN(test_rejects_and_foreign);
    TT_RUN(test_input_rejected);
    TT_RUN(test_timeout_resync);
    TT_RUN(test_past_resync);
    TT_RUN(test_health_unwrap);
    TT_RUN(test_id_base_and_nodes);
    TT_RUN(test_wire_clamp);
    TT_RUN(test_edges);
    TT_RUN(test_ft_off_is_foreign);
    TT_RUN(test_ft_pairing);
    TT_RUN(test_ft_loss_and_bridge);
    TT_RUN(test_sigma_burst);
    TT_RUN(test_innov_burst);
    TT_RUN(test_innov_sigma_burst);
    TT_RUN(test_innov_sparse_retrieval);
    TT_MAIN_END();
}
