"""Motion generators of thesis ch. 4 for wheeled robots, symbolic: ``NAME_motion(q, v, r_vel, r_acc)``.

Both generators find the desired whole-body motion from the actual state and the references by one
linear system whose matrix and right-hand sides are generated here (CasADi SX), and whose solution is
numeric (runtime_c/src/wbc_motion.c: LU for the square whole-body system, an equality-constrained
least-squares solve for the wheel generator).

Unknowns, N = n + 6 (n = nv):  Υ = [ṗ_G (3, world), ω_G (3, world), v (n, Pinocchio's order)] at the
velocity level and Υ̇ = [p̈_G, ω̇_G, v̇] at the acceleration level. ω_G is the centroidal average angular
velocity Ī_G⁻¹ k_G and ω̇_G stands for Ī_G⁻¹ k̇_G (the İ_G ω_G term is neglected, the convention of the
centroidal task J_G of the tick). v̇ of the free-flyer is the rate of its base-frame components.

References (the inputs), n each:  r = [ṗ_G^ref x, y (2) | p̃̇_G[z]^ref (1, CoM height above the base
along z_b) | ω_b^ref (3, base frame) | q̇_j^ref (n − 6, one per joint)], and r_acc the same one
derivative higher.

Whole-body generator (§4.3), Ω Υ = b, rows (4.24)–(4.28):
  momentum model (4.3)/(4.10), premultiplied by I_G⁻¹:  [ṗ_G; ω_G] − J_G v = 0          (6)
                                                     [p̈_G; ω̇_G] − J_G v̇ = J̇_G v
      (the columns of J_G are the Q_b, Q_r, Q_w of (4.4), (4.23); the bias Ȧ_G v is ¹X_Gᵀ B of the
      recursion of Table 4.1(b), centroidal.leg_momentum_rate)
  wheel-centre model (4.20)–(4.22), one row per wheel: S_x J̃_w v = 0 ; S_x J̃_w v̇ = −S_x J̃̇_w v  (n_w)
  contact constraint (2.23b)/(2.24c):                 J_c v = 0 ; J_c v̇ = −J̇_c v          (3 n_c)
  CoM forward / lateral reference (4.2a), (4.29c):    S_xy ṗ_G = ṗ_G^ref[xy]               (2)
  altitude control model (4.18):                      S_z(R_bᵀ ṗ_G − v_b + p̃_G × ω_b) = p̃̇^ref
                      S_z(R_bᵀ p̈_G − v̇_b + p̃_G × ω̇_b) = p̃̈^ref − κ_b,                      (1)
                      κ_b = S_z(−ω_b × R_bᵀ ṗ_G + p̃̇_G × ω_b) at the actual state (4.19)
  base angular reference:                             ω_b = ω_b^ref                         (3)
  joints on no wheel's chain (an arm):                q̇_j = q̇_j^ref                         (n_o)
Square (N rows) for a leg of 3 joints + a wheel per contact, as TowrISIR (28 × 28).

Wheel generator (§4.2), (4.1)–(4.14): the legs' motion is given (q̇_r^d = r joint rates, the thesis'
zero), the wheels and the base translation follow. Exact rows C Υ = d: the momentum model (6), the CoM
forward / lateral reference (2), ω_b = ω_b^ref (3) and every non-wheel joint rate (n − 6 − n_w);
least-squares rows A Υ ≈ b: the contact constraint (3 n_c) — the Moore–Penrose solve of (4.7)/(4.13).
The CoM vertical rate is not imposed: it is what the estimated contacts allow (the thesis' v_G[z]).

Outputs (dense, column-major): Omega (N×N), b_vel (N), b_acc (N), C_wheel (m_C×N), d_vel, d_acc (m_C),
A_wheel (3n_c×N), b_wheel_vel, b_wheel_acc (3n_c), com_rel (3, p̃_G = R_bᵀ(p_G − p_b)), com_rel_vel (3).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from . import centroidal as cen
from . import dynamics as dyn
from .contacts import contact_jdot_v, contact_stack
from .kernels import Kernel, to_sx
from .tick_kernels import quadruped_centroidal, wheel_rel_jacobian

OUTPUTS = ("Omega", "b_vel", "b_acc", "C_wheel", "d_vel", "d_acc", "A_wheel", "b_wheel_vel", "b_wheel_acc",
           "com_rel", "com_rel_vel")


def joint_groups(model, spec):
    """(wheel v indices, leg v indices, other v indices): legs are the joints on the chain from the
    base to a wheel joint, others (an arm) are on no wheel's chain."""
    by_name = {b.name: (k, b) for k, b in enumerate(model.bodies)}
    wheels, legs = [], set()
    for c in spec.contacts:
        if c.type != "wheel":
            continue
        k, b = by_name[c.wheel_joint]
        wheels.append(b.idx_v)
        k = b.parent
        while k > 0:
            legs.add(model.bodies[k].idx_v)
            k = model.bodies[k].parent
    joints = [b.idx_v for b in model.joints]
    legs = [i for i in joints if i in legs and i not in wheels]
    others = [i for i in joints if i not in legs and i not in wheels]
    return wheels, legs, others


def row_counts(model, spec) -> dict:
    wheels, legs, others = joint_groups(model, spec)
    nc = len(spec.contacts)
    return dict(N=model.nv + 6, n_omega=6 + len(wheels) + 3 * nc + 2 + 1 + 3 + len(others),
                m_C=6 + 2 + 3 + (model.nv - 6 - len(wheels)), m_A=3 * nc)


def build_motion_kernel(model, name, spec, control) -> Kernel:
    q = ca.SX.sym("q", model.nq)
    v = ca.SX.sym("v", model.nv)
    r_vel = ca.SX.sym("r_vel", model.nv)
    r_acc = ca.SX.sym("r_acc", model.nv)
    qs = [q[i] for i in range(model.nq)]
    vs = [v[i] for i in range(model.nv)]
    vcol = ca.vertcat(*vs)
    n, N = model.nv, model.nv + 6
    wheels, legs, others = joint_groups(model, spec)
    zero = np.zeros(n)

    # centroidal map of the quadruped bodies (the tick's J_G, (2.44), (3.2)-(3.3))
    qc = quadruped_centroidal(model, control, qs)
    quad = qc.model
    _, dA_v = cen.leg_momentum_rate(quad, qs, vs, list(zero), set(), local=qc.local)   # Table 4.1(b): ¹X_Gᵀ B = Ȧ_G v
    J_G = to_sx(qc.J_G())
    JG_dot_v = to_sx(qc.rate(dA_v))
    p_G = to_sx(cen.com(quad, qs))
    pG_dot = ca.mtimes(J_G[0:3, :], vcol)

    # base, contacts, wheel centres relative to the base
    R_np, p_np = dyn.placements(model, qs)[0]
    R_b, p_b = to_sx(R_np), to_sx(p_np)
    stack = contact_stack(model, q, v, spec.contacts)
    Jc = ca.vertcat(*[s[2] for s in stack]) if stack else ca.SX(0, n)
    Jc_dot_v = ca.vertcat(*[s[3] for s in stack]) if stack else ca.SX(0, 1)
    Jx, Jx_dot_v = [], []
    for c in spec.contacts:
        if c.type != "wheel":
            continue
        row = to_sx(wheel_rel_jacobian(model, qs, R_np, model.frame(c.frame)))[0, :]   # S_x J̃_w (base frame x)
        Jx.append(row)
        Jx_dot_v.append(contact_jdot_v(q, v, ca.mtimes(row, vcol)))

    omega_b = vcol[3:6]
    p_rel = ca.mtimes(R_b.T, p_G - p_b)                     # p̃_G
    p_rel_dot = ca.mtimes(R_b.T, pG_dot) - vcol[0:3] + ca.cross(p_rel, omega_b)   # (4.18a)
    kappa_b = (ca.cross(-omega_b, ca.mtimes(R_b.T, pG_dot)) + ca.cross(p_rel_dot, omega_b))[2]  # (4.19)

    def rows_of(blocks):
        return ca.vertcat(*blocks) if blocks else ca.SX(0, N)

    eye = ca.SX.eye(N)
    Z = lambda m: ca.SX(m, 6)   # noqa: E731  zero columns of ṗ_G, ω_G
    momentum = ca.horzcat(ca.SX.eye(6), -J_G)
    contact = ca.horzcat(Z(Jc.size1()), Jc)
    xy = eye[0:2, :]
    height = ca.horzcat(R_b.T[2, :], ca.SX(1, 3), _height_cols(n, p_rel))
    base_w = eye[9:12, :]
    joint_rows = lambda idx: rows_of([eye[6 + i:7 + i, :] for i in idx])  # noqa: E731
    wheel_x = rows_of([ca.horzcat(ca.SX(1, 6), r) for r in Jx])

    def jref(src, idx):   # the joint with v index i (>= 6) is entry i of r
        return [src[i] for i in idx]

    Omega = ca.vertcat(momentum, wheel_x, contact, xy, height, base_w, joint_rows(others))
    b_vel = ca.vertcat(ca.SX(6, 1), ca.SX(len(Jx), 1), ca.SX(Jc.size1(), 1), r_vel[0:2], r_vel[2],
                       r_vel[3:6], *jref(r_vel, others))
    b_acc = ca.vertcat(JG_dot_v, -ca.vertcat(*Jx_dot_v) if Jx else ca.SX(0, 1), -Jc_dot_v, r_acc[0:2],
                       r_acc[2] - kappa_b, r_acc[3:6], *jref(r_acc, others))
    non_wheel = legs + others
    C_w = ca.vertcat(momentum, xy, base_w, joint_rows(non_wheel))
    d_vel = ca.vertcat(ca.SX(6, 1), r_vel[0:2], r_vel[3:6], *jref(r_vel, non_wheel))
    d_acc = ca.vertcat(JG_dot_v, r_acc[0:2], r_acc[3:6], *jref(r_acc, non_wheel))
    A_w = contact
    counts = row_counts(model, spec)
    assert Omega.size1() == counts["n_omega"] and C_w.size1() == counts["m_C"]
    outs = [Omega, b_vel, b_acc, C_w, d_vel, d_acc, A_w, ca.SX(Jc.size1(), 1), -Jc_dot_v, p_rel, p_rel_dot]
    outs = [ca.densify(e) for e in ca.cse(outs)]   # one CSE over all outputs
    f = ca.Function(f"{name}_motion", [q, v, r_vel, r_acc], outs, ["q", "v", "r_vel", "r_acc"], list(OUTPUTS))
    return Kernel(f, "the linear systems of the whole-body and wheel motion generators, thesis (4.1)-(4.29) "
                     "(see codegen/motion.py)")


def _height_cols(n, p_rel):
    """Columns of v in the altitude row (4.18a): −S_z on v_b, S_z [p̃_G]× on ω_b, 0 on the joints."""
    row = ca.SX(1, n)
    row[0, 2] = -1.0
    skew = ca.vertcat(ca.horzcat(0, -p_rel[2], p_rel[1]), ca.horzcat(p_rel[2], 0, -p_rel[0]),
                      ca.horzcat(-p_rel[1], p_rel[0], 0))
    row[0, 3:6] = skew[2, :]
    return row
