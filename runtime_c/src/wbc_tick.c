/*
 * wbc_tick.c - the controller tick after the kinematics kernel (port of sim_harness/oracle.py).
 *
 * Equations (thesis numbers, as in the reference):
 *   contact dynamics (2.49), (2.57)-(2.58)      contact_dynamics
 *   prioritized tasks (2.68)-(2.69)              prioritize
 *   impedances (3.4)-(3.9), Gamma (3.10)         build_tasks, indirect_impedance, gamma
 *   projectors (2.57), (2.63), (2.64)-(2.67)     w_matrix
 *   pseudo-inverse dynamics (3.13)               pinv_torque
 *   inequality rows (3.19) / (3.39)              constraint_rows
 *   P-WQP (3.14)-(3.20), P-HQP (3.22)-(3.40), P-HWQP Algorithm 1
 * All matrices row-major; the kernel outputs (column-major) are copied in first.
 */
/* Loop unrolling for the short fixed-trip-count loops of this file (GCC; -O2 leaves them rolled);
 * no effect on the floating-point results (no reassociation). */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#pragma GCC optimize("unroll-loops")
#endif
#include "wbc_tick.h"
#include "wbc_v2d.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "wbc_linalg.h"
#include "wbc_qp.h"

#define PI_D 3.14159265358979323846

static const char *const status_messages[] = {
    "ok",
    "a required pointer is NULL",
    "invalid config (sizes, indices or task level order)",
    "work buffer too small (see wbc_tick_work_size)",
    "NaN or inf in q, v, the reference or a kernel output",
    "mass matrix or contact inertia J_c M^-1 J_c' not positive definite",
    "a QP failed (see info.qp_status)",
    "the torque came out non-finite",
    "invalid settings (controller or projector)",
    "the generated kernel failed",
    "state or torque out of range (see WBC_MAX_ABS_* and the actuator limits)",
    "base quaternion norm farther than WBC_QUAT_NORM_TOL from 1",
};

const char *wbc_tick_status_message(int status)
{
    if (status <= 0 && status >= WBC_TICK_BAD_QUATERNION) {
        return status_messages[-status];
    }
    return "unknown status";
}

void wbc_tick_default_settings(wbc_tick_settings *s)
{
    if (s != NULL) {
        s->controller = WBC_CTRL_PHQP;
        s->projector = WBC_PROJ_QR;
        s->qp_max_iter = 0;
        s->warm_start = 1;
    }
}

/* ---- config and work layout ------------------------------------------------------------ */

static int task_rows(const wbc_config *c, int t)
{
    return c->task_type[t] == WBC_TASK_WHEELS ? c->nw : 6;
}

/* Every number of a config a tick relies on: finite where the controller does arithmetic with it,
 * non-negative where it is a gain or a bound magnitude, min <= max (NaN fails every test here). */
static int all_nonneg_finite(const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!(x[i] >= 0.0) || !isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

static int config_numbers_check(const wbc_config *c)
{
    int i;
    const double scalar_gains[] = {c->wheel_kp, c->wheel_kd, c->limit_kp, c->limit_kd, c->limit_margin,
                                   c->rel_height_kp, c->rel_height_kd, c->level_z_kp, c->level_z_kd};
    if (!all_nonneg_finite(c->com_kp, 3) || !all_nonneg_finite(c->com_kd, 3) ||
        !all_nonneg_finite(c->angmom_kd, 3) || !all_nonneg_finite(c->base_rot_kp, 3) ||
        !all_nonneg_finite(c->base_rot_kd, 3) || !all_nonneg_finite(c->base_pos_kp, 3) ||
        !all_nonneg_finite(c->base_pos_kd, 3) || !all_nonneg_finite(c->wheel_rel_kp, 3) ||
        !all_nonneg_finite(c->wheel_rel_kd, 3) || !all_nonneg_finite(c->frame_kp, 6) ||
        !all_nonneg_finite(c->frame_kd, 6) ||
        !all_nonneg_finite(scalar_gains, (int)(sizeof scalar_gains / sizeof scalar_gains[0])) ||
        !wbc_all_finite(c->wheel_rel_nominal, 3 * c->nc)) {
        return WBC_TICK_INVALID_CONFIG;
    }
    for (i = 0; i < c->ntask; ++i) {
        if (!isfinite(c->task_weight[i])) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    for (i = 0; i < c->na; ++i) {  /* limits may be infinite, never NaN or inverted */
        if (!(c->q_lower[i] <= c->q_upper[i]) || !(c->v_max[i] >= 0.0) || !(c->tau_max[i] >= 0.0)) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    for (i = 0; i < 3; ++i) {
        if (!(c->base_pos_min[i] <= c->base_pos_max[i]) || !(c->base_rpy_min[i] <= c->base_rpy_max[i])) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    return WBC_TICK_OK;
}

int wbc_config_check(const wbc_config *c)
{
    int i;
    if (c == NULL) {
        return WBC_TICK_NULL_INPUT;
    }
    if (c->nv < 7 || c->nv > WBC_MAX_NV || c->na < 1 || c->na > WBC_MAX_NA || c->na > c->nv - 6 ||
        c->nc < 1 || c->nc > WBC_MAX_CONTACTS || 3 * c->nc >= c->nv || c->nw < 0 || c->nw > c->nv ||
        c->nf < 0 || c->nf > WBC_MAX_FRAMES || c->ntask < 1 || c->ntask > WBC_MAX_TASKS) {
        return WBC_TICK_INVALID_CONFIG;
    }
    if (c->act_v == NULL || c->task_type == NULL || c->task_level == NULL || c->task_weight == NULL ||
        c->q_lower == NULL || c->q_upper == NULL || c->v_max == NULL || c->tau_max == NULL ||
        c->wheel_rel_nominal == NULL || (c->nw > 0 && c->wheel_v == NULL)) {
        return WBC_TICK_NULL_INPUT;
    }
    for (i = 0; i < c->na; ++i) {
        if (c->act_v[i] < 6 || c->act_v[i] >= c->nv) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    for (i = 0; i < c->nw; ++i) {
        if (c->wheel_v[i] < 6 || c->wheel_v[i] >= c->nv) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    for (i = 0; i < c->ntask; ++i) {
        int ty = c->task_type[i];
        if (ty < WBC_TASK_CENTROIDAL || ty > WBC_TASK_FRAME || !(c->task_weight[i] > 0.0) ||
            (i > 0 && c->task_level[i] < c->task_level[i - 1]) ||
            (ty == WBC_TASK_WHEELS && c->nw < 1)) {
            return WBC_TICK_INVALID_CONFIG;
        }
        if (ty == WBC_TASK_FRAME &&
            (c->task_frame == NULL || c->task_frame[i] < 0 || c->task_frame[i] >= c->nf)) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    if (!(c->period > 0.0) || !(c->regularization > 0.0) || !(c->damping >= 0.0) ||
        !(c->friction > 0.0) || !isfinite(c->period) || !isfinite(c->regularization) ||
        !isfinite(c->damping) || !isfinite(c->friction)) {
        return WBC_TICK_INVALID_CONFIG;
    }
    return config_numbers_check(c);
}

/* Every array of the work buffer. */
typedef struct {
    unsigned char *qpw;  /* ntask QP work buffers of qp_bytes */
    size_t qp_bytes;
    double *Minv, *Jc, *Jcdv, *h, *Rb, *JG, *Jrel, *fJ, *Jh;
    double *Lc, *Jbar, *JbcT, *Nc, *hc, *Jbh, *Cp, *Jct, *JcMt, *JbB;
    double *J, *Jdv, *xdd, *tauim, *Jp, *Lam, *JbarT, *hpre, *hb, *Npre;
    double *tauind, *Gamma, *W, *Wt, *JpM, *JcM, *X, *XYt, *XW, *YW;
    double *P, *PS, *PSp, *U, *V, *QRc, *tauqr;
    double *T1, *T2, *T3, *v1, *v2, *v3, *v4;
    double *At, *WA, *Bt, *wt, *xt, *H, *g, *Acon, *lb, *ub, *D, *e, *Ac, *Bc, *Aq, *Bq, *x, *L,
        *Hs, *tau;
    int row0[WBC_MAX_TASKS + 1];
    int lam0[WBC_MAX_TASKS];
    int mtot, lamtot, mcon;
    int act0;            /* act_v[0] when the actuated joints are v indices act_v[0], act_v[0] + 1, ...
                            (every joint actuated, in order: S' a block of the identity), else -1 */
    size_t total;
} layout;

static double *carve(unsigned char *base, size_t *off, int count)
{
    double *p = base != NULL ? (double *)(void *)(base + *off) : NULL;
    *off += sizeof(double) * (size_t)(count > 0 ? count : 1);
    return p;
}

/* Fill lay (pointers NULL when base is NULL); config must be valid. */
static void make_layout(const wbc_config *c, unsigned char *base, layout *lay)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc, T = c->ntask, nf = c->nf;
    int t, mt, lt, nn, mmax = 1;
    size_t off;
    memset(lay, 0, sizeof(*lay));
    mt = 0;
    lt = 0;
    for (t = 0; t < T; ++t) {
        int m = task_rows(c, t);
        lay->row0[t] = mt;
        lay->lam0[t] = lt;
        if (m > mmax) {
            mmax = m;
        }
        mt += m;
        lt += m * m;
    }
    lay->row0[T] = mt;
    lay->mtot = mt;
    lay->lamtot = lt;
    lay->mcon = 2 * na + 6 + 5 * c->nc;   /* (3.39): the joint position and velocity rows share a row */
    nn = n * n;
    lay->qp_bytes = (wbc_qp_work_size(na, lay->mcon) + 7u) & ~(size_t)7u;
    off = 0;
    lay->qpw = base;
    off += lay->qp_bytes * (size_t)T;
    lay->Minv = carve(base, &off, nn);
    /* [Jc; J_pre] and [Jbar_c'; Jbar'] stacked: J_pre,t = J - (J [Jbar_c'; Jbar'_<t]') [Jc; J_pre,<t] */
    lay->Jc = carve(base, &off, (k + mt) * n);
    lay->Jp = lay->Jc != NULL ? lay->Jc + k * n : NULL;
    lay->JbcT = carve(base, &off, (k + mt) * n);
    lay->JbarT = lay->JbcT != NULL ? lay->JbcT + k * n : NULL;
    lay->Cp = carve(base, &off, (mt > 6 ? mt : 6) * (k + mt));
    lay->Jct = carve(base, &off, n * k);        /* Jc' (n x k) */
    lay->JcMt = carve(base, &off, n * k);       /* (Jc Minv)' */
    lay->JbB = carve(base, &off, n * (k + mt));  /* [Jbar_c, Jbar'_0', ...] (n x (k + r0 of a task)) */
    lay->Jcdv = carve(base, &off, k);
    lay->h = carve(base, &off, n);
    lay->Rb = carve(base, &off, 9);
    lay->JG = carve(base, &off, 6 * n);
    lay->Jrel = carve(base, &off, k * n);
    lay->Jh = carve(base, &off, n);
    lay->fJ = carve(base, &off, 6 * nf * n);
    lay->Lc = carve(base, &off, k * k);
    lay->Jbar = carve(base, &off, n * k);
    lay->Nc = carve(base, &off, nn);
    lay->hc = carve(base, &off, k);
    lay->Jbh = carve(base, &off, k);
    lay->J = carve(base, &off, mt * n);
    lay->Jdv = carve(base, &off, mt);
    lay->xdd = carve(base, &off, mt);
    lay->tauim = carve(base, &off, T * n);
    lay->Lam = carve(base, &off, lt);
    lay->hpre = carve(base, &off, mt);
    lay->hb = carve(base, &off, mt);
    lay->Npre = carve(base, &off, T * nn);
    lay->tauind = carve(base, &off, n);
    lay->Gamma = carve(base, &off, n);
    lay->W = carve(base, &off, na * n);
    lay->JpM = carve(base, &off, mt * n);
    lay->JcM = carve(base, &off, k * n);
    /* [X; Y]' (and X', Y' apart in X) and [A_q; A_c] stacked ((n + k) x na), W' for the levels */
    lay->X = carve(base, &off, (n + k) * na);
    lay->XYt = carve(base, &off, na * (n + k));
    lay->Wt = carve(base, &off, n * na);
    lay->XW = carve(base, &off, nn);
    lay->YW = carve(base, &off, mmax * (n + k)); /* (m x (n + k)) rows of ([X; Y] W J_pre')' */
    lay->P = carve(base, &off, nn);
    lay->PS = carve(base, &off, n * na);
    lay->PSp = carve(base, &off, na * n);
    lay->U = carve(base, &off, n * na);
    lay->V = carve(base, &off, na * na);
    lay->QRc = carve(base, &off, n * k);
    lay->tauqr = carve(base, &off, k);
    lay->T1 = carve(base, &off, nn);
    lay->T2 = carve(base, &off, nn);
    lay->T3 = carve(base, &off, nn);
    lay->v1 = carve(base, &off, n);
    lay->v2 = carve(base, &off, n);
    lay->v3 = carve(base, &off, n);
    lay->v4 = carve(base, &off, n);
    lay->At = carve(base, &off, mt * na);
    lay->WA = carve(base, &off, mt * na);
    lay->Bt = carve(base, &off, mt);
    lay->wt = carve(base, &off, mt);
    lay->xt = carve(base, &off, mt);
    lay->H = carve(base, &off, na * na);
    lay->g = carve(base, &off, na);
    lay->Acon = carve(base, &off, lay->mcon * na);
    lay->lb = carve(base, &off, lay->mcon);
    lay->ub = carve(base, &off, lay->mcon);
    lay->D = carve(base, &off, na * na);
    lay->e = carve(base, &off, na);
    lay->Aq = carve(base, &off, (n + k) * na);
    lay->Ac = lay->Aq != NULL ? lay->Aq + n * na : NULL;
    lay->Bq = carve(base, &off, 2 * (n + k)); /* [B_q; B_c], then the same at e = 0 */
    lay->Bc = lay->Bq != NULL ? lay->Bq + n : NULL;
    lay->x = carve(base, &off, na);
    lay->L = carve(base, &off, na);
    lay->Hs = carve(base, &off, n);
    lay->tau = carve(base, &off, na);
    lay->total = off;
    lay->act0 = na > 0 ? c->act_v[0] : -1;
    for (t = 0; t < na; ++t) {
        if (c->act_v[t] != c->act_v[0] + t) {
            lay->act0 = -1;
        }
    }
}

/* dst (na) = S x: the actuated entries of x (n), one copy when they are contiguous. */
static void select_act(const wbc_config *c, const layout *w, const double *x, double *dst)
{
    int j;
    if (w->act0 >= 0) {
        memcpy(dst, x + w->act0, sizeof(double) * (size_t)c->na);
        return;
    }
    for (j = 0; j < c->na; ++j) {
        dst[j] = x[c->act_v[j]];
    }
}

size_t wbc_tick_work_size(const wbc_config *c)
{
    layout lay;
    if (wbc_config_check(c) != WBC_TICK_OK) {
        return 0;
    }
    make_layout(c, NULL, &lay);
    return lay.total;
}

/* N_c = 1 - Jbar_c Jc (n x n) from Jbar_c' (the direct / OSC projectors and the views need it). */
static void form_nc(const wbc_config *c, layout *w)
{
    const int n = c->nv, k = 3 * c->nc;
    int i;
    wbc_gemm(WBC_TRANS, WBC_NOTRANS, n, k, n, -1.0, w->JbcT, w->Jc, 0.0, w->Nc);
    for (i = 0; i < n; ++i) {
        w->Nc[i * n + i] += 1.0;
    }
}

/* dst (r x c, row-major) from src (r x c, column-major). */
static void from_colmajor(int r, int c, const double *src, double *dst)
{
    int i, j;
    for (i = 0; i < r; ++i) {
        for (j = 0; j < c; ++j) {
            dst[i * c + j] = src[j * r + i];
        }
    }
}

int wbc_tick_views_get(const wbc_config *c, void *work, size_t work_size, wbc_tick_views *vw)
{
    layout lay;
    int st = wbc_config_check(c), t;
    if (st != WBC_TICK_OK) {
        return st;
    }
    if (work == NULL || vw == NULL) {
        return WBC_TICK_NULL_INPUT;
    }
    make_layout(c, (unsigned char *)work, &lay);
    if (work_size < lay.total) {
        return WBC_TICK_WORK_TOO_SMALL;
    }
    memset(vw, 0, sizeof(*vw));
    vw->Minv = lay.Minv;
    vw->Lc = lay.Lc;
    vw->Jbar_c = lay.Jbar;
    vw->N_c = lay.Nc;
    vw->h_c = lay.hc;
    vw->mtot = lay.mtot;
    for (t = 0; t <= c->ntask; ++t) {
        vw->row0[t] = lay.row0[t];
    }
    for (t = 0; t < c->ntask; ++t) {
        vw->lam0[t] = lay.lam0[t];
    }
    vw->J = lay.J;
    vw->xdd = lay.xdd;
    vw->tau_im = lay.tauim;
    vw->J_pre = lay.Jp;
    vw->Lam = lay.Lam;
    vw->JbarT = lay.JbarT;
    vw->h_pre = lay.hpre;
    vw->N_pre = lay.Npre;
    /* Jbar_c, N_c and N_pre are not needed by the tick itself (it keeps Jbar_c'): formed here */
    {
        const int n = c->nv, k = 3 * c->nc;
        const size_t nn = (size_t)n * (size_t)n;
        from_colmajor(n, k, lay.JbcT, lay.Jbar);
        form_nc(c, &lay);
        /* N_pre,0 = N_c, N_pre,t+1 = N_pre,t - Jbar'_t' J_pre,t */
        memcpy(lay.Npre, lay.Nc, sizeof(double) * nn);
        for (t = 0; t + 1 < c->ntask; ++t) {
            const int r0 = lay.row0[t], m = lay.row0[t + 1] - r0;
            memcpy(lay.Npre + (size_t)(t + 1) * nn, lay.Npre + (size_t)t * nn, sizeof(double) * nn);
            wbc_matmul_acc(WBC_TRANS, WBC_NOTRANS, n, m, n, -1.0, lay.JbarT + r0 * n, lay.Jp + r0 * n,
                           lay.Npre + (size_t)(t + 1) * nn);
        }
    }
    vw->tau_ind = lay.tauind;
    vw->Gamma = lay.Gamma;
    vw->W = lay.W;
    return WBC_TICK_OK;
}

/* ---- small helpers ----------------------------------------------------------------------- */

static void mat3_mul_nt(const double *A, const double *B, double *C) /* C = A B' */
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2];
        }
    }
}

static void mat3_vec(const double *A, const double *x, double *y)
{
    int i;
    for (i = 0; i < 3; ++i) {
        y[i] = A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
    }
}

static void mat3_tvec(const double *A, const double *x, double *y)
{
    int i;
    for (i = 0; i < 3; ++i) {
        y[i] = A[i] * x[0] + A[3 + i] * x[1] + A[6 + i] * x[2];
    }
}

/* Rotation vector w with exp(S(w)) = R (Pinocchio log3). */
static void log3(const double *R, double *w)
{
    const double tr = R[0] + R[4] + R[8];
    double c = 0.5 * (tr - 1.0), theta, f;
    double ax[3];
    ax[0] = R[7] - R[5];
    ax[1] = R[2] - R[6];
    ax[2] = R[3] - R[1];
    if (c > 1.0) {
        c = 1.0;
    } else if (c < -1.0) {
        c = -1.0;
    }
    theta = acos(c);
    if (theta < 1e-4) {
        f = 0.5 + theta * theta / 12.0 + 7.0 * theta * theta * theta * theta / 720.0;
        w[0] = f * ax[0];
        w[1] = f * ax[1];
        w[2] = f * ax[2];
    } else if (PI_D - theta > 1e-3) {
        f = theta / (2.0 * sin(theta));
        w[0] = f * ax[0];
        w[1] = f * ax[1];
        w[2] = f * ax[2];
    } else {
        /* near pi: axis from the symmetric part */
        double a[3], d = 1.0 - c;
        int i, imax = 0;
        for (i = 0; i < 3; ++i) {
            double s = (R[4 * i] - c) / d;
            a[i] = s > 0.0 ? sqrt(s) : 0.0;
            if (a[i] > a[imax]) {
                imax = i;
            }
        }
        for (i = 0; i < 3; ++i) {
            if (i != imax) {
                a[i] = (R[3 * imax + i] + R[3 * i + imax]) / (2.0 * d * a[imax]);
            }
        }
        if (a[0] * ax[0] + a[1] * ax[1] + a[2] * ax[2] < 0.0) {
            a[0] = -a[0];
            a[1] = -a[1];
            a[2] = -a[2];
        }
        w[0] = theta * a[0];
        w[1] = theta * a[1];
        w[2] = theta * a[2];
    }
}

/* Pinocchio matrixToRpy: R = Rz(y) Ry(p) Rx(r). */
static void matrix_to_rpy(const double *R, double *rpy)
{
    const double m = sqrt(R[7] * R[7] + R[8] * R[8]);
    const double p = atan2(-R[6], m);
    if (fabs(fabs(p) - 0.5 * PI_D) < 0.001) {
        rpy[0] = 0.0;
        rpy[2] = atan2(-R[1], R[4]);
    } else {
        rpy[0] = atan2(R[7], R[8]);
        rpy[2] = atan2(R[3], R[0]);
    }
    rpy[1] = p;
}

/* 3x3 inverse by the adjugate (row-major); returns 0 if singular. */
static int inv3(const double *A, double *B)
{
    double det;
    B[0] = A[4] * A[8] - A[5] * A[7];
    B[1] = A[2] * A[7] - A[1] * A[8];
    B[2] = A[1] * A[5] - A[2] * A[4];
    B[3] = A[5] * A[6] - A[3] * A[8];
    B[4] = A[0] * A[8] - A[2] * A[6];
    B[5] = A[2] * A[3] - A[0] * A[5];
    B[6] = A[3] * A[7] - A[4] * A[6];
    B[7] = A[1] * A[6] - A[0] * A[7];
    B[8] = A[0] * A[4] - A[1] * A[3];
    det = A[0] * B[0] + A[1] * B[3] + A[2] * B[6];
    if (det == 0.0 || !(fabs(det) < INFINITY)) {
        return 0;
    }
    {
        int i;
        for (i = 0; i < 9; ++i) {
            B[i] /= det;
        }
    }
    return 1;
}

/*
 * Ap (c x r) = pseudo-inverse of A (r x c) with singular values below rcond * sigma_max dropped
 * (numpy.linalg.pinv), by one-sided Jacobi SVD: U (r x c) and V (c x c) scratch.
 */
static void pinv_svd(int r, int c, const double *A, double rcond, double *U, double *V, double *Ap)
{
    int i, j, p, q, sweep;
    double smax = 0.0;
    memcpy(U, A, sizeof(double) * (size_t)(r * c));
    for (i = 0; i < c * c; ++i) {
        V[i] = 0.0;
    }
    for (i = 0; i < c; ++i) {
        V[i * c + i] = 1.0;
    }
    for (sweep = 0; sweep < 80; ++sweep) {
        int rotated = 0;
        for (p = 0; p < c - 1; ++p) {
            for (q = p + 1; q < c; ++q) {
                double al = 0.0, be = 0.0, ga = 0.0, zeta, t, cs, sn;
                for (i = 0; i < r; ++i) {
                    al += U[i * c + p] * U[i * c + p];
                    be += U[i * c + q] * U[i * c + q];
                    ga += U[i * c + p] * U[i * c + q];
                }
                if (ga == 0.0 || fabs(ga) <= DBL_EPSILON * sqrt(al * be)) {
                    continue;
                }
                rotated = 1;
                zeta = (be - al) / (2.0 * ga);
                t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                cs = 1.0 / sqrt(1.0 + t * t);
                sn = cs * t;
                for (i = 0; i < r; ++i) {
                    const double up = U[i * c + p], uq = U[i * c + q];
                    U[i * c + p] = cs * up - sn * uq;
                    U[i * c + q] = sn * up + cs * uq;
                }
                for (i = 0; i < c; ++i) {
                    const double vp = V[i * c + p], vq = V[i * c + q];
                    V[i * c + p] = cs * vp - sn * vq;
                    V[i * c + q] = sn * vp + cs * vq;
                }
            }
        }
        if (!rotated) {
            break;
        }
    }
    for (i = 0; i < c * r; ++i) {
        Ap[i] = 0.0;
    }
    for (j = 0; j < c; ++j) {
        double s2 = 0.0;
        for (i = 0; i < r; ++i) {
            s2 += U[i * c + j] * U[i * c + j];
        }
        if (sqrt(s2) > smax) {
            smax = sqrt(s2);
        }
    }
    for (j = 0; j < c; ++j) {
        double s2 = 0.0;
        for (i = 0; i < r; ++i) {
            s2 += U[i * c + j] * U[i * c + j];
        }
        if (sqrt(s2) > rcond * smax && s2 > 0.0) {
            /* Ap += V_:j U_:j' / s2 */
            for (p = 0; p < c; ++p) {
                const double vp = V[p * c + j] / s2;
                for (q = 0; q < r; ++q) {
                    Ap[p * r + q] += vp * U[q * c + j];
                }
            }
        }
    }
}

/* ---- the pieces of the tick --------------------------------------------------------------- */

/* (2.49), (2.57)-(2.58): Lc, Jbar_c' (not Jbar_c, not N_c: see form_nc), h_c. */
static int contact_dynamics(const wbc_config *c, layout *w)
{
    const int n = c->nv, k = 3 * c->nc;
    /* JcM (k x n) = Jc Minv; Lc = (JcM Jc')^-1 */
    wbc_matmul(k, n, n, w->Jc, w->Minv, w->JcM);
    /* Lc^-1 = Jc (Jc Minv)': rows of Jc (their zeros skipped) against the rows of (Jc Minv)' */
    from_colmajor(n, k, w->JcM, w->JcMt);
    wbc_matmul(k, n, k, w->Jc, w->JcMt, w->Lc);
    if (wbc_chol(k, w->Lc) != WBC_LINALG_OK || wbc_chol_inverse(k, w->Lc, w->Lc) != WBC_LINALG_OK) {
        return WBC_TICK_SINGULAR;
    }
    /* Jbar_c' = (JcM' Lc)' = Lc JcM (Lc symmetric), kept transposed (long rows); Jbar_c itself and
     * N_c = 1 - Jbar_c Jc are formed only on request (form_nc, wbc_tick_views_get) */
    wbc_matmul(k, k, n, w->Lc, w->JcM, w->JbcT);
    wbc_matvec(k, n, w->JbcT, w->h, w->Jbh); /* Jbar_c' h, kept for prioritize */
    memcpy(w->hc, w->Jbh, sizeof(double) * (size_t)k);
    wbc_gemv(WBC_NOTRANS, k, k, -1.0, w->Lc, w->Jcdv, 1.0, w->hc);
    return WBC_TICK_OK;
}

/* (4.31): ti += J_h' [k (h^d - h) + d (hdot^d - J_h v)], h = p~_G[z] = e_z' R_b'(p_G - p_b), its
 * Jacobian J_h = e_z' (R_b' J_G,lin - E_vb + [p~_G]x E_wb) (4.18a). */
static void height_impedance(const wbc_config *c, const wbc_kernel_outputs *K, const double *v,
                             const wbc_reference *ref, layout *w, double *ti)
{
    const int n = c->nv;
    const double *Rb = w->Rb;
    double d[3], prel[3], hv = 0.0, e;
    int i, j;
    for (i = 0; i < 3; ++i) d[i] = K->com[i] - K->p_b[i];
    mat3_tvec(Rb, d, prel);
    for (j = 0; j < n; ++j) {
        double s = 0.0;
        for (i = 0; i < 3; ++i) s += Rb[3 * i + 2] * w->JG[i * n + j];
        if (j == 2) s -= 1.0;
        if (j == 3) s += -prel[1];
        if (j == 4) s += prel[0];
        w->Jh[j] = s;
        hv += s * v[j];
    }
    e = c->rel_height_kp * (ref->height - prel[2]) + c->rel_height_kd * (ref->height_vel - hv);
    for (j = 0; j < n; ++j) ti[j] += w->Jh[j] * e;
}

/* reference.build_tasks: J, Jdot_v, xdd_ref and the own impedance tau_im of each task. */
static void build_tasks(const wbc_config *c, const wbc_kernel_outputs *K, const double *q,
                        const double *v, const wbc_reference *ref, layout *w)
{
    const int n = c->nv;
    int t, i, j;
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
        double *J = w->J + r0 * n, *Jdv = w->Jdv + r0, *xdd = w->xdd + r0, *ti = w->tauim + t * n;
        double e[6];
        if (c->task_type[t] == WBC_TASK_CENTROIDAL) {
            memcpy(J, w->JG, sizeof(double) * (size_t)(6 * n));
            for (i = 0; i < 6; ++i) {
                Jdv[i] = K->JG_dot_v[i];
            }
            for (i = 0; i < 3; ++i) {
                e[i] = c->com_kp[i] * (ref->com_pos[i] - K->com[i]) +
                       c->com_kd[i] * (ref->com_vel[i] - K->com_vel_k[i]);
                e[3 + i] = c->angmom_kd[i] * (0.0 - K->com_vel_k[3 + i]);
                xdd[i] = ref->com_acc[i];
                xdd[3 + i] = ref->com_ang_acc[i];
            }
            wbc_matvec_t(6, n, J, e, ti);
            if (ref->has_height) height_impedance(c, K, v, ref, w, ti);
        } else if (c->task_type[t] == WBC_TASK_WHEELS) {
            for (i = 0; i < m * n; ++i) {
                J[i] = 0.0;
            }
            for (i = 0; i < n; ++i) {
                ti[i] = 0.0;
            }
            for (i = 0; i < m; ++i) {
                const int iv = c->wheel_v[i];
                J[i * n + iv] = 1.0;
                Jdv[i] = 0.0;
                xdd[i] = ref->wheel_acc[i];
                ti[iv] += c->wheel_kp * (ref->wheel_pos[i] - q[iv + 1]) +
                          c->wheel_kd * (ref->wheel_vel[i] - v[iv]);
            }
        } else {
            const int f = c->task_frame[t];
            double p[3], R[9], Rd[9], Re[9], er[3], vel[6];
            const double *pd = p, *Rdp = R;
            for (i = 0; i < 3; ++i) {
                p[i] = K->frame_p[3 * f + i];
                for (j = 0; j < 3; ++j) {
                    R[3 * i + j] = K->frame_R[(3 * f + j) * 3 + i];
                }
            }
            for (i = 0; i < 6; ++i) {
                for (j = 0; j < n; ++j) {
                    J[i * n + j] = w->fJ[(6 * f + i) * n + j];
                }
                Jdv[i] = K->frame_Jdot_v[6 * f + i];
                xdd[i] = ref->frame_acc != NULL ? ref->frame_acc[6 * f + i] : 0.0;
            }
            if (ref->frame_has_pos != NULL && ref->frame_has_pos[f]) {
                pd = ref->frame_pos + 3 * f;
            }
            if (ref->frame_has_rot != NULL && ref->frame_has_rot[f]) {
                Rdp = ref->frame_rot + 9 * f;
            }
            memcpy(Rd, Rdp, sizeof(Rd));
            mat3_mul_nt(Rd, R, Re);
            log3(Re, er);
            wbc_matvec(6, n, J, v, vel);
            for (i = 0; i < 3; ++i) {
                e[i] = pd[i] - p[i];
                e[3 + i] = er[i];
            }
            for (i = 0; i < 6; ++i) {
                const double vr = ref->frame_vel != NULL ? ref->frame_vel[6 * f + i] : 0.0;
                e[i] = c->frame_kp[i] * e[i] + c->frame_kd[i] * (vr - vel[i]);
            }
            wbc_matvec_t(6, n, J, e, ti);
        }
    }
}

/* (3.7)-(3.9): the impedances acting through every level. */
static void indirect_impedance(const wbc_config *c, const wbc_kernel_outputs *K, const double *q,
                               const double *v, const wbc_reference *ref, layout *w)
{
    const int n = c->nv;
    double *tau = w->tauind;
    const double *Rb = w->Rb;
    double Re[9], er[3], eb[3], a[3], b[3];
    int i, kk;
    for (i = 0; i < n; ++i) {
        tau[i] = 0.0;
    }
    /* (3.7a) base orientation, gains per base axis */
    mat3_mul_nt(ref->base_rot, Rb, Re);
    log3(Re, er);
    mat3_tvec(Rb, er, eb);
    for (i = 0; i < 3; ++i) {
        a[i] = c->base_rot_kp[i] * eb[i] + c->base_rot_kd[i] * (ref->base_omega[i] - v[3 + i]);
    }
    mat3_vec(Rb, a, b);
    mat3_tvec(Rb, b, a);
    for (i = 0; i < 3; ++i) {
        tau[3 + i] += a[i];
    }
    /* (3.7b) base position */
    if (ref->has_base_pos) {
        double vw[3];
        mat3_vec(Rb, v, vw);
        for (i = 0; i < 3; ++i) {
            a[i] = c->base_pos_kp[i] * (ref->base_pos[i] - K->p_b[i]) +
                   c->base_pos_kd[i] * (ref->base_vel[i] - vw[i]);
        }
        mat3_tvec(Rb, a, b);
        for (i = 0; i < 3; ++i) {
            tau[i] += b[i];
        }
    }
    /* (3.8) wheel centres relative to the base */
    for (kk = 0; kk < c->nc; ++kk) {
        const double *pdes = ref->wheel_rel != NULL ? ref->wheel_rel + 3 * kk : c->wheel_rel_nominal + 3 * kk;
        const double *Jr = w->Jrel + 3 * kk * n;
        double jv[3];
        wbc_matvec(3, n, Jr, v, jv);
        for (i = 0; i < 3; ++i) {
            a[i] = c->wheel_rel_kp[i] * (pdes[i] - K->wheel_rel[3 * kk + i]) - c->wheel_rel_kd[i] * jv[i];
        }
        wbc_matvec_t_acc(3, n, Jr, a, tau);
    }
    /* (4.34b) wheel centres level along z_b: contacts 2..nc against the first */
    if (c->level_z_kp != 0.0 || c->level_z_kd != 0.0) {
        const double *J0 = w->Jrel + 2 * n;
        for (kk = 1; kk < c->nc; ++kk) {
            const double *Jk = w->Jrel + (3 * kk + 2) * n;
            double dz = K->wheel_rel[2] - K->wheel_rel[3 * kk + 2], dzv = 0.0, f;
            for (i = 0; i < n; ++i) dzv += (J0[i] - Jk[i]) * v[i];
            f = -c->level_z_kp * dz - c->level_z_kd * dzv;
            for (i = 0; i < n; ++i) tau[i] += (J0[i] - Jk[i]) * f;
        }
    }
    /* (3.9) joint-limit potential */
    if (c->limit_kp != 0.0) {
        for (i = 0; i < c->na; ++i) {
            const int iv = c->act_v[i];
            const double qa = q[iv + 1], va = v[iv];
            const double lo = c->q_lower[i] + c->limit_margin, hi = c->q_upper[i] - c->limit_margin;
            if (qa < lo) {
                tau[iv] += c->limit_kp * (lo - qa) - c->limit_kd * va;
            } else if (qa > hi) {
                tau[iv] += c->limit_kp * (hi - qa) - c->limit_kd * va;
            }
        }
    }
}

/* (2.69): J_pre, Lambda, Jbar', h_pre of every task; then Gamma (3.10). N_pre of task t is
 * N_c - sum_{s<t} Jbar'_s' J_pre,s (the recursion N_pre,s+1 = N_pre,s - Jbar'_s' J_pre,s), so
 * J_pre,t = J N_c - sum_{s<t} (J Jbar'_s') J_pre,s: m-wide products instead of an n x n N_pre per task.
 * N_pre itself is only a view, formed on request (wbc_tick_views_get). */
static int prioritize(const wbc_config *c, layout *w)
{
    const int n = c->nv, k = 3 * c->nc;
    double *a1 = w->v1, *u = w->v2, *C = w->Cp;
    int t, i, j;
    /* a1 = Minv Nc' h + Jbar_c Jc_dot_v, Nc' h = h - Jc' (Jbar_c' h) */
    {
        memcpy(u, w->h, sizeof(double) * (size_t)n);
        wbc_gemv(WBC_TRANS, k, n, -1.0, w->Jc, w->Jbh, 1.0, u);
        wbc_matvec(n, n, w->Minv, u, a1);
        wbc_matvec_t_acc(k, n, w->JbcT, w->Jcdv, a1);
    }
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
        const double *J = w->J + r0 * n;
        double *Jp = w->Jp + r0 * n, *Lam = w->Lam + w->lam0[t], *JbT = w->JbarT + r0 * n;
        double *hb = w->hb + r0, dmax = 0.0;
        /* J_pre = J N_c - sum_{s<t} (J Jbar'_s') J_pre,s = J - C [Jc; J_pre,<t], C = J [Jbar_c'; Jbar'_<t]'
         * = J JbB (the zeros of J skipped); JbB gains the columns Jbar'_(t-1)' */
        if (t == 0) {
            from_colmajor(n, k, w->JbcT, w->JbB);
        } else {
            const int q0 = w->row0[t - 1], ld0 = k + q0, ld = k + r0;
            for (j = n - 1; j >= 0; --j) { /* widen the rows in place, the last one first */
                memmove(w->JbB + j * ld, w->JbB + j * ld0, sizeof(double) * (size_t)ld0);
            }
            for (i = q0; i < r0; ++i) {
                for (j = 0; j < n; ++j) {
                    w->JbB[j * ld + k + i] = w->JbarT[i * n + j];
                }
            }
        }
        wbc_matmul(m, n, k + r0, J, w->JbB, C);
        memcpy(Jp, J, sizeof(double) * (size_t)(m * n));
        wbc_matmul_acc(WBC_NOTRANS, WBC_NOTRANS, m, k + r0, n, -1.0, C, w->Jc, Jp);
        wbc_matmul(m, n, n, Jp, w->Minv, w->JpM + r0 * n);
        wbc_matmul_nt(m, n, m, w->JpM + r0 * n, Jp, Lam);
        for (i = 0; i < m; ++i) {
            if (Lam[i * m + i] > dmax) {
                dmax = Lam[i * m + i];
            }
        }
        if (dmax < 1e-300) {
            dmax = 1e-300;
        }
        if (wbc_damped_inv(m, Lam, sqrt(c->damping * dmax), Lam) != WBC_LINALG_OK) {
            return WBC_TICK_SINGULAR;
        }
        wbc_matmul(m, m, n, Lam, w->JpM + r0 * n, JbT);
        wbc_matvec(m, n, J, a1, hb);
        for (i = 0; i < m; ++i) {
            hb[i] -= w->Jdv[r0 + i];
        }
        wbc_matvec(m, m, Lam, hb, w->hpre + r0);
    }
    /* Gamma = sum_t J_pre' Jbar' (tau_im,t + tau_ind) */
    for (i = 0; i < n; ++i) {
        w->Gamma[i] = 0.0;
    }
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
        double y[WBC_MAX_NV];
        for (i = 0; i < n; ++i) {
            u[i] = w->tauim[t * n + i] + w->tauind[i];
        }
        wbc_matvec(m, n, w->JbarT + r0 * n, u, y);
        wbc_matvec_t_acc(m, n, w->Jp + r0 * n, y, w->Gamma);
    }
    return WBC_TICK_OK;
}

/* b (n) = H b for H = 1 - tau v v', v = [0 (j); 1; v_(j+1..n-1)] (wbc_linalg's house_left on a row). */
static void reflect_row(int n, int j, const double *v, double tau, double *b)
{
    double s;
    int i;
    if (tau == 0.0) {
        return;
    }
    s = b[j];
    for (i = j + 1; i < n; ++i) {
        s += v[i] * b[i];
    }
    s *= tau;
    if (s == 0.0) {
        return;
    }
    b[j] -= s;
    for (i = j + 1; i < n; ++i) {
        b[i] -= s * v[i];
    }
}

/* Householder LQ of A (k x n, k <= n) in place: wbc_qr of A' with the same operations, rows for
 * columns: reflector j is v = [1; A_j,(j+1..)] on entries j.., tau_j; A_jj = R_jj. */
static void lq_rows(int k, int n, double *A, double *tau)
{
    int i, j, rr;
    for (j = 0; j < k; ++j) {
        double *aj = A + j * n;
        double scale = 0.0, x1, sigma = 0.0, mu, v1, beta;
        for (i = j; i < n; ++i) {
            const double a = fabs(aj[i]);
            if (a > scale) {
                scale = a;
            }
        }
        if (scale == 0.0) { /* zero row: H = I, R_jj = 0 */
            tau[j] = 0.0;
            continue;
        }
        x1 = aj[j] / scale;
        for (i = j + 1; i < n; ++i) {
            const double a = aj[i] / scale;
            sigma += a * a;
        }
        if (sigma == 0.0) {
            /* x = x1 e_1: H = I if x1 >= 0, else the sign flip */
            for (i = j + 1; i < n; ++i) {
                aj[i] = 0.0;
            }
            beta = x1 >= 0.0 ? 0.0 : 2.0;
            tau[j] = beta;
            if (beta != 0.0) {
                for (rr = j + 1; rr < k; ++rr) {
                    reflect_row(n, j, aj, beta, A + rr * n);
                }
                aj[j] = -aj[j];
            }
            continue;
        }
        mu = sqrt(x1 * x1 + sigma);
        v1 = x1 <= 0.0 ? x1 - mu : -sigma / (x1 + mu);
        beta = 2.0 * v1 * v1 / (sigma + v1 * v1);
        for (i = j + 1; i < n; ++i) {
            aj[i] = (aj[i] / scale) / v1;
        }
        tau[j] = beta;
        for (rr = j + 1; rr < k; ++rr) {
            reflect_row(n, j, aj, beta, A + rr * n);
        }
        aj[j] = mu * scale;
    }
}

/*
 * W = (P S')^+ P for the QR projector without the null-space basis. P = Q_2' has orthonormal rows,
 * P'P = Pi = 1 - Jc' G^-1 Jc (G = Jc Jc'), and S'S = 1 - E E' with E (n x nu) the unactuated
 * columns. With P S' of full row rank, (P S')^+ = S P' (1 - P E E' P')^-1, and by Woodbury
 * (1 - Pu Pu')^-1 = 1 + Pu (1 - Pu' Pu)^-1 Pu' (Pu = P E; 1 - Pu' Pu = E' (1 - Pi) E = Ku' Ku,
 * K = L^-1 Jc with G = L L', Ku = K E):
 *   W = S Pi + S Pi E (Ku' Ku)^-1 E' Pi.
 * Needs nu <= k and Jc E of full column rank (else returns 0 and the caller takes the basis path).
 */
static int w_matrix_woodbury(const wbc_config *c, layout *w)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc, nu = n - na;
    double *L = w->T1, *K = w->QRc, *KU = w->T3, *Vt = w->XW, *SV = w->PS, *KS = w->U;
    int u[WBC_MAX_NV], mark[WBC_MAX_NV];
    int i, a;
    if (nu > k) {
        return 0;
    }
    for (i = 0; i < n; ++i) {
        mark[i] = 0;
    }
    for (i = 0; i < na; ++i) {
        if (mark[c->act_v[i]]) {
            return 0;
        }
        mark[c->act_v[i]] = 1;
    }
    for (i = 0, a = 0; i < n; ++i) {
        if (!mark[i]) {
            u[a++] = i;
        }
    }
    /* K = L^-1 Jc */
    wbc_matmul(k, n, k, w->Jc, w->Jct, L); /* Jc Jc', the zeros of Jc skipped */
    if (wbc_chol(k, L) != WBC_LINALG_OK) {
        return 0;
    }
    memcpy(K, w->Jc, sizeof(double) * (size_t)(k * n));
    if (wbc_trsm_ln(k, n, L, K) != WBC_LINALG_OK) {
        return 0;
    }
    /* KU = K E, KS = K S'; C = KU' KU (in L) */
    for (i = 0; i < k; ++i) {
        for (a = 0; a < nu; ++a) {
            KU[i * nu + a] = K[i * n + u[a]];
        }
        select_act(c, w, K + i * n, KS + i * na);
    }
    wbc_matmul_tn(nu, k, nu, KU, KU, L);
    if (wbc_chol(nu, L) != WBC_LINALG_OK) {
        return 0;
    }
    /* Vt = E' Pi = E' - KU' K (nu x n); SV = S Pi E = (Vt S')' */
    wbc_gemm(WBC_TRANS, WBC_NOTRANS, nu, k, n, -1.0, KU, K, 0.0, Vt);
    for (a = 0; a < nu; ++a) {
        Vt[a * n + u[a]] += 1.0;
    }
    for (i = 0; i < na; ++i) {
        for (a = 0; a < nu; ++a) {
            SV[i * nu + a] = Vt[a * n + c->act_v[i]];
        }
    }
    if (wbc_chol_solve(nu, n, L, Vt) != WBC_LINALG_OK) {
        return 0;
    }
    /* W = S - KS' K + SV C^-1 E' Pi */
    wbc_gemm(WBC_TRANS, WBC_NOTRANS, na, k, n, -1.0, KS, K, 0.0, w->W);
    for (i = 0; i < na; ++i) {
        w->W[i * n + c->act_v[i]] += 1.0;
    }
    wbc_matmul_acc(WBC_NOTRANS, WBC_NOTRANS, na, nu, n, 1.0, SV, Vt, w->W);
    return 1;
}

/* W = (P S')^+ P for the projector (2.57), (2.63), (2.64)-(2.67). */
static int w_matrix(const wbc_config *c, int proj, layout *w)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    int r, i, j;
    if (proj == WBC_PROJ_QR && w_matrix_woodbury(c, w)) {
        return WBC_TICK_OK;
    }
    if (proj != WBC_PROJ_QR) {
        form_nc(c, w);
    }
    if (proj == WBC_PROJ_DIRECT) {
        r = n;
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                w->P[i * n + j] = w->Nc[j * n + i];
            }
        }
    } else if (proj == WBC_PROJ_OSC) {
        r = na;
        wbc_matmul(n, n, n, w->Nc, w->Minv, w->T1);
        for (i = 0; i < na; ++i) {
            memcpy(w->P + i * n, w->T1 + c->act_v[i] * n, sizeof(double) * (size_t)n);
        }
    } else {
        /* P = the last n - k columns of Q of Jc' = Q R, transposed: row i of P is Q e_(k+i) =
         * H_0 ... H_(k-1) e_(k+i), reflectors from the LQ of Jc */
        r = n - k;
        memcpy(w->QRc, w->Jc, sizeof(double) * (size_t)(k * n));
        lq_rows(k, n, w->QRc, w->tauqr);
        for (i = 0; i < r; ++i) {
            double *b = w->P + i * n;
            for (j = 0; j < n; ++j) {
                b[j] = 0.0;
            }
            b[k + i] = 1.0;
            for (j = k - 1; j >= 0; --j) {
                reflect_row(n, j, w->QRc + j * n, w->tauqr[j], b);
            }
        }
    }
    for (i = 0; i < r; ++i) {
        for (j = 0; j < na; ++j) {
            w->PS[i * na + j] = w->P[i * n + c->act_v[j]];
        }
    }
    /* P S' has full row rank for the QR projector (r = n - 3nc <= na): its right inverse by Cholesky;
     * the direct and OSC projectors are rank-deficient: SVD with numpy's cut-off */
    if (proj != WBC_PROJ_QR || r > na ||
        wbc_pinv(r, na, w->PS, 0.0, w->PSp, w->U, (size_t)n * (size_t)na) != WBC_LINALG_OK) {
        pinv_svd(r, na, w->PS, 1e-12, w->U, w->V, w->PSp);
    }
    wbc_matmul(na, r, n, w->PSp, w->P, w->W);
    return WBC_TICK_OK;
}

/* (3.13): tau = W [Gamma + sum_t J_pre' F_t]. */
static void pinv_torque(const wbc_config *c, layout *w, double *tau)
{
    const int n = c->nv;
    double *Hv = w->v1, *y = w->v2, *s = w->v3;
    int t, i;
    for (i = 0; i < n; ++i) {
        Hv[i] = 0.0;
    }
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
        double z[WBC_MAX_NV], F[WBC_MAX_NV];
        wbc_matvec(n, n, w->Minv, Hv, y);
        wbc_matvec(m, n, w->J + r0 * n, y, z);
        for (i = 0; i < m; ++i) {
            z[i] = w->xdd[r0 + i] - z[i];
        }
        wbc_matvec(m, m, w->Lam + w->lam0[t], z, F);
        for (i = 0; i < m; ++i) {
            F[i] += w->hpre[r0 + i];
        }
        wbc_matvec_t_acc(m, n, w->Jp + r0 * n, F, Hv);
    }
    for (i = 0; i < n; ++i) {
        s[i] = w->Gamma[i] + Hv[i];
    }
    wbc_matvec(c->na, n, w->W, s, tau);
}

/* The maps of constraint_rows, kept transposed: [X; Y]' (na x (n + k)) with Y = -Jbar' S' (k x na),
 * X = Minv Nc' S' (n x na) = Minv S' + (Jc Minv)' Y (N_c' = 1 - Jc' Jbar'), i.e. row j of X' is row
 * act_j of Minv + Y'_j (Jc Minv). Formed as X' (na x n) and Y' (na x k) in w->X, then interleaved. */
static void constraint_maps(const wbc_config *c, layout *w)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    double *Xt = w->X, *Yt = w->X + na * n;
    int i, j;
    for (j = 0; j < na; ++j) {
        memcpy(Xt + j * n, w->Minv + c->act_v[j] * n, sizeof(double) * (size_t)n);
        for (i = 0; i < k; ++i) {
            Yt[j * k + i] = -w->JbcT[i * n + c->act_v[j]];
        }
    }
    wbc_matmul_acc(WBC_NOTRANS, WBC_NOTRANS, na, k, n, 1.0, Yt, w->JcM, Xt);
    for (j = 0; j < na; ++j) {
        memcpy(w->XYt + j * (n + k), Xt + j * n, sizeof(double) * (size_t)n);
        memcpy(w->XYt + j * (n + k) + n, Yt + j * k, sizeof(double) * (size_t)k);
    }
}

/* y (n) = a x, two entries at a time (SLP). */
static void scale_row(int n, double a, const double *restrict x, double *restrict y)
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
static void comb3(int n, double a, const double *restrict x, double b, const double *restrict z,
                  double c, const double *restrict u, double *restrict y)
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

/* (3.39) for tau = D x + e: fills Acon (mcon x na), lb, ub (relaxed by WBC_TICK_RELAX). A_c and A_q
 * are formed from D when fresh, else they are current already (hierarchical updates them with D). */
static int constraint_rows(const wbc_config *c, const wbc_kernel_outputs *K, const double *q,
                           const double *v, layout *w, int fresh)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    const double dt = c->period, h2 = 0.5 * dt * dt, kf = c->friction / sqrt(2.0);
    double *A = w->Acon, *lo = w->lb, *hi = w->ub, *s2 = w->v2;
    const double *Rb = w->Rb;
    int i, row = 0;
    /* A_c = -Jbar' S' D = Y D ; B_c = h_c + Jbar' (Gamma - S' e) = B_c,0 + Y e
     * A_q = Minv (Jc' A_c + S' D) = Minv Nc' S' D = X D ; B_q = Minv (Jc' B_c + S' e - h - Gamma)
     * = B_q,0 + X e, with B_c,0, B_q,0 the values at e = 0 (formed when fresh) */
    if (fresh) {
        double *B0 = w->Bq + n + k, *Bc0 = B0 + n;
        /* [A_q; A_c] = [X; Y] D, formed transposed as D' [X; Y]' (in Acon, not yet filled): the rows
         * of D' are its columns, and a joint without a contact path (an arm) has a unit column in D
         * (W S'), whose zeros are skipped; then transposed back */
        double *AqT = w->Acon;
        wbc_gemm(WBC_TRANS, WBC_NOTRANS, na, na, n + k, 1.0, w->D, w->XYt, 0.0, AqT);
        from_colmajor(n + k, na, AqT, w->Aq);
        memcpy(Bc0, w->hc, sizeof(double) * (size_t)k);
        wbc_matvec_acc(k, n, w->JbcT, w->Gamma, Bc0);
        for (i = 0; i < n; ++i) {
            s2[i] = -w->h[i] - w->Gamma[i];
        }
        wbc_matvec_t_acc(k, n, w->Jc, Bc0, s2);
        wbc_matvec(n, n, w->Minv, s2, B0);
    }
    memcpy(w->Bq, w->Bq + n + k, sizeof(double) * (size_t)(n + k));
    wbc_gemv(WBC_TRANS, na, n + k, 1.0, w->XYt, w->e, 1.0, w->Bq); /* += [X; Y] e */
    /* torques */
    for (i = 0; i < na; ++i, ++row) {
        memcpy(A + row * na, w->D + i * na, sizeof(double) * (size_t)na);
        lo[row] = -c->tau_max[i] - w->e[i];
        hi[row] = c->tau_max[i] - w->e[i];
    }
    /* base position (3.39b), (3.38) */
    {
        double pdot[3], wxv[3], bq[3], cc[3];
        mat3_vec(Rb, v, pdot);
        wxv[0] = v[4] * v[2] - v[5] * v[1];
        wxv[1] = v[5] * v[0] - v[3] * v[2];
        wxv[2] = v[3] * v[1] - v[4] * v[0];
        for (i = 0; i < 3; ++i) {
            bq[i] = w->Bq[i] + wxv[i];
        }
        mat3_vec(Rb, bq, cc);
        for (i = 0; i < 3; ++i, ++row) {
            comb3(na, h2 * Rb[3 * i], w->Aq, h2 * Rb[3 * i + 1], w->Aq + na, h2 * Rb[3 * i + 2],
                  w->Aq + 2 * na, A + row * na);
            cc[i] = K->p_b[i] + pdot[i] * dt + h2 * cc[i];
            lo[row] = c->base_pos_min[i] - cc[i];
            hi[row] = c->base_pos_max[i] - cc[i];
        }
    }
    /* base orientation (3.39c), (3.36)-(3.37) */
    {
        double rpy[3], Th[9], Ti[9], thd[3], Thd[9], tt[3], bq[3], cc[3];
        double sa, ca, sb, cb;
        matrix_to_rpy(Rb, rpy);
        sa = sin(rpy[0]);
        ca = cos(rpy[0]);
        sb = sin(rpy[1]);
        cb = cos(rpy[1]);
        Th[0] = 1.0; Th[1] = 0.0; Th[2] = -sb;
        Th[3] = 0.0; Th[4] = ca; Th[5] = cb * sa;
        Th[6] = 0.0; Th[7] = -sa; Th[8] = ca * cb;
        if (!inv3(Th, Ti)) {
            return WBC_TICK_SINGULAR;
        }
        mat3_vec(Ti, v + 3, thd);
        Thd[0] = 0.0; Thd[1] = 0.0; Thd[2] = -cb * thd[1];
        Thd[3] = 0.0; Thd[4] = -sa * thd[0]; Thd[5] = -sb * sa * thd[1] + cb * ca * thd[0];
        Thd[6] = 0.0; Thd[7] = -ca * thd[0]; Thd[8] = -sa * cb * thd[0] - ca * sb * thd[1];
        mat3_vec(Thd, thd, tt);
        for (i = 0; i < 3; ++i) {
            bq[i] = w->Bq[3 + i] - tt[i];
        }
        mat3_vec(Ti, bq, cc);
        for (i = 0; i < 3; ++i, ++row) {
            comb3(na, h2 * Ti[3 * i], w->Aq + 3 * na, h2 * Ti[3 * i + 1], w->Aq + 4 * na,
                  h2 * Ti[3 * i + 2], w->Aq + 5 * na, A + row * na);
            cc[i] = rpy[i] + thd[i] * dt + h2 * cc[i];
            lo[row] = c->base_rpy_min[i] - cc[i];
            hi[row] = c->base_rpy_max[i] - cc[i];
        }
    }
    /* joint positions (3.39d) and velocities (3.39e), one QP row per joint: both bound S A_q x (the
     * position row is h2 S A_q, the velocity row dt S A_q), so the velocity bounds, relaxed like every
     * row and scaled by h2 / dt, intersect the position bounds: the same feasible set as the two rows */
    for (i = 0; i < na; ++i, ++row) {
        const int iv = c->act_v[i];
        const double cp = q[iv + 1] + v[iv] * dt + h2 * w->Bq[iv];
        const double cv = v[iv] + dt * w->Bq[iv];
        const double r = h2 / dt;
        const double vlo = (-c->v_max[i] - cv - WBC_TICK_RELAX) * r, vhi = (c->v_max[i] - cv + WBC_TICK_RELAX) * r;
        scale_row(na, h2, w->Aq + iv * na, A + row * na);
        lo[row] = fmax(c->q_lower[i] - cp - WBC_TICK_RELAX, vlo) + WBC_TICK_RELAX;   /* relaxed below */
        hi[row] = fmin(c->q_upper[i] - cp + WBC_TICK_RELAX, vhi) - WBC_TICK_RELAX;
    }
    /* contacts (3.39f-j): u.F >= 0, |t.F|, |b.F| <= mu/sqrt2 u.F */
    for (i = 0; i < c->nc; ++i) {
        const double *tc = K->Rc + 9 * i, *bc = K->Rc + 9 * i + 3, *uc = K->Rc + 9 * i + 6;
        const double *Ai = w->Ac + 3 * i * na, *Bi = w->Bc + 3 * i;
        int d;
        for (d = 0; d < 5; ++d, ++row) {
            double dir[3], sb = 0.0;
            int l;
            for (l = 0; l < 3; ++l) {
                const double sg = (d == 1 || d == 3) ? -1.0 : 1.0;
                const double dd = d == 0 ? 0.0 : sg * (d <= 2 ? tc[l] : bc[l]);
                dir[l] = d == 0 ? uc[l] : kf * uc[l] - dd;
                sb += dir[l] * Bi[l];
            }
            comb3(na, dir[0], Ai, dir[1], Ai + na, dir[2], Ai + 2 * na, A + row * na);
            lo[row] = -sb;
            hi[row] = INFINITY;
        }
    }
    for (i = 0; i < row; ++i) {
        lo[i] -= WBC_TICK_RELAX;
        hi[i] += WBC_TICK_RELAX;
    }
    return WBC_TICK_OK;
}

/* Two-lane double vectors: wbc_v2d.h (WBC_V2D, v2_load, v2_store, v2_lane). */

/* The rows r of H = A' B (lower triangle and, where a pair of columns crosses it, one entry above,
 * overwritten by the mirror) over rows i0 .. i0 + CM - 1 of A and B (CM <= 8): each entry the sum over
 * those i in ascending order, kept in registers (a_ir broadcast once per r), stored (first chunk) or
 * added to H. */
#ifdef WBC_V2D
#define GRAM_CHUNK(CM)                                                                             \
    static void gram_chunk##CM(int n, const double *A, const double *B, double *H, int first)     \
    {                                                                                              \
        int r, i, j;                                                                               \
        for (r = 0; r < n; ++r) {                                                                  \
            double *h = H + r * n;                                                                 \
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
                double acc = A[r] * B[j];                                                          \
                for (i = 1; i < CM; ++i) {                                                         \
                    acc += A[i * n + r] * B[i * n + j];                                            \
                }                                                                                  \
                h[j] = first ? acc : h[j] + acc;                                                   \
            }                                                                                      \
        }                                                                                          \
    }
#else
#define GRAM_CHUNK(CM)                                                                             \
    static void gram_chunk##CM(int n, const double *A, const double *B, double *H, int first)     \
    {                                                                                              \
        int r, i, j;                                                                               \
        for (r = 0; r < n; ++r) {                                                                  \
            double *h = H + r * n;                                                                 \
            for (j = 0; j <= r; ++j) {                                                             \
                double acc = A[r] * B[j];                                                          \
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
static void gram_lower(int n, int m, const double *A, const double *B, double *H)
{
    static void (*const chunk[8])(int, const double *, const double *, double *, int) = {
        gram_chunk1, gram_chunk2, gram_chunk3, gram_chunk4,
        gram_chunk5, gram_chunk6, gram_chunk7, gram_chunk8};
    int r, j, i0;
    if (m == 0) {
        for (r = 0; r < n * n; ++r) {
            H[r] = 0.0;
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

/* One QP: min 1/2 x'Hx + g'x, H = At' diag(w) At + eps 1, g = -At' w (xt - Bt), rows Acon. */
static int solve_level(const wbc_config *c, layout *w, int mrows, int qp_index,
                       const wbc_tick_settings *st, wbc_tick_info *info)
{
    const int na = c->na;
    double *WA = w->WA, scale, dmax = 0.0;
    int i, j;
    wbc_qp_problem pb;
    wbc_qp_settings qs;
    wbc_qp_result res;
    int rc;
    /* epsilon of (3.14)/(3.22); every task block is normalized (task_weight_rows), so eps is relative.
     * H is scaled by 1 / max diag: the diagonal first, then the scale folded into the row weights */
    {
        /* d_j = sum_i wt_i At_ij^2, i ascending for every j (the row order of the sums), rows of At
         * streamed (contiguous j) */
        double *d = w->v4;
        for (j = 0; j < na; ++j) {
            d[j] = 0.0;
        }
        for (i = 0; i < mrows; ++i) {
            const double wi = w->wt[i], *ai = w->At + i * na;
            for (j = 0; j < na; ++j) {
                d[j] += wi * ai[j] * ai[j];
            }
        }
        for (j = 0; j < na; ++j) {
            const double dj = fabs(d[j] + c->regularization);
            if (dj > dmax) {
                dmax = dj;
            }
        }
    }
    scale = 1.0 / (dmax > 1e-300 ? dmax : 1e-300);
    for (i = 0; i < mrows; ++i) {
        const double ws = scale * w->wt[i];
        for (j = 0; j < na; ++j) {
            WA[i * na + j] = ws * w->At[i * na + j];
        }
        w->v4[i] = -ws * (w->xt[i] - w->Bt[i]);
    }
    gram_lower(na, mrows, w->At, WA, w->H);
    for (i = 0; i < na; ++i) {
        w->H[i * na + i] += scale * c->regularization;
    }
    wbc_matvec_t(mrows, na, w->At, w->v4, w->g);
    pb.n = na;
    pb.m = w->mcon;
    pb.H = w->H;
    pb.g = w->g;
    pb.A = w->Acon;
    pb.lbA = w->lb;
    pb.ubA = w->ub;
    pb.lb = NULL;
    pb.ub = NULL;
    wbc_qp_default_settings(&qs);
    qs.warm_start = st->warm_start;
    if (st->qp_max_iter > 0) {
        qs.max_iter = st->qp_max_iter;
    }
    rc = wbc_qp_solve(&pb, &qs, w->x, NULL, w->qpw + w->qp_bytes * (size_t)qp_index, w->qp_bytes, &res);
    if (info != NULL && qp_index < WBC_MAX_TASKS) {
        info->qp_status[qp_index] = rc;
        info->qp_iterations[qp_index] = res.iterations;
        info->n_qp = qp_index + 1;
    }
    return rc;
}

/* Weights of one task's rows: weight / max diag(A_t' A_t) — each task enters the cost normalized by
 * its own scale (tasks of a level differ by orders of magnitude in units), see sim_harness/oracle.py. */
static void task_weight_rows(int na, int m, const double *At, double weight, double *wt)
{
    double s = 0.0;
    int i, j;
    double d[WBC_MAX_NA];
    for (j = 0; j < na; ++j) {
        d[j] = 0.0;
    }
    for (i = 0; i < m; ++i) { /* i ascending for every j, rows streamed */
        for (j = 0; j < na; ++j) {
            d[j] += At[i * na + j] * At[i * na + j];
        }
    }
    for (j = 0; j < na; ++j) {
        if (d[j] > s) {
            s = d[j];
        }
    }
    s = weight / (s > 1e-300 ? s : 1.0);
    for (i = 0; i < m; ++i) {
        wt[i] = s;
    }
}

/* Z (m x n) = J_pre Minv + J Minv P of task t, P = sum_{s = t0..t-1} J_pre,s' Jbar'_s (the tasks
 * before t in its QP), with J Minv J_pre,s' = J (J_pre,s Minv)'. Returns J_pre Minv itself when P = 0,
 * else Z. */
static const double *task_z(const wbc_config *c, layout *w, int t, int t0, double *Z)
{
    const int n = c->nv, r0 = w->row0[t], m = w->row0[t + 1] - r0;
    int s;
    if (t == t0) {
        return w->JpM + r0 * n;
    }
    memcpy(Z, w->JpM + r0 * n, sizeof(double) * (size_t)(m * n));
    for (s = t0; s < t; ++s) {
        const int q0 = w->row0[s], ms = w->row0[s + 1] - q0;
        wbc_matmul_nt(m, n, ms, w->J + r0 * n, w->JpM + q0 * n, w->T3);
        wbc_matmul_acc(WBC_NOTRANS, WBC_NOTRANS, m, ms, n, 1.0, w->T3, w->JbarT + q0 * n, Z);
    }
    return Z;
}

/* P-WQP (3.14)-(3.20). */
static int pwqp(const wbc_config *c, const wbc_kernel_outputs *K, const double *q, const double *v,
                layout *w, const wbc_tick_settings *st, wbc_tick_info *info, double *tau)
{
    const int n = c->nv, na = c->na;
    double *Z = w->T2;
    int t, i, j, rc, qrc;
    for (t = 0; t < c->ntask; ++t) {
        const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
        const double *Zt = task_z(c, w, t, 0, Z);
        for (i = 0; i < m; ++i) {
            double zg = 0.0;
            select_act(c, w, Zt + i * n, w->At + (r0 + i) * na);
            for (j = 0; j < n; ++j) {
                zg += Zt[i * n + j] * w->Gamma[j];
            }
            w->Bt[r0 + i] = -zg - w->hb[r0 + i];
            w->xt[r0 + i] = w->xdd[r0 + i];
        }
        task_weight_rows(na, m, w->At + r0 * na, c->task_weight[t], w->wt + r0);
    }
    for (i = 0; i < na * na; ++i) {
        w->D[i] = 0.0;
    }
    for (i = 0; i < na; ++i) {
        w->D[i * na + i] = 1.0;
        w->e[i] = 0.0;
    }
    constraint_maps(c, w);
    rc = constraint_rows(c, K, q, v, w, 1);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    qrc = solve_level(c, w, w->mtot, 0, st, info);
    if (qrc != WBC_QP_OPTIMAL) {   /* the one level failed: no torque of its iterate is trusted */
        memset(tau, 0, sizeof(double) * (size_t)na);
        return WBC_TICK_QP_FAILED;
    }
    memcpy(tau, w->x, sizeof(double) * (size_t)na);
    return WBC_TICK_OK;
}

/* P-HQP (3.22)-(3.40) (one task per level) and P-HWQP (Algorithm 1: tasks of a level together). */
static int hierarchical(const wbc_config *c, const wbc_kernel_outputs *K, const double *q,
                        const double *v, layout *w, int weighted, const wbc_tick_settings *st,
                        wbc_tick_info *info, double *tau)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc;
    double *Z = w->T2, *s = w->v3, *u = w->v2;
    int t0 = 0, t1, level = 0, i, j, t, rc, failed = 0;
    for (i = 0; i < na; ++i) {
        w->L[i] = 0.0;
        tau[i] = 0.0;
        w->e[i] = 0.0;
    }
    for (i = 0; i < n; ++i) {
        w->Hs[i] = 0.0;
    }
    constraint_maps(c, w);
    from_colmajor(n, na, w->W, w->Wt);
    /* D = W N_pre' S' (3.31) of the first level: N_pre = N_c, and W N_c' = W - (W Jc') Jbar' = W since
     * every projector has P Jc' = 0 (Q_2' Jc' = 0, N_c' Jc' = 0, N_c Minv Jc' = 0): D = W S' */
    for (i = 0; i < na; ++i) {
        select_act(c, w, w->W + i * n, w->D + i * na);
    }
    while (t0 < c->ntask) {
        int rows = 0;
        t1 = t0 + 1;
        if (weighted) {
            while (t1 < c->ntask && c->task_level[t1] == c->task_level[t0]) {
                ++t1;
            }
        }
        /* s = S' L - Gamma ; u = Minv Hsum */
        for (i = 0; i < n; ++i) {
            s[i] = -w->Gamma[i];
        }
        for (i = 0; i < na; ++i) {
            s[c->act_v[i]] += w->L[i];
        }
        if (level == 0) { /* Hsum = 0 */
            memset(u, 0, sizeof(double) * (size_t)n);
        } else {
            wbc_matvec(n, n, w->Minv, w->Hs, u);
        }
        for (t = t0; t < t1; ++t) {
            const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
            const double *Zt = task_z(c, w, t, t0, Z), *J = w->J + r0 * n;
            for (i = 0; i < m; ++i) {
                double b = 0.0;
                select_act(c, w, Zt + i * n, w->At + (rows + i) * na);
                /* B_t: Z s + J Minv Hsum (two chains) */
                {
                    double b1 = 0.0;
                    for (j = 0; j + 2 <= n; j += 2) {
                        b += Zt[i * n + j] * s[j] + J[i * n + j] * u[j];
                        b1 += Zt[i * n + j + 1] * s[j + 1] + J[i * n + j + 1] * u[j + 1];
                    }
                    if (j < n) {
                        b += Zt[i * n + j] * s[j] + J[i * n + j] * u[j];
                    }
                    b += b1;
                }
                w->Bt[rows + i] = b - w->hb[r0 + i];
                w->xt[rows + i] = w->xdd[r0 + i];
            }
            task_weight_rows(na, m, w->At + rows * na, c->task_weight[t], w->wt + rows);
            rows += m;
        }
        rc = constraint_rows(c, K, q, v, w, level == 0);
        if (rc != WBC_TICK_OK) {
            return rc;
        }
        if (solve_level(c, w, rows, level, st, info) != WBC_QP_OPTIMAL) {
            failed = 1;            /* a failed level contributes nothing; the levels above stand */
            memset(w->x, 0, sizeof(double) * (size_t)na);
        }
        /* L += tau_i ; Hsum += P (S' L - Gamma), P = sum_t J_pre' Jbar' ; tau += D tau_i ; e = tau */
        for (i = 0; i < na; ++i) {
            w->L[i] += w->x[i];
        }
        for (i = 0; i < n; ++i) {
            s[i] = -w->Gamma[i];
        }
        for (i = 0; i < na; ++i) {
            s[c->act_v[i]] += w->L[i];
        }
        for (t = t0; t < t1 && t1 < c->ntask; ++t) { /* (Hsum is not needed after the last level) */
            const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
            double y[WBC_MAX_NV];
            wbc_matvec(m, n, w->JbarT + r0 * n, s, y);
            wbc_matvec_t_acc(m, n, w->Jp + r0 * n, y, w->Hs);
        }
        wbc_matvec_acc(na, na, w->D, w->x, tau);
        memcpy(w->e, tau, sizeof(double) * (size_t)na);
        /* D of the next level: N_pre,t+1 = N_pre,t - Jbar'_t' J_pre,t, so D -= (W J_pre,t') (Jbar'_t S'),
         * and with it A_q = X D, A_c = Y D */
        for (t = t0; t < t1 && t1 < c->ntask; ++t) {
            const int r0 = w->row0[t], m = w->row0[t + 1] - r0;
            /* transposed factors (m rows): T1 = (W J_pre')' = J_pre W', YW = ([X; Y] W J_pre')' = T1 [X; Y]'
             * (products on the stored transposes W', [X; Y]') */
            wbc_matmul(m, n, na, w->Jp + r0 * n, w->Wt, w->T1);
            for (i = 0; i < m; ++i) {
                select_act(c, w, w->JbarT + (r0 + i) * n, w->T3 + i * na);
            }
            wbc_gemm(WBC_TRANS, WBC_NOTRANS, na, m, na, -1.0, w->T1, w->T3, 1.0, w->D);
            wbc_matmul(m, na, n + k, w->T1, w->XYt, w->YW);
            wbc_gemm(WBC_TRANS, WBC_NOTRANS, n + k, m, na, -1.0, w->YW, w->T3, 1.0, w->Aq);
        }
        t0 = t1;
        ++level;
    }
    return failed ? WBC_TICK_QP_FAILED : WBC_TICK_OK;
}

/* ---- the tick ------------------------------------------------------------------------------- */

static int kernels_finite(const wbc_config *c, const wbc_kernel_outputs *K)
{
    const int n = c->nv, k = 3 * c->nc, nf = c->nf;
    if (K->M == NULL || K->h == NULL || K->Jc == NULL || K->Jc_dot_v == NULL || K->Rc == NULL ||
        K->J_G == NULL || K->JG_dot_v == NULL || K->com == NULL || K->com_vel_k == NULL ||
        K->R_b == NULL || K->p_b == NULL || K->wheel_rel == NULL || K->J_rel == NULL ||
        (nf > 0 && (K->frame_p == NULL || K->frame_R == NULL || K->frame_J == NULL ||
                    K->frame_Jdot_v == NULL))) {
        return WBC_TICK_NULL_INPUT;
    }
    if (!wbc_all_finite(K->M, n * n) || !wbc_all_finite(K->h, n) || !wbc_all_finite(K->Jc, k * n) ||
        !wbc_all_finite(K->Jc_dot_v, k) || !wbc_all_finite(K->Rc, 3 * k) ||
        !wbc_all_finite(K->J_G, 6 * n) || !wbc_all_finite(K->JG_dot_v, 6) ||
        !wbc_all_finite(K->com, 3) || !wbc_all_finite(K->com_vel_k, 6) ||
        !wbc_all_finite(K->R_b, 9) || !wbc_all_finite(K->p_b, 3) ||
        !wbc_all_finite(K->wheel_rel, k) || !wbc_all_finite(K->J_rel, k * n) ||
        (nf > 0 && (!wbc_all_finite(K->frame_p, 3 * nf) || !wbc_all_finite(K->frame_R, 9 * nf) ||
                    !wbc_all_finite(K->frame_J, 6 * nf * n) ||
                    !wbc_all_finite(K->frame_Jdot_v, 6 * nf)))) {
        return WBC_TICK_NONFINITE_INPUT;
    }
    return WBC_TICK_OK;
}

static int reference_finite(const wbc_config *c, const wbc_reference *r)
{
    const int nw = c->nw, nf = c->nf;
    int i;
    if (nw > 0 && (r->wheel_pos == NULL || r->wheel_vel == NULL || r->wheel_acc == NULL)) {
        return WBC_TICK_NULL_INPUT;
    }
    if (!wbc_all_finite(r->com_pos, 3) || !wbc_all_finite(r->com_vel, 3) ||
        !wbc_all_finite(r->com_acc, 3) || !wbc_all_finite(r->base_rot, 9) ||
        !wbc_all_finite(r->base_omega, 3) || !wbc_all_finite(r->com_ang_acc, 3) ||
        (r->has_height && !(isfinite(r->height) && isfinite(r->height_vel))) ||
        (nw > 0 && (!wbc_all_finite(r->wheel_pos, nw) || !wbc_all_finite(r->wheel_vel, nw) ||
                    !wbc_all_finite(r->wheel_acc, nw))) ||
        (r->has_base_pos && (!wbc_all_finite(r->base_pos, 3) || !wbc_all_finite(r->base_vel, 3))) ||
        (r->wheel_rel != NULL && !wbc_all_finite(r->wheel_rel, 3 * c->nc)) ||
        (r->frame_vel != NULL && !wbc_all_finite(r->frame_vel, 6 * nf)) ||
        (r->frame_acc != NULL && !wbc_all_finite(r->frame_acc, 6 * nf))) {
        return WBC_TICK_NONFINITE_INPUT;
    }
    for (i = 0; i < nf; ++i) {
        if (r->frame_has_pos != NULL && r->frame_has_pos[i] &&
            (r->frame_pos == NULL || !wbc_all_finite(r->frame_pos + 3 * i, 3))) {
            return WBC_TICK_NONFINITE_INPUT;
        }
        if (r->frame_has_rot != NULL && r->frame_has_rot[i] &&
            (r->frame_rot == NULL || !wbc_all_finite(r->frame_rot + 9 * i, 9))) {
            return WBC_TICK_NONFINITE_INPUT;
        }
    }
    return WBC_TICK_OK;
}

static int tick(const wbc_config *c, const wbc_kernel_outputs *K, const double *q, const double *v,
                const wbc_reference *ref, const wbc_tick_settings *st, layout *w, double *tau,
                wbc_tick_info *info)
{
    const int n = c->nv, k = 3 * c->nc, nf = c->nf;
    int rc, i, j;
    /* kernel outputs to row-major */
    /* M: only its lower triangle, straight into Minv (wbc_chol reads no more) */
    for (j = 0; j < n; ++j) {
        for (i = j; i < n; ++i) {
            w->Minv[i * n + j] = K->M[j * n + i];
        }
    }
    from_colmajor(k, n, K->Jc, w->Jc);
    memcpy(w->Jct, K->Jc, sizeof(double) * (size_t)(k * n)); /* column-major Jc = row-major Jc' */
    memcpy(w->Jcdv, K->Jc_dot_v, sizeof(double) * (size_t)k);
    memcpy(w->h, K->h, sizeof(double) * (size_t)n);
    from_colmajor(3, 3, K->R_b, w->Rb);
    from_colmajor(6, n, K->J_G, w->JG);
    from_colmajor(k, n, K->J_rel, w->Jrel);
    if (nf > 0) {
        from_colmajor(6 * nf, n, K->frame_J, w->fJ);
    }
    /* M^-1 */
    /* reverse-order factor M = L' L: no fill-in for the kinematic tree's zeros */
    if (wbc_spd_inverse_rev(n, w->Minv, w->T1) != WBC_LINALG_OK) {
        return WBC_TICK_SINGULAR;
    }
    rc = contact_dynamics(c, w);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    build_tasks(c, K, q, v, ref, w);
    indirect_impedance(c, K, q, v, ref, w);
    rc = prioritize(c, w);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    rc = w_matrix(c, st->projector, w);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    if (st->controller == WBC_CTRL_PINV) {
        pinv_torque(c, w, tau);
    } else if (st->controller == WBC_CTRL_PWQP) {
        rc = pwqp(c, K, q, v, w, st, info, tau);
    } else {
        rc = hierarchical(c, K, q, v, w, st->controller == WBC_CTRL_PHWQP, st, info, tau);
    }
    if (rc != WBC_TICK_OK && rc != WBC_TICK_QP_FAILED) {
        return rc;
    }
    /* F_c = -Jbar' S' tau + h_c + Jbar' Gamma */
    if (info != NULL) {
        double *s = w->v1;
        for (i = 0; i < n; ++i) {
            s[i] = w->Gamma[i];
        }
        for (i = 0; i < c->na; ++i) {
            s[c->act_v[i]] -= tau[i];
        }
        memcpy(info->contact_forces, w->hc, sizeof(double) * (size_t)k);
        wbc_matvec_acc(k, n, w->JbcT, s, info->contact_forces);
    }
    return rc;
}

/* q (nv + 1) and v (nv) finite and within the WBC_MAX_ABS_* magnitudes (the quaternion aside). */
static int state_in_range(int nv, const double *q, const double *v)
{
    int i;
    if (!wbc_all_finite(q, nv + 1) || !wbc_all_finite(v, nv)) {
        return WBC_TICK_NONFINITE_INPUT;
    }
    for (i = 0; i < nv; ++i) {
        if (fabs(v[i]) > WBC_MAX_ABS_VELOCITY) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    for (i = 0; i < 3; ++i) {
        if (fabs(q[i]) > WBC_MAX_ABS_POSITION) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    for (i = 7; i < nv + 1; ++i) {
        if (fabs(q[i]) > WBC_MAX_ABS_JOINT) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    return WBC_TICK_OK;
}

int wbc_tick_check_state(int nv, const double *q, const double *v, double *q_out)
{
    double n2 = 0.0, norm;
    int i, rc;
    if (q == NULL || v == NULL || q_out == NULL || nv < 6) {
        return WBC_TICK_NULL_INPUT;
    }
    rc = state_in_range(nv, q, v);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    for (i = 3; i < 7; ++i) {
        n2 += q[i] * q[i];          /* |q_i| <= 1.02 here or it fails below: no overflow, no underflow */
        if (fabs(q[i]) > 1.0 + WBC_QUAT_NORM_TOL) {
            return WBC_TICK_BAD_QUATERNION;
        }
    }
    norm = sqrt(n2);
    if (!(fabs(norm - 1.0) <= WBC_QUAT_NORM_TOL)) {
        return WBC_TICK_BAD_QUATERNION;
    }
    if (q_out != q) {
        memcpy(q_out, q, sizeof(double) * (size_t)(nv + 1));
    }
    if (n2 != 1.0) {
        for (i = 3; i < 7; ++i) {
            q_out[i] = q[i] / norm;
        }
    }
    return WBC_TICK_OK;
}

/* The torque a tick may hand out: finite and within the actuator limits (WBC_TICK_TAU_SLACK). */
static int torque_check(const wbc_config *c, const double *tau)
{
    int i;
    if (!wbc_all_finite(tau, c->na)) {
        return WBC_TICK_NONFINITE_OUTPUT;
    }
    for (i = 0; i < c->na; ++i) {
        if (fabs(tau[i]) > c->tau_max[i] + WBC_TICK_TAU_SLACK(c->tau_max[i])) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    return WBC_TICK_OK;
}

/* Checks before any arithmetic, in order: config, pointers, settings, work, kernel outputs,
 * references, state. */
static int tick_inputs_check(const wbc_config *c, const wbc_kernel_outputs *K, const double *q,
                             const double *v, const wbc_reference *ref,
                             const wbc_tick_settings *settings, void *work, size_t work_size,
                             const double *tau_out, layout *lay)
{
    int rc = wbc_config_check(c);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    if (K == NULL || q == NULL || v == NULL || ref == NULL || work == NULL || tau_out == NULL ||
        settings == NULL) {
        return WBC_TICK_NULL_INPUT;
    }
    if (settings->controller < WBC_CTRL_PINV || settings->controller > WBC_CTRL_PHWQP ||
        settings->projector < WBC_PROJ_QR || settings->projector > WBC_PROJ_OSC) {
        return WBC_TICK_INVALID_SETTINGS;
    }
    if (((size_t)work & (sizeof(double) - 1u)) != 0u) {
        return WBC_TICK_WORK_TOO_SMALL;   /* misaligned: the doubles of the work cannot start there */
    }
    make_layout(c, (unsigned char *)work, lay);
    if (work_size < lay->total) {
        return WBC_TICK_WORK_TOO_SMALL;
    }
    rc = kernels_finite(c, K);
    if (rc == WBC_TICK_OK) {
        rc = reference_finite(c, ref);
    }
    if (rc == WBC_TICK_OK) {
        rc = state_in_range(c->nv, q, v);
    }
    return rc;
}

int wbc_tick_from_kernels(const wbc_config *c, const wbc_kernel_outputs *K, const double *q,
                          const double *v, const wbc_reference *ref, const wbc_tick_settings *settings,
                          void *work, size_t work_size, double *tau_out, wbc_tick_info *info)
{
    wbc_tick_settings defaults;
    layout lay;
    int rc;
    /* zero torque and a clean info first, so that no return path leaves a stale value behind */
    if (info != NULL) {
        memset(info, 0, sizeof(*info));
    }
    if (c != NULL && tau_out != NULL && c->na >= 1 && c->na <= WBC_MAX_NA) {
        memset(tau_out, 0, sizeof(double) * (size_t)c->na);
    }
    if (settings == NULL) {
        wbc_tick_default_settings(&defaults);
        settings = &defaults;
    }
    rc = tick_inputs_check(c, K, q, v, ref, settings, work, work_size, tau_out, &lay);
    if (rc == WBC_TICK_OK) {
        rc = tick(c, K, q, v, ref, settings, &lay, lay.tau, info);
        if (rc == WBC_TICK_OK || rc == WBC_TICK_QP_FAILED) {
            int out = torque_check(c, lay.tau);
            if (out == WBC_TICK_OK && info != NULL && !wbc_all_finite(info->contact_forces, 3 * c->nc)) {
                out = WBC_TICK_NONFINITE_OUTPUT;   /* a finite torque from a non-finite intermediate */
            }
            if (out != WBC_TICK_OK) {
                rc = out;
            } else {
                memcpy(tau_out, lay.tau, sizeof(double) * (size_t)c->na);
            }
        }
    }
    if (info != NULL) {
        info->status = rc;
        if (rc != WBC_TICK_OK && rc != WBC_TICK_QP_FAILED) {
            memset(info->contact_forces, 0, sizeof(info->contact_forces));
        }
    }
    return rc;
}
