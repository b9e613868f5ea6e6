/*
 * fuzz_qp.c - libFuzzer harness: arbitrary bytes -> a QP (and a work buffer) -> wbc_qp.
 *
 * Layout of the input: [n][m][flags] then 8-byte doubles (raw, or "nice" small values when
 * flag bit 0 is set) for H, g, A, lbA, ubA, lb, ub, then bytes copied over the work buffer
 * (a fuzzed warm start). Invariants checked (abort on violation):
 *   - the status is one of the documented codes, its message is not "unknown status";
 *   - x holds no NaN/inf whatever the status;
 *   - for "nice" data, a re-solve from the same buffer (warm) returns the same status class
 *     (raw doubles span 1e-310..1e300, where optimal-vs-infeasible is a rounding call);
 *   - for "nice" data with H = B'B + I: OPTIMAL means every row holds to 1e-6.
 */
#include "wbc_qp.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define FZ_NMAX 12
#define FZ_MMAX 16

typedef struct {
    const uint8_t *d;
    size_t left;
} cursor;

static uint8_t take_byte(cursor *c)
{
    uint8_t b = 0;
    if (c->left > 0) {
        b = *c->d++;
        c->left--;
    }
    return b;
}

static double take_double(cursor *c, int nice)
{
    double v = 0.0;
    if (nice) {
        /* small integers / 4, with occasional inf */
        uint8_t b = take_byte(c);
        if (b == 255) {
            return INFINITY;
        }
        if (b == 254) {
            return -INFINITY;
        }
        return ((double)b - 127.0) * 0.25;
    }
    if (c->left >= sizeof(double)) {
        memcpy(&v, c->d, sizeof(double));
        c->d += sizeof(double);
        c->left -= sizeof(double);
    }
    return v;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static double work_store[(3 * FZ_NMAX * FZ_NMAX + 16 * FZ_NMAX + FZ_MMAX) + 64];
    unsigned char *work = (unsigned char *)work_store;
    double H[FZ_NMAX * FZ_NMAX], B[FZ_NMAX * FZ_NMAX], g[FZ_NMAX], A[FZ_MMAX * FZ_NMAX];
    double lbA[FZ_MMAX], ubA[FZ_MMAX], lb[FZ_NMAX], ub[FZ_NMAX], x[FZ_NMAX];
    cursor c;
    int n, m, nice, psd, use_lb, use_ub, i, j, k, st, st2, off;
    size_t ws;
    c.d = data;
    c.left = size;
    n = 1 + take_byte(&c) % FZ_NMAX;
    m = take_byte(&c) % (FZ_MMAX + 1);
    {
        const uint8_t flags = take_byte(&c);
        nice = flags & 1;
        psd = (flags >> 1) & 1;
        use_lb = (flags >> 2) & 1;
        use_ub = (flags >> 3) & 1;
        off = (flags >> 4) & 7; /* misalign the work buffer */
    }
    for (i = 0; i < n * n; ++i) {
        B[i] = take_double(&c, nice);
    }
    if (psd) {
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                double s = i == j ? 1.0 : 0.0;
                for (k = 0; k < n; ++k) {
                    s += B[k * n + i] * B[k * n + j];
                }
                H[i * n + j] = s;
            }
        }
    } else {
        memcpy(H, B, sizeof(double) * (size_t)(n * n));
    }
    for (i = 0; i < n; ++i) {
        g[i] = take_double(&c, nice);
    }
    for (i = 0; i < m * n; ++i) {
        A[i] = take_double(&c, nice);
    }
    for (i = 0; i < m; ++i) {
        double a = take_double(&c, nice), b = take_double(&c, nice);
        lbA[i] = a;
        ubA[i] = (nice && b >= 0.0 && a < INFINITY) ? a + b : b; /* often consistent */
    }
    for (i = 0; i < n; ++i) {
        double a = take_double(&c, nice), b = take_double(&c, nice);
        lb[i] = a;
        ub[i] = (nice && b >= 0.0 && a < INFINITY) ? a + b : b;
    }
    ws = wbc_qp_work_size(n, m);
    if (ws == 0 || ws + (size_t)off > sizeof(work_store)) {
        abort();
    }
    /* The rest of the input becomes the (warm-start) content of the work buffer. */
    memset(work + off, 0, ws);
    memcpy(work + off, c.d, c.left < ws ? c.left : ws);
    for (i = 0; i < n; ++i) {
        x[i] = NAN;
    }
    st = wbc_qp_solve_dense(n, m, H, g, m > 0 ? A : NULL, m > 0 ? lbA : NULL, m > 0 ? ubA : NULL,
                            use_lb ? lb : NULL, use_ub ? ub : NULL, x, work + off, ws);
    if (st > 0 || st < WBC_QP_INVALID_SETTINGS ||
        strcmp(wbc_qp_status_message(st), "unknown status") == 0) {
        abort();
    }
    for (i = 0; i < n; ++i) {
        if (!(fabs(x[i]) < INFINITY)) {
            abort();
        }
    }
    if (st == WBC_QP_OPTIMAL && nice && psd) {
        for (i = 0; i < m + n; ++i) {
            double v, lo, hi, scale = 1.0;
            if (i < m) {
                v = 0.0;
                for (j = 0; j < n; ++j) {
                    v += A[i * n + j] * x[j];
                    scale += fabs(A[i * n + j] * x[j]);
                }
                lo = lbA[i];
                hi = ubA[i];
            } else {
                v = x[i - m];
                scale += fabs(v);
                lo = use_lb ? lb[i - m] : -INFINITY;
                hi = use_ub ? ub[i - m] : INFINITY;
            }
            if (v > hi + 1e-6 * (scale + fabs(hi)) || v < lo - 1e-6 * (scale + fabs(lo))) {
                abort();
            }
        }
    }
    /* Warm re-solve of the same data: same outcome class. */
    st2 = wbc_qp_solve_dense(n, m, H, g, m > 0 ? A : NULL, m > 0 ? lbA : NULL, m > 0 ? ubA : NULL,
                             use_lb ? lb : NULL, use_ub ? ub : NULL, x, work + off, ws);
    if (nice && (st == WBC_QP_OPTIMAL) != (st2 == WBC_QP_OPTIMAL) && st != WBC_QP_ITERATION_LIMIT &&
        st2 != WBC_QP_ITERATION_LIMIT && st != WBC_QP_NUMERICAL_ERROR && st2 != WBC_QP_NUMERICAL_ERROR) {
        abort();
    }
    for (i = 0; i < n; ++i) {
        if (!(fabs(x[i]) < INFINITY)) {
            abort();
        }
    }
    return 0;
}
