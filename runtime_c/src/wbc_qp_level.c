/*
 * wbc_qp_level.c - the QP of one level of P-WQP (3.14)-(3.20) / P-HQP (3.22)-(3.40): the task rows Z of
 * (2.71), their weights, the cost H = A_t' diag(w) A_t + eps 1, and the call to wbc_qp.
 */
#include "wbc_tick_internal.h"

#include <math.h>

#include "wbc_linalg.h"
#include "wbc_qp.h"
#include "wbc_v2d.h"

/* The rows r of H = A' B (lower triangle and, where a pair of columns crosses it, one entry above,
 * overwritten by the mirror) over rows i0 .. i0 + CM - 1 of A and B (CM <= 8): each entry the sum over
 * those i in ascending order, kept in registers (a_ir broadcast once per r), stored (first chunk) or
 * added to H. */
#ifdef WBC_V2D
#define GRAM_CHUNK(CM)                                                                             \
    static void gram_chunk##CM(int n, const wbc_real *A, const wbc_real *B, wbc_real *H, int first)     \
    {                                                                                              \
        int r, i, j;                                                                               \
        for (r = 0; r < n; ++r) {                                                                  \
            wbc_real *h = H + r * n;                                                                 \
            const int len = r + 1, pairs = (len + 1 <= n ? len + 1 : len) / 2;                     \
            wbc_v2d ar[CM];                                                                        \
            for (i = 0; i < CM; ++i) {                                                             \
                const wbc_v2d t = {A[i * n + r], A[i * n + r]};                                    \
                ar[i] = t;                                                                         \
            }                                                                                      \
            for (j = 0; j < 2 * pairs; j += 2) {                                                   \
                wbc_v2d acc = ar[0] * v2_load(B + j);                                              \
                for (i = 1; i < CM; ++i) {                                                         \
                    acc += ar[i] * v2_load(B + i * n + j);                                         \
                }                                                                                  \
                v2_store(h + j, first ? acc : v2_load(h + j) + acc);                               \
            }                                                                                      \
            if (j < len) {                                                                         \
                wbc_real acc = A[r] * B[j];                                                          \
                for (i = 1; i < CM; ++i) {                                                         \
                    acc += A[i * n + r] * B[i * n + j];                                            \
                }                                                                                  \
                h[j] = first ? acc : h[j] + acc;                                                   \
            }                                                                                      \
        }                                                                                          \
    }
#else
#define GRAM_CHUNK(CM)                                                                             \
    static void gram_chunk##CM(int n, const wbc_real *A, const wbc_real *B, wbc_real *H, int first)     \
    {                                                                                              \
        int r, i, j;                                                                               \
        for (r = 0; r < n; ++r) {                                                                  \
            wbc_real *h = H + r * n;                                                                 \
            for (j = 0; j <= r; ++j) {                                                             \
                wbc_real acc = A[r] * B[j];                                                          \
                for (i = 1; i < CM; ++i) {                                                         \
                    acc += A[i * n + r] * B[i * n + j];                                            \
                }                                                                                  \
                h[j] = first ? acc : h[j] + acc;                                                   \
            }                                                                                      \
        }                                                                                          \
    }
#endif
GRAM_CHUNK(1)
GRAM_CHUNK(2)
GRAM_CHUNK(3)
GRAM_CHUNK(4)
GRAM_CHUNK(5)
GRAM_CHUNK(6)
GRAM_CHUNK(7)
GRAM_CHUNK(8)
#undef GRAM_CHUNK

/* H (n x n) = A' B for A, B (m x n), H symmetric (B = diag(w) A): the lower triangle over chunks of
 * up to eight rows of A and B (gram_chunk*), mirrored to the upper one. m = 0 gives H = 0. */
static void gram_lower(int n, int m, const wbc_real *A, const wbc_real *B, wbc_real *H)
{
    static void (*const chunk[8])(int, const wbc_real *, const wbc_real *, wbc_real *, int) = {
        gram_chunk1, gram_chunk2, gram_chunk3, gram_chunk4,
        gram_chunk5, gram_chunk6, gram_chunk7, gram_chunk8};
    int r, j, i0;
    if (m == 0) {
        for (r = 0; r < n * n; ++r) {
            H[r] = 0;
        }
        return;
    }
    for (i0 = 0; i0 < m; i0 += 8) {
        const int cm = m - i0 < 8 ? m - i0 : 8;
        chunk[cm - 1](n, A + i0 * n, B + i0 * n, H, i0 == 0);
    }
    for (r = 0; r < n; ++r) {
        for (j = r + 1; j < n; ++j) {
            H[r * n + j] = H[j * n + r];
        }
    }
}

/* (3.14)/(3.22) one level's QP: min 1/2 x'Hx + g'x, H = At' diag(w) At + eps 1, g = -At' w (xt - Bt),
 * rows Acon. */
/* The level's QP on [x; y] (config.internal_forces, wbc_hqp.c): H_f = [H 0; 0 eps 1], g_f = [g; 0], each
 * row of (3.39) extended by its y coefficients: Z on the torque rows (3.39a), 0 on the rows of the
 * motion (3.39b)-(3.39e), -dir' Nf' on a contact row (the force changes by -Nf' y). */
static void with_internal_forces(const wbc_config *c, const wbc_constraint_ws *cs, wbc_level_ws *lv,
                                 wbc_real eps, wbc_qp_problem *pb)
{
    const int na = c->na, nz = lv->nz, nf = na + nz, k = 3 * c->nc, m = cs->mcon;
    const int r_contacts = m - 5 * c->nc;
    int i, j, z;
    for (i = 0; i < nf * nf; ++i) {
        lv->Hf[i] = 0;
    }
    for (i = 0; i < na; ++i) {
        memcpy(lv->Hf + i * nf, lv->H + i * na, sizeof(wbc_real) * (size_t)na);
        lv->gf[i] = lv->g[i];
    }
    for (z = 0; z < nz; ++z) {
        lv->Hf[(na + z) * nf + na + z] = eps;
        lv->gf[na + z] = 0;
    }
    for (i = 0; i < m; ++i) {
        wbc_real *row = lv->Af + i * nf;
        memcpy(row, cs->Acon + i * na, sizeof(wbc_real) * (size_t)na);
        for (z = 0; z < nz; ++z) {
            wbc_real s = 0;
            if (i < na) {
                s = lv->Zt[z * na + i];
            } else if (i >= r_contacts) {
                const int ic = (i - r_contacts) / 5;
                const wbc_real *dir = lv->cdir + 3 * (i - r_contacts);
                for (j = 0; j < 3; ++j) {
                    s -= dir[j] * lv->Nf[z * k + 3 * ic + j];
                }
            }
            row[na + z] = s;
        }
    }
    pb->n = nf;
    pb->H = lv->Hf;
    pb->g = lv->gf;
    pb->A = lv->Af;
}

int wbc_level_solve(const wbc_config *c, const wbc_constraint_ws *cs, wbc_level_ws *lv, int mrows,
                    int qp_index, int slot, const wbc_tick_settings *st, wbc_tick_info *info)
{
    const int na = c->na;
    wbc_real *WA = lv->WA, *d = lv->d, scale, dmax = 0;
    int i, j;
    wbc_qp_problem pb;
    wbc_qp_settings qs;
    wbc_qp_result res;
    int rc;
    /* epsilon of (3.14)/(3.22); every task block is normalized (wbc_level_task_weights), so eps is relative.
     * H is scaled by 1 / max diag: the diagonal first, then the scale folded into the row weights */
    {
        /* d_j = sum_i wt_i At_ij^2, i ascending for every j (the row order of the sums), rows of At
         * streamed (contiguous j) */
        for (j = 0; j < na; ++j) {
            d[j] = 0;
        }
        for (i = 0; i < mrows; ++i) {
            const wbc_real wi = lv->wt[i], *ai = lv->At + i * na;
            for (j = 0; j < na; ++j) {
                d[j] += wi * ai[j] * ai[j];
            }
        }
        for (j = 0; j < na; ++j) {
            const wbc_real dj = wbc_fabs(d[j] + c->regularization);
            if (dj > dmax) {
                dmax = dj;
            }
        }
    }
    scale = WBC_R(1.0) / (dmax > WBC_TINY ? dmax : WBC_TINY);
    for (i = 0; i < mrows; ++i) {
        const wbc_real ws = scale * lv->wt[i];
        for (j = 0; j < na; ++j) {
            WA[i * na + j] = ws * lv->At[i * na + j];
        }
        d[i] = -ws * (lv->xt[i] - lv->Bt[i]);
    }
    gram_lower(na, mrows, lv->At, WA, lv->H);
    for (i = 0; i < na; ++i) {
        lv->H[i * na + i] += scale * c->regularization;
    }
    wbc_la_matvec_t(mrows, na, lv->At, d, lv->g);
    pb.n = na;
    pb.m = cs->mcon;
    pb.H = lv->H;
    pb.g = lv->g;
    pb.A = cs->Acon;
    if (lv->nz > 0) {
        with_internal_forces(c, cs, lv, scale * c->regularization, &pb);
    }
    pb.lbA = cs->lb;
    pb.ubA = cs->ub;
    pb.lb = NULL;
    pb.ub = NULL;
    wbc_qp_default_settings(&qs);
    qs.warm_start = st->warm_start;
    if (st->qp_max_iter > 0) {
        qs.max_iter = st->qp_max_iter;
    }
    wbc_qp_warm_load(lv->qpw, lv->qp_bytes, lv->warm + lv->warm_bytes * (size_t)slot, lv->warm_bytes);
    rc = wbc_qp_solve(&pb, &qs, lv->nz > 0 ? lv->xf : lv->x, NULL, lv->qpw, lv->qp_bytes, &res);
    wbc_qp_warm_save(lv->qpw, lv->qp_bytes, lv->warm + lv->warm_bytes * (size_t)slot, lv->warm_bytes);
    if (lv->nz > 0) {
        memcpy(lv->x, lv->xf, sizeof(wbc_real) * (size_t)na);
    }
    if (info != NULL && qp_index < WBC_MAX_TASKS) {
        info->qp_status[qp_index] = rc;
        info->qp_iterations[qp_index] = res.iterations;
        info->n_qp = qp_index + 1;
    }
    return rc;
}

/* A frame task's rows are weighted one by one, every other task as a whole: an end effector moves
 * ~1e1 m/s^2 per N m along a row the shoulder and elbow drive and ~1e3 rad/s^2 about a light wrist, so
 * with one scale for its six rows (the wrist's) its translation weighed 1e-4 and eps |tau|^2 let the arm
 * fall under gravity. */
int wbc_level_weight_block(const wbc_config *c, int t, int m)
{
    return c->task_type[t] == WBC_TASK_FRAME ? 1 : m;
}

/* Weights of one task's rows: weight / max diag(A_b' A_b) over each block b of `block` rows (the whole
 * task, or one row of a frame task: wbc_level_weight_block) — each block enters the cost normalized by
 * its own scale (tasks of a level differ by orders of magnitude in units), see sim_harness/oracle.py
 * task_weights. */
void wbc_level_task_weights(int na, int m, int block, const wbc_real *At, wbc_real weight, wbc_real *wt)
{
    int i, j, b0;
    wbc_real d[WBC_MAX_NA];
    for (b0 = 0; b0 < m; b0 += block) {
        const int b1 = b0 + block < m ? b0 + block : m;
        wbc_real s = WBC_R(0.0);
        for (j = 0; j < na; ++j) {
            d[j] = WBC_R(0.0);
        }
        for (i = b0; i < b1; ++i) { /* i ascending for every j, rows streamed */
            for (j = 0; j < na; ++j) {
                d[j] += At[i * na + j] * At[i * na + j];
            }
        }
        for (j = 0; j < na; ++j) {
            if (d[j] > s) {
                s = d[j];
            }
        }
        s = weight / (s > WBC_TINY ? s : WBC_R(1.0));
        for (i = b0; i < b1; ++i) {
            wt[i] = s;
        }
    }
}

/* Z (m x n) = J_pre Minv + J Minv P of task t, P = sum_{s = t0..t-1} J_pre,s' Jbar'_s (the tasks
 * before t in its QP), with J Minv J_pre,s' = J (J_pre,s Minv)'. Returns J_pre Minv itself when P = 0,
 * else Z. */
const wbc_real *wbc_level_task_z(const wbc_config *c, const wbc_tick_ws *w, int t, int t0, wbc_real *Z)
{
    const int n = c->nv, r0 = w->tk.row0[t], m = w->tk.row0[t + 1] - r0;
    int s;
    if (t == t0) {
        return w->pr.JpM + r0 * n;
    }
    memcpy(Z, w->pr.JpM + r0 * n, sizeof(wbc_real) * (size_t)(m * n));
    for (s = t0; s < t; ++s) {
        const int q0 = w->tk.row0[s], ms = w->tk.row0[s + 1] - q0;
        wbc_la_matmul_nt(m, n, ms, w->tk.J + r0 * n, w->pr.JpM + q0 * n, w->sc.T3);
        wbc_la_matmul_acc(WBC_LA_NOTRANS, WBC_LA_NOTRANS, m, ms, n, WBC_R(1.0), w->sc.T3, w->pr.JbarT + q0 * n, Z);
    }
    return Z;
}
