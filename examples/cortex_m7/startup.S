/* startup.S -- vector table and reset handler of the Cortex-M7 example firmware.
 * The reset handler is assembly so that no compiler-generated floating-point instruction (gcc may use
 * VFP registers for block copies at -O2) can run before the FPU is enabled: CPACR first, then .data
 * copied from its load address in CODE, .bss zeroed, main called, its return value the exit status
 * (semihost.c). Register addresses and bits from the ARMv7-M Architecture Reference Manual. */
    .syntax unified
    .cpu cortex-m7
    .fpu fpv5-d16
    .thumb

    .equ CPACR, 0xE000ED88          /* Coprocessor Access Control Register */
    .equ CPACR_CP10_CP11, 0xF << 20 /* CP10 and CP11 (the FPU): full access, privileged and user */

/* 16 system exceptions, then the external interrupts (mps2-an500 has 32; none is enabled: an unexpected
 * one ends the run with a message instead of jumping through garbage). */
    .section .vectors, "a", %progbits
    .align 2
    .global fw_vectors
fw_vectors:
    .word __stack_top               /* initial SP */
    .word fw_reset                  /* Reset (the linker sets the Thumb bit of a function address) */
    .rept 13
    .word fw_fault                  /* NMI, HardFault, MemManage, BusFault, UsageFault, ..., PendSV */
    .endr
    .word fw_systick                /* SysTick: counts the counter's wraps (main.c) */
    .rept 32
    .word fw_fault
    .endr

    .text
    .align 2
    .global fw_reset
    .type fw_reset, %function
    .thumb_func
fw_reset:
    ldr     r0, =CPACR
    ldr     r1, [r0]
    orr     r1, r1, #CPACR_CP10_CP11
    str     r1, [r0]
    dsb                             /* the write completes, and the instructions after it are fetched */
    isb                             /* again, so the first floating-point one sees the FPU enabled */
    ldr     r0, =__data_start
    ldr     r1, =__data_end
    ldr     r2, =__data_load
1:  cmp     r0, r1
    bhs     2f
    ldr     r3, [r2], #4
    str     r3, [r0], #4
    b       1b
2:  ldr     r0, =__bss_start
    ldr     r1, =__bss_end
    movs    r2, #0
3:  cmp     r0, r1
    bhs     4f
    str     r2, [r0], #4
    b       3b
4:  bl      main
    bl      fw_exit                 /* r0: main's return value; does not return */
5:  b       5b
    .size fw_reset, . - fw_reset
    .pool
