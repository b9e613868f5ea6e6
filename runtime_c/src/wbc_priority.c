/*
 * wbc_priority.c - the prioritized task projections of the contact-consistent operational space
 * (2.68)-(2.69): J_pre, Lambda, Jbar', h_pre of each task, and the null spaces N_pre.
 */
#include "wbc_tick_internal.h"

#include <math.h>

#include "wbc_linalg.h"

/* (2.68)-(2.69): J_pre (2.69b), Lambda (2.69a), Jbar' (2.69c), h_pre of every task. N_pre of task t is
 * N_c - sum_{s<t} Jbar'_s' J_pre,s (the recursion N_pre,s+1 = N_pre,s - Jbar'_s' J_pre,s), so
 * J_pre,t = J N_c - sum_{s<t} (J Jbar'_s') J_pre,s: m-wide products instead of an n x n N_pre per task.
 * N_pre itself is only a view (wbc_priority_nullspaces). */
int wbc_priority_project(const wbc_config *c, const wbc_tick_model *md, const wbc_contact_ws *cd,
                         const wbc_task_ws *tk, wbc_priority_ws *pr, const wbc_tick_scratch *sc)
{
    const int n = c->nv, k = 3 * c->nc;
    wbc_real *a1 = sc->v1, *u = sc->v2, *C = pr->Cp;
    int t, i, j;
    /* a1 = Minv Nc' h + Jbar_c Jc_dot_v, Nc' h = h - Jc' (Jbar_c' h) */
    {
        memcpy(u, md->h, sizeof(wbc_real) * (size_t)n);
        wbc_la_gemv(WBC_LA_TRANS, k, n, -WBC_R(1.0), md->Jc, cd->Jbh, WBC_R(1.0), u);
        wbc_la_matvec(n, n, md->Minv, u, a1);
        wbc_la_matvec_t_acc(k, n, cd->JbcT, md->Jcdv, a1);
    }
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = tk->row0[t], m = tk->row0[t + 1] - r0;
        const wbc_real *J = tk->J + r0 * n;
        wbc_real *Jp = pr->Jp + r0 * n, *Lam = pr->Lam + pr->lam0[t], *JbT = pr->JbarT + r0 * n;
        wbc_real *hb = pr->hb + r0, dmax = 0;
        /* J_pre = J N_c - sum_{s<t} (J Jbar'_s') J_pre,s = J - C [Jc; J_pre,<t], C = J [Jbar_c'; Jbar'_<t]'
         * = J JbB (the zeros of J skipped); JbB gains the columns Jbar'_(t-1)' */
        if (t == 0) {
            wbc_tick_from_colmajor(n, k, cd->JbcT, pr->JbB);
        } else {
            const int q0 = tk->row0[t - 1], ld0 = k + q0, ld = k + r0;
            for (j = n - 1; j >= 0; --j) { /* widen the rows in place, the last one first */
                memmove(pr->JbB + j * ld, pr->JbB + j * ld0, sizeof(wbc_real) * (size_t)ld0);
            }
            for (i = q0; i < r0; ++i) {
                for (j = 0; j < n; ++j) {
                    pr->JbB[j * ld + k + i] = pr->JbarT[i * n + j];
                }
            }
        }
        wbc_la_matmul(m, n, k + r0, J, pr->JbB, C);
        memcpy(Jp, J, sizeof(wbc_real) * (size_t)(m * n));
        wbc_la_matmul_acc(WBC_LA_NOTRANS, WBC_LA_NOTRANS, m, k + r0, n, -WBC_R(1.0), C, md->Jc, Jp);
        wbc_la_matmul(m, n, n, Jp, md->Minv, pr->JpM + r0 * n);
        wbc_la_matmul_nt(m, n, m, pr->JpM + r0 * n, Jp, Lam);
        for (i = 0; i < m; ++i) {
            if (Lam[i * m + i] > dmax) {
                dmax = Lam[i * m + i];
            }
        }
        if (dmax < WBC_TINY) {
            dmax = WBC_TINY;
        }
        if (wbc_la_damped_inv(m, Lam, wbc_sqrt(c->damping * dmax), Lam) != WBC_LINALG_OK) {
            return WBC_TICK_SINGULAR;
        }
        wbc_la_matmul(m, m, n, Lam, pr->JpM + r0 * n, JbT);
        wbc_la_matvec(m, n, J, a1, hb);
        for (i = 0; i < m; ++i) {
            hb[i] -= tk->Jdv[r0 + i];
        }
        wbc_la_matvec(m, m, Lam, hb, pr->hpre + r0);
    }
    return WBC_TICK_OK;
}

/* N_pre,0 = N_c, N_pre,t+1 = N_pre,t - Jbar'_t' J_pre,t (n x n each, for the views). */
void wbc_priority_nullspaces(const wbc_config *c, const wbc_contact_ws *cd, const wbc_task_ws *tk,
                             wbc_priority_ws *pr)
{
    const int n = c->nv;
    const size_t nn = (size_t)n * (size_t)n;
    int t;
    memcpy(pr->Npre, cd->Nc, sizeof(wbc_real) * nn);
    for (t = 0; t + 1 < c->ntask; ++t) {
        const int r0 = tk->row0[t], m = tk->row0[t + 1] - r0;
        memcpy(pr->Npre + (size_t)(t + 1) * nn, pr->Npre + (size_t)t * nn, sizeof(wbc_real) * nn);
        wbc_la_matmul_acc(WBC_LA_TRANS, WBC_LA_NOTRANS, n, m, n, -WBC_R(1.0), pr->JbarT + r0 * n, pr->Jp + r0 * n,
                          pr->Npre + (size_t)(t + 1) * nn);
    }
}
