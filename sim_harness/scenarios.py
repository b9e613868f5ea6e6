"""Scenarios: a robot, a duration, a default controller, a control period and a reference generator.

`get(name)` returns a fresh Scenario; `scenario.start(robot)` records the initial state (CoM, wheel
angles) on a MujocoRobot; then `scenario.reference(t, state)` returns, as numpy arrays:

    com_pos, com_vel, com_acc   (3 each, world)
    wheel_pos, wheel_vel, wheel_acc (one per wheel contact, contact order; angle = s d / r with d the
                                 forward distance, r the radius, s = a_y of the wheel axis a: a
                                 positive spin about +y rolls the wheel toward +x)
    base_rpy, base_omega        (3 each; roll, pitch, yaw as (3.36), angular velocity)
    q_stand                     (one per joint, manifest order: the nominal posture)
    ground_z                    (1: terrain height under the robot, 0 on flat ground)

Every reference is C2-smooth: position, velocity and acceleration are consistent (tests check by
finite differences). `events(robot, t)` is called once per tick before the controller (pushes).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CONTROL_PERIOD = 0.002  # thesis: 2 ms control period (MuJoCo timestep 1 ms -> 2 substeps)


def quintic_ramp(tau: float) -> tuple[float, float, float]:
    """s, s', s'' of the quintic smoothstep 10 t^3 - 15 t^4 + 6 t^5 on [0, 1] (clamped outside)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2, t3 = tau * tau, tau * tau * tau
    return (10 * t3 - 15 * t3 * tau + 6 * t3 * t2,
            30 * t2 - 60 * t3 + 30 * t2 * t2,
            60 * tau - 180 * t2 + 120 * t3)


def _ramp_integral(tau: float) -> float:
    """int_0^tau s(u) du for the quintic smoothstep = 2.5 t^4 - 3 t^5 + t^6."""
    tau = min(max(tau, 0.0), 1.0)
    return 2.5 * tau ** 4 - 3 * tau ** 5 + tau ** 6


@dataclass
class SmoothTrip:
    """1-D forward motion: still until t0, speed ramps 0 -> V over ta (quintic smoothstep, so the
    acceleration is C1 and the position C3), cruise, ramps V -> 0 over ta, stops at `distance`."""

    t0: float
    distance: float
    speed: float
    ta: float

    def __post_init__(self):
        d_ramp = self.speed * self.ta / 2.0
        if self.distance < 2 * d_ramp:
            raise ValueError("SmoothTrip: distance shorter than the two ramps")
        self.t_cruise = (self.distance - 2 * d_ramp) / self.speed
        self.t1 = self.t0 + self.ta                  # end of acceleration
        self.t2 = self.t1 + self.t_cruise            # start of deceleration
        self.t3 = self.t2 + self.ta                  # stop

    def __call__(self, t: float) -> tuple[float, float, float]:
        V, T = self.speed, self.ta
        if t <= self.t0:
            return 0.0, 0.0, 0.0
        if t < self.t1:
            tau = (t - self.t0) / T
            s, ds, dds = quintic_ramp(tau)
            return V * T * _ramp_integral(tau), V * s, V * ds / T
        d1 = V * T / 2.0
        if t < self.t2:
            return d1 + V * (t - self.t1), V, 0.0
        d2 = d1 + V * self.t_cruise
        if t < self.t3:
            tau = (t - self.t2) / T
            s, ds, dds = quintic_ramp(tau)
            return d2 + V * T * (tau - _ramp_integral(tau)), V * (1 - s), -V * ds / T
        return self.distance, 0.0, 0.0


@dataclass
class Scenario:
    name: str
    robot: str
    seconds: float
    controller: str = "phqp"
    period: float = CONTROL_PERIOD
    description: str = ""
    trip: SmoothTrip | None = None
    pushes: list = field(default_factory=list)  # (t_start, duration, force_world (3))

    # filled by start()
    com0: np.ndarray | None = None
    wheel0: np.ndarray | None = None
    wheel_scale: np.ndarray | None = None  # s / r per wheel contact
    q_stand: np.ndarray | None = None
    yaw0: float = 0.0

    def start(self, robot) -> None:
        """Record the initial CoM, wheel angles and nominal posture on a MujocoRobot (after reset)."""
        self.com0 = robot.com()
        self.wheel0 = robot.wheel_angles()
        scale = []
        for c in robot.contacts:
            if c.get("type") == "wheel":
                a = np.asarray(c.get("axis", [0.0, 1.0, 0.0]), float)
                scale.append((a[1] / np.linalg.norm(a)) / float(c["radius"]))
        self.wheel_scale = np.array(scale)
        qs = robot.spec["nominal"].get("q_stand", {})
        self.q_stand = np.array([float(qs.get(n, 0.0)) for n in robot.joint_names])
        self.yaw0 = float(robot.base_rpy()[2])
        self._pushed = [False] * len(self.pushes)

    def events(self, robot, t: float) -> None:
        for k, (t0, dur, f) in enumerate(self.pushes):
            if not self._pushed[k] and t >= t0 - 1e-9:
                robot.push(np.asarray(f, float), duration=dur, start=t0)
                self._pushed[k] = True

    def forward(self, t: float) -> tuple[float, float, float]:
        return self.trip(t) if self.trip is not None else (0.0, 0.0, 0.0)

    def reference(self, t: float, state: dict | None = None) -> dict:
        if self.com0 is None:
            raise RuntimeError("Scenario.reference before Scenario.start(robot)")
        d, dv, da = self.forward(t)
        heading = np.array([np.cos(self.yaw0), np.sin(self.yaw0), 0.0])
        return {
            "com_pos": self.com0 + d * heading,
            "com_vel": dv * heading,
            "com_acc": da * heading,
            "wheel_pos": self.wheel0 + self.wheel_scale * d,
            "wheel_vel": self.wheel_scale * dv,
            "wheel_acc": self.wheel_scale * da,
            "base_rpy": np.array([0.0, 0.0, self.yaw0]),
            "base_omega": np.zeros(3),
            "q_stand": self.q_stand.copy(),
            "ground_z": np.zeros(1),
        }


def _towr_stand() -> Scenario:
    return Scenario("towr_stand", "towr_isir", 5.0, "phqp",
                    description="TowrISIR stands still: hold the CoM at its initial position")


def _towr_roll_flat() -> Scenario:
    # stand 1 s; quintic speed ramp 0 -> 1 m/s in 1 s (0.5 m), 4 m at 1 m/s, ramp down (0.5 m):
    # stop at 5 m at t = 7 s; 1 s more to settle
    return Scenario("towr_roll_flat", "towr_isir", 8.0, "phqp",   # issue 4: P-HQP, centroidal level above the wheels
                    description="TowrISIR stands 1 s, rolls 5 m straight at 1 m/s on flat ground, stops",
                    trip=SmoothTrip(t0=1.0, distance=5.0, speed=1.0, ta=1.0))


REGISTRY = {
    "towr_stand": _towr_stand,
    "towr_roll_flat": _towr_roll_flat,
}


def names() -> list[str]:
    return sorted(REGISTRY)


def get(name: str) -> Scenario:
    if name not in REGISTRY:
        raise KeyError(f"unknown scenario {name!r} (known: {', '.join(names())})")
    return REGISTRY[name]()
