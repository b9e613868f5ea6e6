"""Leg-CoM kinematics and the base + legs centroidal decomposition (thesis §5.2.2–5.2.4, (5.11)–(5.18),
(5.22)–(5.43)), scalar-generic like codegen/dynamics.py (lists of floats or ``casadi.SX`` scalars).

**Legs.** For each contact of robot.toml, its leg is the subtree of the base child whose subtree holds
the contact frame (contacts on one such subtree share the leg, ordered by their first contact). Every
moving joint must lie in a leg: the decomposition (5.35) is the base plus the legs.

**Frames and rows.** As the thesis, leg quantities are in the base frame: p̃_i is the leg CoM relative
to the base origin in base axes, and the leg-CoM frame is parallel to the base (5.24). Rows follow the
project's spatial order [linear; angular] (docs/design.md §3), not the thesis' [angular; linear]:

    v_i = J_i q̇ = [v_i ; ω_i]   v_i the leg CoM's absolute velocity, ω_i = Ī_i⁻¹ k_i its average
                                 angular velocity (k_i the leg's angular momentum about its CoM), base axes
    J_i = I_i⁻¹ ᵇX_iᵀ U M_i        (5.22), I_i = diag(m_i 1, Ī_i) (5.23), ᵇX_i = [[1, 0], [S(p̃_i), 1]] in
                                 the thesis' order (5.24); U M_i q̇ = the leg's momentum about the base
                                 origin (M_i: only leg i's inertias), so ᵇX_iᵀ moves it to the leg CoM

so the thesis' S_u (angular rows) is rows 3:6 here and S_c (linear rows) rows 0:3. In minimal
coordinates (codegen/mechanism.py) every Jacobian is J T and every input (q̲, v̲).

**Derivatives.** J̇_i q̇ is the time derivative of J_i(q(t)) along q̇, at q̈ = 0, of the base-axes
coordinate vector v_i: v̇_i = J_i q̈ + J̇_i q̇ = d/dt [v_i ; ω_i]. From (5.26)'s ingredients, U C_i
(RNEA of the leg inertias alone, a = 0, no gravity) and the moving base frame,

    d/dt(U M_i q̇) at q̈ = 0 = U C_i − v_b ×* (U M_i q̇)
    J̇_i q̇ = I_i⁻¹ (d/dt(ᵇX_iᵀ U M_i q̇) − İ_i v_i),  İ_i = diag(0, Ī̇_i)

(5.26) instead writes −I_i⁻¹(v_i × I_i v_i − ᵇX_iᵀ U C_i), the bias that makes I_i v̇_i + v_i ×* I_i v_i
the leg's wrench as for a rigid body; a leg is not rigid (Ī̇_i ≠ [ω_i×, Ī_i]), so that v̇_i is not the
derivative of v_i. The exact derivative is kept, and Ī̇_i ω_i is an output so that the rate
decomposition (5.40)–(5.43) stays exact (sim_harness/leg_com_oracle.py). With the coordinate
derivative the relative acceleration is ṽ̇_i = p̃̈_i, so (5.29d)'s ω̃_i × ṽ_i term drops out there.
J̇_i^a q̇_ai of (5.28b) is J̇_i q̇ with the base at rest (J_i depends on the joints only).

**Whole body, base CoM anywhere.** The thesis puts the base CoM at the base origin ((5.31b), (5.36)).
Here the base (body 0 with its merged fixed links) has mass m_b, CoM c_b and rotational inertia Ī_b about
c_b, in the base frame, and (5.31b), (5.35)–(5.39) become

    p̃_G = (m_b c_b + Σ m_i p̃_i) / m_G                                                     (5.31b)
    l_G = R_b [m_b v_cb + Σ m_i v_i],  v_cb = v_b + ω_b × c_b                               (5.39b)
    k_G = R_b [Ī_b ω_b + (c_b − p̃_G) × m_b v_cb + Σ (Ī_i ω_i + (p̃_i − p̃_G) × m_i v_i)]     (5.39a)
    Ī_G = R_b [Ī_b + m_b S(d_b)ᵀS(d_b) + Σ (Ī_i + m_i S(d_i)ᵀS(d_i))] R_bᵀ,  d = p̃ − p̃_G   (5.33a)

(with c_b = 0 and the v_b terms that cancel, (5.39) as printed). The centroidal quantities are about the
CoM in world axes (the thesis' CoM frame parallel to the inertial one, ᵇR_G = R_bᵀ; Pinocchio's hg, Ig).

Kernel ``NAME_leg_com(q̲, v̲)`` (dense, column-major), L legs, n_c contacts, n = nv of the minimal
coordinates:

| # | name | size | what | thesis |
|---|------|------|------|--------|
| 0 | m_leg | L | leg masses m_i | (5.15) |
| 1 | p_leg | 3×L | p̃_i, leg CoM in the base frame | (5.12), (5.25) |
| 2 | J_leg | 6L×n | J_i T, leg by leg, rows [v_i; ω_i] | (5.22) |
| 3 | Jdot_v_leg | 6L | J̇_i q̇ | (5.26) |
| 4 | Jdot_v_rel | 6L | J̇_i^a q̇_ai (J̇_i q̇ with the base at rest) | (5.28b) |
| 5 | I_leg | 3×3L | Ī_i about the leg CoM, base axes | (5.23) |
| 6 | Idot_w_leg | 3L | Ī̇_i ω_i, base axes | (5.42a) |
| 7 | hip | 3×L | ᵇp_i1, the leg's first joint in the base frame | (5.11a) |
| 8 | foot | 3×n_c | p̃_ci, the contact sphere centre in the base frame | (5.11) |
| 9 | J_foot | 3n_c×n | R_bᵀ J_c T, contact point velocity, base axes | (5.30a) |
| 10 | Jdot_v_foot | 3n_c | R_bᵀ J̇_c q̇, its inertial acceleration at q̈ = 0, base axes | (5.30b) |
| 11 | R_b | 3×3 | base rotation | |
| 12 | p_G_base | 3 | p̃_G | (5.31b) |
| 13 | I_G | 3×3 | Ī_G about the CoM, world axes | (5.33a) |
| 14 | h_G | 6 | [l_G; k_G] about the CoM, world axes | (5.35), (5.39) |
| 15 | lambda_leg | 3×3L | λ_i = R_i1 λ R_i1ᵀ (only with [leg_design] lambda) | (5.17), (5.18) |

**Design relation.** With [leg_design] lambda = (λ_x, λ_y, λ_z) in the thesis' HAA frame (x along the
first joint's offset to the second, z the first joint's axis, y = z × x; (5.14)–(5.15)), the foot obeys
p̃_ci = λ_i (p̃_i − ᵇp_i1) + ᵇp_i1 (5.17) when the leg is designed by (5.16); for a first joint about the
base x axis, λ_i is (5.18) with its (3,3) entry λ_x sin² q + λ_y cos² q.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import abi
from . import dynamics as dyn
from . import spatial as sp
from .contacts import contact_jdot_v, contact_point
from .errors import WbcgenError
from .kernels import Kernel, to_sx
from .model import RobotModel

OUTPUTS = abi.LEG_COM_OUTPUT_NAMES      # their order is the ABI (codegen/abi.py, wbc_leg_com_outputs)


@dataclass(frozen=True)
class Leg:
    """One leg: the subtree of the base child ``root`` (body indices ``bodies``) holding ``contacts``
    (indices into the spec's contacts); ``columns`` the minimal v indices of its joints."""

    name: str
    root: int
    bodies: tuple[int, ...]
    contacts: tuple[int, ...]
    columns: tuple[int, ...]
    mass: float


@dataclass(frozen=True)
class LegLayout:
    """The legs of a spec and the base's inertia (mass, CoM c_b and rotational inertia about it, base
    frame): the constants the numeric half (sim_harness/leg_com_oracle.py) needs besides the kernel."""

    legs: tuple[Leg, ...]
    base_mass: float
    base_com: np.ndarray          # (3)
    base_inertia: np.ndarray      # (3×3) about base_com, base axes
    design_lambda: tuple[float, float, float] | None

    @property
    def total_mass(self) -> float:
        return self.base_mass + sum(leg.mass for leg in self.legs)


def layout(model: RobotModel, spec, mech) -> LegLayout:
    """The legs of ``spec``'s contacts on ``model`` with ``mech``'s minimal coordinates."""
    roots: dict[int, list[int]] = {}
    for k, c in enumerate(spec.contacts):
        j = model.frame(c.frame).body
        if j == 0:
            raise WbcgenError(spec.path, f"contact '{c.name}'", "is on the base: a leg is a subtree of a base child")
        while model.bodies[j].parent != 0:
            j = model.bodies[j].parent
        roots.setdefault(j, []).append(k)
    col = {i: k for k, i in enumerate(mech.kept_v)}
    legs, covered = [], set()
    for root, contacts in roots.items():
        bodies = model.subtree_of(root)
        covered.update(bodies)
        columns = tuple(col[model.bodies[b].idx_v] for b in bodies if model.bodies[b].idx_v in col)
        legs.append(Leg(name=spec.contacts[contacts[0]].name, root=root, bodies=bodies, contacts=tuple(contacts),
                        columns=columns, mass=sum(model.bodies[b].inertia.mass for b in bodies)))
    light = [g.name for g in legs if not g.mass > 0.0]
    if light:
        raise WbcgenError(spec.path, f"contact '{light[0]}'", "its leg has no mass: no leg CoM (5.12)")
    rest = [model.bodies[b].name for b in range(1, len(model.bodies)) if b not in covered]
    if rest:
        raise WbcgenError(spec.path, "contacts", f"joints {', '.join(rest[:4])} are in no leg: the decomposition "
                          "(5.35) is the base plus the legs (the subtrees of the base children holding a contact)")
    I0 = model.bodies[0].inertia
    lam = spec.raw.get("leg_design", {}).get("lambda")
    return LegLayout(legs=tuple(legs), base_mass=float(I0.mass), base_com=np.array(I0.com, dtype=float),
                     base_inertia=np.array(I0.I_com, dtype=float),
                     design_lambda=None if lam is None else tuple(float(x) for x in lam))


# ---- per leg --------------------------------------------------------------------------------------

def _leg_to_base(model: RobotModel, local, leg: Leg, per_body):
    """Σ_{j∈leg} ᵇX_jᵀ f_j: body-local spatial forces/momenta of the leg summed in the base frame."""
    acc = {j: per_body[j] for j in leg.bodies}
    for j in reversed(leg.bodies[1:]):
        p = model.bodies[j].parent
        acc[p] = sp.add(acc[p], sp.act_force(local[j], acc[j]))
    return sp.act_force(local[leg.root], acc[leg.root])


def leg_inertia(model: RobotModel, local, Ic, leg: Leg):
    """(m_i, p̃_i (3), Ī_i (3×3)): the leg's mass, CoM in the base frame (5.12), (5.25) and rotational
    inertia about it in base axes (5.23), from its composite inertia U M_i Uᵀ carried to the base
    (``Ic`` the composite inertias of dynamics.composite_inertias)."""
    m, h, I_o = sp.act_inertia(local[leg.root], Ic[leg.root])
    c = sp.scale(h, 1.0 / m)
    return m, c, I_o - m * (sp.skew(c) @ sp.skew(c).T)


def leg_base_rows(model: RobotModel, local, Ic, leg: Leg) -> np.ndarray:
    """U M_i (6×nv, rows [force; moment] about the base origin, base axes): the base rows of the mass
    matrix of leg i's inertias alone (5.22) — its composite inertia on the base columns, the leg
    joints' composite forces carried to the base on theirs, zero elsewhere."""
    out = np.full((6, model.nv), 0.0, dtype=object)
    m, h, I_o = sp.act_inertia(local[leg.root], Ic[leg.root])
    Sh = sp.skew(h)
    out[0:3, 0:3] = sp.const(m * np.eye(3))
    out[0:3, 3:6] = -Sh
    out[3:6, 0:3] = Sh
    out[3:6, 3:6] = I_o
    for j in leg.bodies:
        b = model.bodies[j]
        F = sp.inertia_times_motion(Ic[j], dyn.motion_subspace(b, 1.0))
        k = j
        while k != 0:
            F = sp.act_force(local[k], F)
            k = model.bodies[k].parent
        out[0:3, b.idx_v], out[3:6, b.idx_v] = F
    return out


def leg_jacobian(A, m, c, I_inv) -> np.ndarray:
    """J_i (6×nv) of (5.22): I_i⁻¹ ᵇX_iᵀ A with A = U M_i — rows [CoM velocity; Ī_i⁻¹ (n − c × f)]."""
    out = np.empty(A.shape, dtype=object)
    for k in range(A.shape[1]):
        f, n = A[0:3, k], A[3:6, k]
        out[0:3, k] = sp.scale(f, 1.0 / m)
        out[3:6, k] = I_inv @ (n - sp.cross(c, f))
    return out


def _inertia_rate_times(model, local, leg, rel_vel, w):
    """İ_o w (3): the rate of the leg's rotational inertia about the base origin (base axes) under the
    joints' motion, applied to w. With ᵇI_j = ᵇX_jᵀ I_j ʲX_b and ṽ_j body j's velocity relative to the
    base (body coordinates), d/dt ᵇI_j = ᵇX_jᵀ (ṽ_j ×* I_j − I_j ṽ_j ×) ʲX_b: (0, w) carried down the
    leg, the bracket per body, the sum carried back up (vector operations only)."""
    m_w, g = {}, {}
    for j in leg.bodies:
        up = (sp.zeros3(), w) if j == leg.root else m_w[model.bodies[j].parent]
        m_w[j] = sp.inv_act_motion(local[j], up)
        I_j = dyn.body_inertia(model.bodies[j])
        a = sp.cross_force(rel_vel[j], sp.inertia_times_motion(I_j, m_w[j]))
        b = sp.inertia_times_motion(I_j, sp.cross_motion(rel_vel[j], m_w[j]))
        g[j] = (a[0] - b[0], a[1] - b[1])
    return _leg_to_base(model, local, leg, g)[1]


def contact_leg_coms(model: RobotModel, lay: LegLayout, n_contacts: int, local) -> list:
    """p̃_i of each contact's leg (5.12), in contact order, at the placements ``local`` (SX or floats)."""
    Ic = dyn.composite_inertias(model, local)
    leg_of = {k: leg for leg in lay.legs for k in leg.contacts}
    return [leg_inertia(model, local, Ic, leg_of[k])[1] for k in range(n_contacts)]


@dataclass
class LegState:
    """Leg i at (q, v), full coordinates: mass, CoM, inertia and its inverse, J_i (6×nv), J_i v,
    J̇_i v, the momentum h_i = [l_i; k_i] about the leg CoM (base axes) and Ī̇_i ω_i."""

    m: float
    c: np.ndarray
    I: np.ndarray
    J: np.ndarray
    Jv: np.ndarray
    Jdot_v: np.ndarray
    h: np.ndarray
    Idot_w: np.ndarray


def leg_states(model: RobotModel, lay: LegLayout, qs, vs, local=None) -> list[LegState]:
    """Every leg's LegState at the tree configuration ``qs`` and velocity ``vs`` (full coordinates)."""
    local = dyn.placements(model, qs) if local is None else local
    Ic = dyn.composite_inertias(model, local)
    zero = [0.0] * model.nv
    vel, acc = dyn.forward_pass(model, qs, vs, zero, None, local)
    rel = [0.0] * 6 + list(vs[6:])
    rel_vel, _ = dyn.forward_pass(model, qs, rel, zero, None, local)
    inert = [dyn.body_inertia(b) for b in model.bodies]
    bias = [sp.add(sp.inertia_times_motion(I, acc[i]), sp.cross_force(vel[i], sp.inertia_times_motion(I, vel[i])))
            for i, I in enumerate(inert)]
    v_arr = np.array(list(vs), dtype=object)
    v_b = (sp.vec(vs[0], vs[1], vs[2]), sp.vec(vs[3], vs[4], vs[5]))
    out = []
    for leg in lay.legs:
        m, c, I = leg_inertia(model, local, Ic, leg)
        I_inv = sp.inverse3(I)
        A = leg_base_rows(model, local, Ic, leg)
        J = leg_jacobian(A, m, c, I_inv)
        h_o = A @ v_arr                                        # [l; n_o] about the base origin
        l, n_o = h_o[0:3], h_o[3:6]
        C_o = _leg_to_base(model, local, leg, bias)            # U C_i
        turn = sp.cross_force(v_b, (l, n_o))                   # the base frame turns under the momentum
        dl, dn_o = C_o[0] - turn[0], C_o[1] - turn[1]
        c_dot = (A[0:3, 6:] @ v_arr[6:]) * (1.0 / m)           # the CoM's velocity relative to the base
        k = n_o - sp.cross(c, l)
        dk = dn_o - sp.cross(c_dot, l) - sp.cross(c, dl)
        w = I_inv @ k
        cw, dcw = c @ w, c_dot @ w
        Idot_w = (_inertia_rate_times(model, local, leg, rel_vel, w)
                  - m * (sp.scale(w, 2.0 * (c @ c_dot)) - sp.scale(c_dot, cw) - sp.scale(c, dcw)))
        Jdot_v = np.concatenate([sp.scale(dl, 1.0 / m), I_inv @ (dk - Idot_w)])
        out.append(LegState(m=m, c=c, I=I, J=J, Jv=np.concatenate([sp.scale(l, 1.0 / m), w]), Jdot_v=Jdot_v,
                            h=np.concatenate([l, k]), Idot_w=Idot_w))
    return out


def design_lambda(model: RobotModel, leg: Leg, lam, local) -> np.ndarray:
    """λ_i = R_i1 λ R_i1ᵀ (3×3, base axes) of (5.17): λ = diag(λ_x, λ_y, λ_z) in the thesis' frame of the
    leg's first joint (x along its offset to the second joint, z its axis) (5.14)–(5.15), R_i1 the first
    body's rotation in the base frame; (5.18) for a first joint about the base x axis."""
    first = model.bodies[leg.root]
    second = next((j for j in leg.bodies if model.bodies[j].parent == leg.root), None)
    z = np.asarray(first.axis, dtype=float)
    x = None if second is None else np.asarray(model.bodies[second].placement.p, dtype=float)
    if x is None or np.linalg.norm(x) < 1e-9 or abs(x @ z) > 1e-9 * np.linalg.norm(x):
        raise WbcgenError(model.source, f"joint '{first.name}'", "[leg_design] lambda needs the next joint offset "
                          "perpendicular to this joint's axis (the thesis' HAA frame x axis, (5.14))")
    x = x / np.linalg.norm(x)
    F = np.column_stack([x, np.cross(z, x), z])               # thesis HAA axes in the first body's frame
    lam_body = sp.const(F @ np.diag(np.asarray(lam, dtype=float)) @ F.T)
    R = local[leg.root][0]
    return R @ lam_body @ R.T


# ---- whole body -----------------------------------------------------------------------------------

def whole_body(lay: LegLayout, legs: list[LegState], R_b, vs):
    """(p̃_G (3), Ī_G (3×3, world axes), h_G = [l_G; k_G] (6, world axes, about the CoM)) from the base
    and the legs: (5.31b), (5.33a), (5.35)–(5.39), generalised to a base CoM c_b off the base origin."""
    m_b, c_b, I_b = lay.base_mass, sp.const(lay.base_com), sp.const(lay.base_inertia)
    m_G = lay.total_mass
    pG = sp.scale(sp.scale(c_b, m_b) + sum((sp.scale(s.c, s.m) for s in legs), sp.zeros3()), 1.0 / m_G)

    def shifted(m, d):
        return m * (sp.skew(d) @ sp.skew(d).T)

    d_b = c_b - pG
    I_G = I_b + shifted(m_b, d_b)
    for s in legs:
        I_G = I_G + s.I + shifted(s.m, s.c - pG)
    v_b, w_b = sp.vec(vs[0], vs[1], vs[2]), sp.vec(vs[3], vs[4], vs[5])
    l_b = sp.scale(v_b + sp.cross(w_b, c_b), m_b)
    l = l_b + sum((s.h[0:3] for s in legs), sp.zeros3())
    k = I_b @ w_b + sp.cross(d_b, l_b)
    for s in legs:
        k = k + s.h[3:6] + sp.cross(s.c - pG, s.h[0:3])
    return pG, R_b @ I_G @ R_b.T, np.concatenate([R_b @ l, R_b @ k])


# ---- kernel ---------------------------------------------------------------------------------------

def build_leg_com_kernel(model: RobotModel, mech, name: str, spec) -> Kernel:
    """``{name}_leg_com(q̲, v̲)`` with the outputs of the module docstring's table."""
    lay = layout(model, spec, mech)
    q = ca.SX.sym("q", mech.nq)
    v = ca.SX.sym("v", mech.nv)
    qs = mech.q_full([q[i] for i in range(mech.nq)])
    vs = mech.v_full([v[i] for i in range(mech.nv)])
    rest = mech.v_full([0.0] * 6 + [v[i] for i in range(6, mech.nv)])
    T = ca.DM(mech.T)
    local = dyn.placements(model, qs)
    R_b, p_b = local[0]
    legs = leg_states(model, lay, qs, vs, local)
    legs_rel = leg_states(model, lay, qs, rest, local)
    oMi = dyn.world_placements(model, qs, local)
    feet = []
    for c in spec.contacts:
        R_f, p_f = dyn.frame_placement_world(model, oMi, model.frame(c.frame))
        feet.append(to_sx(R_b.T @ (p_f + R_f @ sp.const(np.asarray(c.offset, dtype=float)) - p_b)))
    J_c = [ca.mtimes(to_sx(contact_point(model, qs, c)[2]), T) for c in spec.contacts]   # (5.20): J_c T
    Jdv_c = [contact_jdot_v(q, v, ca.mtimes(J, v)) for J in J_c]
    Rt = to_sx(R_b.T)
    pG, I_G, h_G = whole_body(lay, legs, R_b, vs)
    exprs = [to_sx(np.array([s.m for s in legs], dtype=object)),
             ca.horzcat(*[to_sx(s.c) for s in legs]),
             ca.vertcat(*[ca.mtimes(to_sx(s.J), T) for s in legs]),
             ca.vertcat(*[to_sx(s.Jdot_v) for s in legs]),
             ca.vertcat(*[to_sx(s.Jdot_v) for s in legs_rel]),
             ca.horzcat(*[to_sx(s.I) for s in legs]),
             ca.vertcat(*[to_sx(s.Idot_w) for s in legs]),
             ca.horzcat(*[to_sx(local[leg.root][1]) for leg in lay.legs]),
             ca.horzcat(*feet),
             ca.vertcat(*[ca.mtimes(Rt, J) for J in J_c]),
             ca.vertcat(*[ca.mtimes(Rt, a) for a in Jdv_c]),
             to_sx(R_b), to_sx(pG), to_sx(I_G), to_sx(h_G)]
    if lay.design_lambda is not None:
        exprs.append(ca.horzcat(*[to_sx(design_lambda(model, leg, lay.design_lambda, local)) for leg in lay.legs]))
    else:
        exprs.append(ca.SX(3, 0))
    exprs = [ca.densify(e) for e in ca.cse(exprs)]
    f = ca.Function(f"{name}_leg_com", [q, v], exprs, ["q", "v"], list(OUTPUTS))
    return Kernel(f, "leg CoMs, their Jacobians and the base + legs centroidal decomposition (5.11)-(5.43)")
