"""The controller a robot.toml gets when it names no [[tasks]]: a task hierarchy and gains scaled to the
robot (docs/default_controller.md has the rule and its reasons).

A robot.toml of [robot], [[contacts]] and [nominal.q_stand] is enough; everything below is computed from
the URDF at the standing posture q_stand (base level, its origin at the world origin):

- base height: the lowest contact point on z = 0, h_b = −min_i p_c,i[z];
- tasks: level 1 the CoM (``com``) and the base orientation (``orientation``); level 2 a ``swing`` task
  per point contact (on only while its contact is out of the stance set) and the wheel joints
  (``wheels``) when there are wheel contacts;
- gains, each task critically damped at a frequency scaled to the robot, on the inertia the task sees
  at q_stand (its operational-space inertia Λ = (J N_c M⁻¹ Jᵀ)⁻¹ with the contacts in stance, N_c of
  (2.58)): with ω_G = 2 √(g / l), l the CoM height above the ground,

      com_kp = m ω_G²,                 com_kd = 2 m ω_G              (m the mass: Λ of the CoM ≈ m)
      orientation_kp = diag(Λ_o) ω_o², orientation_kd = 2 diag(Λ_o) ω_o   (Λ_o: every contact in stance)
      swing_kp = λ_s ω_s²,             swing_kd = 2 λ_s ω_s          (λ_s: the smallest eigenvalue of
                                                                      the swing Λ of any foot, the
                                                                      others in stance)
      ω_o = ω_s = 2 ω_G, lowered where needed so that k_d dt / λ_min ≤ 1/2 (the damping of one control
      period stays well inside explicit-Euler stability on the task's lightest direction)
      angmom_kd = 2 ω_G (a ``centroidal`` task's angular-momentum damping)
      wheel_kp = 0.1 m, wheel_kd = 0.01 m  (per N m/rad, N m s/rad: rolling-resistance compensation)

  and every other gain 0. For TowrISIR (m = 100 kg, l = 0.473 m) this rule gives ω_G = 9.1 rad/s
  (1.45 Hz), com_kp = 8.3e3 N/m, com_kd = 1.8e3 N s/m: the hand-tuned 9e3 / 1.9e3 of its robot.toml.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import centroidal as cen
from . import dynamics as dyn
from .contacts import contact_point
from .mechanism import mechanism
from .model import RobotModel

GRAVITY = 9.81


@dataclass(frozen=True)
class Stand:
    """The robot at q_stand, base level with its origin at the world origin."""
    contact_points: np.ndarray   # (nc, 3)
    contact_jacobians: list      # nc × (3, n̲), J_c T of each contact (codegen/contacts.py, (5.20))
    base_height: float           # the lowest contact point on z = 0
    com: np.ndarray              # (3) whole-body CoM, base frame
    mass: float
    M: np.ndarray                # (n̲, n̲) mass matrix in the controller's coordinates (M̲ = TᵀMT, (5.10a))

    @property
    def com_height(self) -> float:
        """The CoM above the ground."""
        return float(self.com[2]) + self.base_height


def stand_q(model: RobotModel, q_stand: dict) -> list[float]:
    """q (nq) at q_stand: base at the origin, level; unlisted joints at 0."""
    return [0.0] * 6 + [1.0] + [float(q_stand.get(b.name, 0.0)) for b in model.joints]


def stand(model: RobotModel, spec) -> Stand:
    """The Stand at q_stand, its inertias and Jacobians in the controller's minimal coordinates
    (codegen/mechanism.py; the tree's own without [[couplings]])."""
    T = mechanism(model, spec.couplings).T
    qs = stand_q(model, spec.q_stand)
    kin = [contact_point(model, qs, c) for c in spec.contacts]
    pts = np.array([[float(x) for x in p] for p, _, _ in kin])
    M, _ = dyn.crba(model, qs)
    com = np.array([float(x) for x in cen.com(model, qs)])
    return Stand(contact_points=pts, contact_jacobians=[np.array(J, dtype=float) @ T for _, _, J in kin],
                 base_height=-float(np.min(pts[:, 2])) if len(pts) else 0.0, com=com,
                 mass=float(model.total_mass), M=T.T @ np.array(M, dtype=float) @ T)


def default_tasks(spec):
    """The default hierarchy (module docstring) as TaskSpecs, in file order."""
    from .spec import TaskSpec
    tasks = [TaskSpec("com", "com", 1), TaskSpec("orientation", "orientation", 1)]
    tasks += [TaskSpec(f"swing_{c.name}", "swing", 2, contact=c.name) for c in spec.contacts if c.type == "point"]
    if any(c.type == "wheel" for c in spec.contacts):
        tasks.append(TaskSpec("wheels", "wheels", 2))
    return tuple(tasks)


def task_inertia(M: np.ndarray, Jc: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Λ = (J N_c M⁻¹ Jᵀ)⁻¹ of a task J with the contact rows Jc held (N_c of (2.58); Jc may be empty)."""
    Minv = np.linalg.inv(M)
    if Jc.shape[0]:
        Lc = np.linalg.inv(Jc @ Minv @ Jc.T)
        N = np.eye(M.shape[0]) - Minv @ Jc.T @ Lc @ Jc
    else:
        N = np.eye(M.shape[0])
    return np.linalg.inv(J @ N @ Minv @ J.T)


def capped_frequency(w: float, kd_per_w: float, lam_min: float, period: float) -> float:
    """w lowered so that the damping k_d = kd_per_w w keeps k_d dt / λ_min <= 1/2."""
    return min(w, 0.5 * lam_min / (kd_per_w * period)) if kd_per_w > 0 else w


def scaled_gains(model: RobotModel, spec, period: float = 0.002) -> dict:
    """Every gain of wbc_config by the rule of the module docstring (numpy arrays, sizes of GAIN_SIZES)."""
    from .spec import GAIN_SIZES
    st = stand(model, spec)
    m = st.mass
    l = max(st.com_height, 1e-3)
    w_G = 2.0 * math.sqrt(GRAVITY / l)
    M, rows = st.M, st.contact_jacobians
    n = M.shape[0]
    Jc = np.vstack(rows) if rows else np.zeros((0, n))
    J_o = np.zeros((3, n))
    J_o[:, 3:6] = np.eye(3)
    L_o = task_inertia(M, Jc, J_o)
    I = np.maximum(np.diag(L_o), 1e-12)
    w_o = capped_frequency(2.0 * w_G, 2.0 * float(np.max(I)), float(np.min(np.linalg.eigvalsh(L_o))), period)
    points = [i for i, c in enumerate(spec.contacts) if c.type == "point"]
    lam_s = min((float(np.min(np.linalg.eigvalsh(task_inertia(
        M, np.vstack([rows[j] for j in range(len(rows)) if j != i]), rows[i])))) for i in points), default=1.0)
    w_s = capped_frequency(2.0 * w_G, 2.0 * lam_s, lam_s, period)
    g = {k: np.zeros(n) for k, n in GAIN_SIZES.items()}
    g["com_kp"] = np.full(3, m * w_G ** 2)
    g["com_kd"] = np.full(3, 2.0 * m * w_G)
    g["angmom_kd"] = np.full(3, 2.0 * w_G)
    g["orientation_kp"] = I * w_o ** 2
    g["orientation_kd"] = 2.0 * I * w_o
    g["swing_kp"] = np.full(3, lam_s * w_s ** 2)
    g["swing_kd"] = np.full(3, 2.0 * lam_s * w_s)
    g["wheel_kp"] = np.array([0.1 * m])
    g["wheel_kd"] = np.array([0.01 * m])
    return g
