/* dynamics_bench.c -- times the functions of a wbcgen-generated library.
 *
 * Generic over robots: it is compiled against one generated folder with
 *   cc -O2 -I DIR -I TABLE_DIR dynamics_bench.c DIR/build/libNAME.a -lm
 * where TABLE_DIR/bench_table.h (written by sim_harness/bench/dynamics.py) includes NAME.h and lists
 * the functions as X-macros:  #define BENCH_FUNCTIONS X(name_mass_matrix) X(name_com) ...
 *
 *   dynamics_bench STATE_FILE OUT_FILE REPEATS TARGET_US [PAIR_A PAIR_B]
 *   dynamics_bench STATE_FILE OUT_FILE count N [PAIR_A PAIR_B]
 *
 *   STATE_FILE  text lines "q n x1 .. xn", "v n ...", "a n ..." (q: wbcgen's q, one value per joint)
 *   OUT_FILE    every output at the state ("fname count x1 .. xcount", dense column-major, a sparse
 *               output's structural zeros written out), written before
 *               timing so that the caller can cross-check against Pinocchio
 *   REPEATS     number of timed loops per function; TARGET_US: duration aimed at for one loop
 *   PAIR_A PAIR_B  two function names also timed back to back as one entry "M + nonlinear effects"
 *
 * stdout: one line per entry, "label<TAB>calls_per_loop<TAB>us_1 .. us_REPEATS" (µs per call).
 * With "count N" nothing is timed: each entry is called once (warm-up), then N times inside one call of
 * count_entry(), which valgrind --tool=callgrind --toggle-collect=count_entry --dump-after=count_entry
 * turns into one profile part per entry (instructions per call = the part's total / N); stdout lists
 * the labels in that order, one a line.
 * Inputs are bound by name (q, v, a); each function's sizes come from its CasADi sparsity.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_table.h"

typedef int (*eval_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
typedef int (*work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
typedef casadi_int (*count_fn)(void);
typedef const char *(*name_fn)(casadi_int);
typedef const casadi_int *(*sparsity_fn)(casadi_int);

typedef struct {
    const char *name;
    eval_fn eval;
    work_fn work;
    count_fn n_in, n_out;
    name_fn name_in;
    sparsity_fn sparsity_in, sparsity_out;
} bench_function;

#define X(f) {#f, f, f##_work, f##_n_in, f##_n_out, f##_name_in, f##_sparsity_in, f##_sparsity_out},
static const bench_function FUNCTIONS[] = {BENCH_FUNCTIONS};
#undef X
#define N_FUNCTIONS ((int)(sizeof FUNCTIONS / sizeof FUNCTIONS[0]))
#define MAX_IO 32

/* One ready-to-call function: argument/result pointers and work arrays bound once. */
typedef struct {
    const bench_function *fn;
    const casadi_real *arg[MAX_IO];
    casadi_real *res[MAX_IO];
    casadi_int *iw;
    casadi_real *w;
    const casadi_real **argv_; /* arrays of size sz_arg / sz_res (>= n_in / n_out) */
    casadi_real **resv;
} bound_function;

typedef struct {
    const char *label;
    bound_function *a, *b; /* b may be NULL */
} entry;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CasADi sparsity: {nrow, ncol, 1} when dense (compact form), else {nrow, ncol, colind[ncol+1], row[]}
 * with colind[0] = 0. */
static casadi_int nnz(const casadi_int *sp) { return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]]; }

/* "name count x1 .. xcount": the output dense, column-major (a sparse output's zeros written out). */
static void write_dense(FILE *out, const char *name, const casadi_int *sp, const casadi_real *x)
{
    casadi_int nrow = sp[0], ncol = sp[1], i, j, k;
    fprintf(out, "%s %ld", name, (long)(nrow * ncol));
    for (j = 0; j < ncol; ++j) {
        casadi_int col[1024], kk;
        for (i = 0; i < nrow && i < 1024; ++i) col[i] = -1;
        if (sp[2] == 1) {
            for (i = 0; i < nrow; ++i) col[i] = j * nrow + i;
        } else {
            for (kk = sp[2 + j]; kk < sp[2 + j + 1]; ++kk) col[sp[2 + ncol + 1 + kk]] = kk;
        }
        for (i = 0; i < nrow; ++i) {
            k = i < 1024 ? col[i] : -1;
            fprintf(out, " %.17g", k >= 0 ? (double)x[k] : 0.0);
        }
    }
    fprintf(out, "\n");
}

static double *g_q, *g_v, *g_a;
static long g_nq = -1, g_nv = -1, g_na = -1;

static int read_state(const char *path)
{
    FILE *f = fopen(path, "r");
    char key[16];
    long n, i;
    if (!f) return 0;
    while (fscanf(f, "%15s %ld", key, &n) == 2 && n >= 0) {
        double *x = malloc(sizeof(double) * (size_t)(n ? n : 1));
        for (i = 0; i < n; ++i)
            if (fscanf(f, "%lf", &x[i]) != 1) { fclose(f); return 0; }
        if (!strcmp(key, "q")) { g_q = x; g_nq = n; }
        else if (!strcmp(key, "v")) { g_v = x; g_nv = n; }
        else if (!strcmp(key, "a")) { g_a = x; g_na = n; }
        else free(x);
    }
    fclose(f);
    return g_q && g_v && g_a;
}

static int bind(const bench_function *fn, bound_function *b)
{
    casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
    casadi_int n_in = fn->n_in(), n_out = fn->n_out();
    b->fn = fn;
    if (fn->work(&sz_arg, &sz_res, &sz_iw, &sz_w) || n_in > MAX_IO || n_out > MAX_IO) return 0;
    b->argv_ = calloc((size_t)(sz_arg > n_in ? sz_arg : n_in) + 1, sizeof(*b->argv_));
    b->resv = calloc((size_t)(sz_res > n_out ? sz_res : n_out) + 1, sizeof(*b->resv));
    b->iw = calloc((size_t)sz_iw + 1, sizeof(casadi_int));
    b->w = calloc((size_t)sz_w + 1, sizeof(casadi_real));
    for (i = 0; i < n_in; ++i) {
        const char *nm = fn->name_in(i);
        const double *x = !strcmp(nm, "q") ? g_q : !strcmp(nm, "v") ? g_v : !strcmp(nm, "a") ? g_a : NULL;
        long have = !strcmp(nm, "q") ? g_nq : !strcmp(nm, "v") ? g_nv : g_na;
        if (!x || have != nnz(fn->sparsity_in(i))) {
            fprintf(stderr, "dynamics_bench: %s: input %s has no value of size %ld\n", fn->name, nm,
                    (long)nnz(fn->sparsity_in(i)));
            return 0;
        }
        b->argv_[i] = x;
    }
    for (i = 0; i < n_out; ++i) b->resv[i] = calloc((size_t)nnz(fn->sparsity_out(i)) + 1, sizeof(casadi_real));
    return 1;
}

static volatile double g_sink;

static void run(const bound_function *b, long n)
{
    long i;
    for (i = 0; i < n; ++i) {
        b->fn->eval(b->argv_, b->resv, b->iw, b->w, 0);
        g_sink = b->resv[0][0];
    }
}

static void run_entry(const entry *e, long n)
{
    long i;
    if (!e->b) { run(e->a, n); return; }
    for (i = 0; i < n; ++i) {
        e->a->fn->eval(e->a->argv_, e->a->resv, e->a->iw, e->a->w, 0);
        e->b->fn->eval(e->b->argv_, e->b->resv, e->b->iw, e->b->w, 0);
        g_sink = e->a->resv[0][0] + e->b->resv[0][0];
    }
}

/* The only code callgrind collects in count mode (noinline: one symbol to toggle on). */
__attribute__((noinline)) void count_entry(const entry *e, long n);
__attribute__((noinline)) void count_entry(const entry *e, long n) { run_entry(e, n); }

int main(int argc, char **argv)
{
    bound_function bound[N_FUNCTIONS];
    entry entries[N_FUNCTIONS + 1];
    long ncalls[N_FUNCTIONS + 1];
    double *us;
    int n_entries = 0, k, r, repeats, count_mode;
    double target_s;
    FILE *out;

    if (argc < 5) {
        fprintf(stderr, "usage: %s STATE OUT REPEATS TARGET_US [PAIR_A PAIR_B]\n", argv[0]);
        return 2;
    }
    count_mode = !strcmp(argv[3], "count");
    repeats = atoi(argv[3]) > 0 ? atoi(argv[3]) : 1;
    target_s = (atof(argv[4]) > 0 ? atof(argv[4]) : 2000.0) * 1e-6;
    if (!read_state(argv[1])) {
        fprintf(stderr, "dynamics_bench: bad state file %s\n", argv[1]);
        return 2;
    }
    for (k = 0; k < N_FUNCTIONS; ++k) {
        if (!bind(&FUNCTIONS[k], &bound[k])) return 2;
        entries[n_entries].label = FUNCTIONS[k].name;
        entries[n_entries].a = &bound[k];
        entries[n_entries].b = NULL;
        ++n_entries;
    }
    if (argc >= 7) {
        bound_function *pa = NULL, *pb = NULL;
        for (k = 0; k < N_FUNCTIONS; ++k) {
            if (!strcmp(FUNCTIONS[k].name, argv[5])) pa = &bound[k];
            if (!strcmp(FUNCTIONS[k].name, argv[6])) pb = &bound[k];
        }
        if (pa && pb) {
            entries[n_entries].label = "M + nonlinear effects";
            entries[n_entries].a = pa;
            entries[n_entries].b = pb;
            ++n_entries;
        }
    }

    /* values at the state, once, untimed */
    out = fopen(argv[2], "w");
    if (!out) { fprintf(stderr, "dynamics_bench: cannot write %s\n", argv[2]); return 2; }
    for (k = 0; k < N_FUNCTIONS; ++k) {
        int status = FUNCTIONS[k].eval(bound[k].argv_, bound[k].resv, bound[k].iw, bound[k].w, 0);
        if (status) fprintf(stderr, "dynamics_bench: %s returned %d\n", FUNCTIONS[k].name, status);
        write_dense(out, FUNCTIONS[k].name, FUNCTIONS[k].sparsity_out(0), bound[k].resv[0]);
    }
    fclose(out);

    if (count_mode) {
        long n = atol(argv[4]) > 0 ? atol(argv[4]) : 1;
        for (k = 0; k < n_entries; ++k) {
            run_entry(&entries[k], 1);
            count_entry(&entries[k], n);
            printf("%s\n", entries[k].label);
        }
        return 0;
    }

    /* calibrate: calls per loop so that one loop lasts about TARGET_US (after a warm-up) */
    for (k = 0; k < n_entries; ++k) {
        long n = 1;
        run_entry(&entries[k], 16);
        for (;;) {
            double t0 = now_s(), dt;
            run_entry(&entries[k], n);
            dt = now_s() - t0;
            if (dt > 0.2 * target_s || n > (1L << 26)) {
                long want = (long)((double)n * target_s / (dt > 1e-9 ? dt : 1e-9));
                ncalls[k] = want < 1 ? 1 : want;
                break;
            }
            n *= 4;
        }
    }

    /* time: repeats are the outer loop, so every entry sees the same machine noise */
    us = malloc(sizeof(double) * (size_t)(n_entries * repeats));
    for (r = 0; r < repeats; ++r)
        for (k = 0; k < n_entries; ++k) {
            double t0 = now_s();
            run_entry(&entries[k], ncalls[k]);
            us[k * repeats + r] = (now_s() - t0) * 1e6 / (double)ncalls[k];
        }
    for (k = 0; k < n_entries; ++k) {
        printf("%s\t%ld\t", entries[k].label, ncalls[k]);
        for (r = 0; r < repeats; ++r) printf(r ? " %.6f" : "%.6f", us[k * repeats + r]);
        printf("\n");
    }
    return 0;
}
