"""The controller a robot.toml gets when it names no [[tasks]]: a task hierarchy and gains scaled to the
robot (docs/default_controller.md has the rule and its reasons).

A robot.toml of [robot], [[contacts]] and [nominal.q_stand] is enough; everything below is computed from
the URDF at the standing posture q_stand (base level, its origin at the world origin):

- base height: the lowest contact point on z = 0, h_b = −min_i p_c,i[z];
- tasks: level 1 the CoM (``com``) and the base orientation (``orientation``); level 2 a ``swing`` task
  per point contact (on only while its contact is out of the stance set) and the wheel joints
  (``wheels``) when there are wheel contacts;
- gains, from the mass m, the CoM height above the ground l, the centroidal rotational inertia I_G
  (diagonal) and the mass of the legs m_leg = (m − m_base) / n_contacts, with ω_G = 2 √(g / l):

      com_kp = m ω_G²,              com_kd = 2 m ω_G                (CoM, critically damped)
      orientation_kp = I_G ω_o²,    orientation_kd = 2 I_G ω_o,     ω_o = 2 ω_G
      swing_kp = m_leg ω_s²,        swing_kd = 2 m_leg ω_s,         ω_s = 2 ω_G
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
from .model import RobotModel

GRAVITY = 9.81


@dataclass(frozen=True)
class Stand:
    """The robot at q_stand, base level with its origin at the world origin."""
    contact_points: np.ndarray   # (nc, 3)
    base_height: float           # the lowest contact point on z = 0
    com: np.ndarray              # (3) whole-body CoM, base frame
    mass: float
    base_mass: float
    I_G: np.ndarray              # (3, 3) centroidal rotational inertia

    @property
    def com_height(self) -> float:
        """The CoM above the ground."""
        return float(self.com[2]) + self.base_height


def stand_q(model: RobotModel, q_stand: dict) -> list[float]:
    """q (nq) at q_stand: base at the origin, level; unlisted joints at 0."""
    return [0.0] * 6 + [1.0] + [float(q_stand.get(b.name, 0.0)) for b in model.joints]


def stand(model: RobotModel, spec) -> Stand:
    qs = stand_q(model, spec.q_stand)
    pts = np.array([[float(x) for x in contact_point(model, qs, c)[0]] for c in spec.contacts])
    local = dyn.placements(model, qs)
    _, Ic = dyn.crba(model, qs, local)
    I_G = cen.centroidal_inertia(model, qs, local[0], Ic[0])
    com = np.array([float(x) for x in cen.com(model, qs)])
    mass = float(model.total_mass)
    return Stand(contact_points=pts, base_height=-float(np.min(pts[:, 2])) if len(pts) else 0.0, com=com,
                 mass=mass, base_mass=float(model.bodies[0].inertia.mass),
                 I_G=np.array(I_G[3:6, 3:6], dtype=float))


def default_tasks(spec):
    """The default hierarchy (module docstring) as TaskSpecs, in file order."""
    from .spec import TaskSpec
    tasks = [TaskSpec("com", "com", 1), TaskSpec("orientation", "orientation", 1)]
    tasks += [TaskSpec(f"swing_{c.name}", "swing", 2, contact=c.name) for c in spec.contacts if c.type == "point"]
    if any(c.type == "wheel" for c in spec.contacts):
        tasks.append(TaskSpec("wheels", "wheels", 2))
    return tuple(tasks)


def scaled_gains(model: RobotModel, spec) -> dict:
    """Every gain of wbc_config by the rule of the module docstring (numpy arrays, sizes of GAIN_SIZES)."""
    from .spec import GAIN_SIZES
    st = stand(model, spec)
    m = st.mass
    l = max(st.com_height, 1e-3)
    w_G = 2.0 * math.sqrt(GRAVITY / l)
    w_o = w_s = 2.0 * w_G
    I = np.maximum(np.diag(st.I_G), 1e-9)
    m_leg = max(m - st.base_mass, 1e-6 * m) / max(len(spec.contacts), 1)
    g = {k: np.zeros(n) for k, n in GAIN_SIZES.items()}
    g["com_kp"] = np.full(3, m * w_G ** 2)
    g["com_kd"] = np.full(3, 2.0 * m * w_G)
    g["angmom_kd"] = np.full(3, 2.0 * w_G)
    g["orientation_kp"] = I * w_o ** 2
    g["orientation_kd"] = 2.0 * I * w_o
    g["swing_kp"] = np.full(3, m_leg * w_s ** 2)
    g["swing_kd"] = np.full(3, 2.0 * m_leg * w_s)
    g["wheel_kp"] = np.array([0.1 * m])
    g["wheel_kd"] = np.array([0.01 * m])
    return g
