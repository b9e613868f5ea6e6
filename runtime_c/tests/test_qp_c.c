/*
 * test_qp_c.c - C test driver for wbc_qp (run plain, under ASan+UBSan, and under valgrind).
 *
 * Self-contained oracle: KKT conditions (stationarity, primal and dual feasibility,
 * complementarity) on random strictly convex QPs built feasible around a known point, Farkas-
 * built infeasible QPs, warm-start sequences, garbage and misaligned work buffers, bad inputs.
 * Exit status 0 when every check passes.
 */
#include "wbc_qp.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NMAX 40
#define MMAX 120

static int g_fail = 0;
static int g_checks = 0;

#define CHECK(cond, ...)                                                  \
    do {                                                                  \
        ++g_checks;                                                       \
        if (!(cond)) {                                                    \
            ++g_fail;                                                     \
            fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);          \
            fprintf(stderr, __VA_ARGS__);                                 \
            fprintf(stderr, "\n");                                        \
        }                                                                 \
    } while (0)

/* xorshift64* PRNG */
static unsigned long long g_rng = 88172645463325252ULL;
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
    if (u1 < 1e-300) {
        u1 = 1e-300;
    }
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}
static double erand(void) { return -log(1.0 - urand()); }

typedef struct {
    int n, m;
    double H[NMAX * NMAX], g[NMAX], A[MMAX * NMAX], lbA[MMAX], ubA[MMAX], lb[NMAX], ub[NMAX];
    int has_bounds;
} qp_t;

/* H = B'B + diag(c) scaled; well conditioned enough for a KKT oracle at 1e-7. */
static void random_qp(qp_t *q, int n, int m)
{
    double B[NMAX * NMAX], x0[NMAX];
    int i, j, k;
    q->n = n;
    q->m = m;
    for (i = 0; i < n * n; ++i) {
        B[i] = nrand();
    }
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            double s = 0.0;
            for (k = 0; k < n; ++k) {
                s += B[k * n + i] * B[k * n + j];
            }
            q->H[i * n + j] = s + (i == j ? 0.1 + urand() : 0.0);
        }
        x0[i] = nrand();
        q->g[i] = 5.0 * nrand();
    }
    for (i = 0; i < m; ++i) {
        double ax = 0.0, r = urand();
        for (j = 0; j < n; ++j) {
            q->A[i * n + j] = urand() < 0.3 ? 0.0 : nrand();
            ax += q->A[i * n + j] * x0[j];
        }
        q->lbA[i] = ax - (urand() < 0.8 ? erand() : 0.0);
        q->ubA[i] = ax + (urand() < 0.8 ? erand() : 0.0);
        if (r < 0.15) {
            q->lbA[i] = -INFINITY;
        } else if (r < 0.3) {
            q->ubA[i] = INFINITY;
        } else if (r < 0.35) {
            q->lbA[i] = q->ubA[i] = ax; /* equality */
        } else if (r < 0.4 && i > 0) {
            memcpy(&q->A[i * n], &q->A[(i - 1) * n], sizeof(double) * (size_t)n); /* duplicate */
            q->lbA[i] = q->lbA[i - 1];
            q->ubA[i] = q->ubA[i - 1];
        }
    }
    q->has_bounds = urand() < 0.7;
    for (j = 0; j < n; ++j) {
        q->lb[j] = urand() < 0.2 ? -INFINITY : x0[j] - erand();
        q->ub[j] = urand() < 0.2 ? INFINITY : x0[j] + erand();
    }
}

static void row_lohi(const qp_t *q, int c, double *lo, double *hi)
{
    if (c < q->m) {
        *lo = q->lbA[c];
        *hi = q->ubA[c];
    } else if (q->has_bounds) {
        *lo = q->lb[c - q->m];
        *hi = q->ub[c - q->m];
    } else {
        *lo = -INFINITY;
        *hi = INFINITY;
    }
}

static double row_val(const qp_t *q, int c, const double *x)
{
    double s = 0.0;
    int j;
    if (c >= q->m) {
        return x[c - q->m];
    }
    for (j = 0; j < q->n; ++j) {
        s += q->A[c * q->n + j] * x[j];
    }
    return s;
}

/* Max scaled KKT residual. */
static double kkt(const qp_t *q, const double *x, const double *lam)
{
    const int n = q->n, m = q->m;
    double worst = 0.0, gs = 1.0, ls = 1.0;
    int i, j, c;
    for (i = 0; i < n; ++i) {
        gs = fmax(gs, fabs(q->g[i]));
    }
    for (c = 0; c < m + n; ++c) {
        ls = fmax(ls, fabs(lam[c]));
    }
    for (i = 0; i < n; ++i) {
        double r = q->g[i] + lam[m + i];
        for (j = 0; j < n; ++j) {
            r += q->H[i * n + j] * x[j];
        }
        for (c = 0; c < m; ++c) {
            r += q->A[c * n + i] * lam[c];
        }
        worst = fmax(worst, fabs(r) / (gs + ls));
    }
    for (c = 0; c < m + n; ++c) {
        double lo, hi, v = row_val(q, c, x);
        row_lohi(q, c, &lo, &hi);
        if (v > hi) {
            worst = fmax(worst, (v - hi) / (1.0 + fabs(hi)));
        }
        if (v < lo) {
            worst = fmax(worst, (lo - v) / (1.0 + fabs(lo)));
        }
        if (lam[c] > 0.0) {
            worst = fmax(worst, hi == INFINITY ? lam[c] : lam[c] * fabs(hi - v) / ls);
        }
        if (lam[c] < 0.0) {
            worst = fmax(worst, lo == -INFINITY ? -lam[c] : -lam[c] * fabs(v - lo) / ls);
        }
    }
    return worst;
}

static int all_finite(const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!(fabs(x[i]) < INFINITY)) {
            return 0;
        }
    }
    return 1;
}

static int solve(const qp_t *q, const wbc_qp_settings *st, double *x, double *lam, void *work,
                 size_t ws, wbc_qp_result *res)
{
    wbc_qp_problem p;
    p.n = q->n;
    p.m = q->m;
    p.H = q->H;
    p.g = q->g;
    p.A = q->m > 0 ? q->A : NULL;
    p.lbA = q->m > 0 ? q->lbA : NULL;
    p.ubA = q->m > 0 ? q->ubA : NULL;
    p.lb = q->has_bounds ? q->lb : NULL;
    p.ub = q->has_bounds ? q->ub : NULL;
    return wbc_qp_solve(&p, st, x, lam, work, ws, res);
}

static double g_work[(NMAX * NMAX * 3 + NMAX * 16 + MMAX) + 64];
static qp_t g_q, g_q2;

static void test_random(int count)
{
    double x[NMAX], lam[MMAX + NMAX];
    int t;
    for (t = 0; t < count; ++t) {
        const int n = 1 + (int)(urand() * 30.0);
        const int m = (int)(urand() * 100.0);
        size_t ws = wbc_qp_work_size(n, m);
        wbc_qp_result res;
        int st;
        CHECK(ws > 0 && ws <= sizeof(g_work), "work size %zu", ws);
        random_qp(&g_q, n, m);
        wbc_qp_reset(g_work, ws);
        st = solve(&g_q, NULL, x, lam, g_work, ws, &res);
        CHECK(st == WBC_QP_OPTIMAL, "random %d (n=%d m=%d): status %d %s", t, n, m, st,
              wbc_qp_status_message(st));
        if (st == WBC_QP_OPTIMAL) {
            const double r = kkt(&g_q, x, lam);
            CHECK(r < 1e-7, "random %d (n=%d m=%d): KKT residual %g", t, n, m, r);
        }
    }
}

/* Append a row contradicting lb <= x: sum x <= sum lb - 1. */
static void test_infeasible(int count)
{
    double x[NMAX];
    int t, j;
    for (t = 0; t < count; ++t) {
        const int n = 1 + (int)(urand() * 30.0);
        const int m = (int)(urand() * 60.0);
        size_t ws;
        double s = 0.0;
        int st;
        random_qp(&g_q, n, m);
        g_q.has_bounds = 1;
        for (j = 0; j < n; ++j) {
            if (g_q.lb[j] == -INFINITY) {
                g_q.lb[j] = -1.0;
            }
            if (g_q.ub[j] < g_q.lb[j]) {
                g_q.ub[j] = g_q.lb[j];
            }
            s += g_q.lb[j];
            g_q.A[m * n + j] = 1.0;
        }
        g_q.lbA[m] = urand() < 0.5 ? -INFINITY : s - 10.0;
        g_q.ubA[m] = s - 1e-3 - erand();
        g_q.m = m + 1;
        ws = wbc_qp_work_size(n, m + 1);
        wbc_qp_reset(g_work, ws);
        for (j = 0; j < n; ++j) {
            x[j] = NAN;
        }
        st = solve(&g_q, NULL, x, NULL, g_work, ws, NULL);
        CHECK(st == WBC_QP_INFEASIBLE, "infeasible %d (n=%d m=%d): status %d", t, n, m + 1, st);
        CHECK(all_finite(x, n), "infeasible %d: x not finite", t);
    }
}

/* Slowly varying sequence: warm solves must match cold solves. */
static void test_warm(void)
{
    static unsigned char work2[sizeof(g_work)];
    double x[NMAX], xc[NMAX], lam[MMAX + NMAX];
    const int n = 22, m = 92;
    size_t ws = wbc_qp_work_size(n, m);
    wbc_qp_settings cold;
    int t, i, warm_used = 0, it_warm = 0, it_cold = 0;
    wbc_qp_default_settings(&cold);
    cold.warm_start = 0;
    random_qp(&g_q, n, m);
    for (i = 0; i < n; ++i) {
        g_q.g[i] *= 20.0; /* push the optimum onto the constraints */
    }
    wbc_qp_reset(g_work, ws);
    for (t = 0; t < 200; ++t) {
        wbc_qp_result rw, rc;
        int sw, sc;
        double d = 0.0;
        for (i = 0; i < n; ++i) {
            g_q.g[i] += 0.5 * nrand();
        }
        sw = solve(&g_q, NULL, x, lam, g_work, ws, &rw);
        sc = solve(&g_q, &cold, xc, NULL, work2, ws, &rc);
        CHECK(sw == WBC_QP_OPTIMAL && sc == WBC_QP_OPTIMAL, "warm %d: status warm %d cold %d", t, sw, sc);
        if (sw == WBC_QP_OPTIMAL && sc == WBC_QP_OPTIMAL) {
            for (i = 0; i < n; ++i) {
                d = fmax(d, fabs(x[i] - xc[i]));
            }
            CHECK(d < 1e-7, "warm %d: |x_warm - x_cold| = %g", t, d);
            CHECK(kkt(&g_q, x, lam) < 1e-7, "warm %d: KKT", t);
            warm_used += rw.warm_started;
            it_warm += rw.iterations;
            it_cold += rc.iterations;
        }
    }
    CHECK(warm_used > 150, "warm start used only %d times", warm_used);
    CHECK(it_warm < it_cold, "warm iterations %d not below cold %d", it_warm, it_cold);
}

/* Garbage and misaligned buffers must not matter. */
static void test_buffers(void)
{
    static unsigned char raw[sizeof(g_work) + 16];
    double x[NMAX], x1[NMAX], lam[MMAX + NMAX];
    const int n = 12, m = 30;
    size_t ws = wbc_qp_work_size(n, m), k;
    int off, st, i;
    random_qp(&g_q, n, m);
    wbc_qp_reset(g_work, ws);
    st = solve(&g_q, NULL, x1, NULL, g_work, ws, NULL);
    CHECK(st == WBC_QP_OPTIMAL, "buffers: reference status %d", st);
    for (off = 0; off < 8; ++off) {
        for (k = 0; k < sizeof(raw); ++k) {
            raw[k] = (unsigned char)(urand() * 256.0);
        }
        st = solve(&g_q, NULL, x, lam, raw + off, ws, NULL);
        CHECK(st == WBC_QP_OPTIMAL, "garbage buffer offset %d: status %d", off, st);
        for (i = 0; i < n; ++i) {
            CHECK(fabs(x[i] - x1[i]) < 1e-8, "garbage buffer offset %d: x differs", off);
        }
        st = solve(&g_q, NULL, x, lam, raw + off, ws, NULL); /* warm from it */
        CHECK(st == WBC_QP_OPTIMAL && fabs(x[0] - x1[0]) < 1e-8, "warm misaligned %d", off);
    }
    st = solve(&g_q, NULL, x, NULL, g_work, ws - 1, NULL);
    CHECK(st == WBC_QP_WORK_TOO_SMALL, "small buffer: status %d", st);
}

static void test_bad_inputs(void)
{
    double x[NMAX];
    const int n = 6, m = 8;
    size_t ws = wbc_qp_work_size(n, m);
    wbc_qp_problem p;
    wbc_qp_settings st;
    int s, i;
    random_qp(&g_q, n, m);
    g_q.has_bounds = 1;
    memcpy(&g_q2, &g_q, sizeof(g_q));
#define EXPECT(code, what)                                                                   \
    do {                                                                                     \
        for (i = 0; i < n; ++i) {                                                            \
            x[i] = NAN;                                                                      \
        }                                                                                    \
        s = solve(&g_q2, NULL, x, NULL, g_work, ws, NULL);                                   \
        CHECK(s == (code), "%s: status %d, expected %d", what, s, code);                     \
        CHECK(all_finite(x, n), "%s: x not finite", what);                                   \
        memcpy(&g_q2, &g_q, sizeof(g_q));                                                    \
    } while (0)
    g_q2.H[7] = NAN;
    EXPECT(WBC_QP_NONFINITE_INPUT, "NaN in H");
    g_q2.H[0] = INFINITY;
    EXPECT(WBC_QP_NONFINITE_INPUT, "inf in H");
    g_q2.g[3] = -INFINITY;
    EXPECT(WBC_QP_NONFINITE_INPUT, "inf in g");
    g_q2.A[5] = NAN;
    EXPECT(WBC_QP_NONFINITE_INPUT, "NaN in A");
    g_q2.lbA[2] = NAN;
    EXPECT(WBC_QP_NONFINITE_INPUT, "NaN in lbA");
    g_q2.ub[1] = NAN;
    EXPECT(WBC_QP_NONFINITE_INPUT, "NaN in ub");
    g_q2.lbA[3] = 1.0;
    g_q2.ubA[3] = 0.0;
    EXPECT(WBC_QP_INCONSISTENT_BOUNDS, "lbA > ubA");
    g_q2.lb[0] = 2.0;
    g_q2.ub[0] = 1.0;
    EXPECT(WBC_QP_INCONSISTENT_BOUNDS, "lb > ub");
    g_q2.lb[0] = INFINITY;
    g_q2.ub[0] = INFINITY;
    EXPECT(WBC_QP_INCONSISTENT_BOUNDS, "lb = +inf");
    g_q2.H[1] += 1.0;
    EXPECT(WBC_QP_NOT_SYMMETRIC, "asymmetric H");
    g_q2.H[0] = -1.0;
    EXPECT(WBC_QP_NOT_POSITIVE_DEFINITE, "indefinite H");
    memset(g_q2.H, 0, sizeof(g_q2.H));
    EXPECT(WBC_QP_NOT_POSITIVE_DEFINITE, "zero H");
#undef EXPECT
    /* sizes and pointers */
    s = wbc_qp_solve_dense(0, 0, g_q.H, g_q.g, NULL, NULL, NULL, NULL, NULL, x, g_work, ws);
    CHECK(s == WBC_QP_INVALID_SIZE, "n = 0: %d", s);
    s = wbc_qp_solve_dense(-3, 0, g_q.H, g_q.g, NULL, NULL, NULL, NULL, NULL, x, g_work, ws);
    CHECK(s == WBC_QP_INVALID_SIZE, "n < 0: %d", s);
    s = wbc_qp_solve_dense(n, -1, g_q.H, g_q.g, NULL, NULL, NULL, NULL, NULL, x, g_work, ws);
    CHECK(s == WBC_QP_INVALID_SIZE, "m < 0: %d", s);
    s = wbc_qp_solve_dense(n, m, g_q.H, g_q.g, NULL, g_q.lbA, g_q.ubA, NULL, NULL, x, g_work, ws);
    CHECK(s == WBC_QP_NULL_INPUT, "A NULL: %d", s);
    s = wbc_qp_solve_dense(n, m, NULL, g_q.g, g_q.A, g_q.lbA, g_q.ubA, NULL, NULL, x, g_work, ws);
    CHECK(s == WBC_QP_NULL_INPUT, "H NULL: %d", s);
    s = wbc_qp_solve_dense(n, m, g_q.H, g_q.g, g_q.A, g_q.lbA, g_q.ubA, NULL, NULL, NULL, g_work, ws);
    CHECK(s == WBC_QP_NULL_INPUT, "x NULL: %d", s);
    s = wbc_qp_solve_dense(n, m, g_q.H, g_q.g, g_q.A, g_q.lbA, g_q.ubA, NULL, NULL, x, NULL, ws);
    CHECK(s == WBC_QP_NULL_INPUT, "work NULL: %d", s);
    s = wbc_qp_solve_dense(n, 0, g_q.H, g_q.g, NULL, NULL, NULL, NULL, NULL, x, g_work,
                           wbc_qp_work_size(n, 0));
    CHECK(s == WBC_QP_OPTIMAL, "unconstrained: %d", s);
    CHECK(wbc_qp_work_size(0, 0) == 0 && wbc_qp_work_size(1, -1) == 0, "work size of bad sizes");
    /* settings */
    p.n = n;
    p.m = m;
    p.H = g_q.H;
    p.g = g_q.g;
    p.A = g_q.A;
    p.lbA = g_q.lbA;
    p.ubA = g_q.ubA;
    p.lb = g_q.lb;
    p.ub = g_q.ub;
    wbc_qp_default_settings(&st);
    st.primal_tol = -1.0;
    s = wbc_qp_solve(&p, &st, x, NULL, g_work, ws, NULL);
    CHECK(s == WBC_QP_INVALID_SETTINGS, "bad settings: %d", s);
    wbc_qp_default_settings(&st);
    st.max_iter = 1;
    wbc_qp_reset(g_work, ws);
    random_qp(&g_q, 20, 60);
    p.n = 20;
    p.m = 60;
    s = wbc_qp_solve(&p, &st, x, NULL, g_work, wbc_qp_work_size(20, 60), NULL);
    CHECK(s == WBC_QP_ITERATION_LIMIT || s == WBC_QP_OPTIMAL, "max_iter 1: %d", s);
    CHECK(all_finite(x, 20), "max_iter: x finite");
    /* messages */
    for (s = -11; s <= 0; ++s) {
        CHECK(strcmp(wbc_qp_status_message(s), "unknown status") != 0, "message %d", s);
    }
    CHECK(strcmp(wbc_qp_status_message(-99), "unknown status") == 0, "unknown message");
}

int main(void)
{
    test_random(600);
    test_infeasible(200);
    test_warm();
    test_buffers();
    test_bad_inputs();
    printf("test_qp_c: %d checks, %d failures\n", g_checks, g_fail);
    return g_fail == 0 ? 0 : 1;
}
