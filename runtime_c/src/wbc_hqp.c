/*
 * wbc_hqp.c - the hierarchical QP controllers: P-HQP (3.22)-(3.40), one task per level, and P-HWQP
 * (Algorithm 1), the tasks of one priority level weighted in one QP. Level i solves for tau_i with
 * tau = W sum_t N_pre(t)' S' tau_t (3.31) on every inequality row (3.39).
 */
#include "wbc_tick_internal.h"

#include "wbc_linalg.h"
#include "wbc_qp.h"

/* s (n) = S' L - Gamma. */
static void torque_minus_gamma(const wbc_config *c, const wbc_tick_ws *w, wbc_real *s)
{
    int i;
    for (i = 0; i < c->nv; ++i) {
        s[i] = -w->tk.Gamma[i];
    }
    for (i = 0; i < c->na; ++i) {
        s[c->act_v[i]] += w->lv.L[i];
    }
}

/* (3.25)-(3.29): the task rows x_i = A_i' tau_i + B_i (3.26) of the tasks t0 .. t1 - 1 of one level
 * (At, Bt, xt, wt); returns their number. s = S' L - Gamma, u = Minv Hsum (n each, scratch). */
static int level_rows(const wbc_config *c, const wbc_tick_ws *w, int t0, int t1, int level, wbc_real *s,
                      wbc_real *u)
{
    const int n = c->nv, na = c->na;
    wbc_real *Z = w->sc.T2;
    int rows = 0, i, j, t;
    torque_minus_gamma(c, w, s);
    if (level == 0) { /* Hsum = 0 */
        memset(u, 0, sizeof(wbc_real) * (size_t)n);
    } else {
        wbc_la_matvec(n, n, w->md.Minv, w->lv.Hs, u);
    }
    for (t = t0; t < t1; ++t) {
        const int r0 = w->tk.row0[t], m = w->tk.row0[t + 1] - r0;
        const wbc_real *Zt = wbc_level_task_z(c, w, t, t0, Z), *J = w->tk.J + r0 * n;
        for (i = 0; i < m; ++i) {
            wbc_real b = 0, b1 = 0;
            wbc_tick_select_act(c, w->md.act0, Zt + i * n, w->lv.At + (rows + i) * na);
            /* B_t: Z s + J Minv Hsum (two chains) */
            for (j = 0; j + 2 <= n; j += 2) {
                b += Zt[i * n + j] * s[j] + J[i * n + j] * u[j];
                b1 += Zt[i * n + j + 1] * s[j + 1] + J[i * n + j + 1] * u[j + 1];
            }
            if (j < n) {
                b += Zt[i * n + j] * s[j] + J[i * n + j] * u[j];
            }
            b += b1;
            w->lv.Bt[rows + i] = b - w->pr.hb[r0 + i];
            w->lv.xt[rows + i] = w->tk.xdd[r0 + i];
        }
        wbc_level_task_weights(na, m, wbc_level_weight_block(c, t, m), w->lv.At + rows * na, c->task_weight[t],
                               w->lv.wt + rows);
        rows += m;
    }
    return rows;
}

/* config.internal_forces: the internal contact forces f in null((Jc U)') (U the unactuated columns of
 * v: the base and passive joints), an orthonormal basis Nf (nz x k) from the LQ of (Jc U)', and their
 * torques Z = S Jc' Nf' (S' Z y = Jc' Nf' y has no unactuated entry): tau + Z y changes the contact force
 * by -Nf' y and no acceleration (q'' = Minv (Jc' F + S' tau - h - Gamma) is unchanged), so no task row
 * sees y; only the inequality rows (3.39a), (3.39f)-(3.39j) do. nz = 0 when Jc U has as many columns as
 * rows (two point feet) or more. */
static void internal_force_basis(const wbc_config *c, wbc_tick_ws *w)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    int u[WBC_MAX_NV], nu = wbc_tick_unactuated(c, u), i, a, z;
    w->lv.nz = 0;
    if (nu < 0 || nu >= k) {
        return;
    }
    for (a = 0; a < nu; ++a) {
        for (i = 0; i < k; ++i) {
            w->lv.G[a * k + i] = w->md.Jc[i * n + u[a]];
        }
    }
    (void)wbc_la_lq(nu, k, w->lv.G, w->lv.gtau);
    (void)wbc_la_lq_null_rows(nu, k, w->lv.G, w->lv.gtau, w->lv.Nf);
    w->lv.nz = k - nu;
    for (z = 0; z < w->lv.nz; ++z) {
        for (a = 0; a < na; ++a) {
            wbc_real s = 0;
            for (i = 0; i < k; ++i) {
                s += w->lv.Nf[z * k + i] * w->md.Jc[i * n + c->act_v[a]];
            }
            w->lv.Zt[z * na + a] = s;
        }
    }
}

/* (3.31) after the QP of the level t0 .. t1 - 1: L += tau_i; Hsum += P (S' L - Gamma) with
 * P = sum_t J_pre' Jbar'; tau += D tau_i; e = tau; D, A_q, A_c of the next level. s (n) scratch. */
static void level_advance(const wbc_config *c, const wbc_tick_ws *w, int t0, int t1, wbc_real *s,
                          wbc_real *tau)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    int i, t;
    for (i = 0; i < na; ++i) {
        w->lv.L[i] += w->lv.x[i];
    }
    torque_minus_gamma(c, w, s);
    for (t = t0; t < t1 && t1 < c->ntask; ++t) { /* (Hsum is not needed after the last level) */
        const int r0 = w->tk.row0[t], m = w->tk.row0[t + 1] - r0;
        wbc_real y[WBC_MAX_NV];
        wbc_la_matvec(m, n, w->pr.JbarT + r0 * n, s, y);
        wbc_la_matvec_t_acc(m, n, w->pr.Jp + r0 * n, y, w->lv.Hs);
    }
    wbc_la_matvec_acc(na, na, w->cs.D, w->lv.x, tau);
    if (w->lv.nz > 0) {   /* the level's internal forces: tau += Z y */
        wbc_la_matvec_t_acc(w->lv.nz, na, w->lv.Zt, w->lv.xf + na, tau);
    }
    memcpy(w->cs.e, tau, sizeof(wbc_real) * (size_t)na);
    /* D of the next level: N_pre,t+1 = N_pre,t - Jbar'_t' J_pre,t, so D -= (W J_pre,t') (Jbar'_t S'),
     * and with it A_q = X D, A_c = Y D */
    for (t = t0; t < t1 && t1 < c->ntask; ++t) {
        const int r0 = w->tk.row0[t], m = w->tk.row0[t + 1] - r0;
        /* transposed factors (m rows): T1 = (W J_pre')' = J_pre W', YW = ([X; Y] W J_pre')' = T1 [X; Y]'
         * (products on the stored transposes W', [X; Y]') */
        wbc_la_matmul(m, n, na, w->pr.Jp + r0 * n, w->lv.Wt, w->sc.T1);
        for (i = 0; i < m; ++i) {
            wbc_tick_select_act(c, w->md.act0, w->pr.JbarT + (r0 + i) * n, w->sc.T3 + i * na);
        }
        wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, na, m, na, -WBC_R(1.0), w->sc.T1, w->sc.T3, WBC_R(1.0), w->cs.D);
        wbc_la_matmul(m, na, n + k, w->sc.T1, w->cs.XYt, w->lv.YW);
        wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, n + k, m, na, -WBC_R(1.0), w->lv.YW, w->sc.T3, WBC_R(1.0), w->cs.Aq);
    }
}

/* P-HQP (3.22)-(3.40) (weighted = 0: one task per level) and P-HWQP (Algorithm 1, weighted = 1: the
 * tasks of a level together). */
int wbc_hqp(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
            wbc_tick_ws *w, int weighted, const wbc_tick_settings *st, wbc_tick_info *info,
            wbc_real *tau)
{
    const int n = c->nv, na = c->na;
    wbc_real *s = w->sc.v3, *u = w->sc.v2;
    int t0 = 0, t1, level = 0, i, rc, failed = 0;
    for (i = 0; i < na; ++i) {
        w->lv.L[i] = 0;
        tau[i] = 0;
        w->cs.e[i] = 0;
    }
    for (i = 0; i < n; ++i) {
        w->lv.Hs[i] = 0;
    }
    wbc_constraint_maps(c, &w->md, &w->cd, &w->cs);
    w->lv.nz = 0;
    if (c->internal_forces) {
        internal_force_basis(c, w);
    }
    wbc_tick_from_colmajor(n, na, w->pj.W, w->lv.Wt);
    /* D = W N_pre' S' (3.31) of the first level: N_pre = N_c, and W N_c' = W - (W Jc') Jbar' = W since
     * every projector has P Jc' = 0 (Q_2' Jc' = 0, N_c' Jc' = 0, N_c Minv Jc' = 0): D = W S' */
    for (i = 0; i < na; ++i) {
        wbc_tick_select_act(c, w->md.act0, w->pj.W + i * n, w->cs.D + i * na);
    }
    while (t0 < c->ntask) {
        int rows;
        t1 = t0 + 1;
        if (weighted) {
            while (t1 < c->ntask && c->task_level[t1] == c->task_level[t0]) {
                ++t1;
            }
        }
        rows = level_rows(c, w, t0, t1, level, s, u);
        rc = wbc_constraint_rows(c, K, q, v, w, level == 0);
        if (rc != WBC_TICK_OK) {
            return rc;
        }
        if (wbc_level_solve(c, &w->cs, &w->lv, rows, level, w->lv.slot[t0], st, info) != WBC_QP_OPTIMAL) {
            failed = 1;            /* a failed level contributes nothing; the levels above stand */
            memset(w->lv.x, 0, sizeof(wbc_real) * (size_t)na);
            if (w->lv.nz > 0) {
                memset(w->lv.xf, 0, sizeof(wbc_real) * (size_t)(na + w->lv.nz));
            }
        }
        level_advance(c, w, t0, t1, s, tau);
        t0 = t1;
        ++level;
    }
    return failed ? WBC_TICK_QP_FAILED : WBC_TICK_OK;
}
