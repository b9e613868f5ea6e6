"""Reference implementation of the thesis' torque controllers: NumPy + Pinocchio + Clarabel.

Straightforward and readable on purpose — this is the independent oracle the C tick is tested against,
and what a user would otherwise write. Nothing here comes from the generated code.

Sizes: n = nv, na actuated joints, k = 3·n_c contact rows, m_t rows of task t.
Rows of spatial quantities are [linear; angular] (docs/design.md §3).

- (2.13)–(2.18) wheel contact point, J_c, J̇_c q̇                         :func:`contact_kinematics`
- (2.49), (2.57)–(2.58) Λ_c, J̄_c, N_c; (2.64)–(2.67) QR projector        :func:`contact_dynamics`
- (2.68)–(2.69) prioritized Jacobians J_{t|pre}, Λ_{t|pre}, J̄_{t|pre}, h_{t|pre}, N_pre  :func:`prioritize`
- (3.4)–(3.9) impedance torques; (3.10) prioritized sum Γ                 :func:`impedance_torques`, :func:`gamma`
- (3.13) pseudo-inverse dynamics with the QR / direct / OSC projector      :func:`pinv_torque`
- (3.14)–(3.20) P-WQP; (3.22)–(3.40) P-HQP; Algorithm 1 (3.41)–(3.45) P-HWQP  :class:`OracleController`

Choices the thesis leaves open (written down here, mirrored by the C tick):
- the centroidal task is J_G of (2.44) over the quadruped bodies (3.2)–(3.3) with bias
  [Ȧ_lin v / m ; Ī_G⁻¹ Ȧ_ang v] (the İ_G term of d/dt(Ī_G⁻¹ k_G) is neglected);
- Λ_{t|pre} = (X + δ·max diag(X) 1)⁻¹, X = J_{t|pre} M⁻¹ J_{t|pre}ᵀ, δ = ``control.damping`` (relative;
  singular tasks give no NaN);
- Γ (3.10) read with Fig. 3.1: each task's own impedance (3.4)–(3.6) acts through its own level, the
  indirect ones (3.7)–(3.9) through every level: Γ = Σ_t J_{t|pre}ᵀ J̄_{t|pre}ᵀ (τ_im,t + τ_im,indirect);
- base orientation errors are rotation vectors (log map), not Euler-angle differences;
- sub-tasks inside one level are prioritized in file order (the P_j recursion of Algorithm 1);
- in each QP cost (3.14)/(3.22) every task's rows are weighted by weight / max diag(A_tᵀA_t) (the
  task normalized by its own scale), then ε·1 is added;
- a level whose QP fails contributes τ_i = 0 (the levels above stand) and is reported;
- the contacts in stance (ref["contact_active"], default all) alone enter J_c, Λ_c, J̄_c, N_c, the
  friction rows, (3.8), (4.34b) and F_c; the tasks that are on (ref["task_active"], name → on, default:
  all but the swing tasks of contacts in stance) alone enter the hierarchy;
- the centroidal task split into two sub-tasks (thesis Fig. 3.6, P-HWQP): ``com`` its CoM rows 0–2 (with
  the altitude impedance (4.31) of the centroidal task), ``angular_momentum`` its rows 3–5;
- the orientation task is (3.7a) as a task: J = [0 1 0] (ω_b), J̇v = 0, e = K_p R_bᵀ log(R_d R_bᵀ) +
  K_d (ω_d − ω_b) per base axis; a swing task is (3.6) on a contact point: its J_c rows and J̇_c v.
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from codegen import abi
from codegen.spec import CONTACT_TASKS, ControlSpec, load_control, load_spec

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INF = np.inf
RELAX = 1e-6   # absolute relaxation of every inequality row (N, N m, rad, rad/s, m)


# ---- model ------------------------------------------------------------------------------------------

@dataclass
class ControlModel:
    """Everything the controllers need that does not change from tick to tick."""
    name: str
    pmodel: object             # Pinocchio model (free-flyer)
    pquad: object              # the same with the excluded (arm) bodies massless, for (3.3)
    control: ControlSpec
    joints: list               # joint names in v order
    actuated: list             # actuated joint names
    S: np.ndarray              # (na × n) selection
    contacts: list             # spec contacts
    contact_frames: list       # Pinocchio frame ids of each contact frame
    wheel_v: list              # v index of each wheel joint (wheel contacts)
    nq_pin: int
    q_lower: np.ndarray        # (na) position limits (±inf for continuous)
    q_upper: np.ndarray
    v_max: np.ndarray          # (na)
    tau_max: np.ndarray        # (na)
    q_stand: np.ndarray        # (n-6) nominal joint positions
    wheel_rel_nominal: list = None   # wheel centres in the base frame at q_stand (3.8)
    T: np.ndarray = None       # (nv × n) v = T v̲: the tree's velocity of the minimal one (5.9)
    kept_q: list = None        # the tree's q entries of q̲ (base and uncoupled joints)
    kept_v: list = None        # the tree's v entries of v̲
    coupled: list = None       # (q index of the coupled joint, q index of its master, ratio)
    leg_joints: list = None    # per contact, the Pinocchio joint id of its leg's root (LEG tasks, else None)
    leg_rest: np.ndarray = None   # (nc × 3) each contact's leg CoM in the base frame at q_stand (5.84)

    @property
    def n(self):
        """The controller's velocity dimension n̲ (nv less the coupled joints)."""
        return self.T.shape[1]

    def minimal(self, q, v):
        """(q̲, v̲) of a tree state: its base and uncoupled-joint entries."""
        return np.asarray(q, dtype=float)[self.kept_q], np.asarray(v, dtype=float)[self.kept_v]

    def tree(self, q, v):
        """The tree state the controller sees in (q, v): the coupled joints' entries replaced by what the
        couplings give from their masters (the controller never reads them)."""
        qm, vm = self.minimal(q, v)
        qt = np.asarray(q, dtype=float).copy()
        qt[self.kept_q] = qm
        for j, m, r in self.coupled:
            qt[j] = r * qt[m]
        return qt, self.T @ vm

    @property
    def na(self):
        return self.S.shape[0]


def spec_path(robot: str) -> str:
    """A robot name (robots/NAME/robot.toml) or the path of a robot.toml."""
    return robot if robot.endswith(".toml") else os.path.join(REPO, "robots", robot, "robot.toml")


def load_control_model(robot: str, profile: str | None = None) -> ControlModel:
    """The control model of a robot name or robot.toml path; ``profile`` selects a [gain_profiles.NAME]:
    its gains and its tasks (its own [[gain_profiles.NAME.tasks]], inherited, or [[tasks]])."""
    spec = load_spec(spec_path(robot))
    control = load_control(spec)
    control = dataclasses.replace(control, gains=control.gains_of(profile), tasks=control.tasks_of(profile))
    pm = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    joints = list(pm.names)[2:]
    coupled = {c.joint for c in spec.couplings}
    actuated = [j for j in joints if j not in coupled]
    # minimal coordinates (5.9): v = T v̲, one column per base coordinate and uncoupled joint, the coupled
    # joint's row ratio on its master's column
    kept_v = list(range(6)) + [pm.joints[pm.getJointId(j)].idx_v for j in actuated]
    col = {i: k for k, i in enumerate(kept_v)}
    T = np.zeros((pm.nv, len(kept_v)))
    for i, k in col.items():
        T[i, k] = 1.0
    cpl = []
    for c in spec.couplings:
        jv, mv = pm.joints[pm.getJointId(c.joint)].idx_v, pm.joints[pm.getJointId(c.master)].idx_v
        T[jv, col[mv]] = c.ratio
        cpl.append((7 + joints.index(c.joint), 7 + joints.index(c.master), float(c.ratio)))
    kept_q = list(range(7)) + [7 + joints.index(j) for j in actuated]
    S = np.zeros((len(actuated), len(kept_v)))
    lower, upper, vmax, tmax = [], [], [], []
    for r, name in enumerate(actuated):
        jid = pm.getJointId(name)
        jm = pm.joints[jid]
        S[r, col[jm.idx_v]] = 1.0
        if jm.nq == 2:  # continuous
            lower.append(-INF)
            upper.append(INF)
        else:
            lower.append(pm.lowerPositionLimit[jm.idx_q])
            upper.append(pm.upperPositionLimit[jm.idx_q])
        vmax.append(pm.velocityLimit[jm.idx_v])
        tmax.append(pm.effortLimit[jm.idx_v])
    pquad = pm.copy()
    for t in control.tasks:
        for j in t.exclude:
            root = pm.getJointId(j)
            for jid in range(root, pm.njoints):
                if _is_in_subtree(pm, jid, root):
                    pquad.inertias[jid] = pin.Inertia.Zero()
    q_stand_tbl = spec.q_stand
    q_stand = np.array([float(q_stand_tbl.get(j, 0.0)) for j in joints])
    data = pm.createData()
    cm_q = np.r_[np.zeros(6), 1.0, q_stand]
    cm = ControlModel(
        name=spec.name, pmodel=pm, pquad=pquad, control=control, joints=joints, actuated=actuated, S=S,
        contacts=list(spec.contacts), contact_frames=[pm.getFrameId(c.frame) for c in spec.contacts],
        wheel_v=[col[pm.joints[pm.getJointId(c.wheel_joint)].idx_v] for c in spec.contacts if c.type == "wheel"],
        nq_pin=pm.nq, q_lower=np.array(lower), q_upper=np.array(upper), v_max=np.array(vmax),
        tau_max=np.array(tmax), q_stand=q_stand, T=T, kept_q=kept_q, kept_v=kept_v, coupled=cpl)
    pin.framesForwardKinematics(pm, data, pinocchio_q(cm, cm_q))
    cm.wheel_rel_nominal = [data.oMf[f].translation.copy() for f in cm.contact_frames]
    cm.leg_rest = np.zeros((len(cm.contacts), 3))
    if any(t.type == "leg" for t in control.tasks):
        cm.leg_joints = [_leg_root(pm, pm.frames[f].parentJoint) for f in cm.contact_frames]
        cm.leg_rest = np.array([p for p, _, _ in leg_measurements(cm, cm_q, np.zeros(pm.nv))])
    return cm


def _leg_root(pm, jid):
    """The child joint of the free flyer above joint jid: the root of its leg."""
    while pm.parents[jid] != 1:
        jid = pm.parents[jid]
    return jid


def leg_measurements(cm: ControlModel, q, v) -> list:
    """Per contact (LEG tasks, (5.12), (5.83)), at the tree state (q, v): its leg CoM p̃ relative to the base
    origin in base axes, J_p (3 × nv, base columns zero: p̃ depends on the joints only) and J̇_p v — from
    Pinocchio's subtree CoM and its Jacobian (world), and the mass-weighted classical accelerations of the
    leg's body CoMs at a = 0 with the base at rest (then p̃̈ = R_bᵀ c̈)."""
    pm = cm.pmodel
    data = pm.createData()
    qp = pinocchio_q(cm, q)
    pin.centerOfMass(pm, data, qp, True)
    R_b, p_b = data.oMi[1].rotation.copy(), data.oMi[1].translation.copy()
    d2 = pm.createData()
    pin.forwardKinematics(pm, d2, qp, np.r_[np.zeros(6), v[6:]], np.zeros(pm.nv))
    out = []
    for jid in cm.leg_joints:
        c = data.oMi[jid].act(data.com[jid])       # centerOfMass leaves a subtree's CoM in its joint frame
        J = R_b.T @ pin.jacobianSubtreeCenterOfMass(pm, data, jid)
        J[:, 0:6] = 0.0
        acc, mass = np.zeros(3), 0.0
        for k in range(jid, pm.njoints):
            if not _is_in_subtree(pm, k, jid):
                continue
            m, r = pm.inertias[k].mass, pm.inertias[k].lever
            w, vl, a = d2.v[k].angular, d2.v[k].linear, d2.a[k]
            acc += m * (d2.oMi[k].rotation @ (a.linear + np.cross(a.angular, r) + np.cross(w, vl + np.cross(w, r))))
            mass += m
        out.append((R_b.T @ (c - p_b), J, R_b.T @ acc / mass))
    return out


def _is_in_subtree(pm, jid, root):
    while jid > 0:
        if jid == root:
            return True
        jid = pm.parents[jid]
    return False


def pinocchio_q(cm: ControlModel, q: np.ndarray) -> np.ndarray:
    """Our q (one angle per continuous joint) → Pinocchio's ((cos, sin) per continuous joint)."""
    out = list(q[:7])
    for k, name in enumerate(cm.joints):
        jm = cm.pmodel.joints[cm.pmodel.getJointId(name)]
        out += [math.cos(q[7 + k]), math.sin(q[7 + k])] if jm.nq == 2 else [q[7 + k]]
    return np.array(out)


# ---- kinematics and dynamics of one tick -------------------------------------------------------------

@dataclass
class Measurements:
    M: np.ndarray          # n × n
    h: np.ndarray          # n, C + G
    Minv: np.ndarray
    Jc: np.ndarray         # k × n
    Jc_dot_v: np.ndarray   # k
    Rc: list               # contact frames [t, b, u] columns (2.16a)
    pc: np.ndarray         # n_c × 3 contact points
    R_b: np.ndarray
    p_b: np.ndarray
    J_G: np.ndarray        # 6 × n  (quadruped bodies)
    JG_dot_v: np.ndarray   # 6
    com: np.ndarray        # 3
    com_vel: np.ndarray
    k_G: np.ndarray        # centroidal angular momentum
    frames: dict           # task frame name -> (p, R, J, Jdot_v)
    wheel_rel: list        # per contact: (p_rel (3, base frame), J_rel (3 × n))
    legs: list = None      # per contact (LEG tasks, else empty): (p̃ (3), J_p (3 × n), J̇_p v (3)), base axes
    stance: list = None    # the contact indices of Jc, Rc, wheel_rel
    all: "Measurements" = None   # the measurements of every contact (swing tasks read them)


def contact_kinematics(cm: ControlModel, data, q_pin, v):
    """Contact points, frames, J_c and J̇_c q̇ (2.13)–(2.18). Needs forwardKinematics(q, v, 0),
    computeJointJacobians and updateFramePlacements done on ``data``.

    Wheel: z_w is the wheel axis in the world, z_c = unit(e_z − (e_z·z_w) z_w) (= (2.14)),
    p_c = p_w − r z_c (2.15), R_c = [x_c, y_c = z_w, z_c] (2.16a). J_c is the velocity of the wheel's
    material point at p_c; J̇_c q̇ = a_w + α_w × r + ω_w × ṙ with r = p_c − p_w (q̈ = 0)."""
    pm = cm.pmodel
    rows, bias, frames, points = [], [], [], []
    for c, fid in zip(cm.contacts, cm.contact_frames):
        oMf = data.oMf[fid]
        J6 = pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
        vel = pin.getFrameVelocity(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
        if c.type == "wheel":
            z_w = oMf.rotation @ np.array(c.axis) / np.linalg.norm(c.axis)
            ez = np.array([0.0, 0.0, 1.0])
            u = ez - (ez @ z_w) * z_w
            nu = np.linalg.norm(u)
            z_c = u / nu
            r = -c.radius * z_c
            omega = vel.angular
            zw_dot = np.cross(omega, z_w)
            u_dot = -(ez @ zw_dot) * z_w - (ez @ z_w) * zw_dot
            zc_dot = (u_dot - z_c * (z_c @ u_dot)) / nu
            r_dot = -c.radius * zc_dot
            J = J6[0:3] - pin.skew(r) @ J6[3:6]
            a = acc.linear + np.cross(acc.angular, r) + np.cross(omega, r_dot)
            x_c = np.cross(z_w, z_c)
            R_c = np.column_stack([x_c, z_w, z_c])
            p = oMf.translation + r
        else:   # a sphere centred at R_f offset from the frame; the material point at its lowest point
            o = oMf.rotation @ np.asarray(c.offset, dtype=float)
            r = o - np.array([0.0, 0.0, c.radius])
            J = J6[0:3] - pin.skew(r) @ J6[3:6]
            a = acc.linear + np.cross(acc.angular, r) + np.cross(vel.angular, np.cross(vel.angular, o))
            R_c = np.eye(3)
            p = oMf.translation + r
        rows.append(J)
        bias.append(a)
        frames.append(R_c)
        points.append(p)
    return np.vstack(rows), np.concatenate(bias), frames, np.array(points)


def measure(cm: ControlModel, q: np.ndarray, v: np.ndarray) -> Measurements:
    """The tick's quantities at the tree state (q, v), in the controller's minimal coordinates: the
    tree's from Pinocchio at ``cm.tree(q, v)``, then M̲ = TᵀMT, h̲ = Tᵀh (5.10), J T (5.20)."""
    q, v = cm.tree(q, v)
    meas = _measure_tree(cm, q, v)
    T = cm.T
    return dataclasses.replace(
        meas, M=T.T @ meas.M @ T, h=T.T @ meas.h, Minv=np.linalg.inv(T.T @ meas.M @ T), Jc=meas.Jc @ T,
        J_G=meas.J_G @ T, frames={k: (p, R, J @ T, a) for k, (p, R, J, a) in meas.frames.items()},
        wheel_rel=[(p, J @ T) for p, J in meas.wheel_rel],
        legs=[(p, J @ T, a) for p, J, a in leg_measurements(cm, q, v)] if cm.leg_joints else [])


def _measure_tree(cm: ControlModel, q: np.ndarray, v: np.ndarray) -> Measurements:
    pm = cm.pmodel
    data = pm.createData()
    qp = pinocchio_q(cm, q)
    M = pin.crba(pm, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(pm, data, qp, v).copy()
    pin.forwardKinematics(pm, data, qp, v, np.zeros(pm.nv))
    pin.computeJointJacobians(pm, data, qp)
    pin.updateFramePlacements(pm, data)
    Jc, Jc_dot_v, Rc, pc = contact_kinematics(cm, data, qp, v)
    # quadruped-body centroidal quantities (3.2)-(3.3)
    dq = cm.pquad.createData()
    A = pin.computeCentroidalMap(cm.pquad, dq, qp).copy()
    pin.computeCentroidalMomentumTimeVariation(cm.pquad, dq, qp, v, np.zeros(pm.nv))
    dA_v = dq.dhg.vector.copy()
    pin.ccrba(cm.pquad, dq, qp, v)
    Ig = dq.Ig.matrix()
    mass = Ig[0, 0]
    I_inv = np.linalg.inv(Ig[3:6, 3:6])
    J_G = np.vstack([A[0:3] / mass, I_inv @ A[3:6]])
    JG_dot_v = np.concatenate([dA_v[0:3] / mass, I_inv @ dA_v[3:6]])
    com = dq.com[0].copy()
    frames = {}
    for t in cm.control.tasks:
        if t.type == "frame":
            fid = pm.getFrameId(t.frame)
            frames[t.frame] = (data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy(),
                               pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED).copy(),
                               pin.getFrameClassicalAcceleration(pm, data, fid, pin.LOCAL_WORLD_ALIGNED).vector.copy())
    R_b = data.oMi[1].rotation.copy()
    p_b = data.oMi[1].translation.copy()
    wheel_rel = []
    for c, fid in zip(cm.contacts, cm.contact_frames):
        J = pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)[0:3].copy()
        J[:, 0:6] = 0.0
        wheel_rel.append((R_b.T @ (data.oMf[fid].translation - p_b), R_b.T @ J))
    return Measurements(M=M, h=h, Minv=np.linalg.inv(M), Jc=Jc, Jc_dot_v=Jc_dot_v, Rc=Rc, pc=pc, R_b=R_b,
                        p_b=p_b, J_G=J_G, JG_dot_v=JG_dot_v, com=com, com_vel=A[0:3] @ v / mass,
                        k_G=A[3:6] @ v, frames=frames, wheel_rel=wheel_rel, stance=list(range(len(cm.contacts))))


def in_stance(cm: ControlModel, meas: Measurements, ref) -> Measurements:
    """The measurements of the contacts in stance (ref["contact_active"], default every contact)."""
    active = ref.get("contact_active")
    idx = list(range(len(cm.contacts))) if active is None else [i for i, a in enumerate(active) if a]
    if not idx:
        raise ValueError("no contact in stance")
    rows = [3 * i + r for i in idx for r in range(3)]
    return dataclasses.replace(meas, Jc=meas.Jc[rows], Jc_dot_v=meas.Jc_dot_v[rows], Rc=[meas.Rc[i] for i in idx],
                               wheel_rel=[meas.wheel_rel[i] for i in idx], stance=idx, all=meas)


def tasks_on(cm: ControlModel, ref, stance) -> list:
    """The spec tasks that are on: those ref["task_active"] (name → on) names as it says, the others by
    the default: every task but the swing tasks of contacts in stance."""
    names = [c.name for c in cm.contacts]
    given = ref.get("task_active") or {}
    return [t for t in cm.control.tasks
            if given.get(t.name, t.type not in CONTACT_TASKS or names.index(t.contact) not in stance)]


# ---- tasks and impedances -----------------------------------------------------------------------------

@dataclass
class Task:
    name: str
    level: int
    weight: float
    J: np.ndarray          # m × n
    Jdot_v: np.ndarray     # m
    xdd_ref: np.ndarray    # m: the feed-forward task acceleration x̃*
    tau_im: np.ndarray     # n: the task's own impedance torque (3.4)–(3.6)
    weight_block: int | None = None   # rows per block of its QP weights (task_weights): 1 for a frame task


def rotation_error(R_des, R):
    """Rotation vector e with exp(S(e)) R = R_des (world axes)."""
    return pin.log3(R_des @ R.T)


def build_tasks(cm: ControlModel, meas: Measurements, q, v, ref) -> list[Task]:
    g, n = cm.control.gains, cm.n
    tasks = []
    for t in tasks_on(cm, ref, meas.stance):
        if t.type == "orientation":
            J = np.zeros((3, n))
            J[:, 3:6] = np.eye(3)
            R_d = ref.get("base_rot", rpy_matrix(ref.get("base_rpy", np.zeros(3))))
            e = g["orientation_kp"] * (meas.R_b.T @ rotation_error(R_d, meas.R_b)) + g["orientation_kd"] * (
                ref.get("base_omega", np.zeros(3)) - v[3:6])
            tasks.append(Task(t.name, t.level, t.weight, J, np.zeros(3), np.zeros(3), J.T @ e))
        elif t.type == "swing":
            full = meas.all if meas.all is not None else meas
            i = [c.name for c in cm.contacts].index(t.contact)
            J, Jdv, p = full.Jc[3 * i:3 * i + 3], full.Jc_dot_v[3 * i:3 * i + 3], full.pc[i]
            p_d = np.asarray(ref["swing_pos"][i]) if "swing_pos" in ref else p
            v_d = np.asarray(ref["swing_vel"][i]) if "swing_vel" in ref else np.zeros(3)
            a_d = np.asarray(ref["swing_acc"][i]) if "swing_acc" in ref else np.zeros(3)
            e = g["swing_kp"] * (p_d - p) + g["swing_kd"] * (v_d - J @ v)
            tasks.append(Task(t.name, t.level, t.weight, J, Jdv, a_d, J.T @ e))
        elif t.type == "leg":      # (5.83) with the tendon (5.84) on base x, y
            i = [c.name for c in cm.contacts].index(t.contact)
            p, J, Jdv = meas.legs[i]
            p_d = np.asarray(ref["leg_pos"][i]) if "leg_pos" in ref else p
            v_d = np.asarray(ref["leg_vel"][i]) if "leg_vel" in ref else np.zeros(3)
            a_d = np.asarray(ref["leg_acc"][i]) if "leg_acc" in ref else np.zeros(3)
            pd = J @ v
            e = g["leg_com_kp"] * (p_d - p) + g["leg_com_kd"] * (v_d - pd)
            e[0:2] += g["tendon_kp"] * (cm.leg_rest[i][0:2] - p[0:2]) - g["tendon_kd"] * pd[0:2]
            tasks.append(Task(t.name, t.level, t.weight, J, Jdv, a_d, J.T @ e))
        elif t.type == "com":      # (3.4), the CoM rows of the centroidal task, with its altitude impedance
            e = g["com_kp"] * (ref["com_pos"] - meas.com) + g["com_kd"] * (ref["com_vel"] - meas.com_vel)
            tau_im = meas.J_G[0:3].T @ e
            if "height" in ref:
                tau_im = tau_im + height_impedance(cm, meas, v, ref)
            tasks.append(Task(t.name, t.level, t.weight, meas.J_G[0:3], meas.JG_dot_v[0:3],
                              np.asarray(ref["com_acc"], dtype=float), tau_im))
        elif t.type == "angular_momentum":   # (3.4), the angular-momentum rows of the centroidal task
            e = g["angmom_kd"] * (np.zeros(3) - meas.k_G)
            tasks.append(Task(t.name, t.level, t.weight, meas.J_G[3:6], meas.JG_dot_v[3:6],
                              np.asarray(ref.get("com_ang_acc", np.zeros(3)), dtype=float), meas.J_G[3:6].T @ e))
        elif t.type == "centroidal":
            e = np.concatenate([g["com_kp"] * (ref["com_pos"] - meas.com) + g["com_kd"] * (ref["com_vel"] - meas.com_vel),
                                g["angmom_kd"] * (np.zeros(3) - meas.k_G)])
            tau_im = meas.J_G.T @ e
            if "height" in ref:
                tau_im = tau_im + height_impedance(cm, meas, v, ref)
            tasks.append(Task(t.name, t.level, t.weight, meas.J_G, meas.JG_dot_v,
                              np.concatenate([ref["com_acc"], ref.get("com_ang_acc", np.zeros(3))]), tau_im))
        elif t.type == "wheels":
            J = np.zeros((len(cm.wheel_v), n))
            for r, iv in enumerate(cm.wheel_v):
                J[r, iv] = 1.0
            qw, vw = q[[iv + 1 for iv in cm.wheel_v]], v[cm.wheel_v]
            e = g["wheel_kp"][0] * (ref["wheel_pos"] - qw) + g["wheel_kd"][0] * (ref["wheel_vel"] - vw)
            tasks.append(Task(t.name, t.level, t.weight, J, np.zeros(len(cm.wheel_v)), np.array(ref["wheel_acc"]),
                              J.T @ e))
        else:
            p, R, J, Jdv = meas.frames[t.frame]
            p_d = ref.get(f"{t.name}_pos", p)
            R_d = ref.get(f"{t.name}_rot", R)
            vel = J @ v
            e = g["frame_kp"] * np.concatenate([p_d - p, rotation_error(R_d, R)]) + g["frame_kd"] * (
                ref.get(f"{t.name}_vel", np.zeros(6)) - vel)
            tasks.append(Task(t.name, t.level, t.weight, J, Jdv, np.array(ref.get(f"{t.name}_acc", np.zeros(6))),
                              J.T @ e, weight_block=1))
    tasks.sort(key=lambda t: t.level)  # stable: file order inside a level
    return tasks


def height_jacobian(cm: ControlModel, meas: Measurements) -> tuple[float, np.ndarray]:
    """(h, J_h): the CoM height above the base along z_b, h = e_zᵀ R_bᵀ(p_G − p_b), and its Jacobian
    from (4.18a): ḣ = e_zᵀ(R_bᵀ ṗ_G − v_b + p̃_G × ω_b)."""
    p_rel = meas.R_b.T @ (meas.com - meas.p_b)
    J = (meas.R_b.T @ meas.J_G[0:3])[2].copy()
    J[2] -= 1.0
    J[3:6] += (pin.skew(p_rel))[2]
    return float(p_rel[2]), J


def height_impedance(cm: ControlModel, meas: Measurements, v, ref) -> np.ndarray:
    """(4.31): τ = J_hᵀ [K (h^d − h) + D (ḣ^d − ḣ)], the centroidal task's own (altitude control)."""
    g = cm.control.gains
    h, J = height_jacobian(cm, meas)
    hd = float(np.asarray(ref["height"]).reshape(-1)[0])
    hd_v = float(np.asarray(ref.get("height_vel", 0.0)).reshape(-1)[0])
    return J * (g["rel_height_kp"][0] * (hd - h) + g["rel_height_kd"][0] * (hd_v - J @ v))


def indirect_impedance(cm: ControlModel, meas: Measurements, q, v, ref) -> np.ndarray:
    """Σ of the impedances that act on the whole body through every level: base orientation (3.7a),
    base position (3.7b), wheel centres relative to the base (3.8) (with per-axis gains: (4.34a) is its x_b
    row), wheel centres level along z_b (4.34b), the trot's inter-leg impedances (5.85), joint-limit
    potential (3.9)."""
    g, n = cm.control.gains, cm.n
    tau = np.zeros(n)
    R_b = meas.R_b
    J_bw = np.zeros((3, n))
    J_bw[:, 3:6] = R_b                      # world angular velocity of the base
    R_d = ref.get("base_rot", rpy_matrix(ref.get("base_rpy", np.zeros(3))))
    e_b = R_b.T @ rotation_error(R_d, R_b)           # gains act per base axis (yaw gain 0: free yaw)
    de_b = ref.get("base_omega", np.zeros(3)) - v[3:6]
    tau += J_bw.T @ (R_b @ (g["base_rot_kp"] * e_b + g["base_rot_kd"] * de_b))
    J_bv = np.zeros((3, n))
    J_bv[:, 0:3] = R_b
    if "base_pos" in ref:
        tau += J_bv.T @ (g["base_pos_kp"] * (ref["base_pos"] - meas.p_b)
                         + g["base_pos_kd"] * (ref.get("base_vel", np.zeros(3)) - R_b @ v[0:3]))
    for k, (p_rel, J_rel) in zip(meas.stance, meas.wheel_rel):
        p_des = ref["wheel_rel"][k] if "wheel_rel" in ref else cm.wheel_rel_nominal[k]
        tau += J_rel.T @ (g["wheel_rel_kp"] * (p_des - p_rel) - g["wheel_rel_kd"] * (J_rel @ v))
    if g["level_z_kp"][0] != 0.0 or g["level_z_kd"][0] != 0.0:     # (4.34b)
        z0, J0 = meas.wheel_rel[0][0][2], meas.wheel_rel[0][1][2]
        for p_rel, J_rel in meas.wheel_rel[1:]:
            Jz = J0 - J_rel[2]
            tau += Jz * (-g["level_z_kp"][0] * (z0 - p_rel[2]) - g["level_z_kd"][0] * (Jz @ v))
    tau += leg_pair_impedance(cm, meas, v, ref)
    tau += limit_potential(cm, q, v)
    return tau


def trot_roles(cm: ControlModel, stance, ref) -> tuple[int, int, int, int] | None:
    """(swing front, swing hind, stance front, stance hind) of a trot (thesis §5.3.9): a LEG task on, four
    legs, two diagonal ones swinging (front: leg_rest x > 0, left: y > 0); None otherwise."""
    if len(cm.contacts) != 4 or not any(t.type == "leg" for t in tasks_on(cm, ref, stance)):
        return None
    swing = [i for i in range(4) if i not in stance]
    st = [i for i in range(4) if i in stance]
    front = [cm.leg_rest[i][0] > 0.0 for i in range(4)]
    left = [cm.leg_rest[i][1] > 0.0 for i in range(4)]
    if len(swing) != 2 or front[swing[0]] == front[swing[1]] or left[swing[0]] == left[swing[1]]:
        return None
    swf, swh = sorted(swing, key=lambda i: not front[i])
    stf, sth = sorted(st, key=lambda i: not front[i])
    return swf, swh, stf, sth


def leg_pair_impedance(cm: ControlModel, meas: Measurements, v, ref) -> np.ndarray:
    """(5.85)–(5.86), written from the thesis: Γ_f = J_fᵀ[K e_f + D ė_f], Γ_h = J_hᵀ[K e_h + D ė_h] with
    J_f = [S_x(J_swf + J_sth); S_y(J_swf + J_stf); S_z(J_swf − J_swh)], e_f = −[S_x(Δ_swf + Δ_sth);
    S_y(Δ_swf + Δ_stf); S_z(p̃_swf − p̃_swh)] (Δ_i = p̃_i − P̃_i; the z row's printed p̃_swf + p̃_swh^d is
    an erratum), ė_f = −J_f v, and Γ_h the same with swf ↔ swh, stf ↔ sth."""
    g = cm.control.gains
    tau = np.zeros(cm.n)
    if not (np.any(g["leg_pair_kp"]) or np.any(g["leg_pair_kd"])) or not meas.legs:
        return tau
    roles = trot_roles(cm, meas.stance, ref)
    if roles is None:
        return tau
    swf, swh, stf, sth = roles
    p = [meas.legs[i][0] for i in range(4)]
    J = [meas.legs[i][1] for i in range(4)]
    dev = [p[i] - cm.leg_rest[i] for i in range(4)]
    for a, (x_mate, y_mate, z_other) in ((swf, (sth, stf, swh)), (swh, (stf, sth, swf))):
        Jf = np.array([J[a][0] + J[x_mate][0], J[a][1] + J[y_mate][1], J[a][2] - J[z_other][2]])
        e = -np.array([dev[a][0] + dev[x_mate][0], dev[a][1] + dev[y_mate][1], p[a][2] - p[z_other][2]])
        tau += Jf.T @ (g["leg_pair_kp"] * e + g["leg_pair_kd"] * (-(Jf @ v)))
    return tau


def limit_potential(cm: ControlModel, q, v) -> np.ndarray:
    """(3.9): τ = −Sᵀ(∂V/∂q + D q̇) for V = ½ k Σ (depth into the margin)², active inside the margin."""
    g = cm.control.gains
    k, d, margin = g["limit_kp"][0], g["limit_kd"][0], g["limit_margin"][0]
    tau_a = np.zeros(cm.na)
    if k == 0.0:
        return cm.S.T @ tau_a
    qa = cm.S @ np.r_[np.zeros(6), q[7:]]
    va = cm.S @ v
    for i in range(cm.na):
        lo, hi = cm.q_lower[i] + margin, cm.q_upper[i] - margin
        if qa[i] < lo:
            tau_a[i] = k * (lo - qa[i]) - d * va[i]
        elif qa[i] > hi:
            tau_a[i] = k * (hi - qa[i]) - d * va[i]
    return cm.S.T @ tau_a


def rpy_matrix(rpy):
    """R = Rz(γ) Ry(β) Rx(α) for θ_b = [α, β, γ] (the convention of Θ in (3.36))."""
    a, b, c = rpy
    return pin.rpy.rpyToMatrix(a, b, c)


# ---- projections (2.49)–(2.69) ------------------------------------------------------------------------

@dataclass
class ContactDynamics:
    Lambda_c: np.ndarray
    Jbar_c: np.ndarray     # n × k, M⁻¹ J_cᵀ Λ_c
    N_c: np.ndarray        # n × n
    h_c: np.ndarray        # k: μ_c + ρ_c of (2.51)


def contact_dynamics(meas: Measurements) -> ContactDynamics:
    Jc, Minv = meas.Jc, meas.Minv
    Lc = np.linalg.inv(Jc @ Minv @ Jc.T)
    Jbar = Minv @ Jc.T @ Lc
    Nc = np.eye(Minv.shape[0]) - Jbar @ Jc
    h_c = Jbar.T @ meas.h - Lc @ meas.Jc_dot_v
    return ContactDynamics(Lc, Jbar, Nc, h_c)


@dataclass
class Prioritized:
    J_pre: np.ndarray      # J_t N_pre(t)
    Lambda: np.ndarray     # Λ_{t|pre}
    JbarT: np.ndarray      # J̄_{t|pre}ᵀ = Λ J_pre M⁻¹   (m × n)
    h_pre: np.ndarray      # μ_{t|pre} + ρ_{t|pre} (2.69e,f)
    N_pre: np.ndarray      # N_pre(t), the null space this task lives in


def prioritize(cm: ControlModel, meas: Measurements, cd: ContactDynamics, tasks, v) -> list[Prioritized]:
    """(2.69): each task projected into the null space of the contacts and of every task before it."""
    Minv, n, delta = meas.Minv, cm.n, cm.control.damping
    N = cd.N_c.copy()
    out = []
    for t in tasks:
        Jp = t.J @ N
        X = Jp @ Minv @ Jp.T
        Lam = np.linalg.inv(X + delta * max(float(np.max(np.diag(X))), 1e-300) * np.eye(t.J.shape[0]))
        JbarT = Lam @ Jp @ Minv
        h_pre = Lam @ (t.J @ Minv @ cd.N_c.T @ meas.h + t.J @ cd.Jbar_c @ meas.Jc_dot_v - t.Jdot_v)
        out.append(Prioritized(Jp, Lam, JbarT, h_pre, N.copy()))
        N = N - JbarT.T @ Jp
    return out


def gamma(tasks, pri, tau_indirect) -> np.ndarray:
    """Prioritized impedance controller Γ (3.10), see the module docstring."""
    return sum(p.J_pre.T @ (p.JbarT @ (t.tau_im + tau_indirect)) for t, p in zip(tasks, pri))


# ---- projectors and W = (P Sᵀ)⁺ P (2.56)–(2.67), (3.13) -------------------------------------------------

def projector(kind: str, meas: Measurements, cd: ContactDynamics, S: np.ndarray) -> np.ndarray:
    if kind == "direct":
        return cd.N_c.T                                     # (2.57), (2.60)
    if kind == "osc":
        return S @ cd.N_c @ meas.Minv                       # (2.63)
    if kind == "qr":
        Q, _ = np.linalg.qr(meas.Jc.T, mode="complete")     # (2.64): J_cᵀ = Q [R; 0]
        return Q[:, meas.Jc.shape[0]:].T                    # (2.67): S_u Qᵀ
    raise ValueError(kind)


def w_matrix(P, S) -> np.ndarray:
    return np.linalg.pinv(P @ S.T, rcond=1e-12) @ P


def pinv_torque(cm, meas, cd, tasks, pri, Gamma, kind="qr"):
    """(3.13) with F_{t|pre} of (2.68): τ = W [Γ + Σ_t J_{t|pre}ᵀ F_{t|pre}]."""
    Minv = meas.Minv
    H = np.zeros(cm.n)
    for t, p in zip(tasks, pri):
        F = p.Lambda @ t.xdd_ref + p.h_pre - p.Lambda @ t.J @ Minv @ H
        H = H + p.J_pre.T @ F
    return w_matrix(projector(kind, meas, cd, cm.S), cm.S) @ (Gamma + H)


# ---- inequality constraints (3.19) / (3.39) ----------------------------------------------------------

def euler_rates(rpy, omega_b):
    """Θ of (3.36) (ω_b = Θ θ̇, base frame), θ̇ = Θ⁻¹ ω_b (3.37a) and Θ̇ θ̇."""
    a, b, _ = rpy
    Th = np.array([[1, 0, -math.sin(b)], [0, math.cos(a), math.cos(b) * math.sin(a)],
                   [0, -math.sin(a), math.cos(a) * math.cos(b)]])
    th_dot = np.linalg.solve(Th, omega_b)
    ad, bd, _ = th_dot
    Th_dot = np.array([[0, 0, -math.cos(b) * bd],
                       [0, -math.sin(a) * ad, -math.sin(b) * math.sin(a) * bd + math.cos(b) * math.cos(a) * ad],
                       [0, -math.cos(a) * ad, -math.sin(a) * math.cos(b) * ad - math.cos(a) * math.sin(b) * bd]])
    return Th, th_dot, Th_dot @ th_dot


def constraint_rows(cm, meas, q, v, D, e, Gamma, cd):
    """(3.39) for a decision vector x with τ = D x + e: returns (A, lb, ub) — rows: torques (na),
    base position (3), base Euler angles (3), joint positions (na), joint velocities (na),
    unilateral (n_c), friction pyramid (4 n_c)."""
    S, Minv, Jc, dt, mu = cm.S, meas.Minv, meas.Jc, cm.control.period, cm.control.friction
    # (3.20a)/(3.33): F_c = A_c x + B_c ; (3.20b)/(3.35): q̈ = A_q x + B_q
    A_c = -cd.Jbar_c.T @ S.T @ D
    B_c = cd.h_c + cd.Jbar_c.T @ Gamma - cd.Jbar_c.T @ S.T @ e
    A_q = Minv @ (Jc.T @ A_c + S.T @ D)
    B_q = Minv @ (Jc.T @ B_c + S.T @ e - meas.h - Gamma)
    rows, lo, hi = [D], [-cm.tau_max - e], [cm.tau_max - e]
    # base position (3.39b), (3.38)
    R_b, v_b, w_b = meas.R_b, v[0:3], v[3:6]
    pdot = R_b @ v_b
    rows.append(0.5 * dt ** 2 * R_b @ A_q[0:3])
    c = meas.p_b + pdot * dt + 0.5 * dt ** 2 * R_b @ (B_q[0:3] + np.cross(w_b, v_b))
    lo.append(np.array(cm.control.base_pos_min) - c)
    hi.append(np.array(cm.control.base_pos_max) - c)
    # base orientation (3.39c), (3.36)-(3.37)
    rpy = pin.rpy.matrixToRpy(R_b)
    Th, th_dot, Thd_thd = euler_rates(rpy, w_b)
    Th_inv = np.linalg.inv(Th)
    rows.append(0.5 * dt ** 2 * Th_inv @ A_q[3:6])
    c = rpy + th_dot * dt + 0.5 * dt ** 2 * Th_inv @ (B_q[3:6] - Thd_thd)
    lo.append(np.array(cm.control.base_rpy_min) - c)
    hi.append(np.array(cm.control.base_rpy_max) - c)
    # joint positions and velocities one step ahead (3.39d,e)
    qa = S @ np.r_[np.zeros(6), q[7:]]
    va = S @ v
    rows.append(0.5 * dt ** 2 * S @ A_q)
    c = qa + va * dt + 0.5 * dt ** 2 * S @ B_q
    lo.append(cm.q_lower - c)
    hi.append(cm.q_upper - c)
    rows.append(dt * S @ A_q)
    c = va + dt * S @ B_q
    lo.append(-cm.v_max - c)
    hi.append(cm.v_max - c)
    # contacts (3.39f-j): u·F ≥ 0, |t·F|, |b·F| ≤ μ/√2 u·F
    k = mu / math.sqrt(2.0)
    for i, R_c in enumerate(meas.Rc):
        t_c, b_c, u_c = R_c[:, 0], R_c[:, 1], R_c[:, 2]
        Ai, Bi = A_c[3 * i:3 * i + 3], B_c[3 * i:3 * i + 3]
        rows.append((u_c @ Ai)[None])
        lo.append(np.array([-(u_c @ Bi)]))
        hi.append(np.array([INF]))
        for d in (t_c, -t_c, b_c, -b_c):
            rows.append(((k * u_c - d) @ Ai)[None])
            lo.append(np.array([-((k * u_c - d) @ Bi)]))
            hi.append(np.array([INF]))
    # rows saturated by a higher level must stay feasible at rounding level: relax every row by RELAX
    return (np.vstack(rows), np.concatenate(lo) - RELAX, np.concatenate(hi) + RELAX, (A_c, B_c, A_q, B_q))


# ---- QP with Clarabel -----------------------------------------------------------------------------

def solve_qp(H, g, A, lb, ub):
    """min ½xᵀHx + gᵀx s.t. lb ≤ A x ≤ ub with Clarabel; returns (x, status) with status 0 = solved."""
    import clarabel
    from scipy import sparse
    scale = 1.0 / max(float(np.max(np.abs(np.diag(H)))), 1e-300)   # same minimizer, better conditioned
    H, g = H * scale, g * scale
    rows, rhs = [], []
    for i in range(A.shape[0]):
        if np.isfinite(ub[i]):
            rows.append(A[i])
            rhs.append(ub[i])
        if np.isfinite(lb[i]):
            rows.append(-A[i])
            rhs.append(-lb[i])
    Aq = np.array(rows) if rows else np.zeros((0, H.shape[0]))
    for tol in (1e-11, 1e-8):   # the tighter first; the polish below finishes either exactly
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = tol
        solver = clarabel.DefaultSolver(sparse.csc_matrix(np.triu(H)), g, sparse.csc_matrix(Aq), np.array(rhs),
                                        [clarabel.NonnegativeConeT(len(rhs))], settings)
        sol = solver.solve()
        ok = str(sol.status) in ("Solved", "AlmostSolved")
        if ok:
            break
    x = np.array(sol.x)
    if ok and rows:
        x = _polish(H, g, Aq, np.array(rhs), x, np.array(sol.z))
    return x, 0 if ok else -1


def _polish(H, g, A, b, x, z):
    """Finish Clarabel's answer exactly: an interior point stops ~1e-9 short in objective, which in the
    flat (ε-regularized) directions of these Hessians is far from the optimum. Starting from the rows
    Clarabel found active, a few primal active-set steps on the KKT system (add the most violated row,
    drop the most negative multiplier) reach the point that is primal- and dual-feasible to rounding."""
    n = H.shape[0]
    tol = 1e-9 * np.maximum(1.0, np.abs(b))
    scale = max(1.0, float(np.max(np.abs(z))))
    candidates = [int(i) for i in np.where((z > 1e-6 * scale) | (b - A @ x < tol))[0]]
    work = []
    for i in sorted(candidates, key=lambda i: -z[i]):   # a linearly independent subset, largest z first
        rows = A[work + [i]]
        if np.linalg.matrix_rank(rows, tol=1e-10 * max(1.0, float(np.max(np.abs(rows))))) == len(work) + 1:
            work.append(i)
    work.sort()
    for _ in range(4 * (len(b) + n)):
        if work:
            Aa = A[work]
            K = np.block([[H, Aa.T], [Aa, np.zeros((len(work), len(work)))]])
            sol = np.linalg.lstsq(K, np.r_[-g, b[work]], rcond=None)[0]
            xp, lam = sol[:n], sol[n:]
        else:
            xp, lam = np.linalg.solve(H, -g), np.zeros(0)
        if lam.size and lam.min() < -1e-10 * max(1.0, float(np.max(np.abs(lam)))):
            # dependent active rows (a friction pyramid at zero force): the multipliers are not unique,
            # a non-negative set of them may still exist
            from scipy.optimize import nnls
            r = -(H @ xp + g)
            lam_nn, res = nnls(A[work].T, r)
            if res > 1e-9 * max(1.0, float(np.linalg.norm(r))):
                work.pop(int(np.argmin(lam)))
                continue
        viol = A @ xp - b - tol
        if viol.max() > 0:
            i = int(np.argmax(viol))
            if i in work:
                break
            work.append(i)
            continue
        return xp
    return _enumerate_active(H, g, A, b, candidates, tol, x)


def _enumerate_active(H, g, A, b, candidates, tol, x):
    """The exact optimum when the active-set steps cycle on degenerate rows (a friction pyramid at zero
    force: five rows through one point of a 3-D force): every subset of Clarabel's near-active rows,
    smallest first, solved as an equality-constrained QP; the first primal-feasible one with
    non-negative multipliers is the optimum (H is positive definite: the KKT point is unique)."""
    import itertools
    n = H.shape[0]
    for size in range(len(candidates) + 1):
        if size > 12:
            break
        for work in itertools.combinations(candidates, size):
            work = list(work)
            Aa = A[work]
            K = np.block([[H, Aa.T], [Aa, np.zeros((size, size))]])
            try:
                sol = np.linalg.solve(K, np.r_[-g, b[work]])
            except np.linalg.LinAlgError:
                continue
            xp, lam = sol[:n], sol[n:]
            if lam.size and lam.min() < -1e-10 * max(1.0, float(np.max(np.abs(lam)))):
                continue
            if np.max(A @ xp - b - tol) <= 0:
                return xp
    return x


def task_weights(A_t, weight, block=None):
    """Row weights of one task in a QP cost: weight / max diag(A_bᵀA_b) for each block b of ``block`` rows
    (default: the whole task; a frame task: each row, Task.weight_block). Each task enters normalized by
    its own scale (a CoM row moves ~1e-2 m/s² per N m, a wheel row ~1e2 rad/s²), so one weight and one ε
    mean the same for every task and every level: cond(H) ≲ max weight / ε. A frame task row by row: an
    end effector moves ~1e1 m/s² per N m along a row the shoulder and elbow drive and ~1e3 rad/s² about a
    light wrist, and with one scale for its six rows (the wrist's) its translation weighed 1e-4 and
    ε |τ|² let the arm fall under gravity."""
    m = A_t.shape[0]
    block = m if block is None else block
    w = np.empty(m)
    for b0 in range(0, m, block):
        blk = A_t[b0:b0 + block]
        s = float(np.max(np.sum(blk * blk, axis=0)))
        w[b0:b0 + block] = weight / (s if s > 1e-300 else 1.0)
    return w


# ---- the controllers --------------------------------------------------------------------------------

CONTROLLERS = abi.controllers()


class OracleController:
    """``step(q, v, ref, t) -> (tau (na), info)`` for one of :data:`CONTROLLERS`."""

    def __init__(self, robot: str, kind: str = "phqp", projector: str = "qr", profile: str | None = None):
        if kind not in CONTROLLERS:
            raise ValueError(f"unknown controller {kind!r}")
        self.cm = load_control_model(robot, profile)
        self.kind, self.projector = kind, projector
        self.actuated_joints = self.cm.actuated

    def compute(self, q, v, ref):
        """All intermediate quantities of one tick (for the tests) and the torque."""
        cm = self.cm
        meas = in_stance(cm, measure(cm, q, v), ref)
        q, v = cm.minimal(q, v)                            # the controller's coordinates from here on
        tasks = build_tasks(cm, meas, q, v, ref)
        cd = contact_dynamics(meas)
        pri = prioritize(cm, meas, cd, tasks, v)
        tau_ind = indirect_impedance(cm, meas, q, v, ref)
        G = gamma(tasks, pri, tau_ind)
        out = dict(meas=meas, tasks=tasks, cd=cd, pri=pri, Gamma=G, tau_indirect=tau_ind)
        P = projector(self.projector, meas, cd, cm.S)
        W = w_matrix(P, cm.S)
        if self.kind == "pinv":
            tau = pinv_torque(cm, meas, cd, tasks, pri, G, self.projector)
            status = []
        elif self.kind == "pwqp":
            tau, status = self._pwqp(meas, cd, tasks, pri, G, q, v)
        else:
            groups = _levels(tasks, pri) if self.kind == "phwqp" else [[(t, p)] for t, p in zip(tasks, pri)]
            tau, status = self._hierarchical(meas, cd, groups, G, W, q, v)
        # contact force and q̈ implied by τ under the dynamics of (3.12)
        Fs = -cd.Jbar_c.T @ cm.S.T @ tau + cd.h_c + cd.Jbar_c.T @ G
        qdd = meas.Minv @ (meas.Jc.T @ Fs + cm.S.T @ tau - meas.h - G)
        Fc = np.zeros(3 * len(cm.contacts))        # contact order, zero for the contacts not in stance
        for j, i in enumerate(meas.stance):
            Fc[3 * i:3 * i + 3] = Fs[3 * j:3 * j + 3]
        out.update(tau=tau, qp_status=status, Fc=Fc, qdd=qdd, W=W)
        return out

    def step(self, q, v, ref, t=0.0):
        t0 = time.perf_counter()
        out = self.compute(q, v, ref)
        info = dict(qp_status=out["qp_status"], contact_forces=out["Fc"],
                    tick_us=(time.perf_counter() - t0) * 1e6)
        return out["tau"], info

    # P-WQP (3.14)-(3.20): one QP over τ, every task weighted, tasks still null-space prioritized
    def _pwqp(self, meas, cd, tasks, pri, G, q, v):
        cm, Minv, S = self.cm, meas.Minv, self.cm.S
        A_rows, B_rows, w_rows = [], [], []
        P = np.zeros((cm.n, cm.n))                         # Σ_{t<i} J_{t|pre}ᵀ J̄_{t|pre}ᵀ
        for t, p in zip(tasks, pri):
            A_t = p.J_pre @ Minv @ S.T + t.J @ Minv @ P @ S.T                              # (3.17a)
            B_t = -p.J_pre @ Minv @ G - t.J @ Minv @ P @ G - np.linalg.solve(p.Lambda, p.h_pre)  # (3.17b)
            A_rows.append(A_t)
            B_rows.append(B_t)
            w_rows.append(task_weights(A_t, t.weight, t.weight_block))
            P = P + p.J_pre.T @ p.JbarT
        A, B, w = np.vstack(A_rows), np.concatenate(B_rows), np.concatenate(w_rows)
        xdd = np.concatenate([t.xdd_ref for t in tasks])
        eps = cm.control.regularization
        H = A.T @ (w[:, None] * A) + eps * np.eye(cm.na)
        g = -A.T @ (w * (xdd - B))
        Ac, lb, ub, _ = constraint_rows(cm, meas, q, v, np.eye(cm.na), np.zeros(cm.na), G, cd)
        tau, st = solve_qp(H, g, Ac, lb, ub)
        return tau, [st]

    # P-HQP (3.22)-(3.40) and P-HWQP (Algorithm 1): one QP per level over τ_i
    def _hierarchical(self, meas, cd, groups, G, W, q, v):
        cm, Minv, S, eps = self.cm, meas.Minv, self.cm.S, self.cm.control.regularization
        Z = internal_force_torques(cm, meas) if cm.control.internal_forces else np.zeros((cm.na, 0))
        L = np.zeros(cm.na)          # Σ τ_t of the levels done (actuated space)
        Hsum = np.zeros(cm.n)        # Σ J_{t|pre}ᵀ F_{t|pre} of the levels done
        tau = np.zeros(cm.na)
        e = np.zeros(cm.na)          # W Σ_{t<i} N_pre(t)ᵀ Sᵀ τ_t
        status = []
        for group in groups:
            N_pre = group[0][1].N_pre
            D = W @ N_pre.T @ S.T                            # (3.31)
            A_rows, B_rows, w_rows = [], [], []
            P = np.zeros((cm.n, cm.n))                       # P_j of Algorithm 1
            for t, p in group:
                U = p.Lambda @ t.J @ Minv @ P @ S.T
                V = p.Lambda @ t.J @ Minv @ (Hsum + P @ (S.T @ L - G))
                A_rows.append(p.J_pre @ Minv @ S.T + np.linalg.solve(p.Lambda, U))
                B_rows.append(p.J_pre @ Minv @ (S.T @ L - G) + np.linalg.solve(p.Lambda, V - p.h_pre))
                w_rows.append(task_weights(A_rows[-1], t.weight, t.weight_block))
                P = P + p.J_pre.T @ p.JbarT
            A, B, w = np.vstack(A_rows), np.concatenate(B_rows), np.concatenate(w_rows)
            xdd = np.concatenate([t.xdd_ref for t, _ in group])
            H = A.T @ (w[:, None] * A) + eps * np.eye(cm.na)
            g = -A.T @ (w * (xdd - B))
            nz = Z.shape[1]                    # the internal forces y: tau_i = D x + Z y, cost eps |y|^2
            H = np.block([[H, np.zeros((cm.na, nz))], [np.zeros((nz, cm.na)), eps * np.eye(nz)]])
            g = np.r_[g, np.zeros(nz)]
            Ac, lb, ub, _ = constraint_rows(cm, meas, q, v, np.hstack([D, Z]), e, G, cd)
            x, st = solve_qp(H, g, Ac, lb, ub)
            status.append(st)
            if st != 0:
                x = np.zeros(cm.na + nz)   # a failed level contributes nothing; the levels above stand
            tau_i = x[:cm.na]
            L = L + tau_i
            Hsum = Hsum + P @ (S.T @ L - G)
            tau = tau + D @ tau_i + Z @ x[cm.na:]
            e = tau.copy()
        return tau, status


def internal_force_torques(cm: ControlModel, meas: Measurements) -> np.ndarray:
    """Z (na × nz) = S J_cᵀ N_fᵀ, N_f an orthonormal basis (rows) of the contact forces f with
    (J_c U)ᵀ f = 0 (U the unactuated columns: the base, passive joints): τ + Z y changes the contact
    forces by −N_fᵀ y and no acceleration (``control.internal_forces``). None when J_c U has at least
    as many columns as rows (k ≤ n_u: two point feet, whose one internal force along the line through
    them is then left to (3.31))."""
    from scipy.linalg import null_space
    unact = [i for i in range(cm.n) if not cm.S[:, i].any()]
    if len(unact) >= meas.Jc.shape[0]:      # as the C tick: none when J_c U is square or wide (two feet)
        return np.zeros((cm.na, 0))
    Nf = null_space(meas.Jc[:, unact].T).T
    return cm.S @ meas.Jc.T @ Nf.T


def _levels(tasks, pri):
    out = {}
    for t, p in zip(tasks, pri):
        out.setdefault(t.level, []).append((t, p))
    return [out[k] for k in sorted(out)]
