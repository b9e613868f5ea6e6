/*
 * wbc_tick_internal.h - private to runtime_c/src: the workspaces of the tick's steps and the functions
 * the tick driver (wbc_tick.c) calls. One workspace struct per step file; every pointer points into the
 * caller's work buffer (carved by wbc_tick.c: tick_layout) with the size in its comment.
 * Sizes: n = nv, na actuated joints, k = 3 nc contact rows, nf frame tasks, T tasks, m_t rows of task t,
 * mtot = sum m_t, lamtot = sum m_t^2, mcon QP inequality rows, mmax = max(1, max m_t). Row-major.
 */
#ifndef WBC_TICK_INTERNAL_H
#define WBC_TICK_INTERNAL_H

/* Loop unrolling for the short fixed-trip-count loops of the tick (GCC; -O2 leaves them rolled); no
 * effect on the floating-point results (no reassociation). */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#pragma GCC optimize("unroll-loops")
#endif

#include <stddef.h>
#include <string.h>

#include "wbc_tick.h"

/* The kernel outputs in row-major and M^-1 (wbc_tick.c: load_kernels). */
typedef struct {
    wbc_real *Minv;  /* (n x n) M^-1, full symmetric */
    wbc_real *Jc;    /* (k x n) contact Jacobian: the first k rows of the ((k + mtot) x n) stack [Jc; J_pre] */
    wbc_real *Jct;   /* (n x k) unused (was Jc'), kept for the work layout */
    wbc_real *Jcdv;  /* (k) Jdot_c v */
    wbc_real *h;     /* (n) C + G */
    wbc_real *Rb;    /* (3 x 3) base rotation */
    wbc_real *JG;    /* (6 x n) centroidal momentum matrix */
    wbc_real *Jrel;  /* (k x n) Jacobian of the wheel centres relative to the base */
    wbc_real *fJ;    /* (6 nf x n) frame Jacobians */
    int act0;      /* act_v[0] when the actuated joints are v indices act_v[0], act_v[0] + 1, ... (S' a
                      block of the identity), else -1 */
} wbc_tick_model;

/* Scratch lent to one step at a time: nothing in it lives from one step to the next. */
typedef struct {
    wbc_real *T1, *T2, *T3; /* (n x n) each */
    wbc_real *v1, *v2, *v3; /* (n) each */
} wbc_tick_scratch;

/* wbc_contact.c: contact dynamics (2.49), (2.58). */
typedef struct {
    wbc_real *JcM;   /* (k x n) Jc M^-1 */
    wbc_real *JcMt;  /* (n x k) unused (was (Jc M^-1)'), kept for the work layout */
    wbc_real *Lc;    /* (k x k) Lambda_c = (Jc M^-1 Jc')^-1 */
    wbc_real *JbcT;  /* (k x n) Jbar_c': the first k rows of the ((k + mtot) x n) stack [Jbar_c'; Jbar'] */
    wbc_real *Jbar;  /* (n x k) Jbar_c (views only) */
    wbc_real *Nc;    /* (n x n) N_c = 1 - Jbar_c Jc (projectors and views only) */
    wbc_real *Jbh;   /* (k) Jbar_c' h */
    wbc_real *hc;    /* (k) h_c = Jbar_c' h - Lambda_c Jdot_c v */
} wbc_contact_ws;

/* wbc_active.c: the problem of one tick, the contacts in stance and the tasks that are on. */
typedef struct {
    wbc_config c;          /* the config of this tick: nc = contacts in stance, ntask = tasks on */
    wbc_kernel_outputs K;  /* the kernel outputs with the stance contacts' rows only (p_c: every contact) */
    wbc_reference ref;     /* wheel_rel of the stance contacts */
    int full;              /* 1: every contact in stance and every task on (c, K, ref as given) */
    int ns;                /* contacts in stance */
    int ntask;             /* tasks on */
    int contact[WBC_MAX_CONTACTS]; /* stance contact i -> contact index */
    int task[WBC_MAX_TASKS];       /* task on t -> config task index */
    int task_type[WBC_MAX_TASKS], task_level[WBC_MAX_TASKS], task_frame[WBC_MAX_TASKS];
    int task_contact[WBC_MAX_TASKS];
    wbc_real task_weight[WBC_MAX_TASKS];
    wbc_real wheel_rel_nominal[3 * WBC_MAX_CONTACTS];
    unsigned long signature; /* bit i: contact i in stance; bit WBC_MAX_CONTACTS + t: task t on */
} wbc_active;

/* Where wbc_active_select gathers the stance rows (sizes for every contact, k = 3 nc). */
typedef struct {
    wbc_real *Jc;        /* (k x n) column-major */
    wbc_real *J_rel;     /* (k x n) column-major */
    wbc_real *Jc_dot_v;  /* (k) */
    wbc_real *Rc;        /* (3 x k) */
    wbc_real *wheel_rel; /* (k) */
    wbc_real *ref_wheel_rel; /* (k) */
} wbc_active_buffers;

/* wbc_impedance.c: the tasks and their impedances (3.4)-(3.10). */
typedef struct {
    const wbc_kernel_outputs *Kall; /* the kernel outputs of every contact (SWING tasks read their rows) */
    int nc_all;    /* contacts of Kall */
    int row0[WBC_MAX_TASKS + 1]; /* first row of task t in the stacked task arrays; row0[T] = mtot */
    int mtot;      /* sum of the task rows */
    wbc_real *J;     /* (mtot x n) task Jacobians */
    wbc_real *Jdv;   /* (mtot) Jdot v */
    wbc_real *xdd;   /* (mtot) reference accelerations */
    wbc_real *tauim; /* (T x n) own impedance torque of each task (3.4)-(3.6) */
    wbc_real *tauind;/* (n) impedances acting through every level (3.7)-(3.9) */
    wbc_real *Gamma; /* (n) prioritized impedance (3.10) */
    wbc_real *Jh;    /* (n) Jacobian of the CoM height above the base (4.31) */
} wbc_task_ws;

/* wbc_priority.c: the prioritized task projections (2.68)-(2.69). */
typedef struct {
    int lam0[WBC_MAX_TASKS]; /* offset of Lambda_t in Lam */
    wbc_real *Jp;    /* (mtot x n) J_pre: rows k.. of the stack [Jc; J_pre] */
    wbc_real *JbarT; /* (mtot x n) Jbar': rows k.. of the stack [Jbar_c'; Jbar'] */
    wbc_real *JpM;   /* (mtot x n) J_pre M^-1 */
    wbc_real *Lam;   /* (lamtot) Lambda_t (m_t x m_t) at lam0[t] */
    wbc_real *hb;    /* (mtot) J a1 - Jdot v */
    wbc_real *hpre;  /* (mtot) h_pre = Lambda hb */
    wbc_real *Cp;    /* (max(mtot, 6) x (k + mtot)) J [Jbar_c'; Jbar'_<t]' */
    wbc_real *JbB;   /* (n x (k + mtot)) [Jbar_c, Jbar'_0', ...], widened task by task */
    wbc_real *Npre;  /* (T x n x n) N_pre of each task (views only) */
} wbc_priority_ws;

/* wbc_projector.c: W = (P S')^+ P (2.57), (2.63), (2.64)-(2.67). */
typedef struct {
    wbc_real *W;     /* (na x n) */
    wbc_real *P;     /* (n x n) projector rows (r x n, r <= n) */
    wbc_real *PS;    /* (n x na) P S' (r x na) */
    wbc_real *PSp;   /* (na x n) (P S')^+ (na x r) */
    wbc_real *U;     /* (n x na) SVD / pinv scratch */
    wbc_real *V;     /* (na x na) SVD scratch */
    wbc_real *QRc;   /* (k x n) compact LQ of Jc; L^-1 Jc for the Woodbury form */
    wbc_real *tauqr; /* (k) LQ reflector scalars */
    wbc_real *Vt;    /* (n x n) E' Pi (nu x n) of the Woodbury form */
} wbc_projector_ws;

/* wbc_constraints.c: the inequality rows (3.39) on tau = D x + e. */
typedef struct {
    int mcon;      /* QP rows: 2 na + 6 + 5 nc (a joint's position and velocity rows share one) */
    wbc_real *X;     /* ((n + k) x na) X' (na x n) then Y' (na x k) */
    wbc_real *XYt;   /* (na x (n + k)) [X; Y]' */
    wbc_real *D;     /* (na x na) tau = D x + e */
    wbc_real *e;     /* (na) */
    wbc_real *Aq;    /* ((n + k) x na) [A_q; A_c] stacked */
    wbc_real *Ac;    /* (k x na) A_c: rows n.. of Aq */
    wbc_real *Bq;    /* (2 (n + k)) [B_q; B_c], then the same at e = 0 */
    wbc_real *Bc;    /* (k) B_c: entries n.. of Bq */
    wbc_real *Acon;  /* (mcon x na) QP rows */
    wbc_real *lb;    /* (mcon) */
    wbc_real *ub;    /* (mcon) */
} wbc_constraint_ws;

/* wbc_qp_level.c, wbc_pwqp.c, wbc_hqp.c: the QP of each level. */
typedef struct {
    int slot[WBC_MAX_TASKS]; /* warm-start record of the level whose first task is t: config index of t */
    unsigned char *qpw;   /* (qp_bytes) the wbc_qp work every level's solve shares */
    size_t qp_bytes;      /* wbc_qp_work_size(na, mcon) rounded up to 8 */
    unsigned char *warm;  /* (T x warm_bytes) persists: one wbc_qp warm-start record per level */
    size_t warm_bytes;    /* wbc_qp_warm_size(na) rounded up to 8 */
    wbc_real *At;    /* (mtot x na) task rows A_t' of the level */
    wbc_real *WA;    /* (mtot x na) scaled weights times At */
    wbc_real *Bt;    /* (mtot) B_t */
    wbc_real *wt;    /* (mtot) row weights */
    wbc_real *xt;    /* (mtot) reference accelerations of the rows */
    wbc_real *H;     /* (na x na) QP Hessian */
    wbc_real *g;     /* (na) QP gradient */
    wbc_real *x;     /* (na) QP solution */
    wbc_real *L;     /* (na) sum of the level torques tau_i */
    wbc_real *Hs;    /* (n) sum_t J_pre' Jbar' (S' L - Gamma) of the levels so far */
    wbc_real *Wt;    /* (n x na) W' */
    wbc_real *YW;    /* (mmax x (n + k)) rows of ([X; Y] W J_pre')' */
    wbc_real *d;     /* (max(mtot, na)) diag(A_t' diag(w) A_t), then the gradient weights of the rows */
    /* config.internal_forces: the QP also chooses y, internal contact forces f = -Nf' y (wbc_hqp.c) */
    int nz;        /* internal-force coordinates (0: none) */
    wbc_real *Nf;    /* (nz x k) orthonormal rows, Nf (Jc U) = 0 (U the unactuated columns) */
    wbc_real *Zt;    /* (nz x na) Z' = Nf Jc S': tau = ... + Z y */
    wbc_real *G;     /* (nu x k) (Jc U)', then its LQ */
    wbc_real *gtau;  /* (k) LQ reflector scalars */
    wbc_real *cdir;  /* (5 nc x 3) the force direction of each contact row (wbc_constraints.c) */
    wbc_real *Hf;    /* ((na + nz)^2) the QP with y */
    wbc_real *gf;    /* (na + nz) */
    wbc_real *Af;    /* (mcon x (na + nz)) */
    wbc_real *xf;    /* (na + nz) */
} wbc_level_ws;

/* The whole work buffer of a tick. */
typedef struct {
    unsigned long *signature; /* persists: the wbc_active signature of the last tick (warm starts) */
    wbc_active_buffers ab;
    wbc_tick_model md;
    wbc_tick_scratch sc;
    wbc_contact_ws cd;
    wbc_task_ws tk;
    wbc_priority_ws pr;
    wbc_projector_ws pj;
    wbc_constraint_ws cs;
    wbc_level_ws lv;
    wbc_real *tau;   /* (na) torque before the output checks */
    size_t total;  /* bytes */
} wbc_tick_ws;

/* dst (r x c, row-major) from src (r x c, column-major). */
static inline void wbc_tick_from_colmajor(int r, int c, const wbc_real *src, wbc_real *dst)
{
    int i, j;
    for (i = 0; i < r; ++i) {
        for (j = 0; j < c; ++j) {
            dst[i * c + j] = src[j * r + i];
        }
    }
}

/* dst (na) = S x: the actuated entries of x (n), one copy when they are contiguous (act0 >= 0). */
static inline void wbc_tick_select_act(const wbc_config *c, int act0, const wbc_real *x, wbc_real *dst)
{
    int j;
    if (act0 >= 0) {
        memcpy(dst, x + act0, sizeof(wbc_real) * (size_t)c->na);
        return;
    }
    for (j = 0; j < c->na; ++j) {
        dst[j] = x[c->act_v[j]];
    }
}

/* u (n - na): the v indices no actuated joint has (the base, passive joints), ascending; returns their
 * number, -1 when act_v names a v index twice. */
static inline int wbc_tick_unactuated(const wbc_config *c, int *u)
{
    int mark[WBC_MAX_NV], i, a = 0;
    for (i = 0; i < c->nv; ++i) {
        mark[i] = 0;
    }
    for (i = 0; i < c->na; ++i) {
        if (mark[c->act_v[i]]) {
            return -1;
        }
        mark[c->act_v[i]] = 1;
    }
    for (i = 0; i < c->nv; ++i) {
        if (!mark[i]) {
            u[a++] = i;
        }
    }
    return a;
}

/* wbc_tick_check.c */
int wbc_tick_kernels_finite(const wbc_config *c, const wbc_kernel_outputs *K);
int wbc_tick_reference_finite(const wbc_config *c, const wbc_reference *r);
int wbc_tick_state_in_range(int nv, const wbc_real *q, const wbc_real *v);
int wbc_tick_torque_check(const wbc_config *c, const wbc_real *tau);

/* wbc_so3.c */
void wbc_mat3_mul_nt(const wbc_real *A, const wbc_real *B, wbc_real *C);
void wbc_mat3_vec(const wbc_real *A, const wbc_real *x, wbc_real *y);
void wbc_mat3_tvec(const wbc_real *A, const wbc_real *x, wbc_real *y);
int wbc_mat3_inv(const wbc_real *A, wbc_real *B);
void wbc_so3_log(const wbc_real *R, wbc_real *w);
void wbc_so3_to_rpy(const wbc_real *R, wbc_real *rpy);

/* wbc_active.c */
int wbc_active_select(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_reference *ref,
                      const wbc_active_buffers *buf, wbc_active *a);
void wbc_active_scatter_forces(const wbc_active *a, int nc, const wbc_real *Fs, wbc_real *Fc);

/* wbc_contact.c */
int wbc_contact_dynamics(const wbc_config *c, const wbc_tick_model *md, wbc_contact_ws *cd);
void wbc_contact_nullspace(const wbc_config *c, const wbc_tick_model *md, wbc_contact_ws *cd);

/* wbc_impedance.c */
void wbc_task_build(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
                    const wbc_reference *ref, const wbc_tick_model *md, wbc_task_ws *tk);
void wbc_task_indirect_impedance(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q,
                                 const wbc_real *v, const wbc_reference *ref, const wbc_tick_model *md,
                                 wbc_task_ws *tk);
void wbc_task_gamma(const wbc_config *c, const wbc_priority_ws *pr, wbc_task_ws *tk, wbc_real *u);

/* wbc_priority.c */
int wbc_priority_project(const wbc_config *c, const wbc_tick_model *md, const wbc_contact_ws *cd,
                         const wbc_task_ws *tk, wbc_priority_ws *pr, const wbc_tick_scratch *sc);
void wbc_priority_nullspaces(const wbc_config *c, const wbc_contact_ws *cd, const wbc_task_ws *tk,
                             wbc_priority_ws *pr);

/* wbc_projector.c */
int wbc_projector_w(const wbc_config *c, int proj, const wbc_tick_model *md, wbc_contact_ws *cd,
                    wbc_projector_ws *pj, const wbc_tick_scratch *sc);

/* wbc_pic.c */
void wbc_pic_torque(const wbc_config *c, const wbc_tick_ws *w, wbc_real *tau);

/* wbc_constraints.c */
void wbc_constraint_maps(const wbc_config *c, const wbc_tick_model *md, const wbc_contact_ws *cd,
                         wbc_constraint_ws *cs);
int wbc_constraint_rows(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q,
                        const wbc_real *v, const wbc_tick_ws *w, int fresh);

/* wbc_qp_level.c */
int wbc_level_solve(const wbc_config *c, const wbc_constraint_ws *cs, wbc_level_ws *lv, int mrows,
                    int qp_index, int slot, const wbc_tick_settings *st, wbc_tick_info *info);
/* the rows per block of task t's weights (wbc_level_task_weights): 1 for a frame task, else all m */
int wbc_level_weight_block(const wbc_config *c, int t, int m);
void wbc_level_task_weights(int na, int m, int block, const wbc_real *At, wbc_real weight, wbc_real *wt);
const wbc_real *wbc_level_task_z(const wbc_config *c, const wbc_tick_ws *w, int t, int t0, wbc_real *Z);

/* wbc_pwqp.c, wbc_hqp.c */
int wbc_pwqp(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
             wbc_tick_ws *w, const wbc_tick_settings *st, wbc_tick_info *info, wbc_real *tau);
int wbc_hqp(const wbc_config *c, const wbc_kernel_outputs *K, const wbc_real *q, const wbc_real *v,
            wbc_tick_ws *w, int weighted, const wbc_tick_settings *st, wbc_tick_info *info,
            wbc_real *tau);

#endif /* WBC_TICK_INTERNAL_H */
