/*
 * wbc_constraints.c - the inequality rows of the QP levels (3.39) on tau = D x + e: torque limits
 * (3.39a), base position (3.39b) and orientation (3.39c) one step ahead, joint positions (3.39d) and
 * velocities (3.39e), contact friction cones (3.39f)-(3.39j).
 */
#include "wbc_tick_internal.h"

#include <math.h>

#include "wbc_linalg.h"

/* (3.39): the maps of wbc_constraint_rows, kept transposed: [X; Y]' (na x (n + k)) with
 * Y = -Jbar' S' (k x na), X = Minv Nc' S' (n x na) = Minv S' + (Jc Minv)' Y (N_c' = 1 - Jc' Jbar'),
 * i.e. row j of X' is row act_j of Minv + Y'_j (Jc Minv). Formed as X' (na x n) and Y' (na x k) in
 * cs->X, then interleaved. */
void wbc_constraint_maps(const wbc_config *c, const wbc_tick_model *md, const wbc_contact_ws *cd,
                         wbc_constraint_ws *cs)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    wbc_real *Xt = cs->X, *Yt = cs->X + na * n;
    int i, j;
    for (j = 0; j < na; ++j) {
        memcpy(Xt + j * n, md->Minv + c->act_v[j] * n, sizeof(wbc_real) * (size_t)n);
        for (i = 0; i < k; ++i) {
            Yt[j * k + i] = -cd->JbcT[i * n + c->act_v[j]];
        }
    }
    wbc_la_matmul_acc(WBC_LA_NOTRANS, WBC_LA_NOTRANS, na, k, n, WBC_R(1.0), Yt, cd->JcM, Xt);
    for (j = 0; j < na; ++j) {
        memcpy(cs->XYt + j * (n + k), Xt + j * n, sizeof(wbc_real) * (size_t)n);
        memcpy(cs->XYt + j * (n + k) + n, Yt + j * k, sizeof(wbc_real) * (size_t)k);
    }
}

/* y (n) = a x, two entries at a time (SLP). */
static void scale_row(int n, wbc_real a, const wbc_real *restrict x, wbc_real *restrict y)
{
    int j;
    for (j = 0; j + 2 <= n; j += 2) {
        y[j] = a * x[j];
        y[j + 1] = a * x[j + 1];
    }
    if (j < n) {
        y[j] = a * x[j];
    }
}

/* y (n) = a x + b z + c u, two entries at a time (SLP). */
static void comb3(int n, wbc_real a, const wbc_real *restrict x, wbc_real b, const wbc_real *restrict z,
                  wbc_real c, const wbc_real *restrict u, wbc_real *restrict y)
{
    int j;
    for (j = 0; j + 2 <= n; j += 2) {
        y[j] = a * x[j] + b * z[j] + c * u[j];
        y[j + 1] = a * x[j + 1] + b * z[j + 1] + c * u[j + 1];
    }
    if (j < n) {
        y[j] = a * x[j] + b * z[j] + c * u[j];
    }
}

/* (3.39): [B_q; B_c] for tau = D x + e, and [A_q; A_c] when fresh (see wbc_constraint_rows). */
static void constraint_affine(const wbc_config *c, const wbc_tick_ws *w, int fresh)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    wbc_real *s2 = w->sc.v2;
    int i;
    /* A_c = -Jbar' S' D = Y D ; B_c = h_c + Jbar' (Gamma - S' e) = B_c,0 + Y e
     * A_q = Minv (Jc' A_c + S' D) = Minv Nc' S' D = X D ; B_q = Minv (Jc' B_c + S' e - h - Gamma)
     * = B_q,0 + X e, with B_c,0, B_q,0 the values at e = 0 (formed when fresh) */
    if (fresh) {
        wbc_real *B0 = w->cs.Bq + n + k, *Bc0 = B0 + n;
        /* [A_q; A_c] = [X; Y] D, formed transposed as D' [X; Y]' (in Acon, not yet filled): the rows
         * of D' are its columns, and a joint without a contact path (an arm) has a unit column in D
         * (W S'), whose zeros are skipped; then transposed back */
        wbc_real *AqT = w->cs.Acon;
        wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, na, na, n + k, WBC_R(1.0), w->cs.D, w->cs.XYt, WBC_R(0.0), AqT);
        wbc_tick_from_colmajor(n + k, na, AqT, w->cs.Aq);
        memcpy(Bc0, w->cd.hc, sizeof(wbc_real) * (size_t)k);
        wbc_la_matvec_acc(k, n, w->cd.JbcT, w->tk.Gamma, Bc0);
        for (i = 0; i < n; ++i) {
            s2[i] = -w->md.h[i] - w->tk.Gamma[i];
        }
        wbc_la_matvec_t_acc(k, n, w->md.Jc, Bc0, s2);
        wbc_la_matvec(n, n, w->md.Minv, s2, B0);
    }
    memcpy(w->cs.Bq, w->cs.Bq + n + k, sizeof(wbc_real) * (size_t)(n + k));
    wbc_la_gemv(WBC_LA_TRANS, na, n + k, WBC_R(1.0), w->cs.XYt, w->cs.e, WBC_R(1.0), w->cs.Bq); /* += [X; Y] e */
}

/* (3.39b), (3.38): base position rows from row on; returns the next row. */
static int rows_base_position(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *v,
                              const wbc_tick_ws *w, int row)
{
    const int na = c->na;
    const wbc_real dt = c->period, h2 = WBC_R(0.5) * dt * dt;
    wbc_real *A = w->cs.Acon, *lo = w->cs.lb, *hi = w->cs.ub;
    const wbc_real *Rb = w->md.Rb;
    int i;
    wbc_real pdot[3], wxv[3], bq[3], cc[3];
    wbc_mat3_vec(Rb, v, pdot);
    wxv[0] = v[4] * v[2] - v[5] * v[1];
    wxv[1] = v[5] * v[0] - v[3] * v[2];
    wxv[2] = v[3] * v[1] - v[4] * v[0];
    for (i = 0; i < 3; ++i) {
        bq[i] = w->cs.Bq[i] + wxv[i];
    }
    wbc_mat3_vec(Rb, bq, cc);
    for (i = 0; i < 3; ++i, ++row) {
        comb3(na, h2 * Rb[3 * i], w->cs.Aq, h2 * Rb[3 * i + 1], w->cs.Aq + na, h2 * Rb[3 * i + 2],
              w->cs.Aq + 2 * na, A + row * na);
        cc[i] = K->p_b[i] + pdot[i] * dt + h2 * cc[i];
        lo[row] = c->base_pos_min[i] - cc[i];
        hi[row] = c->base_pos_max[i] - cc[i];
    }
    return row;
}

/* (3.39c), (3.36)-(3.37): base orientation rows from row on; returns the next row, -1 if the
 * roll-pitch-yaw rate map is singular. */
static int rows_base_orientation(const wbc_config *c, const wbc_real *v, const wbc_tick_ws *w, int row)
{
    const int na = c->na;
    const wbc_real dt = c->period, h2 = WBC_R(0.5) * dt * dt;
    wbc_real *A = w->cs.Acon, *lo = w->cs.lb, *hi = w->cs.ub;
    const wbc_real *Rb = w->md.Rb;
    int i;
    wbc_real rpy[3], Th[9], Ti[9], thd[3], Thd[9], tt[3], bq[3], cc[3];
    wbc_real sa, ca, sb, cb;
    wbc_so3_to_rpy(Rb, rpy);
    sa = wbc_sin(rpy[0]);
    ca = wbc_cos(rpy[0]);
    sb = wbc_sin(rpy[1]);
    cb = wbc_cos(rpy[1]);
    Th[0] = WBC_R(1.0); Th[1] = 0; Th[2] = -sb;
    Th[3] = 0; Th[4] = ca; Th[5] = cb * sa;
    Th[6] = 0; Th[7] = -sa; Th[8] = ca * cb;
    if (!wbc_mat3_inv(Th, Ti)) {
        return -1;
    }
    wbc_mat3_vec(Ti, v + 3, thd);
    Thd[0] = 0; Thd[1] = 0; Thd[2] = -cb * thd[1];
    Thd[3] = 0; Thd[4] = -sa * thd[0]; Thd[5] = -sb * sa * thd[1] + cb * ca * thd[0];
    Thd[6] = 0; Thd[7] = -ca * thd[0]; Thd[8] = -sa * cb * thd[0] - ca * sb * thd[1];
    wbc_mat3_vec(Thd, thd, tt);
    for (i = 0; i < 3; ++i) {
        bq[i] = w->cs.Bq[3 + i] - tt[i];
    }
    wbc_mat3_vec(Ti, bq, cc);
    for (i = 0; i < 3; ++i, ++row) {
        comb3(na, h2 * Ti[3 * i], w->cs.Aq + 3 * na, h2 * Ti[3 * i + 1], w->cs.Aq + 4 * na,
              h2 * Ti[3 * i + 2], w->cs.Aq + 5 * na, A + row * na);
        cc[i] = rpy[i] + thd[i] * dt + h2 * cc[i];
        lo[row] = c->base_rpy_min[i] - cc[i];
        hi[row] = c->base_rpy_max[i] - cc[i];
    }
    return row;
}

/* (3.39d)-(3.39e): one row per joint from row on; returns the next row. */
static int rows_joints(const wbc_config *c, const wbc_real *q, const wbc_real *v, const wbc_tick_ws *w,
                       int row)
{
    const int na = c->na;
    const wbc_real dt = c->period, h2 = WBC_R(0.5) * dt * dt;
    wbc_real *A = w->cs.Acon, *lo = w->cs.lb, *hi = w->cs.ub;
    int i;
    /* joint positions (3.39d) and velocities (3.39e), one QP row per joint: both bound S A_q x (the
     * position row is h2 S A_q, the velocity row dt S A_q), so the velocity bounds, relaxed like every
     * row and scaled by h2 / dt, intersect the position bounds: the same feasible set as the two rows */
    for (i = 0; i < na; ++i, ++row) {
        const int iv = c->act_v[i];
        const wbc_real cp = q[iv + 1] + v[iv] * dt + h2 * w->cs.Bq[iv];
        const wbc_real cv = v[iv] + dt * w->cs.Bq[iv];
        const wbc_real r = h2 / dt;
        const wbc_real vlo = (-c->v_max[i] - cv - WBC_TICK_RELAX) * r, vhi = (c->v_max[i] - cv + WBC_TICK_RELAX) * r;
        scale_row(na, h2, w->cs.Aq + iv * na, A + row * na);
        lo[row] = wbc_fmax(c->q_lower[i] - cp - WBC_TICK_RELAX, vlo) + WBC_TICK_RELAX;   /* relaxed below */
        hi[row] = wbc_fmin(c->q_upper[i] - cp + WBC_TICK_RELAX, vhi) - WBC_TICK_RELAX;
    }
    return row;
}

/* (3.39f)-(3.39j): five rows per contact from row on; returns the next row. */
static int rows_contacts(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_tick_ws *w, int row)
{
    const int na = c->na;
    const wbc_real kf = c->friction / wbc_sqrt(WBC_R(2.0));
    wbc_real *A = w->cs.Acon, *lo = w->cs.lb, *hi = w->cs.ub;
    int i;
    /* contacts (3.39f-j): u.F >= 0, |t.F|, |b.F| <= mu/sqrt2 u.F */
    for (i = 0; i < c->nc; ++i) {
        const wbc_real *tc = K->Rc + 9 * i, *bc = K->Rc + 9 * i + 3, *uc = K->Rc + 9 * i + 6;
        const wbc_real *Ai = w->cs.Ac + 3 * i * na, *Bi = w->cs.Bc + 3 * i;
        int d;
        for (d = 0; d < 5; ++d, ++row) {
            wbc_real dir[3], sb = 0;
            int l;
            for (l = 0; l < 3; ++l) {
                const wbc_real sg = (d == 1 || d == 3) ? -WBC_R(1.0) : WBC_R(1.0);
                const wbc_real dd = d == 0 ? WBC_R(0.0) : sg * (d <= 2 ? tc[l] : bc[l]);
                dir[l] = d == 0 ? uc[l] : kf * uc[l] - dd;
                sb += dir[l] * Bi[l];
            }
            comb3(na, dir[0], Ai, dir[1], Ai + na, dir[2], Ai + 2 * na, A + row * na);
            if (w->lv.cdir != NULL) {
                memcpy(w->lv.cdir + 3 * (5 * i + d), dir, sizeof(dir));
            }
            lo[row] = -sb;
            hi[row] = INFINITY;
        }
    }
    return row;
}

/* (3.39) for tau = D x + e: fills Acon (mcon x na), lb, ub (relaxed by WBC_TICK_RELAX). A_c and A_q
 * are formed from D when fresh, else they are current already (wbc_hqp updates them with D). */
int wbc_constraint_rows(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q,
                        const wbc_real *v, const wbc_tick_ws *w, int fresh)
{
    const int na = c->na;
    wbc_real *A = w->cs.Acon, *lo = w->cs.lb, *hi = w->cs.ub;
    int i, row = 0;
    constraint_affine(c, w, fresh);
    /* torques */
    for (i = 0; i < na; ++i, ++row) {
        memcpy(A + row * na, w->cs.D + i * na, sizeof(wbc_real) * (size_t)na);
        lo[row] = -c->tau_max[i] - w->cs.e[i];
        hi[row] = c->tau_max[i] - w->cs.e[i];
    }
    row = rows_base_position(c, K, v, w, row);
    row = rows_base_orientation(c, v, w, row);
    if (row < 0) {
        return WBC_TICK_SINGULAR;
    }
    row = rows_joints(c, q, v, w, row);
    row = rows_contacts(c, K, w, row);
    for (i = 0; i < row; ++i) {
        lo[i] -= WBC_TICK_RELAX;
        hi[i] += WBC_TICK_RELAX;
    }
    return WBC_TICK_OK;
}
