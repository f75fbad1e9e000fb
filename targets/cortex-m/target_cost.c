/* SPDX-License-Identifier: MIT */
/*
 * target_cost.c - what one pipeline step costs on the core: run by tools/target_cost.py under
 * qemu -icount shift=0, where SysTick counts exactly one tick per 40 instructions.
 *
 * The recorded run (recorded_run.h) is fed through the default configuration
 * (tvid_pipeline_config_default: the paper's RLS-ARX nk 28 from 3 s, MA detectors on Ke and Kedot,
 * n_s 1500, the covariance form TVID_RLS_FORM_DEFAULT: UD in this float build), each call timed
 * on its own, and again with the paper's conventional covariance update; the same samples then
 * through each stage alone (tvid_rls_step in the default form and in the conventional one,
 * tvid_d2c, tvid_detector_step) for the breakdown, and one detector of each
 * scale-free kind (TICA_REL, MA_REL, MA_SIGMA, CUSUM_SIGMA) on the pipeline's Kedot trace. Stack: the unused stack
 * is painted before each measured loop and the deepest overwritten word found after it.
 * The bus node (tvid_node.h) then gets the same run as e/u frames (the paper's pipeline behind
 * it, the protocol defaults): each tvid_node_rx() timed on its own, the e frame (stored) and
 * the u frame (completes the pair: pipeline step and one 6-frame burst into a sink that only
 * counts) apart, and tvid_node_finish() at the end. Last, the innovation detector (tvid_innov.h).
 * Output: "key value" lines (tools/target_cost.py parses them). Exit 0, or 1 when a call
 * failed its contract.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "recorded_run.h"
#include "tvid/tvid.h"
#include "tvid_target.h"

#define INSTR_PER_TICK 40U /* 25 MHz SysTick, 1 instruction per ns under -icount shift=0 */

static tvid_pipeline_t pl;
static tvid_rls_t rls;
static tvid_detector_t det;
static tvid_real_t kedot_trace[RUN_N];
static bool kedot_valid[RUN_N];
static tvid_real_t theta_trace[RUN_N][4];
static bool theta_valid[RUN_N];
static int status = 0;
static tvid_node_t node;

typedef struct
{
    unsigned long bursts;
    unsigned long frames;
    uint8_t flags; /* detection flags of the last burst */
} node_sink_t;

static node_sink_t node_sink;

static tvid_real_t sample(const uint32_t *bits, uint32_t i)
{
    float x;
    (void)memcpy(&x, &bits[i], sizeof x);
    return (tvid_real_t)x;
}

typedef struct
{
    unsigned long calls;
    unsigned long ticks;
    unsigned long max_ticks;
    unsigned long est_calls; /* calls in steady state (estimating) */
    unsigned long est_ticks;
} cost_t;

static void account(cost_t *c, uint32_t ticks, bool steady)
{
    c->calls++;
    c->ticks += ticks;
    c->max_ticks = (ticks > c->max_ticks) ? ticks : c->max_ticks;
    if (steady)
    {
        c->est_calls++;
        c->est_ticks += ticks;
    }
}

static void report(const char *name, const cost_t *c, uint32_t stack)
{
    /* Instructions = ticks * 40; the timing itself (two SysTick reads) is subtracted by the
     * script from the empty-call calibration. */
    (void)printf("cost %s calls %lu instr_total %lu instr_max %lu steady_calls %lu steady_instr %lu stack %lu\n",
                 name, c->calls, c->ticks * INSTR_PER_TICK, c->max_ticks * INSTR_PER_TICK, c->est_calls,
                 c->est_ticks * INSTR_PER_TICK, (unsigned long)stack);
}

static uint32_t stack_depth(uint32_t sp_at_call)
{
    return sp_at_call - tvid_target_stack_lowest();
}

__attribute__((noinline)) static void empty_call(void)
{
    __asm volatile("" ::: "memory");
}

static void measure_calibration(void)
{
    cost_t c = {0UL, 0UL, 0UL, 0UL, 0UL};
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        const uint32_t t0 = tvid_target_ticks_now();
        empty_call();
        const uint32_t t1 = tvid_target_ticks_now();
        account(&c, tvid_target_ticks_elapsed(t0, t1), true);
    }
    report("timing_overhead", &c, 0U);
}

static void measure_pipeline(void)
{
    tvid_pipeline_config_t cfg;
    tvid_pipeline_config_default(&cfg);
    tvid_target_stack_paint();
    uint32_t sp = tvid_target_sp();
    if (tvid_pipeline_init(&pl, &cfg) != TVID_OK)
    {
        status = 1;
    }
    const uint32_t init_stack = stack_depth(sp);
    cost_t c = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    sp = tvid_target_sp();
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        tvid_pipeline_output_t o;
        const tvid_real_t e = sample(run_e_bits, i);
        const tvid_real_t u = sample(run_u_bits, i);
        const uint32_t t0 = tvid_target_ticks_now();
        const tvid_status_t s = tvid_pipeline_step(&pl, e, u, &o);
        const uint32_t t1 = tvid_target_ticks_now();
        account(&c, tvid_target_ticks_elapsed(t0, t1), o.estimating);
        kedot_trace[i] = o.params.kedot;
        kedot_valid[i] = (o.params.valid & TVID_D2C_VALID_GAINS) != 0U;
        for (uint32_t j = 0U; j < 4U; j++)
        {
            theta_trace[i][j] = o.theta[j];
        }
        theta_valid[i] = o.estimating;
        (void)s;
    }
    const uint32_t step_stack = stack_depth(sp);
    report("pipeline_step", &c, step_stack);
    (void)printf("stack pipeline_init %lu\n", (unsigned long)init_stack);

    tvid_target_stack_paint();
    sp = tvid_target_sp();
    const uint32_t t0 = tvid_target_ticks_now();
    if (tvid_pipeline_check(&pl) != TVID_OK)
    {
        status = 1;
    }
    const uint32_t t1 = tvid_target_ticks_now();
    (void)printf("cost pipeline_check calls 1 instr_total %lu instr_max %lu steady_calls 0 steady_instr 0 stack %lu\n",
                 (unsigned long)(tvid_target_ticks_elapsed(t0, t1) * INSTR_PER_TICK),
                 (unsigned long)(tvid_target_ticks_elapsed(t0, t1) * INSTR_PER_TICK),
                 (unsigned long)stack_depth(sp));
}

static void measure_stages(void)
{
    tvid_rls_config_t rc;
    tvid_rls_config_default(&rc);
    if (tvid_rls_init(&rls, &rc) != TVID_OK)
    {
        status = 1;
    }
    cost_t c = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    uint32_t sp = tvid_target_sp();
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        const tvid_real_t e = sample(run_e_bits, i);
        const tvid_real_t u = sample(run_u_bits, i);
        const uint32_t t0 = tvid_target_ticks_now();
        (void)tvid_rls_step(&rls, e, u);
        const uint32_t t1 = tvid_target_ticks_now();
        account(&c, tvid_target_ticks_elapsed(t0, t1), tvid_rls_estimating(&rls));
    }
    report("rls_step", &c, stack_depth(sp));
    if ((tvid_rls_check(&rls) != TVID_OK) || (rls.ud_floors != 0U) || (rls.ud_resets != 0U))
    {
        status = 1;
    }

    /* The same samples through the paper's conventional covariance update (tvid_rls.h; the
     * default form before TVID_RLS_FORM_DEFAULT was UD in float). */
    tvid_rls_config_t ru = rc;
    ru.form = TVID_RLS_FORM_CONVENTIONAL;
    if (tvid_rls_init(&rls, &ru) != TVID_OK)
    {
        status = 1;
    }
    cost_t cu = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    sp = tvid_target_sp();
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        const tvid_real_t e = sample(run_e_bits, i);
        const tvid_real_t u = sample(run_u_bits, i);
        const uint32_t t0 = tvid_target_ticks_now();
        (void)tvid_rls_step(&rls, e, u);
        const uint32_t t1 = tvid_target_ticks_now();
        account(&cu, tvid_target_ticks_elapsed(t0, t1), tvid_rls_estimating(&rls));
    }
    report("rls_step_conventional", &cu, stack_depth(sp));

    cost_t d = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    sp = tvid_target_sp();
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        if (theta_valid[i])
        {
            tvid_d2c_t o;
            const uint32_t t0 = tvid_target_ticks_now();
            (void)tvid_d2c(theta_trace[i], (tvid_real_t)0.01, &o);
            const uint32_t t1 = tvid_target_ticks_now();
            account(&d, tvid_target_ticks_elapsed(t0, t1), true);
        }
    }
    report("d2c", &d, stack_depth(sp));

    tvid_detect_config_t dc = pl.cfg.det[1]; /* the default MA detector on Kedot */
    if (tvid_detector_init(&det, &dc) != TVID_OK)
    {
        status = 1;
    }
    cost_t m = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    sp = tvid_target_sp();
    /* Twice through the trace, so the window is full (n_s 1500) for most calls. */
    for (uint32_t pass = 0U; pass < 2U; pass++)
    {
        for (uint32_t i = 0U; i < RUN_N; i++)
        {
            tvid_detection_t o;
            const uint32_t t0 = tvid_target_ticks_now();
            tvid_detector_step(&det, kedot_trace[i], kedot_valid[i], &o);
            const uint32_t t1 = tvid_target_ticks_now();
            account(&m, tvid_target_ticks_elapsed(t0, t1), o.band_valid);
        }
    }
    report("detector_step_ma", &m, stack_depth(sp));

    /* One detector of each scale-free kind on the same Kedot trace (window n_s 1500 as the
     * paper's MA detector); not part of the paper's pipeline above. */
    static const struct
    {
        const char *name;
        tvid_detect_kind_t kind;
        double delta;
        double threshold;
    } kinds[] = {{"detector_step_tica_rel", TVID_DETECT_TICA_REL, 0.5, 0.0},
                 {"detector_step_ma_rel", TVID_DETECT_MA_REL, 0.5, 0.0},
                 {"detector_step_ma_sigma", TVID_DETECT_MA_SIGMA, 3.0, 0.0},
                 {"detector_step_cusum_sigma", TVID_DETECT_CUSUM_SIGMA, 0.5, 5.0}};
    for (uint32_t j = 0U; j < (sizeof kinds / sizeof kinds[0]); j++)
    {
        tvid_detect_config_t kc = pl.cfg.det[1];
        kc.kind = kinds[j].kind;
        kc.delta = (tvid_real_t)kinds[j].delta;
        kc.threshold = (tvid_real_t)kinds[j].threshold;
        kc.centre = (tvid_real_t)0.05; /* TICA_REL: a Kedot level */
        if (tvid_detector_init(&det, &kc) != TVID_OK)
        {
            status = 1;
        }
        cost_t q = {0UL, 0UL, 0UL, 0UL, 0UL};
        tvid_target_stack_paint();
        sp = tvid_target_sp();
        for (uint32_t pass = 0U; pass < 2U; pass++)
        {
            for (uint32_t i = 0U; i < RUN_N; i++)
            {
                tvid_detection_t o;
                const uint32_t t0 = tvid_target_ticks_now();
                tvid_detector_step(&det, kedot_trace[i], kedot_valid[i], &o);
                const uint32_t t1 = tvid_target_ticks_now();
                account(&q, tvid_target_ticks_elapsed(t0, t1), o.band_valid);
            }
        }
        report(kinds[j].name, &q, stack_depth(sp));
        if (tvid_detector_check(&det) != TVID_OK)
        {
            status = 1;
        }
    }
}

/* One timed pass of the recorded run through the pipeline configured by @p cfg, with the
 * forcing function @p ft per sample (NULL: tvid_pipeline_step), reported as @p name. */
static void measure_pipeline_with(const tvid_pipeline_config_t *cfg, const tvid_real_t *ft, const char *name)
{
    if (tvid_pipeline_init(&pl, cfg) != TVID_OK)
    {
        status = 1;
    }
    cost_t c = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    const uint32_t sp = tvid_target_sp();
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        tvid_pipeline_output_t o;
        const tvid_real_t e = sample(run_e_bits, i);
        const tvid_real_t u = sample(run_u_bits, i);
        uint32_t t0;
        uint32_t t1;
        if (ft != NULL) /* decided outside the timed call */
        {
            t0 = tvid_target_ticks_now();
            (void)tvid_pipeline_step_ft(&pl, e, u, ft[i], &o);
            t1 = tvid_target_ticks_now();
        }
        else
        {
            t0 = tvid_target_ticks_now();
            (void)tvid_pipeline_step(&pl, e, u, &o);
            t1 = tvid_target_ticks_now();
        }
        /* steady state: estimating, and with the innovation detector its statistic valid */
        tvid_innov_output_t io = {(tvid_real_t)0.0F, 0U, true, false, false, 0U, 0U};
        (void)tvid_pipeline_innov(&pl, &io); /* untouched without it */
        account(&c, tvid_target_ticks_elapsed(t0, t1), o.estimating && io.valid);
    }
    report(name, &c, stack_depth(sp));
    if (tvid_pipeline_check(&pl) != TVID_OK)
    {
        status = 1;
    }
}

/* The default pipeline with the paper's conventional covariance update (tvid_rls.h), same run. */
static void measure_pipeline_conventional(void)
{
    tvid_pipeline_config_t cfg;
    tvid_pipeline_config_default(&cfg);
    cfg.rls.form = TVID_RLS_FORM_CONVENTIONAL;
    measure_pipeline_with(&cfg, NULL, "pipeline_step_conventional");
}

/* The paper's pipeline with the uncertainty enabled (tvid_sigma.h), same run. */
static void measure_pipeline_sigma(void)
{
    tvid_pipeline_config_t cfg;
    tvid_pipeline_config_default(&cfg);
    cfg.sigma.enabled = true;
    measure_pipeline_with(&cfg, NULL, "pipeline_step_sigma");
}

/* The innovation detector's settings of measure_innov_with(): @p n_dirs directions, the
 * warm-ups shortened so that the 20 s run scores. */
static void innov_config(tvid_innov_config_t *ic, uint32_t n_dirs)
{
    tvid_innov_config_default(ic);
    ic->ref_warm = 100U;
    ic->v_warm = 200U;
    ic->n_dirs = n_dirs;
    for (uint32_t j = 0U; j < n_dirs; j++)
    {
        ic->dir[j][0] = (tvid_real_t)0.114F;
        ic->dir[j][1] = (tvid_real_t)-0.130F;
        ic->dir[j][2] = (tvid_real_t)(0.695F - (0.1F * (float)j));
        ic->dir[j][3] = (tvid_real_t)-0.698F;
    }
}

/* The pipeline with the innovation detector (one direction): the paper's bank beside it, and
 * the innovation detector alone with the retrieval on every 10th sample (tvid_pipeline.h). */
static void measure_pipeline_innov(void)
{
    tvid_pipeline_config_t cfg;
    tvid_pipeline_config_default(&cfg);
    cfg.innov_enabled = true;
    innov_config(&cfg.innov, 1U);
    measure_pipeline_with(&cfg, NULL, "pipeline_step_innov");
    cfg.n_detectors = 0U;
    cfg.retrieve_every = 10U;
    measure_pipeline_with(&cfg, NULL, "pipeline_step_innov_sparse");
}

static void node_emit(void *ctx, const tvid_can_frame_t *frames, size_t n)
{
    node_sink_t *s = ctx;
    s->frames += (unsigned long)n;
    if (n == TVID_NODE_BURST_LEN)
    {
        s->bursts++;
        s->flags = frames[4].data[7];
    }
}

static void measure_node(void)
{
    tvid_node_config_t cfg;
    tvid_node_config_default(&cfg);
    tvid_target_stack_paint();
    uint32_t sp = tvid_target_sp();
    if (tvid_node_init(&node, &cfg, node_emit, &node_sink) != TVID_OK)
    {
        status = 1;
    }
    const uint32_t init_stack = stack_depth(sp);
    cost_t ce = {0UL, 0UL, 0UL, 0UL, 0UL};
    cost_t cu = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    sp = tvid_target_sp();
    uint32_t sent = 0U;
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        tvid_can_frame_t fe;
        tvid_can_frame_t fu;
        float e = 0.0F;
        float u = 0.0F;
        (void)memcpy(&e, &run_e_bits[i], sizeof e);
        (void)memcpy(&u, &run_u_bits[i], sizeof u);
        if (!isfinite(e) || !isfinite(u))
        {
            continue; /* the run's NaN and Inf samples: a conforming plant cannot send them */
        }
        const uint8_t code = (uint8_t)(sent & 0xFFU);
        const uint64_t t_us = (uint64_t)sent * 10000U;
        sent++;
        (void)tvid_can_encode_float(&fe, cfg.id_base, TVID_CAN_MSG_E, cfg.plant_node, code, e);
        (void)tvid_can_encode_float(&fu, cfg.id_base, TVID_CAN_MSG_U, cfg.plant_node, code, u);
        const unsigned long bursts = node_sink.bursts;
        uint32_t t0 = tvid_target_ticks_now();
        tvid_node_rx(&node, &fe, t_us);
        uint32_t t1 = tvid_target_ticks_now();
        const uint32_t te = tvid_target_ticks_elapsed(t0, t1);
        t0 = tvid_target_ticks_now();
        tvid_node_rx(&node, &fu, t_us);
        t1 = tvid_target_ticks_now();
        const bool steady = (node_sink.flags & TVID_CAN_DET_ESTIMATING) != 0U;
        account(&ce, te, steady);
        account(&cu, tvid_target_ticks_elapsed(t0, t1), steady);
        if (node_sink.bursts != (bursts + 1UL))
        {
            status = 1; /* every pair must give exactly one burst at once */
        }
    }
    const uint32_t rx_stack = stack_depth(sp);
    report("node_rx_e", &ce, rx_stack);
    report("node_rx_u_burst", &cu, rx_stack);
    tvid_target_stack_paint();
    sp = tvid_target_sp();
    const uint32_t t0 = tvid_target_ticks_now();
    tvid_node_finish(&node);
    const uint32_t t1 = tvid_target_ticks_now();
    (void)printf("cost node_finish calls 1 instr_total %lu instr_max %lu steady_calls 0 steady_instr 0 stack %lu\n",
                 (unsigned long)(tvid_target_ticks_elapsed(t0, t1) * INSTR_PER_TICK),
                 (unsigned long)(tvid_target_ticks_elapsed(t0, t1) * INSTR_PER_TICK),
                 (unsigned long)stack_depth(sp));
    (void)printf("stack node_init %lu\n", (unsigned long)init_stack);
    const tvid_node_counters_t *c = tvid_node_counters(&node);
    (void)printf("node frames %lu samples %lu bursts %lu lost %lu\n", (unsigned long)c->frames,
                 (unsigned long)c->samples, node_sink.bursts, (unsigned long)c->lost);
    if ((c->lost != 0U) || (c->rejected != 0U) || (c->samples != (uint64_t)node_sink.bursts))
    {
        status = 1;
    }
}

/* The closed-loop IV (tvid_iv.h): one tvid_iv_step per sample beside an RLS-ARX giving the
 * fallback theta, then the whole pipeline step with TVID_ESTIMATOR_IV on the same samples. The recorded run has no forcing function, so a stand-in
 * of the same shape is made (a sum of sines, computed before the timed loop): the step is
 * straight-line code, its cost does not depend on the values (the rare auxiliary-loop restart
 * aside, counted in the max). */
static tvid_iv_t iv;
static tvid_real_t ft_stand_in[RUN_N];

static void measure_iv(void)
{
    tvid_iv_config_t ic;
    tvid_iv_config_default(&ic);
    tvid_rls_config_t rc;
    tvid_rls_config_default(&rc);
    if ((tvid_iv_init(&iv, &ic, &rc) != TVID_OK) || (tvid_rls_init(&rls, &rc) != TVID_OK))
    {
        status = 1;
    }
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        const float t = 0.01F * (float)i;
        ft_stand_in[i] = (tvid_real_t)((1.2F * sinf((0.23F * t) + 0.3F)) + (0.9F * sinf((0.61F * t) - 1.1F)) +
                                       (0.5F * sinf((1.7F * t) + 0.7F)) + (0.2F * sinf((4.1F * t) - 0.4F)));
    }
    cost_t c = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    const uint32_t sp = tvid_target_sp();
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        const tvid_real_t e = sample(run_e_bits, i);
        const tvid_real_t u = sample(run_u_bits, i);
        tvid_iv_output_t o;
        (void)tvid_rls_step(&rls, e, u);
        const uint32_t t0 = tvid_target_ticks_now();
        const tvid_status_t s = tvid_iv_step(&iv, e, u, ft_stand_in[i], rls.theta, &o);
        const uint32_t t1 = tvid_target_ticks_now();
        account(&c, tvid_target_ticks_elapsed(t0, t1), o.estimating);
        if (s == TVID_ERR_ARGUMENT) /* the run's deliberate NaN and out-of-range samples are rejected */
        {
            status = 1;
        }
    }
    report("iv_step", &c, stack_depth(sp));
    if (tvid_iv_check(&iv) != TVID_OK)
    {
        status = 1;
    }
    tvid_pipeline_config_t cfg;
    tvid_pipeline_config_default(&cfg);
    cfg.estimator = TVID_ESTIMATOR_IV;
    measure_pipeline_with(&cfg, ft_stand_in, "pipeline_step_iv");
    cfg.iv.boost_lambda = (tvid_real_t)0.98F; /* the tracking options (IV-T of docs/ESTIMATORS.md) */
    cfg.iv.hold = true;
    measure_pipeline_with(&cfg, ft_stand_in, "pipeline_step_iv_t");
}

/* The innovation detector (tvid_innov.h) on the same run: its reference RLS in the float
 * default's form and the scores, with one direction and with a bank of TVID_INNOV_DIRS_MAX. The
 * warm-ups are shortened so that the 20 s run scores (the defaults first score after 24 s);
 * steady state = the statistic valid, every part of the step running. */
static tvid_innov_t innov;

static void measure_innov_with(uint32_t n_dirs, const char *name)
{
    tvid_innov_config_t ic;
    innov_config(&ic, n_dirs);
    if (tvid_innov_init(&innov, &ic) != TVID_OK)
    {
        status = 1;
    }
    cost_t c = {0UL, 0UL, 0UL, 0UL, 0UL};
    tvid_target_stack_paint();
    const uint32_t sp = tvid_target_sp();
    for (uint32_t i = 0U; i < RUN_N; i++)
    {
        tvid_innov_output_t o;
        const tvid_real_t e = sample(run_e_bits, i);
        const tvid_real_t u = sample(run_u_bits, i);
        const uint32_t t0 = tvid_target_ticks_now();
        const tvid_status_t s = tvid_innov_step(&innov, e, u, &o);
        const uint32_t t1 = tvid_target_ticks_now();
        account(&c, tvid_target_ticks_elapsed(t0, t1), (s == TVID_OK) && o.valid);
    }
    report(name, &c, stack_depth(sp));
    if ((tvid_innov_check(&innov) != TVID_OK) || (c.est_calls == 0UL))
    {
        status = 1;
    }
}

int main(void)
{
    tvid_target_ticks_start();
    measure_calibration();
    measure_pipeline();
    measure_stages();
    measure_pipeline_conventional();
    measure_pipeline_sigma();
    measure_node();
    measure_iv();
    measure_innov_with(1U, "innov_step");
    measure_innov_with(TVID_INNOV_DIRS_MAX, "innov_step_bank");
    measure_pipeline_innov();
    (void)printf("size tvid_innov_t %lu\n", (unsigned long)sizeof(tvid_innov_t));
    (void)printf("size tvid_iv_t %lu\n", (unsigned long)sizeof(tvid_iv_t));
    (void)printf("size tvid_real_t %lu\n", (unsigned long)sizeof(tvid_real_t));
    (void)printf("size tvid_rls_t %lu\n", (unsigned long)sizeof(tvid_rls_t));
    (void)printf("size tvid_detector_t %lu\n", (unsigned long)sizeof(tvid_detector_t));
    (void)printf("size tvid_pipeline_config_t %lu\n", (unsigned long)sizeof(tvid_pipeline_config_t));
    (void)printf("size tvid_pipeline_t %lu\n", (unsigned long)sizeof(tvid_pipeline_t));
    (void)printf("size tvid_pipeline_output_t %lu\n", (unsigned long)sizeof(tvid_pipeline_output_t));
    (void)printf("size tvid_d2c_t %lu\n", (unsigned long)sizeof(tvid_d2c_t));
    (void)printf("size tvid_node_t %lu\n", (unsigned long)sizeof(tvid_node_t));
    (void)printf("config TVID_MA_LEN_MAX %lu TVID_DETECTORS_MAX %lu TVID_NK_MAX %lu\n",
                 (unsigned long)TVID_MA_LEN_MAX, (unsigned long)TVID_DETECTORS_MAX, (unsigned long)TVID_NK_MAX);
    tvid_rls_config_t rc;
    tvid_rls_config_default(&rc);
    (void)printf("config rls_form_default %lu\n", (unsigned long)((rc.form == TVID_RLS_FORM_UD) ? 1U : 0U));
    (void)printf("config TVID_INNOV_DIRS_MAX %lu\n", (unsigned long)TVID_INNOV_DIRS_MAX);
    (void)printf("samples %lu\n", (unsigned long)RUN_N);
    (void)printf("status %d\n", status);
    return status;
}
