/* main.c -- the TowrISIR controller (towr_isir_wbc_step, P-HQP: settings NULL) on a Cortex-M7, bare metal.
 * Runs the recorded states embedded in the firmware (states.S), one control tick each, and prints per
 * tick through semihosting: the status, the instructions the tick took and the torques as the 16 hex
 * digits of each double's bit pattern (exact: the test compares them with the host's). Exit status:
 * 0 every tick ok, 1 a tick failed, 2 the work buffer is too small, 3 the embedded states are malformed,
 * 4 an unexpected exception. */
#include <stdint.h>
#include <string.h>

#include "semihost.h"
#include "towr_isir_wbc.h"

/* The work buffer, reserved statically: its section decides its memory (m7.ld). On an STM32H7 the
 * tick's work goes to DTCM (zero wait states, no cache in the way) when it fits beside the stack,
 * .data and .bss (128 KB in all), else to the 512 KB AXI SRAM. The linker checks either choice. */
#define DTCM_WORK_MAX (100u * 1024u)
#ifdef TOWR_ISIR_WBC_WORK_BYTES
#define WORK_BYTES TOWR_ISIR_WBC_WORK_BYTES
#else
#define WORK_BYTES (160u * 1024u)   /* checked against towr_isir_wbc_work_size() at run time */
#endif
#ifdef TOWR_ISIR_WBC_WORK_ALIGN
#define WORK_ALIGN TOWR_ISIR_WBC_WORK_ALIGN
#else
#define WORK_ALIGN 8
#endif
#if WORK_BYTES <= DTCM_WORK_MAX
#define WORK_SECTION ".dtcm_work"
#define WORK_REGION "DTCM"
#else
#define WORK_SECTION ".axi_work"
#define WORK_REGION "AXI SRAM"
#endif
static unsigned char work[WORK_BYTES] __attribute__((aligned(WORK_ALIGN), section(WORK_SECTION)));

/* The text line being printed (one at a time; the fault handler has its own). */
static fw_line line;

/* The instruction counter. qemu models no DWT (DWT_CTRL and DWT_CYCCNT read as zero under qemu 7.2),
 * so the count comes from SysTick (ARMv7-M ARM B3.3), a 24-bit down counter of the processor clock,
 * here mps2-an500's 25 MHz: 40 ns per count. Under qemu -icount shift=S the virtual clock advances
 * 2^S ns per executed instruction; with S >= 7 (128 ns: 3.2 counts per instruction) a count's
 * rounding error is below half an instruction, so round(counts * 40 / 2^S) is the exact number of
 * instructions. On a real part it would be cycles: DWT_CYCCNT. */
#ifndef QEMU_ICOUNT_SHIFT
#define QEMU_ICOUNT_SHIFT 7
#endif
#if QEMU_ICOUNT_SHIFT < 7
#error "QEMU_ICOUNT_SHIFT below 7: the SysTick count is no longer exact to the instruction"
#endif
#define SYSTICK_NS 40u
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)   /* control and status */
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)   /* reload value */
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)   /* current value */
#define SYST_CSR_ENABLE 1u
#define SYST_CSR_TICKINT 2u     /* the SysTick exception at each wrap (fw_systick) */
#define SYST_CSR_CLKSOURCE 4u   /* the processor clock */
#define SYST_MAX 0xFFFFFFu

static volatile uint32_t systick_wraps;

/* The SysTick exception: a wrap of the 24-bit counter (every 0.67 s of virtual time). */
void fw_systick(void);
void fw_systick(void)
{
    systick_wraps = systick_wraps + 1u;
}

static void counter_start(void)
{
    SYST_RVR = SYST_MAX;
    SYST_CVR = 0u;   /* any write clears the counter */
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE;
}

/* Counts since counter_start (64 bits with the wraps); read again if a wrap came in between. */
static uint64_t counter_now(void)
{
    uint32_t w, v;
    do {
        w = systick_wraps;
        v = SYST_CVR;
    } while (w != systick_wraps);
    return ((uint64_t)w << 24) + (SYST_MAX - v);
}

static uint64_t instructions(uint64_t counts)
{
    return (counts * SYSTICK_NS + (1u << (QEMU_ICOUNT_SHIFT - 1))) >> QEMU_ICOUNT_SHIFT;
}

/* Any other exception (a fault, an interrupt nobody enabled): one line, exit status 4. */
void fw_fault(void);
void fw_fault(void)
{
    static const char *const names[] = {"thread", "Reset", "NMI", "HardFault", "MemManage", "BusFault",
                                        "UsageFault"};
    static fw_line fault_line;
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    ipsr &= 0x1FFu;
    fw_line_clear(&fault_line);
    fw_line_str(&fault_line, "firmware: unexpected exception ");
    fw_line_int(&fault_line, (long long)ipsr);
    if (ipsr < sizeof names / sizeof names[0]) {
        fw_line_str(&fault_line, " (");
        fw_line_str(&fault_line, names[ipsr]);
        fw_line_str(&fault_line, ")");
    }
    fw_line_print(&fault_line);
    fw_exit(4);
}

/* The stack's high-water mark: painted below the current stack pointer at start, measured at the end. */
#define STACK_PAINT 0xA5A5A5A5u
extern uint32_t __stack_bottom[], __stack_top[];

static void stack_paint(void)
{
    uint32_t *p = __stack_bottom, *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    while (p < sp - 16) *p++ = STACK_PAINT;   /* 64 bytes below sp for this function's own frame */
}

static uint32_t stack_used(void)
{
    const uint32_t *p = __stack_bottom;
    while (p < __stack_top && *p == STACK_PAINT) ++p;
    return (uint32_t)((uintptr_t)__stack_top - (uintptr_t)p);
}

/* The states (sim_harness/bench/tick.py write_states): T, then per tick q (NQ), v (NV), the
 * controller's minimal q and v (nv + 1, nv), com_pos (3), wheel_pos (nw), the stance set (nc). */
extern const double fw_states[];
extern const unsigned char fw_states_end[];

static long states_stride(void)
{
    const wbc_config *c = &towr_isir_wbc_config;
    return TOWR_ISIR_NQ + TOWR_ISIR_NV + (c->nv + 1) + c->nv + 3 + c->nw + c->nc;
}

/* T, or -1 (with a message) when the blob is not T rows of states_stride() doubles. */
static long states_count(void)
{
    const long n = (long)((fw_states_end - (const unsigned char *)fw_states) / (long)sizeof(double));
    const double T = n > 0 ? fw_states[0] : -1.0;
    if (T >= 1.0 && T <= 1e6 && (long)T == T && n == 1 + (long)T * states_stride()) return (long)T;
    fw_line_clear(&line);
    fw_line_str(&line, "firmware: the embedded states are malformed (");
    fw_line_int(&line, n);
    fw_line_str(&line, " doubles, expected 1 + T * ");
    fw_line_int(&line, states_stride());
    fw_line_str(&line, ")");
    fw_line_print(&line);
    return -1;
}

/* 0, or 2 (with a message) when the static buffer is smaller than the tick needs. */
static int check_work(size_t need)
{
    fw_line_clear(&line);
    if (need > sizeof work) {
        fw_line_str(&line, "firmware: work buffer too small: ");
        fw_line_int(&line, (long long)sizeof work);
        fw_line_str(&line, " bytes, towr_isir_wbc_work_size() needs ");
        fw_line_int(&line, (long long)need);
        fw_line_print(&line);
        return 2;
    }
    fw_line_str(&line, "work ");
    fw_line_int(&line, (long long)need);
    fw_line_str(&line, " bytes of a ");
    fw_line_int(&line, (long long)sizeof work);
    fw_line_str(&line, "-byte buffer in " WORK_REGION " at 0x");
    fw_line_hex(&line, (uintptr_t)work, 8);
    fw_line_print(&line);
    return 0;
}

static void print_tick(long t, int status, uint64_t n, const double *tau)
{
    int i;
    fw_line_clear(&line);
    fw_line_str(&line, "tick ");
    fw_line_int(&line, t);
    fw_line_str(&line, " status ");
    fw_line_int(&line, status);
    fw_line_str(&line, " instructions ");
    fw_line_int(&line, (long long)n);
    fw_line_str(&line, " tau");
    for (i = 0; i < TOWR_ISIR_NA; ++i) {
        fw_line_str(&line, " ");
        fw_line_double_bits(&line, tau[i]);
    }
    fw_line_print(&line);
    if (status != WBC_TICK_OK) {
        fw_line_str(&line, "firmware: tick ");
        fw_line_int(&line, t);
        fw_line_str(&line, ": ");
        fw_line_str(&line, wbc_tick_status_message(status));
        fw_line_print(&line);
    }
}

static void print_summary(long T, uint64_t lo, uint64_t sum, uint64_t hi)
{
    fw_line_clear(&line);
    fw_line_str(&line, "ticks ");
    fw_line_int(&line, T);
    fw_line_str(&line, " instructions per tick min ");
    fw_line_int(&line, (long long)lo);
    fw_line_str(&line, " mean ");
    fw_line_int(&line, (long long)((sum + (uint64_t)T / 2u) / (uint64_t)T));
    fw_line_str(&line, " max ");
    fw_line_int(&line, (long long)hi);
    fw_line_print(&line);
    fw_line_str(&line, "stack ");
    fw_line_int(&line, (long long)stack_used());
    fw_line_str(&line, " of ");
    fw_line_int(&line, (long long)((uintptr_t)__stack_top - (uintptr_t)__stack_bottom));
    fw_line_str(&line, " bytes used");
    fw_line_print(&line);
}

/* The ticks over the T states, as sim_harness/embedded/torque_driver.c runs them on the host; returns the
 * exit status (0: every tick ok, 1: some tick failed). */
static int run_ticks(long T)
{
    static const double zeros[WBC_MAX_CONTACTS];
    const wbc_config *c = &towr_isir_wbc_config;
    const long nq = TOWR_ISIR_NQ, nv = TOWR_ISIR_NV, k0 = nq + nv + (c->nv + 1) + c->nv;
    double tau[TOWR_ISIR_NA];
    int stance[WBC_MAX_CONTACTS], i, failed = 0;
    uint64_t t0, t1, empty, n, lo = UINT64_MAX, hi = 0, sum = 0;
    wbc_reference ref;
    long t;
    memset(&ref, 0, sizeof ref);
    ref.base_rot[0] = ref.base_rot[4] = ref.base_rot[8] = 1.0;
    ref.wheel_vel = zeros;
    ref.wheel_acc = zeros;
    t0 = counter_now();
    t1 = counter_now();
    empty = instructions(t1 - t0);   /* the counter's own instructions, taken off each tick's count */
    for (t = 0; t < T; ++t) {
        const double *row = fw_states + 1 + t * states_stride();
        int status;
        memcpy(ref.com_pos, row + k0, 3 * sizeof(double));
        ref.wheel_pos = row + k0 + 3;
        for (i = 0; i < c->nc; ++i) stance[i] = row[k0 + 3 + c->nw + i] != 0.0;
        ref.contact_active = stance;
        t0 = counter_now();
        status = towr_isir_wbc_step(row, row + nq, &ref, NULL, work, sizeof work, tau, NULL);
        t1 = counter_now();
        n = instructions(t1 - t0) - empty;
        lo = n < lo ? n : lo;
        hi = n > hi ? n : hi;
        sum += n;
        failed |= status != WBC_TICK_OK;
        print_tick(t, status, n, tau);
    }
    print_summary(T, lo, sum, hi);
    return failed;
}

int main(void)
{
    const wbc_config *c = &towr_isir_wbc_config;
    long T;
    int status;
    stack_paint();
    fw_line_clear(&line);
    fw_line_str(&line, "towr_isir_wbc_step (P-HQP) on a Cortex-M7, qemu mps2-an500; instructions: SysTick "
                       "under -icount shift=");
    fw_line_int(&line, QEMU_ICOUNT_SHIFT);
    fw_line_print(&line);
    if (c->nc > WBC_MAX_CONTACTS || c->nw > WBC_MAX_CONTACTS || c->na != TOWR_ISIR_NA) {
        fw_write0("firmware: towr_isir_wbc_config does not match towr_isir_wbc.h\n");
        return 3;
    }
    status = check_work(towr_isir_wbc_work_size());
    if (status != 0) return status;
    T = states_count();
    if (T < 0) return 3;
    memset(work, 0, sizeof work);   /* once, before the first tick: the buffer carries the QP warm starts */
    counter_start();
    return run_ticks(T);
}
