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

from . import course_planner as planner
from .mujoco_robot import control_period, stand_geometry
from .smooth import quintic_ramp, ramp_integral

CONTROL_PERIOD = control_period("towr_isir")   # callers that name no robot: the scenarios' robot's period


def com_rel(robot) -> np.ndarray:
    """p~_G = R_b^T (p_G - p_b) (3, base frame) of a MujocoRobot: the CoM relative to the base (4.16)."""
    from .mujoco_robot import quat_xyzw_to_R
    q, _ = robot.state()
    return quat_xyzw_to_R(q[3:7]).T @ (robot.com() - q[0:3])


class SpeedTrip:
    """1-D forward motion: still until t0, ramps to v_fast over ta, cruises, and for each
    (x_a, x_b) of ``slow_zones`` (distance along the course) slows to v_slow so as to be slow from x_a to
    x_b, then speeds up again; stops at ``distance``. Every change is a quintic smoothstep of the speed
    over ta (C1 acceleration), so position, speed and acceleration are consistent."""

    def __init__(self, t0: float, distance: float, v_fast: float, ta: float = 1.0, slow_zones=(),
                 v_slow: float = 0.6, ta_change: float | None = None):
        self.distance = float(distance)
        segs = []                                   # (t_start, x_start, v_from, v_to, T)
        t, x, v = float(t0), 0.0, 0.0

        def ramp(v_to, x_at=None, T=ta):
            """Append a speed ramp to v_to over T; if x_at is given, the ramp ends at x_at."""
            nonlocal t, x, v
            dist = 0.5 * (v + v_to) * T
            if x_at is not None:
                gap = x_at - dist - x
                if gap < -1e-9 or v <= 0:
                    raise ValueError("SpeedTrip: speed changes too close together")
                t, x = t + gap / v, x_at - dist
            segs.append((t, x, v, v_to, T))
            t, x, v = t + T, x + dist, v_to

        tc = ta if ta_change is None else ta_change
        ramp(v_fast)
        for x_a, x_b in sorted(slow_zones):
            if x_b <= x or x_a >= distance:
                continue
            if x_a - 0.5 * (v + v_slow) * tc > x:
                ramp(v_slow, x_at=x_a, T=tc)
            x_b = min(x_b, distance)
            t, x = t + (x_b - x) / v, x_b
            if distance - x > 0.5 * (v + v_fast) * tc + 0.5 * v_fast * ta + 0.5:
                ramp(v_fast, T=tc)     # else: stay slow to the stop
        ramp(0.0, x_at=distance)
        self.segments = segs
        self.t_end = t

    def __call__(self, t: float) -> tuple[float, float, float]:
        v = 0.0
        t_prev, x_prev = None, 0.0
        for ts, xs, va, vb, T in self.segments:
            if t < ts:
                if t_prev is None:
                    return 0.0, 0.0, 0.0
                return x_prev + v * (t - t_prev), v, 0.0
            if t < ts + T:
                tau = (t - ts) / T
                s, ds, _ = quintic_ramp(tau)
                return xs + va * (t - ts) + (vb - va) * T * ramp_integral(tau), va + (vb - va) * s, (vb - va) * ds / T
            t_prev, x_prev, v = ts + T, xs + 0.5 * (va + vb) * T, vb
        return self.distance, 0.0, 0.0


@dataclass
class Scenario:
    name: str
    robot: str
    seconds: float
    controller: str = "phqp"
    period: float | None = None     # None: the robot's [control] period
    description: str = ""
    trip: SpeedTrip | None = None
    pushes: list = field(default_factory=list)  # (t_start, duration, force_world (3))
    # ch. 4: the CoM height above the base along z_b, p~_G[z] = height0 + height_profile(x_ref)
    height_profile: object = None   # callable x -> (dh, dh/dx, d2h/dx2), or None (constant)
    generator: str | None = None    # "wholebody" | "wheel": run through sim_harness.rolling
    terrain: object = None          # sim_harness.terrain.Terrain, or None (flat floor)
    seed: int | None = None
    thresholds: str = "ch3"         # key of metrics.THRESHOLDS
    profile: str | None = None      # the controller's robot.toml gain profile (None: the loop's default)

    # filled by start()
    com0: np.ndarray | None = None
    wheel0: np.ndarray | None = None
    wheel_scale: np.ndarray | None = None  # s / r per wheel contact
    q_stand: np.ndarray | None = None
    yaw0: float = 0.0
    height0: float = 0.0
    wheel_rel0: list | None = None   # wheel centres in the base frame at the stand posture

    def __post_init__(self) -> None:
        if self.period is None:
            self.period = control_period(self.robot)

    def start(self, robot) -> None:
        """Record the initial CoM, wheel angles and nominal posture on a MujocoRobot (after reset)."""
        self.com0 = robot.com()
        self.wheel0 = robot.wheel_angles()
        scale = []
        for c in robot.contacts:
            if c.type == "wheel":
                a = np.asarray(c.axis, float)
                scale.append((a[1] / np.linalg.norm(a)) / c.radius)
        self.wheel_scale = np.array(scale)
        qs = robot.spec.q_stand
        self.q_stand = np.array([float(qs.get(n, 0.0)) for n in robot.joint_names])
        self.yaw0 = float(robot.base_rpy()[2])
        self.height0 = float(com_rel(robot)[2])
        if self.height_profile is not None:
            from . import oracle as R
            self.wheel_rel0 = [np.asarray(p, float) for p in R.load_control_model(self.robot).wheel_rel_nominal]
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
            "ground_z": np.zeros(1) if self.terrain is None else np.array([self.terrain.height(
                *(self.com0[0:2] + d * heading[0:2]))]),
            **self.height_reference(d, dv, da),
        }

    def height_reference(self, d: float, dv: float, da: float) -> dict:
        """p~_G[z] reference and its rates along the trip (chain rule through x_ref(t)); with a squat
        profile also the wheel centres' reference in the base frame (3.8)/(4.34): the stand posture's,
        raised by the squat depth."""
        if self.height_profile is None:
            return {"height": self.height0, "height_vel": 0.0, "height_acc": 0.0}
        x = float(self.com0[0]) + d * np.cos(self.yaw0)     # the planner's CoM x along the course
        h, dh, ddh = self.height_profile(x)
        out = {"height": self.height0 + h, "height_vel": dh * dv, "height_acc": ddh * dv * dv + dh * da}
        if self.wheel_rel0 is not None:
            s = self.height_profile(x, squat=True)[0]
            out["wheel_rel"] = [p + np.array([0.0, 0.0, s]) for p in self.wheel_rel0]
        return out


def _towr_stand(seed: int | None = None) -> Scenario:
    return Scenario("towr_stand", "towr_isir", 5.0, "phqp",
                    description="TowrISIR stands still: hold the CoM at its initial position")


def _towr_roll_flat(seed: int | None = None) -> Scenario:
    # stand 1 s; quintic speed ramp 0 -> 1 m/s in 1 s (0.5 m), 4 m at 1 m/s, ramp down (0.5 m):
    # stop at 5 m at t = 7 s; 1 s more to settle
    return Scenario("towr_roll_flat", "towr_isir", 8.0, "phqp",   # P-HQP: the centroidal level above the wheels
                    description="TowrISIR stands 1 s, rolls 5 m straight at 1 m/s on flat ground, stops",
                    trip=SpeedTrip(t0=1.0, distance=5.0, v_fast=1.0, ta=1.0))


# ---- thesis ch. 4.5: rolling over rough terrain ---------------------------------------------------

def _rough(name: str, seed, generator: str, controller: str, description: str, speed: float = 1.0,
           pushes=()) -> Scenario:
    from . import terrain as terrain_mod
    t = terrain_mod.build(name, seed)
    geometry = stand_geometry("towr_isir")
    base_top = geometry.base_height + geometry.base_half_size[2]   # the base box top at the stand posture
    trip = SpeedTrip(t0=1.0, distance=float(t.length), v_fast=speed, ta=1.0, slow_zones=planner.slow_zones(t),
                     v_slow=planner.SLOW_SPEED, ta_change=planner.SPEED_CHANGE_S)
    return Scenario(name, "towr_isir", trip.t_end + 1.0, controller, description=description, trip=trip,
                    pushes=list(pushes), height_profile=planner.squat_profile("towr_isir", t, base_top),
                    generator=generator, terrain=t, seed=seed, thresholds="ch4")


def _towr_artificial(seed: int | None = None) -> Scenario:
    # thesis 4.5.1: pseudo-inverse PIC with the wheel motion generator of 4.2; lateral push 180 N for
    # 0.2 s at t = 9 s (seeded: 160-200 N, either side, t 8.7-9.3 s)
    rng = np.random.default_rng(seed) if seed is not None else None
    f, t0 = 180.0, 9.0
    if rng is not None:
        f = float(rng.uniform(160.0, 200.0)) * float(rng.choice([-1.0, 1.0]))
        t0 = float(rng.uniform(8.7, 9.3))
    return _rough("towr_artificial", seed, "wheel", "pinv",
                  "Fig. 4.4: platform with a bump under a bar (squat), stones, lateral push, hollow, two stairs",
                  pushes=[(t0, 0.2, [0.0, f, 0.0])])


def _towr_slopes3d(seed: int | None = None) -> Scenario:
    # thesis 4.5.2: pseudo-inverse PIC with the wheel motion generator
    return _rough("towr_slopes3d", seed, "wheel", "pinv", "Fig. 4.6: continuous 3-D terrain of slopes")


def _towr_altitude(seed: int | None = None) -> Scenario:
    # thesis 4.5.3: P-HQP with the whole-body motion generator of 4.3
    return _rough("towr_altitude", seed, "wholebody", "phqp",
                  "Fig. 4.8: 0.8 m of altitude: slope with stones, stair, desk with a bump (squat), down again")


def _towr_asymmetric(seed: int | None = None) -> Scenario:
    # thesis 4.5.4: P-HQP with the whole-body motion generator
    return _rough("towr_asymmetric", seed, "wholebody", "phqp",
                  "Fig. 4.10: slope rising forward and sideways, then a platform under the right wheels only")


REGISTRY = {
    "towr_stand": _towr_stand,
    "towr_roll_flat": _towr_roll_flat,
    "towr_artificial": _towr_artificial,
    "towr_slopes3d": _towr_slopes3d,
    "towr_altitude": _towr_altitude,
    "towr_asymmetric": _towr_asymmetric,
}


def _registry() -> dict:
    """The scenarios of this module and the ch. 3 arm scenarios (sim_harness/arm_scenarios.py)."""
    from . import arm_scenarios
    return {**REGISTRY, **arm_scenarios.REGISTRY}


def names() -> list[str]:
    return sorted(_registry())


def get(name: str, seed: int | None = None) -> Scenario:
    """A fresh scenario; ``seed`` randomizes the terrain and the pushes of the ch. 4 scenarios (None:
    the canonical layout; the ch. 3 scenarios on flat ground ignore it)."""
    registry = _registry()
    if name not in registry:
        raise KeyError(f"unknown scenario {name!r} (known: {', '.join(names())})")
    scn = registry[name](seed)
    scn.seed = seed
    return scn
