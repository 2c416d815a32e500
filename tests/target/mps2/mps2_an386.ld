/*
 * mps2_an386.ld - QEMU's mps2-an386 (Arm MPS2 with the AN386 Cortex-M4 image) for the target tests.
 * QEMU maps 4 MB of SSRAM at 0x00000000 (used as "flash": code, constants, the .data image) and
 * 4 MB at 0x20000000 (data, bss, stack). The QEMU loader writes ELF segments at their load
 * addresses, so .data is copied by the startup code exactly as on the board.
 */
ENTRY(Reset_Handler)

TGT_STACK_SIZE = 64K;

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

SECTIONS
{
    .isr_vector ORIGIN(FLASH) : { KEEP(*(.isr_vector)) } > FLASH
    .text : { *(.text .text.*) *(.rodata .rodata.*) . = ALIGN(4); } > FLASH
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH
    .data : { . = ALIGN(4); _sdata = .; *(.data .data.*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
    _sidata = LOADADDR(.data);
    .bss (NOLOAD) : { . = ALIGN(4); _sbss = .; *(.bss .bss.*) *(COMMON) . = ALIGN(4); _ebss = .; } > RAM
    .stack (NOLOAD) : { . = ALIGN(8); _sstack = .; . = . + TGT_STACK_SIZE; _estack = .; } > RAM
}
