"""Centroidal quantities from the joint-space dynamics (thesis §2.1.5).

Sizes: p_G (3); A_G (6×nv); Ȧ_G v (6); I_G (6×6); J_G (6×nv). Rows [linear; angular] about the CoM
with world-aligned axes — Pinocchio's ``Ag``, ``dAg·v`` and ``Ig`` (docs/design.md §3).

- (2.36)–(2.37): the CoM from the base composite inertia I_b^C = U M Uᵀ, p_G = p_b + R_b h_b/m_G;
- (2.34): A_G = ¹X_Gᵀ U M — the base rows of M carried to the CoM;
- (2.41): Ȧ_G v = ¹X_Gᵀ U C — the same for the velocity-product terms of RNEA (no gravity);
- (2.44): J_G = I_G⁻¹ A_G with I_G = ᵇX_Gᵀ I_b^C ᵇX_G.
"""
from __future__ import annotations

import numpy as np

from . import dynamics as dyn
from . import spatial as sp
from .model import RobotModel


def base_composite(model: RobotModel, q):
    """(oM_b, I_b^C): the base placement and the whole robot's inertia in the base frame (2.36)."""
    local = dyn.placements(model, q)
    return local[0], dyn.composite_inertias(model, local)[0]


def com(model: RobotModel, q):
    """p_G (3), world, from (2.37): ¹p_G = h_b / m_G."""
    (R0, p0), (m, h, _) = base_composite(model, q)
    return p0 + R0 @ (h * (1.0 / m))


def to_centroid(oMb, Ib, base_rows):
    """¹X_Gᵀ applied to each column of ``base_rows`` (6×k, base wrenches [f; n] in the base frame),
    given the base placement oM_b and composite inertia I_b^C: the same wrenches about the CoM, world
    axes — the product of (2.34), (2.41), (2.42)."""
    (R0, _), (m, h, _) = oMb, Ib
    c = h * (1.0 / m)
    out = np.empty(base_rows.shape, dtype=object)
    for k in range(base_rows.shape[1]):
        f, n = base_rows[0:3, k], base_rows[3:6, k]
        out[0:3, k] = R0 @ f
        out[3:6, k] = R0 @ (n - sp.cross(c, f))
    return out


def centroidal_map(model: RobotModel, q):
    """A_G (6×nv) by (2.34): A_G = ¹X_Gᵀ U M."""
    local = dyn.placements(model, q)
    M, Ic = dyn.crba(model, q, local)
    return to_centroid(local[0], Ic[0], M[0:6, :])


def centroidal_bias(model: RobotModel, q, v):
    """Ȧ_G v (6) by (2.41): ¹X_Gᵀ U C, C the velocity terms of RNEA."""
    local = dyn.placements(model, q)
    C = dyn.rnea(model, q, v, np.zeros(model.nv), gravity=None, local=local)
    Ib = dyn.composite_inertias(model, local)[0]
    return to_centroid(local[0], Ib, C[0:6].reshape(6, 1))[:, 0]


def centroidal_inertia(model: RobotModel, q, oMb=None, Ib=None):
    """I_G (6×6): [[m 1, 0], [0, Ī_G]], Ī_G the rotational inertia about the CoM in world axes."""
    if oMb is None:
        oMb, Ib = base_composite(model, q)
    (R0, _), (m, h, I_o) = oMb, Ib
    c = h * (1.0 / m)
    I_c = I_o - m * (sp.skew(c) @ sp.skew(c).T)
    out = np.full((6, 6), 0.0, dtype=object)
    out[0:3, 0:3] = sp.const(m * np.eye(3))
    out[3:6, 3:6] = R0 @ I_c @ R0.T
    return out


def centroidal_jacobian(model: RobotModel, q):
    """J_G (6×nv) by (2.44): I_G⁻¹ A_G — rows [CoM velocity; average angular velocity]."""
    local = dyn.placements(model, q)
    M, Ic = dyn.crba(model, q, local)
    A = to_centroid(local[0], Ic[0], M[0:6, :])
    I_G = centroidal_inertia(model, q, local[0], Ic[0])
    m = I_G[0, 0]
    out = np.empty(A.shape, dtype=object)
    out[0:3, :] = A[0:3, :] * (1.0 / m)
    out[3:6, :] = sp.inverse3(I_G[3:6, 3:6]) @ A[3:6, :]
    return out


def _momenta_to_base(model: RobotModel, local, per_body):
    """Σ_j ʲX_bᵀ f_j: spatial forces/momenta of every body (local coordinates) summed in the base frame."""
    acc = list(per_body)
    for i in range(len(model.bodies) - 1, 0, -1):
        p = model.bodies[i].parent
        acc[p] = sp.add(acc[p], sp.act_force(local[i], acc[i]))
    return acc[0]


def leg_momentum(model: RobotModel, q, rates, keep):
    """Table 4.1(a): Q_r q̇_r of (4.3) — the centroidal momentum [l; k] (world axes, about the CoM) of the
    joint rates ``rates`` (nv) restricted to the v indices in ``keep`` (the legs; the base and the wheels
    at rest): v_j = ʲX_p v_p + Φ_j q̇_j, E = Σ ʲX_bᵀ I_j v_j, Q_r q̇_r = ᵇX_Gᵀ E. Equals A_G[:, keep] q̇."""
    local = dyn.placements(model, q)
    masked = [rates[k] if k in keep else 0.0 for k in range(model.nv)]
    vel, _ = dyn.forward_pass(model, q, masked, [0.0] * model.nv, None, local)
    E = _momenta_to_base(model, local, [sp.inertia_times_motion(dyn.body_inertia(b), vel[i])
                                        for i, b in enumerate(model.bodies)])
    Ib = dyn.composite_inertias(model, local)[0]
    return to_centroid(local[0], Ib, np.array([list(E[0]) + list(E[1])], dtype=object).T)[:, 0]


def leg_momentum_rate(model: RobotModel, q, v, accels, keep, local=None):
    """Table 4.1(b): (Q_r q̈_r, ¹X_Gᵀ B) of (4.10). e_j = ʲX_p e_p + Φ_j q̈_j with the base and the
    wheels not accelerating (``accels`` restricted to ``keep``), E = Σ ʲX_bᵀ I_j e_j; b_j = ʲX_p b_p +
    v_j × Φ_j q̇_j, B = v_1 ×* I_1 v_1 + Σ ʲX_bᵀ (I_j b_j + v_j ×* I_j v_j) with the full v. Both carried
    to the CoM by ᵇX_Gᵀ: Q_r q̈_r = A_G[:, keep] q̈, ¹X_Gᵀ B = Ȧ_G v (the thesis' Q_bias is
    v_G × I_G v_G − ¹X_Gᵀ B in its spatial-velocity convention)."""
    local = dyn.placements(model, q) if local is None else local
    masked = [accels[k] if k in keep else 0.0 for k in range(model.nv)]
    zero = [0.0] * model.nv
    _, e = dyn.forward_pass(model, q, zero, masked, None, local)
    vel, b = dyn.forward_pass(model, q, v, zero, None, local)
    inert = [dyn.body_inertia(body) for body in model.bodies]
    E = _momenta_to_base(model, local, [sp.inertia_times_motion(I, e[i]) for i, I in enumerate(inert)])
    B = _momenta_to_base(model, local, [sp.add(sp.inertia_times_motion(I, b[i]),
                                                sp.cross_force(vel[i], sp.inertia_times_motion(I, vel[i])))
                                         for i, I in enumerate(inert)])
    Ib = dyn.composite_inertias(model, local)[0]
    cols = np.array([list(E[0]) + list(E[1]), list(B[0]) + list(B[1])], dtype=object).T
    out = to_centroid(local[0], Ib, cols)
    return out[:, 0], out[:, 1]
