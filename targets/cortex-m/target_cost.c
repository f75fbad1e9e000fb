/* SPDX-License-Identifier: MIT */
/*
 * target_cost.c - what one pipeline step costs on the core: run by tools/target_cost.py under
 * qemu -icount shift=0, where SysTick counts exactly one tick per 40 instructions.
 *
 * The recorded run (recorded_run.h) is fed through the paper's configuration
 * (tvid_pipeline_config_default: RLS-ARX nk 28 from 3 s, MA detectors on Ke and Kedot,
 * n_s 1500), each call timed on its own; the same samples then through each stage alone
 * (tvid_rls_step, tvid_d2c, tvid_detector_step) for the breakdown. Stack: the unused stack
 * is painted before each measured loop and the deepest overwritten word found after it.
 * Output: "key value" lines (tools/target_cost.py parses them). Exit 0, or 1 when a call
 * failed its contract.
 */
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
}

int main(void)
{
    tvid_target_ticks_start();
    measure_calibration();
    measure_pipeline();
    measure_stages();
    (void)printf("size tvid_real_t %lu\n", (unsigned long)sizeof(tvid_real_t));
    (void)printf("size tvid_rls_t %lu\n", (unsigned long)sizeof(tvid_rls_t));
    (void)printf("size tvid_detector_t %lu\n", (unsigned long)sizeof(tvid_detector_t));
    (void)printf("size tvid_pipeline_config_t %lu\n", (unsigned long)sizeof(tvid_pipeline_config_t));
    (void)printf("size tvid_pipeline_t %lu\n", (unsigned long)sizeof(tvid_pipeline_t));
    (void)printf("size tvid_pipeline_output_t %lu\n", (unsigned long)sizeof(tvid_pipeline_output_t));
    (void)printf("size tvid_d2c_t %lu\n", (unsigned long)sizeof(tvid_d2c_t));
    (void)printf("config TVID_MA_LEN_MAX %lu TVID_DETECTORS_MAX %lu TVID_NK_MAX %lu\n",
                 (unsigned long)TVID_MA_LEN_MAX, (unsigned long)TVID_DETECTORS_MAX, (unsigned long)TVID_NK_MAX);
    (void)printf("samples %lu\n", (unsigned long)RUN_N);
    (void)printf("status %d\n", status);
    return status;
}
