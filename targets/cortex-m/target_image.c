/* SPDX-License-Identifier: MIT */
/*
 * target_image.c - the flash an application of the bias-free estimator costs, measured by
 * tools/target_cost.py from this image's map file. Never run. Linked with --gc-sections
 * against libtvid built with every TVID_WITH_ option at 0 (tvid_common.h), it carries what
 * such an application references: the pipeline with the IV (init, step with ft, reset,
 * flush) and every function of the CAN codec, each call's result kept so none is dropped.
 * The invariant self-check (tvid_pipeline_check) is left out: the bus node does not call it.
 */
#include <stdint.h>

#include "tvid/tvid.h"

extern uint32_t __stack_top;
void Reset_Handler(void);

static tvid_pipeline_t pl;
volatile tvid_can_frame_t bus_in;  /* stands in for the controller's receive register */
volatile tvid_can_frame_t bus_out; /* ... and its transmit register */
volatile uint32_t sink;

static void keep(uint32_t x)
{
    sink = sink + x;
}

static void transmit(const tvid_can_frame_t *f)
{
    bus_out = *f;
}

void Reset_Handler(void)
{
    tvid_pipeline_config_t cfg;
    tvid_pipeline_config_default(&cfg);
    cfg.estimator = TVID_ESTIMATOR_IV;
    float in[3] = {0.0f, 0.0f, 0.0f};
    uint8_t code = 0U;
    uint8_t last = 0U;
    if ((tvid_can_base_check(TVID_CAN_ID_BASE_DEFAULT) == TVID_CAN_OK) && (tvid_pipeline_init(&pl, &cfg) == TVID_OK))
    {
        for (;;)
        {
            const tvid_can_frame_t f = bus_in;
            tvid_can_msg_t msg = TVID_CAN_MSG_E;
            float v = 0.0f;
            tvid_can_detection_t d = {0};
            tvid_can_health_t h = {0};
            keep(tvid_can_id(TVID_CAN_ID_BASE_DEFAULT, TVID_CAN_MSG_KE));
            if ((tvid_can_classify(TVID_CAN_ID_BASE_DEFAULT, f.id, &msg) == TVID_CAN_OK) && tvid_can_msg_is_float(msg) &&
                (tvid_can_decode_float(&f, TVID_CAN_ID_BASE_DEFAULT, 1U, &msg, &code, &v) == TVID_CAN_OK))
            {
                in[(uint32_t)msg % 3U] = v;
                keep(tvid_can_code_delta(code, last));
                last = code;
            }
            keep((uint32_t)tvid_can_decode_detection(&f, TVID_CAN_ID_BASE_DEFAULT, 1U, &code, &d));
            keep((uint32_t)tvid_can_decode_health(&f, TVID_CAN_ID_BASE_DEFAULT, 1U, &code, &h));
            keep((uint32_t)*tvid_can_status_name(TVID_CAN_ERR_ID));
            tvid_pipeline_output_t o;
            if (tvid_pipeline_step_ft(&pl, in[0], in[1], in[2], &o) != TVID_OK)
            {
                tvid_pipeline_flush(&pl);
            }
            if (o.params.valid != 0U)
            {
                tvid_can_frame_t t;
                (void)tvid_can_encode_float(&t, TVID_CAN_ID_BASE_DEFAULT, TVID_CAN_MSG_KE, 1U, code, (float)o.params.ke);
                transmit(&t);
                tvid_can_put_f32(t.data, tvid_can_get_f32(f.data));
                transmit(&t);
            }
            d.raw = o.det[0].raw ? 1U : 0U;
            tvid_can_frame_t t;
            (void)tvid_can_encode_detection(&t, TVID_CAN_ID_BASE_DEFAULT, 1U, code, &d);
            transmit(&t);
            (void)tvid_can_encode_health(&t, TVID_CAN_ID_BASE_DEFAULT, 1U, code, &h);
            transmit(&t);
            if (sink == 0xFFFFFFFFU)
            {
                tvid_pipeline_reset(&pl);
            }
        }
    }
    for (;;)
    {
        __asm volatile("wfi");
    }
}

__attribute__((section(".isr_vector"), used)) static void (*const image_vectors[2])(void) = {
    (void (*)(void))(&__stack_top), Reset_Handler};
