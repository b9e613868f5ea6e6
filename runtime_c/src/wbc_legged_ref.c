/*
 * wbc_legged_ref.c - the references of the legged motion generator (see wbc_legged.h): the base
 * velocity profile (5.45)-(5.46) and the p_Gb_z bump (5.49)-(5.52), Table 5.2. Both evaluate
 * Bernstein sums; the integral of a Bezier of degree n is the degree-(n+1) Bezier of the running sums
 * of its control points, scaled by the duration / (n + 1).
 */
#include "wbc_legged.h"

#include <math.h>
#include <stddef.h>

/* b (n + 1) = the Bernstein basis of degree n (n <= 5) at x. */
static void bernstein(int n, wbc_real x, wbc_real *b)
{
    static const wbc_real BINOM[6][6] = {{1, 0, 0, 0, 0, 0}, {1, 1, 0, 0, 0, 0}, {1, 2, 1, 0, 0, 0},
                                       {1, 3, 3, 1, 0, 0}, {1, 4, 6, 4, 1, 0}, {1, 5, 10, 10, 5, 1}};
    wbc_real xp[6], yp[6];
    int k;
    xp[0] = WBC_R(1.0);
    yp[0] = WBC_R(1.0);
    for (k = 1; k <= n; ++k) {
        xp[k] = xp[k - 1] * x;
        yp[k] = yp[k - 1] * (WBC_R(1.0) - x);
    }
    for (k = 0; k <= n; ++k) b[k] = BINOM[n][k] * xp[k] * yp[n - k];
}

/* The value, first-derivative and integral factors of a quartic Bezier with points P (5) at x in
 * [0, 1] on a curve of duration T: f = sum P_k B4_k, f' = (4/T) sum (P_k+1 - P_k) B3_k,
 * F = (T/5) sum_k P_k sum_{j>k} B5_j (the integral from 0). */
static void quartic_eval(const wbc_real *P, wbc_real x, wbc_real T, wbc_real *F, wbc_real *f, wbc_real *df)
{
    wbc_real b3[4], b4[5], b5[6], tail = 0, acc = 0;
    int k;
    bernstein(3, x, b3);
    bernstein(4, x, b4);
    bernstein(5, x, b5);
    *f = 0;
    *df = 0;
    for (k = 0; k <= 4; ++k) *f += P[k] * b4[k];
    for (k = 0; k <= 3; ++k) *df += (P[k + 1] - P[k]) * b3[k];
    *df *= WBC_R(4.0) / T;
    for (k = 4; k >= 0; --k) {
        tail += b5[k + 1];
        acc += P[k] * tail;
    }
    *F = acc * T / WBC_R(5.0);
}

static int profile_check(const wbc_legged_profile *pr, wbc_real t)
{
    int j;
    if (pr->duration == NULL || pr->velocity == NULL || pr->v0 == NULL || pr->p0 == NULL) {
        return WBC_LEGGED_NULL_INPUT;
    }
    if (pr->dim < 1 || pr->dim > WBC_LEGGED_MAX_DIM || pr->n_segments < 1) return WBC_LEGGED_INVALID_ARGUMENT;
    if (!isfinite(t) || !isfinite(pr->t0)) return WBC_LEGGED_NONFINITE_INPUT;
    for (j = 0; j < pr->n_segments; ++j) {
        if (!isfinite(pr->duration[j])) return WBC_LEGGED_NONFINITE_INPUT;
        if (!(pr->duration[j] > WBC_R(0.0))) return WBC_LEGGED_INVALID_ARGUMENT;
    }
    for (j = 0; j < pr->n_segments * pr->dim; ++j) {
        if (!isfinite(pr->velocity[j])) return WBC_LEGGED_NONFINITE_INPUT;
    }
    for (j = 0; j < pr->dim; ++j) {
        if (!isfinite(pr->v0[j]) || !isfinite(pr->p0[j])) return WBC_LEGGED_NONFINITE_INPUT;
    }
    return WBC_LEGGED_OK;
}

/* The evaluation of one component c; P holds the segment's 5 control points. */
static void profile_component(const wbc_legged_profile *pr, int c, wbc_real t, wbc_real *pc, wbc_real *vc,
                              wbc_real *ac)
{
    wbc_real start = pr->t0, pos = pr->p0[c], prev = pr->v0[c];
    int j;
    if (t < start) {
        *pc = pos + prev * (t - start);
        *vc = prev;
        *ac = 0;
        return;
    }
    for (j = 0; j < pr->n_segments; ++j) {
        wbc_real T = pr->duration[j], target = pr->velocity[j * pr->dim + c];
        wbc_real P[5];
        P[0] = prev;
        P[1] = prev;
        P[2] = WBC_R(0.5) * (prev + target);
        P[3] = target;
        P[4] = target;
        if (t <= start + T || j == pr->n_segments - 1) {
            wbc_real x = (t - start) / T, F, f, df;
            if (x > WBC_R(1.0)) {
                /* past the last segment: the last target held */
                quartic_eval(P, WBC_R(1.0), T, &F, &f, &df);
                *pc = pos + F + target * (t - start - T);
                *vc = target;
                *ac = 0;
                return;
            }
            quartic_eval(P, x, T, &F, &f, &df);
            *pc = pos + F;
            *vc = f;
            *ac = df;
            return;
        }
        pos += T * (P[0] + P[1] + P[2] + P[3] + P[4]) / WBC_R(5.0);
        start += T;
        prev = target;
    }
}

/* (5.45)-(5.46) */
int wbc_legged_profile_eval(const wbc_legged_profile *profile, wbc_real t, wbc_real *p, wbc_real *v,
                            wbc_real *a)
{
    int c, st;
    if (profile == NULL) return WBC_LEGGED_NULL_INPUT;
    st = profile_check(profile, t);
    if (st != WBC_LEGGED_OK) {
        if (profile->dim >= 1 && profile->dim <= WBC_LEGGED_MAX_DIM) {
            for (c = 0; c < profile->dim; ++c) {
                if (p != NULL) p[c] = 0;
                if (v != NULL) v[c] = 0;
                if (a != NULL) a[c] = 0;
            }
        }
        return st;
    }
    for (c = 0; c < profile->dim; ++c) {
        wbc_real pc = 0, vc = 0, ac = 0;
        profile_component(profile, c, t, &pc, &vc, &ac);
        if (p != NULL) p[c] = pc;
        if (v != NULL) v[c] = vc;
        if (a != NULL) a[c] = ac;
    }
    return WBC_LEGGED_OK;
}

/* Table 5.2 with the time scaling 1/tau_h of the velocity points (the table prints them unscaled). */
static void bump_points(const wbc_legged_bump *b, wbc_real *A, wbc_real *B)
{
    wbc_real tau = WBC_R(0.5) * b->T_sw;
    A[0] = A[1] = A[2] = b->h_start;
    A[3] = b->H + (b->H_Gb - b->H) / WBC_R(1.4);
    A[4] = A[5] = b->H_Gb;
    B[0] = WBC_R(5.0) * (A[5] - A[4]) / tau;
    B[1] = B[0] + WBC_R(5.0) * WBC_R(4.0) * (A[5] - WBC_R(2.0) * A[4] + A[3]) / (WBC_R(4.0) * tau);
    B[2] = (WBC_R(5.0) * (b->H - A[5]) / tau - B[0] - B[1]) / WBC_R(3.0);
    B[3] = B[2];
    B[4] = B[2];
}

static int bump_check(const wbc_legged_bump *b)
{
    if (!isfinite(b->H) || !isfinite(b->H_Gb) || !isfinite(b->h_start) || !isfinite(b->T_sw)) {
        return WBC_LEGGED_NONFINITE_INPUT;
    }
    return b->T_sw > WBC_R(0.0) ? WBC_LEGGED_OK : WBC_LEGGED_INVALID_ARGUMENT;
}

int wbc_legged_bump_points(const wbc_legged_bump *bump, wbc_real *A, wbc_real *B)
{
    int k, st;
    if (bump == NULL || A == NULL || B == NULL) return WBC_LEGGED_NULL_INPUT;
    st = bump_check(bump);
    if (st != WBC_LEGGED_OK) {
        for (k = 0; k < 6; ++k) A[k] = 0;
        for (k = 0; k < 5; ++k) B[k] = 0;
        return st;
    }
    bump_points(bump, A, B);
    return WBC_LEGGED_OK;
}

/* (5.50a), (5.51a): the quintic position curve 1 at x in [0, 1]. */
static void bump_curve1(const wbc_real *A, wbc_real x, wbc_real tau, wbc_real *pva)
{
    wbc_real b3[4], b4[5], b5[6];
    int k;
    bernstein(3, x, b3);
    bernstein(4, x, b4);
    bernstein(5, x, b5);
    pva[0] = pva[1] = pva[2] = 0;
    for (k = 0; k <= 5; ++k) pva[0] += A[k] * b5[k];
    for (k = 0; k <= 4; ++k) pva[1] += (A[k + 1] - A[k]) * b4[k];
    for (k = 0; k <= 3; ++k) pva[2] += (A[k + 2] - WBC_R(2.0) * A[k + 1] + A[k]) * b3[k];
    pva[1] *= WBC_R(5.0) / tau;
    pva[2] *= WBC_R(20.0) / (tau * tau);
}

/* (5.49)-(5.52) */
int wbc_legged_bump_eval(const wbc_legged_bump *bump, wbc_real phase, wbc_real *pva)
{
    wbc_real A[6], B[5], tau;
    int st;
    if (bump == NULL || pva == NULL) return WBC_LEGGED_NULL_INPUT;
    pva[0] = pva[1] = pva[2] = 0;
    st = bump_check(bump);
    if (st != WBC_LEGGED_OK) return st;
    if (!isfinite(phase)) return WBC_LEGGED_NONFINITE_INPUT;
    bump_points(bump, A, B);
    tau = WBC_R(0.5) * bump->T_sw;
    if (phase < WBC_R(0.0)) {
        pva[0] = bump->h_start;
    } else if (phase <= tau) {
        bump_curve1(A, phase / tau, tau, pva);
    } else if (phase <= bump->T_sw) {
        /* (5.50b), (5.51b): curve 2 in velocity, its position the integral from A5 */
        wbc_real F, f, df;
        quartic_eval(B, (phase - tau) / tau, tau, &F, &f, &df);
        pva[0] = A[5] + F;
        pva[1] = f;
        pva[2] = df;
    } else {
        /* (5.52): late landing, the velocity at t_o + T_sw held */
        pva[0] = bump->H + B[4] * (phase - bump->T_sw);
        pva[1] = B[4];
    }
    return WBC_LEGGED_OK;
}
