/*
 * wbc_qp.c - dense dual active-set QP solver (Goldfarb-Idnani family), allocation-free.
 *
 * Problem:  min 1/2 x'Hx + g'x   s.t.  lo_c <= a_c'x <= hi_c,  c = 0 .. m+n-1
 * where rows c < m are the rows of A and rows c >= m are the simple bounds e_{c-m}.
 *
 * With H = L L' (Cholesky, L lower), an active row c with side s (+1 upper, -1 lower) reads
 * s a_c'x <= s b_c. Writing m_c = L^-1 (s a_c) and v = L^-1 g, the minimizer for multipliers
 * lam on a working set W is
 *     x = -L^-T (v + M_W' lam)                                   (1)
 * and the slack of row c (>= 0 when satisfied) is
 *     mu_c = s b_c - s a_c'x = d_c + m_c' M_W' lam,  d_c = s b_c + m_c'v.   (2)
 * The dual  min 1/2 lam'(M M')lam + d'lam,  lam_I >= 0  is solved by a primal active-set
 * method: on W, lam* solves G lam* = -d_W with G = M_W M_W' = L_G D_G L_G' (kept factored);
 *   - lam* dual feasible: take it, form x by (1); if no row is violated, x is optimal;
 *     else add the most violated row k. If m_k is dependent on M_W (zero pivot), step along
 *     the null direction p = [-L_G^-T l_k; 1] until a multiplier of W hits zero and drop that
 *     row; if none can, the dual is unbounded: the primal is infeasible.
 *   - lam* not dual feasible: step from lam towards lam* until the first multiplier hits zero
 *     and drop that row.
 * Equality rows enter W like any violated row (with the side that makes them violated) and
 * are never dropped: their multiplier is free.
 *
 * Sizes: n variables, m general rows; |W| <= n always.
 */
/* Loop unrolling for the short fixed-trip-count loops of this file (GCC; -O2 leaves them rolled);
 * no effect on the floating-point results (no reassociation). */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 8
#pragma GCC optimize("unroll-loops")
#endif
#include "wbc_qp.h"
#include "wbc_v2d.h"

/* Relative size below which a coefficient of a dual ray is rounding noise (cannot block a step).
 * This and the tolerances below are powers of the type's epsilon: their float value is eps_f^p where
 * the double value is eps_d^p (wbc_real.h); here p = 0.58. */
#define RAY_NOISE WBC_PICK(1e-9, 1e-4f)

#include <math.h>
#include <stdint.h>
#include <string.h>

/* ---- limits and constants ---------------------------------------------------------- */

#define WBC_QP_MAX_N 4096
#define WBC_QP_MAX_M (1 << 20)
#define WBC_QP_MAGIC 0x57424351u /* "WBCQ" */
#define WBC_QP_SYM_TOL WBC_PICK(1e-10, 3.8e-5f) /* relative asymmetry of H tolerated (p = 0.64) */
#define WBC_QP_PD_TOL WBC_PICK(1e-14, 6.4e-7f)  /* Cholesky pivot / H_ii below which H is not PD (p = 0.89) */

/* ---- workspace layout ---------------------------------------------------------------- */

/* Header at the (8-byte aligned) start of the work buffer; persists the warm start. */
typedef struct {
    unsigned int magic; /* WBC_QP_MAGIC when the stored working set is valid */
    int n;              /* sizes the stored working set belongs to */
    int m;
    int nW;             /* stored working-set size */
    wbc_real pad;         /* keeps the doubles that follow 8-byte aligned */
} qp_header;

/* Views into the work buffer (all arrays owned by the caller's buffer). */
typedef struct {
    int n, m;
    qp_header *hdr;
    wbc_real *Lh;      /* (n x n) Cholesky factor L of H by columns: Lh[p n + r] = L_rp, r >= p */
    wbc_real *dinv;    /* (n) 1 / Lh_ii */
    wbc_real *v;       /* (n) L^-1 g */
    wbc_real *MW;      /* (n x n) rows m_c of the working set, in W order */
    wbc_real *LG;      /* (n x n) unit-lower LDL' factor of G = M_W M_W' */
    wbc_real *DG;      /* (n) diagonal of that factor */
    wbc_real *lam;     /* (n) multipliers of W (persist) */
    wbc_real *dW;      /* (n) d_c of W rows */
    wbc_real *lams;    /* (n) lam* */
    wbc_real *mk;      /* (n) m_k of the row being added */
    wbc_real *lk;      /* (n) L_G row of the row being added */
    wbc_real *tmp;     /* (n) scratch */
    wbc_real *u;       /* (n) v + M_W' lam */
    wbc_real *xi;      /* (n) current primal iterate */
    int *Widx;       /* (n) row index of each W entry (persist) */
    int *Wside;      /* (n) side +1 / -1 of each W entry (persist) */
    unsigned char *inW; /* (m + n) 1 if the row is in W, 2 if skipped as degenerate */
    int nskip;       /* rows currently marked 2 in inW */
} qp_ws;

static size_t align8(size_t s) { return (s + 7u) & ~(size_t)7u; }

static int sizes_ok(int n, int m)
{
    return n >= 1 && n <= WBC_QP_MAX_N && m >= 0 && m <= WBC_QP_MAX_M;
}

size_t wbc_qp_work_size(int n, int m)
{
    size_t nn, s;
    if (!sizes_ok(n, m)) {
        return 0;
    }
    nn = (size_t)n;
    s = 8u; /* alignment slack */
    s += align8(sizeof(qp_header));
    s += sizeof(wbc_real) * (3u * nn * nn + 11u * nn);
    s += align8(sizeof(int) * 2u * nn);
    s += align8((size_t)m + nn);
    return s;
}

static qp_header *header_of(void *work)
{
    const size_t off = (size_t)((8u - ((uintptr_t)work & 7u)) & 7u);
    return (qp_header *)(void *)((unsigned char *)work + off);
}

void wbc_qp_reset(void *work, size_t work_size)
{
    if (work != NULL && work_size >= 8u + sizeof(qp_header)) {
        qp_header *h = header_of(work);
        h->magic = 0u;
        h->nW = 0;
    }
}

/* Hand out `count` doubles from the cursor *p. */
static wbc_real *take(unsigned char **p, size_t count)
{
    wbc_real *out = (wbc_real *)(void *)*p;
    *p += sizeof(wbc_real) * count;
    return out;
}

static void ws_map(qp_ws *w, void *work, int n, int m)
{
    const size_t nn = (size_t)n;
    unsigned char *p;
    w->n = n;
    w->m = m;
    w->hdr = header_of(work);
    p = (unsigned char *)w->hdr + align8(sizeof(qp_header));
    /* (n x n) blocks */
    w->Lh = take(&p, nn * nn);
    w->MW = take(&p, nn * nn);
    w->LG = take(&p, nn * nn);
    /* (n) vectors */
    w->dinv = take(&p, nn);
    w->v = take(&p, nn);
    w->DG = take(&p, nn);
    w->lam = take(&p, nn);
    w->dW = take(&p, nn);
    w->lams = take(&p, nn);
    w->mk = take(&p, nn);
    w->lk = take(&p, nn);
    w->tmp = take(&p, nn);
    w->u = take(&p, nn);
    w->xi = take(&p, nn);
    /* integer and byte arrays */
    w->Widx = (int *)(void *)p;
    w->Wside = w->Widx + n;
    p += align8(sizeof(int) * 2u * nn);
    w->inW = p;
}

/* ---- warm-start records: [qp_header | lam (n doubles) | Widx (n ints) | Wside (n ints)] --------- */

size_t wbc_qp_warm_size(int n)
{
    if (!sizes_ok(n, 0)) {
        return 0;
    }
    return sizeof(qp_header) + (sizeof(wbc_real) + 2u * sizeof(int)) * (size_t)n;
}

/* The header stored in work, when work is large enough to hold the problem it names; else 0. */
static int stored_header(const void *work, size_t work_size, qp_header *h)
{
    if (work == NULL || work_size < 8u + sizeof(qp_header)) {
        return 0;
    }
    memcpy(h, header_of((void *)(uintptr_t)work), sizeof(*h));
    return h->magic == WBC_QP_MAGIC && sizes_ok(h->n, h->m) && h->nW >= 0 && h->nW <= h->n &&
           work_size >= wbc_qp_work_size(h->n, h->m);
}

void wbc_qp_warm_save(const void *work, size_t work_size, void *rec, size_t rec_size)
{
    unsigned char *r = (unsigned char *)rec;
    qp_header h;
    qp_ws w;
    size_t nW;
    if (rec == NULL || rec_size < sizeof(qp_header)) {
        return;
    }
    if (!stored_header(work, work_size, &h) || rec_size < wbc_qp_warm_size(h.n)) {
        memset(r, 0, sizeof(qp_header));
        return;
    }
    ws_map(&w, (void *)(uintptr_t)work, h.n, h.m);
    nW = (size_t)h.nW;
    memcpy(r, &h, sizeof(h));
    r += sizeof(h);
    memcpy(r, w.lam, sizeof(wbc_real) * nW);
    r += sizeof(wbc_real) * (size_t)h.n;
    memcpy(r, w.Widx, sizeof(int) * nW);
    r += sizeof(int) * (size_t)h.n;
    memcpy(r, w.Wside, sizeof(int) * nW);
}

void wbc_qp_warm_load(void *work, size_t work_size, const void *rec, size_t rec_size)
{
    const unsigned char *r = (const unsigned char *)rec;
    qp_header h;
    qp_ws w;
    size_t nW;
    wbc_qp_reset(work, work_size);
    if (work == NULL || rec == NULL || rec_size < sizeof(qp_header)) {
        return;
    }
    memcpy(&h, r, sizeof(h));
    if (h.magic != WBC_QP_MAGIC || !sizes_ok(h.n, h.m) || h.nW < 0 || h.nW > h.n ||
        rec_size < wbc_qp_warm_size(h.n) || work_size < wbc_qp_work_size(h.n, h.m)) {
        return;
    }
    ws_map(&w, work, h.n, h.m);
    nW = (size_t)h.nW;
    r += sizeof(h);
    memcpy(w.lam, r, sizeof(wbc_real) * nW);
    r += sizeof(wbc_real) * (size_t)h.n;
    memcpy(w.Widx, r, sizeof(int) * nW);
    r += sizeof(int) * (size_t)h.n;
    memcpy(w.Wside, r, sizeof(int) * nW);
    memcpy(w.hdr, &h, sizeof(h));
}

/* ---- status messages ----------------------------------------------------------------- */

const char *wbc_qp_status_message(int status)
{
    switch (status) {
    case WBC_QP_OPTIMAL: return "optimal";
    case WBC_QP_INFEASIBLE: return "infeasible: constraints contradict each other";
    case WBC_QP_ITERATION_LIMIT: return "iteration limit reached before optimality";
    case WBC_QP_INVALID_SIZE: return "invalid size: need n >= 1, m >= 0 (and not huge)";
    case WBC_QP_NULL_INPUT: return "a required pointer is NULL";
    case WBC_QP_NONFINITE_INPUT: return "NaN or inf in H, g or A, or NaN in a bound";
    case WBC_QP_INCONSISTENT_BOUNDS: return "inconsistent bounds: lower > upper, or infinite equality";
    case WBC_QP_NOT_SYMMETRIC: return "H is not symmetric";
    case WBC_QP_NOT_POSITIVE_DEFINITE: return "H is not positive definite";
    case WBC_QP_WORK_TOO_SMALL: return "work buffer smaller than wbc_qp_work_size(n, m)";
    case WBC_QP_NUMERICAL_ERROR: return "numerical error: overflow or non-finite iterate";
    case WBC_QP_INVALID_SETTINGS: return "invalid settings";
    default: return "unknown status";
    }
}

void wbc_qp_default_settings(wbc_qp_settings *s)
{
    if (s == NULL) {
        return;
    }
    s->max_iter = 0;
    s->warm_start = 1;
    s->primal_tol = WBC_PICK(1e-9, 1e-4f);  /* p = 0.58 */
    s->dual_tol = WBC_PICK(1e-12, 4.9e-6f); /* p = 0.77 */
    s->zero_tol = WBC_PICK(1e-11, 1.4e-5f); /* p = 0.70 */
}

/* ---- small dense kernels ------------------------------------------------------------- */

/* Two-lane double vectors: wbc_v2d.h (WBC_V2D, v2_load, v2_store, v2_lane). */


static inline wbc_real dot(const wbc_real *a, const wbc_real *b, int n)
{
    wbc_real s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    int i = 0;
#ifdef WBC_V2D
    {
        wbc_v2d u = {0, 0}, w = {0, 0}; /* (s0, s1), (s2, s3) */
        for (; i + 4 <= n; i += 4) {
            u += v2_load(a + i) * v2_load(b + i);
            w += v2_load(a + i + 2) * v2_load(b + i + 2);
        }
        s0 = v2_lane(u, 0);
        s1 = v2_lane(u, 1);
        s2 = v2_lane(w, 0);
        s3 = v2_lane(w, 1);
    }
#else
    for (; i + 4 <= n; i += 4) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
        s2 += a[i + 2] * b[i + 2];
        s3 += a[i + 3] * b[i + 3];
    }
#endif
    if (i < n) { /* the 1-3 trailing terms, in order, without a loop */
        s0 += a[i] * b[i];
        if (i + 1 < n) {
            s0 += a[i + 1] * b[i + 1];
            if (i + 2 < n) {
                s0 += a[i + 2] * b[i + 2];
            }
        }
    }
    return (s0 + s1) + (s2 + s3);
}

/* y += s a (elementwise: the same roundings as the scalar loop). */
static inline void axpy(wbc_real *y, const wbc_real *a, wbc_real s, int n)
{
    int i = 0;
#ifdef WBC_V2D
    const wbc_v2d sv = {s, s};
    for (; i + 2 <= n; i += 2) {
        const wbc_v2d r = v2_load(y + i) + v2_load(a + i) * sv;
        memcpy(y + i, &r, sizeof r);
    }
#endif
    for (; i < n; ++i) {
        y[i] += a[i] * s;
    }
}

/* 1/2 x'Hx + g'x as sum_i x_i (1/2 dot(H_i, x) + g_i), four rows of H per pass; each row sum in the
 * four chains of dot() (same sums). */
static wbc_real objective(const wbc_real *H, const wbc_real *g, const wbc_real *x, int n)
{
    const size_t nn = (size_t)n;
    wbc_real obj = 0, h[4];
    int i = 0, r, j;
    for (; i + 4 <= n; i += 4) {
        const wbc_real *a0 = H + (size_t)i * nn, *a1 = a0 + nn, *a2 = a1 + nn, *a3 = a2 + nn;
        wbc_real s[4][4];
        j = 0;
#ifdef WBC_V2D
        {
            wbc_v2d u0 = {0, 0}, w0 = {0, 0}, u1 = {0, 0}, w1 = {0, 0};
            wbc_v2d u2 = {0, 0}, w2 = {0, 0}, u3 = {0, 0}, w3 = {0, 0};
            for (; j + 4 <= n; j += 4) {
                const wbc_v2d xa = v2_load(x + j), xb = v2_load(x + j + 2);
                u0 += v2_load(a0 + j) * xa;
                w0 += v2_load(a0 + j + 2) * xb;
                u1 += v2_load(a1 + j) * xa;
                w1 += v2_load(a1 + j + 2) * xb;
                u2 += v2_load(a2 + j) * xa;
                w2 += v2_load(a2 + j + 2) * xb;
                u3 += v2_load(a3 + j) * xa;
                w3 += v2_load(a3 + j + 2) * xb;
            }
            memcpy(s[0], &u0, sizeof u0);
            memcpy(s[0] + 2, &w0, sizeof w0);
            memcpy(s[1], &u1, sizeof u1);
            memcpy(s[1] + 2, &w1, sizeof w1);
            memcpy(s[2], &u2, sizeof u2);
            memcpy(s[2] + 2, &w2, sizeof w2);
            memcpy(s[3], &u3, sizeof u3);
            memcpy(s[3] + 2, &w3, sizeof w3);
        }
#else
        for (r = 0; r < 4; ++r) {
            s[r][0] = s[r][1] = s[r][2] = s[r][3] = 0;
        }
        for (; j + 4 <= n; j += 4) {
            const wbc_real *rows[4];
            rows[0] = a0;
            rows[1] = a1;
            rows[2] = a2;
            rows[3] = a3;
            for (r = 0; r < 4; ++r) {
                s[r][0] += rows[r][j] * x[j];
                s[r][1] += rows[r][j + 1] * x[j + 1];
                s[r][2] += rows[r][j + 2] * x[j + 2];
                s[r][3] += rows[r][j + 3] * x[j + 3];
            }
        }
#endif
        for (; j < n; ++j) {
            s[0][0] += a0[j] * x[j];
            s[1][0] += a1[j] * x[j];
            s[2][0] += a2[j] * x[j];
            s[3][0] += a3[j] * x[j];
        }
        for (r = 0; r < 4; ++r) {
            h[r] = (s[r][0] + s[r][1]) + (s[r][2] + s[r][3]);
        }
        for (r = 0; r < 4; ++r) {
            obj += x[i + r] * (WBC_R(0.5) * h[r] + g[i + r]);
        }
    }
    for (; i < n; ++i) {
        obj += x[i] * (WBC_R(0.5) * dot(H + (size_t)i * nn, x, n) + g[i]);
    }
    return obj;
}

/* 1 if every entry is finite (x * 0 is 0, or NaN for inf / NaN). Eight independent chains, in
 * pairs that -O2 SLP-vectorizes (four chains were add-latency bound). */
static int all_finite(const wbc_real *a, size_t len)
{
    wbc_real s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0, s6 = 0, s7 = 0;
    size_t i = 0;
    for (; i + 8 <= len; i += 8) {
        s0 += a[i] * WBC_R(0.0);
        s1 += a[i + 1] * WBC_R(0.0);
        s2 += a[i + 2] * WBC_R(0.0);
        s3 += a[i + 3] * WBC_R(0.0);
        s4 += a[i + 4] * WBC_R(0.0);
        s5 += a[i + 5] * WBC_R(0.0);
        s6 += a[i + 6] * WBC_R(0.0);
        s7 += a[i + 7] * WBC_R(0.0);
    }
    for (; i < len; ++i) {
        s0 += a[i] * WBC_R(0.0);
    }
    return ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)) == WBC_R(0.0);
}

/* Bounds of row c: rows of A first, then the simple bounds. */
static void row_bounds(const wbc_qp_problem *p, int c, wbc_real *lo, wbc_real *hi)
{
    if (c < p->m) {
        *lo = p->lbA[c];
        *hi = p->ubA[c];
    } else {
        int j = c - p->m;
        *lo = p->lb != NULL ? p->lb[j] : -INFINITY;
        *hi = p->ub != NULL ? p->ub[j] : INFINITY;
    }
}

/* s b_c: the right-hand side of the active row c written as s a_c'x <= s b_c. */
static wbc_real btilde(const wbc_qp_problem *p, int c, int s)
{
    wbc_real lo, hi;
    row_bounds(p, c, &lo, &hi);
    return s > 0 ? hi : -lo;
}

static int is_equality(const wbc_qp_problem *p, int c)
{
    wbc_real lo, hi;
    row_bounds(p, c, &lo, &hi);
    return lo == hi;
}

/* y := L^-1 y for y zero above entry j0: forward substitution by columns (contiguous axpys). */
static void fwd_subst(const qp_ws *w, wbc_real *y, int j0)
{
    const int n = w->n;
    const size_t nn = (size_t)n;
    const wbc_real *d = w->dinv;
    int j = j0;
    /* four columns per pass: their 4 x 4 triangle, then the rows below take the four axpys in
     * column order in registers (the same roundings as one column at a time) */
    for (; j + 4 <= n; j += 4) {
        const wbc_real *c0 = w->Lh + (size_t)j * nn, *c1 = c0 + nn, *c2 = c1 + nn, *c3 = c2 + nn;
        const wbc_real y0 = y[j] * d[j];
        const wbc_real y1 = (y[j + 1] - c0[j + 1] * y0) * d[j + 1];
        const wbc_real y2 = ((y[j + 2] - c0[j + 2] * y0) - c1[j + 2] * y1) * d[j + 2];
        const wbc_real y3 = (((y[j + 3] - c0[j + 3] * y0) - c1[j + 3] * y1) - c2[j + 3] * y2) * d[j + 3];
        int r = j + 4;
        y[j] = y0;
        y[j + 1] = y1;
        y[j + 2] = y2;
        y[j + 3] = y3;
#ifdef WBC_V2D
        {
            const wbc_v2d s0 = {y0, y0}, s1 = {y1, y1}, s2 = {y2, y2}, s3 = {y3, y3};
            for (; r + 2 <= n; r += 2) {
                const wbc_v2d t = (((v2_load(y + r) - v2_load(c0 + r) * s0) - v2_load(c1 + r) * s1) -
                                   v2_load(c2 + r) * s2) - v2_load(c3 + r) * s3;
                memcpy(y + r, &t, sizeof t);
            }
        }
#endif
        for (; r < n; ++r) {
            y[r] = (((y[r] - c0[r] * y0) - c1[r] * y1) - c2[r] * y2) - c3[r] * y3;
        }
    }
    for (; j < n; ++j) {
        const wbc_real yj = y[j] * w->dinv[j];
        y[j] = yj;
        axpy(y + j + 1, w->Lh + (size_t)j * nn + (size_t)(j + 1), -yj, n - j - 1);
    }
}

/* out = L^-1 (s a_c). */
static void form_m(const qp_ws *w, const wbc_qp_problem *p, int c, int s, wbc_real *out)
{
    const int n = w->n;
    int i, j0;
    if (c < p->m) {
        const wbc_real *a = p->A + (size_t)c * (size_t)n;
        const wbc_real sg = (wbc_real)s;
        for (i = 0; i < n; ++i) {
            out[i] = sg * a[i];
        }
        fwd_subst(w, out, 0);
        return;
    }
    j0 = c - p->m;
    for (i = 0; i < n; ++i) {
        out[i] = 0;
    }
    out[j0] = (wbc_real)s;
    fwd_subst(w, out, j0);
}

/*
 * x = -L^-T (v + M_W' lam); returns 0 if x is not finite. If have_u, w->u already holds
 * M_W' lams (from lam_refine) and only the entries where lam differs from lams are added.
 */
static int form_x(qp_ws *w, int have_u)
{
    const int n = w->n, nW = w->hdr->nW;
    wbc_real *u = w->u, *x = w->xi;
    int i, k;
    if (have_u) {
        for (i = 0; i < n; ++i) {
            u[i] += w->v[i];
        }
    } else {
        memcpy(u, w->v, sizeof(wbc_real) * (size_t)n);
    }
    for (k = 0; k < nW; ++k) {
        const wbc_real *mr = w->MW + (size_t)k * (size_t)n;
        const wbc_real lk = have_u ? w->lam[k] - w->lams[k] : w->lam[k];
        if (lk != WBC_R(0.0)) {
            axpy(u, mr, lk, n);
        }
    }
    for (i = n - 1; i >= 0; --i) { /* L'x = -u by rows of L' (columns of L): contiguous dots */
        const wbc_real *Ui = w->Lh + (size_t)i * (size_t)n + (size_t)(i + 1);
        x[i] = -(u[i] + dot(Ui, x + i + 1, n - 1 - i)) * w->dinv[i];
    }
    return all_finite(x, (size_t)n);
}

/* Solve G y = rhs with G = L_G D_G L_G' (y may alias rhs). */
static void ldl_solve(const qp_ws *w, const wbc_real *rhs, wbc_real *y)
{
    const int n = w->n, nW = w->hdr->nW;
    int i, k;
    for (i = 0; i < nW; ++i) {
        y[i] = rhs[i] - dot(w->LG + (size_t)i * (size_t)n, y, i);
    }
    for (i = 0; i < nW; ++i) {
        y[i] /= w->DG[i];
    }
    for (i = nW - 1; i >= 0; --i) {
        const wbc_real *Li = w->LG + (size_t)i * (size_t)n;
        const wbc_real yi = y[i];
        for (k = 0; k < i; ++k) {
            y[k] -= Li[k] * yi;
        }
    }
}

/*
 * Prepare the L_G row of m_k (in w->mk) against the current W: lk = D^-1 L^-1 (M_W m_k),
 * returns the pivot D_k = |m_k|^2 - sum y_i l_i, or 0 if m_k is (numerically) dependent.
 */
static wbc_real ldl_probe(qp_ws *w, wbc_real zero_tol)
{
    const int n = w->n, nW = w->hdr->nW;
    wbc_real *y = w->tmp, *l = w->lk;
    wbc_real nrm2, proj = 0, dk;
    int i;
    for (i = 0; i < nW; ++i) {
        y[i] = dot(w->MW + (size_t)i * (size_t)n, w->mk, n);
    }
    for (i = 0; i < nW; ++i) {
        y[i] -= dot(w->LG + (size_t)i * (size_t)n, y, i);
    }
    for (i = 0; i < nW; ++i) {
        l[i] = y[i] / w->DG[i];
        proj += y[i] * l[i];
    }
    nrm2 = dot(w->mk, w->mk, n);
    dk = nrm2 - proj;
    if (nW >= n || !(dk > zero_tol * nrm2)) {
        return WBC_R(0.0);
    }
    return dk;
}

/* Append row c (side s, m_c in w->mk, L_G row in w->lk, pivot dk) to W with multiplier lam0. */
static void ldl_append(qp_ws *w, int c, int s, wbc_real dk, wbc_real dc, wbc_real lam0)
{
    const int n = w->n;
    const int k = w->hdr->nW;
    memcpy(w->MW + (size_t)k * (size_t)n, w->mk, sizeof(wbc_real) * (size_t)n);
    memcpy(w->LG + (size_t)k * (size_t)n, w->lk, sizeof(wbc_real) * (size_t)k);
    w->DG[k] = dk;
    w->dW[k] = dc;
    w->lam[k] = lam0;
    w->Widx[k] = c;
    w->Wside[k] = s;
    w->inW[c] = 1u;
    w->hdr->nW = k + 1;
}

/*
 * One step of iterative refinement of c ~ argmin |M_W'c - m_k| (semi-normal equations):
 * c += G^-1 M_W (m_k - M_W'c). Uses w->u and w->lams as scratch.
 */
static void ray_refine(qp_ws *w, wbc_real *c)
{
    const int n = w->n, nW = w->hdr->nW;
    wbc_real *r = w->u, *t = w->lams;
    int i, k;
    memcpy(r, w->mk, sizeof(wbc_real) * (size_t)n);
    for (k = 0; k < nW; ++k) {
        const wbc_real *mr = w->MW + (size_t)k * (size_t)n;
        for (i = 0; i < n; ++i) {
            r[i] -= c[k] * mr[i];
        }
    }
    for (k = 0; k < nW; ++k) {
        t[k] = dot(w->MW + (size_t)k * (size_t)n, r, n);
    }
    ldl_solve(w, t, t);
    for (k = 0; k < nW; ++k) {
        c[k] += t[k];
    }
}

/*
 * Iterative refinement of lam* against the stored rows: mu_W = d_W + M_W (M_W' lam*) must be
 * 0; while it is not (to 1e-3 primal_tol), lam* -= G^-1 mu_W. Scratch: w->tmp. Returns 1 when
 * w->u holds M_W' lam* on exit.
 */
static int lam_refine(qp_ws *w, const wbc_qp_problem *p, wbc_real ptol)
{
    const int n = w->n, nW = w->hdr->nW;
    wbc_real *u = w->u, *mu = w->tmp;
    int pass, k;
    for (pass = 0; pass < 2; ++pass) {
        wbc_real worst = 0;
        memset(u, 0, sizeof(wbc_real) * (size_t)n);
        for (k = 0; k < nW; ++k) {
            const wbc_real *mr = w->MW + (size_t)k * (size_t)n;
            axpy(u, mr, w->lams[k], n);
        }
        for (k = 0; k < nW; ++k) {
            const wbc_real r = w->dW[k] + dot(w->MW + (size_t)k * (size_t)n, u, n);
            const wbc_real rel = wbc_fabs(r) / (WBC_R(1.0) + wbc_fabs(btilde(p, w->Widx[k], w->Wside[k])));
            mu[k] = r;
            if (rel > worst) {
                worst = rel;
            }
        }
        if (!(worst > WBC_R(1e-3) * ptol)) {
            return 1; /* u = M_W' lams */
        }
        ldl_solve(w, mu, mu);
        for (k = 0; k < nW; ++k) {
            w->lams[k] -= mu[k];
        }
    }
    return 0;
}

/* Max residual of the W rows at x, relative to 1 + |bound|; r (nW) receives btilde - s a'x. */
static wbc_real w_residual(const qp_ws *w, const wbc_qp_problem *p, wbc_real *r)
{
    const int n = w->n, m = w->m, nW = w->hdr->nW;
    wbc_real worst = 0;
    int k;
    for (k = 0; k < nW; ++k) {
        const int c = w->Widx[k];
        const wbc_real bt = btilde(p, c, w->Wside[k]);
        const wbc_real ax = c < m ? dot(p->A + (size_t)c * (size_t)n, w->xi, n) : w->xi[c - m];
        const wbc_real rk = bt - (wbc_real)w->Wside[k] * ax;
        if (r != NULL) {
            r[k] = rk;
        }
        if (!(wbc_fabs(rk) <= worst * (WBC_R(1.0) + wbc_fabs(bt)))) {
            worst = wbc_fabs(rk) / (WBC_R(1.0) + wbc_fabs(bt)); /* NaN propagates as "worse" */
            if (worst != worst) {
                return INFINITY;
            }
        }
    }
    return worst;
}

/*
 * Polish x against the true residuals of W (x = -L^-T(v + M_W'lam) cancels when lam is large):
 * r = btilde_W - Atilde_W x, y = G^-1 r, x += L^-T M_W' y, lam -= y.
 * Returns 1 if x was changed (residual above 1e-2 primal_tol). Scratch: w->tmp, w->u.
 */
static int polish(qp_ws *w, const wbc_qp_problem *p, wbc_real ptol)
{
    const int n = w->n, nW = w->hdr->nW;
    wbc_real *r = w->tmp, *u = w->u, *x = w->xi, *save = w->mk;
    wbc_real worst = w_residual(w, p, r), after;
    int i, k;
    if (!(worst > WBC_R(1e-2) * ptol) || worst == INFINITY) {
        return 0;
    }
    memcpy(save, x, sizeof(wbc_real) * (size_t)n);
    ldl_solve(w, r, r);
    memset(u, 0, sizeof(wbc_real) * (size_t)n);
    for (k = 0; k < nW; ++k) {
        const wbc_real *mr = w->MW + (size_t)k * (size_t)n;
        axpy(u, mr, r[k], n);
    }
    for (i = n - 1; i >= 0; --i) { /* u := L^-T u in place, x += u */
        const wbc_real *Ui = w->Lh + (size_t)i * (size_t)n + (size_t)(i + 1);
        u[i] = (u[i] - dot(Ui, u + i + 1, n - 1 - i)) * w->dinv[i];
        x[i] += u[i];
    }
    after = w_residual(w, p, NULL);
    if (!(after < worst)) {
        memcpy(x, save, sizeof(wbc_real) * (size_t)n); /* no improvement: keep x, lam */
        return 0;
    }
    for (k = 0; k < nW; ++k) {
        w->lam[k] -= r[k];
        if (w->lam[k] < WBC_R(0.0) && !is_equality(p, w->Widx[k])) {
            w->lam[k] = 0;
        }
    }
    return 1;
}

/* Remove W entry j: rank-one update of the trailing LDL' block, then compact all arrays. */
static void ldl_remove(qp_ws *w, int j)
{
    /* Rows skipped as degenerate for the old W must be looked at again. */
    if (w->nskip > 0) {
        int c;
        for (c = 0; c < w->m + w->n; ++c) {
            if (w->inW[c] == 2u) {
                w->inW[c] = 0u;
            }
        }
        w->nskip = 0;
    }
    w->inW[w->Widx[j]] = 0u;
    const int n = w->n, nW = w->hdr->nW;
    wbc_real *LG = w->LG, *DG = w->DG, *z = w->tmp;
    wbc_real alpha = DG[j];
    int t = nW - j - 1, i, r, q, c;
    /* z = column j below the diagonal; G22 + alpha z z' refactored in place (Gill et al. C1). */
    for (i = 0; i < t; ++i) {
        z[i] = LG[(size_t)(j + 1 + i) * (size_t)n + (size_t)j];
    }
    for (i = 0; i < t; ++i) {
        const int qi = j + 1 + i;
        const wbc_real pz = z[i];
        const wbc_real dold = DG[qi];
        const wbc_real dnew = dold + alpha * pz * pz;
        const wbc_real beta = pz * alpha / dnew;
        alpha = alpha * dold / dnew;
        DG[qi] = dnew;
        for (r = i + 1; r < t; ++r) {
            wbc_real *Lrq = &LG[(size_t)(j + 1 + r) * (size_t)n + (size_t)qi];
            z[r] -= pz * *Lrq;
            *Lrq += beta * z[r];
        }
    }
    /* Compact: row q -> q-1 without column j. */
    for (q = j + 1; q < nW; ++q) {
        const wbc_real *src = LG + (size_t)q * (size_t)n;
        wbc_real *dst = LG + (size_t)(q - 1) * (size_t)n;
        for (c = 0; c < j; ++c) {
            dst[c] = src[c];
        }
        for (c = j + 1; c < q; ++c) {
            dst[c - 1] = src[c];
        }
        memcpy(w->MW + (size_t)(q - 1) * (size_t)n, w->MW + (size_t)q * (size_t)n,
               sizeof(wbc_real) * (size_t)n);
        DG[q - 1] = DG[q];
        w->dW[q - 1] = w->dW[q];
        w->lam[q - 1] = w->lam[q];
        w->lams[q - 1] = w->lams[q];
        w->Widx[q - 1] = w->Widx[q];
        w->Wside[q - 1] = w->Wside[q];
    }
    w->hdr->nW = nW - 1;
}

/* ---- input validation ---------------------------------------------------------------- */

/* 1 if H is finite and exactly symmetric, in one pass over the lower triangle: the sum of
 * (H_ij - H_ji)^2 over i > j plus H_ii * 0 is 0 exactly then (a NaN or an inf on either side gives a
 * NaN or an inf term, a finite difference a term >= 0). A difference whose square underflows to 0
 * is accepted, as the relative symmetry test of check_problem accepts it. */
static int h_finite_symmetric(const wbc_real *H, int n)
{
    const size_t nn = (size_t)n;
    wbc_real s = 0;
    int i, j;
#ifdef WBC_V2D
    wbc_v2d acc0 = {0, 0}, acc1 = {0, 0};
#endif
    /* rows i, i + 1 against columns i, i + 1, in 2 x 2 blocks */
    for (i = 0; i + 2 <= n; i += 2) {
        const wbc_real *H0 = H + (size_t)i * nn, *H1 = H0 + nn;
        const wbc_real *C = H + (size_t)i; /* C[j nn] = H_{j,i}, C[j nn + 1] = H_{j,i+1} */
        wbc_real d, e;
        for (j = 0; j + 2 <= i; j += 2) {
            const wbc_real *U0 = C + (size_t)j * nn, *U1 = U0 + nn;
#ifdef WBC_V2D
            const wbc_v2d u0 = {U0[0], U1[0]}, u1 = {U0[1], U1[1]};
            const wbc_v2d d0 = v2_load(H0 + j) - u0, d1 = v2_load(H1 + j) - u1;
            acc0 += d0 * d0;
            acc1 += d1 * d1;
#else
            const wbc_real d00 = H0[j] - U0[0], d01 = H0[j + 1] - U1[0];
            const wbc_real d10 = H1[j] - U0[1], d11 = H1[j + 1] - U1[1];
            s += (d00 * d00 + d01 * d01) + (d10 * d10 + d11 * d11);
#endif
        }
        if (j < i) {
            d = H0[j] - C[(size_t)j * nn];
            e = H1[j] - C[(size_t)j * nn + 1u];
            s += d * d + e * e;
        }
        d = H1[i] - H0[i + 1];
        s += d * d + (H0[i] * WBC_R(0.0) + H1[i + 1] * WBC_R(0.0));
    }
    if (i < n) {
        const wbc_real *Hi = H + (size_t)i * nn;
        for (j = 0; j < i; ++j) {
            const wbc_real d = Hi[j] - H[(size_t)j * nn + (size_t)i];
            s += d * d;
        }
        s += Hi[i] * WBC_R(0.0);
    }
#ifdef WBC_V2D
    {
        const wbc_v2d acc = acc0 + acc1;
        s += v2_lane(acc, 0) + v2_lane(acc, 1);
    }
#endif
    return s == WBC_R(0.0);
}

/* 1 if every lo_i <= hi_i with lo_i < inf and hi_i > -inf (and no NaN): exactly hi_i - lo_i >= 0
 * (inf - inf and NaN give NaN, lo = +inf or hi = -inf with the other side finite give -inf). */
static int bounds_consistent(const wbc_real *lo, const wbc_real *hi, int len)
{
    int bad = 0, i = 0;
#ifdef WBC_V2D
    {
        const wbc_v2d zero = {0, 0};
        wbc_v2i ok = {-1, -1};
        for (; i + 2 <= len; i += 2) {
            ok &= (v2_load(hi + i) - v2_load(lo + i)) >= zero;
        }
        bad = !(ok[0] & ok[1]);
    }
#endif
    for (; i < len; ++i) {
        bad |= !(hi[i] - lo[i] >= WBC_R(0.0));
    }
    return !bad;
}

static int check_problem(const wbc_qp_problem *p)
{
    const int n = p->n, m = p->m;
    size_t nn = (size_t)n;
    int i, j, fast;
    if (p->H == NULL || p->g == NULL || (m > 0 && (p->A == NULL || p->lbA == NULL || p->ubA == NULL))) {
        return WBC_QP_NULL_INPUT;
    }
    /* NaN / inf in A is found by the first most_violated pass (every row not in the working set is
     * evaluated there, at a finite x; a non-finite row never enters the working set).
     * The usual case (H finite and exactly symmetric, consistent bounds) takes the fast tests; any
     * doubt is settled by the exact tests below, in the documented order of the verdicts. */
    fast = h_finite_symmetric(p->H, n);
    if (!all_finite(p->g, nn) || (!fast && !all_finite(p->H, nn * nn))) {
        return WBC_QP_NONFINITE_INPUT;
    }
    {
        /* the rows of A without a branch per row; the exact verdict (first bad row) only on failure */
        int bad = m > 0 && !bounds_consistent(p->lbA, p->ubA, m);
        if (!bad && (p->lb != NULL || p->ub != NULL)) {
            bad = p->lb == NULL || p->ub == NULL || !bounds_consistent(p->lb, p->ub, n);
        }
        for (i = bad ? 0 : m + n; i < m + n; ++i) {
            wbc_real lo, hi;
            row_bounds(p, i, &lo, &hi);
            if (lo != lo || hi != hi) {
                return WBC_QP_NONFINITE_INPUT;
            }
            if (lo > hi || lo == INFINITY || hi == -INFINITY) {
                return WBC_QP_INCONSISTENT_BOUNDS;
            }
        }
    }
    if (fast) {
        return WBC_QP_OPTIMAL;
    }
    /* the fast test failed on a finite H: some H_ij != H_ji; within tolerance? */
    for (i = 0; i < n; ++i) {
        const wbc_real hii = wbc_fabs(p->H[(size_t)i * nn + (size_t)i]);
        for (j = 0; j < i; ++j) {
            const wbc_real a = p->H[(size_t)i * nn + (size_t)j];
            const wbc_real b = p->H[(size_t)j * nn + (size_t)i];
            const wbc_real diff = a - b;
            if (diff != WBC_R(0.0)) {
                const wbc_real hjj = wbc_fabs(p->H[(size_t)j * nn + (size_t)j]);
                /* |H_ij - H_ji| <= tol sqrt(H_ii H_jj), the natural scale of H_ij */
                if (diff * diff > WBC_QP_SYM_TOL * WBC_QP_SYM_TOL * hii * hjj) {
                    return WBC_QP_NOT_SYMMETRIC;
                }
            }
        }
    }
    return WBC_QP_OPTIMAL;
}

#ifdef WBC_V2D
/* Rows r .. r + 2 nv - 1 of column j of the factor: Uj[i] = (H_ij - sum_{p<j} L_ip L_jp) dj, the sum
 * in p order in registers (nv two-row lanes; nv and diag are constants after inlining). With diag,
 * row j is in the first lane pair: its value is the pivot, checked, and gives dj (*dj out). */
static inline int chol_rows(wbc_real *Uj, const wbc_real *U, const wbc_real *H, size_t nn, int j, int r,
                            int nv, int diag, wbc_real *dj, wbc_real *dinv)
{
    wbc_v2d a[4] = {{0, 0}, {0, 0}, {0, 0}, {0, 0}};
    const wbc_real *c = U + (size_t)r;
    const wbc_real *h = H + (size_t)r * nn + (size_t)j;
    wbc_real sq = 0;
    wbc_v2d d;
    int p, q;
    for (p = 0; p < j; ++p, c += nn) {
        const wbc_v2d b = {c[j - r], c[j - r]};
        for (q = 0; q < nv; ++q) {
            a[q] += v2_load(c + 2 * q) * b;
        }
    }
    for (q = 0; q < nv; ++q) {
        const wbc_v2d hq = {h[(size_t)(2 * q) * nn], h[(size_t)(2 * q + 1) * nn]};
        a[q] = hq - a[q];
    }
    if (diag) {
        const wbc_real hjj = H[(size_t)j * nn + (size_t)j];
        const wbc_real piv = v2_lane(a[0], j - r);
        if (!(piv > WBC_QP_PD_TOL * hjj) || !(hjj > WBC_R(0.0)) || !(piv < INFINITY)) {
            return WBC_QP_NOT_POSITIVE_DEFINITE;
        }
        sq = wbc_sqrt(piv);
        *dj = WBC_R(1.0) / sq;
        dinv[j] = *dj;
    }
    d[0] = *dj;
    d[1] = *dj;
    for (q = 0; q < nv; ++q) {
        const wbc_v2d y = a[q] * d;
        memcpy(Uj + r + 2 * q, &y, sizeof y);
    }
    if (diag) {
        Uj[j] = sq;
    }
    return WBC_QP_OPTIMAL;
}
#endif

/* Column j of the factor (below) one row at a time: the portable path, and column 0 of the other. */
static int chol_col(qp_ws *w, const wbc_real *H, int j)
{
    const size_t nn = (size_t)w->n;
    wbc_real *U = w->Lh, *Uj = U + (size_t)j * nn;
    const wbc_real hjj = H[(size_t)j * nn + (size_t)j];
    wbc_real piv, dj;
    int r, p;
    for (r = j; r < w->n; ++r) {
        wbc_real a = 0;
        for (p = 0; p < j; ++p) {
            a += U[(size_t)p * nn + (size_t)r] * U[(size_t)p * nn + (size_t)j];
        }
        Uj[r] = H[(size_t)r * nn + (size_t)j] - a;
    }
    piv = Uj[j];
    if (!(piv > WBC_QP_PD_TOL * hjj) || !(hjj > WBC_R(0.0)) || !(piv < INFINITY)) {
        return WBC_QP_NOT_POSITIVE_DEFINITE;
    }
    Uj[j] = wbc_sqrt(piv);
    dj = WBC_R(1.0) / Uj[j];
    w->dinv[j] = dj;
    for (r = j + 1; r < w->n; ++r) {
        Uj[r] *= dj;
    }
    return WBC_QP_OPTIMAL;
}

/* H = L L' from the lower triangle of H, L stored by columns (Lh[p n + r] = L_rp, r >= p): column j
 * is (H_rj - sum_{p<j} L_rp L_jp) / L_jj for the rows r >= j, a gemv over the contiguous columns
 * p < j, each entry summed in p order. The two-lane path takes up to eight rows per pass in
 * registers (two per lane pair, no horizontal sums); when n - j is odd its passes start one row
 * above the diagonal (an unused slot of the upper triangle), so that the rows go in pairs. The
 * first pass holds the diagonal and checks the pivot before it stores. */
static int cholesky(qp_ws *w, const wbc_real *H)
{
    const int n = w->n;
    int j = 0, st;
#ifdef WBC_V2D
    if (n >= 2) {
        const size_t nn = (size_t)n;
        wbc_real *U = w->Lh;
        st = chol_col(w, H, 0);
        if (st != WBC_QP_OPTIMAL) {
            return st;
        }
        for (j = 1; j < n; ++j) {
            wbc_real *Uj = U + (size_t)j * nn;
            const unsigned rows = (unsigned)(n - j) + ((unsigned)(n - j) & 1u); /* even, from r0 */
            const int r0 = n - (int)rows;
            const unsigned first = rows - 8u * ((rows - 1u) / 8u); /* 2, 4, 6 or 8 rows */
            wbc_real dj = WBC_R(1.0);
            int r;
            switch (first) {
            case 2: st = chol_rows(Uj, U, H, nn, j, r0, 1, 1, &dj, w->dinv); break;
            case 4: st = chol_rows(Uj, U, H, nn, j, r0, 2, 1, &dj, w->dinv); break;
            case 6: st = chol_rows(Uj, U, H, nn, j, r0, 3, 1, &dj, w->dinv); break;
            default: st = chol_rows(Uj, U, H, nn, j, r0, 4, 1, &dj, w->dinv); break;
            }
            if (st != WBC_QP_OPTIMAL) {
                return st;
            }
            for (r = r0 + (int)first; r < n; r += 8) {
                (void)chol_rows(Uj, U, H, nn, j, r, 4, 0, &dj, w->dinv);
            }
        }
        return WBC_QP_OPTIMAL;
    }
#endif
    for (; j < n; ++j) {
        st = chol_col(w, H, j);
        if (st != WBC_QP_OPTIMAL) {
            return st;
        }
    }
    return WBC_QP_OPTIMAL;
}

/* ---- the solver ---------------------------------------------------------------------- */

/* Keep row c (value val, bounds lo/hi) as the most violated so far if it beats *best. */
static void consider(wbc_real val, wbc_real lo, wbc_real hi, wbc_real ptol, int c, wbc_real *best,
                     int *kbest, int *side)
{
    const wbc_real vu = val - hi, vl = lo - val;
    if (vu > *best && vu > ptol * (WBC_R(1.0) + wbc_fabs(hi))) {
        *best = vu;
        *kbest = c;
        *side = 1;
    }
    if (vl > *best && vl > ptol * (WBC_R(1.0) + wbc_fabs(lo))) {
        *best = vl;
        *kbest = c;
        *side = -1;
    }
}

/* Most violated row not in W; returns its index (or -1) and its side in *side; -2 if a row of A
 * came out non-finite at the (finite) x: NaN / inf in A. A row in W never is one: its m_c would be
 * non-finite, and warm_rebuild / ldl_probe reject those. */
static int most_violated(const qp_ws *w, const wbc_qp_problem *p, wbc_real ptol, int *side)
{
    const int n = w->n, m = w->m;
    const size_t nn = (size_t)n;
    const wbc_real *x = w->xi;
    const unsigned char *inW = w->inW;
    wbc_real best = 0, fin = 0;
    int c = 0, j, kbest = -1;
    /* rows of A, four at a time */
    for (; c + 4 <= m; c += 4) {
        const wbc_real *a0 = p->A + (size_t)c * nn, *a1 = a0 + nn, *a2 = a1 + nn, *a3 = a2 + nn;
        wbc_real s0 = 0, s1 = 0, s2 = 0, s3 = 0, t0 = 0, t1 = 0, t2 = 0, t3 = 0;
        if (inW[c] && inW[c + 1] && inW[c + 2] && inW[c + 3]) {
            continue;
        }
#ifdef WBC_V2D
        {
            wbc_v2d v0 = {0, 0}, v1 = {0, 0}, v2 = {0, 0}, v3 = {0, 0}; /* (s_r, t_r) */
            for (j = 0; j + 2 <= n; j += 2) {
                const wbc_v2d xv = v2_load(x + j);
                v0 += v2_load(a0 + j) * xv;
                v1 += v2_load(a1 + j) * xv;
                v2 += v2_load(a2 + j) * xv;
                v3 += v2_load(a3 + j) * xv;
            }
            s0 = v2_lane(v0, 0);
            t0 = v2_lane(v0, 1);
            s1 = v2_lane(v1, 0);
            t1 = v2_lane(v1, 1);
            s2 = v2_lane(v2, 0);
            t2 = v2_lane(v2, 1);
            s3 = v2_lane(v3, 0);
            t3 = v2_lane(v3, 1);
        }
#else
        for (j = 0; j + 2 <= n; j += 2) { /* each row in two halves: eight chains (SLP pairs) */
            const wbc_real xj = x[j], xk = x[j + 1];
            s0 += a0[j] * xj;
            t0 += a0[j + 1] * xk;
            s1 += a1[j] * xj;
            t1 += a1[j + 1] * xk;
            s2 += a2[j] * xj;
            t2 += a2[j + 1] * xk;
            s3 += a3[j] * xj;
            t3 += a3[j + 1] * xk;
        }
#endif
        if (j < n) {
            const wbc_real xj = x[j];
            s0 += a0[j] * xj;
            s1 += a1[j] * xj;
            s2 += a2[j] * xj;
            s3 += a3[j] * xj;
        }
        s0 += t0;
        s1 += t1;
        s2 += t2;
        s3 += t3;
        fin += ((s0 * WBC_R(0.0) + s1 * WBC_R(0.0)) + (s2 * WBC_R(0.0) + s3 * WBC_R(0.0)));
        if (!inW[c]) {
            consider(s0, p->lbA[c], p->ubA[c], ptol, c, &best, &kbest, side);
        }
        if (!inW[c + 1]) {
            consider(s1, p->lbA[c + 1], p->ubA[c + 1], ptol, c + 1, &best, &kbest, side);
        }
        if (!inW[c + 2]) {
            consider(s2, p->lbA[c + 2], p->ubA[c + 2], ptol, c + 2, &best, &kbest, side);
        }
        if (!inW[c + 3]) {
            consider(s3, p->lbA[c + 3], p->ubA[c + 3], ptol, c + 3, &best, &kbest, side);
        }
    }
    for (; c < m; ++c) {
        if (!inW[c]) {
            const wbc_real s0 = dot(p->A + (size_t)c * nn, x, n);
            fin += s0 * WBC_R(0.0);
            consider(s0, p->lbA[c], p->ubA[c], ptol, c, &best, &kbest, side);
        }
    }
    if (fin != WBC_R(0.0)) {
        return -2; /* a row of A is not finite (x is): see check_problem */
    }
    /* simple bounds */
    if (p->lb != NULL || p->ub != NULL) {
        for (j = 0; j < n; ++j) {
            if (!inW[m + j]) {
                consider(x[j], p->lb != NULL ? p->lb[j] : -INFINITY,
                         p->ub != NULL ? p->ub[j] : INFINITY, ptol, m + j, &best, &kbest, side);
            }
        }
    }
    return kbest;
}

/* 1 if every row skipped as degenerate holds at x to tol (relative to 1 + |bound|). */
static int skipped_hold(const qp_ws *w, const wbc_qp_problem *p, wbc_real tol)
{
    const int n = w->n, m = w->m;
    int c;
    for (c = 0; c < m + n; ++c) {
        wbc_real lo, hi, val;
        if (w->inW[c] != 2u) {
            continue;
        }
        row_bounds(p, c, &lo, &hi);
        val = c < m ? dot(p->A + (size_t)c * (size_t)n, w->xi, n) : w->xi[c - m];
        if (!(val - hi <= tol * (WBC_R(1.0) + wbc_fabs(hi))) || !(lo - val <= tol * (WBC_R(1.0) + wbc_fabs(lo)))) {
            return 0;
        }
    }
    return 1;
}

/* d_c = s b_c + m_c'v for the row whose m_c is in w->mk. */
static wbc_real form_d(const qp_ws *w, const wbc_qp_problem *p, int c, int s)
{
    wbc_real lo, hi;
    row_bounds(p, c, &lo, &hi);
    return (s > 0 ? hi : -lo) + dot(w->mk, w->v, w->n);
}


/* Rebuild the stored working set against the current data; drops entries that no longer fit. */
static int warm_rebuild(qp_ws *w, const wbc_qp_problem *p, const wbc_qp_settings *st)
{
    const int nold = w->hdr->nW;
    int i;
    w->hdr->nW = 0;
    if (nold < 0 || nold > w->n) {
        return 0;
    }
    for (i = 0; i < nold; ++i) {
        const int c = w->Widx[i];
        const int s = w->Wside[i];
        wbc_real lam0 = w->lam[i];
        wbc_real lo, hi, dk;
        if (c < 0 || c >= w->m + w->n || (s != 1 && s != -1) || w->inW[c] || !(wbc_fabs(lam0) < INFINITY)) {
            continue;
        }
        row_bounds(p, c, &lo, &hi);
        if (wbc_fabs(s > 0 ? hi : lo) == INFINITY) {
            continue;
        }
        if (lo != hi && lam0 < WBC_R(0.0)) {
            lam0 = 0;
        }
        form_m(w, p, c, s, w->mk);
        dk = ldl_probe(w, st->zero_tol);
        if (dk > WBC_R(0.0)) {
            ldl_append(w, c, s, dk, form_d(w, p, c, s), lam0);
        }
    }
    return w->hdr->nW > 0;
}

/* ---- the solve: check, factor, warm restore, iterate, finalize --------------------------- */

/* How a failed solve leaves x, lambda and the work buffer (no NaN in x, wbc_qp.h). */
typedef enum {
    FAIL_EARLY = 0,  /* sizes or pointers unusable: nothing written */
    FAIL_ZERO = 1,   /* x and lambda zero */
    FAIL_RESET = 2,  /* x and lambda zero, warm start cleared */
    FAIL_ITERATE = 3 /* x the last iterate when finite (else zero), lambda zero, warm start cleared */
} qp_fail;

/* Sizes, pointers, buffer and settings, before any data is read; *fail the class of a failure. */
static int solve_check(const wbc_qp_problem *problem, const wbc_qp_settings *st, const wbc_real *x,
                       const void *work, size_t work_size, qp_fail *fail)
{
    *fail = FAIL_EARLY;
    if (problem == NULL || x == NULL) {
        return WBC_QP_NULL_INPUT;
    }
    if (!sizes_ok(problem->n, problem->m)) {
        return WBC_QP_INVALID_SIZE;
    }
    *fail = FAIL_ZERO;
    if (work == NULL) {
        return WBC_QP_NULL_INPUT;
    }
    if (work_size < wbc_qp_work_size(problem->n, problem->m)) {
        return WBC_QP_WORK_TOO_SMALL;
    }
    *fail = FAIL_RESET;
    if (!(st->max_iter >= 0) || !(st->primal_tol > WBC_R(0.0) && st->primal_tol < WBC_R(1.0)) ||
        !(st->dual_tol >= WBC_R(0.0) && st->dual_tol < WBC_R(1.0)) ||
        !(st->zero_tol > WBC_R(0.0) && st->zero_tol < WBC_R(1.0))) {
        return WBC_QP_INVALID_SETTINGS;
    }
    return WBC_QP_OPTIMAL;
}

/* Data checks, H = L L' and v = L^-1 g. */
static int solve_factor(qp_ws *w, const wbc_qp_problem *p)
{
    int status = check_problem(p);
    if (status == WBC_QP_OPTIMAL) {
        status = cholesky(w, p->H);
    }
    if (status != WBC_QP_OPTIMAL) {
        return status;
    }
    memcpy(w->v, p->g, sizeof(wbc_real) * (size_t)w->n);
    fwd_subst(w, w->v, 0);
    return all_finite(w->v, (size_t)w->n) ? WBC_QP_OPTIMAL : WBC_QP_NUMERICAL_ERROR;
}

/* The working set: the last successful solve's (validated against this data) or empty; 1 if warm.
 * The stored set stays invalid until this solve succeeds. */
static int warm_restore(qp_ws *w, const wbc_qp_problem *p, const wbc_qp_settings *st)
{
    int warm = 0;
    memset(w->inW, 0, (size_t)(w->m + w->n));
    w->nskip = 0;
    if (st->warm_start && w->hdr->magic == WBC_QP_MAGIC && w->hdr->n == w->n && w->hdr->m == w->m) {
        warm = warm_rebuild(w, p, st);
    } else {
        w->hdr->nW = 0;
    }
    w->hdr->magic = 0u;
    w->hdr->n = w->n;
    w->hdr->m = w->m;
    return warm;
}

/* One iteration of the budget: WBC_QP_ITERATION_LIMIT once max_iter are spent. */
static int count_iteration(int *iter, int max_iter)
{
    if (*iter >= max_iter) {
        return WBC_QP_ITERATION_LIMIT;
    }
    ++*iter;
    return WBC_QP_OPTIMAL;
}

/* lam* = the multipliers with W active (refined; *have_u as lam_refine). Returns the row blocking a
 * step towards lam* (*amin the step) when lam* is not dual feasible, else -1. */
static int dual_step(qp_ws *w, const wbc_qp_problem *p, const wbc_qp_settings *st, wbc_real *amin,
                     int *have_u)
{
    const int nW = w->hdr->nW;
    int i, jblock = -1;
    *amin = INFINITY;
    for (i = 0; i < nW; ++i) {
        w->lams[i] = -w->dW[i];
    }
    ldl_solve(w, w->lams, w->lams);
    *have_u = lam_refine(w, p, st->primal_tol);
    for (i = 0; i < nW; ++i) {
        if (w->lams[i] < -st->dual_tol && !is_equality(p, w->Widx[i])) {
            const wbc_real a = w->lam[i] / (w->lam[i] - w->lams[i]);
            if (a < *amin) {
                *amin = a;
                jblock = i;
            }
        }
    }
    return jblock;
}

/* pdir (nW) = c with m_k = M_W' c for a row k dependent on W: p_W = -L_G^-T l_k (lk holds
 * D^-1 L^-1 M_W m_k), refined. */
static void ray_direction(qp_ws *w, wbc_real *pdir)
{
    const int n = w->n, nWc = w->hdr->nW;
    int i, r;
    for (i = 0; i < nWc; ++i) {
        pdir[i] = w->lk[i];
    }
    for (i = nWc - 1; i >= 0; --i) {
        const wbc_real *Li = w->LG + (size_t)i * (size_t)n;
        for (r = 0; r < i; ++r) {
            pdir[r] -= Li[r] * pdir[i];
        }
    }
    ray_refine(w, pdir);
}

/* Along the dual ray pdir of the dependent row k: *jblock the blocking row (*amin its step), or -1
 * when k is degenerate and skipped; WBC_QP_INFEASIBLE with a Farkas certificate. */
static int ray_block(const qp_ws *w, const wbc_qp_problem *p, const wbc_qp_settings *st, int k,
                     int side, int dropped, const wbc_real *pdir, wbc_real *amin, int *jblock)
{
    const int nWc = w->hdr->nW;
    /* m_k = M_W'c: every x with W active has s a_k'x = sum c_i btilde_i = btilde_k + gap, so the
     * violation of row k there is gap (Farkas when no multiplier blocks). gap at rounding level: row k
     * is degenerate (satisfied whenever W is active); skip it until W loses a row. */
    wbc_real gap = -btilde(p, k, side), scale = wbc_fabs(gap), cmax = 0;
    int i;
    for (i = 0; i < nWc; ++i) {
        const wbc_real t = pdir[i] * btilde(p, w->Widx[i], w->Wside[i]);
        gap += t;
        scale += wbc_fabs(t);
    }
    if (!(wbc_fabs(gap) < INFINITY) || !(scale < INFINITY)) {
        return WBC_QP_NUMERICAL_ERROR;
    }
    /* coefficients below RAY_NOISE max|c| are rounding noise: they cannot block */
    for (i = 0; i < nWc; ++i) {
        cmax = wbc_fabs(pdir[i]) > cmax ? wbc_fabs(pdir[i]) : cmax;
    }
    cmax *= RAY_NOISE;
    *amin = INFINITY;
    *jblock = -1;
    for (i = 0; i < nWc; ++i) {
        if (pdir[i] > cmax && !is_equality(p, w->Widx[i])) {
            const wbc_real a = w->lam[i] / pdir[i];
            if (a < *amin) {
                *amin = a;
                *jblock = i;
            }
        }
    }
    if (*jblock < 0 && gap > st->primal_tol * (WBC_R(1.0) + scale)) {
        return WBC_QP_INFEASIBLE;
    }
    if (!dropped && wbc_fabs(gap) <= st->primal_tol * (WBC_R(1.0) + scale)) {
        *jblock = -1;
    }
    return WBC_QP_OPTIMAL;
}

/* Add the violated row k (side) to W; while it is dependent on W, move along the dual ray and drop
 * the blocking row, or skip k when it is degenerate. */
static int add_row(qp_ws *w, const wbc_qp_problem *p, const wbc_qp_settings *st, int k, int side,
                   int *iter, int max_iter)
{
    wbc_real lamk = 0, dk, dk0;
    int dropped = 0, i, status;
    form_m(w, p, k, side, w->mk);
    dk0 = form_d(w, p, k, side);
    /* After a drop along the ray, m_k is independent of W in exact arithmetic: accept any pivot above
     * rounding (WBC_QP_PD_TOL: 1e-14 in double) rather than zero_tol. */
    while (!((dk = ldl_probe(w, dropped ? WBC_QP_PD_TOL : st->zero_tol)) > WBC_R(0.0))) {
        const int nWc = w->hdr->nW;
        wbc_real *pdir = w->tmp, amin;
        int jblock;
        ray_direction(w, pdir);
        status = ray_block(w, p, st, k, side, dropped, pdir, &amin, &jblock);
        if (status != WBC_QP_OPTIMAL) {
            return status;
        }
        if (jblock < 0) {
            w->inW[k] = 2u;
            ++w->nskip;
            return WBC_QP_OPTIMAL;
        }
        for (i = 0; i < nWc; ++i) {
            w->lam[i] -= amin * pdir[i];
        }
        w->lam[jblock] = 0;
        lamk += amin;
        ldl_remove(w, jblock);
        dropped = 1;
        status = count_iteration(iter, max_iter);
        if (status != WBC_QP_OPTIMAL) {
            return status;
        }
    }
    ldl_append(w, k, side, dk, dk0, lamk);
    return WBC_QP_OPTIMAL;
}

/* The guarantee of wbc_qp.h for active and dependent rows: skipped and active rows hold. */
static int active_rows_hold(const qp_ws *w, const wbc_qp_problem *p, const wbc_qp_settings *st)
{
    const wbc_real dep_tol = WBC_QP_DEPENDENT_TOL_FACTOR * st->primal_tol;
    return !((w->nskip > 0 && !skipped_hold(w, p, dep_tol)) || !(w_residual(w, p, NULL) <= dep_tol));
}

/* The main loop from the current W: each pass either drops one row (lam* infeasible) or adds one
 * violated row. *fail the class of a failure. */
static int iterate(qp_ws *w, const wbc_qp_problem *p, const wbc_qp_settings *st, int max_iter,
                   int *iter, qp_fail *fail)
{
    int npolish = 0;
    *fail = FAIL_ITERATE;
    for (;;) {
        const int nW = w->hdr->nW;
        wbc_real amin;
        int have_u, k, side = 0, i, status;
        const int jblock = dual_step(w, p, st, &amin, &have_u);
        if (jblock >= 0) { /* partial step towards lam*, drop the blocking row */
            status = count_iteration(iter, max_iter);
            if (status != WBC_QP_OPTIMAL) {
                return status;
            }
            for (i = 0; i < nW; ++i) {
                w->lam[i] += amin * (w->lams[i] - w->lam[i]);
            }
            ldl_remove(w, jblock);
            continue;
        }
        /* lam* is dual feasible: take it and look for a violated row */
        for (i = 0; i < nW; ++i) {
            const wbc_real li = w->lams[i];
            w->lam[i] = (li < WBC_R(0.0) && !is_equality(p, w->Widx[i])) ? WBC_R(0.0) : li;
        }
        if (!form_x(w, have_u)) {
            *fail = FAIL_RESET;
            return WBC_QP_NUMERICAL_ERROR;
        }
        k = most_violated(w, p, st->primal_tol, &side);
        if (k == -1 && npolish < 2 && polish(w, p, st->primal_tol)) {
            ++npolish;
            k = most_violated(w, p, st->primal_tol, &side);
        }
        if (k == -2) {
            *fail = FAIL_RESET;
            return WBC_QP_NONFINITE_INPUT;
        }
        if (k < 0) { /* optimal, unless a skipped or an active row does not hold */
            return active_rows_hold(w, p, st) ? WBC_QP_OPTIMAL : WBC_QP_NUMERICAL_ERROR;
        }
        status = count_iteration(iter, max_iter);
        if (status == WBC_QP_OPTIMAL) {
            status = add_row(w, p, st, k, side, iter, max_iter);
        }
        if (status != WBC_QP_OPTIMAL) {
            return status;
        }
    }
}

/* Success: x, lambda, the result, and the working set persisted for the next warm start. */
static int finalize(qp_ws *w, const wbc_qp_problem *p, wbc_real *x, wbc_real *lambda, int iter,
                    wbc_qp_result *res, int want_objective)
{
    const int n = w->n, m = w->m;
    int i;
    if (!all_finite(w->xi, (size_t)n) || !all_finite(w->lam, (size_t)w->hdr->nW)) {
        return WBC_QP_NUMERICAL_ERROR;
    }
    memcpy(x, w->xi, sizeof(wbc_real) * (size_t)n);
    if (lambda != NULL) {
        memset(lambda, 0, sizeof(wbc_real) * (size_t)(m + n));
        for (i = 0; i < w->hdr->nW; ++i) {
            lambda[w->Widx[i]] = (wbc_real)w->Wside[i] * w->lam[i];
        }
    }
    w->hdr->magic = WBC_QP_MAGIC;
    res->iterations = iter;
    res->n_active = w->hdr->nW;
    if (want_objective) {
        res->objective = objective(p->H, p->g, x, n);
    }
    return WBC_QP_OPTIMAL;
}

/* The outputs of a failed solve of class fail (w mapped for FAIL_ITERATE). */
static void fail_outputs(qp_fail fail, const qp_ws *w, const wbc_qp_problem *p, wbc_real *x,
                         wbc_real *lambda, void *work, size_t work_size)
{
    if (fail == FAIL_EARLY) {
        return;
    }
    if (fail == FAIL_ITERATE && all_finite(w->xi, (size_t)p->n)) {
        memcpy(x, w->xi, sizeof(wbc_real) * (size_t)p->n);
    } else {
        memset(x, 0, sizeof(wbc_real) * (size_t)p->n);
    }
    if (lambda != NULL) {
        memset(lambda, 0, sizeof(wbc_real) * (size_t)(p->m + p->n));
    }
    if (fail != FAIL_ZERO) {
        wbc_qp_reset(work, work_size);
    }
}

static int solve_once(const wbc_qp_problem *problem, const wbc_qp_settings *settings, wbc_real *x,
                      wbc_real *lambda, void *work, size_t work_size, wbc_qp_result *result)
{
    wbc_qp_settings st;
    wbc_qp_result res;
    qp_ws w;
    qp_fail fail;
    int status, iter = 0;
    res.status = WBC_QP_OPTIMAL;
    res.iterations = 0;
    res.n_active = 0;
    res.warm_started = 0;
    res.objective = 0;
    if (settings != NULL) {
        st = *settings;
    } else {
        wbc_qp_default_settings(&st);
    }
    status = solve_check(problem, &st, x, work, work_size, &fail);
    if (status == WBC_QP_OPTIMAL) {
        ws_map(&w, work, problem->n, problem->m);
        status = solve_factor(&w, problem);
    }
    if (status == WBC_QP_OPTIMAL) {
        const int max_iter = st.max_iter > 0 ? st.max_iter : 4 * (problem->n + problem->m) + 50;
        res.warm_started = warm_restore(&w, problem, &st);
        status = iterate(&w, problem, &st, max_iter, &iter, &fail);
        if (status != WBC_QP_OPTIMAL) {
            res.iterations = fail == FAIL_ITERATE ? iter : 0;
        } else {
            fail = FAIL_RESET;
            status = finalize(&w, problem, x, lambda, iter, &res, result != NULL);
        }
    }
    if (status != WBC_QP_OPTIMAL) {
        fail_outputs(fail, &w, problem, x, lambda, work, work_size);
    }
    res.status = status;
    if (result != NULL) {
        *result = res;
    }
    return status;
}

/* A warm start may only make a solve faster, never change its verdict: a warm-started solve that
 * fails (infeasible, iteration limit, numerical trouble) is redone cold from a reset buffer. */
int wbc_qp_solve(const wbc_qp_problem *problem, const wbc_qp_settings *settings, wbc_real *x,
                 wbc_real *lambda, void *work, size_t work_size, wbc_qp_result *result)
{
    wbc_qp_result res;
    int status = solve_once(problem, settings, x, lambda, work, work_size, &res);
    if (status < 0 && res.warm_started) {
        const int warm_iterations = res.iterations;
        wbc_qp_reset(work, work_size);
        status = solve_once(problem, settings, x, lambda, work, work_size, &res);
        res.iterations += warm_iterations;
    }
    if (result != NULL) {
        *result = res;
    }
    return status;
}

int wbc_qp_solve_dense(int n, int m, const wbc_real *H, const wbc_real *g, const wbc_real *A,
                       const wbc_real *lbA, const wbc_real *ubA, const wbc_real *lb,
                       const wbc_real *ub, wbc_real *x, void *work, size_t work_size)
{
    wbc_qp_problem p;
    p.n = n;
    p.m = m;
    p.H = H;
    p.g = g;
    p.A = A;
    p.lbA = lbA;
    p.ubA = ubA;
    p.lb = lb;
    p.ub = ub;
    return wbc_qp_solve(&p, NULL, x, NULL, work, work_size, NULL);
}
