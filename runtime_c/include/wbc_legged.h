/*
 * wbc_legged.h - the numeric core of the legged motion generator of thesis section 5.3 (trotting and
 * walking quadrupeds). Plain numbers in, plain numbers out: the robot model (leg-CoM positions, L_i,
 * Q_i, inertias) is computed by the caller.
 *
 *   wbc_legged_profile_eval   base reference from connected degree-4 velocity Beziers (5.45)-(5.46)
 *   wbc_legged_bump_eval      the p_Gb_z bump of one step (5.49)-(5.52), Table 5.2 (time-scaled)
 *   wbc_gait_init / _tick     Algorithm 2, the trotting state machine (5.53)
 *   wbc_legged_composite      Pi_1..3 (5.62), (5.63a), (5.65a), Xi_1 (5.64), Xi_2 (5.66), w (5.61)
 *   wbc_legged_swing          walking (5.67) + (5.59)-(5.60); trotting (5.72)-(5.77): A_p, A_v = A_a
 *
 * Leg order. Every array of four legs is in the repository's contact order fl, fr, hl, hr
 * (WBC_LEG_FL..WBC_LEG_HR). The thesis orders S_control / S_contact as FL, FR, HR, HL: its
 * [0 1 0 1] (swing FL-HR, odd steps) is [0 1 1 0] here, its [1 0 1 0] (swing FR-HL) is [1 0 0 1].
 *
 * Frames (section 5.2.3): "base axes" are the base frame's; "CoM axes" are the CoM frame's, parallel
 * to the inertial frame; R_bG = ^bR_G maps CoM-axes coordinates to base axes (x_b = R_bG x_G).
 * p~ quantities are leg-CoM positions relative to the base origin, in base axes, and their time
 * derivatives in the base frame (5.27). Matrices are 3 x 3 row-major.
 *
 * All memory is the caller's; no malloc, no stdio, no global state. Every function returns a
 * wbc_legged_status; on failure every output is zero (a profile's outputs only when its dim is in
 * range) and the gait state is left untouched.
 */
#ifndef WBC_LEGGED_H
#define WBC_LEGGED_H

#include "wbc_real.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    WBC_LEGGED_OK = 0,
    WBC_LEGGED_NULL_INPUT = -1,        /* a required pointer is NULL */
    WBC_LEGGED_INVALID_ARGUMENT = -2,  /* a size, duration, mass, flag or leg set out of range */
    WBC_LEGGED_NONFINITE_INPUT = -3,   /* NaN or inf in an input */
    WBC_LEGGED_SINGULAR = -4,          /* A_p, A_v or ^bR_G Ibar_G numerically singular */
    WBC_LEGGED_NONFINITE_OUTPUT = -5   /* an output overflowed */
} wbc_legged_status;

/* Human-readable message for a status (never NULL). */
const char *wbc_legged_status_message(int status);

/* Legs, in the repository's contact order. */
enum { WBC_LEG_FL = 0, WBC_LEG_FR = 1, WBC_LEG_HL = 2, WBC_LEG_HR = 3 };

/* Locomotion mode, from the number of stance legs in S_control. */
typedef enum {
    WBC_LEGGED_STANCE = 0,             /* four stance legs */
    WBC_LEGGED_WALK = 1,               /* three stance legs, one swing leg (5.67) */
    WBC_LEGGED_TROT = 2                /* a diagonal pair swings (5.72)-(5.77) */
} wbc_legged_mode;

/* ---- (5.45)-(5.46): base reference from connected velocity Beziers ------------------------ */

#define WBC_LEGGED_MAX_DIM 6

/*
 * Segment j (j = 0..n_segments-1) lasts duration[j] and is the degree-4 Bezier velocity (5.45) with
 * P0 = P1 = the previous target (v0 for j = 0), P3 = P4 = velocity[j], P2 their mean (zero
 * acceleration at both ends, so the joins are C2 in position; the mean makes each ramp symmetric in
 * time). Position is the exact integral from p0 at t0; acceleration the derivative. Before t0 and
 * after the last segment the velocity is held constant (v0, resp. the last target).
 * The components are independent: dim = 3 for the base translation (x, y, z, inertial axes), and
 * a separate profile of the base angles (yaw, or roll-pitch-yaw) as section 5.3.4 prescribes.
 */
typedef struct {
    int dim;                           /* components, 1..WBC_LEGGED_MAX_DIM */
    int n_segments;                    /* >= 1 */
    wbc_real t0;                         /* start of segment 0 [s] */
    const wbc_real *duration;            /* (n_segments) [s], each > 0 */
    const wbc_real *velocity;            /* (n_segments x dim) row-major: the target of each segment */
    const wbc_real *v0;                  /* (dim) velocity before t0 */
    const wbc_real *p0;                  /* (dim) position at t0 */
} wbc_legged_profile;

/* p, v, a (dim each; any may be NULL) of the profile at time t. */
int wbc_legged_profile_eval(const wbc_legged_profile *profile, wbc_real t, wbc_real *p, wbc_real *v,
                            wbc_real *a);

/* ---- (5.49)-(5.52), Table 5.2: the p_Gb_z bump of one step ------------------------------------ */

/*
 * tau_h = 0.5 T_sw. Curve 1 (0 <= t - t_o <= tau_h) is the quintic position Bezier (5.50a) with
 * A0 = A1 = A2 = h_start, A3 = H + (H_Gb - H)/1.4, A4 = A5 = H_Gb. Curve 2 (tau_h < t - t_o <= T_sw)
 * is the quartic velocity Bezier (5.50b) with (Table 5.2 with its 1/tau_h time scaling)
 *   B0 = 5 (A5 - A4) / tau_h,  B1 = B0 + 20 (A5 - 2 A4 + A3) / (4 tau_h)   (C2 at t_m),
 *   B2 = B3 = B4 = [5 (H - A5) / tau_h - B0 - B1] / 3                      (its integral ends at H),
 * its position A5 + the exact integral. After T_sw, (5.52): p = H + B4 (t - t_o - T_sw) (v_Gb = B4,
 * the velocity at t_o + T_sw). Before t_o: h_start, at rest. h_start is the previous step's end value
 * (H for the first step).
 */
typedef struct {
    wbc_real H;                          /* normal p_Gb_z [m] */
    wbc_real H_Gb;                       /* bump peak (value at t_m) [m] */
    wbc_real h_start;                    /* p_Gb_z at lift-off t_o [m] */
    wbc_real T_sw;                       /* step period [s], > 0 */
} wbc_legged_bump;

/* Control points A (6) and B (5) of the bump (B in m/s). */
int wbc_legged_bump_points(const wbc_legged_bump *bump, wbc_real *A, wbc_real *B);

/* pva (3) = [p_Gb_z, its rate, its second rate] at phase = t - t_o. */
int wbc_legged_bump_eval(const wbc_legged_bump *bump, wbc_real phase, wbc_real *pva);

/* ---- Algorithm 2 (5.53): the trotting state machine --------------------------------------------- */

typedef struct {
    wbc_real T_b;                        /* start of the trot; before it, four-leg stance [s] */
    wbc_real T_sw;                       /* normal step period [s], > 0 */
    wbc_real sigma;                      /* a step ends at sigma T_sw at the latest, > 0 */
    wbc_real H;                          /* bump of the steps (wbc_legged_bump): normal p_Gb_z */
    wbc_real H_Gb;                       /* bump peak */
} wbc_gait_params;

typedef struct {
    int step;                          /* i, 1-based (step 1 swings FL-HR) */
    wbc_real t_o;                        /* lift-off time of step i */
    wbc_real h_start;                    /* p_Gb_z at t_o: the end value of step i - 1 */
    int s_control[4];                  /* last S_control (1 stance, 0 swing), repo order */
} wbc_gait_state;

typedef struct {
    int s_control[4];                  /* S_control (1 stance, 0 swing), repo order */
    int n_level;                       /* 1: centroidal task only (t < T_b); 2: + swing-leg task */
    int mode;                          /* wbc_legged_mode of s_control */
    int step;                          /* i after this tick */
    int switched;                      /* 1 if this tick ended step i - 1 (t_d(i-1) = t_o(i) = t) */
    wbc_real t_o;                        /* lift-off of step i */
    wbc_real phase;                      /* t - t_o: the argument of wbc_legged_bump_eval */
    wbc_real h_start;                    /* the bump's h_start for step i */
} wbc_gait_output;

/* The state at initialization: i = 1, t_o = T_b, h_start = H, four legs in stance. */
int wbc_gait_init(const wbc_gait_params *params, wbc_gait_state *state);

/*
 * One control tick of Algorithm 2 at time t with the contact sensors s_contact (4, each 0 or 1, repo
 * order). For t >= t_o: the parity's diagonal pair swings; three contacts after 0.6 T_sw: walking,
 * S_control = S_contact; four contacts after 0.6 T_sw, or t - t_o >= sigma T_sw: step i ends
 * (t_d = t), step i + 1 starts at t with h_start = the bump of step i at t. t < T_b: all stance.
 */
int wbc_gait_tick(const wbc_gait_params *params, wbc_gait_state *state, wbc_real t,
                  const int *s_contact, wbc_gait_output *out);

/* ---- (5.54)-(5.77): swing-leg motion ---------------------------------------------------------- */

/* One leg's actual state (section 5.2.2), base axes. */
typedef struct {
    wbc_real p[3];                       /* p~_i: leg CoM relative to the base origin */
    wbc_real pd[3];                      /* its rate */
    wbc_real pdd[3];                     /* its second rate (stance legs: from the contact constraint (5.30b)) */
    wbc_real Ibar[9];                    /* Ibar_i (3 x 3) row-major: angular inertia at the leg CoM */
    wbc_real L[9];                       /* L_i (3 x 3) row-major (5.29c): omega~_i = L_i p~dot_i */
    wbc_real Q[3];                       /* Q_i (5.29d): omega~dot_i = L_i p~ddot_i - Q_i */
} wbc_legged_leg;

/* The robot's actual state and the internal reference. p_G = (m_b c_b + m sum_i p_i) / m_G: (5.31b) with
 * the base CoM c_b off the base origin (m_b_c_b below); the angular terms need no change (Ibar_G and p_G
 * carry it). */
typedef struct {
    wbc_real m;                          /* leg mass (all four legs equal) [kg], > 0 */
    wbc_real m_G;                        /* robot mass [kg], > 0 */
    wbc_real R_bG[9];                    /* ^bR_G (3 x 3) row-major: CoM axes -> base axes */
    wbc_real p_G[3];                     /* p~_G: CoM relative to the base origin, base axes */
    wbc_real Ibar_G[9];                  /* Ibar_G (3 x 3) row-major, CoM axes (5.57) */
    wbc_real omega_b[3];                 /* base angular velocity, base axes */
    wbc_real domega_b[3];                /* its rate */
    wbc_real omega_G[3];                 /* actual centroidal angular velocity, CoM axes (in w (5.61)) */
    wbc_real e[3];                       /* e (5.43a), base axes, from the actual velocities */
    wbc_real p_Gb[3];                    /* reference p_Gb (5.49), inertial axes: [0, 0, p_Gb_z] */
    wbc_real dp_Gb[3];                   /* its rate */
    wbc_real ddp_Gb[3];                  /* its second rate */
    wbc_legged_leg leg[4];             /* repo order */
    wbc_real m_b_c_b[3];                 /* m_b c_b: the base mass times its CoM, base frame (zero: the base CoM at
                                        * its origin, as (5.31b) has it); (5.62) then reads
                                        * sum p~_sw = (m_G / m) ^bR_G p_Gb - m_b c_b / m - sum p~_st */
} wbc_legged_input;

/* The right-hand sides of section 5.3.7 for a stance set (base axes). */
typedef struct {
    wbc_real Pi1[3], Pi2[3], Pi3[3];     /* (5.62), (5.63a), (5.65a) */
    wbc_real s[3];                       /* (5.56), over the four legs */
    wbc_real w[3];                       /* (5.61) */
    wbc_real Xi1[3], Xi2[3];             /* (5.64), (5.66) */
    wbc_real sum_p[3], sum_v[3], sum_a[3]; /* the swing group: Pi_k - sum over stance legs */
} wbc_legged_composite;

/* Trotting parameters. */
typedef struct {
    wbc_real xi;                         /* (5.70): vertical ratio of the two swing legs (1 on flat ground) */
    wbc_real r_sw[2];                    /* (5.68): diagonal of r_sw (0.5, 0.5) */
    wbc_real B[4][3];                    /* B_sw of each leg (5.71), base axes, repo order */
    int walk_in_trot;                  /* 1: walking inside a trot keeps the trot relations (see below); 0: (5.67) */
} wbc_legged_trot_params;

typedef struct {
    int mode;                          /* wbc_legged_mode */
    int swing[2];                      /* trot: [sw_f, sw_h]; walk: [sw, -1]; stance: [-1, -1] */
    wbc_real p_sw[2][3];                 /* desired p~ of swing[k] */
    wbc_real v_sw[2][3];                 /* its rate */
    wbc_real a_sw[2][3];                 /* its second rate */
    wbc_real omega_G[3];                 /* desired centroidal angular velocity, CoM axes */
    wbc_real domega_G[3];                /* its rate */
    wbc_legged_composite comp;         /* the terms of section 5.3.7 used */
} wbc_legged_swing_output;

/* B_sw (3) of a leg (5.71): [+-l_r/2, +-w_r/2, h_r] (front +x, left +y; HR is [-l_r/2, -w_r/2, h_r]). */
int wbc_legged_hip_offset(int leg, wbc_real l_r, wbc_real w_r, wbc_real h_r, wbc_real *B);

/* The terms of section 5.3.7 for the stance legs of s_control (4, 1 stance, repo order). */
int wbc_legged_composite_terms(const wbc_legged_input *in, const int *s_control,
                               wbc_legged_composite *out);

/*
 * The desired swing-leg motion and omega_G, omegadot_G for s_control (4, repo order):
 *   four stance legs: no swing leg; ^bR_G Ibar_G omega_G = Xi_1 (and Xi_2) ((5.59)-(5.60));
 *   one swing leg (walking): (5.67), then (5.59)-(5.60);
 *   a diagonal pair (trotting): A_p (5.73), A_v (5.75), A_a = A_v (5.77), LU with partial pivoting
 *   (trot may be NULL otherwise).
 * Other sets are WBC_LEGGED_INVALID_ARGUMENT. Omega_i = Ibar_i L_i - m (^ip_G x) with
 * ^ip_G = p~_G - p~_i (5.38): the factor m of (5.59), which the printed (5.63b) drops.
 */
int wbc_legged_swing(const wbc_legged_input *in, const wbc_legged_trot_params *trot,
                     const int *s_control, wbc_legged_swing_output *out);

#ifdef __cplusplus
}
#endif

#endif /* WBC_LEGGED_H */
