"""Reference implementation (NumPy) of the legged motion generator of thesis §5.3 — the oracle of
``runtime_c/src/wbc_legged.c``, ``wbc_legged_ref.c`` and ``wbc_gait.c``.

Written from the equations, by other means than the C: Bézier curves by de Casteljau, their
derivatives by hodographs, positions by Gauss–Legendre quadrature of the velocity curves; the bump's
velocity points B_k solved from their conditions (C² at t_m, the integral of curve 2 ending at H)
rather than from Table 5.2; Algorithm 2 in the thesis's leg order (FL, FR, HR, HL) mapped to the
repository's (fl, fr, hl, hr) at its boundary; the swing-leg systems as the affine residuals of the
original equations ((5.59)–(5.60), (5.62), (5.63a), (5.65a), (5.68), (5.70)) turned into a matrix by
evaluating them on a basis, then solved by ``numpy.linalg.solve``.

Frames as in ``runtime_c/include/wbc_legged.h``: p̃ quantities in base axes, ᵇR_G (3×3) maps CoM
(inertial-parallel) axes to base axes, Ī_G in CoM axes, ω_G in CoM axes, ω_b, e in base axes.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FL, FR, HL, HR = 0, 1, 2, 3               # the repository's contact order
THESIS_ORDER = (FL, FR, HR, HL)           # Algorithm 2's S vectors: FL, FR, HR, HL
STANCE, WALK, TROT = 0, 1, 2
EARLIEST_LANDING = 0.6                    # Algorithm 2: the fraction of T_sw before which no landing counts

_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)   # exact for polynomials up to degree 7


# ---- Bézier curves ---------------------------------------------------------------------------

def de_casteljau(points, x):
    """Value at x ∈ [0, 1] of the Bézier curve with control points (n+1, ...)."""
    b = np.array(points, dtype=float)
    while len(b) > 1:
        b = (1.0 - x) * b[:-1] + x * b[1:]
    return b[0]


def hodograph(points, duration):
    """Control points of the time derivative of a Bézier curve of the given duration."""
    p = np.asarray(points, dtype=float)
    return (len(p) - 1) * (p[1:] - p[:-1]) / duration


def integral(points, duration, x):
    """∫₀^{x·duration} of the Bézier curve over time, by Gauss–Legendre quadrature (exact: degree ≤ 7)."""
    s = 0.5 * x * (_GL_X + 1.0)
    vals = np.array([de_casteljau(points, si) for si in s])
    return 0.5 * x * duration * np.tensordot(_GL_W, vals, axes=1)


# ---- (5.45)–(5.46): base reference -------------------------------------------------------------

@dataclass
class BaseProfile:
    """Connected quartic velocity Béziers (5.45): segment j has P0 = P1 = the previous target,
    P2 the mean, P3 = P4 = its target; position from p0 at t0, velocity held outside."""
    t0: float
    p0: np.ndarray                       # (dim)
    v0: np.ndarray                       # (dim)
    durations: list                      # [T_j]
    targets: list                        # [(dim)]

    def segments(self):
        t, prev = self.t0, np.asarray(self.v0, float)
        for T, v in zip(self.durations, self.targets):
            v = np.asarray(v, float)
            yield t, T, np.array([prev, prev, 0.5 * (prev + v), v, v])
            t, prev = t + T, v

    def eval(self, t):
        """(p, v, a) at time t."""
        p = np.array(self.p0, float)
        if t < self.t0:
            return p + np.asarray(self.v0, float) * (t - self.t0), np.array(self.v0, float), np.zeros_like(p)
        segs = list(self.segments())
        for j, (tb, T, P) in enumerate(segs):
            last = j == len(segs) - 1
            if t <= tb + T or last:
                x = (t - tb) / T
                if x > 1.0:
                    return p + integral(P, T, 1.0) + P[-1] * (t - tb - T), P[-1].copy(), np.zeros_like(p)
                return p + integral(P, T, x), de_casteljau(P, x), de_casteljau(hodograph(P, T), x)
            p = p + integral(P, T, 1.0)
        raise AssertionError("unreachable")


# ---- (5.49)–(5.52), Table 5.2: the p_Gb_z bump ----------------------------------------------------

def bump_points(H, H_Gb, h_start, T_sw):
    """(A (6), B (5)): A from Table 5.2; B0, B1 from C¹/C² at t_m, B2 = B3 = B4 from ∫ curve 2 = H − A5."""
    tau = 0.5 * T_sw
    A = np.array([h_start, h_start, h_start, H + (H_Gb - H) / 1.4, H_Gb, H_Gb])
    dA = hodograph(A, tau)
    b0 = dA[-1]                                   # velocity of curve 1 at t_m
    a_end = hodograph(dA, tau)[-1]                # its acceleration at t_m
    b1 = b0 + a_end * tau / 4.0                   # the quartic's start slope 4 (B1 − B0)/τ
    base = integral([b0, b1, 0.0, 0.0, 0.0], tau, 1.0)
    unit = integral([0.0, 0.0, 1.0, 1.0, 1.0], tau, 1.0)
    beta = (H - A[5] - base) / unit
    return A, np.array([b0, b1, beta, beta, beta])


def bump(H, H_Gb, h_start, T_sw, phase):
    """[p_Gb_z, ṗ, p̈] at phase = t − t_o (curve 1, curve 2, (5.52) late landing; h_start before)."""
    A, B = bump_points(H, H_Gb, h_start, T_sw)
    tau = 0.5 * T_sw
    if phase < 0.0:
        return np.array([h_start, 0.0, 0.0])
    if phase <= tau:
        x = phase / tau
        dA = hodograph(A, tau)
        return np.array([de_casteljau(A, x), de_casteljau(dA, x), de_casteljau(hodograph(dA, tau), x)])
    if phase <= T_sw:
        x = (phase - tau) / tau
        return np.array([A[5] + integral(B, tau, x), de_casteljau(B, x), de_casteljau(hodograph(B, tau), x)])
    return np.array([H + B[4] * (phase - T_sw), B[4], 0.0])


# ---- Algorithm 2 (5.53) ------------------------------------------------------------------------------

@dataclass
class Gait:
    """Algorithm 2 as printed (S vectors in the thesis order FL, FR, HR, HL inside)."""
    T_b: float
    T_sw: float
    sigma: float
    H: float
    H_Gb: float
    i: int = 1
    t_o: float = None
    h_start: float = None
    S_control: list = field(default_factory=lambda: [1, 1, 1, 1])   # thesis order

    def __post_init__(self):
        self.t_o = self.T_b if self.t_o is None else self.t_o
        self.h_start = self.H if self.h_start is None else self.h_start

    def tick(self, t, s_contact_repo):
        """One tick; returns a dict of the outputs in the repository's leg order."""
        S_contact = [int(s_contact_repo[leg]) for leg in THESIS_ORDER]
        switched = False
        if t < self.T_b:
            self.S_control = [1, 1, 1, 1]
            n_level = 1
        else:
            n_level = 2
            if t >= self.t_o:
                self.S_control = [0, 1, 0, 1] if self.i % 2 == 1 else [1, 0, 1, 0]
                if sum(S_contact) == 3 and (t - self.t_o) >= EARLIEST_LANDING * self.T_sw:
                    self.S_control = list(S_contact)
                if (sum(S_contact) == 4 and (t - self.t_o) >= EARLIEST_LANDING * self.T_sw) or \
                        (t - self.t_o) >= self.sigma * self.T_sw:
                    self.h_start = bump(self.H, self.H_Gb, self.h_start, self.T_sw, t - self.t_o)[0]
                    self.t_o = t
                    self.i += 1
                    self.S_control = [0, 1, 0, 1] if self.i % 2 == 1 else [1, 0, 1, 0]
                    switched = True
        s_repo = [0] * 4
        for k, leg in enumerate(THESIS_ORDER):
            s_repo[leg] = self.S_control[k]
        n_stance = sum(s_repo)
        return dict(s_control=s_repo, n_level=n_level, step=self.i, switched=switched, t_o=self.t_o,
                    phase=t - self.t_o, h_start=self.h_start,
                    mode=STANCE if n_stance == 4 else (WALK if n_stance == 3 else TROT))


# ---- (5.54)–(5.77): swing-leg motion -------------------------------------------------------------------

def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass
class Leg:
    p: np.ndarray                # p̃_i (3), base axes
    pd: np.ndarray               # its rate
    pdd: np.ndarray              # its second rate
    Ibar: np.ndarray             # Ī_i (3×3)
    L: np.ndarray                # L_i (3×3) (5.29c)
    Q: np.ndarray                # Q_i (3) (5.29d)


@dataclass
class LeggedInput:
    m: float
    m_G: float
    R_bG: np.ndarray             # ᵇR_G (3×3)
    p_G: np.ndarray              # p̃_G (3)
    Ibar_G: np.ndarray           # Ī_G (3×3), CoM axes
    omega_b: np.ndarray
    domega_b: np.ndarray
    omega_G: np.ndarray          # actual, for w (5.61)
    e: np.ndarray                # (5.43a)
    p_Gb: np.ndarray
    dp_Gb: np.ndarray
    ddp_Gb: np.ndarray
    legs: list                   # 4 × Leg, repository order
    m_b_c_b: np.ndarray = None   # m_b c_b, base frame (None: the base CoM at the base origin, as (5.31b))


def omega_matrix(inp, i):
    """Ω_i = Ī_i L_i − m (ⁱp_G ×), ⁱp_G = p̃_G − p̃_i (5.38); m as in (5.59)."""
    leg = inp.legs[i]
    return leg.Ibar @ leg.L - inp.m * skew(inp.p_G - leg.p)


def composite(inp, stance):
    """Π_1..Π_3, s, w, Ξ_1, Ξ_2 and the swing-group sums of §5.3.7 for the stance flags (4)."""
    r = inp.m_G / inp.m
    R = inp.R_bG
    s = sum(np.cross(inp.omega_b, np.cross(inp.omega_b, l.p) + 2.0 * l.pd) for l in inp.legs)   # (5.56)
    mc = np.zeros(3) if inp.m_b_c_b is None else np.asarray(inp.m_b_c_b, dtype=float)
    Pi1 = r * R @ inp.p_Gb - mc / inp.m                                                          # (5.62), c_b off the origin
    Pi2 = r * R @ inp.dp_Gb - r * np.cross(inp.omega_b, inp.p_G)                                 # (5.63a)
    Pi3 = (r * R @ inp.ddp_Gb - s - r * np.cross(inp.domega_b, inp.p_G)                          # (5.65a)
           - np.cross(inp.omega_b, np.cross(inp.omega_b, mc)) / inp.m)                            # c_b's share
    w = R @ np.cross(inp.omega_G, inp.Ibar_G @ inp.omega_G) - inp.e - sum(
        l.Ibar @ (np.cross(inp.omega_b, l.L @ l.pd) - l.Q) for l in inp.legs)                    # (5.61)
    K = R @ inp.Ibar_G @ R.T
    st = [i for i in range(4) if stance[i]]
    Xi1 = K @ inp.omega_b + sum((omega_matrix(inp, j) @ inp.legs[j].pd for j in st), np.zeros(3))   # (5.64)
    Xi2 = K @ inp.domega_b - w + sum((omega_matrix(inp, j) @ inp.legs[j].pdd for j in st), np.zeros(3))  # (5.66)
    return dict(Pi1=Pi1, Pi2=Pi2, Pi3=Pi3, s=s, w=w, Xi1=Xi1, Xi2=Xi2,
                sum_p=Pi1 - sum((inp.legs[j].p for j in st), np.zeros(3)),
                sum_v=Pi2 - sum((inp.legs[j].pd for j in st), np.zeros(3)),
                sum_a=Pi3 - sum((inp.legs[j].pdd for j in st), np.zeros(3)))


def hip_offset(leg, l_r, w_r, h_r):
    """B_sw of (5.71), with (5.71b) HR read as [−l_r/2, −w_r/2, h_r]."""
    front = leg in (FL, FR)
    left = leg in (FL, HL)
    return np.array([l_r / 2 if front else -l_r / 2, w_r / 2 if left else -w_r / 2, h_r])


def solve_affine(residual, n):
    """x with residual(x) = 0 for an affine residual of n unknowns (n equations)."""
    r0 = residual(np.zeros(n))
    A = np.column_stack([residual(np.eye(n)[k]) - r0 for k in range(n)])
    return np.linalg.solve(A, -r0)


def _angular(inp, rates, level):
    """The residual of (5.59) (level 1) or (5.60) (level 2) as a function of ω_G (or ω̇_G) given the
    four legs' rates (velocities or accelerations) — over all four legs, not through Ξ."""
    R = inp.R_bG
    K = R @ inp.Ibar_G @ R.T
    comp_w = composite(inp, [1, 1, 1, 1])["w"]
    legsum = sum(inp.legs[i].Ibar @ inp.legs[i].L @ rates[i] - inp.m * np.cross(inp.p_G - inp.legs[i].p, rates[i])
                 for i in range(4))
    if level == 1:
        return lambda wG: R @ inp.Ibar_G @ wG - legsum - K @ inp.omega_b
    return lambda dwG: R @ inp.Ibar_G @ dwG - legsum - K @ inp.domega_b + comp_w


def trot_roles(s_control):
    """(sw_f, sw_h, st_f, st_h) of a diagonal pair (Fig. 5.10)."""
    if s_control == [0, 1, 1, 0]:
        return FL, HR, FR, HL
    if s_control == [1, 0, 0, 1]:
        return FR, HL, FL, HR
    raise ValueError("not a diagonal pair")


def _walk_in_trot(inp, comp, sw, xi, r_sw, B, key, level):
    """The one swing leg of a trot's walking mode (wbc_legged.h ``walk_in_trot``) at one level: x from
    (5.68a) or (5.69a) with its same-side stance leg, y with its same-end stance leg, and (5.70) with its landed
    diagonal partner; B enters the position level only."""
    front = sw in (FL, FR)
    partner = {FL: HR, FR: HL, HL: FR, HR: FL}[sw]
    side = {FL: HL, FR: HR, HL: FL, HR: FR}[sw]
    end = {FL: FR, FR: FL, HL: HR, HR: HL}[sw]
    share = np.asarray(r_sw, float) if front else 1.0 - np.asarray(r_sw, float)
    Pi = comp[("Pi1", "Pi2", "Pi3")[level]]
    z = inp.R_bG.T[2]
    Bs, Bp = (B[sw], B[partner]) if level == 0 else (np.zeros(3), np.zeros(3))
    other = getattr(inp.legs[partner], key)

    def res(p):
        f, h = (p - Bs, other - Bp) if front else (other - Bp, p - Bs)
        return np.r_[p[0] - (share[0] * Pi[0] - getattr(inp.legs[side], key)[0]),
                     p[1] - (share[1] * Pi[1] - getattr(inp.legs[end], key)[1]),
                     z @ f - xi * z @ h]                                                   # (5.70)
    return solve_affine(res, 3)


def swing(inp, s_control, xi=1.0, r_sw=(0.5, 0.5), B=None, walk_in_trot=False):
    """The desired swing-leg motion and ω_G, ω̇_G for a stance set (repository order).
    Returns a dict: mode, swing (legs), p_sw, v_sw, a_sw (2×3), omega_G, domega_G, comp.
    ``walk_in_trot``: one swing leg whose diagonal partner stands keeps the trot relations instead of (5.67)."""
    s_control = [int(x) for x in s_control]
    comp = composite(inp, s_control)
    actual = {k: [getattr(l, k) for l in inp.legs] for k in ("p", "pd", "pdd")}
    out = dict(p_sw=np.zeros((2, 3)), v_sw=np.zeros((2, 3)), a_sw=np.zeros((2, 3)), comp=comp)
    swing_legs = [i for i in range(4) if not s_control[i]]
    if len(swing_legs) <= 1:
        rates_v, rates_a = list(actual["pd"]), list(actual["pdd"])
        out.update(mode=STANCE, swing=[-1, -1])
        if swing_legs:
            sw = swing_legs[0]
            out.update(mode=WALK, swing=[sw, -1])
            out["p_sw"][0], out["v_sw"][0], out["a_sw"][0] = comp["sum_p"], comp["sum_v"], comp["sum_a"]  # (5.67)
            if walk_in_trot and s_control[3 - sw]:
                out["p_sw"][0], out["v_sw"][0], out["a_sw"][0] = (
                    _walk_in_trot(inp, comp, sw, xi, r_sw, B, key, level) for level, key in enumerate(("p", "pd", "pdd")))
            rates_v[sw], rates_a[sw] = out["v_sw"][0], out["a_sw"][0]
        out["omega_G"] = solve_affine(_angular(inp, rates_v, 1), 3)
        out["domega_G"] = solve_affine(_angular(inp, rates_a, 2), 3)
        return out
    f, h, sf, sh = trot_roles(s_control)
    r_sw = np.asarray(r_sw, float)
    z = inp.R_bG.T[2]                        # S_z ᵇR_Gᵀ

    def positions(x):
        pf, ph = x[:3], x[3:]
        return np.r_[pf + ph - comp["sum_p"],                                                   # (5.62)
                     pf[:2] - (r_sw * comp["Pi1"][:2] - [inp.legs[sh].p[0], inp.legs[sf].p[1]]),  # (5.68a)
                     z @ (pf - B[f]) - xi * z @ (ph - B[h])]                                    # (5.70a)

    def rates(level):
        key, Pi, group = ("pd", comp["Pi2"], comp["sum_v"]) if level == 1 else ("pdd", comp["Pi3"], comp["sum_a"])

        def res(x):
            wG, vf, vh = x[:3], x[3:6], x[6:]
            r = list(actual[key])
            r[f], r[h] = vf, vh
            return np.r_[vf + vh - group,                                                       # (5.63a)/(5.65a)
                         _angular(inp, r, level)(wG),                                           # (5.59)/(5.60)
                         vf[:2] - (r_sw * Pi[:2] - [getattr(inp.legs[sh], key)[0], getattr(inp.legs[sf], key)[1]]),
                         z @ vf - xi * z @ vh]                                                  # (5.70b,c)
        return res

    x = solve_affine(positions, 6)
    out["p_sw"] = np.array([x[:3], x[3:]])
    xv = solve_affine(rates(1), 9)
    xa = solve_affine(rates(2), 9)
    out.update(mode=TROT, swing=[f, h], omega_G=xv[:3], v_sw=np.array([xv[3:6], xv[6:]]),
               domega_G=xa[:3], a_sw=np.array([xa[3:6], xa[6:]]))
    return out
