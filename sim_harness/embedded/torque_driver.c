/* torque_driver.c -- runs ROBOT_wbc_step (the generated control tick) on a recorded sequence of states and
 * writes what it returns, for the cross-target equality tests (sim_harness/embedded/cross.py).
 * Built with -DROBOT=<name> -DTREE_NQ=<n> -DTREE_NV=<n> against lib<name>_wbc.a for the host, aarch64
 * (run under qemu-aarch64-static) or a Cortex-M7 (arm-none-eabi + arm_linux_shim.c, run under
 * qemu-arm-static). Plain POSIX open/read/write only: newlib and glibc both have them.
 * Input file: the states of sim_harness/bench/tick.py write_states (doubles).
 * Output file (doubles): per tick the status, then the torques (na).
 * A WBC_REAL=float library takes its states converted to float once, before the first tick.
 * Usage: torque_driver states.bin out.bin controller */
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define STR2(a) #a
#define STR(a) STR2(a)
#include STR(CAT(ROBOT, _wbc.h))

#define STEP CAT(ROBOT, _wbc_step)
#define WORK_SIZE CAT(ROBOT, _wbc_work_size)
#define CONFIG CAT(ROBOT, _wbc_config)

/* Called right before and right after each step: the instruction counter of sim_harness/bench/embedded.py
 * counts qemu's executed instructions between their entries. */
volatile long tick_marks;
void tick_begin(long t);
void tick_end(long t);
#if defined(__GNUC__)
__attribute__((noinline))
#endif
void tick_begin(long t)
{
    tick_marks = t;
}
#if defined(__GNUC__)
__attribute__((noinline))
#endif
void tick_end(long t)
{
    tick_marks = -t;
}

static int read_all(int fd, void *buf, size_t n)
{
    unsigned char *p = (unsigned char *)buf;
    while (n > 0) {
        long got = (long)read(fd, p, n > 65536u ? 65536u : n);
        if (got <= 0) return 0;
        p += got;
        n -= (size_t)got;
    }
    return 1;
}

static int write_all(int fd, const void *buf, size_t n)
{
    const unsigned char *p = (const unsigned char *)buf;
    while (n > 0) {
        long put = (long)write(fd, p, n);
        if (put <= 0) return 0;
        p += put;
        n -= (size_t)put;
    }
    return 1;
}

int main(int argc, char **argv)
{
    const int nq = TREE_NQ, nv = TREE_NV, mq = CONFIG.nv + 1, mv = CONFIG.nv, nw = CONFIG.nw, nc = CONFIG.nc,
              na = CONFIG.na;
    const long k0 = nq + nv + mq + mv, stride = k0 + 3 + nw + nc;
    double Td, *data, *rec;
    wbc_real *rd, tau[64], zeros[64] = {0};
    int stance[WBC_MAX_CONTACTS], fd, i;
    long T, t;
    size_t ws = WORK_SIZE();
    void *work;
    wbc_reference ref;
    wbc_tick_settings st;
    wbc_tick_info info;
    if (argc < 4) return 2;
    fd = open(argv[1], O_RDONLY);
    if (fd < 0 || !read_all(fd, &Td, sizeof Td)) return 3;
    T = (long)Td;
    data = (double *)malloc(sizeof(double) * (size_t)(T * stride));
    rec = (double *)malloc(sizeof(double) * (size_t)(1 + na));
    rd = (wbc_real *)malloc(sizeof(wbc_real) * (size_t)(T * stride));
    work = calloc(ws, 1);
    if (data == NULL || rec == NULL || rd == NULL || work == NULL || na > 64) return 4;
    if (!read_all(fd, data, sizeof(double) * (size_t)(T * stride))) return 3;
    close(fd);
    for (t = 0; t < T * stride; ++t) rd[t] = (wbc_real)data[t];
    memset(&ref, 0, sizeof ref);
    ref.base_rot[0] = ref.base_rot[4] = ref.base_rot[8] = 1;
    ref.wheel_vel = zeros;
    ref.wheel_acc = zeros;
    wbc_tick_default_settings(&st);
    st.controller = atoi(argv[3]);
    fd = open(argv[2], O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return 5;
    for (t = 0; t < T; ++t) {
        wbc_real *row = rd + t * stride;
        memcpy(ref.com_pos, row + k0, 3 * sizeof(wbc_real));
        ref.wheel_pos = row + k0 + 3;
        for (i = 0; i < nc; ++i) stance[i] = row[k0 + 3 + nw + i] != 0;
        ref.contact_active = stance;
        tick_begin(t);
        rec[0] = (double)STEP(row, row + nq, &ref, &st, work, ws, tau, &info);
        tick_end(t);
        for (i = 0; i < na; ++i) rec[1 + i] = (double)tau[i];
        if (!write_all(fd, rec, sizeof(double) * (size_t)(1 + na))) return 5;
    }
    close(fd);
    free(data);
    free(rd);
    free(rec);
    free(work);
    return 0;
}
