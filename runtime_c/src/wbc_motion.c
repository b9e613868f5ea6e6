/*
 * wbc_motion.c - solves the linear systems of the ch. 4 motion generators (see wbc_motion.h).
 */
#include "wbc_motion.h"
#include "wbc_linalg.h"

#include <math.h>
#include <string.h>

static const char *const MESSAGES[] = {
    "ok", "NULL input", "bad size", "work buffer too small", "NaN or inf in the input",
    "the motion system is singular", "the generated motion kernel failed", "unknown generator",
    "base quaternion norm farther than WBC_QUAT_NORM_TOL from 1",
    "|v| or |base position| beyond WBC_MAX_ABS_VELOCITY / WBC_MAX_ABS_POSITION",
    "a motion output came out non-finite"};

const char *wbc_motion_status_message(int status)
{
    if (status > 0 || status < WBC_MOTION_NONFINITE_OUTPUT) return "unknown status";
    return MESSAGES[-status];
}

static int system_size(int N, int mC, int mA)
{
    return (mA == 0 && mC == N) ? N : N + mC;
}

size_t wbc_motion_solve_work_size(int N, int mC, int mA)
{
    int D;
    if (N <= 0 || N > WBC_MOTION_MAX_N || mC < 0 || mA < 0 || mC > 4 * WBC_MOTION_MAX_N ||
        mA > 4 * WBC_MOTION_MAX_N) {
        return 0;
    }
    D = system_size(N, mC, mA);
    return (size_t)D * (size_t)(D + 6) * sizeof(wbc_real) + (size_t)D * sizeof(int);
}

/* In-place LU with partial pivoting of the row-major D x D matrix K (unit-lower L below the diagonal,
 * U on and above it, row swaps in piv). Returns 0 or WBC_MOTION_SINGULAR. */
static int lu_factor(int D, wbc_real *K, int *piv)
{
    int i, j, k;
    wbc_real scale = 0;
    for (i = 0; i < D * D; ++i) scale = wbc_fmax(scale, wbc_fabs(K[i]));
    if (!(scale > WBC_R(0.0))) return WBC_MOTION_SINGULAR;
    for (k = 0; k < D; ++k) {
        int p = k;
        wbc_real best = wbc_fabs(K[k * D + k]);
        for (i = k + 1; i < D; ++i) {
            if (wbc_fabs(K[i * D + k]) > best) {
                best = wbc_fabs(K[i * D + k]);
                p = i;
            }
        }
        if (!(best > WBC_PICK(1e-12, 4.9e-6f) * scale)) return WBC_MOTION_SINGULAR; /* eps^0.77 (wbc_real.h) */
        piv[k] = p;
        if (p != k) {
            for (j = 0; j < D; ++j) {
                wbc_real t = K[k * D + j];
                K[k * D + j] = K[p * D + j];
                K[p * D + j] = t;
            }
        }
        for (i = k + 1; i < D; ++i) {
            wbc_real l = K[i * D + k] / K[k * D + k];
            wbc_real *ri = K + i * D;
            const wbc_real *rk = K + k * D;
            K[i * D + k] = l;
            if (l == WBC_R(0.0)) continue;
            for (j = k + 1; j < D; ++j) ri[j] -= l * rk[j];
        }
    }
    return WBC_MOTION_OK;
}

/* Solve with the factors of lu_factor for the two right-hand sides R (D x 2, row-major), in place. */
static void lu_apply(int D, const wbc_real *K, const int *piv, wbc_real *R)
{
    int j, k;
    for (k = 0; k < D; ++k) {
        if (piv[k] != k) {
            for (j = 0; j < 2; ++j) {
                wbc_real t = R[k * 2 + j];
                R[k * 2 + j] = R[piv[k] * 2 + j];
                R[piv[k] * 2 + j] = t;
            }
        }
    }
    for (k = 1; k < D; ++k) {
        wbc_real s0 = R[k * 2], s1 = R[k * 2 + 1];
        for (j = 0; j < k; ++j) {
            s0 -= K[k * D + j] * R[j * 2];
            s1 -= K[k * D + j] * R[j * 2 + 1];
        }
        R[k * 2] = s0;
        R[k * 2 + 1] = s1;
    }
    for (k = D - 1; k >= 0; --k) {
        wbc_real s0 = R[k * 2], s1 = R[k * 2 + 1];
        for (j = k + 1; j < D; ++j) {
            s0 -= K[k * D + j] * R[j * 2];
            s1 -= K[k * D + j] * R[j * 2 + 1];
        }
        R[k * 2] = s0 / K[k * D + k];
        R[k * 2 + 1] = s1 / K[k * D + k];
    }
}

int wbc_motion_solve(int N, int mC, const wbc_real *C, const wbc_real *d, int mA, const wbc_real *A,
                     const wbc_real *b, wbc_real *Y, void *work, size_t work_size)
{
    int D, i, j, k, st;
    wbc_real *K, *R, rho = 0;
    int *piv;
    size_t need = wbc_motion_solve_work_size(N, mC, mA);
    if (Y == NULL || work == NULL || (mC > 0 && (C == NULL || d == NULL)) ||
        (mA > 0 && (A == NULL || b == NULL))) {
        return WBC_MOTION_NULL_INPUT;
    }
    if (need == 0) return WBC_MOTION_BAD_SIZE;
    memset(Y, 0, sizeof(wbc_real) * (size_t)(2 * N));
    if (work_size < need) return WBC_MOTION_WORK_TOO_SMALL;
    if (!wbc_la_all_finite(C, mC * N) || !wbc_la_all_finite(d, 2 * mC) || !wbc_la_all_finite(A, mA * N) ||
        !wbc_la_all_finite(b, 2 * mA)) {
        return WBC_MOTION_NONFINITE_INPUT;
    }
    D = system_size(N, mC, mA);
    K = (wbc_real *)work;
    R = K + (size_t)D * (size_t)D;
    piv = (int *)(R + 6 * D);
    if (D == N) {
        /* square: K = C (row-major copy of the column-major C) */
        for (i = 0; i < N; ++i) {
            for (j = 0; j < N; ++j) K[i * N + j] = C[j * mC + i];
            R[i * 2] = d[i];
            R[i * 2 + 1] = d[mC + i];
        }
    } else {
        /* KKT: [A'A + rho 1, C'; C, 0] [Y; mu] = [A'b; d] */
        wbc_real maxdiag = 0;
        memset(K, 0, sizeof(wbc_real) * (size_t)D * (size_t)D);
        for (i = 0; i < N; ++i) {
            for (j = i; j < N; ++j) {
                wbc_real s = 0;
                for (k = 0; k < mA; ++k) s += A[i * mA + k] * A[j * mA + k];
                K[i * D + j] = s;
                K[j * D + i] = s;
            }
            maxdiag = wbc_fmax(maxdiag, K[i * D + i]);
            R[i * 2] = 0;
            R[i * 2 + 1] = 0;
            for (k = 0; k < mA; ++k) {
                R[i * 2] += A[i * mA + k] * b[k];
                R[i * 2 + 1] += A[i * mA + k] * b[mA + k];
            }
        }
        rho = WBC_PICK(1e-12, 4.9e-6f) * (WBC_R(1.0) + maxdiag); /* eps^0.77 relative (wbc_real.h) */
        for (i = 0; i < N; ++i) K[i * D + i] += rho;
        for (i = 0; i < mC; ++i) {
            for (j = 0; j < N; ++j) {
                K[(N + i) * D + j] = C[j * mC + i];
                K[j * D + N + i] = C[j * mC + i];
            }
            R[(N + i) * 2] = d[i];
            R[(N + i) * 2 + 1] = d[mC + i];
        }
    }
    st = lu_factor(D, K, piv);
    if (st != WBC_MOTION_OK) return st;
    if (D == N) {
        lu_apply(D, K, piv, R);
    } else {
        /* proximal refinement Y_{k+1} = K_rho^-1 (rhs + rho [Y_k; 0]): removes the bias of rho (error
         * ~ (rho / sigma_min^2)^(k+1), sigma_min the smallest singular value of A on null(C)) */
        wbc_real *rhs = R + 2 * D, *T = rhs + 2 * D;
        int it;
        memcpy(rhs, R, sizeof(wbc_real) * (size_t)(2 * D));
        lu_apply(D, K, piv, R);
        for (it = 0; it < 2; ++it) {
            memcpy(T, rhs, sizeof(wbc_real) * (size_t)(2 * D));
            for (i = 0; i < 2 * N; ++i) T[i] += rho * R[i];
            lu_apply(D, K, piv, T);
            memcpy(R, T, sizeof(wbc_real) * (size_t)(2 * D));
        }
    }
    for (i = 0; i < N; ++i) {
        Y[i] = R[i * 2];
        Y[N + i] = R[i * 2 + 1];
    }
    if (!wbc_la_all_finite(Y, 2 * N)) {
        memset(Y, 0, sizeof(wbc_real) * (size_t)(2 * N));
        return WBC_MOTION_SINGULAR;
    }
    return WBC_MOTION_OK;
}
