"""runtime_c QP solver (runtime_c/src/wbc_qp.c) cross-checked against Clarabel, plus its C-side checks.

Random QPs: strictly convex, n 1-60, m 0-200, cond(H) up to 1e7, equality / duplicated / one-sided /
free rows, active and inactive bounds, fixed variables, and Farkas-built infeasible problems.
Set WBC_QP_SEED to draw problems never seen before (default: fixed seed, reproducible).
"""
from __future__ import annotations

import ctypes
import os
import shutil
import subprocess

import numpy as np
import pytest

import qp_helpers as h
from conftest import REPO

N_CHUNKS = 12
PER_CHUNK = 90  # 1080 random problems in total


@pytest.fixture(scope="module")
def lib():
    subprocess.run(["make", "-s", "-C", str(h.RUNTIME)], check=True, capture_output=True)
    assert (h.RUNTIME / "build" / "libwbcrt.so").exists()
    assert (h.RUNTIME / "build" / "libwbcrt.a").exists()
    return h.load()


def _scale(x):
    return max(1.0, float(np.max(np.abs(x), initial=0.0)))


def _draw(rng):
    n = int(rng.integers(1, 61))
    m = int(rng.integers(0, 201))
    cond = 10.0 ** rng.uniform(0.0, 7.0)
    infeasible = rng.random() < 0.15
    return h.random_qp(rng, n, m, cond, infeasible=infeasible)


@pytest.mark.parametrize("chunk", range(N_CHUNKS))
@pytest.mark.slow
def test_random_vs_clarabel(lib, chunk):
    rng = np.random.default_rng([h.seed_base(), chunk])
    failures, n_feas, n_inf, n_oracle_fail = [], 0, 0, 0
    for t in range(PER_CHUNK):
        qp = _draw(rng)
        solver = h.Solver(lib, qp.n, qp.m)
        st, x, lam, res = solver.solve(qp)
        cstat, xc = h.clarabel_solve(qp)
        label = f"chunk {chunk} #{t} {qp.tag}"
        assert np.all(np.isfinite(x)), f"{label}: x has NaN/inf (status {st})"
        if not qp.feasible:
            n_inf += 1
            assert cstat == "PrimalInfeasible", f"{label}: generator bug, Clarabel says {cstat}"
            if st != h.INFEASIBLE:
                failures.append(f"{label}: infeasible QP returned {st}")
            continue
        n_feas += 1
        if st != h.OPTIMAL:
            failures.append(f"{label}: status {st} ({lib.wbc_qp_status_message(st).decode()})")
            continue
        # Feasible by construction. Clarabel is the oracle when it reaches "Solved"; when it does
        # not (it can stall at cond(H) ~ 1e7), the KKT conditions below remain the oracle.
        err = float(np.max(np.abs(x - xc), initial=0.0)) / _scale(xc) if cstat == "Solved" else 0.0
        n_oracle_fail += cstat != "Solved"
        stat, viol, sign, comp = h.kkt_residuals(qp, x, lam)
        if err > 1e-6:
            failures.append(f"{label}: |x - x_clarabel| / scale = {err:.2e}")
        if stat > 1e-9 or viol > 1e-8 or sign > 0 or comp > 1e-8:
            failures.append(f"{label}: KKT stat {stat:.1e} viol {viol:.1e} sign {sign:.1e} comp {comp:.1e}")
        # the flat ABI (warm from the same buffer) gives the same point
        st2, x2 = solver.solve_dense(qp)
        if st2 != h.OPTIMAL or np.max(np.abs(x2 - x), initial=0.0) > 1e-8 * _scale(x):
            failures.append(f"{label}: flat ABI warm re-solve status {st2}")
    assert n_feas > 0 and n_inf > 0
    assert n_oracle_fail <= 3, f"Clarabel failed on {n_oracle_fail} feasible QPs"
    assert not failures, "\n".join(failures[:20])


def _tick_sequence(rng, n=22, m=92, steps=300, drift=1e-2):
    """Slowly varying QPs (H, g, A, bounds all move) kept feasible around a moving x0."""
    H0 = h.random_spd(rng, n, 1e3)
    dH = h.random_spd(rng, n, 10.0)
    A0 = rng.standard_normal((m, n))
    dA = rng.standard_normal((m, n))
    g0 = 20.0 * rng.standard_normal(n)
    dg = rng.standard_normal(n)
    x0 = rng.uniform(-1.0, 1.0, n)
    slack_lo = rng.exponential(1.0, m)
    slack_hi = rng.exponential(1.0, m)
    for k in range(steps):
        s = np.sin(drift * k)
        H = H0 + s * 0.1 * dH
        A = A0 + s * 0.05 * dA
        g = g0 + 5.0 * s * dg
        ax = A @ (x0 + 0.1 * s)
        lbA, ubA = ax - slack_lo, ax + slack_hi
        lbA[:8] = ubA[:8] = ax[:8]  # 8 equality rows (contacts)
        lbA[8:20] = -np.inf         # one-sided rows
        lb, ub = -np.full(n, 2.0) + 0.1 * s, np.full(n, 2.0)
        yield h.QP(H, g, A, lbA, ubA, lb, ub, feasible=True, tag=f"tick {k}")


def test_warm_start_sequence(lib):
    rng = np.random.default_rng([h.seed_base(), 1000])
    warm = h.Solver(lib, 22, 92)
    cold = h.Solver(lib, 22, 92)
    cold_settings = h.Settings()
    lib.wbc_qp_default_settings(ctypes.byref(cold_settings))
    cold_settings.warm_start = 0
    it_warm = it_cold = n_warm = 0
    for qp in _tick_sequence(rng):
        st, x, lam, res = warm.solve(qp)
        stc, xc, _, resc = cold.solve(qp, cold_settings)
        assert st == h.OPTIMAL and stc == h.OPTIMAL, qp.tag
        assert np.max(np.abs(x - xc)) <= 1e-8 * _scale(xc), qp.tag
        it_warm += res.iterations
        it_cold += resc.iterations
        n_warm += res.warm_started
        assert resc.warm_started == 0
    _, xcl = h.clarabel_solve(qp)
    assert np.max(np.abs(x - xcl)) <= 1e-6 * _scale(xcl)
    assert n_warm >= 299
    assert it_warm < 0.3 * it_cold, (it_warm, it_cold)


def test_warm_records_let_problems_share_one_buffer(lib):
    """Two problem sequences in one shared buffer, each keeping its warm start in a record
    (wbc_qp_warm_save / load): every solve is the one of a buffer of its own, bit for bit — the same x,
    iterations and warm starts."""
    rng = np.random.default_rng([h.seed_base(), 1002])
    seqs = [list(_tick_sequence(rng))[:40], [h.random_qp(rng, 9, 14) for _ in range(40)]]
    own = [h.Solver(lib, s[0].n, s[0].m) for s in seqs]
    shared = h.Solver(lib, seqs[0][0].n, seqs[0][0].m)        # the larger of the two
    assert ctypes.sizeof(shared.work) >= lib.wbc_qp_work_size(9, 14)
    recs = [ctypes.create_string_buffer(lib.wbc_qp_warm_size(s[0].n)) for s in seqs]
    n_warm = 0
    for k in range(40):
        for i in (0, 1):
            qp = seqs[i][k]
            st, x, _, res = own[i].solve(qp)
            lib.wbc_qp_warm_load(shared.work, ctypes.sizeof(shared.work), recs[i], ctypes.sizeof(recs[i]))
            shared.n, shared.m = qp.n, qp.m
            st2, x2, _, res2 = shared.solve(qp)
            lib.wbc_qp_warm_save(shared.work, ctypes.sizeof(shared.work), recs[i], ctypes.sizeof(recs[i]))
            assert st2 == st and np.array_equal(x2, x), (i, k)
            assert (res2.iterations, res2.warm_started) == (res.iterations, res.warm_started), (i, k)
            n_warm += res2.warm_started
    assert n_warm >= 60


def test_warm_records_are_safe_on_any_bytes(lib):
    """A record of random bytes, a record too small for the stored set, a NULL or a tiny buffer: never a
    crash, and a solve after loading garbage is a cold solve's answer."""
    rng = np.random.default_rng([h.seed_base(), 1003])
    qp = next(_tick_sequence(rng))
    s = h.Solver(lib, qp.n, qp.m)
    cold_settings = h.Settings()
    lib.wbc_qp_default_settings(ctypes.byref(cold_settings))
    cold_settings.warm_start = 0
    _, x_cold, _, _ = s.solve(qp, cold_settings)
    rec_size = lib.wbc_qp_warm_size(qp.n)
    assert rec_size > 0 and lib.wbc_qp_warm_size(0) == 0
    for trial in range(50):
        rec = ctypes.create_string_buffer(rng.integers(0, 256, rec_size, dtype=np.uint8).tobytes(), rec_size)
        if trial % 2:   # a plausible header with garbage after it
            ctypes.memmove(rec, np.array([0x57424351, qp.n, qp.m, qp.n], dtype=np.uint32).tobytes(), 16)
        lib.wbc_qp_warm_load(s.work, ctypes.sizeof(s.work), rec, rec_size)
        st, x, _, _ = s.solve(qp)
        assert st == h.OPTIMAL and np.max(np.abs(x - x_cold)) <= 1e-8 * _scale(x_cold), trial
    small = ctypes.create_string_buffer(rec_size - 1)
    ctypes.memset(small, 0x5A, rec_size - 1)
    lib.wbc_qp_warm_save(s.work, ctypes.sizeof(s.work), small, rec_size - 1)
    assert small.raw[:24] == bytes(24)                                   # an empty record
    lib.wbc_qp_warm_save(s.work, ctypes.sizeof(s.work), None, rec_size)
    lib.wbc_qp_warm_load(None, 0, small, rec_size - 1)
    lib.wbc_qp_warm_save(s.work, 8, small, rec_size - 1)
    assert small.raw[:24] == bytes(24)


def test_warm_start_reset(lib):
    rng = np.random.default_rng([h.seed_base(), 1001])
    qp = next(_tick_sequence(rng))
    s = h.Solver(lib, qp.n, qp.m)
    assert s.solve(qp)[3].warm_started == 0
    st, x1, _, res = s.solve(qp)
    assert st == h.OPTIMAL and res.warm_started == 1 and res.iterations == 0
    s.reset()
    assert s.solve(qp)[3].warm_started == 0
    ctypes.memset(s.work, 0, ctypes.sizeof(s.work))  # zeroing is a reset too
    st, x2, _, res = s.solve(qp)
    assert res.warm_started == 0 and np.allclose(x1, x2, atol=1e-10)
    # a failed solve resets the warm start
    bad = h.QP(qp.H, qp.g * np.nan, qp.A, qp.lbA, qp.ubA, qp.lb, qp.ub)
    assert s.solve(bad)[0] == h.NONFINITE_INPUT
    assert s.solve(qp)[3].warm_started == 0
    # garbage in the buffer is not trusted
    rnd = np.random.default_rng(5).integers(0, 256, ctypes.sizeof(s.work), dtype=np.uint8)
    ctypes.memmove(s.work, rnd.tobytes(), ctypes.sizeof(s.work))
    st, x3, _, _ = s.solve(qp)
    assert st == h.OPTIMAL and np.allclose(x1, x3, atol=1e-10)


def test_small_cases(lib):
    # unconstrained, no bound arrays
    H = np.array([[4.0, 1.0], [1.0, 3.0]])
    g = np.array([1.0, 2.0])
    st, x, _, _ = h.Solver(lib, 2, 0).solve(h.QP(H, g))
    assert st == h.OPTIMAL and np.allclose(x, -np.linalg.solve(H, g), atol=1e-14)
    # n = 1 with a fixed variable
    st, x, lam, _ = h.Solver(lib, 1, 0).solve(h.QP(np.eye(1), np.ones(1), lb=np.array([0.5]), ub=np.array([0.5])))
    assert st == h.OPTIMAL and x[0] == pytest.approx(0.5) and lam[0] == pytest.approx(-1.5)
    # equality row, one-sided row, free row
    A = np.array([[1.0, 1.0], [1.0, -1.0], [3.0, 7.0]])
    qp = h.QP(np.eye(2), np.zeros(2), A, np.array([1.0, -np.inf, -np.inf]), np.array([1.0, -0.5, np.inf]))
    st, x, lam, _ = h.Solver(lib, 2, 3).solve(qp)
    assert st == h.OPTIMAL and np.allclose(x, [0.25, 0.75], atol=1e-14)
    # two contradicting bounds through rows -> infeasible, x finite
    A = np.array([[1.0, 0.0], [1.0, 0.0]])
    qp = h.QP(np.eye(2), np.zeros(2), A, np.array([1.0, -np.inf]), np.array([np.inf, 0.0]))
    st, x, _, _ = h.Solver(lib, 2, 2).solve(qp)
    assert st == h.INFEASIBLE and np.all(np.isfinite(x))
    # contradicting duplicated equalities
    A = np.array([[1.0, 2.0], [1.0, 2.0]])
    qp = h.QP(np.eye(2), np.zeros(2), A, np.array([1.0, 1.5]), np.array([1.0, 1.5]))
    assert h.Solver(lib, 2, 2).solve(qp)[0] == h.INFEASIBLE
    # consistent duplicated equalities
    qp = h.QP(np.eye(2), np.zeros(2), A, np.array([1.0, 1.0]), np.array([1.0, 1.0]))
    st, x, _, _ = h.Solver(lib, 2, 2).solve(qp)
    assert st == h.OPTIMAL and np.allclose(x, [0.2, 0.4], atol=1e-14)


def _base_qp(rng):
    qp = h.random_qp(rng, 6, 8, 10.0)
    qp.lb = -np.ones(6) * 3
    qp.ub = np.ones(6) * 3
    return qp


BAD_CASES = {
    "nan_H": (lambda q: q.H.__setitem__((1, 2), np.nan), h.NONFINITE_INPUT),
    "inf_H": (lambda q: q.H.__setitem__((0, 0), np.inf), h.NONFINITE_INPUT),
    "nan_g": (lambda q: q.g.__setitem__(3, np.nan), h.NONFINITE_INPUT),
    "inf_g": (lambda q: q.g.__setitem__(0, -np.inf), h.NONFINITE_INPUT),
    "nan_A": (lambda q: q.A.__setitem__((2, 1), np.nan), h.NONFINITE_INPUT),
    "inf_A": (lambda q: q.A.__setitem__((7, 5), np.inf), h.NONFINITE_INPUT),
    "nan_lbA": (lambda q: q.lbA.__setitem__(0, np.nan), h.NONFINITE_INPUT),
    "nan_ubA": (lambda q: q.ubA.__setitem__(4, np.nan), h.NONFINITE_INPUT),
    "nan_lb": (lambda q: q.lb.__setitem__(2, np.nan), h.NONFINITE_INPUT),
    "nan_ub": (lambda q: q.ub.__setitem__(5, np.nan), h.NONFINITE_INPUT),
    "lbA_gt_ubA": (lambda q: (q.lbA.__setitem__(1, 2.0), q.ubA.__setitem__(1, 1.0)), h.INCONSISTENT_BOUNDS),
    "lb_gt_ub": (lambda q: (q.lb.__setitem__(1, 2.0), q.ub.__setitem__(1, 1.0)), h.INCONSISTENT_BOUNDS),
    "lb_plus_inf": (lambda q: (q.lb.__setitem__(0, np.inf), q.ub.__setitem__(0, np.inf)), h.INCONSISTENT_BOUNDS),
    "ubA_minus_inf": (lambda q: (q.lbA.__setitem__(3, -np.inf), q.ubA.__setitem__(3, -np.inf)), h.INCONSISTENT_BOUNDS),
    "asymmetric_H": (lambda q: q.H.__setitem__((0, 1), q.H[0, 1] + 1e-3 * abs(q.H[0, 0])), h.NOT_SYMMETRIC),
    "indefinite_H": (lambda q: q.H.__setitem__((2, 2), -1.0), h.NOT_POSITIVE_DEFINITE),
    "singular_H": (lambda q: setattr(q, "H", np.outer(q.H[0], q.H[0])), h.NOT_POSITIVE_DEFINITE),
    "zero_H": (lambda q: q.H.__setitem__(slice(None), 0.0), h.NOT_POSITIVE_DEFINITE),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_input_refused(lib, case):
    rng = np.random.default_rng(7)
    qp = _base_qp(rng)
    qp.H, qp.g, qp.A = qp.H.copy(), qp.g.copy(), qp.A.copy()
    mutate, expected = BAD_CASES[case]
    mutate(qp)
    s = h.Solver(lib, qp.n, qp.m)
    st, x, lam, res = s.solve(qp)
    assert st == expected, lib.wbc_qp_status_message(st).decode()
    assert res.status == st
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(lam))
    st2, x2 = s.solve_dense(qp)
    assert st2 == expected and np.all(np.isfinite(x2))


def test_sizes_pointers_work(lib):
    dp = ctypes.POINTER(ctypes.c_double)
    H = np.eye(3)
    g = np.ones(3)
    x = np.full(3, np.nan)
    ws = lib.wbc_qp_work_size(3, 2)
    work = ctypes.create_string_buffer(ws)
    P = lambda a: a.ctypes.data_as(dp)  # noqa: E731
    for n, m in [(0, 0), (-1, 0), (3, -1)]:
        assert lib.wbc_qp_solve_dense(n, m, P(H), P(g), None, None, None, None, None, P(x), work, ws) == h.INVALID_SIZE
        assert lib.wbc_qp_work_size(n, m) == 0
    assert lib.wbc_qp_solve_dense(3, 2, P(H), P(g), None, None, None, None, None, P(x), work, ws) == h.NULL_INPUT
    assert lib.wbc_qp_solve_dense(3, 0, None, P(g), None, None, None, None, None, P(x), work, ws) == h.NULL_INPUT
    assert lib.wbc_qp_solve_dense(3, 0, P(H), P(g), None, None, None, None, None, None, work, ws) == h.NULL_INPUT
    assert lib.wbc_qp_solve_dense(3, 0, P(H), P(g), None, None, None, None, None, P(x), None, ws) == h.NULL_INPUT
    small = lib.wbc_qp_work_size(3, 0) - 1
    assert lib.wbc_qp_solve_dense(3, 0, P(H), P(g), None, None, None, None, None, P(x), work, small) == h.WORK_TOO_SMALL
    assert np.all(np.isfinite(x))
    assert lib.wbc_qp_solve_dense(3, 0, P(H), P(g), None, None, None, None, None, P(x), work, ws) == h.OPTIMAL
    assert np.allclose(x, -1.0)


def test_settings_and_iteration_limit(lib):
    rng = np.random.default_rng(11)
    qp = h.random_qp(rng, 30, 120, 1e3)
    qp.g = qp.g * 50
    s = h.Solver(lib, qp.n, qp.m)
    st = h.Settings()
    lib.wbc_qp_default_settings(ctypes.byref(st))
    st.max_iter = 2
    status, x, _, res = s.solve(qp, st)
    assert status == h.ITERATION_LIMIT and res.iterations == 2 and np.all(np.isfinite(x))
    for field, value in [("primal_tol", 0.0), ("dual_tol", -1.0), ("zero_tol", 2.0), ("max_iter", -5)]:
        bad = h.Settings()
        lib.wbc_qp_default_settings(ctypes.byref(bad))
        setattr(bad, field, value)
        assert s.solve(qp, bad)[0] == h.INVALID_SETTINGS, field


def test_status_messages(lib):
    msgs = {c: lib.wbc_qp_status_message(c).decode() for c in range(-11, 1)}
    assert len(set(msgs.values())) == len(msgs)
    assert msgs[0] == "optimal" and "infeasible" in msgs[-1]
    assert lib.wbc_qp_status_message(-1234).decode() == "unknown status"


# ---- C-side checks: strict compilers, cross-compilers, C driver, sanitizers, valgrind, fuzz ----

def _make(target, timeout=300, **env):
    import os
    e = dict(os.environ, **{k: str(v) for k, v in env.items()})
    p = subprocess.run(["make", "-C", str(h.RUNTIME), target], capture_output=True, text=True, timeout=timeout, env=e)
    assert p.returncode == 0, f"make {target} failed:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p.stdout + p.stderr


def _need(tool):
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} not installed (root Makefile installs it)")


@pytest.mark.slow
def test_clang_strict(lib):
    _need("clang")
    _make("clang")


@pytest.mark.slow
def test_cross_cortex_m7(lib):
    _need("arm-none-eabi-gcc")
    _make("cross")


def test_c_driver(lib):
    out = _make("ctest")
    assert "0 failures" in out


def test_c_driver_asan_ubsan(lib):
    _need("clang")
    out = _make("asan")
    assert "0 failures" in out


@pytest.mark.slow
def test_c_driver_valgrind(lib):
    _need("valgrind")
    out = _make("valgrind", timeout=600)
    assert "0 failures" in out


@pytest.mark.slow
def test_fuzz(lib):
    _need("clang")
    out = _make("fuzz", timeout=300, FUZZ_SECONDS=20)
    assert "Done" in out and "ERROR" not in out


def test_nearly_dependent_rows_are_not_skipped(lib):
    """Regression (towr_artificial, P-HQP, level 2 on the bump): the four forward friction rows are
    nearly dependent (singular values 14, 9.5, 7.5, 6e-5: level 1 fixed their sum). With the old pivot
    threshold the fourth was skipped as dependent, then violated by 4e-3 at the end: numerical error.
    It must enter the working set: optimal, Clarabel's point, KKT."""
    import os
    d = np.load(os.path.join(REPO, "tests", "data", "qp_nearly_dependent_friction.npz"))
    qp = h.QP(d["H"], d["g"], d["A"], d["lb"], d["ub"])
    st, x, lam, res = h.Solver(lib, qp.n, qp.m).solve(qp)
    assert st == h.OPTIMAL
    cstat, xc = h.clarabel_solve(qp)
    assert cstat == "Solved" and np.max(np.abs(x - xc)) / _scale(xc) < 1e-6
    stat, viol, sign, comp = h.kkt_residuals(qp, x, lam)
    assert stat < 1e-9 and viol < 1e-8 and sign <= 0 and comp < 1e-8


# ---- the OPTIMAL guarantee of wbc_qp.h: every row within WBC_QP_DEPENDENT_TOL_FACTOR primal_tol ----

def test_dependent_tol_factor_matches_header():
    import re
    text = (h.RUNTIME / "include" / "wbc_qp.h").read_text()
    m = re.search(r"#define WBC_QP_DEPENDENT_TOL_FACTOR\s+(?:WBC_R\()?([-+0-9.eE]+)", text)
    assert m and float(m.group(1)) == h.DEPENDENT_TOL_FACTOR


def _guarantee(qp, x, label):
    """Max row violation in units of primal_tol (1 + |bound|); fails beyond the documented factor."""
    r = h.row_violations(qp, x) / h.PRIMAL_TOL
    worst = float(np.max(r, initial=0.0))
    assert worst <= h.DEPENDENT_TOL_FACTOR, \
        f"{label}: OPTIMAL with row {int(np.argmax(r))} off by {worst:.4g} primal_tol (1 + |bound|)"
    return worst


def _no_worse_than_clarabel(qp, x, lam, label):
    """Where Clarabel solves it, the C objective is not above Clarabel's by more than what moving the
    active bounds by the documented tolerance (and by Clarabel's own violation) is worth to first
    order: sum_i |lambda_i| (F primal_tol + viol_clarabel_i) (1 + |b_i|)."""
    cstat, xc = h.clarabel_solve(qp)
    if cstat != "Solved":
        return False
    f = lambda z: 0.5 * z @ qp.H @ z + qp.g @ z
    n, m = qp.n, qp.m
    lo = np.concatenate([qp.lbA if m else np.zeros(0), np.full(n, -np.inf) if qp.lb is None else qp.lb])
    hi = np.concatenate([qp.ubA if m else np.zeros(0), np.full(n, np.inf) if qp.ub is None else qp.ub])
    b = np.abs(np.where(lam > 0, hi, np.where(lam < 0, lo, 0.0)))
    b = np.where(np.isfinite(b), b, 0.0)
    shift = (h.DEPENDENT_TOL_FACTOR * h.PRIMAL_TOL + h.row_violations(qp, xc)) * (1.0 + b)
    fc = f(xc)
    allowed = 1e-9 * (1.0 + abs(fc)) + float(np.sum(np.abs(lam) * shift))
    assert f(x) <= fc + allowed, f"{label}: objective {f(x)!r} above Clarabel's {fc!r} by more than {allowed:.3g}"
    return True


def test_optimal_guarantee_nearly_dependent_friction(lib):
    """The recorded friction QP and 120 variants (cost and bounds moved): every answer OPTIMAL within the
    documented bound, a KKT point, and no worse than Clarabel where Clarabel solves it (it often does
    not: cond(H) 1e6 with rows at singular value 6e-5)."""
    import os
    d = np.load(os.path.join(REPO, "tests", "data", "qp_nearly_dependent_friction.npz"))
    rng = np.random.default_rng([h.seed_base(), 77])
    qps = [h.QP(d["H"], d["g"], d["A"], d["lb"], d["ub"])] + [h.friction_variant(rng, d) for _ in range(120)]
    worst, n_ref = 0.0, 0
    for t, qp in enumerate(qps):
        st, x, lam, res = h.Solver(lib, qp.n, qp.m).solve(qp)
        assert st == h.OPTIMAL, f"variant {t}: status {st}"
        worst = max(worst, _guarantee(qp, x, f"variant {t}"))
        stat, viol, sign, comp = h.kkt_residuals(qp, x, lam)
        assert stat < 1e-8 and sign <= 0 and comp < 1e-8, f"variant {t}: KKT {stat, sign, comp}"
        n_ref += _no_worse_than_clarabel(qp, x, lam, f"variant {t}")
    assert n_ref >= 20
    print(f"friction variants: worst row {worst:.3g} primal_tol (1 + |bound|), {n_ref} checked against Clarabel")


@pytest.mark.parametrize("kind", ["dependent", "nearly_dependent"])
def test_optimal_guarantee_random_degenerate(lib, kind):
    """Random QPs with rows dependent on a few base rows (to rounding: eps <= 1e-11, skipped by the
    solver) or nearly so (eps 1e-9..1e-5): every OPTIMAL answer has every row within the documented
    WBC_QP_DEPENDENT_TOL_FACTOR primal_tol (1 + |bound|) and an objective no worse than Clarabel's.
    Dependent rows are always solved (OPTIMAL); nearly dependent ones are not always (a few percent
    come back INFEASIBLE, ITERATION_LIMIT or NUMERICAL_ERROR: a known limitation), never with a
    non-finite x. A warm re-solve of each OPTIMAL one keeps the guarantee."""
    eps = h.DEPENDENT_EPS if kind == "dependent" else h.NEARLY_DEPENDENT_EPS
    rng = np.random.default_rng([h.seed_base(), 300 + len(kind)])
    worst, beyond, n_opt, statuses = 0.0, 0, 0, {}
    for t in range(500):
        qp = h.nearly_dependent_qp(rng, eps)
        solver = h.Solver(lib, qp.n, qp.m)
        st, x, lam, res = solver.solve(qp)
        assert np.all(np.isfinite(x)), f"#{t} {qp.tag}: x not finite (status {st})"
        statuses[st] = statuses.get(st, 0) + 1
        if st != h.OPTIMAL:
            assert kind != "dependent", f"#{t} {qp.tag}: status {st} on a feasible problem"
            continue
        n_opt += 1
        w = _guarantee(qp, x, f"#{t} {qp.tag}")
        worst, beyond = max(worst, w), beyond + (w > 1.0)
        st2, x2, _, res2 = solver.solve(qp)
        if st2 == h.OPTIMAL:
            _guarantee(qp, x2, f"#{t} {qp.tag} warm")
        if t % 10 == 0:
            _no_worse_than_clarabel(qp, x, lam, f"#{t} {qp.tag}")
    assert n_opt >= 450
    print(f"{kind}: statuses {statuses}, worst row {worst:.3g} primal_tol (1 + |bound|), "
          f"{beyond} of {n_opt} beyond 1")


def test_optimal_guarantee_regular_random(lib):
    """The random QPs of test_random_vs_clarabel (another seed): the documented bound holds on every
    OPTIMAL answer there too."""
    rng = np.random.default_rng([h.seed_base(), 999])
    worst = 0.0
    for t in range(300):
        qp = _draw(rng)
        st, x, lam, res = h.Solver(lib, qp.n, qp.m).solve(qp)
        if st == h.OPTIMAL:
            worst = max(worst, _guarantee(qp, x, f"#{t} {qp.tag}"))
    print(f"regular: worst row {worst:.3g} primal_tol (1 + |bound|)")
