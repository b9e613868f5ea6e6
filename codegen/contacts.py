"""Contact kinematics (thesis §2.1.2–2.1.3), symbolic.

Sizes: per contact p_c (3), R_c (3×3, columns [t_c, b_c, u_c]), J_c (3×nv), J̇_c v (3).

- Wheel (2.13)–(2.16): z_w is the wheel axis in the world; the contact is the lowest point of the wheel
  in its median plane, z_c = unit(e_z − (e_z·z_w) z_w) (the same vector as (2.14)), p_c = p_w − r z_c;
  R_c = [x_c = z_w × z_c, y_c = z_w, z_c] (2.16a).
- J_c is the velocity of the wheel's material point at p_c (2.17a)–(2.20): J_c = J_w,lin − S(p_c − p_w) J_w,ang.
- J̇_c v = d/dt (J_c(q) v) at q̈ = 0 (2.17b): taken as a directional derivative of J_c(q) v along the
  configuration rate q̇(q, v) — exact, including the motion of the contact point over the wheel.
- Point (a foot): a sphere of radius r centred at c = p_f + R_f o (o the spec's ``offset`` in the frame).
  The contact point is the sphere's lowest point in the world, p_c = c − r e_z, on flat ground of normal
  e_z, R_c = 1. J_c is the velocity of the foot's material point at p_c, as for a wheel:
  J_c = J_f,lin − S(p_c − p_f) J_f,ang, and J̇_c v = d/dt (J_c(q) v) at q̈ = 0 (the same directional
  derivative, exact including the motion of p_c over the sphere). The choice, and not the sphere
  centre's Jacobian (the time derivative of the geometric lowest point): no slip holds at the material
  point, so the constraint J_c q̇ = 0 lets the foot roll on its sphere as a real foot and MuJoCo's
  contact do; with the centre's Jacobian the controller would forbid the roll the physics allows, and
  the unobserved roll lets the feet creep (2 cm/s on solo12 standing, a fall after 2 s). A radius of 0
  and no offset is the frame origin (the two coincide).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from . import dynamics as dyn
from . import spatial as sp


def configuration_rate(q, v):
    """q̇ (nq) from v: ṗ = R v_lin, quaternion rate ½ q ⊗ (ω, 0) (x, y, z, w order), joint rates."""
    R = sp.quaternion_rotation(q[3], q[4], q[5], q[6])
    xyz = sp.vec(q[3], q[4], q[5])
    w = sp.vec(v[3], v[4], v[5])
    qv = (sp.scale(w, q[6]) + sp.cross(xyz, w)) * 0.5
    qs = -0.5 * (xyz @ w)
    out = list(R @ sp.vec(v[0], v[1], v[2])) + list(qv) + [qs] + list(v[6:])
    return out


def contact_point(model, qs, contact):
    """(p_c, R_c, J_c) of one spec contact at configuration ``qs`` (list of SX scalars)."""
    frame = model.frame(contact.frame)
    oMi = dyn.world_placements(model, qs)
    R_w, p_w = dyn.frame_placement_world(model, oMi, frame)
    J6 = dyn.frame_jacobian(model, qs, frame)
    if contact.type != "wheel":
        r = R_w @ sp.const(np.asarray(contact.offset, dtype=float)) - sp.const(np.array([0.0, 0.0, contact.radius]))
        J = J6[0:3, :] - sp.skew(r) @ J6[3:6, :]
        return p_w + r, sp.const(np.eye(3)), J
    axis = np.asarray(contact.axis, dtype=float)
    z_w = R_w @ sp.const(axis / np.linalg.norm(axis))
    u = sp.vec(0.0, 0.0, 1.0) - sp.scale(z_w, z_w[2])
    norm = ca.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    z_c = sp.scale(u, 1.0 / norm)
    r = sp.scale(z_c, -contact.radius)
    J = J6[0:3, :] - sp.skew(r) @ J6[3:6, :]
    R_c = np.column_stack([sp.cross(z_w, z_c), z_w, z_c])
    return p_w + r, R_c, J


def contact_jdot_v(q_sym, v_sym, J_times_v):
    """J̇ v = ∂(J(q) v)/∂q · q̇(q, v), with J(q) v an SX column of q_sym and v_sym."""
    qs = [q_sym[i] for i in range(q_sym.numel())]
    vs = [v_sym[i] for i in range(v_sym.numel())]
    qdot = ca.vertcat(*configuration_rate(qs, vs))
    return ca.jtimes(J_times_v, q_sym, qdot)


def contact_stack(model, q, v, contacts, mech=None):
    """Per contact, as SX: (p_c, R_c, J_c, J̇_c v) for SX symbols q (nq) and v (nv) — or, with a
    codegen/mechanism.py Mechanism, for the minimal q̲, v̲: J_c T and J̇_c v at q_full(q̲), T v̲ (5.20)."""
    from .kernels import to_sx
    if mech is None:
        qs = [q[i] for i in range(q.numel())]
        T = None
    else:
        qs = mech.q_full([q[i] for i in range(q.numel())])
        T = ca.DM(mech.T)
    vs = ca.vertcat(*[v[i] for i in range(v.numel())])
    out = []
    for c in contacts:
        p_c, R_c, J = contact_point(model, qs, c)
        Jsx = to_sx(J) if T is None else ca.mtimes(to_sx(J), T)
        out.append((to_sx(p_c), to_sx(R_c), Jsx, contact_jdot_v(q, v, ca.mtimes(Jsx, vs))))
    return out


def build_contact_kernel(model, name, spec):
    """``NAME_contacts(q, v)`` -> p_c (3×n_c), J_c (3n_c×nv), J̇_c v (3n_c), and the decomposition of
    (2.21)–(2.22): L (3n_c × (nv − n_w)), the columns of J_c of the base and the leg joints, and
    L_w (3n_c × n_w), those of the wheel joints (block-diagonal for wheels on separate legs)."""
    from .kernels import Kernel
    q = ca.SX.sym("q", model.nq)
    v = ca.SX.sym("v", model.nv)
    stack = contact_stack(model, q, v, spec.contacts)
    pts, bias = [s[0] for s in stack], [s[3] for s in stack]
    Jc = ca.vertcat(*[s[2] for s in stack])
    by_name = {b.name: b for b in model.joints}
    wheels = [by_name[c.wheel_joint].idx_v for c in spec.contacts if c.type == "wheel"]
    others = [k for k in range(model.nv) if k not in wheels]
    L = Jc[:, others]
    L_w = Jc[:, wheels] if wheels else ca.SX(Jc.size1(), 0)
    outs = [ca.horzcat(*pts), Jc, ca.vertcat(*bias), L, L_w]
    f = ca.Function(f"{name}_contacts", [q, v], [ca.densify(e) for e in ca.cse(outs)], ["q", "v"],
                    ["p_c", "Jc", "Jc_dot_v", "L", "L_w"])
    return Kernel(f, "contact points, J_c, J̇_c v and the decomposition L, L_w (2.13)-(2.24)")
