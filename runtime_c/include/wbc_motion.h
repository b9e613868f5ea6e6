/*
 * wbc_motion.h - the numeric half of the motion generators of thesis ch. 4 (wheeled rolling).
 *
 * The generated kernel NAME_motion(q, v, r_vel, r_acc) (codegen/motion.py) gives, from the actual
 * state and the references, the linear systems of both generators; this file solves them:
 *   whole-body generator (4.23)-(4.29):  Omega Y = b       (square: LU with partial pivoting;
 *                                                           otherwise the least-squares solve below)
 *   wheel generator (4.1)-(4.14):        C Y = d exactly, A Y ~ b in least squares (Moore-Penrose of
 *                                        (4.7)/(4.13)): the KKT system
 *                                        [A'A + rho 1, C'; C, 0] [Y; mu] = [A'b; d], rho = 1e-12 (1 +
 *                                        max diag A'A) (selects the smallest Y where the rows leave
 *                                        freedom), LU with partial pivoting.
 * Y = [pdot_G (3), omega_G (3), v (n)] at the velocity level, its rate at the acceleration level.
 * Matrices are COLUMN-MAJOR (CasADi's layout); both levels share the matrix, so one factorization
 * serves two right-hand sides (column 0: velocity, column 1: acceleration).
 * No malloc, no stdio, no global state.
 */
#ifndef WBC_MOTION_H
#define WBC_MOTION_H

#include <stddef.h>

#include "wbc_tick.h"

#ifdef __cplusplus
extern "C" {
#endif

/* wbc_motion_status, wbc_motion_generator, WBC_MOTION_MAX_N, wbc_motion_reference and wbc_motion_output
 * are declared in wbc_abi.h (codegen/abi.py). */

/* Human-readable message for a status (never NULL). */
const char *wbc_motion_status_message(int status);

/* Bytes of work of wbc_motion_solve for N unknowns, mC exact and mA least-squares rows. */
size_t wbc_motion_solve_work_size(int N, int mC, int mA);

/*
 * Solve C Y = d (exact) with A Y ~ b (least squares) for two right-hand sides. C (mC x N), A (mA x N)
 * column-major; d (mC x 2), b (mA x 2), Y (N x 2) column-major (column 0 velocity, 1 acceleration).
 * mA = 0 and mC = N: plain LU. Returns a wbc_motion_status; on failure Y is zero.
 */
int wbc_motion_solve(int N, int mC, const wbc_real *C, const wbc_real *d, int mA, const wbc_real *A,
                     const wbc_real *b, wbc_real *Y, void *work, size_t work_size);

#ifdef __cplusplus
}
#endif

#endif /* WBC_MOTION_H */
