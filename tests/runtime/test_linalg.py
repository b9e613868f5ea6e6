"""runtime_c dense linear algebra (runtime_c/src/wbc_linalg.c) cross-checked against numpy.

Every function is compared with numpy on random matrices (sizes 0..40, square and not), plus
ill-conditioned SPD matrices, exactly singular / indefinite / NaN inputs (negative statuses,
outputs untouched where documented), LQ properties (the QR of A' by rows: Q orthogonal,
Q [R; 0] = A', diag R >= 0, |diag R| = numpy's, the null-space rows Q_2'), pinv (A A+ = I for full row rank), and strict / cross compilation.
"""
from __future__ import annotations

import ctypes
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "runtime_c"
LIB = RUNTIME / "build" / "libwbcrt.so"
SRC = RUNTIME / "src" / "wbc_linalg.c"

# Status codes (mirror runtime_c/include/wbc_linalg.h).
OK = 0
INVALID_SIZE = -1
NULL_INPUT = -2
NOT_PD = -3
SINGULAR = -4
NONFINITE = -5
WORK_TOO_SMALL = -6
ALIASED = -7
INVALID_ARGUMENT = -8
N, T = 0, 1

_dp = ctypes.POINTER(ctypes.c_double)
_i, _d, _sz = ctypes.c_int, ctypes.c_double, ctypes.c_size_t

_SIGS = {
    "wbc_la_all_finite": [_dp, _i],
    "wbc_la_gemm": [_i, _i, _i, _i, _i, _d, _dp, _dp, _d, _dp],
    "wbc_la_matmul": [_i, _i, _i, _dp, _dp, _dp],
    "wbc_la_matmul_tn": [_i, _i, _i, _dp, _dp, _dp],
    "wbc_la_matmul_nt": [_i, _i, _i, _dp, _dp, _dp],
    "wbc_la_matmul_nt_lower": [_i, _i, _dp, _dp, _dp],
    "wbc_la_matmul_acc": [_i, _i, _i, _i, _i, _d, _dp, _dp, _dp],
    "wbc_la_gemv": [_i, _i, _i, _d, _dp, _dp, _d, _dp],
    "wbc_la_matvec": [_i, _i, _dp, _dp, _dp],
    "wbc_la_matvec_t": [_i, _i, _dp, _dp, _dp],
    "wbc_la_matvec_acc": [_i, _i, _dp, _dp, _dp],
    "wbc_la_matvec_t_acc": [_i, _i, _dp, _dp, _dp],
    "wbc_la_chol": [_i, _dp],
    "wbc_la_chol_solve": [_i, _i, _dp, _dp],
    "wbc_la_chol_inverse": [_i, _dp, _dp],
    "wbc_la_trsm_ln": [_i, _i, _dp, _dp],
    "wbc_la_lq": [_i, _i, _dp, _dp],
    "wbc_la_lq_null_rows": [_i, _i, _dp, _dp, _dp],
    "wbc_la_pinv": [_i, _i, _dp, _d, _dp, _dp, _sz],
    "wbc_la_damped_inv": [_i, _dp, _d, _dp],
    "wbc_la_spd_inverse_rev": [_i, _dp, _dp],
}


@pytest.fixture(scope="module")
def lib():
    subprocess.run(["make", "-s", "-C", str(RUNTIME)], check=True, capture_output=True)
    cdll = ctypes.CDLL(str(LIB))
    for name, args in _SIGS.items():
        f = getattr(cdll, name)
        f.argtypes = args
        f.restype = ctypes.c_int
    return cdll


def P(a):
    """Pointer to a C-contiguous float64 array (None -> NULL)."""
    if a is None:
        return None
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_dp)


def arr(a):
    return np.array(a, dtype=np.float64, order="C", copy=True)


def rel(a, b):
    return float(np.max(np.abs(a - b), initial=0.0)) / max(1.0, float(np.max(np.abs(b), initial=0.0)))


def spd(rng, n, cond=1e2):
    """Random SPD matrix with condition number cond (random eigenvectors, log-spaced spectrum)."""
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    ev = np.logspace(0.0, -np.log10(cond), n) if n > 1 else np.ones(1)
    a = (q * ev) @ q.T
    return arr(0.5 * (a + a.T))


def dependent_rows(rng, m, n, r):
    """(m x n) of rank r whose rows r..m-1 are O(1) combinations of rows 0..r-1.

    Unpivoted Cholesky sees such a rank deficiency in the pivot of row r (rounding level); a
    dependency hidden behind a tiny last component of the null vector would not be detectable
    without pivoting, so the singular test cases are built this way.
    """
    top = rng.standard_normal((r, n))
    return arr(np.vstack([top, rng.standard_normal((m - r, r)) @ top]))


def rand_sizes(rng, count, lo=1, hi=40):
    return [tuple(int(v) for v in rng.integers(lo, hi + 1, 3)) for _ in range(count)]


# ---- basics --------------------------------------------------------------------------------

def test_all_finite(lib):
    x = arr(np.arange(10.0))
    assert lib.wbc_la_all_finite(P(x), 10) == 1
    for bad in (np.nan, np.inf, -np.inf):
        y = x.copy()
        y[7] = bad
        assert lib.wbc_la_all_finite(P(y), 10) == 0
        assert lib.wbc_la_all_finite(P(y), 7) == 1
    assert lib.wbc_la_all_finite(None, 0) == 1
    assert lib.wbc_la_all_finite(None, 3) == 0


# ---- products ------------------------------------------------------------------------------

def test_gemm_vs_numpy(lib):
    rng = np.random.default_rng(1)
    sizes = rand_sizes(rng, 60) + [(0, 3, 4), (3, 0, 4), (3, 4, 0), (1, 1, 1), (40, 1, 40), (1, 40, 1)]
    for m, k, n in sizes:
        for ta in (N, T):
            for tb in (N, T):
                a = arr(rng.standard_normal((k, m) if ta else (m, k)))
                b = arr(rng.standard_normal((n, k) if tb else (k, n)))
                opa, opb = (a.T if ta else a), (b.T if tb else b)
                alpha, beta = float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2))
                c0 = arr(rng.standard_normal((m, n)))
                for bet in (beta, 1.0, 0.0):
                    c = c0.copy()
                    if bet == 0.0:
                        c[...] = np.nan  # beta == 0 must not read C
                    st = lib.wbc_la_gemm(ta, tb, m, k, n, alpha, P(a), P(b), bet, P(c))
                    assert st == OK
                    ref = alpha * opa @ opb + (bet * c0 if bet != 0.0 else 0.0)
                    assert rel(c, ref) < 1e-13, (m, k, n, ta, tb, bet)


def test_matmul_wrappers(lib):
    rng = np.random.default_rng(2)
    for m, k, n in rand_sizes(rng, 40):
        a, b = arr(rng.standard_normal((m, k))), arr(rng.standard_normal((k, n)))
        at, bt = arr(a.T), arr(b.T)
        c = np.empty((m, n))
        assert lib.wbc_la_matmul(m, k, n, P(a), P(b), P(c)) == OK
        assert rel(c, a @ b) < 1e-13
        c = np.empty((m, n))
        assert lib.wbc_la_matmul_tn(m, k, n, P(at), P(b), P(c)) == OK
        assert rel(c, a @ b) < 1e-13
        c = np.empty((m, n))
        assert lib.wbc_la_matmul_nt(m, k, n, P(a), P(bt), P(c)) == OK
        assert rel(c, a @ b) < 1e-13
        c0 = arr(rng.standard_normal((m, n)))
        c = c0.copy()
        assert lib.wbc_la_matmul_acc(T, T, m, k, n, -0.5, P(at), P(bt), P(c)) == OK
        assert rel(c, c0 - 0.5 * a @ b) < 1e-13


def test_matmul_nt_lower_vs_dense(lib):
    """The lower triangle of A B' over the nonzeros of A's rows (contact-like rows: a shared dense
    block and a private one, the rest zero; k past the 32-entry chunk too) = the dense product; the
    strict upper triangle untouched."""
    rng = np.random.default_rng(21)
    for m, k in [(1, 1), (3, 7), (12, 22), (12, 40), (13, 70), (5, 0), (0, 4)] + [s[:2] for s in rand_sizes(rng, 10)]:
        m, k = int(m), int(k)
        a = rng.standard_normal((m, k))
        if k >= 10:
            for i in range(m):   # rows of contact i // 3: columns 0..5 and a block of its own
                own = 6 + 4 * (i // 3) % max(k - 6, 1)
                mask = np.zeros(k, bool)
                mask[:6] = True
                mask[own:own + 4] = True
                a[i, ~mask] = 0.0
        a, b = arr(a), arr(rng.standard_normal((m, k)))
        c = np.full((m, m), 7.0)
        assert lib.wbc_la_matmul_nt_lower(m, k, P(a), P(b), P(c)) == OK
        ref = a @ b.T
        low = np.tril(np.ones((m, m), bool))
        if m:
            assert np.allclose(c[low], ref[low], rtol=0, atol=1e-13 * max(1.0, np.abs(ref).max()))
            assert np.all(c[~low] == 7.0)
    c = np.zeros((2, 2))
    assert lib.wbc_la_matmul_nt_lower(-1, 2, P(c), P(c), P(c)) == INVALID_SIZE
    assert lib.wbc_la_matmul_nt_lower(2, 2, None, P(c), P(c)) == NULL_INPUT
    a = arr(np.ones((2, 2)))
    assert lib.wbc_la_matmul_nt_lower(2, 2, P(a), P(c), P(a)) == ALIASED


def test_gemv_vs_numpy(lib):
    rng = np.random.default_rng(3)
    for m, n, _ in rand_sizes(rng, 60) + [(0, 5, 0), (5, 0, 0), (1, 1, 0)]:
        a = arr(rng.standard_normal((m, n)))
        x, xt = arr(rng.standard_normal(n)), arr(rng.standard_normal(m))
        y0, yt0 = arr(rng.standard_normal(m)), arr(rng.standard_normal(n))
        alpha, beta = 1.7, -0.3
        y = y0.copy()
        assert lib.wbc_la_gemv(N, m, n, alpha, P(a), P(x), beta, P(y)) == OK
        assert rel(y, alpha * a @ x + beta * y0) < 1e-13
        y = yt0.copy()
        assert lib.wbc_la_gemv(T, m, n, alpha, P(a), P(xt), beta, P(y)) == OK
        assert rel(y, alpha * a.T @ xt + beta * yt0) < 1e-13
        y = np.full(m, np.nan)
        assert lib.wbc_la_matvec(m, n, P(a), P(x), P(y)) == OK
        assert rel(y, a @ x) < 1e-13
        y = np.full(n, np.nan)
        assert lib.wbc_la_matvec_t(m, n, P(a), P(xt), P(y)) == OK
        assert rel(y, a.T @ xt) < 1e-13
        y = y0.copy()
        assert lib.wbc_la_matvec_acc(m, n, P(a), P(x), P(y)) == OK
        assert rel(y, y0 + a @ x) < 1e-13
        y = yt0.copy()
        assert lib.wbc_la_matvec_t_acc(m, n, P(a), P(xt), P(y)) == OK
        assert rel(y, yt0 + a.T @ xt) < 1e-13


def test_product_argument_checks(lib):
    a = arr(np.ones((3, 3)))
    b = arr(np.ones((3, 3)))
    c = arr(np.full((3, 3), 7.0))
    assert lib.wbc_la_gemm(2, N, 3, 3, 3, 1.0, P(a), P(b), 0.0, P(c)) == INVALID_ARGUMENT
    assert lib.wbc_la_gemm(N, N, -1, 3, 3, 1.0, P(a), P(b), 0.0, P(c)) == INVALID_SIZE
    assert lib.wbc_la_gemm(N, N, 3, 3, 5000, 1.0, P(a), P(b), 0.0, P(c)) == INVALID_SIZE
    assert lib.wbc_la_gemm(N, N, 3, 3, 3, 1.0, None, P(b), 0.0, P(c)) == NULL_INPUT
    assert lib.wbc_la_gemm(N, N, 3, 3, 3, 1.0, P(a), P(b), 0.0, None) == NULL_INPUT
    assert lib.wbc_la_matmul(3, 3, 3, P(a), P(b), P(a)) == ALIASED
    assert lib.wbc_la_matmul(3, 3, 3, P(a), P(b), P(b)) == ALIASED
    assert np.all(c == 7.0) and np.all(a == 1.0) and np.all(b == 1.0)
    x = arr(np.ones(3))
    assert lib.wbc_la_gemv(N, 3, 3, 1.0, P(a), P(x), 0.0, P(x)) == ALIASED
    assert lib.wbc_la_gemv(5, 3, 3, 1.0, P(a), P(x), 0.0, P(x)) == INVALID_ARGUMENT
    assert lib.wbc_la_matvec(3, 3, P(a), None, P(x)) == NULL_INPUT


# ---- Cholesky ------------------------------------------------------------------------------

def test_chol_vs_numpy(lib):
    rng = np.random.default_rng(5)
    for t in range(80):
        n = int(rng.integers(1, 41))
        cond = 10.0 ** rng.uniform(0, 10)
        a = spd(rng, n, cond) * 10.0 ** rng.uniform(-3, 3)
        f = a.copy()
        f[np.triu_indices(n, 1)] = np.nan  # only the lower triangle may be read
        assert lib.wbc_la_chol(n, P(f)) == OK, (n, cond)
        assert np.all(np.triu(f, 1) == 0.0) and np.all(np.diag(f) > 0)
        ref = np.linalg.cholesky(a)
        # backward error is the meaningful check for cond up to 1e10; forward vs numpy loosely
        assert np.max(np.abs(f @ f.T - a)) <= 1e-13 * np.max(np.abs(a)), (n, cond)
        assert np.max(np.abs(f - ref)) < 1e-14 * n * np.sqrt(cond) * np.max(np.abs(ref)), (n, cond)


def test_chol_diagonal_scaling(lib):
    """D A D with D spanning 1e-100..1e100 is as PD as A: the pivot test is per-column relative."""
    rng = np.random.default_rng(14)
    for n in (2, 10, 40):
        a = spd(rng, n, 1e3)
        d = 10.0 ** rng.uniform(-100, 100, n)
        b = arr(d[:, None] * a * d[None, :])
        f = b.copy()
        assert lib.wbc_la_chol(n, P(f)) == OK
        lref = np.linalg.cholesky(a)
        assert np.max(np.abs(f / d[:, None] - lref)) < 1e-12
        x = arr(rng.standard_normal((n, 1)) * d[:, None])
        y = x.copy()
        assert lib.wbc_la_chol_solve(n, 1, P(f), P(y)) == OK
        assert rel(d[:, None] * y, np.linalg.solve(a, x / d[:, None])) < 1e-10


def test_chol_not_pd(lib):
    rng = np.random.default_rng(6)
    cases = []
    for n in (2, 3, 8, 20, 40):
        for r in sorted({1, n // 2, n - 1}):
            if r < 1:
                continue
            b = dependent_rows(rng, n, n, r)
            cases.append(("rank %d/%d" % (r, n), arr(b @ b.T)))
        b = rng.standard_normal((n, n))
        d = b @ b.T
        d[:, 0] = d[:, 1]  # duplicated column / row: exactly singular
        d[0, :] = d[1, :]
        cases.append(("dup", arr(d)))
        ev = rng.uniform(0.5, 2.0, n)
        ev[n // 2] = -0.1
        q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        cases.append(("indefinite", arr((q * ev) @ q.T)))
        cases.append(("zero", np.zeros((n, n))))
    cases.append(("1x1 zero", np.zeros((1, 1))))
    cases.append(("1x1 negative", arr([[-1.0]])))
    for tag, a in cases:
        n = a.shape[0]
        f = a.copy()
        assert lib.wbc_la_chol(n, P(f)) == NOT_PD, tag
    # NaN / inf in the lower triangle: status, input untouched
    a = spd(rng, 5)
    a[3, 1] = np.nan
    f = a.copy()
    assert lib.wbc_la_chol(5, P(f)) == NONFINITE
    assert np.array_equal(f, a, equal_nan=True)
    a[3, 1] = np.inf
    assert lib.wbc_la_chol(5, P(a)) == NONFINITE
    assert lib.wbc_la_chol(-1, P(a)) == INVALID_SIZE
    assert lib.wbc_la_chol(3, None) == NULL_INPUT
    assert lib.wbc_la_chol(0, None) == OK


def test_chol_solve_and_inverse(lib):
    rng = np.random.default_rng(7)
    for t in range(60):
        n, k = int(rng.integers(1, 41)), int(rng.integers(1, 41))
        cond = 10.0 ** rng.uniform(0, 8)
        a = spd(rng, n, cond)
        L = a.copy()
        assert lib.wbc_la_chol(n, P(L)) == OK
        b = arr(rng.standard_normal((n, k)))
        x = b.copy()
        assert lib.wbc_la_chol_solve(n, k, P(L), P(x)) == OK
        assert rel(x, np.linalg.solve(a, b)) < 1e-15 * cond * n + 1e-13
        assert np.max(np.abs(a @ x - b)) < 1e-12 * max(1.0, np.max(np.abs(x)))
        ai = np.full((n, n), np.nan)
        assert lib.wbc_la_chol_inverse(n, P(L), P(ai)) == OK
        ref = np.linalg.inv(a)
        assert np.array_equal(ai, ai.T)
        assert rel(ai, ref) < 1e-15 * cond * n + 1e-13, (n, cond)
        inplace = L.copy()
        assert lib.wbc_la_chol_inverse(n, P(inplace), P(inplace)) == OK
        assert np.array_equal(inplace, ai)
    # zero diagonal in the factor: SINGULAR, B untouched
    L = arr(np.eye(4))
    L[2, 2] = 0.0
    b = arr(np.ones((4, 2)))
    assert lib.wbc_la_chol_solve(4, 2, P(L), P(b)) == SINGULAR and np.all(b == 1.0)
    out = arr(np.full((4, 4), 3.0))
    assert lib.wbc_la_chol_inverse(4, P(L), P(out)) == SINGULAR and np.all(out == 3.0)


def tree_mass_like(rng, sizes=(6, 4, 4, 4, 4, 6)):
    """SPD with a kinematic tree's zero pattern: a 6-dof root block, then chains hanging from it
    (entry (i, j) nonzero iff i, j are in the root or on the same chain)."""
    n = sum(sizes)
    owner = np.concatenate([np.full(s, b) for b, s in enumerate(sizes)])
    mask = (owner[:, None] == owner[None, :]) | (owner[:, None] == 0) | (owner[None, :] == 0)
    b = rng.standard_normal((n, n))
    a = b @ b.T * mask
    a += np.eye(n) * (np.max(np.sum(np.abs(a), axis=1)) + 1.0)  # diagonally dominant: SPD
    return arr(a)


def check_spd_inverse_rev(lib, a):
    """wbc_la_spd_inverse_rev(a) = numpy's inverse (only the lower triangle read), symmetric."""
    n = a.shape[0]
    cond = np.linalg.cond(a)
    x = a.copy()
    x[np.triu_indices(n, 1)] = np.nan  # only the lower triangle is read
    work = arr(np.full(n * n, np.nan))
    assert lib.wbc_la_spd_inverse_rev(n, P(x), P(work)) == OK
    assert np.array_equal(x, x.T)
    assert rel(x, np.linalg.inv(a)) < 1e-15 * cond * n + 1e-13, (n, cond)


def test_spd_inverse_rev(lib):
    rng = np.random.default_rng(11)
    cases = [spd(rng, int(rng.integers(1, 41)), 10.0 ** rng.uniform(0, 8)) for _ in range(40)]
    cases += [tree_mass_like(rng) for _ in range(10)]
    cases += [tree_mass_like(rng, (6, 3)), tree_mass_like(rng, (1,)), arr(np.diag([4.0, 0.5, 2.0]))]
    for a in cases:
        check_spd_inverse_rev(lib, a)
    # not positive definite, singular, NaN, sizes, aliasing
    w = arr(np.zeros(16))
    for bad in (np.array([[1.0, 2.0], [2.0, 1.0]]), np.zeros((2, 2)), np.array([[1.0, 1.0], [1.0, 1.0]])):
        assert lib.wbc_la_spd_inverse_rev(2, P(arr(bad)), P(w)) == NOT_PD
    nan = arr(np.eye(3))
    nan[2, 0] = np.nan
    keep = nan.copy()
    assert lib.wbc_la_spd_inverse_rev(3, P(nan), P(w)) == NONFINITE
    assert np.array_equal(np.isnan(nan), np.isnan(keep)) and np.array_equal(nan[~np.isnan(nan)], keep[~np.isnan(keep)])
    assert lib.wbc_la_spd_inverse_rev(0, None, None) == OK
    assert lib.wbc_la_spd_inverse_rev(-1, P(w), P(w)) == INVALID_SIZE
    assert lib.wbc_la_spd_inverse_rev(2, None, P(w)) == NULL_INPUT
    assert lib.wbc_la_spd_inverse_rev(2, P(w), P(w)) == ALIASED


def test_spd_inverse_rev_long_rows(lib):
    """Rows past the stack list of the factor (k > 64: the list kept in work) give the same inverse."""
    rng = np.random.default_rng(12)
    cases = [spd(rng, n, 1e4) for n in (64, 65, 66, 90)]
    cases += [tree_mass_like(rng, (6, 70, 3)), tree_mass_like(rng, (6, 30, 40))]
    for a in cases:
        check_spd_inverse_rev(lib, a)


def test_trsm(lib):
    rng = np.random.default_rng(8)
    for t in range(60):
        n, k = int(rng.integers(1, 41)), int(rng.integers(1, 41))
        L = np.tril(rng.standard_normal((n, n))) + np.diag(rng.uniform(1.0, 3.0, n) * rng.choice([-1, 1], n))
        Lg = arr(L + np.triu(np.full((n, n), np.nan), 1))  # upper triangle must not be read
        L = arr(L)
        b = arr(rng.standard_normal((n, k)))
        x = b.copy()
        assert lib.wbc_la_trsm_ln(n, k, P(Lg), P(x)) == OK
        assert rel(x, np.linalg.solve(L, b)) < 1e-15 * n * np.linalg.cond(L)
        assert rel(L @ x, b) < 1e-12 * max(1.0, np.max(np.abs(x)))
    L = arr(np.eye(3))
    b = arr(np.ones((3, 3)))
    for bad in (0.0, np.nan, np.inf):
        L[1, 1] = bad
        assert lib.wbc_la_trsm_ln(3, 3, P(L), P(b)) == SINGULAR
        assert lib.wbc_la_chol_solve(3, 3, P(L), P(b)) == SINGULAR
    assert np.all(b == 1.0)
    assert lib.wbc_la_trsm_ln(3, -2, P(L), P(b)) == INVALID_SIZE
    assert lib.wbc_la_trsm_ln(3, 0, P(L), None) == OK


# ---- LQ (the QR of A' by rows) ---------------------------------------------------------

def _qr(lib, a):
    """The QR of a (n x k) through wbc_la_lq of a' (k x n): compact form, tau, R = L', Q (n x n) built
    from the documented reflectors, and the null-space rows Q_2' of wbc_la_lq_null_rows."""
    n, k = a.shape
    f = arr(a.T)
    tau = np.full(k, np.nan)
    assert lib.wbc_la_lq(k, n, P(f), P(tau)) == OK
    r = np.tril(f[:, :k]).T
    q = np.eye(n)
    for j in reversed(range(k)):  # Q = H_0 H_1 ... H_(k-1)
        v = np.r_[np.zeros(j), 1.0, f[j, j + 1:]]
        q = q - tau[j] * np.outer(v, v @ q)
    p = np.full((n - k, n), np.nan)
    assert lib.wbc_la_lq_null_rows(k, n, P(f), P(tau), P(p)) == OK
    return f, tau, r, q, p


def _check_qr(lib, a, rng, tag):
    n, k = a.shape
    f, tau, r, q, p = _qr(lib, a)
    scale = max(1.0, np.max(np.abs(a)))
    assert np.all(np.diag(r) >= 0.0), tag
    assert np.max(np.abs(q.T @ q - np.eye(n))) < 1e-14 * (n + 4), tag
    rr = np.vstack([r, np.zeros((n - k, k))])
    assert np.max(np.abs(q @ rr - a)) < 1e-14 * (n + 4) * scale, tag
    # the null-space rows are Q_2' and annihilate a
    assert np.max(np.abs(p - q[:, k:].T), initial=0.0) < 1e-14 * (n + 4), tag
    assert np.max(np.abs(p @ a), initial=0.0) < 1e-14 * (n + 4) * scale, tag
    return r, q

def test_qr_vs_numpy(lib):
    rng = np.random.default_rng(9)
    for t in range(80):
        n = int(rng.integers(1, 41))
        k = int(rng.integers(1, n + 1))
        a = rng.standard_normal((n, k)) * 10.0 ** rng.uniform(-3, 3)
        r, q = _check_qr(lib, a, rng, (t, n, k))
        qn, rn = np.linalg.qr(a, mode="complete")
        rn = rn[:k]
        d = np.sign(np.diag(rn))
        d[d == 0] = 1.0
        assert rel(np.diag(r), np.abs(np.diag(rn))) < 1e-12
        # full column rank: R unique up to the row signs, Q's first k columns too
        assert rel(r, d[:, None] * rn) < 1e-10, (n, k)
        assert rel(q[:, :k], qn[:, :k] * d) < 1e-9, (n, k)


def test_qr_special_columns(lib):
    rng = np.random.default_rng(10)
    n, k = 7, 5
    cases = {}
    a = rng.standard_normal((n, k))
    a[:, 2] = 0.0
    cases["zero column"] = a
    a = rng.standard_normal((n, k))
    a[:, 3] = a[:, 1]
    cases["duplicated column"] = a
    cases["negative unit column"] = np.vstack([-np.eye(k) * 3.0, np.zeros((n - k, k))])
    cases["positive unit column"] = np.vstack([np.eye(k) * 2.0, np.zeros((n - k, k))])
    a = np.zeros((n, k))
    a[0, 0] = -1e-300
    a[3, 1] = 1e300
    cases["extreme scale"] = a
    cases["zero matrix"] = np.zeros((n, k))
    cases["square"] = rng.standard_normal((6, 6))
    cases["1x1 negative"] = np.array([[-4.0]])
    cases["column vector"] = rng.standard_normal((9, 1))
    cases["J_c' of a contact Jacobian 12x40"] = rng.standard_normal((12, 40)).T
    for tag, a in cases.items():
        r, q = _check_qr(lib, arr(a), rng, tag)
        if np.linalg.matrix_rank(a) == a.shape[1]:  # else R is not unique past the deficiency
            assert rel(np.diag(r), np.abs(np.diag(np.linalg.qr(a)[1]))) < 1e-12, tag
    r, _ = _check_qr(lib, cases["negative unit column"], rng, "neg")
    assert np.allclose(r, 3.0 * np.eye(k))


def test_qr_argument_checks(lib):
    a = arr(np.ones((4, 3)))
    tau = np.zeros(4)
    assert lib.wbc_la_lq(4, 3, P(a), P(tau)) == INVALID_SIZE  # more rows than columns
    assert lib.wbc_la_lq(3, 4, None, P(tau)) == NULL_INPUT
    a = arr(np.ones((3, 4)))
    a[1, 2] = np.nan
    keep = a.copy()
    assert lib.wbc_la_lq(3, 4, P(a), P(tau)) == NONFINITE
    assert np.array_equal(a, keep, equal_nan=True)
    assert lib.wbc_la_lq(0, 4, None, None) == OK
    q = np.zeros((4, 4))
    assert lib.wbc_la_lq_null_rows(0, 4, None, None, P(q)) == OK and np.array_equal(q, np.eye(4))
    a = arr(np.ones((3, 4)))
    assert lib.wbc_la_lq(3, 4, P(a), P(tau)) == OK
    assert lib.wbc_la_lq_null_rows(3, 4, P(a), P(tau), P(a)) == ALIASED
    assert lib.wbc_la_lq_null_rows(4, 3, P(a), P(tau), P(q)) == INVALID_SIZE


# ---- pseudo-inverses -----------------------------------------------------------------------

def _pinv(lib, a, lam, work=None):
    m, n = a.shape
    w = m * m
    work = np.full(max(w, 1), np.nan) if work is None else work
    out = np.full((n, m), np.nan)
    st = lib.wbc_la_pinv(m, n, P(arr(a)), lam, P(out), P(work), work.size)
    return st, out


def test_pinv_vs_numpy(lib):
    rng = np.random.default_rng(11)
    for t in range(60):
        n = int(rng.integers(1, 41))
        m = int(rng.integers(1, n + 1))
        a = arr(rng.standard_normal((m, n)))
        st, ap = _pinv(lib, a, 0.0)
        assert st == OK
        assert np.max(np.abs(a @ ap - np.eye(m))) < 1e-11, (m, n)
        assert rel(ap, np.linalg.pinv(a)) < 1e-9, (m, n)
        lam = float(10.0 ** rng.uniform(-3, 0))
        st, ap = _pinv(lib, a, lam)
        assert st == OK
        ref = a.T @ np.linalg.inv(a @ a.T + lam**2 * np.eye(m))
        assert rel(ap, ref) < 1e-10
        st, ap2 = _pinv(lib, a, -lam)  # only lambda^2 matters
        assert st == OK and np.array_equal(ap, ap2)


def test_pinv_rank_deficient_and_tall(lib):
    rng = np.random.default_rng(12)
    for m, n, r in ((3, 10, 2), (12, 40, 11), (6, 6, 5), (10, 4, 4), (1, 5, 0)):
        a = dependent_rows(rng, m, n, r)
        st, _ = _pinv(lib, a, 0.0)
        assert st == NOT_PD, (m, n, r)
        lam = 0.1
        st, ap = _pinv(lib, a, lam)
        assert st == OK
        ref = a.T @ np.linalg.inv(a @ a.T + lam**2 * np.eye(m))
        assert rel(ap, ref) < 1e-9
        # damped least squares equals the left form (A'A + l^2 I)^-1 A'
        assert rel(ap, np.linalg.solve(a.T @ a + lam**2 * np.eye(n), a.T)) < 1e-8
    a = arr(rng.standard_normal((3, 5)))
    st, out = _pinv(lib, a, 0.0, work=np.zeros(8))
    assert st == WORK_TOO_SMALL and np.all(np.isnan(out))
    bad = a.copy()
    bad[1, 2] = np.inf
    assert _pinv(lib, bad, 0.1)[0] == NONFINITE
    assert _pinv(lib, a, float("nan"))[0] == NONFINITE


def test_damped_inv(lib):
    rng = np.random.default_rng(13)
    for t in range(40):
        r = int(rng.integers(1, 41))
        rank = int(rng.integers(0, r + 1))
        b = dependent_rows(rng, r, r, rank)
        x = arr(b @ b.T)
        lam = float(10.0 ** rng.uniform(-2, 0.5))
        out = np.full((r, r), np.nan)
        assert lib.wbc_la_damped_inv(r, P(x), lam, P(out)) == OK
        ref = np.linalg.inv(x + lam**2 * np.eye(r))
        assert np.array_equal(out, out.T)
        assert rel(out, ref) < 1e-15 * r * np.linalg.cond(x + lam**2 * np.eye(r)), (r, rank, lam)
        inplace = x.copy()
        assert lib.wbc_la_damped_inv(r, P(inplace), lam, P(inplace)) == OK
        assert np.array_equal(inplace, out)
        if rank < r:
            assert lib.wbc_la_damped_inv(r, P(x.copy()), 0.0, P(out)) == NOT_PD
        else:
            assert lib.wbc_la_damped_inv(r, P(x.copy()), 0.0, P(out)) == OK
            assert rel(out, np.linalg.inv(x)) < 1e-6
    x = arr(np.eye(3))
    x[2, 0] = np.nan
    assert lib.wbc_la_damped_inv(3, P(x), 0.1, P(np.zeros((3, 3)))) == NONFINITE
    assert lib.wbc_la_damped_inv(3, P(arr(np.eye(3))), np.inf, P(np.zeros((3, 3)))) == NONFINITE


# ---- compilation: strict gcc / clang, Cortex-M7 cross build, no libc beyond libm -----------------

WARN = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wshadow", "-Wconversion"]
ARM = ["-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-mthumb"]


def _compile(cc, flags, tmp_path):
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} not installed")
    obj = tmp_path / f"{cc}.o"
    p = subprocess.run([cc, "-O2", *WARN, *flags, "-I", str(RUNTIME / "include"), "-c", str(SRC),
                        "-o", str(obj)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return obj


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_strict_host_compilers(cc, tmp_path):
    _compile(cc, ["-Wsign-conversion"], tmp_path)


@pytest.mark.slow
def test_cross_cortex_m7(tmp_path):
    obj = _compile("arm-none-eabi-gcc", ARM, tmp_path)
    nm = shutil.which("arm-none-eabi-nm")
    if nm:
        out = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=True).stdout
        undef = {line.split()[-1] for line in out.splitlines() if line.strip()}
        assert undef <= {"sqrt", "memset", "memcpy"}, undef  # no malloc, no stdio
        # no mutable static data (.data / .bss are empty)
        out = subprocess.run([shutil.which("arm-none-eabi-size") or "size", "-A", str(obj)],
                             capture_output=True, text=True).stdout
        for line in out.splitlines():
            parts = line.split()
            if parts and parts[0] in (".data", ".bss"):
                assert int(parts[1]) == 0, line


@pytest.mark.slow
def test_cross_aarch64(tmp_path):
    _compile("aarch64-linux-gnu-gcc", [], tmp_path)


# Memory-safety driver: every function on exact-size heap arrays (ASan catches any access one
# element outside), with UBSan on; values are checked against numpy above, here only that it runs.
_DRIVER = RUNTIME / "tests" / "linalg_asan_driver.c"


@pytest.mark.slow
def test_asan_ubsan_driver(tmp_path):
    if shutil.which("clang") is None:
        pytest.skip("clang not installed")
    drv = _DRIVER
    exe = tmp_path / "drv"
    p = subprocess.run(["clang", "-O1", "-g", "-std=c99", "-Wall", "-Wextra", "-Werror",
                        "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                        "-I", str(RUNTIME / "include"), str(drv), str(SRC), "-o", str(exe), "-lm"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    p = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60,
                       env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=1"})
    assert p.returncode == 0, p.stdout + p.stderr
