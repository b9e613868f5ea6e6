/* arm_linux_shim.c -- newlib's system calls for a Cortex-M build run under qemu-arm user mode (Linux ARM EABI:
 * svc 0, the call number in r7), and the program's entry point. Lets the bare-metal (arm-none-eabi) controller
 * read its input and write its output as files on the host, for the cross-target equality tests
 * (sim_harness/embedded/cross.py). Only the calls newlib needs: read, write, open (newlib's O_ flags mapped
 * to Linux's), close, lseek, exit, and a static heap for malloc. Not firmware: a real board has its own. */
#include <sys/stat.h>
#include <errno.h>
#undef errno
extern int errno;
static long sys3(long n, long a, long b, long c)
{
    register long r0 __asm__("r0") = a;
    register long r1 __asm__("r1") = b;
    register long r2 __asm__("r2") = c;
    register long r7 __asm__("r7") = n;
    __asm__ volatile("svc 0" : "+r"(r0) : "r"(r1), "r"(r2), "r"(r7) : "memory");
    return r0;
}
static int ret(long r) { if (r < 0 && r > -4096) { errno = (int)-r; return -1; } return (int)r; }
int _write(int fd, const void *b, int n) { return ret(sys3(4, fd, (long)b, n)); }
int _read(int fd, void *b, int n) { return ret(sys3(3, fd, (long)b, n)); }
int _open(const char *p, int flags, int mode)
{   /* newlib's O_* (sys/_default_fcntl.h) to Linux's */
    long f = flags & 3;
    if (flags & 0x0008) f |= 02000;   /* O_APPEND */
    if (flags & 0x0200) f |= 0100;    /* O_CREAT */
    if (flags & 0x0400) f |= 01000;   /* O_TRUNC */
    if (flags & 0x0800) f |= 0200;    /* O_EXCL */
    return ret(sys3(5, (long)p, f, mode));
}
int _close(int fd) { return ret(sys3(6, fd, 0, 0)); }
int _lseek(int fd, int off, int wh) { return ret(sys3(19, fd, off, wh)); }
int _fstat(int fd, struct stat *st) { (void)fd; st->st_mode = S_IFCHR; return 0; }
int _isatty(int fd) { return fd < 3; }
void _exit(int code) { for (;;) sys3(1, code, 0, 0); }
int _kill(int pid, int sig) { (void)pid; (void)sig; errno = EINVAL; return -1; }
int _getpid(void) { return 1; }
static unsigned char heap[16u << 20];   /* malloc's arena: the states file and the work buffer */
void *_sbrk(int inc)
{
    static unsigned long top;
    void *p;
    if (top + (unsigned long)inc > sizeof heap) {
        errno = ENOMEM;
        return (void *)-1;
    }
    p = heap + top;
    top += (unsigned long)inc;
    return p;
}
extern int main(int, char **);
extern void __libc_init_array(void);
/* qemu's Linux loader maps .bss zero-filled (as the kernel does), so there is nothing to clear. */
void start_c(int argc, char **argv)
{
    __libc_init_array();
    _exit(main(argc, argv));
}
__attribute__((naked)) void _start(void)
{
    __asm__ volatile("ldr r0, [sp]\n\tadd r1, sp, #4\n\tbl start_c\n");
}
void _init(void) {} void _fini(void) {}
