/*
 * wbc_projector.c - W = (P S')^+ P of the projected inverse dynamics for the three projectors: direct
 * P = N_c' (2.57), operational space P = S N_c M^-1 (2.63), QR P = Q_2' of J_c' = Q [R; 0]
 * (2.64)-(2.67).
 */
#include "wbc_tick_internal.h"

#include <float.h>
#include <math.h>

#include "wbc_linalg.h"

/*
 * One-sided Jacobi SVD: rotates the columns of U (r x c, overwritten) until they are orthogonal,
 * accumulating the rotations in V (c x c, set to the identity first): then U = A V holds the left singular
 * vectors scaled by the singular values (its column norms).
 */
static void jacobi_columns(int r, int c, wbc_real *U, wbc_real *V)
{
    int i, p, q, sweep;
    for (i = 0; i < c * c; ++i) {
        V[i] = 0;
    }
    for (i = 0; i < c; ++i) {
        V[i * c + i] = WBC_R(1.0);
    }
    for (sweep = 0; sweep < 80; ++sweep) {
        int rotated = 0;
        for (p = 0; p < c - 1; ++p) {
            for (q = p + 1; q < c; ++q) {
                wbc_real al = 0, be = 0, ga = 0, zeta, t, cs, sn;
                for (i = 0; i < r; ++i) {
                    al += U[i * c + p] * U[i * c + p];
                    be += U[i * c + q] * U[i * c + q];
                    ga += U[i * c + p] * U[i * c + q];
                }
                if (ga == WBC_R(0.0) || wbc_fabs(ga) <= WBC_EPSILON * wbc_sqrt(al * be)) {
                    continue;
                }
                rotated = 1;
                zeta = (be - al) / (WBC_R(2.0) * ga);
                t = (zeta >= WBC_R(0.0) ? WBC_R(1.0) : -WBC_R(1.0)) /
                    (wbc_fabs(zeta) + wbc_sqrt(WBC_R(1.0) + zeta * zeta));
                cs = WBC_R(1.0) / wbc_sqrt(WBC_R(1.0) + t * t);
                sn = cs * t;
                for (i = 0; i < r; ++i) {
                    const wbc_real up = U[i * c + p], uq = U[i * c + q];
                    U[i * c + p] = cs * up - sn * uq;
                    U[i * c + q] = sn * up + cs * uq;
                }
                for (i = 0; i < c; ++i) {
                    const wbc_real vp = V[i * c + p], vq = V[i * c + q];
                    V[i * c + p] = cs * vp - sn * vq;
                    V[i * c + q] = sn * vp + cs * vq;
                }
            }
        }
        if (!rotated) {
            break;
        }
    }
}

/* Squared norm of column j of U (r x c). */
static wbc_real column_norm2(int r, int c, const wbc_real *U, int j)
{
    wbc_real s2 = 0;
    int i;
    for (i = 0; i < r; ++i) {
        s2 += U[i * c + j] * U[i * c + j];
    }
    return s2;
}

/*
 * Ap (c x r) = pseudo-inverse of A (r x c) with singular values below rcond * sigma_max dropped
 * (numpy.linalg.pinv), by one-sided Jacobi SVD: U (r x c) and V (c x c) scratch.
 */
static void pinv_svd(int r, int c, const wbc_real *A, wbc_real rcond, wbc_real *U, wbc_real *V, wbc_real *Ap)
{
    int i, j, p, q;
    wbc_real smax = 0;
    memcpy(U, A, sizeof(wbc_real) * (size_t)(r * c));
    jacobi_columns(r, c, U, V);
    for (i = 0; i < c * r; ++i) {
        Ap[i] = 0;
    }
    for (j = 0; j < c; ++j) {
        const wbc_real s = wbc_sqrt(column_norm2(r, c, U, j));
        smax = s > smax ? s : smax;
    }
    for (j = 0; j < c; ++j) {
        const wbc_real s2 = column_norm2(r, c, U, j);
        if (wbc_sqrt(s2) > rcond * smax && s2 > WBC_R(0.0)) {
            /* Ap += V_:j U_:j' / s2 */
            for (p = 0; p < c; ++p) {
                const wbc_real vp = V[p * c + j] / s2;
                for (q = 0; q < r; ++q) {
                    Ap[p * r + q] += vp * U[q * c + j];
                }
            }
        }
    }
}

/*
 * Householder QR with column pivoting of R (m x n, overwritten: R above its diagonal, the reflectors'
 * tails below it), A Pi = Q R; perm (n) the column order, tq (min(m, n)) the reflector scalars. Stops
 * at the first column whose remaining norm is not above rcond |R_00|: returns that numerical rank.
 */
static int qr_pivoted(int m, int n, wbc_real *R, int *perm, wbc_real *tq, wbc_real rcond)
{
    int i, j, k;
    wbc_real r00 = 0;
    for (j = 0; j < n; ++j) {
        perm[j] = j;
    }
    for (k = 0; k < m && k < n; ++k) {
        int p = k;
        wbc_real best = -WBC_R(1.0), x0, nrm, alpha, scale;
        for (j = k; j < n; ++j) {
            const wbc_real s2 = column_norm2(m - k, n, R + k * n, j);
            if (s2 > best) {
                best = s2;
                p = j;
            }
        }
        if (p != k) {
            for (i = 0; i < m; ++i) {
                const wbc_real t = R[i * n + k];
                R[i * n + k] = R[i * n + p];
                R[i * n + p] = t;
            }
            j = perm[k], perm[k] = perm[p], perm[p] = j;
        }
        nrm = wbc_sqrt(best);
        r00 = k == 0 ? nrm : r00;
        if (!(nrm > rcond * r00)) {
            break;
        }
        /* H = 1 - tq v v', v = [1; R_(k+1:m, k) / (x0 - alpha)], H R_(k:m, k) = alpha e_1 */
        x0 = R[k * n + k];
        alpha = x0 >= WBC_R(0.0) ? -nrm : nrm;
        tq[k] = (alpha - x0) / alpha;
        scale = WBC_R(1.0) / (x0 - alpha);
        for (i = k + 1; i < m; ++i) {
            R[i * n + k] *= scale;
        }
        R[k * n + k] = alpha;
        for (j = k + 1; j < n; ++j) {
            wbc_real s = R[k * n + j];
            for (i = k + 1; i < m; ++i) {
                s += R[i * n + k] * R[i * n + j];
            }
            s *= tq[k];
            R[k * n + j] -= s;
            for (i = k + 1; i < m; ++i) {
                R[i * n + j] -= s * R[i * n + k];
            }
        }
    }
    return k;
}

/*
 * W = (S Pi S')^+ S Pi (= (P S')^+ P for P = Q_2', P'P = Pi) when Ku = K E is not of full column rank
 * (two point feet: the rotation about the line through them; one foot: k < nu). With K = L^-1 Jc (rows
 * orthonormal, Pi = 1 - K'K) and KS = K S', S Pi S' = 1 - KS'KS and KS KS' = 1 - Ku Ku': the null space
 * of S Pi S' is spanned by the orthonormal columns of Z = KS' M, M (k x d) an orthonormal basis of the
 * left null space of Ku, and Pi S' Z = 0, so (S Pi S')^+ = (S Pi S' + Z Z')^-1 - Z Z' and
 * W = (S Pi S' + Z Z')^-1 S Pi. QR (k x nu) and tq: the pivoted QR of Ku of numerical rank `rank`; K, KS as
 * left by w_matrix_woodbury. Returns 0 when the Cholesky factor fails (the caller takes the basis path).
 */
static int w_matrix_null_space(const wbc_config *c, wbc_projector_ws *pj, const wbc_tick_scratch *sc,
                               const wbc_real *QR, const wbc_real *tq, int nu, int rank)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc, d = k - rank;
    const wbc_real *K = pj->QRc, *KS = pj->U;
    wbc_real *M = pj->Vt, *Z = sc->T1, *A = pj->V;
    int i, r, q;
    /* M = Q [0; 1_d] = H_0 ... H_(rank-1) [0; 1_d] */
    for (i = 0; i < k * d; ++i) {
        M[i] = 0;
    }
    for (i = 0; i < d; ++i) {
        M[(rank + i) * d + i] = WBC_R(1.0);
    }
    for (r = rank - 1; r >= 0; --r) {
        for (q = 0; q < d; ++q) {
            wbc_real s = M[r * d + q];
            for (i = r + 1; i < k; ++i) {
                s += QR[i * nu + r] * M[i * d + q];
            }
            s *= tq[r];
            M[r * d + q] -= s;
            for (i = r + 1; i < k; ++i) {
                M[i * d + q] -= s * QR[i * nu + r];
            }
        }
    }
    /* A = 1 - KS'KS + Z Z', Z = KS' M */
    wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, na, k, d, WBC_R(1.0), KS, M, WBC_R(0.0), Z);
    wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, na, k, na, -WBC_R(1.0), KS, KS, WBC_R(0.0), A);
    for (i = 0; i < na; ++i) {
        A[i * na + i] += WBC_R(1.0);
    }
    wbc_la_gemm(WBC_LA_NOTRANS, WBC_LA_TRANS, na, d, na, WBC_R(1.0), Z, Z, WBC_R(1.0), A);
    if (wbc_la_chol(na, A) != WBC_LINALG_OK) {
        return 0;
    }
    /* W = A^-1 (S - KS' K) */
    wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, na, k, n, -WBC_R(1.0), KS, K, WBC_R(0.0), pj->W);
    for (i = 0; i < na; ++i) {
        pj->W[i * n + c->act_v[i]] += WBC_R(1.0);
    }
    return wbc_la_chol_solve(na, n, A, pj->W) == WBC_LINALG_OK;
}

/*
 * W = (P S')^+ P for the QR projector without the null-space basis. P = Q_2' has orthonormal rows,
 * P'P = Pi = 1 - Jc' G^-1 Jc (G = Jc Jc'), and S'S = 1 - E E' with E (n x nu) the unactuated
 * columns. With P S' of full row rank, (P S')^+ = S P' (1 - P E E' P')^-1, and by Woodbury
 * (1 - Pu Pu')^-1 = 1 + Pu (1 - Pu' Pu)^-1 Pu' (Pu = P E; 1 - Pu' Pu = E' (1 - Pi) E = Ku' Ku,
 * K = L^-1 Jc with G = L L', Ku = K E):
 *   W = S Pi + S Pi E (Ku' Ku)^-1 E' Pi.
 * (2.64)-(2.67) without Q. Needs Jc E of full column rank (else w_matrix_null_space) and well
 * conditioned (else returns 0 and the caller takes the basis path).
 */
/* Pivots of the pivoted QR of Ku = L^-1 Jc E (|Ku| <= 1): at or below WBC_NULL_RCOND |R_00| they are
 * null (the singular values of P S' are those of Ku: numpy's pinv cut-off, 1e-12, of the oracle), above
 * WBC_WOODBURY_RCOND |R_00| well conditioned; a pivot in between takes the basis path. Round-off of a
 * structural rank deficiency is ~eps (1e-16 in double, 1e-7 in float): the float values are the same
 * powers of the type's epsilon, eps^0.32 and eps^0.77 (wbc_real.h). */
#define WBC_WOODBURY_RCOND WBC_PICK(1e-5, 6.1e-3f)
#define WBC_NULL_RCOND WBC_PICK(1e-12, 4.9e-6f)

static int w_matrix_woodbury(const wbc_config *c, const wbc_tick_model *md, wbc_projector_ws *pj,
                             const wbc_tick_scratch *sc)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc, nu = n - na;
    wbc_real *L = sc->T1, *K = pj->QRc, *KU = sc->T3, *Vt = pj->Vt, *SV = pj->PS, *KS = pj->U;
    int u[WBC_MAX_NV], perm[WBC_MAX_NV];
    int i, a, rank;
    if (wbc_tick_unactuated(c, u) != nu) {
        return 0;
    }
    /* K = L^-1 Jc */
    wbc_la_matmul_nt_lower(k, n, md->Jc, md->Jc, L); /* Jc Jc' (lower), the zeros of Jc skipped */
    if (wbc_la_chol(k, L) != WBC_LINALG_OK) {
        return 0;
    }
    memcpy(K, md->Jc, sizeof(wbc_real) * (size_t)(k * n));
    if (wbc_la_trsm_ln(k, n, L, K) != WBC_LINALG_OK) {
        return 0;
    }
    /* KU = K E, KS = K S'; C = KU' KU (in L) */
    for (i = 0; i < k; ++i) {
        for (a = 0; a < nu; ++a) {
            KU[i * nu + a] = K[i * n + u[a]];
        }
        wbc_tick_select_act(c, md->act0, K + i * n, KS + i * na);
    }
    /* Jc E rank-deficient (two point feet: the rotation about the line through them)? The rank of KU by
     * pivoted QR (in P): a Cholesky pivot of KU'KU is no rank test (a singular KU'KU gave a last pivot^2
     * of 1.7e-10 cmax on QuadISIR). Rank-deficient: w_matrix_null_space, with that QR */
    memcpy(pj->P, KU, sizeof(wbc_real) * (size_t)(k * nu));
    rank = qr_pivoted(k, nu, pj->P, perm, pj->tauqr, WBC_NULL_RCOND);
    if (rank > 0 && !(wbc_fabs(pj->P[(rank - 1) * nu + rank - 1]) > WBC_WOODBURY_RCOND * wbc_fabs(pj->P[0]))) {
        return 0;
    }
    if (rank < nu) {
        return w_matrix_null_space(c, pj, sc, pj->P, pj->tauqr, nu, rank);
    }
    wbc_la_matmul_tn(nu, k, nu, KU, KU, L);
    if (wbc_la_chol(nu, L) != WBC_LINALG_OK) {
        return 0;
    }
    /* Vt = E' Pi = E' - KU' K (nu x n); SV = S Pi E = (Vt S')' */
    wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, nu, k, n, -WBC_R(1.0), KU, K, WBC_R(0.0), Vt);
    for (a = 0; a < nu; ++a) {
        Vt[a * n + u[a]] += WBC_R(1.0);
    }
    for (i = 0; i < na; ++i) {
        for (a = 0; a < nu; ++a) {
            SV[i * nu + a] = Vt[a * n + c->act_v[i]];
        }
    }
    if (wbc_la_chol_solve(nu, n, L, Vt) != WBC_LINALG_OK) {
        return 0;
    }
    /* W = S - KS' K + SV C^-1 E' Pi */
    wbc_la_gemm(WBC_LA_TRANS, WBC_LA_NOTRANS, na, k, n, -WBC_R(1.0), KS, K, WBC_R(0.0), pj->W);
    for (i = 0; i < na; ++i) {
        pj->W[i * n + c->act_v[i]] += WBC_R(1.0);
    }
    wbc_la_matmul_acc(WBC_LA_NOTRANS, WBC_LA_NOTRANS, na, nu, n, WBC_R(1.0), SV, Vt, pj->W);
    return 1;
}

/* W = (P S')^+ P for the projector (2.57), (2.63), (2.64)-(2.67). */
int wbc_projector_w(const wbc_config *c, int proj, const wbc_tick_model *md, wbc_contact_ws *cd,
                    wbc_projector_ws *pj, const wbc_tick_scratch *sc)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    int r, i, j;
    if (proj == WBC_PROJ_QR && w_matrix_woodbury(c, md, pj, sc)) {
        return WBC_TICK_OK;
    }
    if (proj != WBC_PROJ_QR) {
        wbc_contact_nullspace(c, md, cd);
    }
    if (proj == WBC_PROJ_DIRECT) {
        r = n;
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                pj->P[i * n + j] = cd->Nc[j * n + i];
            }
        }
    } else if (proj == WBC_PROJ_OSC) {
        r = na;
        wbc_la_matmul(n, n, n, cd->Nc, md->Minv, sc->T1);
        for (i = 0; i < na; ++i) {
            memcpy(pj->P + i * n, sc->T1 + c->act_v[i] * n, sizeof(wbc_real) * (size_t)n);
        }
    } else {
        /* P = Q_2' of Jc' = Q [R; 0] (2.64)-(2.67): the last n - k columns of Q, from the LQ of Jc
         * (Jc is finite and k < n: the LQ cannot fail) */
        r = n - k;
        memcpy(pj->QRc, md->Jc, sizeof(wbc_real) * (size_t)(k * n));
        (void)wbc_la_lq(k, n, pj->QRc, pj->tauqr);
        (void)wbc_la_lq_null_rows(k, n, pj->QRc, pj->tauqr, pj->P);
    }
    for (i = 0; i < r; ++i) {
        for (j = 0; j < na; ++j) {
            pj->PS[i * na + j] = pj->P[i * n + c->act_v[j]];
        }
    }
    /* P S' has full row rank for the QR projector when r = n - 3nc < na: its right inverse by Cholesky;
     * the direct and OSC projectors are rank-deficient, and so is a square P S' of the QR projector when
     * the contacts leave a motion no torque reaches (two point feet: the rotation about the line through
     * them; w_matrix_woodbury takes that case unless it is ill-conditioned): SVD with numpy's cut-off */
    if (proj != WBC_PROJ_QR || r >= na ||
        wbc_la_pinv(r, na, pj->PS, WBC_R(0.0), pj->PSp, pj->U, (size_t)n * (size_t)na) != WBC_LINALG_OK) {
        pinv_svd(r, na, pj->PS, WBC_NULL_RCOND, pj->U, pj->V, pj->PSp);
    }
    wbc_la_matmul(na, r, n, pj->PSp, pj->P, pj->W);
    return WBC_TICK_OK;
}
