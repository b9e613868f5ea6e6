/*
 * wbc_tick.c - the controller tick after the kinematics kernel (port of sim_harness/oracle.py): the
 * work layout, the views, and the driver that runs the steps in order:
 *   contact dynamics (2.49), (2.58)               wbc_contact.c
 *   task impedances (3.4)-(3.9)                   wbc_impedance.c
 *   prioritized tasks (2.68)-(2.69)               wbc_priority.c
 *   Gamma (3.10)                                  wbc_impedance.c
 *   projectors (2.57), (2.63), (2.64)-(2.67)      wbc_projector.c
 *   pseudo-inverse dynamics (3.13)                wbc_pic.c
 *   inequality rows (3.39)                        wbc_constraints.c
 *   P-WQP (3.14)-(3.20)                           wbc_pwqp.c, wbc_qp_level.c
 *   P-HQP (3.22)-(3.40), P-HWQP Algorithm 1       wbc_hqp.c, wbc_qp_level.c
 * The contacts in stance and the tasks on this tick: wbc_active.c (every later step sees a config of
 * those only). Checks of the inputs and outputs: wbc_tick_check.c. All matrices row-major; the kernel outputs
 * (column-major) are copied in first.
 */
#include "wbc_tick_internal.h"

#include <math.h>

#include "wbc_linalg.h"
#include "wbc_qp.h"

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
    "no contact in stance, or a contact_active / task_active entry not 0 or 1",
};

/* sizeof(wbc_real): 8, or 4 in a WBC_REAL=float build (a ctypes loader picks its struct mirrors by it) */
const int wbc_real_size = (int)sizeof(wbc_real);

const char *wbc_tick_status_message(int status)
{
    if (status <= 0 && status >= WBC_TICK_BAD_CONTACT_SET) {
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

/* ---- work layout ---------------------------------------------------------------------------- */

static int task_rows(const wbc_config *c, int t)
{
    switch (c->task_type[t]) {
    case WBC_TASK_WHEELS: return c->nw;
    case WBC_TASK_ORIENTATION:
    case WBC_TASK_SWING:
    case WBC_TASK_LEG:
    case WBC_TASK_COM:
    case WBC_TASK_ANGMOM: return 3;
    default: return 6;
    }
}

/* Bump allocator over the work buffer: count doubles (at least one) at off; NULL when sizing only. */
typedef struct {
    unsigned char *base; /* work buffer, NULL to size it */
    size_t off;          /* bytes taken so far */
} carver;

static wbc_real *carve(carver *cv, int count)
{
    wbc_real *p = cv->base != NULL ? (wbc_real *)(void *)(cv->base + cv->off) : NULL;
    cv->off += sizeof(wbc_real) * (size_t)(count > 0 ? count : 1);
    return p;
}

/* p + offset: a block inside a carved stack (NULL when sizing only). */
static wbc_real *below(wbc_real *p, int offset)
{
    return p != NULL ? p + offset : NULL;
}

static void layout_model(const wbc_config *c, carver *cv, const wbc_task_ws *tk, wbc_tick_ws *w)
{
    const int n = c->nv, k = 3 * c->nc, mt = tk->mtot;
    int t;
    w->md.Minv = carve(cv, n * n);
    /* [Jc; J_pre] and [Jbar_c'; Jbar'] stacked: J_pre,t = J - (J [Jbar_c'; Jbar'_<t]') [Jc; J_pre,<t] */
    w->md.Jc = carve(cv, (k + mt) * n);
    w->pr.Jp = below(w->md.Jc, k * n);
    w->cd.JbcT = carve(cv, (k + mt) * n);
    w->pr.JbarT = below(w->cd.JbcT, k * n);
    w->md.Jct = carve(cv, n * k);   /* no longer filled (J_c J_c' is wbc_la_matmul_nt_lower's); kept: layout */
    w->md.Jcdv = carve(cv, k);
    w->md.h = carve(cv, n);
    w->md.Rb = carve(cv, 9);
    w->md.JG = carve(cv, 6 * n);
    w->md.Jrel = carve(cv, k * n);
    w->md.fJ = carve(cv, 6 * c->nf * n);
    w->md.act0 = c->act_v[0];
    for (t = 0; t < c->na; ++t) {
        if (c->act_v[t] != c->act_v[0] + t) {
            w->md.act0 = -1;
        }
    }
    w->sc.T1 = carve(cv, n * n);
    w->sc.T2 = carve(cv, n * n);
    w->sc.T3 = carve(cv, n * n);
    w->sc.v1 = carve(cv, n);
    w->sc.v2 = carve(cv, n);
    w->sc.v3 = carve(cv, n);
}

static void layout_dynamics(const wbc_config *c, carver *cv, int lamtot, wbc_tick_ws *w)
{
    const int n = c->nv, k = 3 * c->nc, T = c->ntask, mt = w->tk.mtot;
    w->cd.JcM = carve(cv, k * n);
    w->cd.JcMt = carve(cv, n * k);  /* no longer filled (wbc_contact.c); kept: the layout */
    w->cd.Lc = carve(cv, k * k);
    w->cd.Jbar = carve(cv, n * k);
    w->cd.Nc = carve(cv, n * n);
    w->cd.Jbh = carve(cv, k);
    w->cd.hc = carve(cv, k);
    w->tk.J = carve(cv, mt * n);
    w->tk.Jdv = carve(cv, mt);
    w->tk.xdd = carve(cv, mt);
    w->tk.tauim = carve(cv, T * n);
    w->tk.tauind = carve(cv, n);
    w->tk.Gamma = carve(cv, n);
    w->tk.Jh = carve(cv, n);
    w->pr.JpM = carve(cv, mt * n);
    w->pr.Lam = carve(cv, lamtot);
    w->pr.hb = carve(cv, mt);
    w->pr.hpre = carve(cv, mt);
    w->pr.Cp = carve(cv, (mt > 6 ? mt : 6) * (k + mt));
    w->pr.JbB = carve(cv, n * (k + mt));
    w->pr.Npre = carve(cv, T * n * n);
}

static void layout_controllers(const wbc_config *c, carver *cv, int mmax, wbc_tick_ws *w)
{
    const int n = c->nv, na = c->na, k = 3 * c->nc, mt = w->tk.mtot, mcon = w->cs.mcon;
    w->pj.W = carve(cv, na * n);
    w->pj.P = carve(cv, n * n);
    w->pj.PS = carve(cv, n * na);
    w->pj.PSp = carve(cv, na * n);
    w->pj.U = carve(cv, n * na);
    w->pj.V = carve(cv, na * na);
    w->pj.QRc = carve(cv, n * k);
    w->pj.tauqr = carve(cv, k);
    w->pj.Vt = carve(cv, n * n);
    w->cs.X = carve(cv, (n + k) * na);
    w->cs.XYt = carve(cv, na * (n + k));
    w->cs.D = carve(cv, na * na);
    w->cs.e = carve(cv, na);
    w->cs.Aq = carve(cv, (n + k) * na);
    w->cs.Ac = below(w->cs.Aq, n * na);
    w->cs.Bq = carve(cv, 2 * (n + k)); /* [B_q; B_c], then the same at e = 0 */
    w->cs.Bc = below(w->cs.Bq, n);
    w->cs.Acon = carve(cv, mcon * na);
    w->cs.lb = carve(cv, mcon);
    w->cs.ub = carve(cv, mcon);
    w->lv.At = carve(cv, mt * na);
    w->lv.WA = carve(cv, mt * na);
    w->lv.Bt = carve(cv, mt);
    w->lv.wt = carve(cv, mt);
    w->lv.xt = carve(cv, mt);
    w->lv.H = carve(cv, na * na);
    w->lv.g = carve(cv, na);
    w->lv.x = carve(cv, na);
    w->lv.L = carve(cv, na);
    w->lv.Hs = carve(cv, n);
    w->lv.Wt = carve(cv, n * na);
    w->lv.YW = carve(cv, mmax * (n + k));
    w->lv.d = carve(cv, mt > na ? mt : na);
    if (c->internal_forces) {
        const int nf = na + k;
        w->lv.Nf = carve(cv, k * k);
        w->lv.Zt = carve(cv, k * na);
        w->lv.G = carve(cv, n * k);
        w->lv.gtau = carve(cv, n > k ? n : k);
        w->lv.cdir = carve(cv, 5 * k);
        w->lv.Hf = carve(cv, nf * nf);
        w->lv.gf = carve(cv, nf);
        w->lv.Af = carve(cv, mcon * nf);
        w->lv.xf = carve(cv, nf);
    }
    w->tau = carve(cv, na);
}

/* The part of the work that does not depend on the tick's sets, sized for every contact and task of the
 * config (full): the signature of the last tick's sets, one QP warm-start record per task (a level's is
 * that of its first task), the QP work all levels share, the gathered stance rows. */
static void layout_persistent(const wbc_config *full, unsigned char *base, carver *cv, wbc_tick_ws *w)
{
    const int n = full->nv, k = 3 * full->nc;
    const int mcon = 2 * full->na + 6 + 5 * full->nc;
    /* with internal forces the QP has up to na + k unknowns (wbc_hqp.c) */
    const int nqp = full->na + (full->internal_forces ? k : 0);
    w->signature = base != NULL ? (unsigned long *)(void *)base : NULL;
    cv->off = sizeof(wbc_real);
    w->lv.warm_bytes = (wbc_qp_warm_size(nqp) + 7u) & ~(size_t)7u;
    w->lv.warm = base != NULL ? base + cv->off : NULL;
    cv->off += w->lv.warm_bytes * (size_t)full->ntask;
    w->lv.qp_bytes = (wbc_qp_work_size(nqp, mcon) + 7u) & ~(size_t)7u;
    w->lv.qpw = base != NULL ? base + cv->off : NULL;
    cv->off += w->lv.qp_bytes;
    w->ab.Jc = carve(cv, k * n);
    w->ab.J_rel = carve(cv, k * n);
    w->ab.Jc_dot_v = carve(cv, k);
    w->ab.Rc = carve(cv, 3 * k);
    w->ab.wheel_rel = carve(cv, k);
    w->ab.ref_wheel_rel = carve(cv, k);
}

/* Fill w (pointers NULL when base is NULL) for the sets of c (a wbc_active config of full, or full
 * itself); both valid. Every size is non-decreasing in nc and the task rows: full's layout is the
 * largest. */
static void tick_layout(const wbc_config *full, const wbc_config *c, unsigned char *base, wbc_tick_ws *w)
{
    const int T = c->ntask;
    int t, mt = 0, lt = 0, mmax = 1;
    carver cv;
    memset(w, 0, sizeof(*w));
    for (t = 0; t < T; ++t) {
        int m = task_rows(c, t);
        w->tk.row0[t] = mt;
        w->pr.lam0[t] = lt;
        if (m > mmax) {
            mmax = m;
        }
        mt += m;
        lt += m * m;
    }
    w->tk.row0[T] = mt;
    w->tk.mtot = mt;
    w->cs.mcon = 2 * c->na + 6 + 5 * c->nc;   /* (3.39): the joint position and velocity rows share a row */
    cv.base = base;
    layout_persistent(full, base, &cv, w);
    for (t = 0; t < T; ++t) {
        w->lv.slot[t] = t;
    }
    layout_model(c, &cv, &w->tk, w);
    layout_dynamics(c, &cv, lt, w);
    layout_controllers(c, &cv, mmax, w);
    w->total = cv.off;
}

size_t wbc_tick_work_size(const wbc_config *c)
{
    wbc_tick_ws w;
    if (wbc_config_check(c) != WBC_TICK_OK) {
        return 0;
    }
    tick_layout(c, c, NULL, &w);
    return w.total;
}

int wbc_tick_views_get(const wbc_config *c, void *work, size_t work_size, wbc_tick_views *vw)
{
    wbc_tick_ws w;
    int st = wbc_config_check(c), t;
    if (st != WBC_TICK_OK) {
        return st;
    }
    if (work == NULL || vw == NULL) {
        return WBC_TICK_NULL_INPUT;
    }
    tick_layout(c, c, (unsigned char *)work, &w);
    if (work_size < w.total) {
        return WBC_TICK_WORK_TOO_SMALL;
    }
    memset(vw, 0, sizeof(*vw));
    vw->Minv = w.md.Minv;
    vw->Lc = w.cd.Lc;
    vw->Jbar_c = w.cd.Jbar;
    vw->N_c = w.cd.Nc;
    vw->h_c = w.cd.hc;
    vw->mtot = w.tk.mtot;
    for (t = 0; t <= c->ntask; ++t) {
        vw->row0[t] = w.tk.row0[t];
    }
    for (t = 0; t < c->ntask; ++t) {
        vw->lam0[t] = w.pr.lam0[t];
    }
    vw->J = w.tk.J;
    vw->xdd = w.tk.xdd;
    vw->tau_im = w.tk.tauim;
    vw->J_pre = w.pr.Jp;
    vw->Lam = w.pr.Lam;
    vw->JbarT = w.pr.JbarT;
    vw->h_pre = w.pr.hpre;
    vw->N_pre = w.pr.Npre;
    /* Jbar_c, N_c and N_pre are not needed by the tick itself (it keeps Jbar_c'): formed here */
    wbc_tick_from_colmajor(c->nv, 3 * c->nc, w.cd.JbcT, w.cd.Jbar);
    wbc_contact_nullspace(c, &w.md, &w.cd);
    wbc_priority_nullspaces(c, &w.cd, &w.tk, &w.pr);
    vw->tau_ind = w.tk.tauind;
    vw->Gamma = w.tk.Gamma;
    vw->W = w.pj.W;
    return WBC_TICK_OK;
}

/* ---- the tick ------------------------------------------------------------------------------- */

/* The kernel outputs in row-major (M: its lower triangle only, straight into Minv, which is all
 * wbc_la_spd_inverse_rev reads), then M^-1. */
static int load_kernels(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_tick_ws *w)
{
    const int n = c->nv, k = 3 * c->nc, nf = c->nf;
    int i, j;
    for (j = 0; j < n; ++j) {
        for (i = j; i < n; ++i) {
            w->md.Minv[i * n + j] = K->M[j * n + i];
        }
    }
    wbc_tick_from_colmajor(k, n, K->Jc, w->md.Jc);
    memcpy(w->md.Jcdv, K->Jc_dot_v, sizeof(wbc_real) * (size_t)k);
    memcpy(w->md.h, K->h, sizeof(wbc_real) * (size_t)n);
    wbc_tick_from_colmajor(3, 3, K->R_b, w->md.Rb);
    wbc_tick_from_colmajor(6, n, K->J_G, w->md.JG);
    wbc_tick_from_colmajor(k, n, K->J_rel, w->md.Jrel);
    if (nf > 0) {
        wbc_tick_from_colmajor(6 * nf, n, K->frame_J, w->md.fJ);
    }
    /* reverse-order factor M = L' L: no fill-in for the kinematic tree's zeros */
    if (wbc_la_spd_inverse_rev(n, w->md.Minv, w->sc.T1) != WBC_LINALG_OK) {
        return WBC_TICK_SINGULAR;
    }
    return WBC_TICK_OK;
}

/* (2.51): F_c = -Jbar' S' tau + h_c + Jbar' Gamma (3nc). */
static void contact_forces(const wbc_config *c, const wbc_tick_ws *w, const wbc_real *tau, wbc_real *Fc)
{
    const int n = c->nv, k = 3 * c->nc;
    wbc_real *s = w->sc.v1;
    int i;
    for (i = 0; i < n; ++i) {
        s[i] = w->tk.Gamma[i];
    }
    for (i = 0; i < c->na; ++i) {
        s[c->act_v[i]] -= tau[i];
    }
    memcpy(Fc, w->cd.hc, sizeof(wbc_real) * (size_t)k);
    wbc_la_matvec_acc(k, n, w->cd.JbcT, s, Fc);
}

static int tick(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
                const wbc_reference *ref, const wbc_tick_settings *st, wbc_tick_ws *w, wbc_real *tau,
                wbc_tick_info *info)
{
    int rc = load_kernels(c, K, w);
    if (rc == WBC_TICK_OK) {
        rc = wbc_contact_dynamics(c, &w->md, &w->cd);
    }
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    wbc_task_build(c, K, q, v, ref, &w->md, &w->tk);
    wbc_task_indirect_impedance(c, K, q, v, ref, &w->md, &w->tk);
    rc = wbc_priority_project(c, &w->md, &w->cd, &w->tk, &w->pr, &w->sc);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    wbc_task_gamma(c, &w->pr, &w->tk, w->sc.v2);
    rc = wbc_projector_w(c, st->projector, &w->md, &w->cd, &w->pj, &w->sc);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    if (st->controller == WBC_CTRL_PINV) {
        wbc_pic_torque(c, w, tau);
    } else if (st->controller == WBC_CTRL_PWQP) {
        rc = wbc_pwqp(c, K, q, v, w, st, info, tau);
    } else {
        rc = wbc_hqp(c, K, q, v, w, st->controller == WBC_CTRL_PHWQP, st, info, tau);
    }
    if (rc != WBC_TICK_OK && rc != WBC_TICK_QP_FAILED) {
        return rc;
    }
    if (info != NULL) {
        contact_forces(c, w, tau, info->contact_forces);
    }
    return rc;
}

/* The tick on the contacts in stance and the tasks on (wbc_active.c): lay re-laid for them, the warm
 * starts forgotten when the sets changed since the last tick, the contact forces in contact order. */
static int tick_of_sets(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
                        const wbc_reference *ref, const wbc_tick_settings *st, unsigned char *work,
                        wbc_tick_ws *lay, wbc_tick_info *info)
{
    wbc_active a;
    int rc = wbc_active_select(c, K, ref, &lay->ab, &a), t;
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    if (!a.full) {
        tick_layout(c, &a.c, work, lay);
    }
    for (t = 0; t < a.ntask; ++t) {
        lay->lv.slot[t] = a.task[t];
    }
    lay->tk.Kall = K;
    lay->tk.nc_all = c->nc;
    if (*lay->signature != a.signature) {   /* other sets: every level starts cold */
        memset(lay->lv.warm, 0, lay->lv.warm_bytes * (size_t)c->ntask);
        *lay->signature = a.signature;
    }
    rc = tick(&a.c, &a.K, q, v, &a.ref, st, lay, lay->tau, info);
    if (info != NULL) {
        info->n_stance = a.ns;
        if (!a.full) {
            wbc_active_scatter_forces(&a, c->nc, info->contact_forces, info->contact_forces);
        }
    }
    return rc;
}

/* Checks before any arithmetic, in order: config, pointers, settings, work, kernel outputs,
 * references, state. */
static int tick_inputs_check(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q,
                             const wbc_real *v, const wbc_reference *ref,
                             const wbc_tick_settings *settings, void *work, size_t work_size,
                             const wbc_real *tau_out, wbc_tick_ws *lay)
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
    if (((size_t)work & (sizeof(wbc_real) - 1u)) != 0u) {
        return WBC_TICK_WORK_TOO_SMALL;   /* misaligned: the doubles of the work cannot start there */
    }
    tick_layout(c, c, (unsigned char *)work, lay);
    if (work_size < lay->total) {
        return WBC_TICK_WORK_TOO_SMALL;
    }
    rc = wbc_tick_kernels_finite(c, K);
    if (rc == WBC_TICK_OK) {
        rc = wbc_tick_reference_finite(c, ref);
    }
    if (rc == WBC_TICK_OK) {
        rc = wbc_tick_state_in_range(c->nv, q, v);
    }
    return rc;
}

int wbc_tick_from_kernels(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q,
                          const wbc_real *v, const wbc_reference *ref, const wbc_tick_settings *settings,
                          void *work, size_t work_size, wbc_real *tau_out, wbc_tick_info *info)
{
    wbc_tick_settings defaults;
    wbc_tick_ws lay;
    int rc;
    /* zero torque and a clean info first, so that no return path leaves a stale value behind */
    if (info != NULL) {
        memset(info, 0, sizeof(*info));
    }
    if (c != NULL && tau_out != NULL && c->na >= 1 && c->na <= WBC_MAX_NA) {
        memset(tau_out, 0, sizeof(wbc_real) * (size_t)c->na);
    }
    if (settings == NULL) {
        wbc_tick_default_settings(&defaults);
        settings = &defaults;
    }
    rc = tick_inputs_check(c, K, q, v, ref, settings, work, work_size, tau_out, &lay);
    if (rc == WBC_TICK_OK) {
        rc = tick_of_sets(c, K, q, v, ref, settings, (unsigned char *)work, &lay, info);
        if (rc == WBC_TICK_OK || rc == WBC_TICK_QP_FAILED) {
            int out = wbc_tick_torque_check(c, lay.tau);
            if (out == WBC_TICK_OK && info != NULL && !wbc_la_all_finite(info->contact_forces, 3 * c->nc)) {
                out = WBC_TICK_NONFINITE_OUTPUT;   /* a finite torque from a non-finite intermediate */
            }
            if (out != WBC_TICK_OK) {
                rc = out;
            } else {
                memcpy(tau_out, lay.tau, sizeof(wbc_real) * (size_t)c->na);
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
