/*
 * wbc_tick.h - one tick of the thesis' whole-body torque controllers, after the kinematics kernel.
 *
 * Port of sim_harness/oracle.py (the spec; read its docstring for the choices the thesis leaves
 * open). Controllers: pseudo-inverse PIC (3.13) with the QR (2.64)-(2.67), direct (2.57) or OSC
 * (2.63) projector; P-WQP (3.14)-(3.20); P-HQP (3.22)-(3.40); P-HWQP (Algorithm 1).
 *
 * Sizes: n = nv, na actuated joints, nc contacts, k = 3 nc contact rows, nf frame tasks,
 * m_t rows of task t. Spatial rows are [linear; angular].
 *
 * The kinematics / dynamics come from the generated CasADi kernel NAME_wbc_kernels(q, v), whose 17
 * outputs are dense COLUMN-MAJOR (wbc_kernel_outputs). Everything after it is
 * wbc_tick_from_kernels(). Internally all matrices are row-major (wbc_linalg.h).
 *
 * Memory: the caller owns everything. wbc_tick_work_size(config) bytes of work (8-byte aligned);
 * it also holds one wbc_qp warm-start buffer per level, so keep the same buffer from tick to
 * tick (zero it once before the first tick, or whenever the config changes).
 * No malloc, no stdio, no global mutable state.
 */
#ifndef WBC_TICK_H
#define WBC_TICK_H

#include <stddef.h>

#include "wbc_abi.h"

#ifdef __cplusplus
extern "C" {
#endif

/* RELAX of the reference: absolute relaxation of every inequality row (eps^0.38 of the type, like the
 * QP tolerances: wbc_real.h). */
#define WBC_TICK_RELAX WBC_PICK(1e-6, 2.2e-3f)

/* Largest state magnitudes accepted (a finite but absurd state is a sensor fault, not a state). */
#define WBC_MAX_ABS_POSITION WBC_R(1e6)   /* |base position| [m] */
#define WBC_MAX_ABS_JOINT WBC_R(1e9)      /* |joint coordinate| [rad, m]: a continuous joint's angle may grow
                                      (a wheel: 1e9 rad is 75 000 km at r = 0.075 m); wrap it beyond */
#define WBC_MAX_ABS_VELOCITY WBC_R(1e4)   /* |v_i| [m/s, rad/s] */

/* The base quaternion q[3..6] (x, y, z, w): a norm within WBC_QUAT_NORM_TOL of 1 is normalized before
 * use (an estimator's round-off), a norm farther from 1 is WBC_TICK_BAD_QUATERNION. */
#define WBC_QUAT_NORM_TOL WBC_R(1e-2)

/* Torque bound of joint i: |tau_i| <= tau_max_i + WBC_TICK_TAU_SLACK(tau_max_i) (the QP's relaxation
 * and tolerance); a torque beyond it is WBC_TICK_OUT_OF_RANGE. */
#define WBC_TICK_TAU_SLACK(tau_max) (WBC_PICK(1e-6, 2.2e-3f) * (tau_max) + WBC_R(2.0) * WBC_TICK_RELAX)

/* Status codes: 0 ok, < 0 failure. On every failure tau_out is all zeros (whenever tau_out is not NULL
 * and the size of tau_out is known: config->na for wbc_tick_from_kernels, NAME_NA for the generated
 * step), and info (when not NULL) is filled: status set, contact_forces zero. The one exception is
 * WBC_TICK_QP_FAILED of P-HQP / P-HWQP: tau_out holds the sum of the torques of the levels that were
 * solved (a failed level contributes nothing, the levels above it stand). Every level carries every
 * inequality row (3.39) on the accumulated torque, the torque limits included, so that sum is within
 * the actuator limits; it is checked against them like every other torque (WBC_TICK_OUT_OF_RANGE and
 * zero torque otherwise). P-WQP has one level: its failure gives zero torque. Never NaN, never the
 * previous tick's torque. */

/* The enums (wbc_tick_status, wbc_task_type, wbc_controller, wbc_projector), the WBC_MAX_* limits and
 * the structs wbc_config, wbc_kernel_outputs, wbc_reference, wbc_tick_settings, wbc_tick_info and
 * wbc_tick_views are declared in wbc_abi.h, generated from codegen/abi.py (docs/abi.md). */

/* sizeof(wbc_real) of this build: 8 (double) or 4 (WBC_REAL=float). */
extern const int wbc_real_size;
/* Human-readable message for a status code (never NULL). */
const char *wbc_tick_status_message(int status);

/* Default settings: P-HQP, QR projector, warm start on. */
void wbc_tick_default_settings(wbc_tick_settings *settings);

/* Check a config (sizes, indices, level order, finite non-negative gains and limits, min <= max).
 * Returns WBC_TICK_OK, WBC_TICK_NULL_INPUT or WBC_TICK_INVALID_CONFIG. */
int wbc_config_check(const wbc_config *config);

/* Bytes of work for config (0 if the config is invalid). */
size_t wbc_tick_work_size(const wbc_config *config);

/*
 * One tick after the kernel: tau_out (na) and info (may be NULL). q (nv + 1, Pinocchio's free-flyer
 * q with one angle per continuous joint), v (nv). settings NULL: defaults.
 * The contacts in stance and the tasks on are ref->contact_active / ref->task_active (NULL: every
 * contact; every task but the SWING tasks of contacts in stance); only those enter the tick
 * (wbc_active.c), info->contact_forces is in contact order with zeros for the others. A change of either
 * set since the last tick on this work buffer starts every QP level cold. The work buffer must persist
 * from tick to tick (it carries the warm starts and the last sets).
 */
int wbc_tick_from_kernels(const wbc_config *config, const wbc_kernel_outputs *kernels,
                          const wbc_real *q, const wbc_real *v, const wbc_reference *ref,
                          const wbc_tick_settings *settings, void *work, size_t work_size,
                          wbc_real *tau_out, wbc_tick_info *info);

/* The state check of a control tick: q (nq = nv + 1) and v (nv) finite, within WBC_MAX_ABS_POSITION /
 * WBC_MAX_ABS_VELOCITY, the base quaternion within WBC_QUAT_NORM_TOL of unit norm. q_out (nq) receives
 * q with the quaternion normalized (a bit-exact copy when its norm is exactly 1). Returns WBC_TICK_OK,
 * WBC_TICK_NULL_INPUT, WBC_TICK_NONFINITE_INPUT, WBC_TICK_OUT_OF_RANGE or WBC_TICK_BAD_QUATERNION. */
int wbc_tick_check_state(int nv, const wbc_real *q, const wbc_real *v, wbc_real *q_out);

/* Pointers to the intermediates of the last tick inside work (WBC_TICK_OK or an error); laid out for
 * every contact in stance and every task on (a tick with other sets leaves them in another layout). */
int wbc_tick_views_get(const wbc_config *config, void *work, size_t work_size,
                       wbc_tick_views *views);

#ifdef __cplusplus
}
#endif

#endif /* WBC_TICK_H */
