"""The thesis ch. 3 scenarios of TowrISIR with its arm (§3.5): door pushing, wall washing, handrail +
squat under a desk (Fig. 3.4-3.7), run through the ch. 4 loop (the wheel motion generator of §4.2, then
the generated C controller, sim_harness/rolling.py) on the objects of sim_harness/arm_world.py.

The arm task (choices the thesis leaves open, notes A.5 item 5):

- **End-effector impedance, not IK + joint impedance.** (3.6) is written in joint space with q_m^d from
  an inverse kinematics; the controller here keeps the end-effector (Cartesian) impedance of the frame
  task, K [p_d - p; log(R_d R^T)] + D (v_d - J v): the door, the wall and the rail push back in
  Cartesian space, and a Cartesian stiffness is what sets the contact force (K times how far the
  reference lies beyond the surface: the thesis' "trajectory defined in a larger range"), whatever the
  arm's posture. Fig. 3.5(c) and 3.7(d) plot end-effector errors too. The 6-DOF arm has no redundancy,
  so the end-effector reference fixes the posture as an IK would.
- **References in the base frame, as the thesis plots them.** Each tick the base-frame reference
  (position, a quintic path between keyframes; the orientation of the stand posture) is carried to the
  world frame with the measured base pose and twist: p_d = p_b + R_b p~, v_d = v_b + w_b x R_b p~ +
  R_b dp~/dt, R_d = R_b R~. A base-fixed reference is what a joint-space reference is, so the arm's
  damping acts on its motion relative to the base, not on the robot's rolling.

Every scenario gives: the end-effector reference keyframes, the contact windows (where the tool must
touch), and the metrics: ``ee_contact_fraction`` (per window, share of ticks with a positive normal
force on the tool), ``ee_force_N`` ([mean, max] of the tool's normal force inside the windows),
``ee_pos_rms_err_m`` (outside the windows, base frame), ``ee_force_outside_max_N`` (no hammering on the
way in), ``collision_max_N`` (the arm's links and the torso touch nothing: under the desk, beside the
door), ``door_angle_max_rad``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from . import arm_world, scenarios
from . import course_planner as planner
from .mujoco_robot import quat_xyzw_to_R
from .smooth import quintic_ramp

ROBOT = "towr_isir_arm"
TASK = "arm"                 # the frame task of robots/towr_isir_arm/robot.toml
TOOL_GEOM = "arm_ee_geom"    # the tool sphere of the MJCF (robots/build_robots.py)
# The end effector that touches things: the tool and the hand it is mounted on (the wrist-pitch and
# flange links, which meet a door leaf with the tool when the compliant wrist tilts on impact)
HAND_BODIES = ("arm_link5", "arm_link6")
STAND = (0.50, 0.0, 0.45)    # m, base frame: the tool at the stand posture (robot.toml header)
# Reach: the tool points down, so the wrist centre is 0.14 m above it, and the elbow straightens (a
# singularity) when the wrist centre is 0.65 m from the shoulder (0.2, 0, 0.24): every working pose
# below keeps it within ~0.55 m.
# The retracted ("parked") arm: upper arm forward and level (arm_j2 = 1.5), forearm and wrist folded
# down in front of the base (arm_j3 = 1.2, arm_j5 = 0.44: the wrist kept 0.44 rad off its straight,
# singular pose, where the wrist roll and the flange roll align and spin against each other): the arm's
# top is 0.746 m above flat ground, against 1.066 m at the stand posture (the elbow), so it passes under
# a 0.76 m desk with a small squat.
PARK = (0.678, 0.0, -0.146)
PARK_TOP = 0.746             # m above flat ground, the arm's highest point when parked
PARK_FRONT = 0.72            # m ahead of the base origin: the parked arm's front (the tool sphere)


class EEPlan:
    """The tool's base-frame position reference: rest at each keyframe (t, (x, y, z)), a quintic in time
    between consecutive ones (C2), and an optional vertical wipe z += a sin(2 pi (t - t0) / T) over
    [t0, t1] faded in and out over one period with quintic envelopes."""

    def __init__(self, keys, wipe: tuple | None = None):
        self.keys = [(float(t), np.asarray(p, float)) for t, p in keys]
        if any(b[0] <= a[0] for a, b in zip(self.keys, self.keys[1:])):
            raise ValueError("EEPlan: keyframe times must increase")
        self.wipe = wipe

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, dp, ddp = self.keys[0][1].copy(), np.zeros(3), np.zeros(3)
        for (ta, pa), (tb, pb) in zip(self.keys, self.keys[1:]):
            if t <= ta:
                break
            T = tb - ta
            s, ds, dds = quintic_ramp((t - ta) / T)
            p, dp, ddp = pa + s * (pb - pa), ds / T * (pb - pa), dds / T ** 2 * (pb - pa)
        if self.wipe is not None:
            t0, t1, amp, period = self.wipe
            if t0 < t < t1:
                w = 2 * np.pi / period
                e, de, dde = _envelope(t, t0, t1, period)
                sn, cs = np.sin(w * (t - t0)), np.cos(w * (t - t0))
                p[2] += amp * e * sn
                dp[2] += amp * (de * sn + e * w * cs)
                ddp[2] += amp * (dde * sn + 2 * de * w * cs - e * w * w * sn)
        return p, dp, ddp


def _envelope(t, t0, t1, T):
    """0 -> 1 over [t0, t0 + T], 1, 1 -> 0 over [t1 - T, t1] (quintic): value and two derivatives."""
    if t < t0 + T:
        s, ds, dds = quintic_ramp((t - t0) / T)
        return s, ds / T, dds / T ** 2
    if t > t1 - T:
        s, ds, dds = quintic_ramp((t1 - t) / T)
        return s, -ds / T, dds / T ** 2
    return 1.0, 0.0, 0.0


def world_reference(q, v, R_rel, p_rel, dp_rel, ddp_rel) -> dict:
    """The frame task's world reference of a base-frame one, carried by the measured base (q, v in the
    harness convention: base linear and angular velocity in the base frame)."""
    R_b = quat_xyzw_to_R(np.asarray(q[3:7], float))
    w = R_b @ v[3:6]
    r = R_b @ p_rel
    rd = R_b @ dp_rel
    return {f"{TASK}_pos": q[0:3] + r, f"{TASK}_rot": R_b @ R_rel,
            f"{TASK}_vel": np.r_[R_b @ v[0:3] + np.cross(w, r) + rd, w],
            f"{TASK}_acc": np.r_[R_b @ ddp_rel + 2.0 * np.cross(w, rd), np.zeros(3)]}


def _log_so3(R: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (angle < pi)."""
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    a = float(np.arccos(c))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return 0.5 * v if a < 1e-9 else a / (2.0 * np.sin(a)) * v


@dataclass
class ArmScenario(scenarios.Scenario):
    # the end-effector metrics `wbcgen sim` prints after the common ones (ee_metrics)
    METRIC_KEYS = ("ee_contact_fraction", "ee_force_N", "ee_force_outside_max_N", "ee_pos_rms_err_m",
                   "collision_max_N", "door_angle_max_rad")

    ee_plan: EEPlan | None = None
    windows: list = field(default_factory=list)     # [(t0, t1)]: the tool must touch the object
    com_height: float | None = None                 # m: the quadruped CoM height on flat ground (3.5.1)
    R_rel: np.ndarray | None = None                 # tool orientation in the base frame (the stand one)

    def start(self, robot) -> None:
        super().start(robot)
        q, _ = robot.state()
        R_b = quat_xyzw_to_R(q[3:7])
        self.R_rel = R_b.T @ robot.data.site_xmat[robot.model.site("arm_ee").id].reshape(3, 3)
        m = robot.model
        hand = {m.body(b).id for b in HAND_BODIES}
        self._ee = {m.geom(TOOL_GEOM).id} | {g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in hand
                                             and (m.geom_contype[g] or m.geom_conaffinity[g])}
        self._door = robot.model.joint("door_hinge").id if mujoco.mj_name2id(
            robot.model, mujoco.mjtObj.mjOBJ_JOINT, "door_hinge") >= 0 else None
        if self.com_height is not None:
            self.height0 += self.com_height - float(robot.com()[2])

    def reference(self, t: float, state: dict | None = None) -> dict:
        ref = super().reference(t, state)
        if state is not None:
            ref.update(world_reference(state["q"], state["v"], self.R_rel, *self.ee_plan(t)))
        return ref

    def probe(self, robot, ref: dict) -> dict:
        """Per-tick log entries: the tool in the base frame (measured and reference), its orientation
        error, the end effector's normal force (tool and hand), the other robot geoms' (collisions),
        the door angle."""
        m, d = robot.model, robot.data
        q, _ = robot.state()
        R_b = quat_xyzw_to_R(q[3:7])
        sid = m.site("arm_ee").id
        p_rel = R_b.T @ (d.site_xpos[sid] - q[0:3])
        R_rel = R_b.T @ d.site_xmat[sid].reshape(3, 3)
        p_ref, _, _ = self.ee_plan(robot.time)
        fn = robot.geom_normal_force(self._ee)
        out = {"ee_rel": p_rel, "ee_rel_ref": p_ref, "ee_rot_err": _log_so3(self.R_rel.T @ R_rel),
               "ee_fn": np.array([fn]), "body_fn": np.array([robot.other_contact_force() - fn])}
        if self._door is not None:
            out["door_angle"] = np.array([d.qpos[m.jnt_qposadr[self._door]]])
        return out

    def extra_metrics(self, log: dict) -> dict:
        return ee_metrics(log, self.windows)

    def extra_plots(self, log: dict, out_dir: str, title: str) -> list[str]:
        from . import arm_plots
        return arm_plots.make_all(log, out_dir, title, self.windows)


def ee_metrics(log: dict, windows) -> dict:
    """The end-effector metrics of a logged run (see the module docstring)."""
    t = log["t"]
    fn = log["ee_fn"][:, 0] if "ee_fn" in log else np.zeros(t.size)
    inside = np.zeros(t.size, bool)
    frac = []
    for t0, t1 in windows:
        w = (t >= t0) & (t <= t1)
        inside |= w
        frac.append(float(np.mean(fn[w] > 0.0)) if np.any(w) else 0.0)
    err = log["ee_rel"] - log["ee_rel_ref"]
    out = {"ee_contact_fraction": frac,
           "ee_force_N": [float(np.mean(fn[inside])), float(np.max(fn[inside]))] if np.any(inside) else [0.0, 0.0],
           "ee_pos_rms_err_m": float(np.sqrt(np.mean(np.sum(err[~inside] ** 2, axis=1)))) if np.any(~inside) else None,
           "ee_force_outside_max_N": float(np.max(fn[~inside])) if np.any(~inside) else 0.0,
           # the robot's other geoms (arm links, torso) against anything: the desk, the door, the wall
           "collision_max_N": float(np.max(log["body_fn"])) if "body_fn" in log else 0.0}
    if "door_angle" in log:
        out["door_angle_max_rad"] = float(np.max(log["door_angle"]))
    return out


# ---------------------------------------------------------------------------------------------- scenarios
def _trip(world, distance: float, speed: float) -> scenarios.SpeedTrip:
    """Stand 1 s, 1 s ramp to ``speed``, slow under the desk (the ch. 4 planner's zones), stop at distance."""
    return scenarios.SpeedTrip(t0=1.0, distance=distance, v_fast=speed, ta=1.0,
                               slow_zones=planner.slow_zones(world), v_slow=planner.SLOW_SPEED,
                               ta_change=planner.SPEED_CHANGE_S)


def _rolling(name, world, distance, controller, description, plan, windows, speed=1.0, **kw) -> ArmScenario:
    trip = _trip(world, distance, speed)
    return ArmScenario(name, ROBOT, trip.t_end + 1.0, controller, description=description, trip=trip,
                       generator="wheel", terrain=world, thresholds=name, ee_plan=plan, windows=windows, **kw)


def arm_door(seed=None) -> ArmScenario:
    # base x = 0.5 + (t - 2) m at 1 m/s. The tool reaches out to the left over 5.5-6.5 s (0.50 m ahead,
    # 0.40 m out, 0.28 m above the base) and is carried along: it meets the leaf 0.30 m from its axis at t = 7 s and pushes it
    # open, sliding out along it, until it passes the leaf's end at ~1.05 rad (t ~ 7.5 s); then it
    # comes back to the stand pose. Its reference never enters the leaf: the leaf holds the tool back,
    # and the lag times the stiffness is the pushing force (the spring's 8 N m/rad over the lever)
    out = (0.50, arm_world.DOOR["hinge_y"] - 0.30, 0.28)
    plan = EEPlan([(0.0, STAND), (5.5, STAND), (6.5, out), (7.7, out), (8.7, STAND)])
    return _rolling("arm_door", arm_world.door_course(), 10.0, "pwqp",
                    "Fig. 3.4(a): 1 m/s on flat ground, the arm pushes a spring-loaded door open, then retracts",
                    plan, [(7.05, 7.45)])


def arm_wall(seed=None) -> ArmScenario:
    # the wall face at y = 0.45: the tool reaches out to 5 mm off it (8.3-9.2 s), then its reference goes
    # 4 cm beyond the touching point (K x 0.04 m = 16 N of pressing) by 9.6 s, wipes up and down +-6 cm
    # every 2 s while rolling over the two bumps, and comes back at 14.6 s (thesis: contact 9.6-14.6 s)
    face = arm_world.WALL["face_y"]
    touch, press = (0.45, face - 0.045, 0.25), (0.45, face - 0.04 + 0.04, 0.25)
    plan = EEPlan([(0.0, STAND), (8.3, STAND), (9.2, touch), (9.6, press), (14.6, press), (15.6, STAND)],
                  wipe=(9.6, 14.6, 0.06, 2.0))
    return _rolling("arm_wall", arm_world.wall_course(), 15.5, "pwqp",
                    "Fig. 3.4(b): 1 m/s over two bumps, the arm washing a wall beside the path",
                    plan, [(9.6, 14.6)], com_height=0.4735)


def _handrail_plan(park_only: bool = False) -> EEPlan:
    """Stage 1 stand; stage 2 reach over the rail, press down on it, hold while rolling; stage 3 lift off
    and retract (park); stage 4 squat under the desk. ``park_only``: the arm parked from the start."""
    if park_only:
        return EEPlan([(0.0, STAND), (0.3, STAND), (1.0, PARK)])
    r = arm_world.RAIL
    y = r["y"]
    rest = r["z"] + r["radius"] + 0.04 - scenarios_base_height()    # the tool resting on the rail
    over, touch, press = (0.45, y, rest + 0.05), (0.45, y, rest + 0.005), (0.45, y, rest - 0.045)
    return EEPlan([(0.0, STAND), (2.0, STAND), (3.0, over), (3.7, touch), (4.1, press), (7.2, press),
                   (7.6, over), (8.8, PARK)])


def scenarios_base_height() -> float:
    from .mujoco_robot import stand_geometry
    return stand_geometry(ROBOT).base_height


def _handrail(name, controller, profile_note, park_only=False) -> ArmScenario:
    world = arm_world.handrail_course()
    windows = [] if park_only else [(4.1, 7.2)]
    scn = _rolling(name, world, 11.0, controller, profile_note, _handrail_plan(park_only), windows)
    scn.height_profile = planner.squat_profile(ROBOT, world, PARK_TOP,
                                               extent=(arm_world.T.BASE_HALF_LENGTH, PARK_FRONT))
    return scn


def arm_handrail(seed=None) -> ArmScenario:
    # P-HWQP with level 1 split into CoM translation and CoM rotation sub-tasks (Algorithm 1): the
    # robot.toml profile rough_terrain_split
    scn = _handrail("arm_handrail", "phwqp",
                    "Fig. 3.6: rough ground holding a handrail, retract, squat under a desk over a bump")
    scn.profile = "rough_terrain_split"
    return scn


REGISTRY = {"arm_door": arm_door, "arm_wall": arm_wall, "arm_handrail": arm_handrail}
