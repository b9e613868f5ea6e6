/* tick_bench.c -- times ROBOT_wbc_step (the generated C control tick) on a recorded sequence of states.
 * Built by sim_harness/bench/tick.py with -DROBOT=<name> against generated_c/<name>/build/lib<name>_wbc.a.
 * Built with -DTREE_NQ, -DTREE_NV: the sizes of the tree's q and v the step takes (more than the
 * controller's nv + 1, nv when the robot has joint couplings: codegen/mechanism.py); with -DPROFILE=<name>
 * the step runs the gain profile's config <name>_wbc_config_<profile> (its gains and its tasks).
 * Input file (doubles): T, then per tick the tree's q (TREE_NQ), v (TREE_NV), the controller's minimal q
 * (nv + 1) and v (nv) the kernel takes, com_pos (3), wheel_pos (nw), the stance set (nc: 1 in stance, 0 not).
 * Usage: tick_bench states.bin out.txt controller(0-3) [runs]
 * One warm-up pass over the sequence, then `runs` (default 1) timed passes, each from a zeroed work
 * buffer (the same QP warm starts, so the same computation per state in every pass).
 * Output, one line per tick of each timed pass (pass-major): total us, kernel-only us, the same tick
 * with the QP-free pinv controller, both statuses, the first QP's iterations. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define STR2(a) #a
#define STR(a) STR2(a)
#include STR(CAT(ROBOT, _wbc.h))
#include STR(src/CAT(ROBOT, _wbc_kernels.h))

#define STEP_WITH CAT(ROBOT, _wbc_step_with)
#define WORK_SIZE CAT(ROBOT, _wbc_work_size)
#define KERNEL CAT(ROBOT, _wbc_kernels)
#define KERNEL_WORK CAT(ROBOT, _wbc_kernels_work)
#define CONFIG CAT(ROBOT, _wbc_config)
#ifdef PROFILE
#define RUN_CONFIG CAT(CAT(ROBOT, _wbc_config_), PROFILE)
#else
#define RUN_CONFIG CONFIG
#endif
#ifndef TREE_NQ                          /* a robot without couplings: the tree is the controller's */
#define TREE_NQ (CONFIG.nv + 1)
#define TREE_NV (CONFIG.nv)
#endif

static double now_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e6 + (double)t.tv_nsec * 1e-3;
}

int main(int argc, char **argv)
{
    FILE *in, *out;
    double Td, *data, tau[64], zeros[64] = {0}, *kout, *kw;
    long T, t, stride;
    int nq = TREE_NQ, nv = TREE_NV, mq = CONFIG.nv + 1, mv = CONFIG.nv, nw = CONFIG.nw, nc = CONFIG.nc, rep,
        controller, runs = 1, k0;
    int stance[WBC_MAX_CONTACTS], i;
    size_t ws = WORK_SIZE();
    void *work, *work_pinv;
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    const casadi_real *karg[2];
    casadi_real *kres[32];
    wbc_reference ref;
    wbc_tick_settings st, st_pinv;
    wbc_tick_info info;
    if (argc < 4) {
        fprintf(stderr, "usage: %s states.bin out.txt controller(0-3) [runs]\n", argv[0]);
        return 2;
    }
    controller = atoi(argv[3]);
    if (argc > 4 && atoi(argv[4]) > 0) runs = atoi(argv[4]);
    in = fopen(argv[1], "rb");
    if (!in || fread(&Td, sizeof(double), 1, in) != 1) return 2;
    T = (long)Td;
    k0 = nq + nv + mq + mv;                  /* offset of com_pos */
    stride = k0 + 3 + nw + nc;
    data = malloc(sizeof(double) * (size_t)(T * stride));
    if (!data || fread(data, sizeof(double), (size_t)(T * stride), in) != (size_t)(T * stride)) return 2;
    fclose(in);
    work = calloc(ws, 1);
    work_pinv = calloc(ws, 1);
    KERNEL_WORK(&sz_arg, &sz_res, &sz_iw, &sz_w);
    kw = malloc(sizeof(double) * (size_t)(sz_w + 1));
    kout = malloc(sizeof(double) * 32 * 20000);
    {
        long off = 0;
        int i;
        for (i = 0; i < (int)sz_res && i < 32; ++i) {
            kres[i] = kout + off;
            off += 20000;
        }
    }
    memset(&ref, 0, sizeof ref);
    ref.base_rot[0] = ref.base_rot[4] = ref.base_rot[8] = 1.0;
    ref.wheel_vel = zeros;
    ref.wheel_acc = zeros;
    wbc_tick_default_settings(&st);
    st.controller = controller;
    wbc_tick_default_settings(&st_pinv);
    st_pinv.controller = WBC_CTRL_PINV;
    out = fopen(argv[2], "w");
    if (!out) return 2;
    for (rep = 0; rep <= runs; ++rep) {      /* rep 0 warms the caches */
        memset(work, 0, ws);
        memset(work_pinv, 0, ws);
        for (t = 0; t < T; ++t) {
            double *row = data + t * stride, t0, t1, t2, t3;
            int s1, s2;
            memcpy(ref.com_pos, row + k0, 3 * sizeof(double));
            ref.wheel_pos = row + k0 + 3;
            for (i = 0; i < nc; ++i) stance[i] = row[k0 + 3 + nw + i] != 0.0;
            ref.contact_active = stance;
            karg[0] = row + nq + nv;
            karg[1] = row + nq + nv + mq;
            t0 = now_us();
            s1 = STEP_WITH(&RUN_CONFIG, row, row + nq, &ref, &st, work, ws, tau, &info);
            t1 = now_us();
            KERNEL(karg, kres, NULL, kw, 0);
            t2 = now_us();
            s2 = STEP_WITH(&RUN_CONFIG, row, row + nq, &ref, &st_pinv, work_pinv, ws, tau, NULL);
            t3 = now_us();
            if (rep >= 1) {
                fprintf(out, "%.4f %.4f %.4f %d %d %d\n", t1 - t0, t2 - t1, t3 - t2, s1, s2,
                        info.n_qp > 0 ? info.qp_iterations[0] : 0);
            }
        }
    }
    fclose(out);
    free(data);
    free(work);
    free(work_pinv);
    free(kw);
    free(kout);
    return 0;
}
