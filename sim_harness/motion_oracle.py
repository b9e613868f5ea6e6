"""Reference implementation of the ch. 4 motion generators with NumPy + Pinocchio — the oracle of the
generated ``NAME_motion`` kernel and of ``NAME_wbc_motion`` (codegen/motion.py has the row-by-row
definition; this module builds the same rows from Pinocchio's quantities and solves them with NumPy).

Unknowns Υ = [ṗ_G (3), ω_G (3), v (n)] (velocity level) and Υ̇ (acceleration level).
- whole-body generator (4.23)–(4.29): Ω Υ = b, :func:`wholebody_system`;
- wheel generator (4.1)–(4.14): exact rows C Υ = d, contact rows A Υ ≈ b in least squares,
  :func:`wheel_system`; the solve is :func:`solve`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import oracle as R


@dataclass
class MotionRef:
    """References of one tick (the fields of wbc_motion_reference)."""
    com_vel: np.ndarray          # (2) ṗ_G^ref x, y
    com_acc: np.ndarray          # (2)
    height_vel: float = 0.0      # p̃̇_G[z]^ref
    height_acc: float = 0.0
    base_omega: np.ndarray = None
    base_omega_dot: np.ndarray = None
    joint_vel: np.ndarray = None  # (n - 6) or None
    joint_acc: np.ndarray = None

    def vectors(self, n):
        z3 = np.zeros(3)
        jv = np.zeros(n - 6) if self.joint_vel is None else np.asarray(self.joint_vel, float)
        ja = np.zeros(n - 6) if self.joint_acc is None else np.asarray(self.joint_acc, float)
        wv = z3 if self.base_omega is None else np.asarray(self.base_omega, float)
        wa = z3 if self.base_omega_dot is None else np.asarray(self.base_omega_dot, float)
        r_vel = np.r_[np.asarray(self.com_vel, float), self.height_vel, wv, jv]
        r_acc = np.r_[np.asarray(self.com_acc, float), self.height_acc, wa, ja]
        return r_vel, r_acc


def joint_groups(cm: R.ControlModel):
    """(wheels, legs, others) as v indices: legs are on a chain from the base to a wheel joint."""
    pm = cm.pmodel
    wheels = list(cm.wheel_v)
    legs = set()
    for c in cm.contacts:
        if c.type != "wheel":
            continue
        jid = pm.parents[pm.getJointId(c.wheel_joint)]
        while jid > 1:
            legs.add(pm.joints[jid].idx_v)
            jid = pm.parents[jid]
    joints = list(range(6, pm.nv))
    return wheels, [i for i in joints if i in legs and i not in wheels], \
        [i for i in joints if i not in legs and i not in wheels]


def wheel_centre_x(cm: R.ControlModel, q, v):
    """Per wheel contact: (S_x J̃_w (n), S_x J̃̇_w v): the wheel centre's x_b coordinate relative to the
    base, its Jacobian and its acceleration at v̇ = 0, from Pinocchio's classical accelerations."""
    pm = cm.pmodel
    data = pm.createData()
    qp = R.pinocchio_q(cm, q)
    pin.forwardKinematics(pm, data, qp, v, np.zeros(pm.nv))
    pin.computeJointJacobians(pm, data, qp)
    pin.updateFramePlacements(pm, data)
    Rb, pb = data.oMi[1].rotation, data.oMi[1].translation
    omega = Rb @ v[3:6]                                             # world angular velocity of the base
    vb = pin.getVelocity(pm, data, 1, pin.LOCAL_WORLD_ALIGNED).linear
    ab = pin.getClassicalAcceleration(pm, data, 1, pin.LOCAL_WORLD_ALIGNED).linear
    out = []
    for c, fid in zip(cm.contacts, cm.contact_frames):
        if c.type != "wheel":
            continue
        J = pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)[0:3].copy()
        J[:, 0:6] = 0.0
        Jrel = Rb.T @ J
        d = data.oMf[fid].translation - pb
        dd = pin.getFrameVelocity(pm, data, fid, pin.LOCAL_WORLD_ALIGNED).linear - vb
        ddd = pin.getFrameClassicalAcceleration(pm, data, fid, pin.LOCAL_WORLD_ALIGNED).linear - ab
        rel_dot = Rb.T @ (dd - np.cross(omega, d))
        # d/dt Rᵀ(ḋ − ω×d) at v̇ = 0 (ω̇ = 0): Rᵀ(d̈ − ω×ḋ) − ω_b × p̃̇
        rel_acc = Rb.T @ (ddd - np.cross(omega, dd)) - np.cross(v[3:6], rel_dot)
        out.append((Jrel[0], rel_acc[0]))
    return out


def _common(cm, q, v):
    meas = R.measure(cm, q, v)
    n = cm.n
    N = n + 6
    momentum = np.hstack([np.eye(6), -meas.J_G])
    contact = np.hstack([np.zeros((meas.Jc.shape[0], 6)), meas.Jc])
    p_rel = meas.R_b.T @ (meas.com - meas.p_b)
    height = np.zeros(N)
    height[0:3] = meas.R_b.T[2]
    height[6 + 2] = -1.0
    height[6 + 3:6 + 6] = pin.skew(p_rel)[2]
    w = v[3:6]
    pG_dot = meas.com_vel
    p_rel_dot = meas.R_b.T @ pG_dot - v[0:3] + np.cross(p_rel, w)
    kappa_b = (np.cross(-w, meas.R_b.T @ pG_dot) + np.cross(p_rel_dot, w))[2]
    E = np.eye(N)
    return meas, N, momentum, contact, height, kappa_b, E, p_rel, p_rel_dot


def wholebody_system(cm: R.ControlModel, q, v, ref: MotionRef):
    """(Ω, b_vel, b_acc) of (4.24)–(4.29) in the row order of codegen/motion.py."""
    meas, N, momentum, contact, height, kappa_b, E, _, _ = _common(cm, q, v)
    wheels, legs, others = joint_groups(cm)
    r_vel, r_acc = ref.vectors(cm.n)
    wx = wheel_centre_x(cm, q, v)
    wheel_x = np.array([np.r_[np.zeros(6), J] for J, _ in wx]).reshape(-1, N)
    Omega = np.vstack([momentum, wheel_x, contact, E[0:2], height, E[9:12]] + [E[6 + i] for i in others])
    b_vel = np.r_[np.zeros(6 + len(wx) + contact.shape[0]), r_vel[0:2], r_vel[2], r_vel[3:6],
                  [r_vel[i] for i in others]]
    b_acc = np.r_[meas.JG_dot_v, [-a for _, a in wx], -meas.Jc_dot_v, r_acc[0:2], r_acc[2] - kappa_b,
                  r_acc[3:6], [r_acc[i] for i in others]]
    return Omega.reshape(-1, N), b_vel, b_acc


def wheel_system(cm: R.ControlModel, q, v, ref: MotionRef):
    """(C, d_vel, d_acc, A, b_vel, b_acc) of the wheel generator (4.1)–(4.14)."""
    meas, N, momentum, contact, _, _, E, _, _ = _common(cm, q, v)
    wheels, legs, others = joint_groups(cm)
    r_vel, r_acc = ref.vectors(cm.n)
    nonwheel = legs + others
    C = np.vstack([momentum, E[0:2], E[9:12]] + [E[6 + i] for i in nonwheel])
    d_vel = np.r_[np.zeros(6), r_vel[0:2], r_vel[3:6], [r_vel[i] for i in nonwheel]]
    d_acc = np.r_[meas.JG_dot_v, r_acc[0:2], r_acc[3:6], [r_acc[i] for i in nonwheel]]
    return C, d_vel, d_acc, contact, np.zeros(contact.shape[0]), -meas.Jc_dot_v


def solve(C, d, A=None, b=None):
    """Υ with C Υ = d exactly and ‖A Υ − b‖ least: the null-space method (NumPy SVD) — an independent
    path from the C's KKT/LU. Square C without A: numpy.linalg.solve."""
    if A is None or A.shape[0] == 0:
        if C.shape[0] == C.shape[1]:
            return np.linalg.solve(C, d)
        return np.linalg.lstsq(C, d, rcond=None)[0]
    x0 = np.linalg.lstsq(C, d, rcond=None)[0]
    _, s, Vt = np.linalg.svd(C)
    rank = int(np.sum(s > 1e-12 * s[0]))
    Z = Vt[rank:].T
    y = np.linalg.lstsq(A @ Z, b - A @ x0, rcond=None)[0]
    return x0 + Z @ y


def generate(cm: R.ControlModel, q, v, ref: MotionRef, generator: str = "wholebody"):
    """(Υ, Υ̇) of the named generator ("wholebody" or "wheel")."""
    if generator == "wholebody":
        Om, bv, ba = wholebody_system(cm, q, v, ref)
        return solve(Om, bv), solve(Om, ba)
    C, dv, da, A, bv, ba = wheel_system(cm, q, v, ref)
    return solve(C, dv, A, bv), solve(C, da, A, ba)
