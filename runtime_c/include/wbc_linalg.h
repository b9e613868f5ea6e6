/*
 * wbc_linalg.h - small dense linear algebra for the whole-body controller tick.
 * Layer prefix: wbc_la_ (functions), WBC_LA_ (flags), WBC_LINALG_ (status codes, limits).
 *
 * All matrices are dense, row-major, contiguous double arrays; "A (m x n)" means m rows of n
 * entries, A_ij at A[i*n + j]. Sizes are meant for n up to ~64 (naive loops, no blocking).
 * The caller owns all memory; the only function needing scratch is wbc_la_pinv (m*m doubles for
 * A (m x n)). No malloc, no stdio, no global mutable state.
 *
 * Every function that can fail returns an int status (wbc_linalg_status): 0 ok, < 0 failure.
 * Sizes may be 0 (an empty operation, returns 0); negative sizes or sizes above
 * WBC_LINALG_MAX_DIM return WBC_LINALG_INVALID_SIZE. A NULL pointer for a non-empty array
 * returns WBC_LINALG_NULL_INPUT. Output arrays are never touched when a size / pointer /
 * argument check fails.
 *
 * Non-finite inputs: the factorizations (Cholesky, LQ, pinv, damped inverse) check their
 * input and return WBC_LINALG_NONFINITE_INPUT; the products and triangular solves are plain
 * arithmetic (a NaN in gives a NaN out) - check inputs once with wbc_la_all_finite().
 *
 * Aliasing: outputs must not overlap inputs unless a function says "in place" / "may equal".
 * Exact pointer equality of an output with an input of a product is detected
 * (WBC_LINALG_ALIASED); partial overlaps are not and are undefined.
 */
#ifndef WBC_LINALG_H
#define WBC_LINALG_H

#include <stddef.h>

#include "wbc_real.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Largest accepted dimension (keeps every index product inside 32-bit size_t). */
#define WBC_LINALG_MAX_DIM 4096

/* Transpose flags of wbc_la_gemm / wbc_la_gemv. */
#define WBC_LA_NOTRANS 0
#define WBC_LA_TRANS 1

/* Status codes: 0 ok, < 0 failure. */
typedef enum {
    WBC_LINALG_OK = 0,
    WBC_LINALG_INVALID_SIZE = -1,            /* negative size, size > MAX_DIM, or n < k in LQ */
    WBC_LINALG_NULL_INPUT = -2,              /* required pointer is NULL */
    WBC_LINALG_NOT_POSITIVE_DEFINITE = -3,   /* Cholesky pivot <= 4 (n+1) eps a_jj (or <= 0) */
    WBC_LINALG_SINGULAR = -4,                /* triangular factor with a zero / non-finite diagonal */
    WBC_LINALG_NONFINITE_INPUT = -5,         /* NaN/inf in the input of a factorization */
    WBC_LINALG_WORK_TOO_SMALL = -6,          /* work_size below the required doubles */
    WBC_LINALG_ALIASED = -7,                 /* output pointer equals an input pointer */
    WBC_LINALG_INVALID_ARGUMENT = -8         /* bad transpose flag */
} wbc_linalg_status;

/* 1 if all n entries of x are finite (no NaN, no inf), else 0. n <= 0 gives 1; NULL with
 * n > 0 gives 0. */
int wbc_la_all_finite(const wbc_real *x, int n);

/* ---- products ------------------------------------------------------------------------ */

/*
 * C = alpha op(A) op(B) + beta C, op(X) = X or X' by transA / transB (WBC_LA_NOTRANS, WBC_LA_TRANS).
 * op(A) is (m x k): A is (m x k), or (k x m) if transposed. op(B) is (k x n): B is (k x n),
 * or (n x k) if transposed. C (m x n). beta == 0 never reads C (C may hold NaN);
 * beta == 1 is the accumulate form C += alpha op(A) op(B). C must not equal A or B.
 */
int wbc_la_gemm(int transA, int transB, int m, int k, int n, wbc_real alpha, const wbc_real *A,
                const wbc_real *B, wbc_real beta, wbc_real *C);

/* C (m x n) = A (m x k) B (k x n). */
int wbc_la_matmul(int m, int k, int n, const wbc_real *A, const wbc_real *B, wbc_real *C);

/* C (m x n) = A' B with A (k x m), B (k x n). */
int wbc_la_matmul_tn(int m, int k, int n, const wbc_real *A, const wbc_real *B, wbc_real *C);

/* C (m x n) = A B' with A (m x k), B (n x k). */
int wbc_la_matmul_nt(int m, int k, int n, const wbc_real *A, const wbc_real *B, wbc_real *C);

/* The lower triangle (j <= i) of C (m x m) = A B' with A, B (m x k), over the nonzero entries of each
 * row of A (each entry one sum in ascending p); the strict upper triangle of C is not written. For a
 * Gram matrix about to be factored (wbc_la_chol reads the lower triangle only). */
int wbc_la_matmul_nt_lower(int m, int k, const wbc_real *A, const wbc_real *B, wbc_real *C);

/* C (m x n) += alpha op(A) op(B)  (wbc_la_gemm with beta = 1). */
int wbc_la_matmul_acc(int transA, int transB, int m, int k, int n, wbc_real alpha,
                      const wbc_real *A, const wbc_real *B, wbc_real *C);

/*
 * y = alpha op(A) x + beta y with A (m x n). trans == WBC_LA_NOTRANS: x (n), y (m);
 * trans == WBC_LA_TRANS: x (m), y (n). beta == 0 never reads y. y must not equal x or A.
 */
int wbc_la_gemv(int trans, int m, int n, wbc_real alpha, const wbc_real *A, const wbc_real *x,
                wbc_real beta, wbc_real *y);

/* y (m) = A x, A (m x n), x (n). */
int wbc_la_matvec(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y);

/* y (n) = A' x, A (m x n), x (m). */
int wbc_la_matvec_t(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y);

/* y (m) += A x, A (m x n), x (n). */
int wbc_la_matvec_acc(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y);

/* y (n) += A' x, A (m x n), x (m). */
int wbc_la_matvec_t_acc(int m, int n, const wbc_real *A, const wbc_real *x, wbc_real *y);

/* ---- Cholesky ------------------------------------------------------------------------ */

/*
 * A = L L' in place: A (n x n) symmetric positive definite, only its lower triangle is read.
 * On success A holds L (lower, positive diagonal) with the strict upper triangle set to 0.
 * Fails with WBC_LINALG_NOT_POSITIVE_DEFINITE when a pivot d_j (= L_jj^2) is not above
 * 4 (n+1) DBL_EPSILON a_jj (a rounding-level pivot: numerically singular), or a_jj <= 0;
 * then A holds a partial factor. NaN/inf in the lower triangle: WBC_LINALG_NONFINITE_INPUT
 * (A untouched).
 * Limit (no pivoting): an exact rank deficiency is caught when it shows in a pivot, e.g. a
 * zero / duplicated row, or a row that is an O(1) combination of earlier rows; a singular
 * matrix whose null vector has a tiny last component can pass as PD (the factor is then
 * exact for a matrix within rounding of A, and its inverse is huge). Damp (wbc_la_damped_inv,
 * wbc_la_pinv with lambda > 0) when near-singularity is possible.
 */
int wbc_la_chol(int n, wbc_real *A);

/* Solve L L' X = B in place: L (n x n) from wbc_la_chol (lower triangle read), B (n x k)
 * overwritten by X. WBC_LINALG_SINGULAR (B untouched) if a diagonal entry of L is 0 or
 * not finite. */
int wbc_la_chol_solve(int n, int k, const wbc_real *L, wbc_real *B);

/* Ainv (n x n) = (L L')^-1, full symmetric, from the factor L (n x n, lower triangle read).
 * Ainv may equal L (in place: the factor is replaced by the inverse). */
int wbc_la_chol_inverse(int n, const wbc_real *L, wbc_real *Ainv);

/*
 * In place A (n x n) = A^-1 of a symmetric positive definite A (only its lower triangle is read),
 * full symmetric, by the reverse-order factor A = L' L (L lower, pivots from the last row up).
 * Exact zeros of A are skipped: a kinematic-tree mass matrix (parents numbered before children)
 * has no fill-in in this order, so the factor and L^-1 cost what the tree has, not n^3 / 3.
 * work: n*n doubles (must not be A). Pivot test as wbc_la_chol (d_k > 4 (n+1) DBL_EPSILON a_kk):
 * WBC_LINALG_NOT_POSITIVE_DEFINITE leaves A garbage. NaN/inf in the lower triangle:
 * WBC_LINALG_NONFINITE_INPUT (A untouched).
 */
int wbc_la_spd_inverse_rev(int n, wbc_real *A, wbc_real *work);

/* Triangular solve with L (n x n) lower (only the lower triangle is read), in place on B.
 * WBC_LINALG_SINGULAR (B untouched) if a diagonal entry of L is 0 or not finite. */
int wbc_la_trsm_ln(int n, int k, const wbc_real *L, wbc_real *B); /* L  X = B, B (n x k) */

/* ---- Householder LQ (thesis (2.64): J_c' = Q [R; 0], i.e. J_c = [R' 0] Q') -------------- */

/*
 * A (k x n), k <= n: A = [L 0] Q' with Q = H_0 H_1 ... H_{k-1} (n x n) orthogonal,
 * H_j = I - tau_j v_j v_j', v_j = [0 (j); 1; A[j, j+1..n-1]], and L (k x k) lower triangular
 * with diag(L) >= 0 (the reflector maps the row x to +|x| e_1, Parlett's stable formula): the QR
 * of A' (A' = Q [L'; 0]) computed on the rows of A. In place (compact form): on return the lower
 * triangle of A's first k columns is L, the entries right of the diagonal are the v_j tails;
 * tau (k) receives the tau_j.
 * NaN/inf in A: WBC_LINALG_NONFINITE_INPUT (A untouched). n < k: WBC_LINALG_INVALID_SIZE.
 */
int wbc_la_lq(int k, int n, wbc_real *A, wbc_real *tau);

/* P ((n - k) x n) = the last n - k columns of Q, transposed (orthonormal rows spanning the null
 * space of A: P A' = 0), from the compact LQ (k x n) and tau (k). */
int wbc_la_lq_null_rows(int k, int n, const wbc_real *LQ, const wbc_real *tau, wbc_real *P);

/* ---- pseudo-inverses ----------------------------------------------------------------- */

/*
 * Damped right pseudo-inverse  Apinv (n x m) = A' (A A' + lambda^2 I)^-1, A (m x n), via a
 * Cholesky factor of A A' + lambda^2 I (m x m, in work). lambda = 0: the exact right inverse
 * (A Apinv = I) for full row rank; WBC_LINALG_NOT_POSITIVE_DEFINITE if A A' + lambda^2 I is
 * numerically singular (rank-deficient A with lambda = 0). work: >= m*m doubles
 * (WBC_LINALG_WORK_TOO_SMALL otherwise). NaN/inf in A or lambda: WBC_LINALG_NONFINITE_INPUT.
 * Apinv must not equal A.
 */
int wbc_la_pinv(int m, int n, const wbc_real *A, wbc_real lambda, wbc_real *Apinv, wbc_real *work,
                size_t work_size);

/*
 * Damped inverse Xinv (r x r) = (X + lambda^2 I)^-1 of a symmetric positive semi-definite
 * X (r x r, lower triangle read), by Cholesky. Xinv is full symmetric and may equal X
 * (in place). WBC_LINALG_NOT_POSITIVE_DEFINITE if X + lambda^2 I is numerically singular
 * (then Xinv holds garbage). NaN/inf in X or lambda: WBC_LINALG_NONFINITE_INPUT.
 */
int wbc_la_damped_inv(int r, const wbc_real *X, wbc_real lambda, wbc_real *Xinv);

#ifdef __cplusplus
}
#endif

#endif /* WBC_LINALG_H */
