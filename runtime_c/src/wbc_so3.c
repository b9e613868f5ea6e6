/*
 * wbc_so3.c - 3 x 3 rotations of the tick (row-major): products, inverse, log map, roll-pitch-yaw.
 */
#include "wbc_tick_internal.h"

#include <math.h>

#define PI_D WBC_R(3.14159265358979323846)

/* C = A B' (3 x 3). */
void wbc_mat3_mul_nt(const wbc_real *A, const wbc_real *B, wbc_real *C)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2];
        }
    }
}

/* y = A x (3 x 3). */
void wbc_mat3_vec(const wbc_real *A, const wbc_real *x, wbc_real *y)
{
    int i;
    for (i = 0; i < 3; ++i) {
        y[i] = A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
    }
}

/* y = A' x (3 x 3). */
void wbc_mat3_tvec(const wbc_real *A, const wbc_real *x, wbc_real *y)
{
    int i;
    for (i = 0; i < 3; ++i) {
        y[i] = A[i] * x[0] + A[3 + i] * x[1] + A[6 + i] * x[2];
    }
}

/* Rotation vector w with exp(S(w)) = R (Pinocchio log3). */
void wbc_so3_log(const wbc_real *R, wbc_real *w)
{
    const wbc_real tr = R[0] + R[4] + R[8];
    wbc_real c = WBC_R(0.5) * (tr - WBC_R(1.0)), theta, f;
    wbc_real ax[3];
    ax[0] = R[7] - R[5];
    ax[1] = R[2] - R[6];
    ax[2] = R[3] - R[1];
    if (c > WBC_R(1.0)) {
        c = WBC_R(1.0);
    } else if (c < -WBC_R(1.0)) {
        c = -WBC_R(1.0);
    }
    theta = wbc_acos(c);
    if (theta < WBC_R(1e-4)) {
        f = WBC_R(0.5) + theta * theta / WBC_R(12.0) + WBC_R(7.0) * theta * theta * theta * theta / WBC_R(720.0);
        w[0] = f * ax[0];
        w[1] = f * ax[1];
        w[2] = f * ax[2];
    } else if (PI_D - theta > WBC_PICK(1e-3, 5e-2f)) {
        /* acos near -1 loses half the digits (theta to ~sqrt(eps)): in float the axis formula below
         * takes over farther from pi, where theta / sin(theta) still has ~1e-2 relative accuracy */
        f = theta / (WBC_R(2.0) * wbc_sin(theta));
        w[0] = f * ax[0];
        w[1] = f * ax[1];
        w[2] = f * ax[2];
    } else {
        /* near pi: axis from the symmetric part */
        wbc_real a[3], d = WBC_R(1.0) - c;
        int i, imax = 0;
        for (i = 0; i < 3; ++i) {
            wbc_real s = (R[4 * i] - c) / d;
            a[i] = s > WBC_R(0.0) ? wbc_sqrt(s) : WBC_R(0.0);
            if (a[i] > a[imax]) {
                imax = i;
            }
        }
        for (i = 0; i < 3; ++i) {
            if (i != imax) {
                a[i] = (R[3 * imax + i] + R[3 * i + imax]) / (WBC_R(2.0) * d * a[imax]);
            }
        }
        if (a[0] * ax[0] + a[1] * ax[1] + a[2] * ax[2] < WBC_R(0.0)) {
            a[0] = -a[0];
            a[1] = -a[1];
            a[2] = -a[2];
        }
        w[0] = theta * a[0];
        w[1] = theta * a[1];
        w[2] = theta * a[2];
    }
}

/* Pinocchio matrixToRpy: R = Rz(y) Ry(p) Rx(r). */
void wbc_so3_to_rpy(const wbc_real *R, wbc_real *rpy)
{
    const wbc_real m = wbc_sqrt(R[7] * R[7] + R[8] * R[8]);
    const wbc_real p = wbc_atan2(-R[6], m);
    if (wbc_fabs(wbc_fabs(p) - WBC_R(0.5) * PI_D) < WBC_R(0.001)) {
        rpy[0] = 0;
        rpy[2] = wbc_atan2(-R[1], R[4]);
    } else {
        rpy[0] = wbc_atan2(R[7], R[8]);
        rpy[2] = wbc_atan2(R[3], R[0]);
    }
    rpy[1] = p;
}

/* 3x3 inverse by the adjugate (row-major); returns 0 if singular. */
int wbc_mat3_inv(const wbc_real *A, wbc_real *B)
{
    wbc_real det;
    B[0] = A[4] * A[8] - A[5] * A[7];
    B[1] = A[2] * A[7] - A[1] * A[8];
    B[2] = A[1] * A[5] - A[2] * A[4];
    B[3] = A[5] * A[6] - A[3] * A[8];
    B[4] = A[0] * A[8] - A[2] * A[6];
    B[5] = A[2] * A[3] - A[0] * A[5];
    B[6] = A[3] * A[7] - A[4] * A[6];
    B[7] = A[1] * A[6] - A[0] * A[7];
    B[8] = A[0] * A[4] - A[1] * A[3];
    det = A[0] * B[0] + A[1] * B[3] + A[2] * B[6];
    if (det == WBC_R(0.0) || !(wbc_fabs(det) < INFINITY)) {
        return 0;
    }
    {
        int i;
        for (i = 0; i < 9; ++i) {
            B[i] /= det;
        }
    }
    return 1;
}
