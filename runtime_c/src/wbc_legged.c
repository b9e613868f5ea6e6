/*
 * wbc_legged.c - swing-leg motion of the legged generator (see wbc_legged.h): the composite terms of
 * section 5.3.7 (5.56), (5.61)-(5.66), walking (5.67) with (5.59)-(5.60), and the trotting systems
 * A_p (5.73), A_v = A_a (5.75), (5.77), solved by LU with partial pivoting.
 */
#include "wbc_legged.h"

#include <math.h>
#include <stddef.h>

static const char *const MESSAGES[] = {
    "ok", "NULL input", "invalid argument (size, duration, mass, flag or leg set)",
    "NaN or inf in the input", "the swing-leg system is singular", "an output came out non-finite"};

const char *wbc_legged_status_message(int status)
{
    if (status > 0 || status < WBC_LEGGED_NONFINITE_OUTPUT) return "unknown status";
    return MESSAGES[-status];
}

/* Largest system solved here: A_v (5.75). */
#define MAX_N 9
/* A pivot below this, after each row is scaled to a largest entry of 1, is singular (eps^0.77 of the
 * type, wbc_real.h). */
#define PIVOT_TOL WBC_PICK(1e-12, 4.9e-6f)

/* ---- 3-vector and 3 x 3 helpers (row-major) ---- */

static void cross(const wbc_real *a, const wbc_real *b, wbc_real *c)
{
    wbc_real c0 = a[1] * b[2] - a[2] * b[1], c1 = a[2] * b[0] - a[0] * b[2], c2 = a[0] * b[1] - a[1] * b[0];
    c[0] = c0;
    c[1] = c1;
    c[2] = c2;
}

static void mat_vec(const wbc_real *M, const wbc_real *x, wbc_real *y)
{
    int i;
    for (i = 0; i < 3; ++i) y[i] = M[3 * i] * x[0] + M[3 * i + 1] * x[1] + M[3 * i + 2] * x[2];
}

static void mat_tvec(const wbc_real *M, const wbc_real *x, wbc_real *y)
{
    int i;
    for (i = 0; i < 3; ++i) y[i] = M[i] * x[0] + M[3 + i] * x[1] + M[6 + i] * x[2];
}

static void mat_mul(const wbc_real *A, const wbc_real *B, wbc_real *C)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    }
}

static void axpy(wbc_real a, const wbc_real *x, wbc_real *y)
{
    y[0] += a * x[0];
    y[1] += a * x[1];
    y[2] += a * x[2];
}

static int finite_n(const wbc_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) return 0;
    }
    return 1;
}

/* Solve A x = b in place (A (n x n) row-major destroyed, b (n) becomes x): rows scaled to a largest
 * entry of 1 (the rows mix kg m^2 and dimensionless blocks), then LU with partial pivoting. */
static int lu_solve(int n, wbc_real *A, wbc_real *b)
{
    int i, j, k;
    for (i = 0; i < n; ++i) {
        wbc_real s = 0;
        for (j = 0; j < n; ++j) s = wbc_fmax(s, wbc_fabs(A[i * n + j]));
        if (!(s > WBC_R(0.0))) return WBC_LEGGED_SINGULAR;
        for (j = 0; j < n; ++j) A[i * n + j] /= s;
        b[i] /= s;
    }
    for (k = 0; k < n; ++k) {
        int p = k;
        for (i = k + 1; i < n; ++i) {
            if (wbc_fabs(A[i * n + k]) > wbc_fabs(A[p * n + k])) p = i;
        }
        if (!(wbc_fabs(A[p * n + k]) > PIVOT_TOL)) return WBC_LEGGED_SINGULAR;
        if (p != k) {
            wbc_real t;
            for (j = 0; j < n; ++j) {
                t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
            t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        for (i = k + 1; i < n; ++i) {
            wbc_real l = A[i * n + k] / A[k * n + k];
            if (l == WBC_R(0.0)) continue;
            for (j = k + 1; j < n; ++j) A[i * n + j] -= l * A[k * n + j];
            b[i] -= l * b[k];
        }
    }
    for (k = n - 1; k >= 0; --k) {
        wbc_real s = b[k];
        for (j = k + 1; j < n; ++j) s -= A[k * n + j] * b[j];
        b[k] = s / A[k * n + k];
    }
    return WBC_LEGGED_OK;
}

/* Omega_i = Ibar_i L_i - m (^ip_G x), ^ip_G = p~_G - p~_i (5.38), (5.63b) with the m of (5.59). */
static void omega_matrix(const wbc_legged_input *in, int i, wbc_real *Om)
{
    const wbc_legged_leg *leg = &in->leg[i];
    wbc_real r[3];
    int k;
    mat_mul(leg->Ibar, leg->L, Om);
    for (k = 0; k < 3; ++k) r[k] = in->m * (in->p_G[k] - leg->p[k]);
    Om[1] += r[2];
    Om[2] -= r[1];
    Om[3] -= r[2];
    Om[5] += r[0];
    Om[6] += r[1];
    Om[7] -= r[0];
}

static int input_check(const wbc_legged_input *in, const int *s_control)
{
    int i;
    if (!finite_n(&in->m, 1) || !finite_n(&in->m_G, 1) || !finite_n(in->R_bG, 9) || !finite_n(in->p_G, 3) ||
        !finite_n(in->Ibar_G, 9) || !finite_n(in->omega_b, 3) || !finite_n(in->domega_b, 3) ||
        !finite_n(in->omega_G, 3) || !finite_n(in->e, 3) || !finite_n(in->p_Gb, 3) ||
        !finite_n(in->dp_Gb, 3) || !finite_n(in->ddp_Gb, 3) || !finite_n(in->m_b_c_b, 3)) {
        return WBC_LEGGED_NONFINITE_INPUT;
    }
    for (i = 0; i < 4; ++i) {
        const wbc_legged_leg *l = &in->leg[i];
        if (!finite_n(l->p, 3) || !finite_n(l->pd, 3) || !finite_n(l->pdd, 3) || !finite_n(l->Ibar, 9) ||
            !finite_n(l->L, 9) || !finite_n(l->Q, 3)) {
            return WBC_LEGGED_NONFINITE_INPUT;
        }
        if (s_control[i] != 0 && s_control[i] != 1) return WBC_LEGGED_INVALID_ARGUMENT;
    }
    return (in->m > WBC_R(0.0) && in->m_G > WBC_R(0.0)) ? WBC_LEGGED_OK : WBC_LEGGED_INVALID_ARGUMENT;
}

/* Pi_1, Pi_2, Pi_3 (5.62), (5.63a), (5.65a) with s (5.56); the swing-group sums. */
static void translational_terms(const wbc_legged_input *in, const int *s_control, wbc_legged_composite *c)
{
    wbc_real ratio = in->m_G / in->m, t[3], u[3];
    int i, k;
    mat_vec(in->R_bG, in->p_Gb, c->Pi1);
    mat_vec(in->R_bG, in->dp_Gb, c->Pi2);
    mat_vec(in->R_bG, in->ddp_Gb, c->Pi3);
    cross(in->omega_b, in->p_G, t);
    cross(in->domega_b, in->p_G, u);
    for (k = 0; k < 3; ++k) {
        c->Pi1[k] = ratio * c->Pi1[k] - in->m_b_c_b[k] / in->m;
        c->Pi2[k] = ratio * (c->Pi2[k] - t[k]);
        c->Pi3[k] = ratio * (c->Pi3[k] - u[k]);
        c->s[k] = 0;
    }
    for (i = 0; i < 4; ++i) {
        const wbc_legged_leg *l = &in->leg[i];
        cross(in->omega_b, l->p, t);
        for (k = 0; k < 3; ++k) t[k] += WBC_R(2.0) * l->pd[k];
        cross(in->omega_b, t, u);
        axpy(WBC_R(1.0), u, c->s);
    }
    /* the base CoM off the origin: (m_G/m) omega_b x (omega_b x p~_G) = sum_i omega_b x (omega_b x p~_i) +
     * omega_b x (omega_b x m_b c_b) / m, the last not in s */
    cross(in->omega_b, in->m_b_c_b, t);
    cross(in->omega_b, t, u);
    for (k = 0; k < 3; ++k) {
        c->Pi3[k] -= c->s[k] + u[k] / in->m;
        c->sum_p[k] = c->Pi1[k];
        c->sum_v[k] = c->Pi2[k];
        c->sum_a[k] = c->Pi3[k];
    }
    for (i = 0; i < 4; ++i) {
        if (!s_control[i]) continue;
        axpy(-WBC_R(1.0), in->leg[i].p, c->sum_p);
        axpy(-WBC_R(1.0), in->leg[i].pd, c->sum_v);
        axpy(-WBC_R(1.0), in->leg[i].pdd, c->sum_a);
    }
}

/* w (5.61), Xi_1 (5.64), Xi_2 (5.66). */
static void angular_terms(const wbc_legged_input *in, const int *s_control, wbc_legged_composite *c)
{
    wbc_real Rt_w[3], IRt_w[3], t[3], u[3], Om[9];
    int i, k;
    /* R Ibar_G R' omega_b and its rate, then R (omega_G x Ibar_G omega_G) */
    mat_tvec(in->R_bG, in->omega_b, Rt_w);
    mat_vec(in->Ibar_G, Rt_w, IRt_w);
    mat_vec(in->R_bG, IRt_w, c->Xi1);
    mat_tvec(in->R_bG, in->domega_b, Rt_w);
    mat_vec(in->Ibar_G, Rt_w, IRt_w);
    mat_vec(in->R_bG, IRt_w, c->Xi2);
    mat_vec(in->Ibar_G, in->omega_G, t);
    cross(in->omega_G, t, u);
    mat_vec(in->R_bG, u, c->w);
    axpy(-WBC_R(1.0), in->e, c->w);
    for (i = 0; i < 4; ++i) {
        const wbc_legged_leg *l = &in->leg[i];
        wbc_real wrel[3];
        mat_vec(l->L, l->pd, wrel); /* omega~_i (5.29a) */
        cross(in->omega_b, wrel, t);
        for (k = 0; k < 3; ++k) t[k] -= l->Q[k];
        mat_vec(l->Ibar, t, u);
        axpy(-WBC_R(1.0), u, c->w);
    }
    axpy(-WBC_R(1.0), c->w, c->Xi2);
    for (i = 0; i < 4; ++i) {
        if (!s_control[i]) continue;
        omega_matrix(in, i, Om);
        mat_vec(Om, in->leg[i].pd, t);
        axpy(WBC_R(1.0), t, c->Xi1);
        mat_vec(Om, in->leg[i].pdd, t);
        axpy(WBC_R(1.0), t, c->Xi2);
    }
}

static void composite_clear(wbc_legged_composite *c)
{
    int k;
    for (k = 0; k < 3; ++k) {
        c->Pi1[k] = c->Pi2[k] = c->Pi3[k] = c->s[k] = c->w[k] = 0;
        c->Xi1[k] = c->Xi2[k] = c->sum_p[k] = c->sum_v[k] = c->sum_a[k] = 0;
    }
}

int wbc_legged_composite_terms(const wbc_legged_input *in, const int *s_control,
                               wbc_legged_composite *out)
{
    int st;
    if (out == NULL) return WBC_LEGGED_NULL_INPUT;
    composite_clear(out);
    if (in == NULL || s_control == NULL) return WBC_LEGGED_NULL_INPUT;
    st = input_check(in, s_control);
    if (st != WBC_LEGGED_OK) return st;
    translational_terms(in, s_control, out);
    angular_terms(in, s_control, out);
    if (!finite_n(&out->Pi1[0], 3 * 10)) {
        composite_clear(out);
        return WBC_LEGGED_NONFINITE_OUTPUT;
    }
    return WBC_LEGGED_OK;
}

int wbc_legged_hip_offset(int leg, wbc_real l_r, wbc_real w_r, wbc_real h_r, wbc_real *B)
{
    if (B == NULL) return WBC_LEGGED_NULL_INPUT;
    B[0] = B[1] = B[2] = 0;
    if (leg < WBC_LEG_FL || leg > WBC_LEG_HR) return WBC_LEGGED_INVALID_ARGUMENT;
    if (!isfinite(l_r) || !isfinite(w_r) || !isfinite(h_r)) return WBC_LEGGED_NONFINITE_INPUT;
    /* (5.71), with (5.71b) HR read as [-l_r/2, -w_r/2, h_r] (the print negates h_r too) */
    B[0] = (leg == WBC_LEG_FL || leg == WBC_LEG_FR) ? WBC_R(0.5) * l_r : -WBC_R(0.5) * l_r;
    B[1] = (leg == WBC_LEG_FL || leg == WBC_LEG_HL) ? WBC_R(0.5) * w_r : -WBC_R(0.5) * w_r;
    B[2] = h_r;
    return WBC_LEGGED_OK;
}

/* omega_G (and its rate) from (5.59)-(5.60): R Ibar_G x = rhs, x (3) in place. */
static int solve_centroidal(const wbc_legged_input *in, wbc_real *x)
{
    wbc_real K[9];
    mat_mul(in->R_bG, in->Ibar_G, K);
    return lu_solve(3, K, x);
}

/* Walking (5.67a)-(5.67c), then (5.59)-(5.60) with the one swing leg sw. */
static int walk(const wbc_legged_input *in, int sw, wbc_legged_swing_output *out)
{
    const wbc_legged_composite *c = &out->comp;
    wbc_real Om[9], t[3];
    int k, st;
    omega_matrix(in, sw, Om);
    for (k = 0; k < 3; ++k) {
        out->p_sw[0][k] = c->sum_p[k];
        out->v_sw[0][k] = c->sum_v[k];
        out->a_sw[0][k] = c->sum_a[k];
    }
    mat_vec(Om, out->v_sw[0], t);
    for (k = 0; k < 3; ++k) out->omega_G[k] = c->Xi1[k] + t[k];
    mat_vec(Om, out->a_sw[0], t);
    for (k = 0; k < 3; ++k) out->domega_G[k] = c->Xi2[k] + t[k];
    st = solve_centroidal(in, out->omega_G);
    if (st == WBC_LEGGED_OK) st = solve_centroidal(in, out->domega_G);
    return st;
}

/* Walking inside a trot (the choice of wbc_legged.h): the one swing leg sw keeps its trot relations, x and
 * y from (5.68) or (5.69) with its mirror stance legs, z level with its landed diagonal partner (5.70);
 * then (5.59)-(5.60). */
static int walk_in_trot(const wbc_legged_input *in, const wbc_legged_trot_params *tp, int sw,
                        wbc_legged_swing_output *out)
{
    static const int partner[4] = {WBC_LEG_HR, WBC_LEG_HL, WBC_LEG_FR, WBC_LEG_FL};
    static const int side_mate[4] = {WBC_LEG_HL, WBC_LEG_HR, WBC_LEG_FL, WBC_LEG_FR};   /* same side */
    static const int end_mate[4] = {WBC_LEG_FR, WBC_LEG_FL, WBC_LEG_HR, WBC_LEG_HL};    /* same end */
    const wbc_legged_composite *c = &out->comp;
    const int front = sw == WBC_LEG_FL || sw == WBC_LEG_FR, pt = partner[sw];
    const wbc_real share0 = front ? tp->r_sw[0] : WBC_R(1.0) - tp->r_sw[0];
    const wbc_real share1 = front ? tp->r_sw[1] : WBC_R(1.0) - tp->r_sw[1];
    const wbc_real ratio = front ? tp->xi : WBC_R(1.0) / tp->xi;
    const wbc_legged_leg *mx = &in->leg[side_mate[sw]], *my = &in->leg[end_mate[sw]], *lp = &in->leg[pt];
    const wbc_real z[3] = {in->R_bG[2], in->R_bG[5], in->R_bG[8]};
    wbc_real Om[9], t[3];
    int level, k, st;
    /* guards against a division by ~0: eps^0.38 and eps^0.77 of the type (wbc_real.h) */
    if (!(wbc_fabs(z[2]) > WBC_PICK(1e-6, 2.2e-3f)) || !(wbc_fabs(tp->xi) > PIVOT_TOL)) return WBC_LEGGED_SINGULAR;
    for (level = 0; level < 3; ++level) {
        const wbc_real *Pi = level == 0 ? c->Pi1 : (level == 1 ? c->Pi2 : c->Pi3);
        const wbc_real *ax = level == 0 ? mx->p : (level == 1 ? mx->pd : mx->pdd);
        const wbc_real *ay = level == 0 ? my->p : (level == 1 ? my->pd : my->pdd);
        const wbc_real *ap = level == 0 ? lp->p : (level == 1 ? lp->pd : lp->pdd);
        wbc_real *o = level == 0 ? out->p_sw[0] : (level == 1 ? out->v_sw[0] : out->a_sw[0]);
        wbc_real rhs = 0;
        o[0] = share0 * Pi[0] - ax[0];
        o[1] = share1 * Pi[1] - ay[1];
        for (k = 0; k < 3; ++k) {
            wbc_real B_sw = level == 0 ? tp->B[sw][k] : WBC_R(0.0), B_pt = level == 0 ? tp->B[pt][k] : WBC_R(0.0);
            rhs += z[k] * (B_sw + ratio * (ap[k] - B_pt));
        }
        o[2] = (rhs - z[0] * o[0] - z[1] * o[1]) / z[2];
    }
    omega_matrix(in, sw, Om);
    mat_vec(Om, out->v_sw[0], t);
    for (k = 0; k < 3; ++k) out->omega_G[k] = c->Xi1[k] + t[k];
    mat_vec(Om, out->a_sw[0], t);
    for (k = 0; k < 3; ++k) out->domega_G[k] = c->Xi2[k] + t[k];
    st = solve_centroidal(in, out->omega_G);
    if (st == WBC_LEGGED_OK) st = solve_centroidal(in, out->domega_G);
    return st;
}

/* The diagonal pair of a trot: roles of (5.68)-(5.69) (Fig. 5.10). */
typedef struct {
    int sw_f, sw_h, st_f, st_h;
} trot_roles;

/* A_v = A_a (5.75), (5.77) (9 x 9) row-major: unknowns [omega_G; p~_swf; p~_swh] (or their rates). */
static void trot_matrix_v(const wbc_legged_input *in, const trot_roles *r, wbc_real xi, wbc_real *A)
{
    wbc_real K[9], Of[9], Oh[9];
    int i, j;
    for (i = 0; i < 81; ++i) A[i] = 0;
    mat_mul(in->R_bG, in->Ibar_G, K);
    omega_matrix(in, r->sw_f, Of);
    omega_matrix(in, r->sw_h, Oh);
    for (i = 0; i < 3; ++i) {
        A[i * 9 + 3 + i] = WBC_R(1.0);
        A[i * 9 + 6 + i] = WBC_R(1.0);
        for (j = 0; j < 3; ++j) {
            A[(3 + i) * 9 + j] = K[3 * i + j];
            A[(3 + i) * 9 + 3 + j] = -Of[3 * i + j];
            A[(3 + i) * 9 + 6 + j] = -Oh[3 * i + j];
        }
        /* S_z ^bR_G' is the third column of ^bR_G */
        A[8 * 9 + 3 + i] = in->R_bG[3 * i + 2];
        A[8 * 9 + 6 + i] = -xi * in->R_bG[3 * i + 2];
    }
    A[6 * 9 + 3] = WBC_R(1.0);
    A[7 * 9 + 4] = WBC_R(1.0);
}

/* B_v (5.74) (level 1) or B_a (5.76) (level 2) (9): the group sum, Xi, and the rows of (5.68b)
 * or (5.68c), the stance legs' rates of that level. */
static void trot_rhs(const wbc_legged_input *in, const trot_roles *r, const wbc_legged_trot_params *tp,
                     const wbc_legged_composite *c, int level, wbc_real *b)
{
    const wbc_real *sum = level == 1 ? c->sum_v : c->sum_a;
    const wbc_real *Xi = level == 1 ? c->Xi1 : c->Xi2;
    const wbc_real *Pi = level == 1 ? c->Pi2 : c->Pi3;
    const wbc_real *st_h = level == 1 ? in->leg[r->st_h].pd : in->leg[r->st_h].pdd;
    const wbc_real *st_f = level == 1 ? in->leg[r->st_f].pd : in->leg[r->st_f].pdd;
    int k;
    for (k = 0; k < 3; ++k) {
        b[k] = sum[k];
        b[3 + k] = Xi[k];
    }
    b[6] = tp->r_sw[0] * Pi[0] - st_h[0];
    b[7] = tp->r_sw[1] * Pi[1] - st_f[1];
    b[8] = 0;
}

/* A_p (5.73) (6 x 6) and B_p (5.72): unknowns [p~_swf; p~_swh]. */
static void trot_position_system(const wbc_legged_input *in, const trot_roles *r,
                                 const wbc_legged_trot_params *tp, const wbc_legged_composite *c,
                                 wbc_real *A, wbc_real *b)
{
    const wbc_real *Bf = tp->B[r->sw_f], *Bh = tp->B[r->sw_h];
    int i;
    for (i = 0; i < 36; ++i) A[i] = 0;
    b[5] = 0;
    for (i = 0; i < 3; ++i) {
        wbc_real z = in->R_bG[3 * i + 2];
        A[i * 6 + i] = WBC_R(1.0);
        A[i * 6 + 3 + i] = WBC_R(1.0);
        b[i] = c->sum_p[i];
        A[5 * 6 + i] = z;
        A[5 * 6 + 3 + i] = -tp->xi * z;
        b[5] += z * (Bf[i] - tp->xi * Bh[i]);
    }
    A[3 * 6 + 0] = WBC_R(1.0);
    A[4 * 6 + 1] = WBC_R(1.0);
    b[3] = tp->r_sw[0] * c->Pi1[0] - in->leg[r->st_h].p[0];
    b[4] = tp->r_sw[1] * c->Pi1[1] - in->leg[r->st_f].p[1];
}

/* Trotting (5.72)-(5.77). */
static int trot_solve(const wbc_legged_input *in, const wbc_legged_trot_params *tp, const trot_roles *r,
                wbc_legged_swing_output *out)
{
    wbc_real A[MAX_N * MAX_N], b[MAX_N];
    int k, level, st;
    trot_position_system(in, r, tp, &out->comp, A, b);
    st = lu_solve(6, A, b);
    if (st != WBC_LEGGED_OK) return st;
    for (k = 0; k < 3; ++k) {
        out->p_sw[0][k] = b[k];
        out->p_sw[1][k] = b[3 + k];
    }
    for (level = 1; level <= 2; ++level) {
        wbc_real *wG = level == 1 ? out->omega_G : out->domega_G;
        wbc_real (*sw)[3] = level == 1 ? out->v_sw : out->a_sw;
        trot_matrix_v(in, r, tp->xi, A);
        trot_rhs(in, r, tp, &out->comp, level, b);
        st = lu_solve(9, A, b);
        if (st != WBC_LEGGED_OK) return st;
        for (k = 0; k < 3; ++k) {
            wG[k] = b[k];
            sw[0][k] = b[3 + k];
            sw[1][k] = b[6 + k];
        }
    }
    return WBC_LEGGED_OK;
}

static void swing_clear(wbc_legged_swing_output *out)
{
    int j, k;
    out->mode = WBC_LEGGED_STANCE;
    out->swing[0] = out->swing[1] = -1;
    for (j = 0; j < 2; ++j) {
        for (k = 0; k < 3; ++k) out->p_sw[j][k] = out->v_sw[j][k] = out->a_sw[j][k] = 0;
    }
    for (k = 0; k < 3; ++k) out->omega_G[k] = out->domega_G[k] = 0;
    composite_clear(&out->comp);
}

static int trot_params_check(const wbc_legged_trot_params *tp)
{
    int i;
    if (!isfinite(tp->xi) || !isfinite(tp->r_sw[0]) || !isfinite(tp->r_sw[1])) return WBC_LEGGED_NONFINITE_INPUT;
    for (i = 0; i < 4; ++i) {
        if (!finite_n(tp->B[i], 3)) return WBC_LEGGED_NONFINITE_INPUT;
    }
    return WBC_LEGGED_OK;
}

static int partner_of(int leg)
{
    return 3 - leg;   /* fl <-> hr, fr <-> hl */
}

/* The desired motion for the stance set s_control (section 5.3.7-5.3.10). */
static int swing_dispatch(const wbc_legged_input *in, const wbc_legged_trot_params *trot_p,
                          const int *s_control, wbc_legged_swing_output *out)
{
    int n_swing = 4 - (s_control[0] + s_control[1] + s_control[2] + s_control[3]), i, st;
    if (n_swing == 0) {
        for (i = 0; i < 3; ++i) {
            out->omega_G[i] = out->comp.Xi1[i];
            out->domega_G[i] = out->comp.Xi2[i];
        }
        st = solve_centroidal(in, out->omega_G);
        return st == WBC_LEGGED_OK ? solve_centroidal(in, out->domega_G) : st;
    }
    if (n_swing == 1) {
        for (i = 0; i < 4; ++i) {
            if (!s_control[i]) out->swing[0] = i;
        }
        out->mode = WBC_LEGGED_WALK;
        if (trot_p != NULL && trot_p->walk_in_trot && s_control[partner_of(out->swing[0])]) {
            st = trot_params_check(trot_p);
            return st != WBC_LEGGED_OK ? st : walk_in_trot(in, trot_p, out->swing[0], out);
        }
        return walk(in, out->swing[0], out);
    }
    if (n_swing == 2 && s_control[WBC_LEG_FL] == s_control[WBC_LEG_HR]) {
        int odd = s_control[WBC_LEG_FL] == 0; /* FL-HR swing */
        trot_roles r;
        if (trot_p == NULL) return WBC_LEGGED_NULL_INPUT;
        st = trot_params_check(trot_p);
        if (st != WBC_LEGGED_OK) return st;
        r.sw_f = odd ? WBC_LEG_FL : WBC_LEG_FR;
        r.sw_h = odd ? WBC_LEG_HR : WBC_LEG_HL;
        r.st_f = odd ? WBC_LEG_FR : WBC_LEG_FL;
        r.st_h = odd ? WBC_LEG_HL : WBC_LEG_HR;
        out->mode = WBC_LEGGED_TROT;
        out->swing[0] = r.sw_f;
        out->swing[1] = r.sw_h;
        return trot_solve(in, trot_p, &r, out);
    }
    return WBC_LEGGED_INVALID_ARGUMENT;
}

int wbc_legged_swing(const wbc_legged_input *in, const wbc_legged_trot_params *trot,
                     const int *s_control, wbc_legged_swing_output *out)
{
    int st;
    if (out == NULL) return WBC_LEGGED_NULL_INPUT;
    swing_clear(out);
    st = wbc_legged_composite_terms(in, s_control, &out->comp);
    if (st == WBC_LEGGED_OK) st = swing_dispatch(in, trot, s_control, out);
    if (st == WBC_LEGGED_OK && (!finite_n(&out->p_sw[0][0], 18) || !finite_n(out->omega_G, 3) ||
                                !finite_n(out->domega_G, 3))) {
        st = WBC_LEGGED_NONFINITE_OUTPUT;
    }
    if (st != WBC_LEGGED_OK) swing_clear(out);
    return st;
}
