/*
 * wbc_contact.c - contact dynamics: Lambda_c = (J_c M^-1 J_c')^-1 (2.49), Jbar_c' = Lambda_c J_c M^-1,
 * h_c, and the contact null space N_c = 1 - Jbar_c J_c (2.58).
 */
#include "wbc_tick_internal.h"

#include "wbc_linalg.h"

/* (2.49): Lc, Jbar_c' (Jbar_c and N_c only on request: wbc_contact_nullspace), h_c. */
int wbc_contact_dynamics(const wbc_config *c, const wbc_tick_model *md, wbc_contact_ws *cd)
{
    const int n = c->nv, k = 3 * c->nc;
    /* JcM (k x n) = Jc Minv; Lc = (JcM Jc')^-1 */
    wbc_la_matmul(k, n, n, md->Jc, md->Minv, cd->JcM);
    /* Lc^-1 = Jc (Jc Minv)' (2.49), its lower triangle only (all the Cholesky factor reads): each row
     * of Jc over its nonzeros (the base and the contact's own chain) against the rows of Jc Minv */
    wbc_la_matmul_nt_lower(k, n, md->Jc, cd->JcM, cd->Lc);
    if (wbc_la_chol(k, cd->Lc) != WBC_LINALG_OK || wbc_la_chol_inverse(k, cd->Lc, cd->Lc) != WBC_LINALG_OK) {
        return WBC_TICK_SINGULAR;
    }
    /* Jbar_c' = (JcM' Lc)' = Lc JcM (Lc symmetric), kept transposed (long rows) */
    wbc_la_matmul(k, k, n, cd->Lc, cd->JcM, cd->JbcT);
    wbc_la_matvec(k, n, cd->JbcT, md->h, cd->Jbh); /* Jbar_c' h, kept for the task projections */
    memcpy(cd->hc, cd->Jbh, sizeof(wbc_real) * (size_t)k);
    wbc_la_gemv(WBC_LA_NOTRANS, k, k, -WBC_R(1.0), cd->Lc, md->Jcdv, WBC_R(1.0), cd->hc);
    return WBC_TICK_OK;
}

/* (2.58): N_c = 1 - Jbar_c Jc (n x n) from Jbar_c' (the direct / OSC projectors and the views). */
void wbc_contact_nullspace(const wbc_config *c, const wbc_tick_model *md, wbc_contact_ws *cd)
{
    const int n = c->nv, k = 3 * c->nc;
    int i;
    wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, n, k, n, -WBC_R(1.0), cd->JbcT, md->Jc, WBC_R(0.0), cd->Nc);
    for (i = 0; i < n; ++i) {
        cd->Nc[i * n + i] += WBC_R(1.0);
    }
}
