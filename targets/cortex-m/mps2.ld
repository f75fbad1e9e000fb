/* SPDX-License-Identifier: MIT */
/* ARM MPS2 AN385 (Cortex-M3) / AN386 (Cortex-M4) as qemu models them: ZBT SSRAM1 at 0x0 (code,
 * the vector table at 0x0), SSRAM2/3 at 0x20000000 (data, heap, stack). */
ENTRY(Reset_Handler)

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = DEFINED(__stack_size__) ? __stack_size__ : 0x40000; /* the C tests keep instances on the stack */

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > CODE
    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init)) KEEP(*(.fini))
        . = ALIGN(4);
        __preinit_array_start = .; KEEP(*(.preinit_array)) __preinit_array_end = .;
        __init_array_start = .; KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array)) __init_array_end = .;
        __fini_array_start = .; KEEP(*(SORT(.fini_array.*))) KEEP(*(.fini_array)) __fini_array_end = .;
    } > CODE
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
    .ARM.exidx : { __exidx_start = .; *(.ARM.exidx* .gnu.linkonce.armexidx.*) __exidx_end = .; } > CODE
    . = ALIGN(4);
    __data_load = .;
    .data : AT(__data_load)
    {
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > RAM
    .bss (NOLOAD) :
    {
        __bss_start = .;
        *(.bss .bss.*) *(COMMON)
        . = ALIGN(4);
        __bss_end = .;
    } > RAM
    .heap (NOLOAD) :
    {
        . = ALIGN(8);
        end = .; __end__ = .; /* newlib's sbrk starts here */
    } > RAM
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
    __stack_limit = __stack_top - STACK_SIZE;
    __HeapLimit = __stack_limit;
    ASSERT(__bss_end <= __stack_limit, "RAM overflow: data + bss reach into the stack")
}
