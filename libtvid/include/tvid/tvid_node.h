/* SPDX-License-Identifier: MIT */
/**
 * @file tvid_node.h
 * @brief The adaptive support computer's bus node: the receive policy of
 * protocol/README.md -> the libtvid pipeline -> one output burst per sample.
 *
 * The node is the only part of libtvid that handles untrusted bus frames. For
 * each frame it is given (tvid_node_rx()) it
 * - ignores what is not an e/u identifier (foreign; with cfg.ft also ft is
 *   an input identifier), rejects what the codec rejects (remote, length, data
 *   type, service code, node-id, NaN/Inf);
 * - pairs the e and u frames of a sample by message code (and the ft frame,
 *   with cfg.ft: a sample is complete with all three), in any order and
 *   interleaved with other samples, keeps the first of duplicates, counts
 *   frames of processed or given-up samples as duplicate / late;
 * - processes samples in code order, waiting up to the reorder window for a
 *   missing one, then gives it up as lost; bridges up to max_hold lost samples
 *   by holding the last accepted (e, u) (and ft), pauses (flushes) the estimator after
 *   a longer gap; restarts the sequence after a silence longer than the gap
 *   timeout or after TVID_NODE_PAST_RESYNC consecutive frames in the past;
 * - runs tvid_pipeline_step() (tvid_pipeline_step_ft() with cfg.ft) on the
 *   received float32 values converted to tvid_real_t and encodes one burst of TVID_NODE_BURST_LEN frames (Ke,
 *   Kedot, zeta_nm, omega_nm, detection, health; tvid_can.h; with the pipeline's uncertainty
 *   enabled also the four sigma frames, before detection, and the Converging flag; with its
 *   innovation detector enabled also the innovation statistic and the verdict frame, after the
 *   sigmas and before detection: tvid_node_burst_len() frames) per processed sample, plus an
 *   extra health frame whenever a carried counter has advanced by TVID_NODE_HEALTH_GUARD since
 *   the last one.
 *
 * With no loss the pipeline sees exactly the received samples: the outputs are
 * bit-identical to tvid_pipeline_step() on the same inputs. With cfg.ft false
 * (the default) PlantFt frames are foreign traffic and the node behaves exactly
 * as a node that does not know them.
 *
 * No OS calls, no heap, no global state: time comes with every frame, output
 * goes through a callback, the instance is caller-owned. Not reentrant per
 * instance (the callback must not call back into the same instance); any
 * number of instances may coexist. Tested by tests/c/test_node.c. Optional, with
 * the codec it needs: absent from a libtvid configured with -DTVID_CAN=OFF (tvid_can.h).
 */
#ifndef TVID_NODE_H
#define TVID_NODE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "tvid_can.h"
#include "tvid_common.h"
#include "tvid_pipeline.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Frames in one output burst: Ke, Kedot, zeta_nm, omega_nm, detection, health. */
#define TVID_NODE_BURST_LEN 6U
/** Frames in one output burst with the uncertainty enabled (cfg.pipeline.sigma.enabled): Ke,
 * Kedot, zeta_nm, omega_nm, their four sigmas, detection, health. */
#define TVID_NODE_BURST_SIGMA_LEN 10U
/** Frames in one output burst with the innovation detector enabled (cfg.pipeline.innov_enabled)
 * and the uncertainty off: Ke, Kedot, zeta_nm, omega_nm, innovation, verdict, detection, health. */
#define TVID_NODE_BURST_INNOV_LEN 8U
/** Frames in the longest burst, both enabled: the four parameters, their four sigmas,
 * innovation, verdict, detection, health (the instance's burst buffer). */
#define TVID_NODE_BURST_MAX 12U
/** Largest reorder window and hold limit accepted by tvid_node_init(). */
#define TVID_NODE_REORDER_MAX 16U
#define TVID_NODE_HOLD_MAX 100U
/** Consecutive frames in the past that make the sequence restart. */
#define TVID_NODE_PAST_RESYNC 8U
/** A health frame is sent as soon as any carried counter has advanced this much. */
#define TVID_NODE_HEALTH_GUARD 128U

/** Application settings. tvid_node_config_default() gives the protocol defaults. */
typedef struct
{
    uint32_t id_base;     /**< identifier base (200); id_base + TVID_CAN_ID_SPAN (21) <= 0x7FF */
    uint8_t plant_node;   /**< node-id e/u frames must carry (10) */
    uint8_t node_id;      /**< node-id of our output frames (20) */
    uint32_t reorder;     /**< reorder window R in samples, 0..TVID_NODE_REORDER_MAX (0) */
    uint32_t max_hold;    /**< lost samples bridged by hold, 0..TVID_NODE_HOLD_MAX (2) */
    uint64_t gap_timeout_us; /**< silence that forces a resync, microseconds; 0 = off (1 s) */
    bool ft;              /**< expect PlantFt: a sample needs e, u and ft; ft reaches the
                               pipeline through tvid_pipeline_step_ft() (false) */
    tvid_pipeline_config_t pipeline; /**< tvid_pipeline_config_default() */
} tvid_node_config_t;

/** Exact counters since tvid_node_init(). */
typedef struct
{
    uint64_t frames;         /**< frames given to tvid_node_rx() */
    uint64_t foreign;        /**< not an input identifier (e, u; ft with cfg.ft): ignored */
    uint64_t rejected;       /**< input frames rejected by the codec (sum of the reasons below) */
    uint64_t rej_rtr;        /**< remote frame */
    uint64_t rej_length;     /**< length other than 8 */
    uint64_t rej_data_type;  /**< data type other than FLOAT */
    uint64_t rej_service;    /**< service code other than 0 */
    uint64_t rej_node;       /**< node-id other than plant_node */
    uint64_t rej_nonfinite;  /**< NaN or infinite value */
    uint64_t duplicate;      /**< second e, u (or ft) of a sample, or a frame of a processed sample */
    uint64_t late;           /**< frame of a sample already given up as lost */
    uint64_t samples;        /**< samples processed (one output burst each) */
    uint64_t lost;           /**< samples given up (never completed) */
    uint64_t bridged;        /**< lost samples bridged by hold */
    uint64_t gaps;           /**< estimator flushes (gap longer than max_hold, or resync) */
    uint64_t resyncs;        /**< sequence restarts (timeout or TVID_NODE_PAST_RESYNC past frames) */
    uint64_t input_rejected; /**< samples the estimator rejected (beyond its input limit) */
    uint64_t bursts;         /**< output bursts emitted */
    uint64_t health_extra;   /**< extra health frames sent by the counter guard */
} tvid_node_counters_t;

/**
 * Output sink: called with one burst per processed sample -- TVID_NODE_BURST_LEN frames, ids
 * ascending; with cfg.pipeline.sigma.enabled TVID_NODE_BURST_SIGMA_LEN frames: the four
 * parameters, their four sigmas (ids base + 16..19), detection, health; with
 * cfg.pipeline.innov_enabled two more before detection: the innovation statistic (base + 20) and
 * the verdict (base + 21); so health ends every burst, of tvid_node_burst_len() frames -- or with
 * a single health frame from the counter guard.
 * The frames are valid only during the call.
 */
typedef void (*tvid_node_emit_fn)(void *ctx, const tvid_can_frame_t *frames, size_t n);

/** Node instance; treat as opaque. Caller-owned (static storage: it is large). Memory:
 * sizeof(tvid_node_t) = a tvid_pipeline_t (mostly its TVID_DETECTORS_MAX x TVID_MA_LEN_MAX
 * reals of MA windows) + 3 x 256 floats and 256 bytes of slots + TVID_NODE_BURST_MAX
 * frames + a tvid_pipeline_output_t + counters; the float build's size on the Cortex-M4F:
 * ASSURANCE.md, the cost table. */
typedef struct
{
    tvid_node_config_t cfg;
    tvid_node_counters_t cnt;
    tvid_node_emit_fn emit;
    void *emit_ctx;
    float e[256];           /**< received values per message code */
    float u[256];
    float ft[256];          /**< (only with cfg.ft) */
    uint8_t slot[256];      /**< slot bits (tvid_node.c) per message code */
    bool synced;            /**< expect is meaningful */
    bool flush_pending;     /**< the next processed sample starts after a gap */
    uint8_t expect;         /**< code of the next sample to process */
    uint8_t last_code;      /**< code of the last processed sample */
    uint8_t last_state;     /**< tvid_can_state_t after the last processed sample */
    uint32_t past_run;      /**< consecutive frames in the past */
    uint32_t lost_run;      /**< lost samples since the last processed sample */
    uint32_t refill;        /**< accepted samples still needed after a flush (stale while > 0) */
    uint64_t t_last;        /**< timestamp of the last accepted input frame [us] */
    bool have_time;
    bool have_hold;         /**< hold_e/hold_u (hold_ft) hold the last accepted sample */
    float hold_e;
    float hold_u;
    float hold_ft;
    uint64_t health_ref[3]; /**< rejected, lost, duplicate+late at the last health frame */
    /* Scratch of the sample being processed, kept here rather than on the stack (it keeps the
     * deepest call chain of tvid_node_rx() within the library's 512 B stack budget). */
    tvid_pipeline_output_t out;                  /**< pipeline output of that sample */
    tvid_can_frame_t burst[TVID_NODE_BURST_MAX]; /**< the frames given to emit */
    tvid_innov_output_t innov_out; /**< the innovation detector's output, read for a burst (not on the stack) */
    /* Last: the pipeline (its MA windows) is far larger than the 4 kB reach of the Cortex-M's
     * load/store offsets, and what followed it would sit beyond (every access to the slots an
     * address computation). */
    tvid_pipeline_t pl;
} tvid_node_t;

/** @brief Fill @p cfg with the defaults listed in tvid_node_config_t (the unused detector
 * fields zeroed). A null @p cfg is ignored. Cannot fail. Cost O(TVID_DETECTORS_MAX). */
void tvid_node_config_default(tvid_node_config_t *cfg);

/**
 * @brief Frames in one output burst of a node configured with @p cfg: TVID_NODE_BURST_LEN, plus
 * 4 with cfg->pipeline.sigma.enabled, plus 2 with cfg->pipeline.innov_enabled (at most
 * TVID_NODE_BURST_MAX); 0 for a null @p cfg. The configuration is not validated. Cost O(1).
 */
size_t tvid_node_burst_len(const tvid_node_config_t *cfg);

/**
 * @brief Validate @p cfg and start the application.
 * @return TVID_OK; TVID_ERR_ARGUMENT for a null @p node / @p cfg / @p emit, a bad
 *         id_base, reorder or max_hold out of range, or a pipeline configuration
 *         tvid_pipeline_init() refuses. On failure @p node is untouched.
 * @p emit is called only from within tvid_node_rx() and tvid_node_finish(), with
 * @p emit_ctx as its first argument. May be called again to restart an instance.
 * Cost O(TVID_NK_MAX + TVID_DETECTORS_MAX * TVID_MA_LEN_MAX + 256). Memory:
 * sizeof(tvid_node_t), caller-owned; no stack beyond tvid_pipeline_init().
 */
tvid_status_t tvid_node_init(tvid_node_t *node, const tvid_node_config_t *cfg, tvid_node_emit_fn emit, void *emit_ctx);

/**
 * @brief Take one received frame with its receive time @p t_us (microseconds,
 * any epoch, non-decreasing; a step backwards is taken as no time elapsed).
 * Emits zero or more bursts (more than one only with a reorder window) and at
 * most one extra health frame, all before returning. Cannot fail: every frame
 * is accounted for in exactly one of foreign, rejected, duplicate, late, or
 * stored for its sample (fuzz/fuzz_node.c checks it on arbitrary sequences);
 * a sample the estimator rejects (beyond its input limit) still gets its
 * burst, flagged InputRejected. A null @p node or @p frame is ignored (nothing
 * counted). @p node must have been initialised by tvid_node_init().
 * Cost: O(1) per frame plus one tvid_pipeline_step per processed or bridged
 * sample; a code jump gives up at most 127 samples (O(127)); a resync clears
 * the 256 slots. On the Cortex-M4F (float, paper configuration) see
 * ASSURANCE.md for the instructions per frame pair and per burst. Memory: the
 * burst and the pipeline output live in the instance; the stack holds at most
 * one health frame besides tvid_pipeline_step()'s own (the deepest chain on the
 * Cortex-M4F: ASSURANCE.md), plus whatever @p emit uses.
 */
void tvid_node_rx(tvid_node_t *node, const tvid_can_frame_t *frame, uint64_t t_us);

/**
 * @brief End of input or stop: resolve the samples still waiting in the reorder
 * window. The complete samples pending behind a missing one are processed in
 * message-code order (one burst each, emitted before returning, with the
 * bridging / gap policy of tvid_node_rx()); every incomplete sample before the
 * last of them is given up and counted as lost. Incomplete samples after the
 * last complete one (a trailing half sample) stay pending and are not counted,
 * as with a reorder window of 0, where nothing complete is ever pending and this
 * call emits nothing and changes nothing (beyond an extra health frame of the
 * counter guard, which cannot be due there). Call it once at the end of a
 * stream; it is idempotent (a second call finds nothing complete pending and
 * does nothing), and tvid_node_rx() may still be called afterwards (frames of
 * the samples it gave up then count as late). A null @p node is ignored.
 * Cost: one tvid_pipeline_step per processed or bridged sample (at most
 * reorder of each) plus a scan of 128 codes. Memory: as tvid_node_rx().
 */
void tvid_node_finish(tvid_node_t *node);

/** @brief The counters (valid as long as @p node; updated in place), or NULL for a null
 * @p node. Cost O(1). */
const tvid_node_counters_t *tvid_node_counters(const tvid_node_t *node);

/** @brief true while the estimator is paused after a gap (outputs flagged Stale); false for
 * a null @p node. Cost O(1). */
bool tvid_node_stale(const tvid_node_t *node);

#ifdef __cplusplus
}
#endif

#endif /* TVID_NODE_H */
