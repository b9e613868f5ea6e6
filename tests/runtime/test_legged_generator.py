"""The legged motion generator of thesis §5.3 (runtime_c/src/wbc_legged.c, wbc_legged_ref.c,
wbc_gait.c) against its NumPy oracle (sim_harness/legged_generator.py) and against independent
properties: quadrature and finite differences of the references, the conditions of Table 5.2, the
transitions of Algorithm 2 on scripted contact sequences, and the residuals of the original
equations — the mass distribution (5.31), the momentum decomposition (5.39a), (5.54a), the dynamics
decomposition (5.40), (5.42a), (5.55a), and the leg relationships (5.68)–(5.70) — on random robots
whose inertias are built by (5.57).
"""
import ctypes
import pathlib
import subprocess

import numpy as np
import pytest
from scipy.integrate import quad

from sim_harness import legged_generator as G

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUNTIME = ROOT / "runtime_c"
LIB = RUNTIME / "build" / "libwbcrt.so"

OK, NULL_INPUT, INVALID_ARGUMENT, NONFINITE_INPUT, SINGULAR = 0, -1, -2, -3, -4

D = ctypes.c_double
D3, D9 = D * 3, D * 9
_dp = ctypes.POINTER(D)


class Profile(ctypes.Structure):
    _fields_ = [("dim", ctypes.c_int), ("n_segments", ctypes.c_int), ("t0", D), ("duration", _dp),
                ("velocity", _dp), ("v0", _dp), ("p0", _dp)]


class Bump(ctypes.Structure):
    _fields_ = [("H", D), ("H_Gb", D), ("h_start", D), ("T_sw", D)]


class GaitParams(ctypes.Structure):
    _fields_ = [("T_b", D), ("T_sw", D), ("sigma", D), ("H", D), ("H_Gb", D)]


class GaitState(ctypes.Structure):
    _fields_ = [("step", ctypes.c_int), ("t_o", D), ("h_start", D), ("s_control", ctypes.c_int * 4)]


class GaitOutput(ctypes.Structure):
    _fields_ = [("s_control", ctypes.c_int * 4), ("n_level", ctypes.c_int), ("mode", ctypes.c_int),
                ("step", ctypes.c_int), ("switched", ctypes.c_int), ("t_o", D), ("phase", D), ("h_start", D)]


class Leg(ctypes.Structure):
    _fields_ = [("p", D3), ("pd", D3), ("pdd", D3), ("Ibar", D9), ("L", D9), ("Q", D3)]


class Input(ctypes.Structure):
    _fields_ = [("m", D), ("m_G", D), ("R_bG", D9), ("p_G", D3), ("Ibar_G", D9), ("omega_b", D3),
                ("domega_b", D3), ("omega_G", D3), ("e", D3), ("p_Gb", D3), ("dp_Gb", D3), ("ddp_Gb", D3),
                ("leg", Leg * 4), ("m_b_c_b", D3)]


COMP_FIELDS = ["Pi1", "Pi2", "Pi3", "s", "w", "Xi1", "Xi2", "sum_p", "sum_v", "sum_a"]


class Composite(ctypes.Structure):
    _fields_ = [(name, D3) for name in COMP_FIELDS]


class TrotParams(ctypes.Structure):
    _fields_ = [("xi", D), ("r_sw", D * 2), ("B", D3 * 4), ("walk_in_trot", ctypes.c_int)]


class SwingOutput(ctypes.Structure):
    _fields_ = [("mode", ctypes.c_int), ("swing", ctypes.c_int * 2), ("p_sw", D3 * 2), ("v_sw", D3 * 2),
                ("a_sw", D3 * 2), ("omega_G", D3), ("domega_G", D3), ("comp", Composite)]


@pytest.fixture(scope="module")
def lib():
    subprocess.run(["make", "-s", "-C", str(RUNTIME)], check=True, capture_output=True)
    cdll = ctypes.CDLL(str(LIB))
    cdll.wbc_legged_profile_eval.argtypes = [ctypes.POINTER(Profile), D, _dp, _dp, _dp]
    cdll.wbc_legged_bump_eval.argtypes = [ctypes.POINTER(Bump), D, _dp]
    cdll.wbc_legged_bump_points.argtypes = [ctypes.POINTER(Bump), _dp, _dp]
    cdll.wbc_gait_init.argtypes = [ctypes.POINTER(GaitParams), ctypes.POINTER(GaitState)]
    cdll.wbc_gait_tick.argtypes = [ctypes.POINTER(GaitParams), ctypes.POINTER(GaitState), D,
                                   ctypes.POINTER(ctypes.c_int), ctypes.POINTER(GaitOutput)]
    cdll.wbc_legged_composite_terms.argtypes = [ctypes.POINTER(Input), ctypes.POINTER(ctypes.c_int),
                                                ctypes.POINTER(Composite)]
    cdll.wbc_legged_swing.argtypes = [ctypes.POINTER(Input), ctypes.POINTER(TrotParams),
                                      ctypes.POINTER(ctypes.c_int), ctypes.POINTER(SwingOutput)]
    cdll.wbc_legged_hip_offset.argtypes = [ctypes.c_int, D, D, D, _dp]
    cdll.wbc_legged_status_message.restype = ctypes.c_char_p
    return cdll


def arr(x):
    return np.ascontiguousarray(np.asarray(x, dtype=float).ravel())


def ptr(a):
    return a.ctypes.data_as(_dp)


def ints(x):
    return (ctypes.c_int * 4)(*[int(v) for v in x])


def close(a, b, tol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b), initial=0.0) <= tol * (1.0 + np.max(np.abs(b), initial=0.0))


# ---- (5.45)–(5.46) base reference ----------------------------------------------------------------------

class CProfile:
    def __init__(self, lib, prof):
        self.lib, self.prof = lib, prof
        dim = len(prof.p0)
        self._keep = [arr(prof.durations), arr(prof.targets), arr(prof.v0), arr(prof.p0)]
        self.s = Profile(dim, len(prof.durations), prof.t0, *[ptr(a) for a in self._keep])
        self.dim = dim

    def eval(self, t):
        p, v, a = np.zeros(self.dim), np.zeros(self.dim), np.zeros(self.dim)
        st = self.lib.wbc_legged_profile_eval(ctypes.byref(self.s), t, ptr(p), ptr(v), ptr(a))
        assert st == OK
        return p, v, a


def random_profile(rng, dim=3, nseg=None):
    nseg = nseg or int(rng.integers(1, 6))
    return G.BaseProfile(t0=float(rng.uniform(-1, 1)), p0=rng.normal(size=dim), v0=rng.normal(size=dim),
                         durations=list(rng.uniform(0.2, 2.0, size=nseg)),
                         targets=[rng.normal(size=dim) for _ in range(nseg)])


def test_profile_c_equals_oracle(lib):
    rng = np.random.default_rng(0)
    for _ in range(30):
        prof = random_profile(rng, dim=int(rng.integers(1, 7)))
        c = CProfile(lib, prof)
        end = prof.t0 + sum(prof.durations)
        for t in np.r_[rng.uniform(prof.t0 - 0.5, end + 0.5, size=20), prof.t0, end]:
            for x, y in zip(c.eval(t), prof.eval(t)):
                assert close(x, y)


def test_profile_c2_at_joins_and_position_is_the_integral(lib):
    rng = np.random.default_rng(1)
    eps = 1e-7
    for _ in range(10):
        prof = random_profile(rng, nseg=4)
        c = CProfile(lib, prof)
        joins = prof.t0 + np.cumsum(np.r_[0.0, prof.durations])
        vs = np.array([prof.v0] + prof.targets)
        jerk = 12.0 * np.max(np.abs(np.diff(vs, axis=0))) / min(prof.durations) ** 2   # a bound on |v'''|
        for tj in joins:
            left, right = c.eval(tj - eps), c.eval(tj + eps)
            # p, v, a change by O(eps) across the join (a jump in a would be O(dv / T))
            for x, y in zip(left, right):
                assert np.max(np.abs(x - y)) < 2 * eps * (jerk + np.max(np.abs(vs)) + 1.0)
            assert np.max(np.abs(c.eval(tj)[2])) < 1e-12     # P0 = P1, P3 = P4: zero acceleration
        for t in rng.uniform(prof.t0, joins[-1] + 0.3, size=5):
            p, v, a = c.eval(t)
            for k in range(3):
                integ = quad(lambda s: c.eval(s)[1][k], prof.t0, t, points=list(joins), limit=200,
                             epsabs=1e-13, epsrel=1e-13)[0]
                assert abs(p[k] - prof.p0[k] - integ) < 1e-10
            h = 1e-5
            fd = (c.eval(t + h)[1] - c.eval(t - h)[1]) / (2 * h)
            assert np.max(np.abs(fd - a)) < 1e-6 * (1 + np.max(np.abs(a)))


def test_profile_reaches_each_target_and_rejects_bad_input(lib):
    rng = np.random.default_rng(2)
    prof = random_profile(rng, nseg=3)
    c = CProfile(lib, prof)
    ends = prof.t0 + np.cumsum(prof.durations)
    for tj, target in zip(ends, prof.targets):
        assert close(c.eval(tj)[1], target)
    bad = G.BaseProfile(prof.t0, prof.p0, prof.v0, [1.0, -0.5], prof.targets[:2])
    cb = CProfile(lib, bad)
    p = np.full(3, 7.0)
    assert lib.wbc_legged_profile_eval(ctypes.byref(cb.s), 0.3, ptr(p), None, None) == INVALID_ARGUMENT
    assert not p.any()
    assert lib.wbc_legged_profile_eval(ctypes.byref(c.s), float("nan"), ptr(p), None, None) == NONFINITE_INPUT


# ---- (5.49)–(5.52), Table 5.2 bump ---------------------------------------------------------------------------

def c_bump(lib, H, H_Gb, h_start, T_sw, phase):
    out = np.zeros(3)
    assert lib.wbc_legged_bump_eval(ctypes.byref(Bump(H, H_Gb, h_start, T_sw)), phase, ptr(out)) == OK
    return out


def random_bump(rng):
    H = float(rng.uniform(-0.1, 0.1))
    return H, H + float(rng.uniform(0.001, 0.05)), H + float(rng.uniform(-0.01, 0.01)), float(rng.uniform(0.2, 0.4))


def test_bump_c_equals_oracle(lib):
    rng = np.random.default_rng(3)
    for _ in range(30):
        H, H_Gb, h0, T = random_bump(rng)
        for ph in np.r_[rng.uniform(-0.1, 2.0 * T, size=20), 0.0, 0.5 * T, T]:
            assert close(c_bump(lib, H, H_Gb, h0, T, ph), G.bump(H, H_Gb, h0, T, ph))
        A, B = np.zeros(6), np.zeros(5)
        assert lib.wbc_legged_bump_points(ctypes.byref(Bump(H, H_Gb, h0, T)), ptr(A), ptr(B)) == OK
        Ao, Bo = G.bump_points(H, H_Gb, h0, T)
        assert close(A, Ao) and close(B, Bo)
        # Table 5.2 with 1/τ: B0 = 0, B1 = −(10/7) ΔH/τ and B2 = B3 = B4 = −(25/21) ΔH/τ for h_start = H
        A, B = np.zeros(6), np.zeros(5)
        lib.wbc_legged_bump_points(ctypes.byref(Bump(H, H_Gb, H, T)), ptr(A), ptr(B))
        dH, tau = H_Gb - H, 0.5 * T
        assert close(B, np.array([0.0, -10 / 7, -25 / 21, -25 / 21, -25 / 21]) * dH / tau)


def test_bump_shape_conditions(lib):
    rng = np.random.default_rng(4)
    eps = 1e-7
    for _ in range(10):
        H, H_Gb, h0, T = random_bump(rng)
        tau = 0.5 * T
        f = lambda ph: c_bump(lib, H, H_Gb, h0, T, ph)   # noqa: E731
        scale = abs(H_Gb - H) + abs(h0 - H)
        # t_o: at h_start, zero velocity and acceleration
        assert close(f(0.0), [h0, 0.0, 0.0])
        # t_m: the peak H_Gb, zero velocity, C2 (left and right limits)
        assert close(f(tau), [H_Gb, 0.0, f(tau)[2]])
        assert np.max(np.abs(f(tau - eps) - f(tau + eps))) < 1e-5 * scale / tau ** 3   # a jump: O(scale / tau^2)
        # t_d = t_o + T_sw: back at H, zero acceleration, zero jerk (left difference)
        pd = f(T)
        assert abs(pd[0] - H) < 1e-14 and abs(pd[2]) < 1e-12 * scale / tau ** 2
        # zero acceleration and jerk at t_d: the acceleration vanishes quadratically, a(T - d) / a(T - 2d) = 1/4
        d = 1e-4 * tau
        assert f(T - d)[2] / f(T - 2 * d)[2] == pytest.approx(0.25, rel=2e-3)
        # the integral of curve 2 (velocity) from t_m to t_d returns to H
        integ = quad(lambda s: f(s)[1], tau, T, epsabs=1e-15, epsrel=1e-13)[0]
        assert abs(H_Gb + integ - H) < 1e-12
        # curve 1 integrates to its own position (the velocity is its derivative)
        integ1 = quad(lambda s: f(s)[1], 0.0, tau, epsabs=1e-15, epsrel=1e-13)[0]
        assert abs(h0 + integ1 - H_Gb) < 1e-12
        # (5.52) late landing: continues with the end velocity B4, continuous at T_sw
        v_end = f(T)[1]
        assert v_end < 0.0
        for ph in (T + 1e-9, T + 0.05, T + 0.3):
            assert close(f(ph), [H + v_end * (ph - T), v_end, 0.0], 1e-12)


# ---- Algorithm 2 ---------------------------------------------------------------------------------------

class CGait:
    def __init__(self, lib, T_b, T_sw, sigma, H, H_Gb):
        self.lib = lib
        self.p = GaitParams(T_b, T_sw, sigma, H, H_Gb)
        self.s = GaitState()
        assert lib.wbc_gait_init(ctypes.byref(self.p), ctypes.byref(self.s)) == OK

    def tick(self, t, contact):
        out = GaitOutput()
        assert self.lib.wbc_gait_tick(ctypes.byref(self.p), ctypes.byref(self.s), t, ints(contact),
                                      ctypes.byref(out)) == OK
        return dict(s_control=list(out.s_control), n_level=out.n_level, mode=out.mode, step=out.step,
                    switched=bool(out.switched), t_o=out.t_o, phase=out.phase, h_start=out.h_start)


PARAMS = dict(T_b=0.5, T_sw=0.25, sigma=1.2, H=0.02, H_Gb=0.024)
DT = 0.002
ODD, EVEN = [0, 1, 1, 0], [1, 0, 0, 1]      # repo order fl, fr, hl, hr: FL-HR swing, FR-HL swing


def run_both(lib, script, t_end):
    """Tick C and oracle every 2 ms with contacts script(t, last output); assert they agree."""
    c, o = CGait(lib, **PARAMS), G.Gait(**PARAMS)
    trace, last = [], None
    for k in range(int(round(t_end / DT)) + 1):
        t = k * DT
        contact = script(t, last)
        oc, oo = c.tick(t, contact), o.tick(t, contact)
        for key in oc:
            assert oc[key] == pytest.approx(oo[key], abs=1e-12), (t, key)
        trace.append((t, contact, oc))
        last = oc
    return trace


def test_gait_stance_before_T_b_then_parity_of_swing_pairs(lib):
    # contacts follow S_control, and touch down 0.8 T_sw after lift-off
    def script(t, last):
        if last is None or t < PARAMS["T_b"]:
            return [1, 1, 1, 1]
        phase = t - last["t_o"]
        return [1, 1, 1, 1] if phase >= 0.8 * PARAMS["T_sw"] - 1e-9 else last["s_control"]
    trace = run_both(lib, script, 3.0)
    for t, _, out in trace:
        if t < PARAMS["T_b"]:
            assert out["s_control"] == [1, 1, 1, 1] and out["n_level"] == 1 and out["mode"] == G.STANCE
        else:
            assert out["n_level"] == 2 and out["mode"] == G.TROT
            assert out["s_control"] == (ODD if out["step"] % 2 == 1 else EVEN)
    switches = [t for t, _, out in trace if out["switched"]]
    assert len(switches) >= 8
    assert np.allclose(np.diff(switches), 0.8 * PARAMS["T_sw"], atol=1e-9)


def test_gait_early_landing_after_0_6_T_sw_switches(lib):
    T_sw = PARAMS["T_sw"]

    def script(t, last):
        if t < PARAMS["T_b"] + 0.4 * T_sw:
            return [1, 1, 1, 1]       # four contacts before 0.6 T_sw: no switch (lift-off in progress)
        if t < PARAMS["T_b"] + 0.65 * T_sw:
            return ODD
        return [1, 1, 1, 1]           # both swing legs land at 0.65 T_sw: the step ends
    trace = run_both(lib, script, PARAMS["T_b"] + 0.7 * T_sw)
    sw = [(t, out) for t, _, out in trace if out["switched"]]
    assert len(sw) == 1
    t_d, out = sw[0]
    assert t_d == pytest.approx(PARAMS["T_b"] + 0.65 * T_sw, abs=DT)
    assert out["step"] == 2 and out["s_control"] == EVEN and out["phase"] == 0.0
    # the next bump starts from the previous step's end value (above H: the bump is still descending)
    end = G.bump(PARAMS["H"], PARAMS["H_Gb"], PARAMS["H"], T_sw, t_d - PARAMS["T_b"])[0]
    assert out["h_start"] == pytest.approx(end, abs=1e-15) and out["h_start"] > PARAMS["H"]
    before = [out for t, _, out in trace if PARAMS["T_b"] <= t < t_d]
    assert all(o["step"] == 1 and o["s_control"] == ODD for o in before)


def test_gait_three_contacts_walking_mode(lib):
    T_sw = PARAMS["T_sw"]
    fl_down = [1, 1, 1, 0]           # FL has landed, HR still swings

    def script(t, last):
        if t < PARAMS["T_b"]:
            return [1, 1, 1, 1]
        phase = t - PARAMS["T_b"]
        if phase < 0.3 * T_sw:
            return ODD
        if phase < 0.9 * T_sw:
            return fl_down           # three contacts from 0.3 T_sw, walking only from 0.6 T_sw
        return [1, 1, 1, 1]
    trace = run_both(lib, script, PARAMS["T_b"] + T_sw)
    for t, _, out in trace:
        phase = t - PARAMS["T_b"]
        if 0.3 * T_sw + 1e-9 < phase < 0.6 * T_sw - 1e-9:
            assert out["s_control"] == ODD and out["mode"] == G.TROT
        elif 0.6 * T_sw + 1e-9 < phase < 0.9 * T_sw - 1e-9:
            assert out["s_control"] == fl_down and out["mode"] == G.WALK and out["step"] == 1
    sw = [t for t, _, out in trace if out["switched"]]
    assert len(sw) == 1 and sw[0] == pytest.approx(PARAMS["T_b"] + 0.9 * T_sw, abs=DT)


def test_gait_sigma_timeout_and_late_landing_start(lib):
    T_sw, sigma = PARAMS["T_sw"], PARAMS["sigma"]
    trace = run_both(lib, lambda t, last: [1, 1, 1, 1] if t < PARAMS["T_b"] else ODD, PARAMS["T_b"] + 1.5 * T_sw)
    sw = [(t, out) for t, _, out in trace if out["switched"]]
    assert len(sw) == 1
    t_d, out = sw[0]
    assert t_d - PARAMS["T_b"] >= sigma * T_sw - 1e-12 and t_d - PARAMS["T_b"] < sigma * T_sw + DT
    # the late step ended on (5.52): below H by |v_Gb| (t_d - t_o - T_sw)
    v_end = G.bump(PARAMS["H"], PARAMS["H_Gb"], PARAMS["H"], T_sw, T_sw)[1]
    assert out["h_start"] == pytest.approx(PARAMS["H"] + v_end * (t_d - PARAMS["T_b"] - T_sw), abs=1e-15)
    assert out["h_start"] < PARAMS["H"] and out["step"] == 2


def test_gait_rejects_bad_input_and_keeps_its_state(lib):
    c = CGait(lib, **PARAMS)
    c.tick(0.6, [1, 1, 1, 1])
    before = (c.s.step, c.s.t_o, c.s.h_start, list(c.s.s_control))
    out = GaitOutput()
    assert lib.wbc_gait_tick(ctypes.byref(c.p), ctypes.byref(c.s), 0.7, ints([1, 2, 1, 1]),
                             ctypes.byref(out)) == INVALID_ARGUMENT
    assert lib.wbc_gait_tick(ctypes.byref(c.p), ctypes.byref(c.s), float("inf"), ints([1, 1, 1, 1]),
                             ctypes.byref(out)) == NONFINITE_INPUT
    assert (c.s.step, c.s.t_o, c.s.h_start, list(c.s.s_control)) == before
    assert list(out.s_control) == [0, 0, 0, 0] and out.step == 0


# ---- (5.54)–(5.77) swing-leg motion ------------------------------------------------------------------------

def rotation(rng, tilt=0.3):
    """A rotation with a random yaw and a tilt of at most `tilt` rad (z axes stay far from horizontal)."""
    def rod(axis, angle):
        K = G.skew(axis / np.linalg.norm(axis))
        return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    return rod(np.array([0, 0, 1.0]), rng.uniform(-np.pi, np.pi)) @ rod(rng.normal(size=3), rng.uniform(-tilt, tilt))


def spd(rng, scale):
    A = rng.normal(size=(3, 3))
    return scale * (A @ A.T + 0.5 * np.eye(3))


class Robot:
    """A random robot consistent with §5.2, its base CoM c_b off the base origin: p̃_G by (5.31b) with m_b c_b,
    Ī_G by (5.57), e by (5.43a) (both with the base terms of c_b), the actual ω_G from (5.39a)."""

    def __init__(self, rng):
        self.m, self.m_b = float(rng.uniform(2, 10)), float(rng.uniform(30, 80))
        self.m_G = self.m_b + 4 * self.m
        self.R = rotation(rng).T                                 # ᵇR_G = ᵇR_0
        self.Ib = spd(rng, 2.0)
        self.c_b = 0.05 * rng.normal(size=3)
        hips = [G.hip_offset(i, 0.8, 0.4, 0.0) for i in range(4)]
        self.legs = [G.Leg(p=hips[i] + np.array([0, 0, -0.25]) + 0.05 * rng.normal(size=3), pd=rng.normal(size=3) * 0.5,
                           pdd=rng.normal(size=3), Ibar=spd(rng, 0.05), L=rng.normal(size=(3, 3)) * 3,
                           Q=rng.normal(size=3)) for i in range(4)]
        self.w_b, self.dw_b = rng.normal(size=3) * 0.5, rng.normal(size=3)
        self.p_G = (self.m * sum(l.p for l in self.legs) + self.m_b * self.c_b) / self.m_G   # (5.31b)
        d_b = self.c_b - self.p_G
        self.IG = self.R.T @ (self.Ib - self.m_b * G.skew(d_b) @ G.skew(d_b) + sum(
            l.Ibar - self.m * G.skew(self.p_G - l.p) @ G.skew(self.p_G - l.p) for l in self.legs)) @ self.R  # (5.57)
        self.w_G = np.linalg.solve(self.IG, self.k_G([l.pd for l in self.legs]))
        self.e = np.cross(self.w_b, self.Ib @ self.w_b) - np.cross(
            -d_b, self.m_b * np.cross(self.w_b, np.cross(self.w_b, self.c_b))) + sum(
            np.cross(self.w_i(i), l.Ibar @ self.w_i(i))
            - np.cross(self.p_G - l.p, np.cross(self.w_b, self.m * (np.cross(self.w_b, l.p) + 2 * l.pd)))
            for i, l in enumerate(self.legs))                                  # (5.43a)

    def w_i(self, i, pd=None):
        l = self.legs[i]
        return self.w_b + l.L @ (l.pd if pd is None else pd)                 # (5.27a), (5.29a)

    def k_G(self, pds):
        """(5.39a) with the leg velocities pds."""
        return self.R.T @ (self.Ib @ self.w_b + np.cross(self.c_b - self.p_G, self.m_b * np.cross(self.w_b, self.c_b))
                           + sum(l.Ibar @ self.w_i(i, pds[i]) - np.cross(self.p_G - l.p, self.m * (np.cross(self.w_b, l.p) + pds[i]))
            for i, l in enumerate(self.legs)))

    def kdot_G(self, pdds):
        """(5.42a) with the leg accelerations pdds (velocities actual), ω̇_i from (5.27b), (5.29b)."""
        tot = self.Ib @ self.dw_b + np.cross(self.c_b - self.p_G, self.m_b * np.cross(self.dw_b, self.c_b)) + self.e
        for i, l in enumerate(self.legs):
            dw_i = self.dw_b + l.L @ pdds[i] - l.Q + np.cross(self.w_b, l.L @ l.pd)
            tot = tot + l.Ibar @ dw_i - np.cross(self.p_G - l.p, self.m * (np.cross(self.dw_b, l.p) + pdds[i]))
        return self.R.T @ tot

    def input(self, rng):
        return G.LeggedInput(m=self.m, m_G=self.m_G, R_bG=self.R, p_G=self.p_G, Ibar_G=self.IG, omega_b=self.w_b,
                             domega_b=self.dw_b, omega_G=self.w_G, e=self.e,
                             p_Gb=np.r_[0, 0, rng.uniform(-0.3, -0.2)], dp_Gb=np.r_[0, 0, rng.normal() * 0.1],
                             ddp_Gb=np.r_[0, 0, rng.normal()], legs=self.legs, m_b_c_b=self.m_b * self.c_b)


def to_c(inp):
    s = Input(m=inp.m, m_G=inp.m_G)
    for name in ("R_bG", "p_G", "Ibar_G", "omega_b", "domega_b", "omega_G", "e", "p_Gb", "dp_Gb", "ddp_Gb",
                 "m_b_c_b"):
        getattr(s, name)[:] = list(arr(getattr(inp, name)))
    for i, l in enumerate(inp.legs):
        for name in ("p", "pd", "pdd", "Ibar", "L", "Q"):
            getattr(s.leg[i], name)[:] = list(arr(getattr(l, name)))
    return s


def c_swing(lib, inp, s_control, xi=1.0, r_sw=(0.5, 0.5), B=None, walk_in_trot=0):
    tp = TrotParams(xi=xi, walk_in_trot=walk_in_trot)
    tp.r_sw[:] = list(r_sw)
    for i in range(4):
        tp.B[i][:] = list(B[i]) if B is not None else [0.0, 0.0, 0.0]
    out = SwingOutput()
    st = lib.wbc_legged_swing(ctypes.byref(to_c(inp)), ctypes.byref(tp), ints(s_control), ctypes.byref(out))
    res = dict(status=st, mode=out.mode, swing=list(out.swing), omega_G=np.array(out.omega_G[:]),
               domega_G=np.array(out.domega_G[:]),
               comp={k: np.array(getattr(out.comp, k)[:]) for k in COMP_FIELDS})
    for k in ("p_sw", "v_sw", "a_sw"):
        res[k] = np.array([getattr(out, k)[j][:] for j in range(2)])
    return res


SETS = [[1, 1, 1, 1], [0, 1, 1, 1], [1, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 0], ODD, EVEN]


def hips(rng):
    l_r, w_r, h_r = rng.uniform(0.5, 1.0), rng.uniform(0.3, 0.5), rng.uniform(-0.05, 0.05)
    return [G.hip_offset(i, l_r, w_r, h_r) for i in range(4)], (l_r, w_r, h_r)


def test_hip_offsets(lib):
    B = np.zeros(3)
    for leg, expect in [(G.FL, [0.4, 0.2, 0.1]), (G.FR, [0.4, -0.2, 0.1]), (G.HL, [-0.4, 0.2, 0.1]),
                        (G.HR, [-0.4, -0.2, 0.1])]:
        assert lib.wbc_legged_hip_offset(leg, 0.8, 0.4, 0.1, ptr(B)) == OK
        assert np.allclose(B, expect, atol=0, rtol=1e-15)
    assert lib.wbc_legged_hip_offset(4, 0.8, 0.4, 0.1, ptr(B)) == INVALID_ARGUMENT


def test_swing_c_equals_oracle(lib):
    rng = np.random.default_rng(5)
    for trial in range(20):
        inp = Robot(rng).input(rng)
        inp.omega_G = rng.normal(size=3)       # C and oracle need not see a consistent robot
        inp.e = rng.normal(size=3)
        B, _ = hips(rng)
        xi, r_sw = float(rng.uniform(0.5, 1.5)), rng.uniform(0.3, 0.7, size=2)
        for s in SETS:
            c = c_swing(lib, inp, s, xi, r_sw, B)
            o = G.swing(inp, s, xi, r_sw, B)
            assert c["status"] == OK
            assert c["mode"] == o["mode"] and c["swing"] == o["swing"]
            for k in ("p_sw", "v_sw", "a_sw", "omega_G", "domega_G"):
                assert close(c[k], o[k]), (s, k)
            for k in COMP_FIELDS:
                assert close(c["comp"][k], o["comp"][k]), (s, k)


def test_walk_in_trot_c_equals_oracle(lib):
    """The walking mode inside a trot (walk_in_trot): C = the oracle, which solves the trot relations
    (5.68)-(5.70) of the remaining swing leg; the partner standing and B entering the positions only."""
    rng = np.random.default_rng(15)
    walks = [s for s in SETS if sum(s) == 3]
    for trial in range(20):
        inp = Robot(rng).input(rng)
        inp.omega_G = rng.normal(size=3)
        inp.e = rng.normal(size=3)
        B, _ = hips(rng)
        xi, r_sw = float(rng.uniform(0.5, 1.5)), rng.uniform(0.3, 0.7, size=2)
        for s in walks:
            c = c_swing(lib, inp, s, xi, r_sw, B, walk_in_trot=1)
            o = G.swing(inp, s, xi, r_sw, B, walk_in_trot=True)
            plain = G.swing(inp, s, xi, r_sw, B)
            assert c["status"] == OK and c["mode"] == G.WALK
            assert not close(c["p_sw"], plain["p_sw"])        # the choice changes the answer
            for k in ("p_sw", "v_sw", "a_sw", "omega_G", "domega_G"):
                assert close(c[k], o[k]), (s, k)
            sw = c["swing"][0]
            z = inp.R_bG.T[2]
            p, partner = c["p_sw"][0], inp.legs[3 - sw].p
            f, h = (p - B[sw], partner - B[3 - sw]) if sw in (G.FL, G.FR) else (partner - B[3 - sw], p - B[sw])
            assert abs(z @ f - xi * z @ h) < 1e-9                  # (5.70a): level with the landed partner


@pytest.mark.parametrize("s_control", SETS)
def test_swing_satisfies_the_original_equations(lib, s_control):
    rng = np.random.default_rng(6)
    for _ in range(10):
        rob = Robot(rng)
        inp = rob.input(rng)
        B, _ = hips(rng)
        xi, r_sw = float(rng.uniform(0.5, 1.5)), np.array([0.5, 0.5])
        c = c_swing(lib, inp, s_control, xi, r_sw, B)
        assert c["status"] == OK
        p = [l.p.copy() for l in rob.legs]                 # actual, then the desired swing values
        pd = [l.pd.copy() for l in rob.legs]
        pdd = [l.pdd.copy() for l in rob.legs]
        swing = [i for i in c["swing"] if i >= 0]
        assert sorted(swing) == [i for i in range(4) if not s_control[i]]
        for j, i in enumerate(swing):
            p[i], pd[i], pdd[i] = c["p_sw"][j], c["v_sw"][j], c["a_sw"][j]
        R, r = rob.R, rob.m / rob.m_G
        s = sum(np.cross(rob.w_b, np.cross(rob.w_b, l.p) + 2 * l.pd) for l in rob.legs)
        if swing:   # with no swing leg, the stance legs alone set p_Gb: nothing to track
            # (5.31): the CoM relative to the base is the reference p_Gb
            assert close(R.T @ (r * sum(p) + rob.m_b * rob.c_b / rob.m_G), inp.p_Gb)
            # (5.54a): its rate, with the actual positions
            base_v = rob.m_b / rob.m_G * np.cross(rob.w_b, rob.c_b)          # the base CoM's share
            base_a = rob.m_b / rob.m_G * (np.cross(rob.dw_b, rob.c_b) + np.cross(rob.w_b, np.cross(rob.w_b, rob.c_b)))
            assert close(R.T @ (r * sum(np.cross(rob.w_b, l.p) + pd[i] for i, l in enumerate(rob.legs)) + base_v),
                         inp.dp_Gb)
            # (5.55a), (5.56): its second rate
            assert close(R.T @ (r * (s + sum(np.cross(rob.dw_b, l.p) + pdd[i] for i, l in enumerate(rob.legs)))
                                + base_a), inp.ddp_Gb)
        # (5.39a): the angular momentum of the desired leg motion is Ī_G ω_G
        assert close(rob.IG @ c["omega_G"], rob.k_G(pd))
        # (5.40) with (5.42a): its rate, Ī_G ω̇_G + ω_G × Ī_G ω_G (ω_G the actual one)
        assert close(rob.IG @ c["domega_G"] + np.cross(rob.w_G, rob.IG @ rob.w_G), rob.kdot_G(pdd))
        if len(swing) == 2:
            f, h = swing
            st_f, st_h = (G.FR, G.HL) if f == G.FL else (G.FL, G.HR)
            z = R.T[2]
            Pi1 = R @ inp.p_Gb / r - rob.m_b * rob.c_b / rob.m
            Pi2 = (R @ inp.dp_Gb - np.cross(rob.w_b, rob.p_G)) / r
            Pi3 = ((R @ inp.ddp_Gb - np.cross(rob.dw_b, rob.p_G)) / r - s
                   - np.cross(rob.w_b, np.cross(rob.w_b, rob.m_b * rob.c_b)) / rob.m)
            for q, Pi in ((p, Pi1), (pd, Pi2), (pdd, Pi3)):
                # (5.68): the front swing leg against the hind stance leg in x, the front stance in y
                assert close(q[f][:2], r_sw * Pi[:2] - [q[st_h][0], q[st_f][1]])
                # (5.69): the hind swing leg, the other way round
                assert close(q[h][:2], (1 - r_sw) * Pi[:2] - [q[st_f][0], q[st_h][1]])
            # (5.70): the vertical motions of the two swing legs (inertial z), hips B_sw
            assert abs(z @ (p[f] - B[f]) - xi * z @ (p[h] - B[h])) < 1e-12
            assert abs(z @ pd[f] - xi * z @ pd[h]) < 1e-12 * (1 + np.abs(pd[f]).max())
            assert abs(z @ pdd[f] - xi * z @ pdd[h]) < 1e-12 * (1 + np.abs(pdd[f]).max())


def test_swing_singular_and_invalid_inputs_give_a_status_and_zeros(lib):
    rng = np.random.default_rng(7)
    rob = Robot(rng)
    inp = rob.input(rng)
    B, _ = hips(rng)
    c = c_swing(lib, inp, ODD, -1.0, (0.5, 0.5), B)           # ξ = −1: the vertical row of A_p vanishes
    assert c["status"] == SINGULAR
    assert not any(np.any(c[k]) for k in ("p_sw", "v_sw", "a_sw", "omega_G", "domega_G"))
    tilted = G.LeggedInput(**{**inp.__dict__, "R_bG": np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])})
    assert c_swing(lib, tilted, EVEN, 1.0, (0.5, 0.5), B)["status"] == SINGULAR   # inertial z ⟂ base z
    flat = G.LeggedInput(**{**inp.__dict__, "Ibar_G": np.diag([1.0, 1.0, 0.0])})
    assert c_swing(lib, flat, [1, 1, 1, 1])["status"] == SINGULAR                # Ī_G singular
    nan = G.LeggedInput(**{**inp.__dict__, "e": np.array([0, np.nan, 0])})
    c = c_swing(lib, nan, ODD, 1.0, (0.5, 0.5), B)
    assert c["status"] == NONFINITE_INPUT and not np.any(c["comp"]["Pi1"])
    assert c_swing(lib, inp, [0, 0, 1, 1], 1.0, (0.5, 0.5), B)["status"] == INVALID_ARGUMENT   # not diagonal
    assert c_swing(lib, inp, [0, 0, 0, 1], 1.0, (0.5, 0.5), B)["status"] == INVALID_ARGUMENT
    assert lib.wbc_legged_status_message(SINGULAR) == b"the swing-leg system is singular"
