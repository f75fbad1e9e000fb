/* SPDX-License-Identifier: MIT */
/* SysTick as a cycle counter. Under qemu -icount shift=0 each instruction advances virtual time
 * by 1 ns, and SysTick counts the 25 MHz processor clock of the mps2 boards, so one tick is
 * exactly 40 instructions and the count is deterministic (DWT CYCCNT reads 0 under qemu). */
#include "tvid_target.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010UL)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014UL)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018UL)

void tvid_target_ticks_start(void)
{
    SYST_CSR = 0U;
    SYST_RVR = 0x00FFFFFFUL;
    SYST_CVR = 0U;
    SYST_CSR = 5U; /* enable, processor clock, no interrupt */
}

uint32_t tvid_target_ticks_now(void)
{
    return SYST_CVR & 0x00FFFFFFUL;
}

uint32_t tvid_target_ticks_elapsed(uint32_t start, uint32_t end)
{
    return (start - end) & 0x00FFFFFFUL;
}
