"""Perturbations of the simulated robot for robustness campaigns (`wbcgen campaign`, `wbcgen sim
--perturb-seed K`). The controller keeps its nominal model; only the MuJoCo robot, its sensors and its
actuation change:

- a payload on the base: a point mass of up to ``payload_frac`` of the robot's mass at up to
  ``payload_offset_m`` from the base's CoM, in a uniformly drawn direction (the base's mass, CoM and
  inertia tensor become those of the base plus the point mass);
- every body's mass and inertia scaled by its own factor in [1 - mass_scale, 1 + mass_scale];
- the sliding friction of every geom set to one value in ``friction`` (MuJoCo takes the larger of the two
  geoms' values, so the ground contacts get exactly that value);
- every motor's gear (its torque constant) scaled by its own factor in [1 - motor_scale, 1 + motor_scale];
- Gaussian encoder noise on the joint positions (``q_noise`` rad) and rates (``v_noise`` rad/s) the
  controller reads (the base state, an estimator's output, is left exact);
- ``delay`` ticks of actuation delay, drawn in 0 .. max_delay (the first ticks apply zero torque);
- up to ``max_pushes`` horizontal pushes on the base, each with probability 1/2, of up to ``push_max_n``
  newtons for ``push_duration_s`` in a uniform direction, starting uniformly in [1 s, T - 2 s], added to
  the scenario's own pushes.

``draw(seed, ranges, seconds)`` is a pure function of its arguments: the same seed and ranges give the same
perturbation, and the encoder noise of a run comes from its own stream of the same seed.
"""
from __future__ import annotations

import argparse
import functools
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from codegen import cli_args as A


@dataclass(frozen=True)
class Ranges:
    """What a campaign draws from (the options of `wbcgen campaign`, with their defaults)."""
    payload_frac: float = 0.15
    payload_offset_m: float = 0.03
    mass_scale: float = 0.10
    friction: tuple[float, float] = (0.5, 1.0)
    motor_scale: float = 0.05
    q_noise: float = 1e-4
    v_noise: float = 1e-2
    max_delay: int = 1
    max_pushes: int = 1
    push_max_n: float = 100.0
    push_duration_s: float = 0.2


@dataclass
class Perturbation:
    seed: int
    payload_kg: float
    payload_offset: list            # base frame, from the base's CoM (m)
    mass_factors: dict              # body name -> factor
    friction: float
    motor_factors: dict             # actuated joint name -> gear factor
    q_noise: float
    v_noise: float
    delay: int
    pushes: list = field(default_factory=list)   # (t_start, duration, force_world (3))
    link_mass_change: float = 0.0   # the robot's relative mass change from the link factors alone

    def summary(self) -> dict:
        """One number per perturbation, what the campaign's table, CSV and plots show."""
        return {
            "payload_kg": self.payload_kg,
            "payload_offset_m": float(np.linalg.norm(self.payload_offset)),
            "link_mass_change": self.link_mass_change,
            "friction": self.friction,
            "motor_k_mean_change": (float(np.mean(list(self.motor_factors.values()))) - 1.0
                                    if self.motor_factors else 0.0),
            "delay_ticks": self.delay,
            "push_N": max((float(np.linalg.norm(f)) for _, _, f in self.pushes), default=0.0),
        }

    def as_dict(self) -> dict:
        return asdict(self)


SUMMARY_KEYS = ("payload_kg", "payload_offset_m", "link_mass_change", "friction", "motor_k_mean_change",
                "delay_ticks", "push_N")


def _unit(rng) -> np.ndarray:
    u = rng.normal(size=3)
    n = float(np.linalg.norm(u))
    return u / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])


@functools.cache
def _bare_robot(robot_name: str):
    from .mujoco_robot import MujocoRobot
    return MujocoRobot(robot_name)


def draw(seed: int, ranges: Ranges, robot_name: str, seconds: float) -> Perturbation:
    """The perturbation of run ``seed`` for robot ``robot_name`` (its bodies, motors and nominal mass, from
    its MJCF without terrain: only the robot is perturbed) and a scenario of ``seconds``. The draws come
    in a fixed order."""
    rng = np.random.default_rng([int(seed), 17])
    robot = _bare_robot(robot_name)
    m = robot.model
    mass = float(np.sum(m.body_mass))
    payload = float(rng.uniform(0.0, ranges.payload_frac)) * mass
    offset = _unit(rng) * float(rng.uniform(0.0, ranges.payload_offset_m))
    bodies = [m.body(b).name for b in range(1, m.nbody) if m.body_mass[b] > 0]
    masses = {b: float(rng.uniform(1.0 - ranges.mass_scale, 1.0 + ranges.mass_scale)) for b in bodies}
    lo, hi = ranges.friction
    friction = float(rng.uniform(lo, hi))
    motors = {j: float(rng.uniform(1.0 - ranges.motor_scale, 1.0 + ranges.motor_scale))
              for j in robot.actuated_joints}
    delay = int(rng.integers(0, ranges.max_delay + 1))
    pushes = []
    for _ in range(ranges.max_pushes):
        on, f, t0, ang = rng.random() < 0.5, rng.uniform(0.0, ranges.push_max_n), rng.uniform(0, 1), rng.uniform(0, 2 * np.pi)
        if on and seconds > 3.0 + ranges.push_duration_s:
            start = 1.0 + float(t0) * (seconds - 3.0 - ranges.push_duration_s)
            pushes.append((start, ranges.push_duration_s, [float(f * np.cos(ang)), float(f * np.sin(ang)), 0.0]))
    change = sum(float(m.body_mass[m.body(b).id]) * (f - 1.0) for b, f in masses.items()) / mass
    return Perturbation(int(seed), payload, [float(x) for x in offset], masses, friction, motors,
                        ranges.q_noise, ranges.v_noise, delay, pushes, change)


def _skew_inertia(r: np.ndarray) -> np.ndarray:
    """The inertia of a unit point mass at r about the origin: |r|^2 I - r r^T."""
    return float(r @ r) * np.eye(3) - np.outer(r, r)


def _body_inertia(m, b: int) -> np.ndarray:
    """Body b's 3x3 inertia tensor about its CoM, in the body frame (MuJoCo stores diag + iquat)."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, m.body_iquat[b])
    R = R.reshape(3, 3)
    return R @ np.diag(m.body_inertia[b]) @ R.T


def _set_body_inertia(m, b: int, inertia: np.ndarray) -> None:
    """Store a symmetric inertia tensor (body frame, about the CoM) as MuJoCo's principal moments + iquat."""
    w, V = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(V) < 0:
        V[:, 2] = -V[:, 2]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, V.reshape(-1))
    m.body_inertia[b] = w
    m.body_iquat[b] = quat


def add_point_mass(m, b: int, mass: float, offset: np.ndarray) -> None:
    """Body b of model m plus a point mass at ``offset`` from its CoM (body frame): mass, CoM, inertia."""
    m0, c0 = float(m.body_mass[b]), np.array(m.body_ipos[b], float)
    if mass <= 0.0:
        return
    M = m0 + mass
    p = c0 + offset
    c = (m0 * c0 + mass * p) / M
    inertia = _body_inertia(m, b) + m0 * _skew_inertia(c0 - c) + mass * _skew_inertia(p - c)
    m.body_mass[b] = M
    m.body_ipos[b] = c
    _set_body_inertia(m, b, inertia)


def apply(p: Perturbation, robot) -> None:
    """Change the MuJoCo model of ``robot`` (a MujocoRobot) as ``p`` says, then reset it to the stand."""
    m = robot.model
    for name, f in p.mass_factors.items():
        b = m.body(name).id
        m.body_mass[b] *= f
        m.body_inertia[b] *= f
    add_point_mass(m, robot.base_body, p.payload_kg, np.asarray(p.payload_offset, float))
    m.geom_friction[:, 0] = p.friction
    for joint, f in p.motor_factors.items():
        m.actuator_gear[robot.actuator_of[joint], 0] *= f
    mujoco.mj_setConst(m, robot.data)
    robot.total_mass = float(np.sum(m.body_mass))
    robot.weight = robot.total_mass * float(-m.opt.gravity[2])
    robot.reset("stand")


class Sensing:
    """The controller's view of a perturbed robot: encoder noise on the joint state it reads and the
    actuation delay of the torques it writes. ``Sensing(None, …)`` changes nothing."""

    def __init__(self, p: Perturbation | None, nq: int, nv: int, na: int):
        self.p = p
        self.rng = np.random.default_rng([int(p.seed), 29]) if p is not None else None
        self.nq, self.nv = nq, nv
        self.queue = [np.zeros(na) for _ in range(p.delay)] if p is not None else []

    def read(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.p is None:
            return q, v
        q, v = q.copy(), v.copy()
        if self.p.q_noise > 0:
            q[7:] += self.rng.normal(0.0, self.p.q_noise, self.nq - 7)
        if self.p.v_noise > 0:
            v[6:] += self.rng.normal(0.0, self.p.v_noise, self.nv - 6)
        return q, v

    def write(self, tau: np.ndarray) -> np.ndarray:
        """The torque the motors get this tick: ``tau`` itself, or the one of ``delay`` ticks ago."""
        if not self.queue:
            return tau
        self.queue.append(np.array(tau, float))
        return self.queue.pop(0)


def add_sim_options(ap: argparse.ArgumentParser) -> None:
    """`wbcgen sim`'s --perturb-seed K and the ranges: run K of a campaign with the same ranges, exactly."""
    ap.add_argument("--perturb-seed", type=A.nonneg_int(), default=None, metavar="K",
                    help="perturb the simulated robot as run K of `wbcgen campaign` does (with the same range "
                         "options); also the terrain / push seed unless --seed is given")
    add_options(ap)


def from_args(a: argparse.Namespace, robot_name: str, seconds: float) -> Perturbation | None:
    """The perturbation `wbcgen sim --perturb-seed K` asks for, or None."""
    if a.perturb_seed is None:
        return None
    return draw(a.perturb_seed, ranges_from(a), robot_name, seconds)


def add_options(ap: argparse.ArgumentParser) -> None:
    """The ranges as options (shared by `wbcgen campaign` and `wbcgen sim --perturb-seed`)."""
    d = Ranges()
    g = ap.add_argument_group("perturbation ranges (with --perturb-seed or in a campaign)")
    g.add_argument("--payload-frac", type=A.float_in(0.0, 1.0), default=d.payload_frac,
                   help=f"largest payload on the base, a fraction of the robot's mass (default {d.payload_frac:g})")
    g.add_argument("--payload-offset", type=A.float_in(0.0, 1.0), default=d.payload_offset_m,
                   help=f"largest payload offset from the base's CoM, m (default {d.payload_offset_m:g})")
    g.add_argument("--mass-scale", type=A.float_in(0.0, 0.9), default=d.mass_scale,
                   help=f"link masses and inertias scaled within 1 +- this (default {d.mass_scale:g})")
    g.add_argument("--friction", type=A.float_pair(0.0, 10.0), default=d.friction, metavar="LO,HI",
                   help=f"ground friction range (default {d.friction[0]:g},{d.friction[1]:g})")
    g.add_argument("--motor-scale", type=A.float_in(0.0, 0.9), default=d.motor_scale,
                   help=f"motor torque constants scaled within 1 +- this (default {d.motor_scale:g})")
    g.add_argument("--q-noise", type=A.float_in(0.0, 1.0), default=d.q_noise,
                   help=f"encoder noise on joint positions, rad, std (default {d.q_noise:g})")
    g.add_argument("--v-noise", type=A.float_in(0.0, 100.0), default=d.v_noise,
                   help=f"encoder noise on joint rates, rad/s, std (default {d.v_noise:g})")
    g.add_argument("--max-delay", type=A.int_in(0, 10), default=d.max_delay,
                   help=f"actuation delay drawn in 0 .. this many ticks (default {d.max_delay})")
    g.add_argument("--max-pushes", type=A.int_in(0, 10), default=d.max_pushes,
                   help=f"random pushes, each drawn with probability 1/2 (default {d.max_pushes})")
    g.add_argument("--push-max", type=A.float_in(0.0, 5000.0), default=d.push_max_n,
                   help=f"largest random push, N (default {d.push_max_n:g})")
    g.add_argument("--push-duration", type=A.float_in(0.001, 10.0), default=d.push_duration_s,
                   help=f"each random push lasts this long, s (default {d.push_duration_s:g})")


def ranges_from(a: argparse.Namespace) -> Ranges:
    return Ranges(a.payload_frac, a.payload_offset, a.mass_scale, tuple(a.friction), a.motor_scale, a.q_noise,
                  a.v_noise, a.max_delay, a.max_pushes, a.push_max, a.push_duration)
