/* trot_bench.c -- times ROBOT_wbc_trot (the generated legged motion generator of thesis 5.3: the leg-CoM
 * kernel, then wbc_trot_step) on the states of tick_bench.c's input file (the same layout; the stance set
 * is read as the contact sensors), trotting in place from t = 0, one tick per 2 ms.
 * Built by sim_harness/bench/tick.py with -DROBOT=<name> -DTREE_NQ -DTREE_NV -DMIN_NQ -DMIN_NV -DNW -DNC.
 * Usage: trot_bench states.bin out.txt [runs]. Output: one line per tick of each timed pass: us, status. */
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

#define TROT CAT(ROBOT, _wbc_trot)
#define TROT_WORK_SIZE CAT(ROBOT, _wbc_trot_work_size)
#define TROT_DEFAULTS CAT(ROBOT, _wbc_trot_defaults)

static double now_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e6 + (double)t.tv_nsec * 1e-3;
}

int main(int argc, char **argv)
{
    static const double duration[1] = {1.0}, zero3[3] = {0.0, 0.0, 0.0}, p0[3] = {0.0, 0.0, 0.5};
    const long stride = TREE_NQ + TREE_NV + MIN_NQ + MIN_NV + 3 + NW + NC;
    FILE *in, *out;
    double Td, *data;
    long T, t;
    int runs = 1, rep, i;
    size_t ws = TROT_WORK_SIZE();
    void *work;
    wbc_trot_params par;
    wbc_trot_plan plan;
    wbc_trot_state state;
    wbc_trot_output o;
    if (argc < 3) {
        fprintf(stderr, "usage: %s states.bin out.txt [runs]\n", argv[0]);
        return 2;
    }
    if (argc > 3 && atoi(argv[3]) > 0) runs = atoi(argv[3]);
    in = fopen(argv[1], "rb");
    if (!in || fread(&Td, sizeof(double), 1, in) != 1) return 2;
    T = (long)Td;
    data = malloc(sizeof(double) * (size_t)(T * stride));
    if (!data || fread(data, sizeof(double), (size_t)(T * stride), in) != (size_t)(T * stride)) return 2;
    fclose(in);
    work = calloc(ws + 8, 1);
    TROT_DEFAULTS(&par);
    par.bump = 0.002;
    plan.base.dim = 3;
    plan.base.n_segments = 1;
    plan.base.t0 = 0.0;
    plan.base.duration = duration;
    plan.base.velocity = zero3;
    plan.base.v0 = zero3;
    plan.base.p0 = p0;
    plan.yaw = plan.base;
    plan.yaw.dim = 1;
    out = fopen(argv[2], "w");
    if (!out || work == NULL) return 2;
    for (rep = 0; rep <= runs; ++rep) {      /* rep 0 warms the caches */
        if (wbc_trot_init(&par, &state) != 0) return 2;
        for (t = 0; t < T; ++t) {
            const double *row = data + t * stride;
            int s_contact[NC];
            double t0, t1;
            int st;
            for (i = 0; i < NC; ++i) s_contact[i] = row[stride - NC + i] != 0.0;
            t0 = now_us();
            st = TROT(&par, &plan, &state, 0.002 * (double)t, s_contact, row, row + TREE_NQ, work, ws, &o);
            t1 = now_us();
            if (rep >= 1) fprintf(out, "%.4f %d\n", t1 - t0, st);
        }
    }
    fclose(out);
    free(data);
    free(work);
    return 0;
}
