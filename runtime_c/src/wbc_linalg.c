/*
 * wbc_linalg.c - small dense row-major linear algebra (see include/wbc_linalg.h).
 *
 * Products: i-p-j loops (row-major friendly), four rows of B per pass over a row of C (the
 *   nonzero op(A)_ip only); the transposed-B form as four dot products sharing op(A)_i:.
 * Cholesky: A = L L', row-oriented (Cholesky-Crout), pivot d_j = a_jj - sum_p L_jp^2
 *   accepted when d_j > 4 (n+1) eps a_jj (the rounding level of d_j, see Higham, ASNA 10.1).
 * Inverse from the factor: L^-1 in place (column by column, bottom-up), then
 *   A^-1 = L^-T L^-1 in place (lower triangle, row by row), mirrored to the upper triangle.
 * LQ (the QR of A' by rows): Householder, x H = |x| e_1 with v = x - |x| e_1 computed stably
 *   as v_1 = -sigma / (x_1 + |x|) when x_1 > 0 (Golub & Van Loan, Alg. 5.1.1), v scaled to
 *   v_1 = 1, so diag(L) >= 0 without a sign flip afterwards.
 * Pinv: A^+ = A' G^-1, G = A A' + lambda^2 I = L L', formed as Y = A' then Y L' = ... solved
 *   by two right-side triangular solves on the rows of Y (no transposed copy needed).
 */
/* Loop unrolling for the short fixed-trip-count loops of this file (GCC; -O2 leaves them rolled);
 * no effect on the floating-point results (no reassociation). */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#pragma GCC optimize("unroll-loops")
#endif
#include "wbc_linalg.h"
#include "wbc_v2d.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* ---- helpers ------------------------------------------------------------------------- */

/* Flat index of (i, j) in a row-major array with ld columns. */
static size_t ix(int i, int j, int ld) { return (size_t)i * (size_t)ld + (size_t)j; }

/* 0 if a size is valid, else WBC_LINALG_INVALID_SIZE. */
static int bad_size(int s) { return (s < 0 || s > WBC_LINALG_MAX_DIM) ? 1 : 0; }

/* 1 if an array of 'count' entries is needed but p is NULL. */
static int missing(const void *p, size_t count) { return (count > 0 && p == NULL) ? 1 : 0; }

/* 1 if the diagonal of the lower factor L (n x n) has a zero or non-finite entry. */
static int bad_diag(int n, const wbc_real *L)
{
    int i;
    for (i = 0; i < n; ++i) {
        wbc_real d = L[ix(i, i, n)];
        if (d == WBC_R(0.0) || !isfinite(d)) return 1;
    }
    return 0;
}

/* 1 if the lower triangle of A (n x n) is all finite. */
static int lower_finite(int n, const wbc_real *A)
{
    int i, j;
    for (i = 0; i < n; ++i)
        for (j = 0; j <= i; ++j)
            if (!isfinite(A[ix(i, j, n)])) return 0;
    return 1;
}

int wbc_la_all_finite(const wbc_real *x, int n)
{
    int i;
    wbc_real s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0, s6 = 0, s7 = 0;
    if (n <= 0) return 1;
    if (x == NULL) return 0;
    /* x_i * 0 is 0 for finite x_i, NaN otherwise: eight independent chains in pairs (SLP) */
    for (i = 0; i + 8 <= n; i += 8) {
        s0 += x[i] * WBC_R(0.0);
        s1 += x[i + 1] * WBC_R(0.0);
        s2 += x[i + 2] * WBC_R(0.0);
        s3 += x[i + 3] * WBC_R(0.0);
        s4 += x[i + 4] * WBC_R(0.0);
        s5 += x[i + 5] * WBC_R(0.0);
        s6 += x[i + 6] * WBC_R(0.0);
        s7 += x[i + 7] * WBC_R(0.0);
    }
    for (; i < n; ++i) s0 += x[i] * WBC_R(0.0);
    return ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)) == WBC_R(0.0) ? 1 : 0;
}

/* ---- products ------------------------------------------------------------------------ */

/*
 * c (n entries) = or += a0 b0 + ... (cnt = 1..4 rows b_r, one pass over c; set: c = the sum, else
 * c + the terms). Every entry one chain, left to right from c (or from the first term): on a
 * Cortex-M7 each term is one multiply-accumulate (vmla, unfused: the same rounding as a multiply and
 * an add). Two entries at a time: SLP-vectorizable at -O2.
 */
#define AXPY_LOOP(EXPR)                                                                        \
    if (set) {                                                                                 \
        for (j = 0; j + 2 <= n; j += 2) {                                                      \
            c[j] = EXPR(, j);                                                                  \
            c[j + 1] = EXPR(, j + 1);                                                          \
        }                                                                                      \
        if (j < n) c[j] = EXPR(, j);                                                           \
    } else {                                                                                   \
        for (j = 0; j + 2 <= n; j += 2) {                                                      \
            c[j] = EXPR(c[j] +, j);                                                            \
            c[j + 1] = EXPR(c[j + 1] +, j + 1);                                                \
        }                                                                                      \
        if (j < n) c[j] = EXPR(c[j] +, j);                                                     \
    }
static void axpyn(int n, int cnt, const wbc_real *a, const wbc_real *const *b, wbc_real *restrict c,
                  int set)
{
    const wbc_real a0 = a[0], a1 = cnt > 1 ? a[1] : WBC_R(0.0), a2 = cnt > 2 ? a[2] : WBC_R(0.0),
                 a3 = cnt > 3 ? a[3] : WBC_R(0.0);
    const wbc_real *restrict b0 = b[0], *restrict b1 = b[cnt > 1 ? 1 : 0],
                 *restrict b2 = b[cnt > 2 ? 2 : 0], *restrict b3 = b[cnt > 3 ? 3 : 0];
    int j;
#define E4(L, j) (L a0 * b0[j] + a1 * b1[j] + a2 * b2[j] + a3 * b3[j])
#define E3(L, j) (L a0 * b0[j] + a1 * b1[j] + a2 * b2[j])
#define E2(L, j) (L a0 * b0[j] + a1 * b1[j])
#define E1(L, j) (L a0 * b0[j])
    switch (cnt) {
    case 4: AXPY_LOOP(E4) break;
    case 3: AXPY_LOOP(E3) break;
    case 2: AXPY_LOOP(E2) break;
    default: AXPY_LOOP(E1) break;
    }
#undef E4
#undef E3
#undef E2
#undef E1
}
#undef AXPY_LOOP

/* x . y (k entries). */
static wbc_real dot1(int k, const wbc_real *restrict x, const wbc_real *restrict y)
{
    wbc_real s0 = 0, s1 = 0;
    int p;
    for (p = 0; p + 2 <= k; p += 2) {
        s0 += x[p] * y[p];
        s1 += x[p + 1] * y[p + 1];
    }
    if (p < k) s0 += x[p] * y[p];
    return s0 + s1;
}

/* Two-lane double vectors: wbc_v2d.h (WBC_V2D, v2_load, v2_store, v2_lane). */

/* c_r += alpha x . y_r for the four rows y_r = y + r ld (k entries each); every row summed in two
 * halves (even / odd p), eight independent chains (two-lane vectors where available). */
static void dot4(int k, wbc_real alpha, const wbc_real *restrict x, const wbc_real *restrict y, int ld,
                 wbc_real *restrict c)
{
    const wbc_real *restrict y0 = y, *restrict y1 = y + ld, *restrict y2 = y + 2 * ld,
                 *restrict y3 = y + 3 * ld;
    wbc_real s0 = 0, s1 = 0, s2 = 0, s3 = 0, t0 = 0, t1 = 0, t2 = 0, t3 = 0;
    int p;
#ifdef WBC_V2D
    {
        wbc_v2d v0 = {0, 0}, v1 = {0, 0}, v2 = {0, 0}, v3 = {0, 0};
        for (p = 0; p + 2 <= k; p += 2) {
            const wbc_v2d xv = v2_load(x + p);
            v0 += xv * v2_load(y0 + p);
            v1 += xv * v2_load(y1 + p);
            v2 += xv * v2_load(y2 + p);
            v3 += xv * v2_load(y3 + p);
        }
        s0 = v2_lane(v0, 0);
        t0 = v2_lane(v0, 1);
        s1 = v2_lane(v1, 0);
        t1 = v2_lane(v1, 1);
        s2 = v2_lane(v2, 0);
        t2 = v2_lane(v2, 1);
        s3 = v2_lane(v3, 0);
        t3 = v2_lane(v3, 1);
    }
#else
    for (p = 0; p + 2 <= k; p += 2) {
        const wbc_real xp = x[p], xq = x[p + 1];
        s0 += xp * y0[p];
        t0 += xq * y0[p + 1];
        s1 += xp * y1[p];
        t1 += xq * y1[p + 1];
        s2 += xp * y2[p];
        t2 += xq * y2[p + 1];
        s3 += xp * y3[p];
        t3 += xq * y3[p + 1];
    }
#endif
    if (p < k) {
        const wbc_real xp = x[p];
        s0 += xp * y0[p];
        s1 += xp * y1[p];
        s2 += xp * y2[p];
        s3 += xp * y3[p];
    }
    c[0] += alpha * (s0 + t0);
    c[1] += alpha * (s1 + t1);
    c[2] += alpha * (s2 + t2);
    c[3] += alpha * (s3 + t3);
}

/* c_r += alpha x . y_r for the two rows y_r = y + r ld (k entries each): dot1's two chains per row
 * (the same sums as two dot1 calls), x loaded once for both. */
static void dot2(int k, wbc_real alpha, const wbc_real *restrict x, const wbc_real *restrict y, int ld,
                 wbc_real *restrict c)
{
    const wbc_real *restrict y0 = y, *restrict y1 = y + ld;
    wbc_real s0 = 0, s1 = 0, t0 = 0, t1 = 0;
    int p;
#ifdef WBC_V2D
    {
        wbc_v2d v0 = {0, 0}, v1 = {0, 0};
        for (p = 0; p + 2 <= k; p += 2) {
            const wbc_v2d xv = v2_load(x + p);
            v0 += xv * v2_load(y0 + p);
            v1 += xv * v2_load(y1 + p);
        }
        s0 = v2_lane(v0, 0);
        t0 = v2_lane(v0, 1);
        s1 = v2_lane(v1, 0);
        t1 = v2_lane(v1, 1);
    }
#else
    for (p = 0; p + 2 <= k; p += 2) {
        const wbc_real xp = x[p], xq = x[p + 1];
        s0 += xp * y0[p];
        t0 += xq * y0[p + 1];
        s1 += xp * y1[p];
        t1 += xq * y1[p + 1];
    }
#endif
    if (p < k) {
        s0 += x[p] * y0[p];
        s1 += x[p] * y1[p];
    }
    c[0] += alpha * (s0 + t0);
    c[1] += alpha * (s1 + t1);
}

/* s[r] = x . y_r for the four rows y_r = y + r ld (len entries), eight chains in SLP pairs. */
static void dots4(int len, const wbc_real *restrict x, const wbc_real *restrict y, int ld,
                  wbc_real *restrict s)
{
    s[0] = s[1] = s[2] = s[3] = 0;
    dot4(len, WBC_R(1.0), x, y, ld, s);
}

/* s = [u.x, v.x, u.y, v.y] (len entries), eight chains in SLP pairs. */
static void dots22(int len, const wbc_real *restrict u, const wbc_real *restrict v,
                   const wbc_real *restrict x, const wbc_real *restrict y, wbc_real *restrict s)
{
    wbc_real a0 = 0, a1 = 0, b0 = 0, b1 = 0, c0 = 0, c1 = 0, d0 = 0, d1 = 0;
    int p;
    for (p = 0; p + 2 <= len; p += 2) {
        a0 += u[p] * x[p];
        a1 += u[p + 1] * x[p + 1];
        b0 += v[p] * x[p];
        b1 += v[p + 1] * x[p + 1];
        c0 += u[p] * y[p];
        c1 += u[p + 1] * y[p + 1];
        d0 += v[p] * y[p];
        d1 += v[p + 1] * y[p + 1];
    }
    if (p < len) {
        a0 += u[p] * x[p];
        b0 += v[p] * x[p];
        c0 += u[p] * y[p];
        d0 += v[p] * y[p];
    }
    s[0] = a0 + a1;
    s[1] = b0 + b1;
    s[2] = c0 + c1;
    s[3] = d0 + d1;
}

/* y += a x (len entries), two at a time (SLP). */
static void axpy1(int len, wbc_real a, const wbc_real *restrict x, wbc_real *restrict y)
{
    int j;
    for (j = 0; j + 2 <= len; j += 2) {
        y[j] += a * x[j];
        y[j + 1] += a * x[j + 1];
    }
    if (j < len) y[j] += a * x[j];
}

/* y += a x + b z (len entries), two at a time (SLP). */
static void axpy2(int len, wbc_real a, const wbc_real *restrict x, wbc_real b, const wbc_real *restrict z,
                  wbc_real *restrict y)
{
    int j;
    for (j = 0; j + 2 <= len; j += 2) { /* one chain from y (two multiply-accumulates) */
        y[j] = y[j] + a * x[j] + b * z[j];
        y[j + 1] = y[j + 1] + a * x[j + 1] + b * z[j + 1];
    }
    if (j < len) y[j] = y[j] + a * x[j] + b * z[j];
}

/*
 * Rows i, i+1 of C together (each B row loaded once for both): c0 (=/+=) sum_r a0_r b_r,
 * c1 (=/+=) sum_r a1_r b_r over cnt = 1..4 rows b_r, two entries at a time (SLP). Every entry one
 * chain, left to right from c (when adding) or from the first term (one multiply-accumulate per term
 * on a Cortex-M7). A group of fewer than four rows has its own loop (no zero-coefficient terms).
 */
#define ROWS2_LOOP(TE)                                                                         \
    if (set) {                                                                                 \
        for (j = 0; j + 2 <= n; j += 2) {                                                      \
            c0[j] = TE(, x, j);                                                                \
            c0[j + 1] = TE(, x, j + 1);                                                        \
            c1[j] = TE(, y, j);                                                                \
            c1[j + 1] = TE(, y, j + 1);                                                        \
        }                                                                                      \
        if (j < n) {                                                                           \
            c0[j] = TE(, x, j);                                                                \
            c1[j] = TE(, y, j);                                                                \
        }                                                                                      \
    } else { /* moving pointers: six increments a pass (indexed: eight, two per row of C) */  \
        wbc_real *restrict e0 = c0 + (n & ~1);                                                   \
        for (; c0 != e0; c0 += 2, c1 += 2, b0 += 2, b1 += 2, b2 += 2, b3 += 2) {               \
            const wbc_real u0 = TE(c0[0] +, x, 0), u1 = TE(c0[1] +, x, 1);                       \
            const wbc_real w0 = TE(c1[0] +, y, 0), w1 = TE(c1[1] +, y, 1);                       \
            c0[0] = u0;                                                                        \
            c0[1] = u1;                                                                        \
            c1[0] = w0;                                                                        \
            c1[1] = w1;                                                                        \
        }                                                                                      \
        if (n & 1) {                                                                           \
            c0[0] = TE(c0[0] +, x, 0);                                                         \
            c1[0] = TE(c1[0] +, y, 0);                                                         \
        }                                                                                      \
    }
static void axpy2rows(int n, int cnt, const wbc_real *a0, const wbc_real *a1, const wbc_real *const *b,
                      wbc_real *restrict c0, wbc_real *restrict c1, int set)
{
    const wbc_real *restrict b0 = b[0], *restrict b1 = b[cnt > 1 ? 1 : 0],
                 *restrict b2 = b[cnt > 2 ? 2 : 0], *restrict b3 = b[cnt > 3 ? 3 : 0];
    const wbc_real x0 = a0[0], x1 = cnt > 1 ? a0[1] : WBC_R(0.0), x2 = cnt > 2 ? a0[2] : WBC_R(0.0),
                 x3 = cnt > 3 ? a0[3] : WBC_R(0.0);
    const wbc_real y0 = a1[0], y1 = cnt > 1 ? a1[1] : WBC_R(0.0), y2 = cnt > 2 ? a1[2] : WBC_R(0.0),
                 y3 = cnt > 3 ? a1[3] : WBC_R(0.0);
    int j;
#define T4(L, v, j) (L v##0 * b0[j] + v##1 * b1[j] + v##2 * b2[j] + v##3 * b3[j])
#define T3(L, v, j) (L v##0 * b0[j] + v##1 * b1[j] + v##2 * b2[j])
#define T2(L, v, j) (L v##0 * b0[j] + v##1 * b1[j])
#define T1(L, v, j) (L v##0 * b0[j])
#ifdef WBC_V2D
    { /* the same sums on two-lane vectors: each B pair loaded once for both rows */
        const wbc_v2d X0 = {x0, x0}, X1 = {x1, x1}, X2 = {x2, x2}, X3 = {x3, x3};
        const wbc_v2d Y0 = {y0, y0}, Y1 = {y1, y1}, Y2 = {y2, y2}, Y3 = {y3, y3};
#define V4(L, V) (L V##0 * v2_load(b0 + j) + V##1 * v2_load(b1 + j) + V##2 * v2_load(b2 + j) +     \
                  V##3 * v2_load(b3 + j))
#define V3(L, V) (L V##0 * v2_load(b0 + j) + V##1 * v2_load(b1 + j) + V##2 * v2_load(b2 + j))
#define V2(L, V) (L V##0 * v2_load(b0 + j) + V##1 * v2_load(b1 + j))
#define V1(L, V) (L V##0 * v2_load(b0 + j))
#define V2ROWS(VE, TE)                                                                         \
        if (set) {                                                                             \
            for (j = 0; j + 2 <= n; j += 2) {                                                  \
                const wbc_v2d r = VE(, X), q = VE(, Y);                                        \
                v2_store(c0 + j, r);                                                           \
                v2_store(c1 + j, q);                                                           \
            }                                                                                  \
            if (j < n) {                                                                       \
                c0[j] = TE(, x, j);                                                            \
                c1[j] = TE(, y, j);                                                            \
            }                                                                                  \
        } else {                                                                               \
            for (j = 0; j + 2 <= n; j += 2) {                                                  \
                const wbc_v2d r = VE(v2_load(c0 + j) +, X), q = VE(v2_load(c1 + j) +, Y);      \
                v2_store(c0 + j, r);                                                           \
                v2_store(c1 + j, q);                                                           \
            }                                                                                  \
            if (j < n) {                                                                       \
                c0[j] = TE(c0[j] +, x, j);                                                     \
                c1[j] = TE(c1[j] +, y, j);                                                     \
            }                                                                                  \
        }
        switch (cnt) {
        case 4: V2ROWS(V4, T4) break;
        case 3: V2ROWS(V3, T3) break;
        case 2: V2ROWS(V2, T2) break;
        default: V2ROWS(V1, T1) break;
        }
#undef V2ROWS
#undef V4
#undef V3
#undef V2
#undef V1
    }
#else
    switch (cnt) {
    case 4: ROWS2_LOOP(T4) break;
    case 3: ROWS2_LOOP(T3) break;
    case 2: ROWS2_LOOP(T2) break;
    default: ROWS2_LOOP(T1) break;
    }
#endif
#undef T4
#undef T3
#undef T2
#undef T1
}
#undef ROWS2_LOOP

/*
 * C (m x n) (= or +=) alpha op(A) B, B not transposed: rows of C two at a time, the p with a nonzero
 * op(A)_ip in either row four at a time (a row of zeros in A costs nothing). set: C = the product
 * (C never read), else C += it.
 */
#define GEMM_CHUNK 32 /* p compacted per pass of gemm_nn (bounded stack) */
static void gemm_nn(int m, int k, int n, wbc_real alpha, const wbc_real *A, int sa, int la,
                    const wbc_real *B, wbc_real *C, int set)
{
    int i, j, p;
    const size_t st = (size_t)sa;
    for (i = 0; i + 2 <= m; i += 2) {
        wbc_real *c0 = C + ix(i, 0, n), *c1 = c0 + n;
        const wbc_real *ap = A + (size_t)i * (size_t)la, *aq = A + (size_t)(i + 1) * (size_t)la;
        wbc_real av[GEMM_CHUNK + 4], aw[GEMM_CHUNK + 4];
        const wbc_real *bv[GEMM_CHUNK + 4];
        int cnt = 0, first = set, g, q, ng = 0;
        for (p = 0; p < k;) {
            /* compact a chunk of p, branch-free: the slot is kept only when alpha a or alpha b is
             * nonzero (tested on the bits: +-0 have none but the sign); then its groups of four, and
             * at the end the last partial group */
            const int pe = k - p > GEMM_CHUNK ? p + GEMM_CHUNK : k;
            for (; p < pe; ++p) {
                const wbc_real a = alpha * ap[(size_t)p * st], b = alpha * aq[(size_t)p * st];
                wbc_real_bits ua, ub;
                memcpy(&ua, &a, sizeof ua);
                memcpy(&ub, &b, sizeof ub);
                av[cnt] = a;
                aw[cnt] = b;
                bv[cnt] = B + ix(p, 0, n);
                cnt += ((ua | ub) << 1) != 0;
            }
            for (g = 0; cnt - g >= 4 || (p == k && g < cnt); g += 4) {
                axpy2rows(n, cnt - g < 4 ? cnt - g : 4, av + g, aw + g, bv + g, c0, c1, first);
                first = 0;
                ++ng;
            }
            for (q = 0; g + q < cnt; ++q) { /* the partial group moves to the front */
                av[q] = av[g + q];
                aw[q] = aw[g + q];
                bv[q] = bv[g + q];
            }
            cnt = cnt > g ? cnt - g : 0;
        }
        if (ng == 0 && first) {
            for (j = 0; j < n; ++j) c0[j] = c1[j] = 0;
        }
    }
    if (i < m) {
        wbc_real *ci = C + ix(i, 0, n);
        const wbc_real *ap = A + (size_t)i * (size_t)la;
        wbc_real av[4];
        const wbc_real *bv[4];
        int cnt = 0, first = set;
        for (p = 0; p < k; ++p) {
            const wbc_real a = alpha * ap[(size_t)p * (size_t)sa];
            av[cnt] = a;
            bv[cnt] = B + ix(p, 0, n);
            cnt += a != WBC_R(0.0);
            if (cnt == 4) {
                axpyn(n, 4, av, bv, ci, first);
                cnt = 0;
                first = 0;
            }
        }
        if (cnt > 0) {
            axpyn(n, cnt, av, bv, ci, first);
        } else if (first) {
            for (j = 0; j < n; ++j) ci[j] = 0;
        }
    }
}

int wbc_la_gemm(int transA, int transB, int m, int k, int n, wbc_real alpha, const wbc_real *A,
                const wbc_real *B, wbc_real beta, wbc_real *C)
{
    int i, j, p;
    size_t mn;
    if ((transA != WBC_LA_NOTRANS && transA != WBC_LA_TRANS) ||
        (transB != WBC_LA_NOTRANS && transB != WBC_LA_TRANS))
        return WBC_LINALG_INVALID_ARGUMENT;
    if (bad_size(m) || bad_size(k) || bad_size(n)) return WBC_LINALG_INVALID_SIZE;
    mn = (size_t)m * (size_t)n;
    if (mn == 0) return WBC_LINALG_OK;
    if (missing(C, mn) || missing(A, (size_t)m * (size_t)k) || missing(B, (size_t)k * (size_t)n))
        return WBC_LINALG_NULL_INPUT;
    if (k > 0 && (C == A || C == B)) return WBC_LINALG_ALIASED;

    if (transB == WBC_LA_NOTRANS && beta == WBC_R(0.0) && k > 0 && alpha != WBC_R(0.0)) {
        /* C_i: = (alpha op(A)_ip) B_p:, the nonzero op(A)_ip four at a time, the first group
         * stores (C is never read), a row without one is zeroed */
        const int sa = transA == WBC_LA_NOTRANS ? 1 : m, la = transA == WBC_LA_NOTRANS ? k : 1;
        gemm_nn(m, k, n, alpha, A, sa, la, B, C, 1);
        return WBC_LINALG_OK;
    }

    /* C = beta C (never reads C when beta == 0) */
    if (beta == WBC_R(0.0)) {
        for (i = 0; i < m * n; ++i) C[i] = 0;
    } else if (beta != WBC_R(1.0)) {
        for (i = 0; i < m * n; ++i) C[i] *= beta;
    }
    if (k == 0 || alpha == WBC_R(0.0)) return WBC_LINALG_OK;

    if (transB == WBC_LA_NOTRANS) {
        /* C_i: += (alpha op(A)_ip) B_p:, the nonzero op(A)_ip four at a time */
        const int sa = transA == WBC_LA_NOTRANS ? 1 : m, la = transA == WBC_LA_NOTRANS ? k : 1;
        gemm_nn(m, k, n, alpha, A, sa, la, B, C, 0);
    } else {
        /* C_ij += alpha sum_p op(A)_ip B_jp, four j at a time */
        for (i = 0; i < m; ++i) {
            wbc_real *ci = C + ix(i, 0, n);
            if (transA == WBC_LA_NOTRANS) {
                const wbc_real *ai = A + ix(i, 0, k);
                for (j = 0; j + 4 <= n; j += 4) dot4(k, alpha, ai, B + ix(j, 0, k), k, ci + j);
                if (j + 2 <= n) {
                    dot2(k, alpha, ai, B + ix(j, 0, k), k, ci + j);
                    j += 2;
                }
                if (j < n) ci[j] += alpha * dot1(k, ai, B + ix(j, 0, k));
            } else {
                for (j = 0; j < n; ++j) {
                    const wbc_real *bj = B + ix(j, 0, k);
                    wbc_real s = 0;
                    for (p = 0; p < k; ++p) s += A[ix(p, i, m)] * bj[p];
                    ci[j] += alpha * s;
                }
            }
        }
    }
    return WBC_LINALG_OK;
}

int wbc_la_matmul(int m, int k, int n, const wbc_real *A, const wbc_real *B, wbc_real *C)
{
    return wbc_la_gemm(WBC_LA_NOTRANS, WBC_LA_NOTRANS, m, k, n, WBC_R(1.0), A, B, WBC_R(0.0), C);
}

int wbc_la_matmul_tn(int m, int k, int n, const wbc_real *A, const wbc_real *B, wbc_real *C)
{
    return wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, m, k, n, WBC_R(1.0), A, B, WBC_R(0.0), C);
}

int wbc_la_matmul_nt(int m, int k, int n, const wbc_real *A, const wbc_real *B, wbc_real *C)
{
    return wbc_la_gemm(WBC_LA_NOTRANS, WBC_LA_TRANS, m, k, n, WBC_R(1.0), A, B, WBC_R(0.0), C);
}

int wbc_la_matmul_acc(int transA, int transB, int m, int k, int n, wbc_real alpha,
                      const wbc_real *A, const wbc_real *B, wbc_real *C)
{
    return wbc_la_gemm(transA, transB, m, k, n, alpha, A, B, WBC_R(1.0), C);
}

/*
 * The lower triangle (j <= i) of C (m x m) = A B', A and B (m x k): row i of A scanned once for its
 * nonzero entries (their byte offsets and values, LOWER_CHUNK at a time), then its dot with rows
 * j .. j + 3 of B over those only, one chain each in ascending p. The strict upper triangle is not
 * written (a Cholesky factor reads the lower one only): a Gram matrix J_c M^-1 J_c' or J_c J_c' of
 * contact rows, whose entries outside the base and the contact's own chain are zero.
 */
#define LOWER_CHUNK 32
static void lower_row(int i, int k, const wbc_real *restrict ai, const wbc_real *B, wbc_real *restrict ci,
                      int first_p, int set)
{
    size_t off[LOWER_CHUNK];
    wbc_real av[LOWER_CHUNK];
    int p, q, cnt = 0, j;
    const int pe = k - first_p > LOWER_CHUNK ? first_p + LOWER_CHUNK : k;
    for (p = first_p; p < pe; ++p) {
        av[cnt] = ai[p];
        off[cnt] = (size_t)p;
        cnt += ai[p] != WBC_R(0.0);
    }
    for (j = 0; j + 4 <= i + 1; j += 4) {
        const wbc_real *b0 = B + ix(j, 0, k), *b1 = b0 + k, *b2 = b1 + k, *b3 = b2 + k;
        wbc_real s0 = 0, s1 = 0, s2 = 0, s3 = 0;
        for (q = 0; q < cnt; ++q) {
            const size_t o = off[q];
            const wbc_real a = av[q];
            s0 += a * b0[o];
            s1 += a * b1[o];
            s2 += a * b2[o];
            s3 += a * b3[o];
        }
        ci[j] = set ? s0 : ci[j] + s0;
        ci[j + 1] = set ? s1 : ci[j + 1] + s1;
        ci[j + 2] = set ? s2 : ci[j + 2] + s2;
        ci[j + 3] = set ? s3 : ci[j + 3] + s3;
    }
    for (; j <= i; ++j) {
        const wbc_real *bj = B + ix(j, 0, k);
        wbc_real s = 0;
        for (q = 0; q < cnt; ++q) s += av[q] * bj[off[q]];
        ci[j] = set ? s : ci[j] + s;
    }
}

int wbc_la_matmul_nt_lower(int m, int k, const wbc_real *A, const wbc_real *B, wbc_real *C)
{
    int i, p;
    if (bad_size(m) || bad_size(k)) return WBC_LINALG_INVALID_SIZE;
    if (m == 0) return WBC_LINALG_OK;
    if (missing(C, (size_t)m * (size_t)m) || missing(A, (size_t)m * (size_t)k) ||
        missing(B, (size_t)m * (size_t)k))
        return WBC_LINALG_NULL_INPUT;
    if (k > 0 && (C == A || C == B)) return WBC_LINALG_ALIASED;
    for (i = 0; i < m; ++i) {
        wbc_real *ci = C + ix(i, 0, m);
        if (k == 0) {
            for (p = 0; p <= i; ++p) ci[p] = 0;
        }
        for (p = 0; p < k; p += LOWER_CHUNK) {
            lower_row(i, k, A + ix(i, 0, k), B, ci, p, p == 0);
        }
    }
    return WBC_LINALG_OK;
}

int wbc_la_gemv(int trans, int m, int n, wbc_real alpha, const wbc_real *A, const wbc_real *x,
                wbc_real beta, wbc_real *y)
{
    int i, ny, nx;
    if (trans != WBC_LA_NOTRANS && trans != WBC_LA_TRANS) return WBC_LINALG_INVALID_ARGUMENT;
    if (bad_size(m) || bad_size(n)) return WBC_LINALG_INVALID_SIZE;
    ny = trans == WBC_LA_NOTRANS ? m : n;
    nx = trans == WBC_LA_NOTRANS ? n : m;
    if (ny == 0) return WBC_LINALG_OK;
    if (missing(y, (size_t)ny) || missing(x, (size_t)nx) || missing(A, (size_t)m * (size_t)n))
        return WBC_LINALG_NULL_INPUT;
    if (nx > 0 && ((const wbc_real *)y == x || (const wbc_real *)y == A)) return WBC_LINALG_ALIASED;

    if (beta == WBC_R(0.0)) {
        for (i = 0; i < ny; ++i) y[i] = 0;
    } else if (beta != WBC_R(1.0)) {
        for (i = 0; i < ny; ++i) y[i] *= beta;
    }
    if (nx == 0 || alpha == WBC_R(0.0)) return WBC_LINALG_OK;

    if (trans == WBC_LA_NOTRANS) {
        /* y_i += alpha A_i: x, four rows per pass over x (dot4) */
        for (i = 0; i + 4 <= m; i += 4) dot4(n, alpha, x, A + ix(i, 0, n), n, y + i);
        if (i + 2 <= m) {
            dot2(n, alpha, x, A + ix(i, 0, n), n, y + i);
            i += 2;
        }
        if (i < m) y[i] += alpha * dot1(n, A + ix(i, 0, n), x);
    } else {
        /* y += (alpha x_i) A_i:, the nonzero alpha x_i two rows per pass over y */
        const wbc_real *a0p = NULL;
        wbc_real a0 = 0;
        for (i = 0; i < m; ++i) {
            const wbc_real *ai = A + ix(i, 0, n);
            wbc_real a = alpha * x[i];
            if (a == WBC_R(0.0)) continue;
            if (a0p == NULL) {
                a0 = a;
                a0p = ai;
                continue;
            }
            axpy2(n, a0, a0p, a, ai, y);
            a0p = NULL;
        }
        if (a0p != NULL) axpy1(n, a0, a0p, y);
    }
    return WBC_LINALG_OK;
}

int wbc_la_matvec(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y)
{
    return wbc_la_gemv(WBC_LA_NOTRANS, m, n, WBC_R(1.0), A, x, WBC_R(0.0), y);
}

int wbc_la_matvec_t(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y)
{
    return wbc_la_gemv(WBC_LA_TRANS, m, n, WBC_R(1.0), A, x, WBC_R(0.0), y);
}

int wbc_la_matvec_acc(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y)
{
    return wbc_la_gemv(WBC_LA_NOTRANS, m, n, WBC_R(1.0), A, x, WBC_R(1.0), y);
}

int wbc_la_matvec_t_acc(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y)
{
    return wbc_la_gemv(WBC_LA_TRANS, m, n, WBC_R(1.0), A, x, WBC_R(1.0), y);
}

/* ---- Cholesky ------------------------------------------------------------------------ */

/* wbc_la_chol without the argument checks (n > 0, A valid and finite). */
static int chol_raw(int n, wbc_real *A)
{
    int i, j, p;
    const wbc_real tol = WBC_R(4.0) * (wbc_real)(n + 1) * WBC_EPSILON;

    /* column j of L (left-looking): the pivot d_j = a_jj - sum_{p<j} L_jp^2, then
     * L_ij = (a_ij - sum_{p<j} L_ip L_jp) / L_jj for i > j, independent contiguous dot products of
     * rows i and j, four rows at a time */
    for (j = 0; j < n; ++j) {
        wbc_real *lj = A + ix(j, 0, n);
        const wbc_real ajj = lj[j];
        wbc_real d = ajj, d1 = 0, inv;
        for (p = 0; p + 1 < j; p += 2) {
            d -= lj[p] * lj[p];
            d1 -= lj[p + 1] * lj[p + 1];
        }
        if (p < j) d -= lj[p] * lj[p];
        d += d1;
        if (!(ajj > WBC_R(0.0)) || !(d > tol * ajj) || !isfinite(d)) return WBC_LINALG_NOT_POSITIVE_DEFINITE;
        lj[j] = wbc_sqrt(d);
        inv = WBC_R(1.0) / lj[j];
        for (i = j + 1; i + 3 < n; i += 4) {
            wbc_real *l0 = A + ix(i, 0, n), *l1 = l0 + n, *l2 = l1 + n, *l3 = l2 + n;
            wbc_real sv[4];
            dots4(j, lj, l0, n, sv);
            l0[j] = (l0[j] - sv[0]) * inv;
            l1[j] = (l1[j] - sv[1]) * inv;
            l2[j] = (l2[j] - sv[2]) * inv;
            l3[j] = (l3[j] - sv[3]) * inv;
        }
        for (; i < n; ++i) {
            wbc_real *li = A + ix(i, 0, n);
            wbc_real s = li[j];
            for (p = 0; p < j; ++p) s -= li[p] * lj[p];
            li[j] = s * inv;
        }
    }
    for (j = 0; j < n; ++j)
        for (p = j + 1; p < n; ++p) A[ix(j, p, n)] = 0;
    return WBC_LINALG_OK;
}

int wbc_la_chol(int n, wbc_real *A)
{
    if (bad_size(n)) return WBC_LINALG_INVALID_SIZE;
    if (n == 0) return WBC_LINALG_OK;
    if (A == NULL) return WBC_LINALG_NULL_INPUT;
    if (!lower_finite(n, A)) return WBC_LINALG_NONFINITE_INPUT;
    return chol_raw(n, A);
}

/* Checks shared by the triangular solves: L (n x n), B with n*k entries. */
static int trsm_check(int n, int k, const wbc_real *L, const wbc_real *B)
{
    if (bad_size(n) || bad_size(k)) return WBC_LINALG_INVALID_SIZE;
    if ((size_t)n * (size_t)k == 0) return 1; /* empty: nothing to do */
    if (L == NULL || B == NULL) return WBC_LINALG_NULL_INPUT;
    if (bad_diag(n, L)) return WBC_LINALG_SINGULAR;
    return WBC_LINALG_OK;
}

/* L X = B, B (n x k): forward substitution on rows of B. */
static void trsm_ln_raw(int n, int k, const wbc_real *L, wbc_real *B)
{
    int i, p, c;
    for (i = 0; i < n; ++i) {
        wbc_real *bi = B + ix(i, 0, k);
        wbc_real inv;
        const wbc_real *lp = NULL;
        wbc_real l0 = 0;
        for (p = 0; p < i; ++p) { /* the nonzero L_ip two rows per pass (same order) */
            wbc_real l = L[ix(i, p, n)];
            const wbc_real *bp = B + ix(p, 0, k);
            if (l == WBC_R(0.0)) continue;
            if (lp == NULL) {
                l0 = l;
                lp = bp;
                continue;
            }
            axpy2(k, -l0, lp, -l, bp, bi);
            lp = NULL;
        }
        if (lp != NULL) axpy1(k, -l0, lp, bi);
        inv = WBC_R(1.0) / L[ix(i, i, n)];
        for (c = 0; c < k; ++c) bi[c] *= inv;
    }
}

/* L' X = B, B (n x k): backward substitution, (L')_ip = L_pi. */
static void trsm_lt_raw(int n, int k, const wbc_real *L, wbc_real *B)
{
    int i, p, c;
    for (i = n - 1; i >= 0; --i) {
        wbc_real *bi = B + ix(i, 0, k);
        wbc_real inv;
        for (p = i + 1; p < n; ++p) {
            wbc_real l = L[ix(p, i, n)];
            const wbc_real *bp = B + ix(p, 0, k);
            if (l == WBC_R(0.0)) continue;
            axpy1(k, -l, bp, bi);
        }
        inv = WBC_R(1.0) / L[ix(i, i, n)];
        for (c = 0; c < k; ++c) bi[c] *= inv;
    }
}

/* X L = B, B (k x n): per row x, L' x' = b' (backward), by rows of L: once x_j is final,
 * x_i -= x_j L_ji for i < j (contiguous). */
static void trsm_rn_raw(int n, int k, const wbc_real *L, wbc_real *B)
{
    int r, j, i;
    for (r = 0; r < k; ++r) {
        wbc_real *x = B + ix(r, 0, n);
        for (j = n - 1; j >= 0; --j) {
            const wbc_real *lj = L + ix(j, 0, n);
            const wbc_real xj = x[j] / lj[j];
            x[j] = xj;
            if (xj == WBC_R(0.0)) continue;
            for (i = 0; i < j; ++i) x[i] -= xj * lj[i];
        }
    }
}

/* X L' = B, B (k x n): per row x, L x' = b' (forward). */
static void trsm_rt_raw(int n, int k, const wbc_real *L, wbc_real *B)
{
    int r, j, p;
    for (r = 0; r < k; ++r) {
        wbc_real *x = B + ix(r, 0, n);
        for (j = 0; j < n; ++j) {
            const wbc_real *lj = L + ix(j, 0, n);
            wbc_real s = x[j];
            for (p = 0; p < j; ++p) s -= lj[p] * x[p];
            x[j] = s / lj[j];
        }
    }
}

int wbc_la_trsm_ln(int n, int k, const wbc_real *L, wbc_real *B)
{
    int st = trsm_check(n, k, L, B);
    if (st != WBC_LINALG_OK) return st > 0 ? WBC_LINALG_OK : st;
    trsm_ln_raw(n, k, L, B);
    return WBC_LINALG_OK;
}

int wbc_la_chol_solve(int n, int k, const wbc_real *L, wbc_real *B)
{
    int st = trsm_check(n, k, L, B);
    if (st != WBC_LINALG_OK) return st > 0 ? WBC_LINALG_OK : st;
    trsm_ln_raw(n, k, L, B);
    trsm_lt_raw(n, k, L, B);
    return WBC_LINALG_OK;
}

/* wbc_la_chol_inverse without the argument checks (n > 0, positive finite diagonal). */
static void chol_inverse_raw(int n, const wbc_real *L, wbc_real *Ainv)
{
    int i, j, p;
    if (Ainv != L) {
        for (i = 0; i < n; ++i)
            for (j = 0; j <= i; ++j) Ainv[ix(i, j, n)] = L[ix(i, j, n)];
    }
    /* U = L^-T (upper, rows i bottom-up) over the strict upper triangle and the diagonal:
     * L' U = I gives U_i = (e_i - sum_{p>i} L_pi U_p) / L_ii, a sum of contiguous rows U_p (p > i,
     * already final). Row i reads column i of L (strict lower, intact) and replaces L_ii last. */
    for (i = n - 1; i >= 0; --i) {
        wbc_real *ui = Ainv + ix(i, 0, n);
        const wbc_real d = WBC_R(1.0) / ui[i];
        for (j = i + 1; j < n; ++j) ui[j] = 0;
        for (p = i + 1; p + 1 < n; p += 2) { /* two rows per pass */
            const wbc_real c = Ainv[ix(p, i, n)], c2 = Ainv[ix(p + 1, i, n)];
            const wbc_real *up = Ainv + ix(p, 0, n), *up2 = Ainv + ix(p + 1, 0, n);
            ui[p] += c * up[p];
            axpy2(n - p - 1, c, up + p + 1, c2, up2 + p + 1, ui + p + 1);
        }
        if (p < n) {
            ui[p] += Ainv[ix(p, i, n)] * Ainv[ix(p, p, n)];
        }
        for (j = i + 1; j < n; ++j) ui[j] *= -d;
        ui[i] = d;
    }
    /* A^-1 = U U': (U U')_ji = sum_{p>=j} U_ip U_jp for j >= i, contiguous dot products of rows, into
     * the strict lower triangle (L is no longer needed); row i of U is last read at step i, so the
     * diagonal entry replaces U_ii after it. */
    for (i = 0; i < n; i += 2) { /* rows i, i+1 of U against rows j, j+1: 2 x 2 dot products */
        const wbc_real *ui = Ainv + ix(i, 0, n), *vi = ui + n;
        wbc_real d0 = 0, d1 = 0, s10 = 0;
        if (i + 1 == n) {
            Ainv[ix(i, i, n)] = ui[i] * ui[i];
            break;
        }
        {
            wbc_real sv[4];
            dots22(n - i - 1, ui + i + 1, vi + i + 1, ui + i + 1, vi + i + 1, sv);
            d0 = ui[i] * ui[i] + sv[0];
            s10 = sv[1];
            d1 = sv[3];
        }
        for (j = i + 2; j + 1 < n; j += 2) {
            const wbc_real *uj = Ainv + ix(j, 0, n), *uk = uj + n;
            wbc_real sv[4];
            dots22(n - j - 1, ui + j + 1, vi + j + 1, uj + j + 1, uk + j + 1, sv);
            Ainv[ix(j, i, n)] = ui[j] * uj[j] + sv[0];
            Ainv[ix(j, i + 1, n)] = vi[j] * uj[j] + sv[1];
            Ainv[ix(j + 1, i, n)] = sv[2];
            Ainv[ix(j + 1, i + 1, n)] = sv[3];
        }
        if (j < n) {
            const wbc_real *uj = Ainv + ix(j, 0, n);
            Ainv[ix(j, i, n)] = ui[j] * uj[j];
            Ainv[ix(j, i + 1, n)] = vi[j] * uj[j];
        }
        Ainv[ix(i + 1, i, n)] = s10;
        Ainv[ix(i, i, n)] = d0;
        Ainv[ix(i + 1, i + 1, n)] = d1;
    }
    for (i = 0; i < n; ++i)
        for (j = 0; j < i; ++j) Ainv[ix(j, i, n)] = Ainv[ix(i, j, n)];
}

int wbc_la_chol_inverse(int n, const wbc_real *L, wbc_real *Ainv)
{
    if (bad_size(n)) return WBC_LINALG_INVALID_SIZE;
    if (n == 0) return WBC_LINALG_OK;
    if (L == NULL || Ainv == NULL) return WBC_LINALG_NULL_INPUT;
    if (bad_diag(n, L)) return WBC_LINALG_SINGULAR;
    chol_inverse_raw(n, L, Ainv);
    return WBC_LINALG_OK;
}

/* ---- Householder LQ ------------------------------------------------------------------ */

/* b (n) = H_j b for H_j = 1 - tau v v', v = [0 (j); 1; v_(j+1..n-1)]: one reflector on a row. */
static void reflect_row(int n, int j, const wbc_real *v, wbc_real tau, wbc_real *b)
{
    wbc_real s;
    int i;
    if (tau == WBC_R(0.0)) {
        return;
    }
    s = b[j];
    for (i = j + 1; i < n; ++i) {
        s += v[i] * b[i];
    }
    s *= tau;
    if (s == WBC_R(0.0)) {
        return;
    }
    b[j] -= s;
    for (i = j + 1; i < n; ++i) {
        b[i] -= s * v[i];
    }
}

int wbc_la_lq(int k, int n, wbc_real *A, wbc_real *tau)
{
    int i, j, rr;
    if (bad_size(n) || bad_size(k) || n < k) return WBC_LINALG_INVALID_SIZE;
    if (k == 0) return WBC_LINALG_OK;
    if (A == NULL || tau == NULL) return WBC_LINALG_NULL_INPUT;
    if (!wbc_la_all_finite(A, k * n)) return WBC_LINALG_NONFINITE_INPUT;
    for (j = 0; j < k; ++j) {
        /* reflector for x = A[j, j..]: x H = |x| e_1 */
        wbc_real *aj = A + ix(j, 0, n);
        wbc_real scale = 0, x1, sigma = 0, mu, v1, beta;
        for (i = j; i < n; ++i) {
            const wbc_real a = wbc_fabs(aj[i]);
            if (a > scale) scale = a;
        }
        if (scale == WBC_R(0.0)) { /* zero row: H = I, L_jj = 0 */
            tau[j] = 0;
            continue;
        }
        x1 = aj[j] / scale;
        for (i = j + 1; i < n; ++i) {
            const wbc_real a = aj[i] / scale;
            sigma += a * a;
        }
        if (sigma == WBC_R(0.0)) {
            /* x = x1 e_1: H = I if x1 >= 0, else H = I - 2 e_1 e_1' (sign flip) */
            for (i = j + 1; i < n; ++i) aj[i] = 0;
            beta = x1 >= WBC_R(0.0) ? WBC_R(0.0) : WBC_R(2.0);
            tau[j] = beta;
            if (beta != WBC_R(0.0)) {
                for (rr = j + 1; rr < k; ++rr) reflect_row(n, j, aj, beta, A + ix(rr, 0, n));
                aj[j] = -aj[j];
            }
            continue;
        }
        mu = wbc_sqrt(x1 * x1 + sigma);
        v1 = x1 <= WBC_R(0.0) ? x1 - mu : -sigma / (x1 + mu);
        beta = WBC_R(2.0) * v1 * v1 / (sigma + v1 * v1);
        for (i = j + 1; i < n; ++i) aj[i] = (aj[i] / scale) / v1;
        tau[j] = beta;
        for (rr = j + 1; rr < k; ++rr) reflect_row(n, j, aj, beta, A + ix(rr, 0, n));
        aj[j] = mu * scale;
    }
    return WBC_LINALG_OK;
}

int wbc_la_lq_null_rows(int k, int n, const wbc_real *LQ, const wbc_real *tau, wbc_real *P)
{
    int i, j;
    if (bad_size(n) || bad_size(k) || n < k) return WBC_LINALG_INVALID_SIZE;
    if (n == k) return WBC_LINALG_OK;
    if (P == NULL || (k > 0 && (LQ == NULL || tau == NULL))) return WBC_LINALG_NULL_INPUT;
    if (k > 0 && (P == LQ || P == tau)) return WBC_LINALG_ALIASED;
    /* row i of P is (Q e_(k+i))' = (H_0 ... H_(k-1) e_(k+i))' */
    for (i = 0; i < n - k; ++i) {
        wbc_real *b = P + ix(i, 0, n);
        for (j = 0; j < n; ++j) b[j] = 0;
        b[k + i] = WBC_R(1.0);
        for (j = k - 1; j >= 0; --j) reflect_row(n, j, LQ + ix(j, 0, n), tau[j], b);
    }
    return WBC_LINALG_OK;
}

/* ---- pseudo-inverses ----------------------------------------------------------------- */

/* Doubles of work of wbc_la_pinv for A (m x n): the factor of A A' + lambda^2 I. */
static size_t pinv_work(int m, int n)
{
    if (bad_size(m) || bad_size(n)) return 0;
    return (size_t)m * (size_t)m;
}

int wbc_la_pinv(int m, int n, const wbc_real *A, wbc_real lambda, wbc_real *Apinv, wbc_real *work,
                size_t work_size)
{
    int i, j, p;
    wbc_real l2;
    int st;
    if (bad_size(m) || bad_size(n)) return WBC_LINALG_INVALID_SIZE;
    if ((size_t)m * (size_t)n == 0) return WBC_LINALG_OK;
    if (A == NULL || Apinv == NULL || work == NULL) return WBC_LINALG_NULL_INPUT;
    if (work_size < pinv_work(m, n)) return WBC_LINALG_WORK_TOO_SMALL;
    if (A == (const wbc_real *)Apinv || work == Apinv || (const wbc_real *)work == A)
        return WBC_LINALG_ALIASED;
    if (!isfinite(lambda) || !wbc_la_all_finite(A, m * n)) return WBC_LINALG_NONFINITE_INPUT;
    l2 = lambda * lambda;

    /* G = A A' + lambda^2 I, lower triangle */
    for (i = 0; i < m; ++i) {
        const wbc_real *ai = A + ix(i, 0, n);
        for (j = 0; j <= i; ++j) {
            const wbc_real *aj = A + ix(j, 0, n);
            wbc_real s = 0;
            for (p = 0; p < n; ++p) s += ai[p] * aj[p];
            work[ix(i, j, m)] = i == j ? s + l2 : s;
        }
    }
    st = wbc_la_chol(m, work);
    if (st != WBC_LINALG_OK) return st;
    /* Y = A' (n x m); Y G = A' -> (Y L) L' = A': solve Z L' = A', then Y L = Z */
    for (i = 0; i < n; ++i)
        for (j = 0; j < m; ++j) Apinv[ix(i, j, m)] = A[ix(j, i, n)];
    trsm_rt_raw(m, n, work, Apinv);
    trsm_rn_raw(m, n, work, Apinv);
    return WBC_LINALG_OK;
}

int wbc_la_damped_inv(int r, const wbc_real *X, wbc_real lambda, wbc_real *Xinv)
{
    int i, j, st;
    wbc_real l2;
    if (bad_size(r)) return WBC_LINALG_INVALID_SIZE;
    if (r == 0) return WBC_LINALG_OK;
    if (X == NULL || Xinv == NULL) return WBC_LINALG_NULL_INPUT;
    if (!isfinite(lambda) || !lower_finite(r, X)) return WBC_LINALG_NONFINITE_INPUT;
    l2 = lambda * lambda;
    for (i = 0; i < r; ++i) {
        for (j = 0; j <= i; ++j) {
            wbc_real v = X[ix(i, j, r)];
            Xinv[ix(i, j, r)] = i == j ? v + l2 : v;
        }
    }
    for (i = 0; i < r; ++i)
        if (!isfinite(Xinv[ix(i, i, r)])) return WBC_LINALG_NONFINITE_INPUT; /* X_ii + lambda^2 overflow */
    st = chol_raw(r, Xinv); /* X + lambda^2 I is finite */
    if (st != WBC_LINALG_OK) return st;
    chol_inverse_raw(r, Xinv, Xinv); /* the factor's diagonal is positive and finite */
    return WBC_LINALG_OK;
}

/* ---- SPD inverse by the reverse-order factor ---------------------------------------- */

#define SPD_LIST 64 /* factor rows k <= SPD_LIST keep their nonzero list on the stack */

int wbc_la_spd_inverse_rev(int n, wbc_real *A, wbc_real *work)
{
    int i, j, k, p, c;
    wbc_real tol;
    wbc_real *dorig;
    if (bad_size(n)) return WBC_LINALG_INVALID_SIZE;
    if (n == 0) return WBC_LINALG_OK;
    if (A == NULL || work == NULL) return WBC_LINALG_NULL_INPUT;
    if ((const wbc_real *)work == A) return WBC_LINALG_ALIASED;
    if (!lower_finite(n, A)) return WBC_LINALG_NONFINITE_INPUT;
    tol = WBC_R(4.0) * (wbc_real)(n + 1) * WBC_EPSILON;
    dorig = work + ix(n - 1, 0, n); /* the last row of work: the original diagonal */
    for (k = 0; k < n; ++k) dorig[k] = A[ix(k, k, n)];

    /* A = L' L, L lower, from the last row up: row k of L is row k of the updated A over its
     * pivot, then the leading block loses L_k:' L_k: on the nonzero positions of row k only: their
     * list and values compacted on the stack (k <= SPD_LIST), else the list in work[0..c) as
     * doubles; the same updates in the same order either way */
    for (k = n - 1; k >= 0; --k) {
        wbc_real *lk = A + ix(k, 0, n);
        const wbc_real d = lk[k];
        wbc_real inv;
        if (!(dorig[k] > WBC_R(0.0)) || !(d > tol * dorig[k]) || !isfinite(d))
            return WBC_LINALG_NOT_POSITIVE_DEFINITE;
        lk[k] = wbc_sqrt(d);
        inv = WBC_R(1.0) / lk[k];
        if (k <= SPD_LIST) {
            int idx[SPD_LIST];
            wbc_real lv[SPD_LIST];
            for (i = 0, c = 0; i < k; ++i) {
                if (lk[i] != WBC_R(0.0)) {
                    lk[i] *= inv;
                    lv[c] = lk[i];
                    idx[c++] = i;
                }
            }
            for (p = 0; p < c; ++p) {
                wbc_real *ai = A + ix(idx[p], 0, n);
                const wbc_real f = lv[p];
                for (j = 0; j <= p; ++j) ai[idx[j]] -= f * lv[j];
            }
            continue;
        }
        for (i = 0, c = 0; i < k; ++i) {
            if (lk[i] != WBC_R(0.0)) {
                lk[i] *= inv;
                work[c++] = (wbc_real)i;
            }
        }
        for (p = 0; p < c; ++p) {
            const int ip = (int)work[p];
            wbc_real *ai = A + ix(ip, 0, n);
            const wbc_real f = lk[ip];
            for (j = 0; j <= p; ++j) {
                const int jq = (int)work[j];
                ai[jq] -= f * lk[jq];
            }
        }
    }
    /* V = L^-1 (lower) into work, rows ascending: V_i = e_i / L_ii - sum_{p<i} (L_ip / L_ii) V_p, V_p
     * nonzero on 0..p only (full rows kept zero beyond), the nonzero L_ip two at a time */
    for (i = 0; i < n; ++i) {
        const wbc_real *li = A + ix(i, 0, n);
        wbc_real *vi = work + ix(i, 0, n);
        const wbc_real inv = WBC_R(1.0) / li[i];
        const wbc_real *v0 = NULL;
        wbc_real c0 = 0;
        for (j = 0; j < n; ++j) vi[j] = 0;
        vi[i] = inv;
        for (p = 0; p < i; ++p) {
            if (li[p] == WBC_R(0.0)) continue;
            if (v0 == NULL) {
                v0 = work + ix(p, 0, n);
                c0 = -li[p] * inv;
                continue;
            }
            axpy2(p + 1, c0, v0, -li[p] * inv, work + ix(p, 0, n), vi);
            v0 = NULL;
        }
        if (v0 != NULL) axpy1(i, c0, v0, vi);
    }
    /* V' into the upper triangle of A (L is no longer needed): row p of A = column p of V */
    for (i = 0; i < n; ++i) {
        const wbc_real *vi = work + ix(i, 0, n);
        for (p = 0; p <= i; ++p) A[ix(p, i, n)] = vi[p];
    }
    /* A^-1 = V V': row j, entries i >= j, is sum_{p<=j} V_jp (V')_p,i = the rows of V' for the
     * nonzero V_jp only (a tree: the ancestors of j), summed in work row j and stored to row and
     * column j of A; j descending, so the rows p <= j of V' are still intact when read */
    for (j = n - 1; j >= 0; --j) {
        wbc_real *mj = work + ix(j, 0, n);
        const wbc_real *r0 = NULL;
        wbc_real c0 = 0;
        for (i = j; i < n; ++i) mj[i] = 0;
        for (p = 0; p <= j; ++p) { /* the nonzero V_jp two at a time */
            const wbc_real vjp = A[ix(p, j, n)];
            if (vjp == WBC_R(0.0)) continue;
            if (r0 == NULL) {
                r0 = A + ix(p, j, n);
                c0 = vjp;
                continue;
            }
            axpy2(n - j, c0, r0, vjp, A + ix(p, j, n), mj + j);
            r0 = NULL;
        }
        if (r0 != NULL) axpy1(n - j, c0, r0, mj + j);
        for (i = j; i < n; ++i) A[ix(j, i, n)] = mj[i];
        for (i = j + 1; i < n; ++i) A[ix(i, j, n)] = mj[i];
    }
    return WBC_LINALG_OK;
}
