/*
 * stm32f405.ld - memory layout of the STM32F405xG (RM0090 §2.3 Table 1, §3.3 Table 5).
 *
 *   FLASH  0x08000000  1 MB    code, constants, .data load image
 *   SRAM   0x20000000  128 KB  SRAM1 112 KB + SRAM2 16 KB, contiguous: .data, .bss (DMA-capable)
 *   CCM    0x10000000  64 KB   core-coupled data RAM (no DMA, no code): the main stack and
 *                              .ccm_bss for CPU-only state
 *
 * The main stack is PCW_STACK_SIZE bytes at the bottom of CCM, growing down towards
 * 0x10000000: an overflow leaves CCM (the addresses below are reserved) and raises a bus
 * fault instead of corrupting data.
 * The budget is checked by `make firmware` (tools/stack_report.py against PCW_STACK_SIZE).
 * There is no heap: no .heap section and no _end/end symbol for _sbrk, so a malloc that sneaks in
 * fails to link; `make firmware` also checks the symbol table.
 */
ENTRY(Reset_Handler)

PCW_STACK_SIZE = 8K;

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    SRAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
    CCM   (rw)  : ORIGIN = 0x10000000, LENGTH = 64K
}

SECTIONS
{
    .isr_vector ORIGIN(FLASH) :
    {
        KEEP(*(.isr_vector))
    } > FLASH

    .text :
    {
        . = ALIGN(4);
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init))
        KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > FLASH

    /* The stack first in CCM, growing down towards 0x10000000 (see above). */
    .stack (NOLOAD) :
    {
        . = ALIGN(8);
        _sstack = .;
        . = . + PCW_STACK_SIZE;
        . = ALIGN(8);
        _estack = .;
    } > CCM

    .ccm_bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sccm_bss = .;
        *(.ccm_bss .ccm_bss.*)
        . = ALIGN(4);
        _eccm_bss = .;
    } > CCM

    .data :
    {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > SRAM AT > FLASH
    _sidata = LOADADDR(.data);

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > SRAM

    /DISCARD/ :
    {
        *(.ARM.attributes.discarded)
    }
}
