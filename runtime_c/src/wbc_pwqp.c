/*
 * wbc_pwqp.c - the prioritized weighted QP controller P-WQP (3.14)-(3.20).
 */
#include "wbc_tick_internal.h"

#include "wbc_qp.h"

/* P-WQP (3.14)-(3.20): every task in one weighted QP on tau, the rows (3.39). */
int wbc_pwqp(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
             wbc_tick_ws *w, const wbc_tick_settings *st, wbc_tick_info *info, wbc_real *tau)
{
    const int n = c->nv, na = c->na;
    wbc_real *Z = w->sc.T2;
    int t, i, j, rc, qrc;
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = w->tk.row0[t], m = w->tk.row0[t + 1] - r0;
        const wbc_real *Zt = wbc_level_task_z(c, w, t, 0, Z);
        for (i = 0; i < m; ++i) {
            wbc_real zg = 0;
            wbc_tick_select_act(c, w->md.act0, Zt + i * n, w->lv.At + (r0 + i) * na);
            for (j = 0; j < n; ++j) {
                zg += Zt[i * n + j] * w->tk.Gamma[j];
            }
            w->lv.Bt[r0 + i] = -zg - w->pr.hb[r0 + i];
            w->lv.xt[r0 + i] = w->tk.xdd[r0 + i];
        }
        wbc_level_task_weights(na, m, wbc_level_weight_block(c, t, m), w->lv.At + r0 * na, c->task_weight[t],
                               w->lv.wt + r0);
    }
    for (i = 0; i < na * na; ++i) {
        w->cs.D[i] = 0;
    }
    for (i = 0; i < na; ++i) {
        w->cs.D[i * na + i] = WBC_R(1.0);
        w->cs.e[i] = 0;
    }
    wbc_constraint_maps(c, &w->md, &w->cd, &w->cs);
    rc = wbc_constraint_rows(c, K, q, v, w, 1);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    qrc = wbc_level_solve(c, &w->cs, &w->lv, w->tk.mtot, 0, w->lv.slot[0], st, info);
    if (qrc != WBC_QP_OPTIMAL) {   /* the one level failed: no torque of its iterate is trusted */
        memset(tau, 0, sizeof(wbc_real) * (size_t)na);
        return WBC_TICK_QP_FAILED;
    }
    memcpy(tau, w->lv.x, sizeof(wbc_real) * (size_t)na);
    return WBC_TICK_OK;
}
