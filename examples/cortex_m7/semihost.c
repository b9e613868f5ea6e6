/* semihost.c -- ARM semihosting calls and the firmware's text formatting (no printf: newlib's would pull
 * in its stdio, a heap and system calls; the torques are printed as bit patterns, which round-trip). */
#include "semihost.h"

#include <string.h>

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023

/* The semihosting call: operation in r0, its argument (a pointer to a parameter block) in r1, result
 * in r0 (ARM semihosting specification; Thumb state uses bkpt 0xAB on M-profile). */
static long semihost(long op, const void *arg)
{
    register long r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void fw_write0(const char *s)
{
    semihost(SYS_WRITE0, s);
}

void fw_exit(int status)
{
    const uint32_t block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)status};
    semihost(SYS_EXIT_EXTENDED, block);
    /* A host without SYS_EXIT_EXTENDED: SYS_EXIT tells success from failure only. */
    semihost(SYS_EXIT, (const void *)(uintptr_t)(status == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                             : ADP_STOPPED_RUN_TIME_ERROR));
    for (;;) {
    }
}

void fw_line_clear(fw_line *l)
{
    l->n = 0;
    l->text[0] = '\0';
}

static void put(fw_line *l, char c)
{
    if (l->n < FW_LINE_MAX - 1) {
        l->text[l->n++] = c;
        l->text[l->n] = '\0';
    }
}

void fw_line_str(fw_line *l, const char *s)
{
    while (*s != '\0') put(l, *s++);
}

void fw_line_int(fw_line *l, long long x)
{
    char digits[24];
    int k = 0;
    unsigned long long u = x < 0 ? 0ull - (unsigned long long)x : (unsigned long long)x;
    if (x < 0) put(l, '-');
    do {
        digits[k++] = (char)('0' + (int)(u % 10u));
        u /= 10u;
    } while (u != 0u);
    while (k > 0) put(l, digits[--k]);
}

void fw_line_hex(fw_line *l, uint64_t x, int digits)
{
    static const char hex[] = "0123456789abcdef";
    int shift;
    for (shift = 4 * (digits - 1); shift >= 0; shift -= 4) put(l, hex[(x >> shift) & 15u]);
}

void fw_line_double_bits(fw_line *l, double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);   /* the defined way to read a double's representation in C99 */
    fw_line_hex(l, bits, 16);
}

void fw_line_print(fw_line *l)
{
    if (l->n == FW_LINE_MAX - 1) l->n--;   /* a full line keeps its newline */
    put(l, '\n');
    fw_write0(l->text);
    fw_line_clear(l);
}
