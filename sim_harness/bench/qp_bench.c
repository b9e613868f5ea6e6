/*
 * qp_bench.c - times wbc_qp (runtime_c) against DAQP in the same process, same data.
 *
 * Built by sim_harness/bench/qp.py against DAQP's published sources (downloaded to a temporary
 * directory, never part of the repository), both at the same -O2 flags.
 *
 * (a) cold: K random QPs, n variables, m two-sided rows; each solver starts from an empty
 *     working set (wbc_qp_reset / DAQP sense cleared).
 * (b) warm: a sequence of T slowly varying QPs (H, g, A, bounds all drift, as in a control loop);
 *     each solver keeps its working set from the previous tick. Both solvers re-factor H every
 *     tick (wbc_qp always does; DAQP gets update_ldp with Rinv, M, v, d).
 * Output: one line per (case, solver) with median / p90 / max in microseconds, then ratios.
 * usage: qp_bench [n m K T seed]
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api.h"
#include "constants.h"
#include "types.h"
#include "utils.h"
#include "wbc_qp.h"

static unsigned long long g_rng = 0x9E3779B97F4A7C15ULL;
static double urand(void)
{
    g_rng ^= g_rng >> 12;
    g_rng ^= g_rng << 25;
    g_rng ^= g_rng >> 27;
    return (double)((g_rng * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}
static double nrand(void)
{
    double u1 = urand(), u2 = urand();
    if (u1 < 1e-300) u1 = 1e-300;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

static double now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void stats(double *t, int k, double *med, double *p90, double *mx)
{
    qsort(t, (size_t)k, sizeof(double), cmp_d);
    *med = k % 2 ? t[k / 2] : 0.5 * (t[k / 2 - 1] + t[k / 2]);
    *p90 = t[(int)(0.9 * (k - 1))];
    *mx = t[k - 1];
}

/* Problem family: H = B'B/n + diag(0.5..1.5), g, A random; bounds around A x0 with slack. */
typedef struct {
    int n, m;
    double *H0, *dH, *g0, *dg, *A0, *dA, *x0, *slo, *shi;
    double *H, *g, *A, *lbA, *ubA, *ax;
} family;

static double *alloc(size_t k) { double *p = calloc(k, sizeof(double)); if (!p) exit(2); return p; }

static void family_init(family *f, int n, int m)
{
    int i, j, k;
    double *B = alloc((size_t)n * n);
    f->n = n;
    f->m = m;
    f->H0 = alloc((size_t)n * n); f->dH = alloc((size_t)n * n); f->H = alloc((size_t)n * n);
    f->g0 = alloc(n); f->dg = alloc(n); f->g = alloc(n); f->x0 = alloc(n);
    f->A0 = alloc((size_t)m * n); f->dA = alloc((size_t)m * n); f->A = alloc((size_t)m * n);
    f->slo = alloc(m); f->shi = alloc(m); f->lbA = alloc(m); f->ubA = alloc(m); f->ax = alloc(m);
    for (i = 0; i < n * n; ++i) B[i] = nrand();
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) {
            double s = 0.0, d = 0.0;
            for (k = 0; k < n; ++k) s += B[k * n + i] * B[k * n + j];
            f->H0[i * n + j] = s / n + (i == j ? 0.5 + urand() : 0.0);
            d = (i == j) ? 0.05 : 0.0;
            f->dH[i * n + j] = d;
        }
    for (i = 0; i < n; ++i) {
        f->g0[i] = 3.0 * nrand();
        f->dg[i] = nrand();
        f->x0[i] = 0.3 * nrand();
    }
    for (i = 0; i < m * n; ++i) {
        f->A0[i] = nrand();
        f->dA[i] = nrand();
    }
    for (i = 0; i < m; ++i) {
        f->slo[i] = 0.2 + urand();
        f->shi[i] = 0.2 + urand();
    }
    free(B);
}

/* Instance at phase s (s = 0: the base problem). */
static void family_at(family *f, double s)
{
    const int n = f->n, m = f->m;
    int i, j;
    for (i = 0; i < n * n; ++i) f->H[i] = f->H0[i] + s * f->dH[i];
    for (i = 0; i < n; ++i) f->g[i] = f->g0[i] + 0.5 * s * f->dg[i];
    for (i = 0; i < m * n; ++i) f->A[i] = f->A0[i] + 0.02 * s * f->dA[i];
    for (i = 0; i < m; ++i) {
        double v = 0.0;
        for (j = 0; j < n; ++j) v += f->A[i * n + j] * f->x0[j];
        f->lbA[i] = v - f->slo[i];
        f->ubA[i] = v + f->shi[i];
    }
}

/* DAQP wrapper: one workspace set up once; data arrays owned here. */
typedef struct {
    DAQPProblem qp;
    DAQPWorkspace work;
    DAQPResult res;
    double *H, *f, *A, *bu, *bl, *x, *lam;
    int *sense;
} daqp_ctx;

static void daqp_load(daqp_ctx *d, const family *fa)
{
    memcpy(d->H, fa->H, sizeof(double) * fa->n * fa->n);
    memcpy(d->f, fa->g, sizeof(double) * fa->n);
    memcpy(d->A, fa->A, sizeof(double) * fa->m * fa->n);
    memcpy(d->bu, fa->ubA, sizeof(double) * fa->m);
    memcpy(d->bl, fa->lbA, sizeof(double) * fa->m);
}

static void daqp_init(daqp_ctx *d, const family *fa)
{
    double setup_time = 0.0;
    int flag;
    memset(d, 0, sizeof(*d));
    d->H = alloc((size_t)fa->n * fa->n); d->f = alloc(fa->n); d->A = alloc((size_t)fa->m * fa->n);
    d->bu = alloc(fa->m); d->bl = alloc(fa->m); d->x = alloc(fa->n); d->lam = alloc(fa->m);
    d->sense = calloc((size_t)fa->m, sizeof(int));
    daqp_load(d, fa);
    d->qp.n = fa->n;
    d->qp.m = fa->m;
    d->qp.ms = 0;
    d->qp.H = d->H;
    d->qp.f = d->f;
    d->qp.A = d->A;
    d->qp.bupper = d->bu;
    d->qp.blower = d->bl;
    d->qp.sense = d->sense;
    flag = setup_daqp(&d->qp, &d->work, &setup_time);
    if (flag < 0) {
        fprintf(stderr, "setup_daqp failed: %d\n", flag);
        exit(3);
    }
    d->res.x = d->x;
    d->res.lam = d->lam;
}

/* Solve the family's current instance with DAQP; cold clears the working set. */
static int daqp_run(daqp_ctx *d, const family *fa, int cold)
{
    int mask = DAQP_UPDATE_Rinv + DAQP_UPDATE_M + DAQP_UPDATE_v + DAQP_UPDATE_d, flag;
    daqp_load(d, fa);
    if (cold) {
        memset(d->sense, 0, sizeof(int) * fa->m);
        mask += DAQP_UPDATE_sense;
    }
    flag = daqp_update_ldp(mask, &d->work, &d->qp);
    if (flag < 0) return flag;
    daqp_solve(&d->res, &d->work);
    return d->res.exitflag;
}

static int ours_run(void *work, size_t ws, const family *fa, double *x, int cold)
{
    if (cold) wbc_qp_reset(work, ws);
    return wbc_qp_solve_dense(fa->n, fa->m, fa->H, fa->g, fa->A, fa->lbA, fa->ubA, NULL, NULL, x,
                              work, ws);
}

int main(int argc, char **argv)
{
    int n = argc > 1 ? atoi(argv[1]) : 22;
    int m = argc > 2 ? atoi(argv[2]) : 92;
    int K = argc > 3 ? atoi(argv[3]) : 1000;
    int T = argc > 4 ? atoi(argv[4]) : 1000;
    int reps = 5, k, r, i, bad_status = 0;
    double *t_ours, *t_daqp, *x, med_o, med_d, p90, mx, dmax = 0.0, dmax_w = 0.0;
    double med_oc, med_dc, med_ow, med_dw;
    size_t ws;
    void *work;
    family fa;
    daqp_ctx dq;
    if (argc > 5) g_rng ^= (unsigned long long)atoll(argv[5]) * 0x2545F4914F6CDD1DULL;
    ws = wbc_qp_work_size(n, m);
    work = malloc(ws);
    x = alloc(n);
    t_ours = alloc(K > T ? K : T);
    t_daqp = alloc(K > T ? K : T);
    family_init(&fa, n, m);
    family_at(&fa, 0.0);
    daqp_init(&dq, &fa);
    wbc_qp_reset(work, ws);

    /* (a) cold: K different random problems (fresh family each), best of reps per problem. */
    for (k = 0; k < K; ++k) {
        double bo = 1e30, bd = 1e30, t0;
        int so = 0, sd = 0;
        family_at(&fa, 0.0);
        if (k > 0) {
            /* new random problem: re-draw the base data in place */
            for (i = 0; i < n; ++i) fa.g0[i] = 3.0 * nrand();
            for (i = 0; i < m * n; ++i) fa.A0[i] = nrand();
            for (i = 0; i < n; ++i) fa.x0[i] = 0.3 * nrand();
            family_at(&fa, 0.0);
        }
        for (r = 0; r < reps; ++r) {
            t0 = now_us();
            so = ours_run(work, ws, &fa, x, 1);
            t0 = now_us() - t0;
            if (t0 < bo) bo = t0;
            t0 = now_us();
            sd = daqp_run(&dq, &fa, 1);
            t0 = now_us() - t0;
            if (t0 < bd) bd = t0;
        }
        if (so != 0 || sd < 1) ++bad_status;
        for (i = 0; i < n; ++i) {
            double d = fabs(x[i] - dq.x[i]);
            if (d > dmax) dmax = d;
        }
        t_ours[k] = bo;
        t_daqp[k] = bd;
    }
    stats(t_ours, K, &med_o, &p90, &mx);
    printf("cold ours  median_us %.3f p90_us %.3f max_us %.3f\n", med_o, p90, mx);
    med_oc = med_o;
    stats(t_daqp, K, &med_d, &p90, &mx);
    printf("cold daqp  median_us %.3f p90_us %.3f max_us %.3f\n", med_d, p90, mx);
    med_dc = med_d;

    /* (b) warm: T slowly varying ticks of one problem, each solver warm from its last tick. */
    {
        long it_o = 0;
        int it_d = 0;
        family_at(&fa, 0.0);
        wbc_qp_reset(work, ws);
        ours_run(work, ws, &fa, x, 1);
        daqp_run(&dq, &fa, 1);
        for (k = 0; k < T; ++k) {
            double t0, so, sd;
            family_at(&fa, sin(0.01 * (k + 1)));
            t0 = now_us();
            so = ours_run(work, ws, &fa, x, 0);
            t_ours[k] = now_us() - t0;
            t0 = now_us();
            sd = daqp_run(&dq, &fa, 0);
            t_daqp[k] = now_us() - t0;
            it_d += dq.res.iter;
            if (so != 0 || sd < 1) ++bad_status;
            for (i = 0; i < n; ++i) {
                double d = fabs(x[i] - dq.x[i]);
                if (d > dmax_w) dmax_w = d;
            }
        }
        (void)it_o;
        stats(t_ours, T, &med_o, &p90, &mx);
        printf("warm ours  median_us %.3f p90_us %.3f max_us %.3f\n", med_o, p90, mx);
        med_ow = med_o;
        stats(t_daqp, T, &med_d, &p90, &mx);
        printf("warm daqp  median_us %.3f p90_us %.3f max_us %.3f daqp_iter_per_tick %.2f\n", med_d,
               p90, mx, (double)it_d / T);
        med_dw = med_d;
    }
    printf("ratio cold ours/daqp %.3f\n", med_oc / med_dc);
    printf("ratio warm ours/daqp %.3f\n", med_ow / med_dw);
    printf("check max|x_ours - x_daqp| cold %.3e warm %.3e bad_status %d\n", dmax, dmax_w, bad_status);
    free(work);
    return 0;
}
