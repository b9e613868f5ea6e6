/*
 * fuzz_step.c - libFuzzer harness over a robot's whole generated step: arbitrary bytes -> state,
 * references, settings, config, work buffer -> ROBOT_wbc_step / ROBOT_wbc_step_with and
 * ROBOT_wbc_motion.
 *
 * Build (tests/runtime/test_fuzz_step.py does this for every generated_c/<robot> with a step):
 *   clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -DROBOT=towr_isir
 *     '-DFZ_Q_STAND=0.0,0.45,...' -I generated_c/towr_isir -I runtime_c/include
 *     runtime_c/tests/fuzz_step.c generated_c/towr_isir/towr_isir_wbc_step.c
 *     generated_c/towr_isir/src/towr_isir_{wbc_kernels,motion}.c runtime_c/src/[all].c -lm
 * FZ_Q_STAND: the robot's joint angles at stand (nq - 7 values); without it the middle of the
 * joint ranges. An input of all zero bytes is the stand state with calm references (CoM, base
 * pose and frames at their actual values) and the pseudo-inverse controller.
 *
 * Input: a 16-byte header of modes (state, references, settings, config, work, NULL pointers,
 * repetitions, motion generator, work garbage), then values, each decoded by fz_value(): tag byte
 * + payload, giving small offsets, values over 2^-32..2^31, special values (NaN, inf, DBL_MAX,
 * denormals, -0) or raw doubles. Missing bytes read as zero.
 *
 * Properties (abort on violation), for the tick:
 *   - the status is a documented code, info->status equals it (info given);
 *   - tau_out is finite, never the sentinel it was filled with, nothing written past na;
 *   - status not OK: tau_out exactly zero, except WBC_TICK_QP_FAILED: within the torque bound;
 *   - status OK: within the torque bound wherever tau_max_i is finite, for every controller;
 *     torque bound: |tau_i| <= tau_max_i + WBC_TICK_TAU_SLACK(tau_max_i) (wbc_tick.h), with
 *     -DFZ_STRICT_TAU (or without that macro) tau_max_i (1 + 1e-6) + 1e-9;
 *   - a work buffer too small or not 8-byte aligned is never OK;
 *   - info (given, pre-filled with garbage) is rewritten: n_qp in range, contact forces finite;
 *   - a quaternion whose norm is off 1 by more than WBC_QUAT_NORM_TOL is never OK.
 * For the motion generator: the status is a documented code equal to out->status, every output
 * is finite.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
#define STR2(a) #a
#define STR(a) STR2(a)
#include STR(CAT(ROBOT, _wbc.h))
#include STR(src/CAT(ROBOT, _wbc_kernels.h))

#define STEP CAT(ROBOT, _wbc_step)
#define STEP_WITH CAT(ROBOT, _wbc_step_with)
#define WORK_SIZE CAT(ROBOT, _wbc_work_size)
#define WORK_SIZE_FOR CAT(ROBOT, _wbc_work_size_for)
#define MOTION CAT(ROBOT, _wbc_motion)
#define MOTION_WORK_SIZE CAT(ROBOT, _wbc_motion_work_size)
#define KERNEL CAT(ROBOT, _wbc_kernels)
#define KERNEL_WORK CAT(ROBOT, _wbc_kernels_work)
#define KERNEL_SPARSITY_OUT CAT(ROBOT, _wbc_kernels_sparsity_out)
#define KERNEL_N_OUT CAT(ROBOT, _wbc_kernels_n_out)
#define CONFIG CAT(ROBOT, _wbc_config)

#define NV_MAX WBC_MAX_NV
#define NQ_MAX (WBC_MAX_NV + 1)

/* A robot with joint couplings (codegen/mechanism.py): the fuzzed state is in the controller's minimal
 * coordinates (the kernel's); the step takes the tree's q, v, built here with the coupled joints' entries
 * NaN, which the step must never read. -DFZ_TREE_NQ=.. -DFZ_TREE_NV=.. -DFZ_MINIMAL_Q=i,j,.. -DFZ_MINIMAL_V=.. */
#ifdef FZ_TREE_NQ
static const int minimal_q[] = {FZ_MINIMAL_Q};
static const int minimal_v[] = {FZ_MINIMAL_V};
#endif

/* The step's q, v of a minimal state (NULL stays NULL). */
static void step_state(const double *q, const double *v, int nq, int nv, double *qt, double *vt,
                       const double **qs, const double **vs)
{
#ifdef FZ_TREE_NQ
    int i;
    for (i = 0; i < FZ_TREE_NQ; ++i) qt[i] = NAN;
    for (i = 0; i < FZ_TREE_NV; ++i) vt[i] = NAN;
    for (i = 0; q != NULL && i < nq; ++i) qt[minimal_q[i]] = q[i];
    for (i = 0; v != NULL && i < nv; ++i) vt[minimal_v[i]] = v[i];
    *qs = q == NULL ? NULL : qt;
    *vs = v == NULL ? NULL : vt;
#else
    (void)nq;
    (void)nv;
    (void)qt;
    (void)vt;
    *qs = q;
    *vs = v;
#endif
}
#define SENTINEL 1234.5678
#define FZ_HEADER 16

typedef struct {
    const uint8_t *d;
    size_t left;
} cursor;

/* Say which property broke (the input itself is saved by libFuzzer), then abort. */
static void fz_fail(const char *what, int rc)
{
    fprintf(stderr, "fuzz_step: %s (status %d)\n", what, rc);
    abort();
}

static uint8_t fz_byte(cursor *c)
{
    uint8_t b = 0;
    if (c->left > 0) {
        b = *c->d++;
        c->left--;
    }
    return b;
}

static int fz_int(cursor *c) /* any int, small ones likely */
{
    const uint8_t tag = fz_byte(c);
    int32_t v = 0;
    if (tag < 200) {
        return (int)(int8_t)fz_byte(c);
    }
    v = (int32_t)((uint32_t)fz_byte(c) | (uint32_t)fz_byte(c) << 8 | (uint32_t)fz_byte(c) << 16 |
                  (uint32_t)fz_byte(c) << 24);
    return (int)v;
}

static const double special[16] = {
    0.0, -0.0, NAN, INFINITY, -INFINITY, DBL_MAX, -DBL_MAX, DBL_MIN,
    4.9406564584124654e-324, -4.9406564584124654e-324, 1e300, 1e-300, 1e15, 1e-15, 1.0, -1.0,
};

/* A double: tag < 160 small (+-scale in steps of scale/128), < 224 over 2^-32..2^31, < 240 special,
 * else 8 raw bytes. Zero bytes decode to 0. */
static double fz_value(cursor *c, double scale)
{
    const uint8_t tag = fz_byte(c);
    if (tag < 160) {
        return (double)(int8_t)fz_byte(c) / 128.0 * scale;
    }
    if (tag < 224) {
        const int16_t m = (int16_t)((uint16_t)fz_byte(c) | (uint16_t)fz_byte(c) << 8);
        return ldexp((double)m / 32768.0, (int)tag - 192);
    }
    if (tag < 240) {
        return special[tag - 224];
    }
    {
        double v = 0.0;
        uint8_t raw[8];
        int i;
        for (i = 0; i < 8; ++i) {
            raw[i] = fz_byte(c);
        }
        memcpy(&v, raw, sizeof v);
        return v;
    }
}

static void fz_fill_garbage(const uint8_t *hdr, unsigned char *p, size_t size)
{
    const uint8_t mode = hdr[0] & 3, b = hdr[1];
    size_t i;
    if (mode == 0) {
        memset(p, 0, size);
    } else if (mode == 1) {
        memset(p, b, size);
    } else {
        /* xorshift bytes: doubles of every kind, NaN patterns included */
        uint64_t s = 0x9E3779B97F4A7C15ull ^ ((uint64_t)b << 32 | hdr[2]);
        for (i = 0; i < size; ++i) {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            p[i] = (unsigned char)(mode == 2 ? s : (s & 0x7F));
        }
    }
}

static int all_finite(const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

/* The documented slack over tau_max (the QP relaxes every row by WBC_TICK_RELAX); FZ_STRICT_TAU:
 * tau_max (1 + 1e-6) + 1e-9. */
#if defined(WBC_TICK_TAU_SLACK) && !defined(FZ_STRICT_TAU)
#define FZ_TAU_BOUND(m) ((m) + WBC_TICK_TAU_SLACK(m))
#else
#define FZ_TAU_BOUND(m) ((m) * (1.0 + 1e-6) + 1e-9)
#endif

/* |tau_i| within the bound of tau_max_i; infinite limits skipped when finite_only. A NaN limit
 * fails: the config check must have refused it. */
static int within_tau_max(const double *tau, const double *tau_max, int na, int finite_only)
{
    int i;
    for (i = 0; i < na; ++i) {
        const double m = tau_max[i];
        if (finite_only && isinf(m)) {
            continue;
        }
        if (!(fabs(tau[i]) <= FZ_TAU_BOUND(m))) {
            return 0;
        }
    }
    return 1;
}

#ifdef FZ_Q_STAND
static const double q_stand_joints[] = {FZ_Q_STAND};
#endif

/* Kernel outputs at q (for references near the actual state). */
static double *kout[32];
static double *kw;
static casadi_int *kiw;

static int kernel_at(const double *q, const double *v)
{
    const casadi_real *arg[2];
    casadi_real *res[32];
    casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
    KERNEL_WORK(&sz_arg, &sz_res, &sz_iw, &sz_w);
    if (sz_res > 32) {
        abort();
    }
    if (kw == NULL) {
        for (i = 0; i < KERNEL_N_OUT(); ++i) {
            const casadi_int *sp = KERNEL_SPARSITY_OUT(i);
            kout[i] = calloc((size_t)(sp[0] * sp[1] + 1), sizeof(double));
        }
        kw = calloc((size_t)sz_w + 1, sizeof(double));
        kiw = calloc((size_t)sz_iw + 1, sizeof(casadi_int));
    }
    for (i = 0; i < KERNEL_N_OUT(); ++i) {
        res[i] = kout[i];
    }
    arg[0] = q;
    arg[1] = v;
    return KERNEL(arg, res, kiw, kw, 0);
}

typedef struct {
    int act_v[WBC_MAX_NA], wheel_v[WBC_MAX_NV], task_type[WBC_MAX_TASKS], task_level[WBC_MAX_TASKS],
        task_frame[WBC_MAX_TASKS];
    double task_weight[WBC_MAX_TASKS], q_lower[WBC_MAX_NA], q_upper[WBC_MAX_NA], v_max[WBC_MAX_NA],
        tau_max[WBC_MAX_NA], wheel_rel_nominal[3 * WBC_MAX_CONTACTS];
} config_arrays;

/* A copy of the committed config with some fields fuzzed (arrays sized as the committed ones). */
static void fuzz_config(cursor *c, wbc_config *cfg, config_arrays *a)
{
    const wbc_config *k = &CONFIG;
    const size_t ndbl = (sizeof(wbc_config) - offsetof(wbc_config, period)) / sizeof(double);
    int nfield = fz_byte(c) % 8, f, i;
    *cfg = *k;
    memcpy(a->act_v, k->act_v, sizeof(int) * (size_t)k->na);
    if (k->nw > 0) {
        memcpy(a->wheel_v, k->wheel_v, sizeof(int) * (size_t)k->nw);
    }
    memcpy(a->task_type, k->task_type, sizeof(int) * (size_t)k->ntask);
    memcpy(a->task_level, k->task_level, sizeof(int) * (size_t)k->ntask);
    if (k->task_frame != NULL) {
        memcpy(a->task_frame, k->task_frame, sizeof(int) * (size_t)k->ntask);
    }
    memcpy(a->task_weight, k->task_weight, sizeof(double) * (size_t)k->ntask);
    memcpy(a->q_lower, k->q_lower, sizeof(double) * (size_t)k->na);
    memcpy(a->q_upper, k->q_upper, sizeof(double) * (size_t)k->na);
    memcpy(a->v_max, k->v_max, sizeof(double) * (size_t)k->na);
    memcpy(a->tau_max, k->tau_max, sizeof(double) * (size_t)k->na);
    memcpy(a->wheel_rel_nominal, k->wheel_rel_nominal, sizeof(double) * 3u * (size_t)k->nc);
    cfg->act_v = a->act_v;
    cfg->wheel_v = a->wheel_v;
    cfg->task_type = a->task_type;
    cfg->task_level = a->task_level;
    cfg->task_frame = k->task_frame != NULL ? a->task_frame : NULL;
    cfg->task_weight = a->task_weight;
    cfg->q_lower = a->q_lower;
    cfg->q_upper = a->q_upper;
    cfg->v_max = a->v_max;
    cfg->tau_max = a->tau_max;
    cfg->wheel_rel_nominal = a->wheel_rel_nominal;
    for (f = 0; f < nfield; ++f) {
        const uint8_t sel = fz_byte(c) % 24;
        const int idx = fz_byte(c);
        switch (sel) {
        case 0: cfg->nv = fz_int(c); break;
        case 1: cfg->na = fz_int(c); break;
        case 2: cfg->nc = fz_int(c); break;
        case 3: cfg->nw = fz_int(c); break;
        case 4: cfg->nf = fz_int(c); break;
        case 5: cfg->ntask = fz_int(c); break;
        case 6: a->act_v[idx % k->na] = fz_int(c); break;
        case 7: if (k->nw > 0) a->wheel_v[idx % k->nw] = fz_int(c); break;
        case 8: a->task_type[idx % k->ntask] = fz_int(c); break;
        case 9: a->task_level[idx % k->ntask] = fz_int(c); break;
        case 10: a->task_frame[idx % k->ntask] = fz_int(c); break;
        case 11: a->task_weight[idx % k->ntask] = fz_value(c, 10.0); break;
        case 12: a->q_lower[idx % k->na] = fz_value(c, 3.0); break;
        case 13: a->q_upper[idx % k->na] = fz_value(c, 3.0); break;
        case 14: a->v_max[idx % k->na] = fz_value(c, 30.0); break;
        case 15: a->tau_max[idx % k->na] = fz_value(c, 300.0); break;
        case 16: a->wheel_rel_nominal[idx % (3 * k->nc)] = fz_value(c, 1.0); break;
        case 17: { /* one of the doubles from period on (all doubles to the end of the struct) */
            const double x = fz_value(c, 1000.0);
            memcpy((unsigned char *)cfg + offsetof(wbc_config, period) + sizeof(double) * ((size_t)idx % ndbl),
                   &x, sizeof x);
            break;
        }
        case 18: cfg->act_v = NULL; break;
        case 19: cfg->tau_max = NULL; break;
        case 20: cfg->task_level = NULL; break;
        case 21: cfg->wheel_v = NULL; break;
        case 22: /* every limit at once: a config that saturates */
            for (i = 0; i < k->na; ++i) {
                a->tau_max[i] = 30.0 + fz_value(c, 30.0);
            }
            break;
        default: cfg->wheel_rel_nominal = NULL; break;
        }
    }
}

static void fill_array(cursor *c, double *x, int n, const double *base, double scale)
{
    int i;
    for (i = 0; i < n; ++i) {
        x[i] = (base != NULL ? base[i] : 0.0) + fz_value(c, scale);
    }
}

/* A pointer field: NULL, the array filled from the input, or zeros. */
static const double *fuzz_ptr(cursor *c, double *store, int n, const double *base, double scale)
{
    const uint8_t m = fz_byte(c);
    if (m >= 250) {
        return NULL;
    }
    fill_array(c, store, n, base, scale);
    return store;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const wbc_config *k = &CONFIG;
    const int nv = k->nv, nq = k->nv + 1, na = k->na, nc = k->nc, nw = k->nw, nf = k->nf;
    double q[NQ_MAX], v[NV_MAX], qbase[NQ_MAX], tau[WBC_MAX_NA + 1];
    double wheel_pos[WBC_MAX_NV], wheel_vel[WBC_MAX_NV], wheel_acc[WBC_MAX_NV];
    double wheel_rel[3 * WBC_MAX_CONTACTS], frame_pos[3 * WBC_MAX_FRAMES + 1],
        frame_rot[9 * WBC_MAX_FRAMES + 1], frame_vel[6 * WBC_MAX_FRAMES + 1],
        frame_acc[6 * WBC_MAX_FRAMES + 1];
    int frame_has_pos[WBC_MAX_FRAMES + 1], frame_has_rot[WBC_MAX_FRAMES + 1];
#ifndef FZ_NO_MOTION
    double joint_vel[NV_MAX], joint_acc[NV_MAX];
    wbc_motion_reference mref;
    wbc_motion_output mout;
#endif
    wbc_reference ref;
    wbc_tick_settings settings;
    wbc_tick_info info;
    wbc_config cfg;
    config_arrays arrays;
    const wbc_config *use_cfg = k;
    cursor c;
    uint8_t hdr[FZ_HEADER], qmode, quatmode, vmode, refmode, cfgmode, workmode, nullmask, reps, r;
    int i, rc, calm_ref;
    size_t ws, wsize, woff;
    unsigned char *wmem;
    double qnorm;
    c.d = data;
    c.left = size;

    /* ---- state ---- */
    for (i = 0; i < nq; ++i) {
        qbase[i] = 0.0;
    }
    qbase[2] = 0.5;
    qbase[6] = 1.0; /* Pinocchio quaternion x, y, z, w */
    for (i = 7; i < nq; ++i) {
#ifdef FZ_Q_STAND
        qbase[i] = i - 7 < (int)(sizeof q_stand_joints / sizeof q_stand_joints[0]) ? q_stand_joints[i - 7] : 0.0;
#else
        const int a = i - 7 < na ? i - 7 : 0;
        qbase[i] = isfinite(k->q_lower[a] + k->q_upper[a]) ? 0.5 * (k->q_lower[a] + k->q_upper[a]) : 0.0;
#endif
    }
    /* fixed header (robot-independent seeds): modes of everything, then the values */
    for (i = 0; i < FZ_HEADER; ++i) {
        hdr[i] = fz_byte(&c);
    }
    qmode = hdr[0];
    quatmode = (qmode >> 2) & 7;
    vmode = (qmode >> 5) & 3;
    qmode &= 3;
    for (i = 0; i < nq; ++i) {
        if (qmode == 2) {
            q[i] = fz_value(&c, 10.0);                       /* wild */
        } else {
            q[i] = qbase[i] + fz_value(&c, qmode == 1 ? 1.0 : 0.05); /* near stand */
        }
    }
    if (quatmode == 1) {            /* unnormalized: scaled */
        const double s = fz_value(&c, 4.0);
        for (i = 3; i < 7; ++i) {
            q[i] *= s;
        }
    } else if (quatmode == 2) {     /* zero */
        q[3] = q[4] = q[5] = q[6] = 0.0;
    } else if (quatmode == 3) {     /* tiny */
        for (i = 3; i < 7; ++i) {
            q[i] *= 1e-160;
        }
    } else if (quatmode >= 4 && qmode != 2) { /* normalized */
        double s = sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]);
        if (s > 0.0 && isfinite(s)) {
            for (i = 3; i < 7; ++i) {
                q[i] /= s;
            }
        }
    }
    qnorm = sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]);
    for (i = 0; i < nv; ++i) {
        v[i] = fz_value(&c, vmode == 0 ? 0.2 : vmode == 1 ? 5.0 : 100.0);
    }

    /* ---- references: calm (near the actual state) when the kernel runs at q ---- */
    refmode = hdr[1];
    memset(&ref, 0, sizeof ref);
    calm_ref = (refmode & 1) == 0 && all_finite(q, nq) && all_finite(v, nv) && kernel_at(q, v) == 0;
    for (i = 0; i < 3; ++i) {
        /* kernel outputs 7: com, 9: R_b (column-major), 10: p_b */
        ref.com_pos[i] = (calm_ref ? kout[7][i] : 0.0) + fz_value(&c, 0.05);
        ref.com_vel[i] = fz_value(&c, 0.5);
        ref.com_acc[i] = fz_value(&c, 1.0);
        ref.base_omega[i] = fz_value(&c, 0.5);
        ref.base_pos[i] = (calm_ref ? kout[10][i] : 0.0) + fz_value(&c, 0.05);
        ref.base_vel[i] = fz_value(&c, 0.5);
        ref.com_ang_acc[i] = fz_value(&c, 1.0);
    }
    for (i = 0; i < 9; ++i) {
        const double id = (i % 4 == 0) ? 1.0 : 0.0;
        ref.base_rot[i] = (calm_ref ? kout[9][(i % 3) * 3 + i / 3] : id) + fz_value(&c, 0.05);
    }
    ref.has_base_pos = (refmode >> 1) & 1;
    ref.has_height = (refmode >> 2) & 1;
    if (refmode & 0x80) { /* a raw flag value: any nonzero int means "on" */
        ref.has_base_pos = fz_int(&c);
        ref.has_height = fz_int(&c);
    }
    ref.height = 0.4 + fz_value(&c, 0.1);
    ref.height_vel = fz_value(&c, 0.5);
    {
        double wq[WBC_MAX_NV];
        for (i = 0; i < nw; ++i) {
            wq[i] = k->wheel_v[i] + 1 < nq && isfinite(q[k->wheel_v[i] + 1]) ? q[k->wheel_v[i] + 1] : 0.0;
        }
        ref.wheel_pos = fuzz_ptr(&c, wheel_pos, nw, wq, 0.05);
    }
    ref.wheel_vel = fuzz_ptr(&c, wheel_vel, nw, NULL, 1.0);
    ref.wheel_acc = fuzz_ptr(&c, wheel_acc, nw, NULL, 1.0);
    ref.wheel_rel = fz_byte(&c) < 128 ? NULL : fuzz_ptr(&c, wheel_rel, 3 * nc, k->wheel_rel_nominal, 0.05);
    if (nf > 0) {
        const uint8_t fm = fz_byte(&c);
        for (i = 0; i < nf; ++i) {
            frame_has_pos[i] = (fm & 0x40) ? fz_int(&c) : (fm >> 2) & 1;
            frame_has_rot[i] = (fm & 0x40) ? fz_int(&c) : (fm >> 3) & 1;
        }
        ref.frame_has_pos = (fm & 1) ? NULL : frame_has_pos;
        ref.frame_has_rot = (fm & 2) ? NULL : frame_has_rot;
        ref.frame_pos = fuzz_ptr(&c, frame_pos, 3 * nf, calm_ref ? kout[13] : NULL, 0.05);
        if (calm_ref) { /* kernel frame_R is 3 x 3nf column-major; the reference row-major per frame */
            double Rrm[9 * WBC_MAX_FRAMES];
            int f, a, b;
            for (f = 0; f < nf; ++f) {
                for (a = 0; a < 3; ++a) {
                    for (b = 0; b < 3; ++b) {
                        Rrm[9 * f + 3 * a + b] = kout[14][(3 * f + b) * 3 + a];
                    }
                }
            }
            ref.frame_rot = fuzz_ptr(&c, frame_rot, 9 * nf, Rrm, 0.05);
        } else {
            ref.frame_rot = fuzz_ptr(&c, frame_rot, 9 * nf, NULL, 1.0);
        }
        ref.frame_vel = fuzz_ptr(&c, frame_vel, 6 * nf, NULL, 0.5);
        ref.frame_acc = fuzz_ptr(&c, frame_acc, 6 * nf, NULL, 1.0);
    }

    /* ---- settings ---- */
    {
        const uint8_t sm = hdr[2];
        settings.controller = (sm & 0x80) ? fz_int(&c) : sm & 3;
        settings.projector = (sm & 0x40) ? fz_int(&c) : ((sm >> 2) & 3) % 3;
        settings.qp_max_iter = (sm & 0x20) ? fz_int(&c) : 0;
        settings.warm_start = (sm & 0x10) ? fz_int(&c) : 1;
    }

    /* ---- config: the committed one (through STEP or STEP_WITH) or a fuzzed copy ---- */
    cfgmode = hdr[3] % 4;
    if (cfgmode == 2 || cfgmode == 3) {
        fuzz_config(&c, &cfg, &arrays);
        use_cfg = &cfg;
    }

    /* ---- work: right size, too small, or larger; at an offset of 0, 8 (not 16-byte aligned) or
     * 1-7 (not 8-byte aligned, a status) bytes from malloc's ---- */
    ws = WORK_SIZE();
    workmode = hdr[4];
    wsize = ws;
    if ((workmode & 3) == 1) {
        wsize = ws - 1 - (size_t)fz_byte(&c) * 64u % ws;
    } else if ((workmode & 3) == 2) {
        wsize = ws + fz_byte(&c);
    }
    woff = (workmode & 4) ? 8u : 0u;
    if ((workmode & 0x18) == 0x18) {
        woff += 1u + (workmode >> 5) % 7u;
    }
    wmem = malloc(wsize + woff + 1);
    if (wmem == NULL) {
        abort();
    }
    fz_fill_garbage(hdr + 8, wmem, wsize + woff + 1);

    nullmask = hdr[5];
    if ((nullmask & 0xF0) != 0xF0) {
        nullmask = 0;
    }
    reps = 1 + hdr[6] % 3;

    for (r = 0; r < reps; ++r) {
        const double sentinel = (r & 1) ? NAN : SENTINEL;
        const int info_null = (nullmask & 0x08) != 0;
        wbc_tick_info *ip = info_null ? NULL : &info;
        const double *qp, *vp;
        double qt[NQ_MAX + WBC_MAX_NV], vt[NV_MAX + WBC_MAX_NV];
        const wbc_reference *rp = (nullmask & 4) ? NULL : &ref;
        step_state((nullmask & 1) ? NULL : q, (nullmask & 2) ? NULL : v, nq, nv, qt, vt, &qp, &vp);
        for (i = 0; i < na + 1; ++i) {
            tau[i] = sentinel;
        }
        memset(&info, 0xA5 ^ (int)r, sizeof info);
        if (cfgmode == 0) {
            rc = STEP(qp, vp, rp, (refmode & 0x40) ? NULL : &settings, wmem + woff, wsize, tau, ip);
        } else {
            rc = STEP_WITH(cfgmode == 3 && (refmode & 0x20) ? NULL : use_cfg, qp, vp, rp,
                           (refmode & 0x40) ? NULL : &settings, wmem + woff, wsize, tau, ip);
        }
        /* documented codes are exactly those with a message */
        if (rc > 0 || strcmp(wbc_tick_status_message(rc), "unknown status") == 0) {
            fz_fail("undocumented tick status", rc);
        }
        if (tau[na] != sentinel && !(isnan(sentinel) && isnan(tau[na]))) {
            fz_fail("tau written past na", rc);
        }
        if (!all_finite(tau, na)) {
            fz_fail("tau not finite (NaN sentinel left or NaN written)", rc);
        }
        if (ip != NULL) {
            if (info.status != rc) {
                fz_fail("info.status differs from the returned status", rc);
            }
            if (info.n_qp < 0 || info.n_qp > WBC_MAX_TASKS) {
                fz_fail("info.n_qp out of range (info not rewritten)", rc);
            }
            if (!all_finite(info.contact_forces, 3 * nc)) {
                fz_fail("info.contact_forces not finite (info not rewritten)", rc);
            }
        }
        if (rc != WBC_TICK_OK && rc != WBC_TICK_QP_FAILED) {
            for (i = 0; i < na; ++i) {
                if (tau[i] != 0.0) {
                    fz_fail(tau[i] == SENTINEL ? "stale torque on failure" : "nonzero torque on failure", rc);
                }
            }
        }
        if (rc == WBC_TICK_QP_FAILED && !within_tau_max(tau, use_cfg->tau_max, na, 0)) {
            fz_fail("QP failure with torque beyond tau_max", rc);
        }
        if (rc == WBC_TICK_OK && !within_tau_max(tau, use_cfg->tau_max, na, 1)) {
            fz_fail("OK with torque beyond tau_max", rc);
        }
        /* too small for the config the tick ran with: a profile's or a fuzzed config's tasks may need less
         * than the largest config's WORK_SIZE() */
        if (rc == WBC_TICK_OK && (wsize < WORK_SIZE_FOR(use_cfg) || woff % 8u != 0)) {
            fz_fail("OK with a work buffer too small or misaligned", rc);
        }
#ifdef WBC_QUAT_NORM_TOL
        if (rc == WBC_TICK_OK && !(fabs(qnorm - 1.0) <= WBC_QUAT_NORM_TOL + 1e-12)) {
            fz_fail("OK with a quaternion norm off 1 beyond WBC_QUAT_NORM_TOL", rc);
        }
#else
        (void)qnorm;
#endif
    }
    free(wmem);

    /* ---- motion generator on the same state ---- */
#ifndef FZ_NO_MOTION
    {
        const uint8_t mm = hdr[7];
        const int gen = (mm & 0x80) ? fz_int(&c) : mm & 1;
        size_t mws = MOTION_WORK_SIZE(), msize = mws;
        unsigned char *mw;
        for (i = 0; i < 2; ++i) {
            mref.com_vel[i] = fz_value(&c, 0.5);
            mref.com_acc[i] = fz_value(&c, 1.0);
        }
        mref.height_vel = fz_value(&c, 0.2);
        mref.height_acc = fz_value(&c, 0.5);
        for (i = 0; i < 3; ++i) {
            mref.base_omega[i] = fz_value(&c, 0.5);
            mref.base_omega_dot[i] = fz_value(&c, 1.0);
        }
        mref.joint_vel = (mm & 2) ? fuzz_ptr(&c, joint_vel, nv - 6, NULL, 1.0) : NULL;
        mref.joint_acc = (mm & 4) ? fuzz_ptr(&c, joint_acc, nv - 6, NULL, 1.0) : NULL;
        if (mm & 8) {
            msize = mws - 1 - (size_t)fz_byte(&c) * 64u % mws;
        }
        mw = malloc(msize + 1);
        if (mw == NULL) {
            abort();
        }
        fz_fill_garbage(hdr + 11, mw, msize + 1);
        memset(&mout, 0x5A, sizeof mout);
        rc = MOTION((mm & 0x10) && (mm & 0x20) ? NULL : q, v, &mref, gen, mw, msize,
                    (mm & 0x40) && (mm & 0x20) ? NULL : &mout);
        if (rc > 0 || strcmp(wbc_motion_status_message(rc), "unknown status") == 0) {
            fz_fail("undocumented motion status", rc);
        }
#ifdef WBC_QUAT_NORM_TOL
        if (rc == WBC_MOTION_OK && !(fabs(qnorm - 1.0) <= WBC_QUAT_NORM_TOL + 1e-12)) {
            fz_fail("motion OK with a quaternion norm off 1 beyond WBC_QUAT_NORM_TOL", rc);
        }
#endif
        if (!((mm & 0x40) && (mm & 0x20))) {
            const int N = nv + 6;
            if (mout.status != rc) {
                fz_fail("out->status differs from the returned motion status", rc);
            }
            if (!all_finite(mout.upsilon, N) || !all_finite(mout.upsilon_dot, N) ||
                !all_finite(mout.wheel_vel, nw) || !all_finite(mout.wheel_acc, nw) ||
                !all_finite(mout.wheel_pos_next, nw) || !all_finite(mout.com_rel, 3) ||
                !all_finite(mout.com_rel_vel, 3) || !isfinite(mout.residual_vel) ||
                !isfinite(mout.residual_acc)) {
                fz_fail("motion output not finite", rc);
            }
        }
        free(mw);
    }
#endif
    return 0;
}
