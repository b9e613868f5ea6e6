/*
 * wbc_trot.c - one tick of the legged motion generator of thesis section 5.3 on the leg-CoM model of
 * section 5.2 (see wbc_trot.h): Algorithm 2, the base and p_Gb references, the leg states, the swing legs.
 */
#include "wbc_trot.h"

#include "wbc_tick_internal.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

/* a x b (3), c may alias a or b (3 x 3 products: wbc_mat3_vec, wbc_mat3_tvec of wbc_so3.c) */
static void cross3(const wbc_real *a, const wbc_real *b, wbc_real *c)
{
    wbc_real c0 = a[1] * b[2] - a[2] * b[1], c1 = a[2] * b[0] - a[0] * b[2], c2 = a[0] * b[1] - a[1] * b[0];
    c[0] = c0;
    c[1] = c1;
    c[2] = c2;
}

/* x = A^-1 b for a 3 x 3 A (row-major) by Cramer's rule; 0 when |det| is below 1e-12 of the product of the
 * row norms (then x = 0). */
static int solve3(const wbc_real *A, const wbc_real *b, wbc_real *x)
{
    const wbc_real c0 = A[4] * A[8] - A[5] * A[7], c1 = A[5] * A[6] - A[3] * A[8], c2 = A[3] * A[7] - A[4] * A[6];
    const wbc_real det = A[0] * c0 + A[1] * c1 + A[2] * c2;
    wbc_real scale = WBC_R(1.0), y[3];
    int i;
    for (i = 0; i < 3; ++i) {
        scale *= wbc_sqrt(A[3 * i] * A[3 * i] + A[3 * i + 1] * A[3 * i + 1] + A[3 * i + 2] * A[3 * i + 2]);
    }
    if (!(wbc_fabs(det) > WBC_PICK(1e-12, 4.9e-6f) * scale)) { /* eps^0.77 (wbc_real.h) */
        x[0] = x[1] = x[2] = 0;
        return 0;
    }
    y[0] = (b[0] * c0 + A[1] * (A[5] * b[2] - b[1] * A[8]) + A[2] * (b[1] * A[7] - A[4] * b[2])) / det;
    y[1] = (A[0] * (b[1] * A[8] - A[5] * b[2]) + b[0] * c1 + A[2] * (A[3] * b[2] - b[1] * A[6])) / det;
    y[2] = (A[0] * (A[4] * b[2] - b[1] * A[7]) + A[1] * (b[1] * A[6] - A[3] * b[2]) + b[0] * c2) / det;
    for (i = 0; i < 3; ++i) x[i] = y[i];
    return 1;
}

/* Column-major (CasADi) element (r, c) of a matrix with `rows` rows. */
#define CM(A, rows, r, c) ((A)[(size_t)(c) * (size_t)(rows) + (size_t)(r)])

/* One leg's state of section 5.2.2 (wbc_legged_leg) and its absolute angular velocity omega_i (base axes).
 * a_b (6): the desired base acceleration, base frame; a stance leg's p~ddot from (5.30b), a swing leg's at
 * qddot = 0. Returns 0 when S_c J^a or the foot's J^a is singular. */
static int leg_state(const wbc_trot_params *par, const wbc_leg_com_outputs *K, const wbc_real *v, int i,
                     int stance, const wbc_real *a_b, wbc_legged_leg *leg, wbc_real *omega_i)
{
    const int n = par->nv, r6 = 24, r3 = 12;
    const int *cols = par->leg_v[i];
    wbc_real A[9], B[9], At[9], Bt[9], qd[3], rhs[3], qdd[3], Jr[6];
    int r, c, j;
    for (r = 0; r < 3; ++r) {
        for (c = 0; c < 3; ++c) {
            A[3 * r + c] = CM(K->J_leg, r6, 6 * i + r, cols[c]);      /* S_c J_i^a */
            B[3 * r + c] = CM(K->J_leg, r6, 6 * i + 3 + r, cols[c]);  /* S_u J_i^a */
        }
        leg->p[r] = CM(K->p_leg, 3, r, i);
    }
    for (r = 0; r < 6; ++r) Jr[r] = K->Jdot_v_rel[6 * i + r];
    for (c = 0; c < 3; ++c) qd[c] = v[cols[c]];
    wbc_mat3_vec(A, qd, leg->pd);                                             /* (5.28a) */
    for (r = 0; r < 3; ++r) {
        wbc_real w = 0;
        for (j = 0; j < n; ++j) w += CM(K->J_leg, r6, 6 * i + 3 + r, j) * v[j];
        omega_i[r] = w;
        for (c = 0; c < 3; ++c) {
            leg->Ibar[3 * r + c] = CM(K->I_leg, 3, r, 3 * i + c);
            At[3 * c + r] = A[3 * r + c];
            Bt[3 * c + r] = B[3 * r + c];
        }
    }
    /* L_i = (S_u J^a)(S_c J^a)^-1 (5.29c): A' L' = B', column by column */
    for (c = 0; c < 3; ++c) {
        wbc_real col[3], x[3];
        for (r = 0; r < 3; ++r) col[r] = Bt[3 * r + c];
        if (!solve3(At, col, x)) return 0;
        for (r = 0; r < 3; ++r) leg->L[3 * c + r] = x[r];
    }
    /* Q_i (5.29d) with coordinate derivatives in base axes: L S_c Jdot^a qdot - S_u Jdot^a qdot */
    wbc_mat3_vec(leg->L, Jr, leg->Q);
    for (r = 0; r < 3; ++r) leg->Q[r] -= Jr[3 + r];
    for (c = 0; c < 3; ++c) qdd[c] = 0;
    if (stance) {   /* (5.30b): J_foot^b a_b + J_foot^a qddot_a + Jdot_foot v = 0 */
        wbc_real F[9];
        for (r = 0; r < 3; ++r) {
            wbc_real s = K->Jdot_v_foot[3 * i + r];
            for (j = 0; j < 6; ++j) s += CM(K->J_foot, r3, 3 * i + r, j) * a_b[j];
            rhs[r] = -s;
            for (c = 0; c < 3; ++c) F[3 * r + c] = CM(K->J_foot, r3, 3 * i + r, cols[c]);
        }
        if (!solve3(F, rhs, qdd)) return 0;
    }
    wbc_mat3_vec(A, qdd, leg->pdd);
    for (r = 0; r < 3; ++r) leg->pdd[r] += Jr[r];
    return 1;
}

/* e (5.43a), generalised to a base CoM c_b off the base origin and to legs whose inertia changes
 * (Ibar_i-dot omega_i): the velocity-only part of the angular-momentum rate, base axes. */
static void bias_e(const wbc_trot_params *par, const wbc_leg_com_outputs *K, const wbc_real *v,
                   const wbc_legged_leg *legs, const wbc_real (*omega)[3], wbc_real *e)
{
    const wbc_real *w = v + 3, *pG = K->p_G_base, *c_b = par->base_com;
    wbc_real t[3], u[3], d[3];
    int i, k;
    wbc_mat3_vec(par->base_inertia, w, t);
    cross3(w, t, e);
    cross3(w, c_b, t);
    cross3(w, t, u);
    for (k = 0; k < 3; ++k) {
        u[k] *= par->base_mass;
        d[k] = pG[k] - c_b[k];
    }
    cross3(d, u, t);
    for (k = 0; k < 3; ++k) e[k] -= t[k];
    for (i = 0; i < 4; ++i) {
        const wbc_legged_leg *l = &legs[i];
        wbc_mat3_vec(l->Ibar, omega[i], t);
        cross3(w, t, u);
        for (k = 0; k < 3; ++k) e[k] += u[k] + K->Idot_w_leg[3 * i + k];
        cross3(w, l->p, t);
        for (k = 0; k < 3; ++k) t[k] = par->m_leg * (t[k] + WBC_R(2.0) * l->pd[k]);
        cross3(w, t, u);
        for (k = 0; k < 3; ++k) d[k] = pG[k] - l->p[k];
        cross3(d, u, t);
        for (k = 0; k < 3; ++k) e[k] -= t[k];
    }
}

static void output_clear(wbc_trot_output *out)
{
    memset(out, 0, sizeof(*out));
    out->s_control[0] = out->s_control[1] = out->s_control[2] = out->s_control[3] = 1;
}

static int gains_ok(const wbc_real *k)
{
    return k[0] >= WBC_R(0.0) && k[1] >= WBC_R(0.0) && isfinite(k[0]) && isfinite(k[1]);
}

static int params_check(const wbc_trot_params *p)
{
    int i, c;
    if (p->nv < 18 || !(p->m_leg > WBC_R(0.0)) || !(p->m_G > WBC_R(4.0) * p->m_leg) || !(p->base_mass >= WBC_R(0.0)) ||
        !(p->T_sw > WBC_R(0.0)) || !(p->sigma > WBC_R(0.0)) || !isfinite(p->T_b) || !isfinite(p->bump) ||
        !isfinite(p->m_G) || !gains_ok(p->foothold_kp) || !gains_ok(p->foothold_kv) ||
        !gains_ok(p->foothold_max)) {
        return WBC_LEGGED_INVALID_ARGUMENT;
    }
    for (i = 0; i < 4; ++i) {
        for (c = 0; c < 3; ++c) {
            if (p->leg_v[i][c] < 6 || p->leg_v[i][c] >= p->nv) return WBC_LEGGED_INVALID_ARGUMENT;
        }
    }
    return WBC_LEGGED_OK;
}

int wbc_trot_init(const wbc_trot_params *params, wbc_trot_state *state)
{
    wbc_gait_params g;
    int st;
    if (params == NULL || state == NULL) return WBC_LEGGED_NULL_INPUT;
    st = params_check(params);
    if (st != WBC_LEGGED_OK) return st;
    g.T_b = params->T_b;
    g.T_sw = params->T_sw;
    g.sigma = params->sigma;
    g.H = 0;
    g.H_Gb = params->bump;
    st = wbc_gait_init(&g, &state->gait);
    if (st != WBC_LEGGED_OK) return st;
    state->latched = 0;
    state->H = 0;
    return WBC_LEGGED_OK;
}

/* The external and internal references of one tick (5.44)-(5.52): base position and yaw from the plan,
 * p_Gb_z (the actual one before T_b, H in four-foot stance, the bump of the step), the CoM and the base
 * orientation. y (3): the yaw, its rate and second rate. */
static int plan_references(const wbc_trot_params *par, const wbc_trot_plan *plan, const wbc_trot_state *next,
                           const wbc_gait_output *go, const wbc_real *Rb, const wbc_leg_com_outputs *K, wbc_real t,
                           wbc_real *y, wbc_trot_output *out)
{
    int k, st = wbc_legged_profile_eval(&plan->base, t, out->base_pos, out->base_vel, out->base_acc);
    if (st == WBC_LEGGED_OK) st = wbc_legged_profile_eval(&plan->yaw, t, &y[0], &y[1], &y[2]);
    if (st != WBC_LEGGED_OK) return st;
    if (!next->latched) {            /* before T_b: the actual p_Gb_z, so that the CoM reference is the base's */
        wbc_real pw[3];
        wbc_mat3_vec(Rb, K->p_G_base, pw);
        out->p_Gb_z[0] = pw[2];
        out->p_Gb_z[1] = out->p_Gb_z[2] = 0;
    } else if (go->mode == WBC_LEGGED_STANCE) {
        out->p_Gb_z[0] = next->gait.h_start;
        out->p_Gb_z[1] = out->p_Gb_z[2] = 0;
    } else {
        wbc_legged_bump b;
        b.H = next->H;
        b.H_Gb = next->H + par->bump;
        b.h_start = go->h_start;
        b.T_sw = par->T_sw;
        st = wbc_legged_bump_eval(&b, go->phase, out->p_Gb_z);
        if (st != WBC_LEGGED_OK) return st;
    }
    for (k = 0; k < 3; ++k) out->yaw[k] = y[k];
    out->base_rot[0] = wbc_cos(y[0]);
    out->base_rot[1] = -wbc_sin(y[0]);
    out->base_rot[3] = wbc_sin(y[0]);
    out->base_rot[4] = wbc_cos(y[0]);
    out->base_rot[8] = WBC_R(1.0);
    out->base_omega[2] = y[1];
    for (k = 0; k < 3; ++k) {                                   /* (5.44), (5.47) */
        out->com_pos[k] = out->base_pos[k];
        out->com_vel[k] = out->base_vel[k];
        out->com_acc[k] = out->base_acc[k];
    }
    out->com_pos[2] += out->p_Gb_z[0];
    out->com_vel[2] += out->p_Gb_z[1];
    out->com_acc[2] += out->p_Gb_z[2];
    return WBC_LEGGED_OK;
}

/* The swing solver's input (section 5.2.2, 5.3.6) from the leg-CoM kernel: the legs, the whole body, e,
 * the desired base acceleration a_b (6, base frame) and p_Gb. 0 when a leg's Jacobian is singular. */
static int generator_input(const wbc_trot_params *par, const wbc_leg_com_outputs *K, const wbc_real *v,
                           const wbc_real *Rb, const int *s_control, const wbc_real *a_b, const wbc_real *p_Gb_z,
                           wbc_legged_input *in)
{
    wbc_real omega[4][3];
    int i, k;
    memset(in, 0, sizeof(*in));
    in->m = par->m_leg;
    in->m_G = par->m_G;
    for (i = 0; i < 3; ++i) {
        for (k = 0; k < 3; ++k) {
            in->R_bG[3 * i + k] = Rb[3 * k + i];                    /* ^bR_G = R_b' (CoM axes = world) */
            in->Ibar_G[3 * i + k] = CM(K->I_G, 3, i, k);
        }
        in->p_G[i] = K->p_G_base[i];
        in->omega_b[i] = v[3 + i];
        in->domega_b[i] = a_b[3 + i];
        in->m_b_c_b[i] = par->base_mass * par->base_com[i];
    }
    for (i = 0; i < 4; ++i) {
        if (!leg_state(par, K, v, i, s_control[i], a_b, &in->leg[i], omega[i])) return 0;
    }
    solve3(in->Ibar_G, K->h_G + 3, in->omega_G);                 /* actual omega_G = Ibar_G^-1 k_G */
    bias_e(par, K, v, in->leg, (const wbc_real (*)[3])omega, in->e);
    in->p_Gb[2] = p_Gb_z[0];
    in->dp_Gb[2] = p_Gb_z[1];
    in->ddp_Gb[2] = p_Gb_z[2];
    return 1;
}

/* The foothold shift of one leg's CoM for a foot shift d (base axes): (S_c J^a)(J_foot^a)^-1 d. 0 when the
 * foot's J^a is singular (then no shift). */
static int leg_shift(const wbc_trot_params *par, const wbc_leg_com_outputs *K, int i, const wbc_real *d,
                     wbc_real *out)
{
    const int *cols = par->leg_v[i];
    wbc_real A[9], F[9], x[3];
    int r, c;
    for (r = 0; r < 3; ++r) {
        for (c = 0; c < 3; ++c) {
            A[3 * r + c] = CM(K->J_leg, 24, 6 * i + r, cols[c]);
            F[3 * r + c] = CM(K->J_foot, 12, 3 * i + r, cols[c]);
        }
    }
    if (!solve3(F, d, x)) return 0;
    wbc_mat3_vec(A, x, out);
    return 1;
}

/* The foothold feedback of wbc_trot.h during a trot: p_Gb[x, y] += (2 m / m_G) S_xy R_b (mean of the swing
 * legs' CoM shifts for d = -(kp e_p + kv e_v)). */
static void foothold_feedback(const wbc_trot_params *par, const wbc_leg_com_outputs *K, const wbc_real *Rb,
                              const wbc_real *p_b, const wbc_real *v, const wbc_trot_output *ref, const int *s_control,
                              wbc_legged_input *in)
{
    wbc_real e_w[3], e_p[3], v_ref[3], d[3], s[3], mean[3] = {WBC_R(0.0), WBC_R(0.0), WBC_R(0.0)}, w[3];
    int i, k, n = 0;
    for (k = 0; k < 3; ++k) e_w[k] = k < 2 ? ref->base_pos[k] - p_b[k] : WBC_R(0.0);
    wbc_mat3_tvec(Rb, e_w, e_p);
    wbc_mat3_tvec(Rb, ref->base_vel, v_ref);
    for (k = 0; k < 2; ++k) {
        const wbc_real dk = -(par->foothold_kp[k] * e_p[k] + par->foothold_kv[k] * (v_ref[k] - v[k]));
        d[k] = wbc_fmax(-par->foothold_max[k], wbc_fmin(par->foothold_max[k], dk));
    }
    d[2] = 0;
    for (i = 0; i < 4; ++i) {
        if (s_control[i] || !leg_shift(par, K, i, d, s)) continue;
        for (k = 0; k < 3; ++k) mean[k] += s[k];
        ++n;
    }
    if (n != 2) return;
    mean[2] = 0;
    wbc_mat3_vec(Rb, mean, w);
    for (k = 0; k < 2; ++k) in->p_Gb[k] += par->m_leg / par->m_G * w[k];   /* 2 m / m_G x (sum / 2) */
}

int wbc_trot_step(const wbc_trot_params *par, const wbc_trot_plan *plan, wbc_trot_state *state, wbc_real t,
                  const int *s_contact, const wbc_real *p_b, const wbc_real *v, const wbc_leg_com_outputs *K,
                  wbc_trot_output *out)
{
    wbc_trot_state next;
    wbc_gait_params g;
    wbc_gait_output go;
    wbc_legged_input in;
    wbc_legged_swing_output sw;
    wbc_real Rb[9], a_b[6], pdd_b[3], wv[3], y[3];
    int i, k, st;
    if (out == NULL) return WBC_LEGGED_NULL_INPUT;
    output_clear(out);
    if (par == NULL || plan == NULL || state == NULL || s_contact == NULL || p_b == NULL || v == NULL || K == NULL) {
        return WBC_LEGGED_NULL_INPUT;
    }
    st = params_check(par);
    if (st != WBC_LEGGED_OK) return st;
    for (k = 0; k < par->nv; ++k) {
        if (!isfinite(v[k])) return WBC_LEGGED_NONFINITE_INPUT;
    }
    for (k = 0; k < 3; ++k) {
        if (!isfinite(p_b[k])) return WBC_LEGGED_NONFINITE_INPUT;
    }
    next = *state;
    for (i = 0; i < 3; ++i) {
        for (k = 0; k < 3; ++k) Rb[3 * i + k] = CM(K->R_b, 3, i, k);
    }
    /* H: the actual p_Gb_z = e_z' R_b p~_G at the first tick of the trot */
    if (!next.latched && t >= par->T_b) {
        wbc_real pw[3];
        wbc_mat3_vec(Rb, K->p_G_base, pw);
        next.H = pw[2];
        next.latched = 1;
        next.gait.h_start = pw[2];
    }
    g.T_b = par->T_b;
    g.T_sw = par->T_sw;
    g.sigma = par->sigma;
    g.H = next.H;
    g.H_Gb = next.H + par->bump;
    st = wbc_gait_tick(&g, &next.gait, t, s_contact, &go);
    if (st == WBC_LEGGED_OK) st = plan_references(par, plan, &next, &go, Rb, K, t, y, out);
    if (st != WBC_LEGGED_OK) {
        output_clear(out);
        return st;
    }
    /* the desired base acceleration in the base frame: R_b' pddot_b - omega_b x v_b, R_b' [0 0 yaw''] */
    wbc_mat3_tvec(Rb, out->base_acc, pdd_b);
    cross3(v + 3, v, wv);
    for (k = 0; k < 3; ++k) {
        a_b[k] = pdd_b[k] - wv[k];
        wv[k] = k == 2 ? y[2] : WBC_R(0.0);
    }
    wbc_mat3_tvec(Rb, wv, a_b + 3);
    if (!generator_input(par, K, v, Rb, go.s_control, a_b, out->p_Gb_z, &in)) {
        output_clear(out);
        return WBC_LEGGED_SINGULAR;
    }
    if (go.mode == WBC_LEGGED_TROT) foothold_feedback(par, K, Rb, p_b, v, out, go.s_control, &in);
    st = wbc_legged_swing(&in, &par->trot, go.s_control, &sw);
    if (st != WBC_LEGGED_OK) {
        output_clear(out);
        return st;
    }
    for (i = 0; i < 4; ++i) {
        for (k = 0; k < 3; ++k) {
            out->leg_pos[3 * i + k] = out->leg_now[3 * i + k] = in.leg[i].p[k];
            out->leg_vel[3 * i + k] = in.leg[i].pd[k];
            out->leg_acc[3 * i + k] = in.leg[i].pdd[k];
        }
    }
    for (i = 0; i < 2; ++i) {
        const int leg = sw.swing[i];
        if (leg < 0) continue;
        for (k = 0; k < 3; ++k) {
            out->leg_pos[3 * leg + k] = sw.p_sw[i][k];
            out->leg_vel[3 * leg + k] = sw.v_sw[i][k];
            out->leg_acc[3 * leg + k] = sw.a_sw[i][k];
        }
    }
    for (k = 0; k < 3; ++k) {
        out->com_ang_vel[k] = sw.omega_G[k];
        out->com_ang_acc[k] = sw.domega_G[k];
    }
    for (k = 0; k < 4; ++k) out->s_control[k] = go.s_control[k];
    out->n_level = go.n_level;
    out->mode = go.mode;
    out->step = go.step;
    out->switched = go.switched;
    out->H = next.H;
    *state = next;
    return WBC_LEGGED_OK;
}
