/*
 * wbc_trot.h - one tick of the legged motion generator of thesis section 5.3 on a quadruped's leg-CoM
 * model: the references of the P-HQP torque controller of section 5.4 (wbc_tick.h) from the plan, the
 * contact sensors and the actual state.
 *
 *   1. Algorithm 2 (wbc_gait_tick): S_control, the step's phase;
 *   2. the external references (5.45)-(5.48): base position x, y, z and yaw from velocity Beziers;
 *   3. the internal reference p_Gb = [0, 0, p_Gb_z] (5.49): the normal value H in four-foot stance, the
 *      bump of Table 5.2 during a step, (5.52) after T_sw;
 *   4. the CoM reference: S_xy p_G = S_xy p_b (5.47), p_G,z = p_b,z + p_Gb_z (5.44);
 *   5. the leg states of section 5.2.2 from NAME_leg_com (wbc_leg_com_outputs): p~_i, p~dot_i (5.27),
 *      L_i, Q_i (5.29), stance legs' p~ddot_i from the contact constraint at the desired base acceleration
 *      (5.30b); e (5.43a) with the exact rate of the legs' inertias and the base CoM off the base origin;
 *   6. the swing legs by walking (5.67) or trotting (5.73)-(5.77) (wbc_legged_swing).
 *
 * Foothold feedback (not in the thesis): the trot relations (5.62), (5.68) place the swing legs from the
 * actual stance legs, so the feet follow the base but never lead it; pushed sideways while two diagonal
 * feet stand on a line, the robot has no moment about that line to resist with and falls (measured on
 * QuadISIR: a 150 N lateral push at 0.5 m/s). During a trot the two swing feet are placed
 * d = -(foothold_kp e_p + foothold_kv e_v) further (base axes x, y), e_p = p_b^d - p_b and
 * e_v = v_b^d - v_b the base's horizontal errors in base axes, each component clipped to +-foothold_max: the landing line then passes through the
 * centre of pressure that the CoM task's feedback asks for (with kp = (h_G / g) com_kp / m_G and
 * kv = (h_G / g) com_kd / m_G, the linear-inverted-pendulum CoP of the feedback acceleration). Each swing
 * leg's CoM moves (S_c J_i^a)(J_foot,i^a)^-1 d (section 5.2.2's maps); their mean enters the swing solve as
 * (2 m / m_G) R_b (mean) added to p_Gb's horizontal part in (5.62), (5.68) only (the CoM reference (5.47)
 * is unchanged), its rates taken as zero. Zero gains: the thesis' generator.
 */
#ifndef WBC_TROT_H
#define WBC_TROT_H

#include "wbc_abi.h"
#include "wbc_legged.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    int nv;                            /* minimal velocity dimension */
    int leg_v[4][3];                   /* minimal v index of each leg's three joints */
    wbc_real m_leg;                      /* leg mass [kg] (four equal legs) */
    wbc_real m_G;                        /* robot mass [kg] */
    wbc_real base_mass;                  /* m_b [kg] */
    wbc_real base_com[3];                /* c_b, base frame [m] */
    wbc_real base_inertia[9];            /* Ibar_b about c_b, base axes, row-major */
    wbc_real T_b, T_sw, sigma;           /* Algorithm 2: trot start [s], step period [s], sigma */
    wbc_real bump;                       /* H_Gb - H [m] */
    wbc_real foothold_kp[2];             /* foothold feedback on the base position error, base x, y [m/m] (see above) */
    wbc_real foothold_kv[2];             /* foothold feedback on the base velocity error, base x, y [s] */
    wbc_real foothold_max[2];            /* |d| per base axis at most this [m] (the legs' reach) */
    wbc_legged_trot_params trot;       /* xi, r_sw, B (5.68)-(5.71) */
} wbc_trot_params;

typedef struct {
    wbc_legged_profile base;           /* dim 3: base position x, y, z (world) */
    wbc_legged_profile yaw;            /* dim 1: base yaw [rad] */
} wbc_trot_plan;

typedef struct {
    wbc_gait_state gait;               /* Algorithm 2 */
    int latched;                       /* H taken */
    wbc_real H;                          /* normal p_Gb_z [m] */
} wbc_trot_state;

typedef struct {
    int s_control[4];                  /* 1 stance, 0 swing: reference.contact_active */
    int n_level;                       /* 1 before T_b, 2 after */
    int mode;                          /* wbc_legged_mode */
    int step;                          /* Algorithm 2's i */
    int switched;                      /* 1 if a step ended this tick */
    wbc_real base_pos[3], base_vel[3], base_acc[3];   /* world */
    wbc_real yaw[3];                     /* yaw, its rate and second rate */
    wbc_real p_Gb_z[3];                  /* p_Gb_z reference and its rates */
    wbc_real com_pos[3], com_vel[3], com_acc[3];      /* world */
    wbc_real base_rot[9];                /* Rz(yaw), row-major */
    wbc_real base_omega[3];              /* desired base angular velocity, base frame */
    wbc_real com_ang_vel[3], com_ang_acc[3];          /* omega_G^d and its rate, world axes */
    wbc_real leg_pos[12], leg_vel[12], leg_acc[12];   /* base axes: the swing legs' desired, the stance legs' actual */
    wbc_real leg_now[12];                /* every leg's actual CoM p~_i, base axes */
    wbc_real H;                          /* the latched normal p_Gb_z (0 before T_b) */
} wbc_trot_output;

/* The state before the first tick. Returns a wbc_legged_status. */
int wbc_trot_init(const wbc_trot_params *params, wbc_trot_state *state);

/*
 * One tick at time t: s_contact (4, 0/1), p_b the base position (3, world), v the minimal velocity (params->nv), K the leg-CoM kernel at the
 * same state. Returns a wbc_legged_status; on failure every output is zero except s_control (all stance)
 * and the state is left as it was.
 */
int wbc_trot_step(const wbc_trot_params *params, const wbc_trot_plan *plan, wbc_trot_state *state, wbc_real t,
                  const int *s_contact, const wbc_real *p_b, const wbc_real *v, const wbc_leg_com_outputs *K,
                  wbc_trot_output *out);

#ifdef __cplusplus
}
#endif

#endif /* WBC_TROT_H */
