/* SPDX-License-Identifier: MIT */
/* Services of the target runtime (startup.c, systick.c) to the target images. */
#ifndef TVID_TARGET_H
#define TVID_TARGET_H

#include <stdint.h>

/** Paint the unused stack below the caller with a pattern (call before a measured function). */
void tvid_target_stack_paint(void);
/** Address of the deepest stack word written since the last paint. */
uint32_t tvid_target_stack_lowest(void);
/** The current stack pointer (of the caller, to within the call's own frame). */
uint32_t tvid_target_sp(void);

/** Start SysTick free-running on the processor clock (24-bit, reload 0xFFFFFF). */
void tvid_target_ticks_start(void);
/** Current SysTick value (counts down). */
uint32_t tvid_target_ticks_now(void);
/** Elapsed ticks from @p start to @p end (< 2^24, one wrap at most). */
uint32_t tvid_target_ticks_elapsed(uint32_t start, uint32_t end);

#endif
