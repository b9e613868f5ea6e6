"""Floating-base kinematics and dynamics, scalar-generic (thesis §2.1.4, (2.4), (2.11), (2.25)–(2.29)).

Sizes: q (nq), v (nv), a (nv); M (nv×nv); τ, C+G, G (nv). Joint and body indices are those of
:class:`codegen.model.RobotModel`. All spatial quantities are in body-local coordinates, [linear; angular].

- :func:`rnea` — recursive Newton–Euler (Luh 1980, Featherstone 2008 Table 5.1): τ = M a + C + G.
- :func:`crba` — composite-rigid-body algorithm (Walker 1982): M = Σ J_iᵀ I_i J_i (2.29a).
- :func:`frame_jacobian` — LOCAL_WORLD_ALIGNED frame Jacobian, rows [linear; angular] (6×nv).
- :func:`frame_jdot_v` — classical acceleration of a frame at zero joint acceleration, J̇ v (6).
"""
from __future__ import annotations

import numpy as np

from . import spatial as sp
from .model import Body, Frame, RobotModel

GRAVITY = (0.0, 0.0, -9.81)


def base_placement(q):
    """oM_b from q[0:7] = [p (3), quaternion (x, y, z, w)]."""
    return (sp.quaternion_rotation(q[3], q[4], q[5], q[6]), sp.vec(q[0], q[1], q[2]))


def joint_placement(body: Body, qi):
    """ᵖM_i(q_i): parent body frame → body frame, the placement then the joint's own motion."""
    X0 = sp.placement(sp.const(body.placement.R), sp.const(body.placement.p))
    if body.jtype == "prismatic":
        Xj = (sp.const(np.eye(3)), sp.scale(body.axis, qi))
    else:
        Xj = (sp.axis_rotation(body.axis, sp.cos(qi), sp.sin(qi)), sp.zeros3())
    return sp.compose(X0, Xj)


def motion_subspace(body: Body, rate):
    """Φ_i q̇_i of (2.4): [0; a] q̇ for revolute joints, [a; 0] q̇ for prismatic ones."""
    a = sp.scale(body.axis, rate)
    return (a, sp.zeros3()) if body.jtype == "prismatic" else (sp.zeros3(), a)


def project(body: Body, f):
    """Φ_iᵀ f: the joint's component of a spatial force."""
    part = f[0] if body.jtype == "prismatic" else f[1]
    return sp.lincomb([(float(body.axis[k]), part[k]) for k in range(3)])


def body_inertia(body: Body):
    I = body.inertia
    return sp.inertia_from_body(I.mass, I.com, I.I_com)


def placements(model: RobotModel, q):
    """ᵖM_i for every body (the base's entry is oM_b)."""
    out = [base_placement(q)]
    for b in model.joints:
        out.append(joint_placement(b, q[b.idx_q]))
    return out


def world_placements(model: RobotModel, q, local=None):
    """oM_i for every body."""
    local = placements(model, q) if local is None else local
    out = [local[0]]
    for i, b in enumerate(model.bodies[1:], start=1):
        out.append(sp.compose(out[b.parent], local[i]))
    return out


def frame_placement_world(model: RobotModel, oMi, frame: Frame):
    P = frame.placement
    return sp.compose(oMi[frame.body], sp.placement(sp.const(P.R), sp.const(P.p)))


def forward_pass(model: RobotModel, q, v, a, gravity=None, local=None):
    """Body velocities v_i (2.4) and accelerations a_i (2.11) in local coordinates.

    With ``gravity`` set, the base acceleration carries −g (the usual RNEA offset)."""
    local = placements(model, q) if local is None else local
    R0 = local[0][0]
    a0_lin = sp.vec(a[0], a[1], a[2])
    if gravity is not None:
        a0_lin = a0_lin - R0.T @ sp.const(gravity)
    vel = [(sp.vec(v[0], v[1], v[2]), sp.vec(v[3], v[4], v[5]))]
    acc = [(a0_lin, sp.vec(a[3], a[4], a[5]))]
    for i, b in enumerate(model.bodies[1:], start=1):
        X = local[i]
        vj = motion_subspace(b, v[b.idx_v])
        vi = sp.add(sp.inv_act_motion(X, vel[b.parent]), vj)
        ai = sp.add(sp.inv_act_motion(X, acc[b.parent]), motion_subspace(b, a[b.idx_v]))
        ai = sp.add(ai, sp.cross_motion(vi, vj))
        vel.append(vi)
        acc.append(ai)
    return vel, acc


def body_force(body: Body, vel, acc):
    """f_i = I_i a_i + v_i ×* I_i v_i (Featherstone 2008 (5.9)), formed as Newton–Euler about the
    body's CoM c, which needs fewer products than the spatial-inertia form when c and I_c are sparse
    constants (they are the URDF's numbers):

        a_c = a_lin + ω × v_lin + ω̇ × c + ω × (ω × c)   (classical acceleration of the CoM)
        f   = [m a_c ;  I_c ω̇ + ω × (I_c ω) + c × m a_c]  (force, and moment about the body origin)."""
    I = body.inertia
    if I.mass == 0.0:
        return (sp.zeros3(), sp.zeros3())
    c, Ic = sp.const(I.com), sp.const(I.I_com)
    vl, w = vel
    al, wd = acc
    F = sp.scale(al + sp.cross(w, vl) + sp.cross(wd, c) + sp.cross(w, sp.cross(w, c)), I.mass)
    return (F, Ic @ wd + sp.cross(w, Ic @ w) + sp.cross(c, F))


def rnea(model: RobotModel, q, v, a, gravity=GRAVITY, local=None):
    """Inverse dynamics τ = M(q) a + C(q, v) + G(q) (2.25) by RNEA; ``gravity=None`` drops G.

    The first six entries are the base wrench [force; moment] in the base frame."""
    local = placements(model, q) if local is None else local
    vel, acc = forward_pass(model, q, v, a, gravity, local)
    forces = [body_force(b, vel[i], acc[i]) for i, b in enumerate(model.bodies)]
    tau = np.empty(model.nv, dtype=object)
    for i in range(len(model.bodies) - 1, 0, -1):
        b = model.bodies[i]
        tau[b.idx_v] = project(b, forces[i])
        forces[b.parent] = sp.add(forces[b.parent], sp.act_force(local[i], forces[i]))
    tau[0:3], tau[3:6] = forces[0]
    return tau


def composite_inertias(model: RobotModel, local):
    """I_i^C, the inertia of the sub-tree c*(i) in body i's frame (CRBA's backward pass)."""
    Ic = [body_inertia(b) for b in model.bodies]
    for i in range(len(model.bodies) - 1, 0, -1):
        p = model.bodies[i].parent
        Ic[p] = sp.add_inertia(Ic[p], sp.act_inertia(local[i], Ic[i]))
    return Ic


def crba(model: RobotModel, q, local=None):
    """Joint-space inertia M(q) (nv×nv, (2.29a)) by CRBA, and the composite inertias I_i^C."""
    local = placements(model, q) if local is None else local
    Ic = composite_inertias(model, local)
    nv = model.nv
    M = np.full((nv, nv), 0.0, dtype=object)
    m, h, I_o = Ic[0]
    Sh = sp.skew(h)
    M[0:3, 0:3] = sp.const(m * np.eye(3))
    M[0:3, 3:6] = -Sh
    M[3:6, 0:3] = Sh
    M[3:6, 3:6] = I_o
    for i, b in enumerate(model.bodies[1:], start=1):
        F = sp.inertia_times_motion(Ic[i], motion_subspace(b, 1.0))
        M[b.idx_v, b.idx_v] = project(b, F)
        j = i
        while model.bodies[j].parent > 0:
            F = sp.act_force(local[j], F)
            j = model.bodies[j].parent
            M[model.bodies[j].idx_v, b.idx_v] = M[b.idx_v, model.bodies[j].idx_v] = project(model.bodies[j], F)
        F = sp.act_force(local[j], F)
        M[0:3, b.idx_v], M[3:6, b.idx_v] = F
        M[b.idx_v, 0:3], M[b.idx_v, 3:6] = F
    return M, Ic


def frame_jacobian(model: RobotModel, q, frame: Frame):
    """⁰J_f (6×nv), LOCAL_WORLD_ALIGNED: rows [linear velocity of the frame origin; angular velocity],
    world axes — column k is the frame's twist when v = e_k."""
    oMi = world_placements(model, q)
    pf = frame_placement_world(model, oMi, frame)[1]
    J = np.full((6, model.nv), 0.0, dtype=object)
    R0, p0 = oMi[0]
    for k in range(3):
        J[0:3, k] = R0[:, k]
        J[0:3, 3 + k] = sp.cross(R0[:, k], pf - p0)
        J[3:6, 3 + k] = R0[:, k]
    j = frame.body
    while j > 0:
        b = model.bodies[j]
        Rj, pj = oMi[j]
        axis = Rj @ sp.const(b.axis)
        if b.jtype == "prismatic":
            J[0:3, b.idx_v] = axis
        else:
            J[0:3, b.idx_v] = sp.cross(axis, pf - pj)
            J[3:6, b.idx_v] = axis
        j = b.parent
    return J


def frame_jdot_v(model: RobotModel, q, v, frame: Frame):
    """J̇_f v (6): the frame's classical acceleration at zero joint acceleration, LOCAL_WORLD_ALIGNED:
    [R_f (a_lin + ω × v_lin); R_f ω̇] with a = (a_lin, ω̇) the spatial bias acceleration (2.11)."""
    local = placements(model, q)
    vel, acc = forward_pass(model, q, v, np.zeros(model.nv), None, local)
    P = sp.placement(sp.const(frame.placement.R), sp.const(frame.placement.p))
    vf = sp.inv_act_motion(P, vel[frame.body])
    af = sp.inv_act_motion(P, acc[frame.body])
    Rf = frame_placement_world(model, world_placements(model, q, local), frame)[0]
    return np.concatenate([Rf @ (af[0] + sp.cross(vf[1], vf[0])), Rf @ af[1]])
