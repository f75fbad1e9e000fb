/* SPDX-License-Identifier: MIT */
/*
 * target_size.c - the flash and RAM that linking libtvid costs, measured by tools/target_cost.py
 * from this image's map file. Never run: a bare vector table and an idle loop, no semihosting,
 * no printf; libtvid is linked whole (--whole-archive, no --gc-sections), so every libc, libm and
 * libgcc member in the map is there because some libtvid function needs it.
 */
#include <stdint.h>

extern uint32_t __stack_top;
void Reset_Handler(void);

void Reset_Handler(void)
{
    for (;;)
    {
        __asm volatile("wfi");
    }
}

__attribute__((section(".isr_vector"), used)) static void (*const size_vectors[2])(void) = {
    (void (*)(void))(&__stack_top), Reset_Handler};
