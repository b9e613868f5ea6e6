"""The environment objects of the thesis ch. 3 arm scenarios (§3.5, Fig. 3.4-3.7), for MuJoCo.

    w = arm_world.door_course()      # a sim_harness.terrain.Terrain: MujocoRobot("towr_isir_arm", terrain=w)
    w.params                         # every dimension used (and the reason for it, below)

The controller never knows these objects: the wheel motion generator estimates the contacts on the
ground it drives over, and the end effector meets the door, the wall or the handrail through its
impedance (3.6). Only the positions the thesis says are known (the handrail, the desk) shape the
scenario's references (sim_harness/arm_scenarios.py).

Left = +y: every object is on the robot's left, the side its arm reaches (the arm is mounted on the
base centreline; the thesis does not say which side).

- **Door** (§3.5.1, "at the door axis, we install a virtual spring which generates a resistance force"):
  a saloon-style leaf hung above the robot's torso (so that it cannot catch the wheels or the body),
  hinged on a vertical axis beside the path, a torsion spring and some damping at the axis. Closed, the
  leaf points from its hinge toward the path (-y); the end effector, reaching out to the left, meets
  its back face 0.3 m from the axis and pushes it open (toward +x) as the robot rolls on. Joint
  ``door_hinge``: angle 0 closed, > 0 open.
- **Wall** (§3.5.1 "washing a wall"): a vertical slab along the path, with two cosine bumps across the
  track under the wheels ("the robot begins to climb on two bumps").
- **Handrail** (§3.5.2): a horizontal round bar along the path, beside it at arm height, on posts.
- **Desk** (§3.5.2 "squats down to cross through one desk (there is one bump under the desk)"):
  the ch. 4 desk of sim_harness/terrain.py over a cosine bump, wide enough for the arm robot.

Collision: every object geom has contype 0 / conaffinity 1: the robot's geoms (contype 1, the arm links
and the tool sphere included) hit them; they do not hit each other or the floor.
"""
from __future__ import annotations

from . import terrain as T

# Frictions of the objects against the arm's links (the tool's own low-friction cap sets its contacts'
# friction, robots/build_robots.py)
FRICTION_DOOR = 0.3        # painted wood
FRICTION_WALL = 0.5        # a wet wall being washed
FRICTION_RAIL = 0.2        # a polished steel rail
_OBJ = 'contype="0" conaffinity="1" condim="3" group="2"'


def _box(name, c, h, friction, material="terrain_obstacle") -> str:
    return (f'<geom name="{name}" type="box" pos="{c[0]:.9g} {c[1]:.9g} {c[2]:.9g}" '
            f'size="{h[0]:.9g} {h[1]:.9g} {h[2]:.9g}" material="{material}" friction="{friction:g} 0.005 0.0001" '
            f'{_OBJ}/>')


# ---------------------------------------------------------------------------------------------- door
DOOR = {
    "hinge_x": 6.05,       # m: the tool (0.50 m ahead of the base) meets the leaf at t ~ 7 s (base x 5.5 m)
    "hinge_y": 0.70,       # m: the hinge axis, beside the path
    "leaf_length": 0.60,   # m along the leaf from the axis: closed, it reaches y = 0.10, over the torso
    "leaf_thickness": 0.02,
    "leaf_z": (0.62, 1.30),  # m: the leaf hangs above the torso top (0.54 m); below it is open
    "leaf_mass": 1.5,      # kg: a light saloon-style leaf (1.4 kg seen at the tool, 0.3 m from the axis)
    "stiffness": 8.0,      # N m/rad: the "virtual spring" (8 N m at 1 rad: 27 N on the tool 0.3 m out)
    "damping": 3.0,        # N m s/rad: the leaf follows the tool instead of flying open off it
    "range": (0.0, 1.6),   # rad: a door stop behind the closed position and at ~90 deg open
}


def door_xml(p=DOOR) -> str:
    """The door body (hinge joint with its spring) and its hinge post."""
    z0, z1 = p["leaf_z"]
    L, th = p["leaf_length"], p["leaf_thickness"]
    zc, hz = 0.5 * (z0 + z1), 0.5 * (z1 - z0)
    ixx = p["leaf_mass"] * (L * L + (2 * hz) ** 2) / 12.0
    leaf = (f'<body name="door" pos="{p["hinge_x"]:.9g} {p["hinge_y"]:.9g} 0">'
            f'<joint name="door_hinge" type="hinge" axis="0 0 1" limited="true" '
            f'range="{p["range"][0]:g} {p["range"][1]:g}" stiffness="{p["stiffness"]:g}" damping="{p["damping"]:g}"/>'
            f'<inertial pos="0 {-0.5 * L:.9g} {zc:.9g}" mass="{p["leaf_mass"]:g}" '
            f'diaginertia="{ixx:.9g} {p["leaf_mass"] * ((2 * hz) ** 2 + th * th) / 12.0:.9g} '
            f'{p["leaf_mass"] * (L * L + th * th) / 12.0:.9g}"/>'
            + _box("door_leaf", (0.0, -0.5 * L - 0.03, zc), (0.5 * th, 0.5 * L - 0.03, hz), FRICTION_DOOR)
            + '</body>')
    post = _box("door_post", (p["hinge_x"], p["hinge_y"], 0.5 * z1), (0.015, 0.015, 0.5 * z1), FRICTION_DOOR)
    return post + leaf


def door_course() -> T.Terrain:
    """Flat ground and the door (Fig. 3.4(a))."""
    return _world("arm_door", door_xml(), 12.0, [{"name": "door", "x_start": DOOR["hinge_x"] - 0.05,
                                                  "x_end": DOOR["hinge_x"] + DOOR["leaf_length"]}],
                  {"door": dict(DOOR)}, extra_qpos=(0.0,))


# ---------------------------------------------------------------------------------------------- wall
WALL = {
    "x": (8.2, 14.2),      # m: the tool presses from t ~ 9.6 s to 14.6 s at 1 m/s (thesis)
    "face_y": 0.45,        # m: the wall face, 0.15 m outside the wheels, inside the arm's reach
    "thickness": 0.10,
    "height": 1.40,
    # two cosine bumps across the whole track: the front wheels reach them at t ~ 9.8 s and 14.4 s
    "bump_x": (8.75, 13.35),
    "bump_length": 0.60,
    "bump_height": 0.04,   # m: the 3-4 cm of the ch. 4 bumps, crossed at 1 m/s
}


def wall_course() -> T.Terrain:
    """The wall beside the path and two bumps under the wheels (Fig. 3.4(b))."""
    w = WALL
    (x0, x1), t = w["x"], w["thickness"]
    wall = _box("wall", (0.5 * (x0 + x1), w["face_y"] + 0.5 * t, 0.5 * w["height"]),
                (0.5 * (x1 - x0), 0.5 * t, 0.5 * w["height"]), FRICTION_WALL, "terrain_stone2")
    boxes, feats = [], []
    for i, xb in enumerate(w["bump_x"]):
        pts = T._cosine(xb, w["bump_length"], 0.0, w["bump_height"], 12)
        boxes += T._profile(f"bump{i}", pts, y0=-0.9, y1=0.5)
        feats.append({"name": f"bump {i + 1}", "x_start": xb, "x_end": xb + w["bump_length"]})
    feats.append({"name": "wall", "x_start": x0, "x_end": x1})
    return _world("arm_wall", wall, 17.0, feats, {"wall": dict(w)}, boxes=boxes)


# ---------------------------------------------------------------------------------------------- handrail
RAIL = {
    "x": (2.6, 6.6),       # m along the path
    "y": 0.45,             # m: the rail axis beside the path, 0.15 m outside the wheels
    "z": 0.70,             # m: the rail axis height: a low rail for a 0.8 m tall robot, within its arm's
                           # reach with the tool pointing down (the wrist centre 0.14 m above the tool)
    "radius": 0.02,
}
ROUGH = {
    # small unknown bumps of the rough ground (cosine, full track width except where noted): x, length,
    # height, y range
    "bumps": [(1.8, 0.5, 0.025, (-0.9, 0.5)), (3.6, 0.6, 0.03, (0.0, 0.5)), (5.0, 0.5, 0.025, (-0.9, 0.0)),
              (7.6, 0.7, 0.03, (-0.9, 0.5))],
}
DESK = {
    "x": (9.0, 9.9),       # m: the desk top's extent along the path
    "clearance": 0.76,     # m: underside above the floor (an office desk: 0.72-0.75 m top, ~0.04 m thick)
    "bump": (9.15, 0.6, 0.03),   # x, length, height of the bump under it (thesis: "one bump under the desk")
}


def handrail_course() -> T.Terrain:
    """Rough ground, the handrail, then the desk with a bump under it (Fig. 3.6)."""
    r = RAIL
    (x0, x1) = r["x"]
    geoms = [f'<geom name="rail" type="capsule" fromto="{x0:g} {r["y"]:g} {r["z"]:g} {x1:g} {r["y"]:g} {r["z"]:g}" '
             f'size="{r["radius"]:g}" material="terrain_obstacle" friction="{FRICTION_RAIL:g} 0.005 0.0001" {_OBJ}/>']
    for i, xp in enumerate((x0 - 0.1, 0.5 * (x0 + x1), x1 + 0.1)):
        geoms.append(_box(f"rail_post{i}", (xp, r["y"] + 0.06, 0.5 * r["z"]), (0.015, 0.015, 0.5 * r["z"]),
                          FRICTION_RAIL))
    boxes, feats = [], []
    for i, (xb, L, h, (ya, yb)) in enumerate(ROUGH["bumps"]):
        boxes += T._profile(f"rough{i}", T._cosine(xb, L, 0.0, h, 10), y0=ya, y1=yb)
        feats.append({"name": f"bump {i + 1}", "x_start": xb, "x_end": xb + L})
    xb, L, h = DESK["bump"]
    boxes += T._profile("desk_bump", T._cosine(xb, L, 0.0, h, 10), y0=-0.9, y1=0.9)
    desk_boxes, info = T._desk("desk", DESK["x"][0], DESK["x"][1], 0.0, DESK["clearance"])
    boxes += desk_boxes
    feats += [{"name": "handrail", "x_start": x0, "x_end": x1},
              {"name": "desk", "x_start": DESK["x"][0], "x_end": DESK["x"][1]}]
    return _world("arm_handrail", "".join(geoms), 12.0, feats, {"rail": dict(r), "rough": dict(ROUGH),
                                                              "desk": dict(DESK)}, boxes=boxes, squat_info=[info])


# ---------------------------------------------------------------------------------------------- assembly
def _world(name, objects_xml, length, features, params, boxes=(), squat_info=(), extra_qpos=()) -> T.Terrain:
    t = T._assemble(name, None, list(boxes), [], list(squat_info), length, features, [], params)
    t.worldbody_xml += objects_xml
    t.extra_qpos = tuple(extra_qpos)
    return t


BUILDERS = {"arm_door": door_course, "arm_wall": wall_course, "arm_handrail": handrail_course}


def hinge_angle(robot) -> float:
    """The door's opening angle (rad) in a MujocoRobot built on door_course()."""
    m = robot.model
    return float(robot.data.qpos[m.jnt_qposadr[m.joint("door_hinge").id]])
