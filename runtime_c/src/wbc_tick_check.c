/*
 * wbc_tick_check.c - the checks of a tick before any arithmetic and after it: config, kernel outputs,
 * references, state, and the torque handed out.
 */
#include "wbc_tick_internal.h"

#include <math.h>

#include "wbc_linalg.h"

/* Every number of a config a tick relies on: finite where the controller does arithmetic with it,
 * non-negative where it is a gain or a bound magnitude, min <= max (NaN fails every test here). */
static int all_nonneg_finite(const wbc_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!(x[i] >= WBC_R(0.0)) || !isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

static int config_numbers_check(const wbc_config *c)
{
    int i;
    /* every gain of the ABI (wbc_abi.h WBC_CONFIG_GAINS): a scalar gain is its own 1-element array */
#define WBC_GAIN_OK(name, n) && all_nonneg_finite((const wbc_real *)&c->name, n)
    if (!(1 WBC_CONFIG_GAINS(WBC_GAIN_OK)) || !wbc_la_all_finite(c->wheel_rel_nominal, 3 * c->nc) ||
        !wbc_la_all_finite(c->leg_rest, 3 * c->nc)) {
        return WBC_TICK_INVALID_CONFIG;
    }
#undef WBC_GAIN_OK
    for (i = 0; i < c->ntask; ++i) {
        if (!isfinite(c->task_weight[i])) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    for (i = 0; i < c->na; ++i) {  /* limits may be infinite, never NaN or inverted */
        if (!(c->q_lower[i] <= c->q_upper[i]) || !(c->v_max[i] >= WBC_R(0.0)) || !(c->tau_max[i] >= WBC_R(0.0))) {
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
        c->wheel_rel_nominal == NULL || c->leg_rest == NULL || (c->nw > 0 && c->wheel_v == NULL)) {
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
        if (ty < WBC_TASK_CENTROIDAL || ty > WBC_TASK_ANGMOM || !(c->task_weight[i] > WBC_R(0.0)) ||
            (i > 0 && c->task_level[i] < c->task_level[i - 1]) ||
            (ty == WBC_TASK_WHEELS && c->nw < 1)) {
            return WBC_TICK_INVALID_CONFIG;
        }
        if (ty == WBC_TASK_FRAME &&
            (c->task_frame == NULL || c->task_frame[i] < 0 || c->task_frame[i] >= c->nf)) {
            return WBC_TICK_INVALID_CONFIG;
        }
        if ((ty == WBC_TASK_SWING || ty == WBC_TASK_LEG) &&
            (c->task_contact == NULL || c->task_contact[i] < 0 || c->task_contact[i] >= c->nc)) {
            return WBC_TICK_INVALID_CONFIG;
        }
    }
    if (!(c->period > WBC_R(0.0)) || !(c->regularization > WBC_R(0.0)) || !(c->damping >= WBC_R(0.0)) ||
        !(c->friction > WBC_R(0.0)) || !isfinite(c->period) || !isfinite(c->regularization) ||
        !isfinite(c->damping) || !isfinite(c->friction)) {
        return WBC_TICK_INVALID_CONFIG;
    }
    return config_numbers_check(c);
}

/* The kernel outputs: every pointer set, every entry finite. */
int wbc_tick_kernels_finite(const wbc_config *c, const wbc_kernel_outputs *K)
{
    const int n = c->nv, k = 3 * c->nc, nf = c->nf;
    if (K->M == NULL || K->h == NULL || K->Jc == NULL || K->Jc_dot_v == NULL || K->Rc == NULL ||
        K->J_G == NULL || K->JG_dot_v == NULL || K->com == NULL || K->com_vel_k == NULL ||
        K->R_b == NULL || K->p_b == NULL || K->wheel_rel == NULL || K->J_rel == NULL || K->p_c == NULL ||
        (nf > 0 && (K->frame_p == NULL || K->frame_R == NULL || K->frame_J == NULL ||
                    K->frame_Jdot_v == NULL))) {
        return WBC_TICK_NULL_INPUT;
    }
    if (!wbc_la_all_finite(K->M, n * n) || !wbc_la_all_finite(K->h, n) || !wbc_la_all_finite(K->Jc, k * n) ||
        !wbc_la_all_finite(K->Jc_dot_v, k) || !wbc_la_all_finite(K->Rc, 3 * k) ||
        !wbc_la_all_finite(K->J_G, 6 * n) || !wbc_la_all_finite(K->JG_dot_v, 6) ||
        !wbc_la_all_finite(K->com, 3) || !wbc_la_all_finite(K->com_vel_k, 6) ||
        !wbc_la_all_finite(K->R_b, 9) || !wbc_la_all_finite(K->p_b, 3) ||
        !wbc_la_all_finite(K->wheel_rel, k) || !wbc_la_all_finite(K->J_rel, k * n) ||
        !wbc_la_all_finite(K->p_c, k) ||
        (nf > 0 && (!wbc_la_all_finite(K->frame_p, 3 * nf) || !wbc_la_all_finite(K->frame_R, 9 * nf) ||
                    !wbc_la_all_finite(K->frame_J, 6 * nf * n) ||
                    !wbc_la_all_finite(K->frame_Jdot_v, 6 * nf)))) {
        return WBC_TICK_NONFINITE_INPUT;
    }
    return WBC_TICK_OK;
}

/* The references: the arrays a tick reads set, every entry finite. */
int wbc_tick_reference_finite(const wbc_config *c, const wbc_reference *r)
{
    const int nw = c->nw, nf = c->nf;
    int i;
    if (nw > 0 && (r->wheel_pos == NULL || r->wheel_vel == NULL || r->wheel_acc == NULL)) {
        return WBC_TICK_NULL_INPUT;
    }
    if (!wbc_la_all_finite(r->com_pos, 3) || !wbc_la_all_finite(r->com_vel, 3) ||
        !wbc_la_all_finite(r->com_acc, 3) || !wbc_la_all_finite(r->base_rot, 9) ||
        !wbc_la_all_finite(r->base_omega, 3) || !wbc_la_all_finite(r->com_ang_acc, 3) ||
        (r->has_height && !(isfinite(r->height) && isfinite(r->height_vel))) ||
        (nw > 0 && (!wbc_la_all_finite(r->wheel_pos, nw) || !wbc_la_all_finite(r->wheel_vel, nw) ||
                    !wbc_la_all_finite(r->wheel_acc, nw))) ||
        (r->has_base_pos && (!wbc_la_all_finite(r->base_pos, 3) || !wbc_la_all_finite(r->base_vel, 3))) ||
        (r->wheel_rel != NULL && !wbc_la_all_finite(r->wheel_rel, 3 * c->nc)) ||
        (r->swing_pos != NULL && !wbc_la_all_finite(r->swing_pos, 3 * c->nc)) ||
        (r->swing_vel != NULL && !wbc_la_all_finite(r->swing_vel, 3 * c->nc)) ||
        (r->swing_acc != NULL && !wbc_la_all_finite(r->swing_acc, 3 * c->nc)) ||
        (r->leg_pos != NULL && !wbc_la_all_finite(r->leg_pos, 3 * c->nc)) ||
        (r->leg_vel != NULL && !wbc_la_all_finite(r->leg_vel, 3 * c->nc)) ||
        (r->leg_acc != NULL && !wbc_la_all_finite(r->leg_acc, 3 * c->nc)) ||
        (r->frame_vel != NULL && !wbc_la_all_finite(r->frame_vel, 6 * nf)) ||
        (r->frame_acc != NULL && !wbc_la_all_finite(r->frame_acc, 6 * nf))) {
        return WBC_TICK_NONFINITE_INPUT;
    }
    for (i = 0; i < nf; ++i) {
        if (r->frame_has_pos != NULL && r->frame_has_pos[i] &&
            (r->frame_pos == NULL || !wbc_la_all_finite(r->frame_pos + 3 * i, 3))) {
            return WBC_TICK_NONFINITE_INPUT;
        }
        if (r->frame_has_rot != NULL && r->frame_has_rot[i] &&
            (r->frame_rot == NULL || !wbc_la_all_finite(r->frame_rot + 9 * i, 9))) {
            return WBC_TICK_NONFINITE_INPUT;
        }
    }
    return WBC_TICK_OK;
}

/* q (nv + 1) and v (nv) finite and within the WBC_MAX_ABS_* magnitudes (the quaternion aside). */
int wbc_tick_state_in_range(int nv, const wbc_real *q, const wbc_real *v)
{
    int i;
    if (!wbc_la_all_finite(q, nv + 1) || !wbc_la_all_finite(v, nv)) {
        return WBC_TICK_NONFINITE_INPUT;
    }
    for (i = 0; i < nv; ++i) {
        if (wbc_fabs(v[i]) > WBC_MAX_ABS_VELOCITY) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    for (i = 0; i < 3; ++i) {
        if (wbc_fabs(q[i]) > WBC_MAX_ABS_POSITION) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    for (i = 7; i < nv + 1; ++i) {
        if (wbc_fabs(q[i]) > WBC_MAX_ABS_JOINT) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    return WBC_TICK_OK;
}

int wbc_tick_check_state(int nv, const wbc_real *q, const wbc_real *v, wbc_real *q_out)
{
    wbc_real n2 = 0, norm;
    int i, rc;
    if (q == NULL || v == NULL || q_out == NULL || nv < 6) {
        return WBC_TICK_NULL_INPUT;
    }
    rc = wbc_tick_state_in_range(nv, q, v);
    if (rc != WBC_TICK_OK) {
        return rc;
    }
    for (i = 3; i < 7; ++i) {
        n2 += q[i] * q[i];          /* |q_i| <= 1.02 here or it fails below: no overflow, no underflow */
        if (wbc_fabs(q[i]) > WBC_R(1.0) + WBC_QUAT_NORM_TOL) {
            return WBC_TICK_BAD_QUATERNION;
        }
    }
    norm = wbc_sqrt(n2);
    if (!(wbc_fabs(norm - WBC_R(1.0)) <= WBC_QUAT_NORM_TOL)) {
        return WBC_TICK_BAD_QUATERNION;
    }
    if (q_out != q) {
        memcpy(q_out, q, sizeof(wbc_real) * (size_t)(nv + 1));
    }
    if (n2 != WBC_R(1.0)) {
        for (i = 3; i < 7; ++i) {
            q_out[i] = q[i] / norm;
        }
    }
    return WBC_TICK_OK;
}

/* The torque a tick may hand out: finite and within the actuator limits (WBC_TICK_TAU_SLACK). */
int wbc_tick_torque_check(const wbc_config *c, const wbc_real *tau)
{
    int i;
    if (!wbc_la_all_finite(tau, c->na)) {
        return WBC_TICK_NONFINITE_OUTPUT;
    }
    for (i = 0; i < c->na; ++i) {
        if (wbc_fabs(tau[i]) > c->tau_max[i] + WBC_TICK_TAU_SLACK(c->tau_max[i])) {
            return WBC_TICK_OUT_OF_RANGE;
        }
    }
    return WBC_TICK_OK;
}
