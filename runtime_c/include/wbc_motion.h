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

#define WBC_MOTION_MAX_N (WBC_MAX_NV + 6)

typedef enum {
    WBC_MOTION_OK = 0,
    WBC_MOTION_NULL_INPUT = -1,
    WBC_MOTION_BAD_SIZE = -2,
    WBC_MOTION_WORK_TOO_SMALL = -3,
    WBC_MOTION_NONFINITE_INPUT = -4,   /* NaN/inf in the state, the references or the system */
    WBC_MOTION_SINGULAR = -5,          /* the system has no unique solution (pivot below 1e-12 scale) */
    WBC_MOTION_KERNEL_FAILED = -6,
    WBC_MOTION_BAD_GENERATOR = -7,
    WBC_MOTION_BAD_QUATERNION = -8,    /* base quaternion norm beyond WBC_QUAT_NORM_TOL of 1 (wbc_tick.h) */
    WBC_MOTION_OUT_OF_RANGE = -9,      /* |v| or |base position| beyond the wbc_tick.h maxima */
    WBC_MOTION_NONFINITE_OUTPUT = -10  /* a result overflowed: out is zeroed */
} wbc_motion_status;

/* Which generator. */
typedef enum { WBC_MOTION_WHOLEBODY = 0, WBC_MOTION_WHEEL = 1 } wbc_motion_generator;

/* References of one tick (thesis Fig. 4.1 / 4.2). */
typedef struct {
    double com_vel[2], com_acc[2];          /* pdot_G^ref, pddot_G^ref along world x, y */
    double height_vel, height_acc;          /* rate and acceleration of p~_G[z] (CoM above the base, z_b) */
    double base_omega[3], base_omega_dot[3];/* omega_b^ref and its rate (base frame) */
    const double *joint_vel;                /* (n - 6) joint rate references, NULL: zero (the thesis) */
    const double *joint_acc;                /* (n - 6) or NULL: zero */
} wbc_motion_reference;

/* The desired whole-body motion. */
typedef struct {
    int status;                             /* wbc_motion_status */
    int generator;
    double upsilon[WBC_MOTION_MAX_N];       /* Y = [pdot_G, omega_G, v^d] (n + 6) */
    double upsilon_dot[WBC_MOTION_MAX_N];   /* [pddot_G, omegadot_G, vdot^d] */
    double wheel_vel[WBC_MAX_CONTACTS];     /* (nw) qdot_w^d, config.wheel_v order */
    double wheel_acc[WBC_MAX_CONTACTS];     /* (nw) qddot_w^d */
    double wheel_pos_next[WBC_MAX_CONTACTS];/* (nw) (4.15): q_w + dt qdot_w^d + dt^2/2 qddot_w^d */
    double com_rel[3], com_rel_vel[3];      /* actual p~_G = R_b'(p_G - p_b) and its rate (base frame) */
    double residual_vel, residual_acc;      /* max |row Y - rhs| over the exactly-imposed rows */
} wbc_motion_output;

/* Human-readable message for a status (never NULL). */
const char *wbc_motion_status_message(int status);

/* Bytes of work of wbc_motion_solve for N unknowns, mC exact and mA least-squares rows. */
size_t wbc_motion_solve_work_size(int N, int mC, int mA);

/*
 * Solve C Y = d (exact) with A Y ~ b (least squares) for two right-hand sides. C (mC x N), A (mA x N)
 * column-major; d (mC x 2), b (mA x 2), Y (N x 2) column-major (column 0 velocity, 1 acceleration).
 * mA = 0 and mC = N: plain LU. Returns a wbc_motion_status; on failure Y is zero.
 */
int wbc_motion_solve(int N, int mC, const double *C, const double *d, int mA, const double *A,
                     const double *b, double *Y, void *work, size_t work_size);

#ifdef __cplusplus
}
#endif

#endif /* WBC_MOTION_H */
