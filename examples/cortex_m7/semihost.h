/* semihost.h -- ARM semihosting (bkpt 0xAB): text out and the exit status, through the debugger or qemu
 * (-semihosting-config enable=on). On a board without a debugger attached a bkpt is a fault: a real
 * firmware prints through a UART instead. */
#ifndef FW_SEMIHOST_H
#define FW_SEMIHOST_H

#include <stdint.h>

/* SYS_WRITE0: a NUL-terminated string to the host's console (qemu: its standard error). */
void fw_write0(const char *s);

/* SYS_EXIT_EXTENDED (ADP_Stopped_ApplicationExit, status): qemu exits with status. */
void fw_exit(int status) __attribute__((noreturn));

/* A line of text built in place: fw_line_* append (truncating at FW_LINE_MAX - 1 characters). */
#define FW_LINE_MAX 512
typedef struct {
    char text[FW_LINE_MAX];
    int n;
} fw_line;

void fw_line_clear(fw_line *l);
void fw_line_str(fw_line *l, const char *s);
void fw_line_int(fw_line *l, long long x);                /* decimal */
void fw_line_hex(fw_line *l, uint64_t x, int digits);    /* the low `digits` hex digits, most significant first */
void fw_line_double_bits(fw_line *l, double x);           /* the 16 hex digits of x's IEEE 754 bit pattern */
void fw_line_print(fw_line *l);                           /* the line and a newline, then clears it */

#endif
