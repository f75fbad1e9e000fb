/* SPDX-License-Identifier: MIT */
/*
 * Minimal Cortex-M3/M4F runtime for the libtvid target images (qemu mps2-an385 / mps2-an386).
 *
 * - The vector table is placed at 0x0 (.isr_vector, see mps2.ld): initial SP, reset handler,
 *   fault handlers.
 * - Reset: enable the FPU when the image is built for one, copy .data, zero .bss, paint the
 *   stack (for the high-water measurement of tvid_target_stack_lowest()), open the semihosting
 *   handles, run the C constructors and exit(main()). newlib's rdimon reports the exit status
 *   to qemu through semihosting, so the image's status is qemu's exit code.
 * - Every fault prints its name and the stacked PC over semihosting and exits with status
 *   128 + exception number (a fault would otherwise spin forever under qemu).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "tvid_target.h"

extern uint32_t __data_load;
extern uint32_t __data_start;
extern uint32_t __data_end;
extern uint32_t __bss_start;
extern uint32_t __bss_end;
extern uint32_t __stack_limit;
extern uint32_t __stack_top;

extern int main(void);
extern void initialise_monitor_handles(void);
extern void __libc_init_array(void);

void Reset_Handler(void);
void tvid_target_fault(uint32_t number, const uint32_t *frame);
void Default_Handler(void);

/* -nostartfiles drops crti/crtn: __libc_init_array calls _init, exit calls _fini. */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

#define STACK_PAINT 0xA5A5A5A5UL
#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88UL)
#define SCB_CFSR (*(volatile uint32_t *)0xE000ED28UL)
#define SCB_SHCSR (*(volatile uint32_t *)0xE000ED24UL)
#define SCB_CCR (*(volatile uint32_t *)0xE000ED14UL)

__attribute__((noreturn, used)) void Reset_Handler(void)
{
#if defined(__ARM_FP)
    SCB_CPACR |= (0xFUL << 20); /* CP10 and CP11: full access */
    __asm volatile("dsb\n\tisb" ::: "memory");
#endif
    /* Usage, bus and memory-management faults get their own handlers; divide by zero traps. */
    SCB_SHCSR |= (7UL << 16);
    SCB_CCR |= (1UL << 4);
    const uint32_t *src = &__data_load;
    for (uint32_t *dst = &__data_start; dst < &__data_end; dst++)
    {
        *dst = *src++;
    }
    for (uint32_t *dst = &__bss_start; dst < &__bss_end; dst++)
    {
        *dst = 0U;
    }
    tvid_target_stack_paint();
    initialise_monitor_handles();
    __libc_init_array();
    exit(main());
}

/* Paint the stack from its limit up to the caller's stack pointer, so that
 * tvid_target_stack_lowest() finds the deepest word written since. Naked: no frame of its own,
 * so the figure has no offset. */
__attribute__((naked, noinline)) void tvid_target_stack_paint(void)
{
    __asm volatile("ldr r0, =__stack_limit\n\t"
                   "ldr r1, =0xA5A5A5A5\n\t"
                   "mov r2, sp\n"
                   "1:\n\t"
                   "cmp r0, r2\n\t"
                   "bhs 2f\n\t"
                   "str r1, [r0], #4\n\t"
                   "b 1b\n"
                   "2:\n\t"
                   "bx lr\n\t"
                   ".ltorg\n");
}

uint32_t tvid_target_stack_lowest(void)
{
    const uint32_t *p = &__stack_limit;
    while ((p < &__stack_top) && (*p == STACK_PAINT))
    {
        p++;
    }
    return (uint32_t)(uintptr_t)p;
}

uint32_t tvid_target_sp(void)
{
    uint32_t sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

static const char *const fault_names[16] = {"", "Reset", "NMI", "HardFault", "MemManage", "BusFault",
                                             "UsageFault", "", "", "", "", "SVCall", "DebugMonitor", "",
                                             "PendSV", "SysTick"};

__attribute__((used)) void tvid_target_fault(uint32_t number, const uint32_t *frame)
{
    const uint32_t n = number & 0x1FFU;
    (void)printf("\n*** %s (exception %lu) at pc 0x%08lx, lr 0x%08lx, CFSR 0x%08lx\n",
                 (n < 16U) ? fault_names[n] : "IRQ", (unsigned long)n, (unsigned long)frame[6],
                 (unsigned long)frame[5], (unsigned long)SCB_CFSR);
    exit((int)(128U + ((n < 100U) ? n : 100U)));
}

/* Every exception: hand the exception number (IPSR) and the stacked frame to the C handler. */
__attribute__((naked)) void Default_Handler(void)
{
    __asm volatile("tst lr, #4\n\t"
                   "ite eq\n\t"
                   "mrseq r1, msp\n\t"
                   "mrsne r1, psp\n\t"
                   "mrs r0, ipsr\n\t"
                   "b tvid_target_fault\n");
}

/* 16 system exceptions + 32 external interrupts (mps2 has fewer; unused ones fault). */
__attribute__((section(".isr_vector"), used)) void (*const tvid_vectors[48])(void) = {
    (void (*)(void))(&__stack_top),
    Reset_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, /* NMI..Usage */
    0, 0, 0, 0,
    Default_Handler, Default_Handler, 0, Default_Handler, Default_Handler, /* SVC..SysTick */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler};
