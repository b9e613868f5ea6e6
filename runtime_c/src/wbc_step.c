/* wbc_step.c - a generated robot's kernel followed by the numeric runtime (wbc_step.h). */
#include "wbc_step.h"

#include <math.h>
#include <string.h>

#include "wbc_linalg.h"

static size_t align8(size_t x) { return (x + 7u) & ~(size_t)7u; }

static size_t tick_outputs_count(const wbc_step_desc *desc)
{
    size_t total = 0;
    int i;
    for (i = 0; i < WBC_N_KERNEL_OUTPUTS; ++i) total += desc->out_size[i];
    return total;
}

size_t wbc_step_work_size_for(const wbc_step_desc *desc, const wbc_config *config)
{
    size_t tick;
    if (desc == NULL || config == NULL || desc->out_size == NULL) return 0;
    tick = wbc_tick_work_size(config);
    if (tick == 0) return 0;   /* an invalid config */
    return align8(tick_outputs_count(desc) * sizeof(wbc_real)) + desc->kernel_work_bytes + tick;
}

size_t wbc_step_work_size(const wbc_step_desc *desc)
{
    return desc == NULL ? 0 : wbc_step_work_size_for(desc, desc->config);
}

/* A failure before the tick proper (tau_out and info are zeroed already): the status, also in info. */
static int step_failed(int status, wbc_tick_info *info)
{
    if (info != NULL) {
        info->status = status;
    }
    return status;
}

/* A caller's config must have the compiled sizes: the kernel's outputs are laid out for them. Its
 * tasks may be other ones (a gain profile's own task list on the same kernels). */
static int sizes_match(const wbc_config *a, const wbc_config *b)
{
    return a->nv == b->nv && a->na == b->na && a->nc == b->nc && a->nw == b->nw && a->nf == b->nf;
}

int wbc_step_tick(const wbc_step_desc *desc, const wbc_config *config, const wbc_real *q, const wbc_real *v,
                  const wbc_reference *ref, const wbc_tick_settings *settings, void *work, size_t work_size,
                  wbc_real *tau_out, wbc_tick_info *info)
{
    wbc_real *res[WBC_N_KERNEL_OUTPUTS];
    wbc_real qn[WBC_MAX_NV + 1];
    unsigned char *base = (unsigned char *)work;
    wbc_kernel_outputs K;
    size_t off = 0, head;
    int i, st;
    /* zero torque and a clean info before any return: a caller's buffer never keeps a stale torque */
    if (tau_out != NULL && desc != NULL && desc->config != NULL && desc->config->na > 0) {
        memset(tau_out, 0, sizeof(wbc_real) * (size_t)desc->config->na);
    }
    if (info != NULL) {
        memset(info, 0, sizeof(*info));
    }
    if (desc == NULL || desc->config == NULL || desc->kernel == NULL || desc->out_size == NULL ||
        config == NULL || q == NULL || v == NULL || work == NULL || tau_out == NULL || ref == NULL) {
        return step_failed(WBC_TICK_NULL_INPUT, info);
    }
    if (!sizes_match(config, desc->config) || desc->config->nv < 6 || desc->config->nv > WBC_MAX_NV) {
        return step_failed(WBC_TICK_INVALID_CONFIG, info);
    }
    if (work_size < wbc_step_work_size_for(desc, config) || ((size_t)work & (sizeof(wbc_real) - 1u)) != 0u) {
        return step_failed(WBC_TICK_WORK_TOO_SMALL, info);
    }
    st = wbc_tick_check_state(desc->config->nv, q, v, qn);
    if (st != WBC_TICK_OK) {
        return step_failed(st, info);
    }
    for (i = 0; i < WBC_N_KERNEL_OUTPUTS; ++i) {
        res[i] = (wbc_real *)work + off;
        off += desc->out_size[i];
    }
    head = align8(off * sizeof(wbc_real));
    if (desc->kernel(qn, v, res, base + head) != 0) {
        return step_failed(WBC_TICK_KERNEL_FAILED, info);
    }
    head += desc->kernel_work_bytes;
    i = 0;
#define WBC_TAKE_OUTPUT(name) K.name = res[i++];
    WBC_KERNEL_OUTPUT_LIST(WBC_TAKE_OUTPUT)
#undef WBC_TAKE_OUTPUT
    return wbc_tick_from_kernels(config, &K, qn, v, ref, settings, base + head, work_size - head, tau_out,
                                 info);
}

/* ---- motion generators ------------------------------------------------------------------------ */

static void motion_output_sizes(const wbc_motion_desc *d, size_t *size)
{
    const size_t N = (size_t)d->N, no = (size_t)d->n_omega, mC = (size_t)d->m_C, mA = (size_t)d->m_A;
    size[0] = no * N; size[1] = no; size[2] = no;
    size[3] = mC * N; size[4] = mC; size[5] = mC;
    size[6] = mA * N; size[7] = mA; size[8] = mA;
    size[9] = 3; size[10] = 3;
}

/* Doubles of [kernel outputs | r_vel, r_acc]. */
static size_t motion_head_count(const wbc_motion_desc *d)
{
    size_t size[WBC_MOTION_N_KERNEL_OUTPUTS], total = 2 * (size_t)d->config->nv;
    int i;
    motion_output_sizes(d, size);
    for (i = 0; i < WBC_MOTION_N_KERNEL_OUTPUTS; ++i) total += size[i];
    return total;
}

static size_t motion_solve_work(const wbc_motion_desc *d)
{
    size_t a = wbc_motion_solve_work_size(d->N, d->n_omega, 0);
    size_t b = wbc_motion_solve_work_size(d->N, d->m_C, d->m_A);
    return a > b ? a : b;
}

size_t wbc_step_motion_work_size(const wbc_motion_desc *desc)
{
    if (desc == NULL || desc->config == NULL) return 0;
    return align8(motion_head_count(desc) * sizeof(wbc_real)) + desc->kernel_work_bytes +
           motion_solve_work(desc);
}

static wbc_real max_residual(int m, int N, const wbc_real *C, const wbc_real *Y, const wbc_real *d)
{
    wbc_real r = 0;
    int i, j;
    for (i = 0; i < m; ++i) {
        wbc_real s = -d[i];
        for (j = 0; j < N; ++j) s += C[j * m + i] * Y[j];
        r = wbc_fmax(r, wbc_fabs(s));
    }
    return r;
}

/* Every number of a motion output the caller uses (overflow of a finite but extreme input). */
static int motion_output_finite(const wbc_motion_output *out, int N, int nw)
{
    return wbc_la_all_finite(out->upsilon, N) && wbc_la_all_finite(out->upsilon_dot, N) &&
           wbc_la_all_finite(out->wheel_vel, nw) && wbc_la_all_finite(out->wheel_acc, nw) &&
           wbc_la_all_finite(out->wheel_pos_next, nw) && wbc_la_all_finite(out->com_rel, 3) &&
           wbc_la_all_finite(out->com_rel_vel, 3) && isfinite(out->residual_vel) &&
           isfinite(out->residual_acc);
}

/* The references of the motion inputs are finite (joint references optional). */
static int motion_reference_finite(const wbc_motion_reference *ref, int nv)
{
    return wbc_la_all_finite(ref->com_vel, 2) && wbc_la_all_finite(ref->com_acc, 2) &&
           isfinite(ref->height_vel) && isfinite(ref->height_acc) && wbc_la_all_finite(ref->base_omega, 3) &&
           wbc_la_all_finite(ref->base_omega_dot, 3) &&
           (ref->joint_vel == NULL || wbc_la_all_finite(ref->joint_vel, nv - 6)) &&
           (ref->joint_acc == NULL || wbc_la_all_finite(ref->joint_acc, nv - 6));
}

/* r_vel = [pdot_G^ref x, y; height rate; omega_b^ref; joint rates], r_acc likewise: the kernel inputs. */
static void motion_kernel_references(const wbc_motion_reference *ref, int nv, wbc_real *r_vel, wbc_real *r_acc)
{
    int i;
    r_vel[0] = ref->com_vel[0]; r_vel[1] = ref->com_vel[1]; r_vel[2] = ref->height_vel;
    r_acc[0] = ref->com_acc[0]; r_acc[1] = ref->com_acc[1]; r_acc[2] = ref->height_acc;
    for (i = 0; i < 3; ++i) {
        r_vel[3 + i] = ref->base_omega[i];
        r_acc[3 + i] = ref->base_omega_dot[i];
    }
    for (i = 6; i < nv; ++i) {
        r_vel[i] = ref->joint_vel != NULL ? ref->joint_vel[i - 6] : WBC_R(0.0);
        r_acc[i] = ref->joint_acc != NULL ? ref->joint_acc[i - 6] : WBC_R(0.0);
    }
}

/* The input checks of wbc_step_motion: WBC_MOTION_OK with qn the normalized q, or the failure. */
static int motion_inputs_check(const wbc_motion_desc *d, const wbc_real *q, const wbc_real *v,
                               const wbc_motion_reference *ref, int generator, void *work, size_t work_size,
                               wbc_real *qn)
{
    int st;
    if (d == NULL || d->config == NULL || d->kernel == NULL || q == NULL || v == NULL || ref == NULL ||
        work == NULL) {
        return WBC_MOTION_NULL_INPUT;
    }
    if (d->config->nv < 6 || d->config->nv > WBC_MAX_NV || d->N != d->config->nv + 6) {
        return WBC_MOTION_BAD_SIZE;
    }
    if (work_size < wbc_step_motion_work_size(d) || ((size_t)work & (sizeof(wbc_real) - 1u)) != 0u) {
        return WBC_MOTION_WORK_TOO_SMALL;
    }
    if (generator != WBC_MOTION_WHOLEBODY && generator != WBC_MOTION_WHEEL) return WBC_MOTION_BAD_GENERATOR;
    st = wbc_tick_check_state(d->config->nv, q, v, qn);
    if (st != WBC_TICK_OK) {
        return st == WBC_TICK_BAD_QUATERNION ? WBC_MOTION_BAD_QUATERNION
             : st == WBC_TICK_OUT_OF_RANGE ? WBC_MOTION_OUT_OF_RANGE : WBC_MOTION_NONFINITE_INPUT;
    }
    return motion_reference_finite(ref, d->config->nv) ? WBC_MOTION_OK : WBC_MOTION_NONFINITE_INPUT;
}

/* Solve the chosen generator's system from the kernel outputs res and fill out (status included). */
static int motion_solve_outputs(const wbc_motion_desc *d, wbc_real *const *res, int generator, const wbc_real *q,
                                void *solver_work, size_t solver_work_size, wbc_motion_output *out)
{
    const int N = d->N, nw = d->config->nw;
    const wbc_real dt = d->config->period;
    const wbc_real *C, *rhs, *A = NULL, *b = NULL;
    wbc_real Y[2 * WBC_MOTION_MAX_N];
    int i, st, mC, mA;
    if (generator == WBC_MOTION_WHOLEBODY) {
        C = res[0]; rhs = res[1]; mC = d->n_omega; mA = 0;
    } else {
        C = res[3]; rhs = res[4]; mC = d->m_C; A = res[6]; b = res[7]; mA = d->m_A;
    }
    /* Y: velocity level in out->upsilon, acceleration level right after it (solver's N x 2) */
    st = wbc_motion_solve(N, mC, C, rhs, mA, A, b, Y, solver_work, solver_work_size);
    out->status = st;
    if (st != WBC_MOTION_OK) return st;
    memcpy(out->upsilon, Y, sizeof(wbc_real) * (size_t)N);
    memcpy(out->upsilon_dot, Y + N, sizeof(wbc_real) * (size_t)N);
    out->residual_vel = max_residual(mC, N, C, out->upsilon, rhs);
    out->residual_acc = max_residual(mC, N, C, out->upsilon_dot, rhs + mC);
    for (i = 0; i < nw; ++i) {
        const int iv = d->config->wheel_v[i];
        out->wheel_vel[i] = out->upsilon[6 + iv];
        out->wheel_acc[i] = out->upsilon_dot[6 + iv];
        out->wheel_pos_next[i] = q[iv + 1] + dt * out->wheel_vel[i] + WBC_R(0.5) * dt * dt * out->wheel_acc[i];
    }
    memcpy(out->com_rel, res[9], sizeof(wbc_real) * 3);
    memcpy(out->com_rel_vel, res[10], sizeof(wbc_real) * 3);
    return WBC_MOTION_OK;
}

int wbc_step_motion(const wbc_motion_desc *desc, const wbc_real *q, const wbc_real *v,
                    const wbc_motion_reference *ref, int generator, void *work, size_t work_size,
                    wbc_motion_output *out)
{
    size_t size[WBC_MOTION_N_KERNEL_OUTPUTS], off = 0, head;
    wbc_real *res[WBC_MOTION_N_KERNEL_OUTPUTS], *r_vel, *r_acc, qn[WBC_MAX_NV + 1];
    unsigned char *base = (unsigned char *)work;
    int i, st;
    if (out == NULL) return WBC_MOTION_NULL_INPUT;
    memset(out, 0, sizeof(*out));
    out->generator = generator;
    out->status = motion_inputs_check(desc, q, v, ref, generator, work, work_size, qn);
    if (out->status != WBC_MOTION_OK) return out->status;
    motion_output_sizes(desc, size);
    for (i = 0; i < WBC_MOTION_N_KERNEL_OUTPUTS; ++i) {
        res[i] = (wbc_real *)work + off;
        off += size[i];
    }
    r_vel = (wbc_real *)work + off;
    r_acc = r_vel + desc->config->nv;
    head = align8(motion_head_count(desc) * sizeof(wbc_real));
    motion_kernel_references(ref, desc->config->nv, r_vel, r_acc);
    out->status = WBC_MOTION_KERNEL_FAILED;
    if (desc->kernel(qn, v, r_vel, r_acc, res, base + head) != 0) return out->status;
    head += desc->kernel_work_bytes;
    st = motion_solve_outputs(desc, res, generator, q, base + head, work_size - head, out);
    if (st != WBC_MOTION_OK) return st;
    if (!motion_output_finite(out, desc->N, desc->config->nw)) {
        memset(out, 0, sizeof(*out));
        out->generator = generator;
        out->status = WBC_MOTION_NONFINITE_OUTPUT;
        return out->status;
    }
    return WBC_MOTION_OK;
}
