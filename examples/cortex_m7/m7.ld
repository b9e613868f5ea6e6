/* m7.ld -- memory of the Cortex-M7 example firmware.
 *
 * The regions have the sizes of an STM32H743 (2 MB flash at 0x08000000, DTCM 128 KB at 0x20000000,
 * AXI SRAM 512 KB at 0x24000000), so a link that fits here fits that part; their addresses are those of
 * the RAMs qemu's mps2-an500 (the Cortex-M7 board of qemu-system-arm 7.2) really has, so that it runs:
 *   0x00000000 ZBT SSRAM1, 4 MB         -> CODE: vectors, code, read-only data, the embedded states
 *   0x20000000 ZBT SSRAM2&3, 4 MB       -> DTCM (its first 128 KB): stack, .data, .bss
 *                                          AXISRAM (the next 512 KB): the tick's work buffer
 * (and 16 MB PSRAM at 0x60000000, unused). On an H7 move CODE to 0x08000000 and AXISRAM to 0x24000000;
 * the vector table then sits at the boot address 0x08000000 (qemu's M-profile reset reads it at 0).
 *
 * The work buffer: in DTCM when it fits there beside the stack, .data and .bss (zero wait states, and
 * no cache between the CPU and it), else in AXI SRAM (through the M7's data cache on the real part).
 * main.c chooses the section from TOWR_ISIR_WBC_WORK_BYTES; today's tick work (about 140 KB) is larger
 * than the whole DTCM, so it goes to AXI SRAM. Either way the linker stops if a region overflows. */
MEMORY
{
    CODE    (rx)  : ORIGIN = 0x00000000, LENGTH = 2M
    DTCM    (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
    AXISRAM (rwx) : ORIGIN = 0x20020000, LENGTH = 512K
}

ENTRY(fw_reset)

/* The deepest tick measured is a few KB (the firmware prints its high-water mark); 16 KB leaves room. */
STACK_SIZE = 16K;

SECTIONS
{
    .vectors : {
        KEEP(*(.vectors))
    } > CODE

    .text : {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(8);
    } > CODE

    .ARM.exidx : {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > CODE

    /* The stack at the bottom of DTCM: an overflow runs off the start of the RAM (a fault on the real
     * part) instead of over .data and .bss. */
    .stack (NOLOAD) : {
        . = ALIGN(8);
        __stack_bottom = .;
        . += STACK_SIZE;
        __stack_top = .;
    } > DTCM

    .data : {
        . = ALIGN(4);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end = .;
    } > DTCM AT > CODE
    __data_load = LOADADDR(.data);

    .bss (NOLOAD) : {
        . = ALIGN(4);
        __bss_start = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(8);
        __bss_end = .;
    } > DTCM

    /* The work buffer: not zeroed by the reset handler (main zeroes it before the first tick). */
    .dtcm_work (NOLOAD) : {
        . = ALIGN(8);
        *(.dtcm_work)
    } > DTCM

    .axi_work (NOLOAD) : {
        . = ALIGN(8);
        *(.axi_work)
    } > AXISRAM

    /* newlib's sbrk (never called: the firmware has no heap) needs the symbol. */
    end = .;
}
