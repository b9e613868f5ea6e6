"""Baseline stand-in controller to exercise the harness (NOT the thesis controller).

    tau_j = G_a(q) - J_{c,a,z}^T f_z + Kp (q_stand - q) - Kd qdot      (legs)
    tau_w = Kp_w (theta_ref - theta) + Kd_w (omega_ref - omega) + m_w r^2 theta_ddot_ref   (wheels)

G from Pinocchio (computeGeneralizedGravity on the actuated rows). Without the contact term, the
legs would only compensate their own weight, so the weight of the body is shared among the contacts
statically: f_z (one vertical force per contact) solves the unactuated (base) rows
G_u = J_{c,u,z}^T f_z in least squares, and the leg joints carry -J_{c,a,z}^T f_z. Couplings of
robot.toml (q_j = ratio q_master, unactuated) move their generalized force onto the master.
Our q has one angle per continuous joint; Pinocchio stores (cos, sin): `to_pinocchio_q` maps.
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .mujoco_robot import manifest_joints, robot_spec


def pinocchio_model(robot_name: str):
    return pin.buildModelFromUrdf(robot_spec(robot_name).urdf, pin.JointModelFreeFlyer())


def to_pinocchio_q(model, q: np.ndarray) -> np.ndarray:
    """Our q (7 + n) -> Pinocchio q (nq): continuous joints as (cos, sin)."""
    qp = np.empty(model.nq)
    qp[:7] = q[:7]
    for k, i in enumerate(range(2, model.njoints)):
        jm = model.joints[i]
        if jm.nq == 2:
            qp[jm.idx_q:jm.idx_q + 2] = (math.cos(q[7 + k]), math.sin(q[7 + k]))
        else:
            qp[jm.idx_q] = q[7 + k]
    return qp


class PDController:
    name = "pd"

    def __init__(self, robot_name: str, kp: float = 1.0e4, kd: float = 200.0,
                 kp_wheel: float = 20.0, kd_wheel: float = 1.0, contact_gravity: bool = True):
        self.robot_name = robot_name
        self.spec = robot_spec(robot_name)
        self.model = pinocchio_model(robot_name)
        self.data = self.model.createData()
        joints = manifest_joints(robot_name)
        pin_names = [self.model.names[i] for i in range(2, self.model.njoints)]
        if pin_names != joints:
            raise ValueError(f"{robot_name}: Pinocchio joint order {pin_names} != manifest {joints}")
        self.joints = joints
        coupled = {c.joint: c for c in self.spec.couplings}
        self.couplings = [(joints.index(c.joint), joints.index(c.master), c.ratio) for c in coupled.values()]
        self.actuated_joints = [n for n in joints if n not in coupled]
        self.act_idx = np.array([joints.index(n) for n in self.actuated_joints], dtype=int)
        self.contacts = list(self.spec.contacts)
        self.contact_frames = [self.model.getFrameId(c.frame) for c in self.contacts]
        wheel_joints = [c.wheel_joint for c in self.contacts if c.type == "wheel"]
        self.wheel_idx = np.array([self.actuated_joints.index(w) for w in wheel_joints], dtype=int)
        self.wheel_radius = np.array([c.radius for c in self.contacts if c.type == "wheel"])
        self.leg_mask = np.ones(len(self.actuated_joints), bool)
        self.leg_mask[self.wheel_idx] = False
        # gains scaled by the joint-space inertia at the nominal posture (as tests/harness/test_robots.py)
        qs = self.spec.q_stand
        q0 = np.zeros(7 + len(joints))
        q0[2], q0[6] = self.spec.base_height, 1.0
        q0[7:] = [float(qs.get(n, 0.0)) for n in joints]
        M = pin.crba(self.model, self.data, to_pinocchio_q(self.model, q0))
        Mii = np.diag(M)[6 + self.act_idx]
        self.kp, self.kd = kp * Mii, kd * Mii
        # reflected inertia per wheel: its share of the total mass at the rim
        n_w = max(len(wheel_joints), 1)
        self.wheel_inertia = (pin.computeTotalMass(self.model) / n_w) * self.wheel_radius ** 2
        self.kp_wheel, self.kd_wheel = kp_wheel, kd_wheel
        self.contact_gravity = contact_gravity

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Static torques (over actuated_joints) holding the robot with vertical contact forces."""
        m, d = self.model, self.data
        qp = to_pinocchio_q(m, q)
        G = pin.computeGeneralizedGravity(m, d, qp).copy()
        if self.contact_gravity and self.contacts:
            pin.computeJointJacobians(m, d, qp)
            pin.updateFramePlacements(m, d)
            Jz = np.array([pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)[2] for f in self.contact_frames])
            fz, *_ = np.linalg.lstsq(Jz[:, :6].T, G[:6], rcond=None)
            G = G - Jz.T @ fz
        tau = G[6:].copy()
        for j, master, r in self.couplings:  # q_j = r q_master: virtual work moves tau_j to master
            tau[master] += r * tau[j]
        return tau[self.act_idx]

    def step(self, q: np.ndarray, v: np.ndarray, ref: dict, t: float):
        qa, va = q[7 + self.act_idx], v[6 + self.act_idx]
        q_des = np.asarray(ref["q_stand"])[self.act_idx]
        tau = self.gravity_torque(q) + self.kp * (q_des - qa) - self.kd * va
        if self.wheel_idx.size:
            w = self.wheel_idx
            tau[w] = (self.kp_wheel * (ref["wheel_pos"] - qa[w]) + self.kd_wheel * (ref["wheel_vel"] - va[w])
                      + self.wheel_inertia * ref["wheel_acc"])
        return tau, {}
