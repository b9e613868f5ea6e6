"""The one kernel the control tick calls: ``NAME_wbc_kernels(q, v)`` — every state-dependent quantity
of the controllers of thesis ch. 3, in one CasADi function so they share their kinematics
(docs/design.md §8: one combined function per use is 10–14 % faster than separate calls).

Inputs: the controller's coordinates (codegen/mechanism.py): q̲ (base + uncoupled joints) and v̲; the
tree's q and v are q_full(q̲) and T v̲. Every output is the tree's quantity in those coordinates: M̲ = TᵀMT,
h̲ = Tᵀh (5.10), every Jacobian J T (5.20), the biases J̇ v at v = T v̲ (T is constant). Without
[[couplings]] T = 1.

Outputs (dense, column-major), n = n̲ (nv less the coupled joints), n_c contacts, n_f frame tasks:

| # | name | size | thesis |
|---|------|------|--------|
| 0 | M | n×n | (2.29a) |
| 1 | h | n, C + G | (2.29b,c) |
| 2 | Jc | 3n_c×n | (2.17)–(2.20) |
| 3 | Jc_dot_v | 3n_c | (2.17b) |
| 4 | Rc | 3×3n_c, contact frames [t, b, u] | (2.16a) |
| 5 | J_G | 6×n, [A_lin/m ; Ī_G⁻¹ A_ang] of the quadruped bodies | (2.44), (3.2)–(3.3) |
| 6 | JG_dot_v | 6, [Ȧ_lin v/m ; Ī_G⁻¹ Ȧ_ang v] | (2.41) |
| 7 | com | 3, CoM of the quadruped bodies | (2.37) |
| 8 | com_vel_k | 6, [CoM velocity ; centroidal angular momentum] | (2.30) |
| 9 | R_b | 3×3 base rotation | |
| 10 | p_b | 3 | |
| 11 | wheel_rel | 3×n_c, contact frames' origins in the base frame | (3.8) |
| 12 | J_rel | 3n_c×n, their Jacobians (base columns zero) | (3.8) |
| 13 | frame_p | 3×n_f | (3.6) |
| 14 | frame_R | 3×3n_f | |
| 15 | frame_J | 6n_f×n, LOCAL_WORLD_ALIGNED | |
| 16 | frame_Jdot_v | 6n_f | |
| 17 | p_c | 3×n_c, contact points in the world (swing tasks) | (2.15), codegen/contacts.py |
| 18 | leg_p | 3×n_l, each contact's leg CoM p̃_i relative to the base origin, base axes (LEG tasks) | (5.12), codegen/leg_com.py |
| 19 | leg_J | 3n_l×n, J_p = [0 S_d J^p]: p̃̇_i (base columns zero, p̃_i depends on the joints only) | (5.83) |
| 20 | leg_Jdot_v | 3n_l, J̇_p v | (5.28b) |

n_l = n_c when a task is of type ``leg``, else 0 (the outputs are empty and cost nothing).

The Python reference (sim_harness/oracle.py) computes the same quantities with Pinocchio.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from . import abi
from . import centroidal as cen
from . import dynamics as dyn
from . import spatial as sp
from .contacts import configuration_rate, contact_stack
from .leg_com import contact_leg_coms, layout
from .kernels import Kernel, to_sx
from .mechanism import mechanism
from .model import Inertia, RobotModel
from .spec import kernel_exclude
from .symmetry import FrameRead

OUTPUTS = abi.KERNEL_OUTPUT_NAMES     # their order is the ABI (codegen/abi.py)


def without_subtrees(model: RobotModel, joints) -> RobotModel:
    """The model with the bodies of the given joints' subtrees massless (M_quad of (3.3))."""
    drop = set()
    for name in joints:
        k = next(i for i, b in enumerate(model.bodies) if b.name == name)
        drop.update(model.subtree_of(k))
    bodies = tuple(dataclasses.replace(b, inertia=Inertia.zero()) if i in drop else b
                   for i, b in enumerate(model.bodies))
    return dataclasses.replace(model, bodies=bodies)


@dataclasses.dataclass
class QuadrupedCentroidal:
    """The centroidal quantities of the quadruped bodies (M_quad of (3.3): the centroidal task's
    excluded subtrees massless): model, link placements, the root's composite inertia, A_G rows (2.44),
    I_G, mass, Ī_G⁻¹."""
    model: RobotModel
    local: list
    Ic0: object
    A: np.ndarray
    I_G: np.ndarray
    mass: float
    I_inv: np.ndarray

    def J_G(self) -> np.ndarray:
        """(3.2): [A_G,lin / m ; Ī_G⁻¹ A_G,ang]."""
        return np.vstack([self.A[0:3, :] * (1.0 / self.mass), self.I_inv @ self.A[3:6, :]])

    def rate(self, dA_v) -> np.ndarray:
        """The same scaling of a momentum-rate bias Ȧ_G v."""
        return np.concatenate([dA_v[0:3] * (1.0 / self.mass), self.I_inv @ dA_v[3:6]])


def quadruped_centroidal(model: RobotModel, control, qs) -> QuadrupedCentroidal:
    exclude = kernel_exclude(control.tasks)
    quad = without_subtrees(model, exclude) if exclude else model
    lq = dyn.placements(quad, qs)
    Mq, Icq = dyn.crba(quad, qs, lq)
    A = cen.to_centroid(lq[0], Icq[0], Mq[0:6, :])
    I_G = cen.centroidal_inertia(quad, qs, lq[0], Icq[0])
    return QuadrupedCentroidal(quad, lq, Icq[0], A, I_G, float(Icq[0][0]), sp.inverse3(I_G[3:6, 3:6]))


def wheel_rel_jacobian(model: RobotModel, qs, R_b, frame) -> np.ndarray:
    """J̃_w = R_bᵀ (J_w,lin with the base columns zeroed): the wheel-centre velocity relative to the
    base, in the base frame ((3.8), (4.20))."""
    Jw = dyn.frame_jacobian(model, qs, frame)[0:3, :].copy()
    Jw[:, 0:6] = 0.0
    return R_b.T @ Jw


def leg_rows(model: RobotModel, spec, control, mech, q, v, local):
    """Per contact, (p̃_i, J_p, J̇_p v) of its leg's CoM (5.12), (5.83) when a task is of type ``leg``
    (else three empty lists): p̃_i = the leg's CoM relative to the base origin in base axes
    (codegen/leg_com.py), a function of the joints only, so J_p is its joint derivative with the base
    columns zero and J̇_p v its second directional derivative along q̇(q̲, v̲)."""
    if not any(t.type == "leg" for t in control.tasks):
        return [], [], []
    lay = layout(model, spec, mech)
    qdot = ca.vertcat(*configuration_rate([q[i] for i in range(q.numel())], [v[i] for i in range(v.numel())]))
    ps, Js, Jdvs = [], [], []
    for c in contact_leg_coms(model, lay, len(spec.contacts), local):
        p = to_sx(c)
        J = ca.horzcat(ca.SX(3, 6), ca.jacobian(p, q[7:]))
        ps.append(p)
        Js.append(J)
        Jdvs.append(ca.jtimes(ca.mtimes(J, v), q, qdot))
    return ps, Js, Jdvs


def build_tick_kernel(model: RobotModel, name: str, spec, control) -> Kernel:
    mech = mechanism(model, spec.couplings)
    q = ca.SX.sym("q", mech.nq)
    v = ca.SX.sym("v", mech.nv)
    qs = mech.q_full([q[i] for i in range(mech.nq)])
    vs = mech.v_full([v[i] for i in range(mech.nv)])
    n, zero = mech.nv, np.zeros(model.nv)
    T = ca.DM(mech.T)

    def reduce(J):
        """J T: a Jacobian of the tree's v as one of v̲ (5.20)."""
        return ca.mtimes(to_sx(J), T)

    M, _ = dyn.crba(model, qs)
    h = dyn.rnea(model, qs, vs, zero)

    stack = contact_stack(model, q, v, spec.contacts, mech)
    Jc_rows, Jdv, Rc = [s[2] for s in stack], [s[3] for s in stack], [s[1] for s in stack]
    pc = [s[0] for s in stack]
    rel, J_rel = [], []
    local = dyn.placements(model, qs)
    R_b, p_b = local[0]
    for c in spec.contacts:
        frame = model.frame(c.frame)
        oMf = dyn.frame_placement_world(model, dyn.world_placements(model, qs), frame)
        rel.append(to_sx(R_b.T @ (oMf[1] - p_b)))
        J_rel.append(reduce(wheel_rel_jacobian(model, qs, R_b, frame)))

    qc = quadruped_centroidal(model, control, qs)
    quad, lq, A, mass = qc.model, qc.local, qc.A, qc.mass
    Cq = dyn.rnea(quad, qs, vs, zero, gravity=None, local=lq)
    dA_v = cen.to_centroid(lq[0], qc.Ic0, Cq[0:6].reshape(6, 1))[:, 0]
    J_G = qc.J_G()
    JG_dot_v = qc.rate(dA_v)
    com = cen.com(quad, qs)
    com_vel_k = np.concatenate([(A[0:3, :] @ np.array(vs, dtype=object)) * (1.0 / mass),
                                A[3:6, :] @ np.array(vs, dtype=object)])

    fp, fR, fJ, fJdv = [], [], [], []
    for t in control.tasks:
        if t.type == "frame":
            frame = model.frame(t.frame)
            oMf = dyn.frame_placement_world(model, dyn.world_placements(model, qs), frame)
            fp.append(to_sx(oMf[1]))
            fR.append(to_sx(oMf[0]))
            fJ.append(reduce(dyn.frame_jacobian(model, qs, frame)))
            fJdv.append(to_sx(dyn.frame_jdot_v(model, qs, vs, frame)))

    lp, lJ, lJdv = leg_rows(model, spec, control, mech, q, v, local)

    def cat(parts, horizontal, rows, cols):
        if not parts:
            return ca.SX(rows, cols)
        return ca.horzcat(*parts) if horizontal else ca.vertcat(*parts)

    nc, nf = len(spec.contacts), len(fp)
    exprs = [ca.mtimes([T.T, to_sx(M), T]), ca.mtimes(T.T, to_sx(h)), cat(Jc_rows, False, 0, n),
             cat(Jdv, False, 0, 1), cat(Rc, True, 3, 0),
             reduce(J_G), to_sx(JG_dot_v), to_sx(com), to_sx(com_vel_k), to_sx(R_b), to_sx(p_b),
             cat(rel, True, 3, 0), cat(J_rel, False, 0, n), cat(fp, True, 3, 0), cat(fR, True, 3, 0),
             cat(fJ, False, 0, n), cat(fJdv, False, 0, 1), cat(pc, True, 3, 0),
             cat(lp, True, 3, 0), cat(lJ, False, 0, n), cat(lJdv, False, 0, 1)]
    exprs = [ca.densify(e) for e in ca.cse(exprs)]   # one CSE over all outputs: shared sin/cos, frames
    f = ca.Function(f"{name}_wbc_kernels", [q, v], exprs, ["q", "v"], list(OUTPUTS))
    assert nc * 3 == exprs[2].size1() and nf * 6 == exprs[15].size1()
    return Kernel(f, "every state-dependent quantity of the control tick (see codegen/tick_kernels.py)",
                  contact_reads(spec) + tuple(FrameRead(t.frame, "full") for t in control.tasks if t.type == "frame"),
                  minimal_q_index(model, mech))


def contact_reads(spec) -> tuple:
    """What the contact rows read of each contact frame (codegen/symmetry.py): a wheel its centre and
    its axis (p_c, R_c, J_c of (2.13)–(2.20), the centre's relative position and Jacobian of (3.8)), a
    point contact its whole frame."""
    from .symmetry import FrameRead
    return tuple(FrameRead(c.frame, "origin_axis", tuple(float(x) for x in c.axis)) if c.type == "wheel"
                 else FrameRead(c.frame, "full") for c in spec.contacts)


def minimal_q_index(model: RobotModel, mech) -> dict:
    """Joint → entry of the minimal q̲ (the coupled joints have none)."""
    return {b.name: mech.kept_q.index(b.idx_q) for b in model.joints if b.idx_q in mech.kept_q}
