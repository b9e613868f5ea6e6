"""What the planner of the ch. 4 scenarios knows of a course: the obstacles (bar, desk) and where the
course goes down — as the thesis' planner knows "only the door-like horizontal bar position". It turns
them into the references the scenario feeds the motion generator: the altitude reference p~_G[z] and
the legs' z_b reference of a squat (:func:`squat_profile`, through :func:`squat_height_table`), and
the stretches run slowly (:func:`slow_zones`). The controller itself is never told the terrain.
"""
from __future__ import annotations

import numpy as np

from .smooth import quintic_ramp
from .terrain import BASE_HALF_LENGTH, WHEEL_X   # the robot's base box and wheel base

_SQUAT_CACHE: dict = {}


def squat_height_table(robot_name: str, depths=np.linspace(0.0, 0.065, 14)) -> tuple[np.ndarray, np.ndarray]:
    """(depths s, dh): how much p~_G[z] (the CoM above the base along z_b) changes when the base is
    lowered by s over its wheels. Kinematics only (Pinocchio): each wheel centre is moved up by s in
    the base frame from the stand posture (legs' own joints, Gauss-Newton), then p~_G is measured. The
    planner uses it to turn the known obstacle clearances into the altitude reference of (4.31)."""
    if robot_name in _SQUAT_CACHE:
        return _SQUAT_CACHE[robot_name]
    import pinocchio as pin
    from . import motion_oracle as MR
    from . import oracle as R
    cm = R.load_control_model(robot_name)
    pm = cm.pmodel
    data = pm.createData()
    _, legs, _ = MR.joint_groups(cm)
    q0 = np.r_[np.zeros(6), 1.0, cm.q_stand]
    out = []
    q = q0.copy()
    for s in depths:          # continuation: each depth starts from the previous solution
        for _ in range(100):
            qp = R.pinocchio_q(cm, q)
            pin.framesForwardKinematics(pm, data, qp)
            pin.computeJointJacobians(pm, data, qp)
            err, rows = [], []
            for c, fid, p0 in zip(cm.contacts, cm.contact_frames, cm.wheel_rel_nominal):
                err.append(p0 + np.array([0.0, 0.0, s]) - data.oMf[fid].translation)
                rows.append(pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)[0:3][:, legs])
            e = np.concatenate(err)
            if np.max(np.abs(e)) < 1e-10:
                break
            Jl = np.vstack(rows)
            dq = np.linalg.solve(Jl.T @ Jl + 1e-9 * np.eye(len(legs)), Jl.T @ e)
            for k, iv in enumerate(legs):
                q[iv + 1] += dq[k]
        else:
            raise RuntimeError(f"{robot_name}: squat {s} m: leg inverse kinematics did not converge")
        out.append(pin.centerOfMass(cm.pquad, cm.pquad.createData(), R.pinocchio_q(cm, q))[2])
    res = (np.asarray(depths, float), np.asarray(out) - out[0])
    _SQUAT_CACHE[robot_name] = res
    return res


SQUAT_MARGIN = 0.015      # m of clearance kept between the base top and an obstacle's underside
SQUAT_LEAD = 1.0          # m of CoM travel over which the squat is entered / left (quintic in x)


def squat_profile(robot_name: str, terrain, base_top: float, extent: tuple[float, float] | None = None):
    """x -> (dh, dh', dh'') of p~_G[z] for the obstacles the planner knows (terrain.squat_info: the
    bar's / desk's x extent and underside height): over each zone, widened by the robot's extent behind
    and ahead of its CoM (default: the base half length both ways; a parked arm reaches further ahead),
    the base is lowered by the depth that keeps its top (``base_top``: the robot's highest point) SQUAT_MARGIN
    under the underside where the wheels stand highest; the depth is entered and left over SQUAT_LEAD
    (C2 quintic in x). With an ``extent``, the top is also lifted by the base's pitch over its axles at the
    robot's ends (a parked arm 0.6 m ahead rises 1.8 cm when the front wheels climb a 3 cm bump). The
    depth is mapped to p~_G[z] through :func:`squat_height_table`."""
    depths, dh = squat_height_table(robot_name)
    back, front = (BASE_HALF_LENGTH, BASE_HALF_LENGTH) if extent is None else extent
    ends = (0.0,) if extent is None else (-back, front)
    zones = []
    for z in getattr(terrain, "squat_info", []):
        x0, x1 = z["x_start"] - front, z["x_end"] + back
        xs = np.linspace(x0, x1, 60)
        lift = -np.inf
        for x in xs:
            hr, hf = terrain.height(x - WHEEL_X, 0.0), terrain.height(x + WHEEL_X, 0.0)
            for e in ends:
                if extent is None or z["x_start"] <= x + e <= z["x_end"]:
                    lift = max(lift, 0.5 * (hf + hr) + e * (hf - hr) / (2.0 * WHEEL_X))
        depth = base_top + lift - z["underside_z"] + SQUAT_MARGIN
        if depth > depths[-1]:
            raise ValueError(f"{terrain.name}: obstacle {z['name']} needs a {depth:.3f} m squat, more than "
                             f"the {depths[-1]:.3f} m the legs reach")
        if depth > 0:
            zones.append((x0, x1, float(np.interp(depth, depths, dh)), float(depth)))

    def profile(x: float, squat: bool = False) -> tuple[float, float, float]:
        """(dh, dh', dh'') at CoM position x; squat=True: the same for the squat depth itself."""
        h = dh1 = dh2 = 0.0
        for x0, x1, amp_h, amp_s in zones:
            amp = amp_s if squat else amp_h
            if x < x0 - SQUAT_LEAD or x > x1 + SQUAT_LEAD:
                continue
            if x < x0:
                s, ds, dds = quintic_ramp((x - (x0 - SQUAT_LEAD)) / SQUAT_LEAD)
                sgn = 1.0
            elif x > x1:
                s, ds, dds = quintic_ramp((x1 + SQUAT_LEAD - x) / SQUAT_LEAD)
                sgn = -1.0
            else:
                s, ds, dds = 1.0, 0.0, 0.0
                sgn = 1.0
            h += amp * s
            dh1 += amp * sgn * ds / SQUAT_LEAD
            dh2 += amp * dds / SQUAT_LEAD ** 2
        return h, dh1, dh2

    return profile


SLOW_SPEED = 0.5     # m/s down stairs and slopes and under the desk: below sqrt(g r) = 0.86 m/s a wheel
                     # rolls around a step's edge instead of flying off it (v^2 / r < g), and the long
                     # squat has time to follow. Steps UP are taken at full speed: at 0.5-0.6 m/s the
                     # wheels stalled against a 2 cm step; the momentum at 1 m/s carries them over
SPEED_CHANGE_S = 0.5  # s of each speed change (quintic): 0.375 m of course from 1 to 0.5 m/s
SLOW_MARGIN = 0.1    # m of CoM travel slow before the front wheels reach the feature / after the rear
                     # wheels leave it


def slow_zones(terrain) -> list[tuple[float, float]]:
    """Course stretches (in CoM x) run at SLOW_SPEED: from the front wheels reaching a feature going
    down (or the desk) to the rear wheels leaving it. The wheels are +-WHEEL_X from the CoM."""
    out = []
    for f in getattr(terrain, "features", []):
        if "down" in f["name"] or "desk" in f["name"]:
            out.append((f["x_start"] - WHEEL_X - SLOW_MARGIN, f["x_end"] + WHEEL_X + SLOW_MARGIN))
    out.sort()
    merged = []
    for a, b in out:
        if merged and a <= merged[-1][1] + 1.0:
            merged[-1] = (merged[-1][0], max(b, merged[-1][1]))
        else:
            merged.append((a, b))
    return merged
