/*
 * wbc_pic.c - the pseudo-inverse prioritized impedance controller (PIC) (3.13).
 */
#include "wbc_tick_internal.h"

#include "wbc_linalg.h"

/* (3.13): tau = W [Gamma + sum_t J_pre' F_t], F_t of (2.68). */
void wbc_pic_torque(const wbc_config *c, const wbc_tick_ws *w, wbc_real *tau)
{
    const int n = c->nv;
    wbc_real *Hv = w->sc.v1, *y = w->sc.v2, *s = w->sc.v3;
    int t, i;
    for (i = 0; i < n; ++i) {
        Hv[i] = 0;
    }
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = w->tk.row0[t], m = w->tk.row0[t + 1] - r0;
        wbc_real z[WBC_MAX_NV], F[WBC_MAX_NV];
        wbc_la_matvec(n, n, w->md.Minv, Hv, y);
        wbc_la_matvec(m, n, w->tk.J + r0 * n, y, z);
        for (i = 0; i < m; ++i) {
            z[i] = w->tk.xdd[r0 + i] - z[i];
        }
        wbc_la_matvec(m, m, w->pr.Lam + w->pr.lam0[t], z, F);
        for (i = 0; i < m; ++i) {
            F[i] += w->pr.hpre[r0 + i];
        }
        wbc_la_matvec_t_acc(m, n, w->pr.Jp + r0 * n, F, Hv);
    }
    for (i = 0; i < n; ++i) {
        s[i] = w->tk.Gamma[i] + Hv[i];
    }
    wbc_la_matvec(c->na, n, w->pj.W, s, tau);
}
