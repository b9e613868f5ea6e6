"""Helpers for the runtime_c QP tests: ctypes binding, random problem generators, Clarabel oracle.

The C solver solves  min 1/2 x'Hx + g'x  s.t.  lbA <= A x <= ubA,  lb <= x <= ub.
"""
from __future__ import annotations

import ctypes
import os
import pathlib
from dataclasses import dataclass, field

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "runtime_c"
LIB = RUNTIME / "build" / "libwbcrt.so"

# Status codes (mirror runtime_c/include/wbc_qp.h).
OPTIMAL = 0
INFEASIBLE = -1
ITERATION_LIMIT = -2
INVALID_SIZE = -3
NULL_INPUT = -4
NONFINITE_INPUT = -5
INCONSISTENT_BOUNDS = -6
NOT_SYMMETRIC = -7
NOT_POSITIVE_DEFINITE = -8
WORK_TOO_SMALL = -9
NUMERICAL_ERROR = -10
INVALID_SETTINGS = -11

_dp = ctypes.POINTER(ctypes.c_double)


class Settings(ctypes.Structure):
    _fields_ = [
        ("max_iter", ctypes.c_int),
        ("warm_start", ctypes.c_int),
        ("primal_tol", ctypes.c_double),
        ("dual_tol", ctypes.c_double),
        ("zero_tol", ctypes.c_double),
    ]


class Result(ctypes.Structure):
    _fields_ = [
        ("status", ctypes.c_int),
        ("iterations", ctypes.c_int),
        ("n_active", ctypes.c_int),
        ("warm_started", ctypes.c_int),
        ("objective", ctypes.c_double),
    ]


class Problem(ctypes.Structure):
    _fields_ = [
        ("n", ctypes.c_int),
        ("m", ctypes.c_int),
        ("H", _dp),
        ("g", _dp),
        ("A", _dp),
        ("lbA", _dp),
        ("ubA", _dp),
        ("lb", _dp),
        ("ub", _dp),
    ]


def load(path: pathlib.Path | str = LIB) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    lib.wbc_qp_work_size.argtypes = [ctypes.c_int, ctypes.c_int]
    lib.wbc_qp_work_size.restype = ctypes.c_size_t
    lib.wbc_qp_solve_dense.argtypes = [ctypes.c_int, ctypes.c_int] + [_dp] * 8 + [ctypes.c_void_p, ctypes.c_size_t]
    lib.wbc_qp_solve_dense.restype = ctypes.c_int
    lib.wbc_qp_status_message.argtypes = [ctypes.c_int]
    lib.wbc_qp_status_message.restype = ctypes.c_char_p
    lib.wbc_qp_reset.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
    lib.wbc_qp_reset.restype = None
    lib.wbc_qp_warm_size.argtypes = [ctypes.c_int]
    lib.wbc_qp_warm_size.restype = ctypes.c_size_t
    for fn in (lib.wbc_qp_warm_save, lib.wbc_qp_warm_load):
        fn.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t]
        fn.restype = None
    lib.wbc_qp_default_settings.argtypes = [ctypes.POINTER(Settings)]
    lib.wbc_qp_default_settings.restype = None
    lib.wbc_qp_solve.argtypes = [ctypes.POINTER(Problem), ctypes.POINTER(Settings), _dp, _dp,
                                 ctypes.c_void_p, ctypes.c_size_t, ctypes.POINTER(Result)]
    lib.wbc_qp_solve.restype = ctypes.c_int
    return lib


def _ptr(a):
    if a is None:
        return None
    return a.ctypes.data_as(_dp)


@dataclass
class QP:
    H: np.ndarray
    g: np.ndarray
    A: np.ndarray | None = None
    lbA: np.ndarray | None = None
    ubA: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    feasible: bool | None = None  # known by construction, None if unknown
    tag: str = ""

    @property
    def n(self) -> int:
        return self.H.shape[0]

    @property
    def m(self) -> int:
        return 0 if self.A is None else self.A.shape[0]


def _c(a):
    if a is None:
        return None
    return np.ascontiguousarray(a, dtype=np.float64)


@dataclass
class Solver:
    """One work buffer (so warm starts carry between calls with the same n, m)."""
    lib: ctypes.CDLL
    n: int
    m: int
    work: ctypes.Array = field(init=False)

    def __post_init__(self):
        size = self.lib.wbc_qp_work_size(self.n, self.m)
        assert size > 0
        self.work = ctypes.create_string_buffer(size)

    def solve(self, qp: QP, settings: Settings | None = None):
        """Returns (status, x, lambda, result) via the struct API."""
        assert qp.n == self.n and qp.m == self.m
        H, g, A, lbA, ubA, lb, ub = (_c(qp.H), _c(qp.g), _c(qp.A), _c(qp.lbA), _c(qp.ubA),
                                     _c(qp.lb), _c(qp.ub))
        prob = Problem(self.n, self.m, _ptr(H), _ptr(g), _ptr(A), _ptr(lbA), _ptr(ubA), _ptr(lb), _ptr(ub))
        x = np.full(self.n, np.nan)
        lam = np.full(self.m + self.n, np.nan)
        res = Result()
        st = self.lib.wbc_qp_solve(ctypes.byref(prob), None if settings is None else ctypes.byref(settings),
                                   _ptr(x), _ptr(lam), self.work, ctypes.sizeof(self.work), ctypes.byref(res))
        return st, x, lam, res

    def solve_dense(self, qp: QP):
        H, g, A, lbA, ubA, lb, ub = (_c(qp.H), _c(qp.g), _c(qp.A), _c(qp.lbA), _c(qp.ubA),
                                     _c(qp.lb), _c(qp.ub))
        x = np.full(self.n, np.nan)
        st = self.lib.wbc_qp_solve_dense(self.n, self.m, _ptr(H), _ptr(g), _ptr(A), _ptr(lbA), _ptr(ubA),
                                         _ptr(lb), _ptr(ub), _ptr(x), self.work, ctypes.sizeof(self.work))
        return st, x

    def reset(self):
        self.lib.wbc_qp_reset(self.work, ctypes.sizeof(self.work))


# ---------------------------------------------------------------------------------------------
# Random problems

def random_spd(rng: np.random.Generator, n: int, cond: float) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    eig = np.logspace(0.0, np.log10(cond), n) if n > 1 else np.ones(1)
    rng.shuffle(eig)
    H = (Q * eig) @ Q.T
    H = 0.5 * (H + H.T)
    return H * 10.0 ** rng.uniform(-1, 1)


def random_qp(rng: np.random.Generator, n: int, m: int, cond: float = 10.0, infeasible: bool = False) -> QP:
    """Feasible by construction (x0 satisfies all rows) unless infeasible=True (Farkas certificate)."""
    H = random_spd(rng, n, cond)
    x0 = rng.standard_normal(n)
    g = rng.standard_normal(n) * 10.0 ** rng.uniform(-1, 1.5)
    A = rng.standard_normal((m, n)) if m > 0 else np.zeros((0, n))
    # sparse-ish rows now and then
    if m > 0 and rng.random() < 0.3:
        A *= rng.random((m, n)) < 0.4
    ax0 = A @ x0
    lbA = ax0 - rng.exponential(1.0, m) * (rng.random(m) < 0.8)
    ubA = ax0 + rng.exponential(1.0, m) * (rng.random(m) < 0.8)
    kind = rng.random(m)
    lbA[kind < 0.15] = -np.inf                      # one-sided (upper)
    ubA[(kind >= 0.15) & (kind < 0.3)] = np.inf      # one-sided (lower)
    free = (kind >= 0.3) & (kind < 0.33)
    lbA[free], ubA[free] = -np.inf, np.inf           # free rows
    # equality rows: at most n // 3 of them so the problem keeps freedom
    n_eq = min(m, int(rng.integers(0, max(1, n // 3) + 1))) if rng.random() < 0.5 else 0
    eq = rng.choice(m, size=n_eq, replace=False) if n_eq else np.array([], dtype=int)
    lbA[eq] = ubA[eq] = ax0[eq]
    # duplicated rows (same or looser bounds, sometimes scaled)
    if m > 2 and rng.random() < 0.4:
        for _ in range(int(rng.integers(1, 4))):
            i, j = rng.choice(m, size=2, replace=False)
            A[j] = A[i]
            lbA[j], ubA[j] = lbA[i], ubA[i]
            if rng.random() < 0.5 and j not in eq:
                lbA[j] -= rng.exponential(0.1)
    # variable bounds
    lb = ub = None
    r = rng.random()
    if r < 0.7:
        lb = x0 - rng.exponential(1.0, n)
        ub = x0 + rng.exponential(1.0, n)
        fixed = rng.random(n) < 0.05
        lb[fixed] = ub[fixed] = x0[fixed]
        lb[rng.random(n) < 0.2] = -np.inf
        ub[rng.random(n) < 0.2] = np.inf
    elif r < 0.85:
        lb = x0 - rng.exponential(1.0, n)
    qp = QP(H, g, A if m > 0 else None, lbA if m > 0 else None, ubA if m > 0 else None, lb, ub,
            feasible=True, tag=f"n={n} m={m} cond={cond:.1e}")
    if infeasible:
        qp = make_infeasible(rng, qp)
    return qp


def make_infeasible(rng: np.random.Generator, qp: QP) -> QP:
    """Append one row contradicting a positive combination of existing rows / bounds."""
    n = qp.n
    rows, los = [], []
    A = qp.A if qp.A is not None else np.zeros((0, n))
    lbA = qp.lbA if qp.lbA is not None else np.zeros(0)
    ubA = qp.ubA if qp.ubA is not None else np.zeros(0)
    # candidate lower-bounded constraints  a'x >= l  (rows with finite lower; -row with finite upper)
    for i in range(A.shape[0]):
        if np.isfinite(lbA[i]):
            rows.append(A[i]); los.append(lbA[i])
        if np.isfinite(ubA[i]):
            rows.append(-A[i]); los.append(-ubA[i])
    if qp.lb is not None:
        for j in range(n):
            if np.isfinite(qp.lb[j]):
                e = np.zeros(n); e[j] = 1.0
                rows.append(e); los.append(qp.lb[j])
    if qp.ub is not None:
        for j in range(n):
            if np.isfinite(qp.ub[j]):
                e = np.zeros(n); e[j] = -1.0
                rows.append(e); los.append(-qp.ub[j])
    if not rows:
        # no constraints at all: add two contradicting rows
        a = rng.standard_normal(n)
        newA = np.vstack([A, a, a])
        newl = np.concatenate([lbA, [1.0, -np.inf]])
        newu = np.concatenate([ubA, [np.inf, 0.0]])
    else:
        k = int(rng.integers(1, min(len(rows), 4) + 1))
        idx = rng.choice(len(rows), size=k, replace=False)
        c = rng.uniform(0.2, 2.0, k)
        a = sum(ci * rows[i] for ci, i in zip(c, idx))
        l = sum(ci * los[i] for ci, i in zip(c, idx))
        gap = rng.exponential(1.0) + 1e-3 * (1 + abs(l))
        # sum c_i r_i'x >= l  contradicts  a'x <= l - gap
        newA = np.vstack([A, a])
        newl = np.concatenate([lbA, [-np.inf if rng.random() < 0.5 else l - gap - 10.0]])
        newu = np.concatenate([ubA, [l - gap]])
    perm = rng.permutation(newA.shape[0])
    return QP(qp.H, qp.g, newA[perm], newl[perm], newu[perm], qp.lb, qp.ub, feasible=False,
              tag=qp.tag + " infeasible")


# ---------------------------------------------------------------------------------------------
# Clarabel oracle

def clarabel_solve(qp: QP, tols=(1e-13, 1e-12, 1e-11, 1e-10)):
    """Returns (status_string, x) from Clarabel at the tightest tolerance it reaches ("Solved")."""
    if isinstance(tols, float):
        tols = (tols,)
    for tol in tols:
        status, x = _clarabel_once(qp, tol)
        if status in ("Solved", "PrimalInfeasible"):
            break
    return status, x


def _clarabel_once(qp: QP, tol: float):
    import clarabel
    from scipy import sparse  # clarabel depends on scipy

    n = qp.n
    rows_eq, b_eq, rows_le, b_le = [], [], [], []

    def add(a, lo, hi):
        if lo == hi:
            rows_eq.append(a); b_eq.append(lo)
            return
        if np.isfinite(hi):
            rows_le.append(a); b_le.append(hi)
        if np.isfinite(lo):
            rows_le.append(-a); b_le.append(-lo)

    for i in range(qp.m):
        add(qp.A[i], qp.lbA[i], qp.ubA[i])
    for j in range(n):
        lo = -np.inf if qp.lb is None else qp.lb[j]
        hi = np.inf if qp.ub is None else qp.ub[j]
        if np.isfinite(lo) or np.isfinite(hi):
            e = np.zeros(n); e[j] = 1.0
            add(e, lo, hi)
    Arows = rows_eq + rows_le
    cones = []
    if rows_eq:
        cones.append(clarabel.ZeroConeT(len(rows_eq)))
    if rows_le:
        cones.append(clarabel.NonnegativeConeT(len(rows_le)))
    if Arows:
        Amat = sparse.csc_matrix(np.array(Arows))
        b = np.array(b_eq + b_le, dtype=float)
    else:
        Amat = sparse.csc_matrix((0, n))
        b = np.zeros(0)
    P = sparse.csc_matrix(np.triu(qp.H))
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = tol
    s.tol_gap_rel = tol
    s.tol_feas = tol
    s.tol_ktratio = 1e-9
    s.max_iter = 400
    solver = clarabel.DefaultSolver(P, np.asarray(qp.g, float), Amat, b, cones, s)
    sol = solver.solve()
    return str(sol.status), np.array(sol.x)


def kkt_residuals(qp: QP, x: np.ndarray, lam: np.ndarray):
    """(stationarity, primal violation, dual-sign violation, complementarity), all scaled."""
    n, m = qp.n, qp.m
    A = qp.A if m else np.zeros((0, n))
    lbA = qp.lbA if m else np.zeros(0)
    ubA = qp.ubA if m else np.zeros(0)
    lb = np.full(n, -np.inf) if qp.lb is None else qp.lb
    ub = np.full(n, np.inf) if qp.ub is None else qp.ub
    yA, yb = lam[:m], lam[m:]
    grad = qp.H @ x + qp.g
    stat = np.max(np.abs(grad + A.T @ yA + yb)) / (1 + np.max(np.abs(qp.g)) + np.max(np.abs(qp.H @ x)))
    ax = A @ x
    lo = np.concatenate([lbA, lb])
    hi = np.concatenate([ubA, ub])
    val = np.concatenate([ax, x])
    with np.errstate(invalid="ignore"):
        viol = np.maximum(np.nan_to_num(val - hi, nan=0.0, neginf=0.0), np.nan_to_num(lo - val, nan=0.0, neginf=0.0))
        viol = np.max(viol / (1 + np.abs(np.where(np.isfinite(hi), hi, 0)) + np.abs(np.where(np.isfinite(lo), lo, 0))),
                      initial=0.0)
    y = lam
    # y > 0 only where upper active, y < 0 only where lower active
    sign = 0.0
    comp = 0.0
    ys = np.max(np.abs(y), initial=0.0) + 1.0
    for i in range(m + n):
        if y[i] > 0:
            if not np.isfinite(hi[i]):
                sign = max(sign, y[i] / ys)
            else:
                comp = max(comp, abs(y[i] * (hi[i] - val[i])) / ys / (1 + abs(hi[i])))
        elif y[i] < 0:
            if not np.isfinite(lo[i]):
                sign = max(sign, -y[i] / ys)
            else:
                comp = max(comp, abs(y[i] * (val[i] - lo[i])) / ys / (1 + abs(lo[i])))
    return stat, viol, sign, comp


def seed_base() -> int:
    """Fixed by default (reproducible); set WBC_QP_SEED to draw QPs never seen before."""
    return int(os.environ.get("WBC_QP_SEED", "20240611"))


# ---------------------------------------------------------------------------------------------
# The OPTIMAL guarantee of wbc_qp.h (mirror of WBC_QP_DEPENDENT_TOL_FACTOR) and degenerate problems

DEPENDENT_TOL_FACTOR = 1e3
PRIMAL_TOL = 1e-9  # wbc_qp_default_settings


def row_violations(qp: QP, x: np.ndarray) -> np.ndarray:
    """Violation of every row (m general, then n simple bounds) relative to 1 + |bound|, less the
    rounding by which numpy's a_i'x may differ from the solver's (n eps sum_j |a_ij x_j|)."""
    n, m = qp.n, qp.m
    A = qp.A if m else np.zeros((0, n))
    lo = np.concatenate([qp.lbA if m else np.zeros(0), np.full(n, -np.inf) if qp.lb is None else qp.lb])
    hi = np.concatenate([qp.ubA if m else np.zeros(0), np.full(n, np.inf) if qp.ub is None else qp.ub])
    val = np.concatenate([A @ x, x])
    slack = n * np.finfo(float).eps * np.concatenate([np.abs(A) @ np.abs(x), np.abs(x)])
    with np.errstate(invalid="ignore"):
        up = np.where(np.isfinite(hi), (val - hi - slack) / (1.0 + np.abs(hi)), -np.inf)
        down = np.where(np.isfinite(lo), (lo - val - slack) / (1.0 + np.abs(lo)), -np.inf)
    return np.maximum(np.maximum(up, down), 0.0)


DEPENDENT_EPS = (0.0, 1e-13, 1e-11)      # dependent to rounding: skipped rows
NEARLY_DEPENDENT_EPS = (1e-9, 1e-7, 1e-5)  # independent, barely


def nearly_dependent_qp(rng: np.random.Generator, eps_choices=DEPENDENT_EPS + NEARLY_DEPENDENT_EPS) -> QP:
    """Rows that are positive combinations of a few base rows plus eps noise (eps drawn from
    eps_choices), scaled by 1e-3..1e3, with bounds that make them (nearly) active where the base rows
    are, and a cost pulling x against them: the rows the working set meets as dependent (skipped) or
    nearly so. Feasible at x0 by construction."""
    n = int(rng.integers(2, 31))
    m0 = int(rng.integers(1, n + 1))
    H = random_spd(rng, n, 10.0 ** rng.uniform(0.0, 6.0))
    A0 = rng.standard_normal((m0, n))
    x0 = rng.standard_normal(n)
    eq0 = rng.random(m0) < (0.3 if rng.random() < 0.3 else 0.0)
    rows, lo, hi = list(A0), list(np.where(eq0, A0 @ x0, -np.inf)), list(A0 @ x0)
    for _ in range(int(rng.integers(1, 2 * n + 2))):
        k = int(rng.integers(1, min(m0, 4) + 1))
        idx = rng.choice(m0, size=k, replace=False)
        c = rng.uniform(0.1, 3.0, k)
        eps = eps_choices[int(rng.integers(len(eps_choices)))]
        a = c @ A0[idx] + eps * rng.standard_normal(n)
        s = 10.0 ** rng.uniform(-3.0, 3.0)
        loose = s * eps * abs(rng.standard_normal()) if rng.random() < 0.5 else 0.0
        rows.append(s * a)
        hi.append(s * (a @ x0) + loose)
        lo.append(-np.inf if rng.random() < 0.8 else s * (a @ x0) - 1.0)
    A, lo, hi = np.array(rows), np.array(lo), np.array(hi)
    perm = rng.permutation(len(A))
    lb = ub = None
    if rng.random() < 0.3:
        lb = x0 - rng.exponential(1.0, n)
        ub = x0 + rng.exponential(1.0, n)
    g = -H @ (x0 + 10.0 ** rng.uniform(-1.0, 2.0) * rng.standard_normal(n))
    return QP(H, g, A[perm], lo[perm], hi[perm], lb, ub, feasible=True,
              tag=f"nearly dependent n={n} m={len(A)} eps {min(eps_choices):.0e}..{max(eps_choices):.0e}")


def friction_variant(rng: np.random.Generator, d) -> QP:
    """tests/data/qp_nearly_dependent_friction.npz with its cost and bounds moved a little (the same
    nearly dependent friction rows, other active sets)."""
    H, g, A, lo, hi = d["H"], d["g"], d["A"], d["lb"], d["ub"]
    g = g * (1.0 + 0.2 * rng.standard_normal(g.shape)) + 0.05 * np.max(np.abs(g)) * rng.standard_normal(g.shape)
    shift = 1e-3 * rng.standard_normal(len(lo)) * (1.0 + np.abs(np.where(np.isfinite(lo), lo, 0.0)))
    lo = np.where(np.isfinite(lo), lo - np.abs(shift), lo)
    hi = np.where(np.isfinite(hi), hi + np.abs(shift), hi)
    return QP(H, g, A, lo, hi, feasible=True, tag="friction variant")
