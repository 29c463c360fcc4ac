/* QEMU mps2-an386 (Cortex-M4F): code and constants in SSRAM1 at 0, data in
 * SSRAM2 at 0x20000000. RAM: .data, .bss, the newlib heap (up to the stack
 * guard), then the test's stack (PSP) with an 8 KB MPU no-access guard below
 * it, and on top the exception handlers' own stack (MSP), so a fault from a
 * stack overflow can still be reported. An overflow is caught when it writes
 * into the guard: a single frame larger than the guard could jump it. */
MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(Reset_Handler)

STACK_BYTES = 64K;          /* thread stack the tests run on */
HANDLER_STACK_BYTES = 8K;   /* also keeps the guard aligned to its size */
GUARD_BYTES = 8K;           /* an MPU region: a power of two, aligned to its size */

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
        __preinit_array_start = .; KEEP(*(.preinit_array)) __preinit_array_end = .;
        __init_array_start = .; KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array)) __init_array_end = .;
        __fini_array_start = .; KEEP(*(SORT(.fini_array.*))) KEEP(*(.fini_array)) __fini_array_end = .;
    } > CODE
    .ARM.exidx : { *(.ARM.exidx*) } > CODE

    .data : { __data_start = .; *(.data*) . = ALIGN(4); __data_end = .; } > RAM AT > CODE
    __data_load = LOADADDR(.data);
    .bss (NOLOAD) : { __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(4); __bss_end__ = .; } > RAM
    end = .;                /* newlib's heap starts here and grows up to the stack pointer */

    .stack (NOLOAD) : {
        . = ORIGIN(RAM) + LENGTH(RAM) - STACK_BYTES - HANDLER_STACK_BYTES - GUARD_BYTES;
        __stack_guard = .;  . += GUARD_BYTES;
        __stack_bottom = .; . += STACK_BYTES;          __stack_top = .;
        . += HANDLER_STACK_BYTES;                      __handler_stack_top = .;
    } > RAM
    ASSERT((__stack_guard & (GUARD_BYTES - 1)) == 0, "stack guard must be aligned to its size (MPU region)")
}
