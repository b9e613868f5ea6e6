/*
 * wbc_qp.h - allocation-free dense convex QP solver (dual active-set, warm-started).
 *
 * Solves
 *     minimize    1/2 x'Hx + g'x
 *     subject to  lbA <= A x <= ubA      (m general rows)
 *                 lb  <=   x <= ub       (n simple bounds)
 * with H (n x n) symmetric positive definite, A (m x n), both dense and row-major.
 * Bounds may be +-INFINITY (one-sided or free rows); lbA[i] == ubA[i] (or lb[j] == ub[j])
 * is an equality.
 *
 * Algorithm: a dual active-set method of the Goldfarb-Idnani family, written as a primal
 * active-set method on the dual problem  min_{lam_I >= 0} 1/2 lam'MM'lam + d'lam  with
 * M = A L^-T (H = L L'), d = b + M L^-1 g. Only the rows of M in the working set are ever
 * formed; the Gram matrix M_W M_W' of the working set is kept as an LDL' factor updated
 * by one row/column per iteration. Infeasibility is a certificate: a violated row that is
 * linearly dependent on the working set with no blocking multiplier (dual unbounded ray).
 *
 * Memory: the caller owns everything. wbc_qp_work_size(n, m) bytes of scratch, which also
 * carry the working set and multipliers of the last successful solve (the warm start) to
 * the next call with the same n and m. No malloc, no stdio, no global mutable state.
 *
 * Warm start reset: zero the work buffer (memset(work, 0, work_size)) or call
 * wbc_qp_reset(work, work_size). A buffer of unknown content is safe: the stored working
 * set is validated (magic, n, m, indices) and discarded if it does not fit. Any failed
 * solve resets the warm start. A changed n or m resets it too.
 */
#ifndef WBC_QP_H
#define WBC_QP_H

#include <stddef.h>

#include "wbc_real.h"

#ifdef __cplusplus
extern "C" {
#endif

/*
 * What WBC_QP_OPTIMAL guarantees about the returned x, with tol = settings.primal_tol and row i
 * either a general row (a_i'x, bounds lbA_i, ubA_i) or a simple bound (x_j, lb_j, ub_j), a_i'x as
 * the solver evaluates it in double precision:
 *   - every row holds to WBC_QP_DEPENDENT_TOL_FACTOR tol (1 + |bound|):
 *         lo_i - F tol (1 + |lo_i|) <= a_i'x <= hi_i + F tol (1 + |hi_i|),  F = 1e3;
 *   - a row that is neither in the final working set nor skipped as dependent on it holds to
 *     tol (1 + |bound|) (it would have entered the working set otherwise).
 * The looser bound covers the rows of the working set, which x solves to the rounding of the
 * factorizations (polished against their true residuals), and the rows skipped as linearly
 * dependent on it (see zero_tol): such a row k, a_k = sum_i c_i a_i over the working set, holds
 * wherever the working set does, up to its gap b_k - sum_i c_i b_i, which is accepted up to
 * tol (1 + |b_k| + sum_i |c_i b_i|); when the combined rows' bounds are large next to b_k, or the
 * dependence is only near (singular values at zero_tol), that is beyond tol (1 + |b_k|).
 * Measured on random (nearly) dependent QPs (tests/runtime/test_qp.py): 1-12 % of the OPTIMAL answers have
 * such a row beyond tol (1 + |bound|), up to ~900 tol (1 + |bound|). A solve whose active or
 * dependent rows do not hold to the looser bound returns WBC_QP_NUMERICAL_ERROR instead.
 * Another evaluation order of a_i'x differs from the solver's by rounding, ~n eps sum_j |a_ij x_j|.
 */
#define WBC_QP_DEPENDENT_TOL_FACTOR WBC_R(1e3)

/* Status codes: 0 optimal, > 0 success with a remark (none defined yet), < 0 failure. */
typedef enum {
    WBC_QP_OPTIMAL = 0,                /* solved to tolerance (the guarantee above) */
    WBC_QP_INFEASIBLE = -1,            /* constraints contradict (dual unbounded ray found) */
    WBC_QP_ITERATION_LIMIT = -2,       /* max_iter reached before optimality */
    WBC_QP_INVALID_SIZE = -3,          /* n <= 0, m < 0, or sizes too large */
    WBC_QP_NULL_INPUT = -4,            /* required pointer is NULL */
    WBC_QP_NONFINITE_INPUT = -5,       /* NaN/inf in H, g or A, or NaN in a bound */
    WBC_QP_INCONSISTENT_BOUNDS = -6,   /* lb > ub, lbA > ubA, lower = +inf or upper = -inf */
    WBC_QP_NOT_SYMMETRIC = -7,         /* H differs from H' beyond 1e-10 relative */
    WBC_QP_NOT_POSITIVE_DEFINITE = -8, /* Cholesky of H failed (or pivot below 1e-14 max|H_ii|) */
    WBC_QP_WORK_TOO_SMALL = -9,        /* work_size < wbc_qp_work_size(n, m) */
    WBC_QP_NUMERICAL_ERROR = -10,      /* overflow, non-finite iterate, or active / dependent rows
                                          beyond WBC_QP_DEPENDENT_TOL_FACTOR primal_tol */
    WBC_QP_INVALID_SETTINGS = -11      /* settings out of range */
} wbc_qp_status;

/* Problem data (DAQP/OSQP style): pointers are borrowed, never written. */
typedef struct {
    int n;             /* number of variables, >= 1 */
    int m;             /* number of general rows, >= 0 */
    const wbc_real *H;   /* (n x n) row-major, symmetric positive definite */
    const wbc_real *g;   /* (n) linear cost */
    const wbc_real *A;   /* (m x n) row-major; may be NULL when m == 0 */
    const wbc_real *lbA; /* (m) lower row bounds, -INFINITY allowed; NULL when m == 0 */
    const wbc_real *ubA; /* (m) upper row bounds, +INFINITY allowed; NULL when m == 0 */
    const wbc_real *lb;  /* (n) lower variable bounds or NULL (no lower bounds) */
    const wbc_real *ub;  /* (n) upper variable bounds or NULL (no upper bounds) */
} wbc_qp_problem;

/* Solver settings; fill with wbc_qp_default_settings() then override. */
typedef struct {
    int max_iter;      /* working-set changes allowed; 0 = default 4 (n + m) + 50 */
    int warm_start;    /* 1: start from the working set stored in work, 0: cold */
    wbc_real primal_tol; /* row violation allowed, relative to 1 + |bound| (default 1e-9, float 1e-4); rows of the
                          final working set and rows dependent on it: WBC_QP_DEPENDENT_TOL_FACTOR times
                          that (the guarantee above) */
    wbc_real dual_tol;   /* negative multiplier allowed before dropping a row (default 1e-12, float 4.9e-6) */
    wbc_real zero_tol;   /* relative squared distance of a new row from the working set's span below
                          which it is dependent (default 1e-11, float 1.4e-5; between the 1e-13 rounding noise of exact
                          duplicates at cond(H) 1e5 and the 4e-10 of the nearly dependent friction
                          rows of a saturated level, which 1e-9 skipped and then violated) */
} wbc_qp_settings;

/* Solve summary. */
typedef struct {
    int status;        /* wbc_qp_status */
    int iterations;    /* working-set changes performed */
    int n_active;      /* size of the final working set */
    int warm_started;  /* 1 if a stored working set was used */
    wbc_real objective;  /* 1/2 x'Hx + g'x at the returned x (0 on failure) */
} wbc_qp_result;

/* Bytes of work buffer needed for n variables and m general rows (0 if sizes are invalid). */
size_t wbc_qp_work_size(int n, int m);

/* Forget the stored warm start (equivalent to zeroing the buffer). Safe on any buffer. */
void wbc_qp_reset(void *work, size_t work_size);

/* The warm start alone, so that several problems can share one work buffer and keep a warm start each
 * (wbc_tick keeps one per priority level): a record of wbc_qp_warm_size(n) bytes (any alignment) holds
 * the stored working set and multipliers of a solve with n variables; an all-zero record is an empty
 * one. save copies the warm start stored in work into rec (an empty record when work holds none or rec
 * is too small for it); load puts rec's into work, which the next solve validates as any stored warm
 * start (an empty or unfitting record leaves work with none). Both are safe on any buffers. */
size_t wbc_qp_warm_size(int n);
void wbc_qp_warm_save(const void *work, size_t work_size, void *rec, size_t rec_size);
void wbc_qp_warm_load(void *work, size_t work_size, const void *rec, size_t rec_size);

/* Fill settings with defaults (warm start on). */
void wbc_qp_default_settings(wbc_qp_settings *settings);

/*
 * Solve with the struct API. x (n) receives the solution; lambda (m + n) may be NULL, else
 * receives multipliers with H x + g + A' lambda[0..m) + lambda[m..m+n) = 0, lambda_i > 0 on an
 * active upper bound, < 0 on an active lower bound (either sign on an equality).
 * settings may be NULL (defaults); result may be NULL.
 * On failure x (and lambda) hold no NaN: the last finite iterate for INFEASIBLE and
 * ITERATION_LIMIT, zeros otherwise; the warm start is reset.
 */
int wbc_qp_solve(const wbc_qp_problem *problem, const wbc_qp_settings *settings,
                 wbc_real *x, wbc_real *lambda, void *work, size_t work_size,
                 wbc_qp_result *result);

/* Flat ABI: wbc_qp_solve with default settings (warm start on). Returns a wbc_qp_status. */
int wbc_qp_solve_dense(int n, int m, const wbc_real *H, const wbc_real *g, const wbc_real *A,
                       const wbc_real *lbA, const wbc_real *ubA, const wbc_real *lb,
                       const wbc_real *ub, wbc_real *x, void *work, size_t work_size);

/* Human-readable message for a status code (never NULL). */
const char *wbc_qp_status_message(int status);

#ifdef __cplusplus
}
#endif

#endif /* WBC_QP_H */
