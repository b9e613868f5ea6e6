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

#ifdef __cplusplus
extern "C" {
#endif

/* Largest sizes accepted (fixed-size arrays of wbc_tick_info). */
#define WBC_MAX_NV 64
#define WBC_MAX_NA 64
#define WBC_MAX_CONTACTS 16
#define WBC_MAX_TASKS 16
#define WBC_MAX_FRAMES 8

/* RELAX of the reference: absolute relaxation of every inequality row. */
#define WBC_TICK_RELAX 1e-6

/* Largest state magnitudes accepted (a finite but absurd state is a sensor fault, not a state). */
#define WBC_MAX_ABS_POSITION 1e6   /* |base position| [m] */
#define WBC_MAX_ABS_JOINT 1e9      /* |joint coordinate| [rad, m]: a continuous joint's angle may grow
                                      (a wheel: 1e9 rad is 75 000 km at r = 0.075 m); wrap it beyond */
#define WBC_MAX_ABS_VELOCITY 1e4   /* |v_i| [m/s, rad/s] */

/* The base quaternion q[3..6] (x, y, z, w): a norm within WBC_QUAT_NORM_TOL of 1 is normalized before
 * use (an estimator's round-off), a norm farther from 1 is WBC_TICK_BAD_QUATERNION. */
#define WBC_QUAT_NORM_TOL 1e-2

/* Torque bound of joint i: |tau_i| <= tau_max_i + WBC_TICK_TAU_SLACK(tau_max_i) (the QP's relaxation
 * and tolerance); a torque beyond it is WBC_TICK_OUT_OF_RANGE. */
#define WBC_TICK_TAU_SLACK(tau_max) (1e-6 * (tau_max) + 2.0 * WBC_TICK_RELAX)

/* Status codes: 0 ok, < 0 failure. On every failure tau_out is all zeros (whenever tau_out is not NULL
 * and the size of tau_out is known: config->na for wbc_tick_from_kernels, NAME_NA for the generated
 * step), and info (when not NULL) is filled: status set, contact_forces zero. The one exception is
 * WBC_TICK_QP_FAILED of P-HQP / P-HWQP: tau_out holds the sum of the torques of the levels that were
 * solved (a failed level contributes nothing, the levels above it stand). Every level carries every
 * inequality row (3.39) on the accumulated torque, the torque limits included, so that sum is within
 * the actuator limits; it is checked against them like every other torque (WBC_TICK_OUT_OF_RANGE and
 * zero torque otherwise). P-WQP has one level: its failure gives zero torque. Never NaN, never the
 * previous tick's torque. */
typedef enum {
    WBC_TICK_OK = 0,
    WBC_TICK_NULL_INPUT = -1,          /* a required pointer is NULL */
    WBC_TICK_INVALID_CONFIG = -2,      /* sizes out of range, bad index, levels not sorted, a gain or
                                          limit not finite or negative, min > max... */
    WBC_TICK_WORK_TOO_SMALL = -3,      /* work_size < wbc_tick_work_size(config), or work not 8-byte
                                          aligned */
    WBC_TICK_NONFINITE_INPUT = -4,     /* NaN/inf in q, v, the reference or a kernel output */
    WBC_TICK_SINGULAR = -5,            /* M or J_c M^-1 J_c' not positive definite */
    WBC_TICK_QP_FAILED = -6,           /* a level's QP failed (see info.qp_status) */
    WBC_TICK_NONFINITE_OUTPUT = -7,    /* the torque or the implied contact force came out non-finite */
    WBC_TICK_INVALID_SETTINGS = -8,    /* unknown controller / projector */
    WBC_TICK_KERNEL_FAILED = -9,       /* the generated kernel returned non-zero */
    WBC_TICK_OUT_OF_RANGE = -10,       /* |v_i| > WBC_MAX_ABS_VELOCITY, |base position| >
                                          WBC_MAX_ABS_POSITION, |joint| > WBC_MAX_ABS_JOINT, or a torque
                                          beyond the actuator limit (the pseudo-inverse controller has
                                          no torque constraint) */
    WBC_TICK_BAD_QUATERNION = -11      /* | |quat| - 1 | > WBC_QUAT_NORM_TOL */
} wbc_tick_status;

/* Task types (reference.build_tasks). */
typedef enum {
    WBC_TASK_CENTROIDAL = 0, /* 6 rows: J_G (quadruped bodies), e = [CoM PD; -k_d k_G] */
    WBC_TASK_WHEELS = 1,     /* nw rows: wheel joint PD */
    WBC_TASK_FRAME = 2       /* 6 rows: frame pose PD, rotation-vector error */
} wbc_task_type;

/* Controllers and projectors. */
typedef enum { WBC_CTRL_PINV = 0, WBC_CTRL_PWQP = 1, WBC_CTRL_PHQP = 2, WBC_CTRL_PHWQP = 3 } wbc_controller;
typedef enum { WBC_PROJ_QR = 0, WBC_PROJ_DIRECT = 1, WBC_PROJ_OSC = 2 } wbc_projector;

/* Constant data of the robot and the controller (reference.ControlModel). Pointers are borrowed. */
typedef struct {
    int nv;                   /* n, velocity dimension (6 + joints) */
    int na;                   /* actuated joints */
    int nc;                   /* contacts */
    int nw;                   /* wheel joints */
    int nf;                   /* frame tasks (kernel frame outputs) */
    int ntask;                /* tasks, sorted by level (stable: file order inside a level) */
    const int *act_v;         /* (na) v index of each actuated joint (>= 6): S */
    const int *wheel_v;       /* (nw) v index of each wheel joint */
    const int *task_type;     /* (ntask) wbc_task_type */
    const int *task_level;    /* (ntask) non-decreasing */
    const double *task_weight;/* (ntask) > 0 */
    const int *task_frame;    /* (ntask) kernel frame index of a FRAME task (else ignored) */
    const double *q_lower;    /* (na) position limits, -INFINITY / +INFINITY for continuous joints */
    const double *q_upper;    /* (na) */
    const double *v_max;      /* (na) */
    const double *tau_max;    /* (na) */
    const double *wheel_rel_nominal; /* (3 nc) wheel centres in the base frame at q_stand (3.8) */
    double period;            /* dt [s] */
    double regularization;    /* epsilon of (3.14)/(3.22) */
    double damping;           /* delta: Lambda = (X + delta max diag X 1)^-1 */
    double friction;          /* mu */
    double base_pos_min[3], base_pos_max[3];  /* (3.19b) */
    double base_rpy_min[3], base_rpy_max[3];  /* (3.19c) */
    /* gains */
    double com_kp[3], com_kd[3], angmom_kd[3];
    double wheel_kp, wheel_kd;
    double base_rot_kp[3], base_rot_kd[3], base_pos_kp[3], base_pos_kd[3];
    double wheel_rel_kp[3], wheel_rel_kd[3];
    double frame_kp[6], frame_kd[6];
    double limit_kp, limit_kd, limit_margin;
    /* ch. 4 rolling on rough terrain */
    double rel_height_kp, rel_height_kd; /* (4.31) CoM height above the base along z_b, own impedance
                                            of the centroidal task */
    double level_z_kp, level_z_kd;       /* (4.34b) wheel centres 2..nc level with the first along z_b */
} wbc_config;

/* The 17 outputs of NAME_wbc_kernels(q, v), dense COLUMN-MAJOR, borrowed. */
typedef struct {
    const double *M;            /* (n x n) */
    const double *h;            /* (n) C + G */
    const double *Jc;           /* (3nc x n) */
    const double *Jc_dot_v;     /* (3nc) */
    const double *Rc;           /* (3 x 3nc) contact i: columns 3i..3i+2 = [t_c, b_c, u_c] */
    const double *J_G;          /* (6 x n) */
    const double *JG_dot_v;     /* (6) */
    const double *com;          /* (3) */
    const double *com_vel_k;    /* (6) [CoM velocity; k_G] */
    const double *R_b;          /* (3 x 3) */
    const double *p_b;          /* (3) */
    const double *wheel_rel;    /* (3 x nc) */
    const double *J_rel;        /* (3nc x n) */
    const double *frame_p;      /* (3 x nf) */
    const double *frame_R;      /* (3 x 3nf) */
    const double *frame_J;      /* (6nf x n) */
    const double *frame_Jdot_v; /* (6nf) */
} wbc_kernel_outputs;

/* The references of one tick (the keys of the reference's ref dict). Row-major 3x3 rotations. */
typedef struct {
    double com_pos[3], com_vel[3], com_acc[3];
    const double *wheel_pos;    /* (nw) */
    const double *wheel_vel;    /* (nw) */
    const double *wheel_acc;    /* (nw) */
    double base_rot[9];         /* desired base rotation (row-major) */
    double base_omega[3];       /* desired base angular velocity (base frame) */
    int has_base_pos;           /* 0: no base position impedance (3.7b) */
    double base_pos[3], base_vel[3];
    const double *wheel_rel;    /* (3 nc) or NULL: config.wheel_rel_nominal */
    /* frame tasks, indexed by kernel frame index; NULL arrays / 0 flags mean "current" / zero */
    const int *frame_has_pos;   /* (nf) or NULL */
    const int *frame_has_rot;   /* (nf) or NULL */
    const double *frame_pos;    /* (3 nf) */
    const double *frame_rot;    /* (9 nf) row-major per frame */
    const double *frame_vel;    /* (6 nf) or NULL (zero) */
    const double *frame_acc;    /* (6 nf) or NULL (zero) */
    /* ch. 4 */
    double com_ang_acc[3];      /* feed-forward of the centroidal task's angular rows (Ibar_G^-1 kdot_G) */
    int has_height;             /* 1: impedance (4.31) on p~_G[z] = e_z' R_b'(p_G - p_b) */
    double height, height_vel;  /* p~_G[z]^d and its rate */
} wbc_reference;

typedef struct {
    int controller;             /* wbc_controller */
    int projector;              /* wbc_projector (pinv, and W of (3.31)) */
    int qp_max_iter;            /* 0: wbc_qp default */
    int warm_start;             /* 1: warm-start each level from the previous tick */
} wbc_tick_settings;

typedef struct {
    int status;                           /* wbc_tick_status */
    int n_qp;                             /* QPs solved */
    int qp_status[WBC_MAX_TASKS];         /* wbc_qp_status per level */
    int qp_iterations[WBC_MAX_TASKS];
    double contact_forces[3 * WBC_MAX_CONTACTS]; /* (3nc) F_c implied by tau */
} wbc_tick_info;

/* Pointers into the work buffer of the intermediate results of the last tick (for tests).
 * wbc_tick_views_get also forms Jbar_c, N_c and N_pre there (the tick itself keeps Jbar_c' only). */
typedef struct {
    double *Minv;     /* (n x n) row-major */
    double *Lc;       /* (k x k) */
    double *Jbar_c;   /* (n x k) */
    double *N_c;      /* (n x n) */
    double *h_c;      /* (k) */
    int mtot;         /* sum of task rows */
    int row0[WBC_MAX_TASKS + 1]; /* first row of each task in the stacked arrays */
    double *J;        /* (mtot x n) task Jacobians */
    double *xdd;      /* (mtot) */
    double *tau_im;   /* (ntask x n) */
    double *J_pre;    /* (mtot x n) */
    double *Lam;      /* (ntask blocks of m_t x m_t, at row0[t] * 6 ... see lam0) */
    int lam0[WBC_MAX_TASKS]; /* offset of each task's Lambda in Lam */
    double *JbarT;    /* (mtot x n) */
    double *h_pre;    /* (mtot) */
    double *N_pre;    /* (ntask x n x n) */
    double *tau_ind;  /* (n) */
    double *Gamma;    /* (n) */
    double *W;        /* (na x n) */
} wbc_tick_views;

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
 */
int wbc_tick_from_kernels(const wbc_config *config, const wbc_kernel_outputs *kernels,
                          const double *q, const double *v, const wbc_reference *ref,
                          const wbc_tick_settings *settings, void *work, size_t work_size,
                          double *tau_out, wbc_tick_info *info);

/* The state check of a control tick: q (nq = nv + 1) and v (nv) finite, within WBC_MAX_ABS_POSITION /
 * WBC_MAX_ABS_VELOCITY, the base quaternion within WBC_QUAT_NORM_TOL of unit norm. q_out (nq) receives
 * q with the quaternion normalized (a bit-exact copy when its norm is exactly 1). Returns WBC_TICK_OK,
 * WBC_TICK_NULL_INPUT, WBC_TICK_NONFINITE_INPUT, WBC_TICK_OUT_OF_RANGE or WBC_TICK_BAD_QUATERNION. */
int wbc_tick_check_state(int nv, const double *q, const double *v, double *q_out);

/* Pointers to the intermediates of the last tick inside work (WBC_TICK_OK or an error). */
int wbc_tick_views_get(const wbc_config *config, void *work, size_t work_size,
                       wbc_tick_views *views);

#ifdef __cplusplus
}
#endif

#endif /* WBC_TICK_H */
