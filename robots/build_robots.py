#!/usr/bin/env python3
"""Generate the three thesis robots (URDF + MJCF) from one set of numbers.

    python robots/build_robots.py          # rewrites robots/<name>/<name>.{urdf,xml}

Robots (W. Du, thesis 2020):
  towr_isir      TowrISIR, ch. 2 (Fig. 2.1-2.3, Table 2.1): base + 4 x (HAA, HFE, KFE, WFB wheel), n = 22
  towr_isir_arm  TowrISIR + 6-DOF ~7 kg manipulator on the base, ch. 3 (Fig. 3.1-3.2): n = 28, 22 actuated
  quad_isir      QuadISIR, ch. 5 (Fig. 5.1-5.3, Table 5.1): base + 4 x (HAA, HFE, KFE, Ankle), n = 22,
                 ankle coupled to the knee by a parallelogram, q_ankle = -q_kfe (MJCF equality, no <mimic>)

Every number lives once, in this file; the URDF and the MJCF are both written from the same
in-memory tree, so they cannot drift.  Where a number is invented (not in the thesis) the reason is in
the comment next to it and, for the numbers a controller needs, again in robots/<name>/robot.toml.

Conventions of the generated files
  * every link frame is parallel to the base frame at q = 0 (joint origins have rpy = 0), axes are
    +x (HAA), +y (HFE, KFE, ankle, wheel); arm axes z/y/y/z/y/z.  Clean constants help codegen
    constant folding (docs/design.md §8).
  * children of a link are written in the order of their joint names: that is the order Pinocchio
    (urdfdom) gives when it loads the URDF, so MJCF and Pinocchio joint orders coincide.
  * plain numpy/stdlib only; output is deterministic (byte-identical on re-run).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


# --------------------------------------------------------------------------------------------
# rigid-body helpers
# --------------------------------------------------------------------------------------------
def box_inertia(m, x, y, z):
    """Solid box of mass m and edge lengths x, y, z, about its centre."""
    return np.diag([m * (y * y + z * z) / 12.0, m * (x * x + z * z) / 12.0, m * (x * x + y * y) / 12.0])


def cyl_inertia(m, r, h, axis):
    """Solid cylinder of mass m, radius r, length h, about its centre; axis 'x' | 'y' | 'z'."""
    ia = 0.5 * m * r * r
    it = m * (3.0 * r * r + h * h) / 12.0
    d = {"x": [ia, it, it], "y": [it, ia, it], "z": [it, it, ia]}[axis]
    return np.diag(d)


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], float)


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], float)


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], float)


def rpy_to_R(rpy):
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)  # URDF: fixed-axis X-Y-Z (thesis 2.1.1)


def axis_angle_R(axis, q):
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(q) * K + (1 - math.cos(q)) * K @ K


def R_to_quat_wxyz(R):
    """Rotation matrix -> unit quaternion (w, x, y, z), w >= 0."""
    t = np.trace(R)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    else:
        i = int(np.argmax(np.diag(R)))
        if i == 0:
            s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
            w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
        elif i == 1:
            s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
            w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
        else:
            s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
            w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    q = np.array([w, x, y, z])
    if q[0] < 0:
        q = -q
    return q / np.linalg.norm(q)


def compose(parts):
    """Combine rigid parts [(mass, com(3), inertia_about_own_com(3x3)), ...] into one body.

    Returns (mass, com, inertia about the combined com) -- parallel-axis theorem."""
    m = sum(p[0] for p in parts)
    c = sum(p[0] * np.asarray(p[1], float) for p in parts) / m
    I = np.zeros((3, 3))
    for mi, ci, Ii in parts:
        d = np.asarray(ci, float) - c
        I += Ii + mi * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return m, c, I


# --------------------------------------------------------------------------------------------
# model tree
# --------------------------------------------------------------------------------------------
@dataclass
class Geom:
    kind: str  # box | cylinder | sphere
    size: tuple  # box: (x, y, z) full edges; cylinder: (radius, length); sphere: (radius,)
    xyz: tuple = (0.0, 0.0, 0.0)
    axis: str = "z"  # cylinder axis in the link frame
    rgba: str = "0.6 0.6 0.6 1"


@dataclass
class Link:
    name: str
    mass: float = 0.0
    com: tuple = (0.0, 0.0, 0.0)
    inertia: np.ndarray | None = None  # about com, link axes
    visuals: list = field(default_factory=list)
    contact: Geom | None = None  # the one collision geom (wheel / foot) or None
    friction: float = 1.0
    contact_mjcf: str = ""       # extra MJCF attributes of the contact geom


@dataclass
class Joint:
    name: str
    type: str  # revolute | continuous | fixed
    parent: str
    child: str
    xyz: tuple
    axis: tuple = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    rpy: tuple = (0.0, 0.0, 0.0)


@dataclass
class Robot:
    name: str
    links: dict = field(default_factory=dict)
    joints: list = field(default_factory=list)
    actuated: list = field(default_factory=list)  # joints that get a MuJoCo <motor>
    couplings: list = field(default_factory=list)  # (joint, master, ratio)
    q_stand: dict = field(default_factory=dict)
    base_height: float = 0.0  # base origin height in the stand keyframe (computed)
    floor_friction: float = 1.0

    def add_link(self, link):
        assert link.name not in self.links
        self.links[link.name] = link
        return link

    def add_joint(self, j):
        assert j.child in self.links and j.parent in self.links
        self.joints.append(j)
        return j

    def children(self, link_name):
        return sorted((j for j in self.joints if j.parent == link_name), key=lambda j: j.name)

    def ordered_joints(self):
        """Depth-first, children sorted by joint name (Pinocchio/urdfdom order)."""
        out = []

        def rec(l):
            for j in self.children(l):
                out.append(j)
                rec(j.child)

        rec("base_link")
        return out

    # forward kinematics (numpy) used to place the stand keyframe and report the CoM
    def fk(self, q, base_xyz=(0.0, 0.0, 0.0)):
        T = {"base_link": (np.eye(3), np.asarray(base_xyz, float))}
        for j in self.ordered_joints():
            Rp, pp = T[j.parent]
            R = Rp @ rpy_to_R(j.rpy)
            p = pp + Rp @ np.asarray(j.xyz, float)
            if j.type != "fixed":
                R = R @ axis_angle_R(j.axis, q.get(j.name, 0.0))
            T[j.child] = (R, p)
        return T

    def com(self, q, base_xyz=(0.0, 0.0, 0.0), links=None):
        T = self.fk(q, base_xyz)
        m_tot, s = 0.0, np.zeros(3)
        for ln, l in self.links.items():
            if l.mass <= 0 or (links is not None and ln not in links):
                continue
            R, p = T[ln]
            s += l.mass * (p + R @ np.asarray(l.com, float))
            m_tot += l.mass
        return s / m_tot, m_tot

    def lowest_contact_z(self, q, base_xyz):
        T = self.fk(q, base_xyz)
        zmin = math.inf
        for ln, l in self.links.items():
            g = l.contact
            if g is None:
                continue
            R, p = T[ln]
            c = p + R @ np.asarray(g.xyz, float)
            if g.kind == "sphere":
                zmin = min(zmin, c[2] - g.size[0])
            elif g.kind == "cylinder":
                a = R @ {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}[g.axis]
                # lowest point of a disc of radius r with axis a (median plane), +/- half width
                r, h = g.size
                horiz = math.sqrt(max(0.0, 1.0 - a[2] ** 2))
                zmin = min(zmin, c[2] - r * horiz - 0.5 * h * abs(a[2]))
        return zmin


# --------------------------------------------------------------------------------------------
# shared base (TowrISIR and QuadISIR share "the same base", thesis 5.2 and appendix A)
# --------------------------------------------------------------------------------------------
LEGS = [("fl", +1, +1), ("fr", +1, -1), ("hl", -1, +1), ("hr", -1, -1)]  # (prefix, sx front/hind, sy left/right)

BASE_BOX = (0.76, 0.30, 0.20)  # torso envelope [m]; leaves 1.06 m total length with the legs (thesis 2.1)
HAA_X, HAA_Y = 0.30, 0.12  # HAA joint positions (+-x, +-y) in the base frame, at the base-origin height
BASE_COM_Z = 0.08  # base CoM 8 cm above the HAA plane (pump, batteries, valves on top of the frame, Fig. A.2/A.3)
# torso inertia: uniform box of the envelope, principal axes pitched by 3 deg (asymmetric hydraulics
# layout -> small I_xz like HyQ's torso, exercises the full-tensor path URDF <-> MJCF)
BASE_TILT = math.radians(3.0)

HAA_LIMIT = 0.60  # rad, +-34 deg: lateral suspension / stepping range (HyQ: -70..+25 deg)
HAA_EFFORT, HFE_EFFORT, KFE_EFFORT = 150.0, 250.0, 250.0  # N m, HyQ2Max-class hydraulic actuators
LEG_VELOCITY = 12.0  # rad/s, HyQ/HyQ2Max joint speed


def add_base(rb: Robot, mass):
    I = rot_y(BASE_TILT) @ box_inertia(mass, *BASE_BOX) @ rot_y(BASE_TILT).T
    torso = Geom("box", BASE_BOX, (0.0, 0.0, 0.0), rgba="0.3 0.35 0.45 1")
    rb.add_link(
        Link(
            "base_link",
            mass,
            (0.0, 0.0, BASE_COM_Z),
            I,
            visuals=[torso],
            # torso-ground contact only matters in a fall (bottom 0.34 m up at stand), but without it a
            # collapsing robot sinks through the floor; contype 1 / conaffinity 0 -> no self-collision
            contact=torso,
        )
    )


# --------------------------------------------------------------------------------------------
# TowrISIR leg (M configuration: knee above the hip, shank down to the wheel)
# --------------------------------------------------------------------------------------------
T_HFE_Y = 0.08  # HAA -> HFE lateral offset (hip actuator width)
T_L2 = 0.35  # thigh length HFE -> KFE (HyQ2Max thigh 0.36 m)
T_L3 = 0.68  # shank length KFE -> wheel axle; long because the knee sits above the hip (M config)
T_WHEEL_Y = 0.05  # shank -> wheel-centre lateral offset (wheel motor + planetary gearbox)
WHEEL_R, WHEEL_W = 0.075, 0.05  # thesis: wheel diameter 150 mm; width chosen
T_STAND_THETA = math.asin(0.155 / T_L2)  # thigh tilt giving wheel x = 0.455 -> total length 1.06 m
# leg masses (sum 8.6 kg = thesis 2.1)
T_M_HIP, T_M_THIGH, T_M_SHANK_TUBE, T_M_WHEELMOTOR, T_M_WHEEL = 2.4, 2.6, 1.4, 1.2, 1.0
WHEEL_EFFORT, WHEEL_VELOCITY = 40.0, 30.0  # N m (530 N traction per wheel), rad/s (2.25 m/s)


def add_towr_leg(rb: Robot, pre, sx, sy):
    # hip link: HAA rotary vane housing + HFE double-vane actuator, 0.12 x 0.10 x 0.12 m
    rb.add_link(
        Link(
            f"{pre}_hip_link",
            T_M_HIP,
            (0.0, sy * 0.05, 0.0),
            box_inertia(T_M_HIP, 0.12, 0.10, 0.12),
            visuals=[Geom("box", (0.12, 0.10, 0.12), (0.0, sy * 0.05, 0.0), rgba="0.8 0.4 0.1 1")],
        )
    )
    # thigh: along +z at q = 0 (knee above the hip); KFE linear actuator near the hip -> CoM at 0.4 L2
    rb.add_link(
        Link(
            f"{pre}_thigh_link",
            T_M_THIGH,
            (0.0, 0.0, 0.4 * T_L2),
            box_inertia(T_M_THIGH, 0.07, 0.06, T_L2),
            visuals=[Geom("box", (0.07, 0.06, T_L2), (0.0, 0.0, 0.5 * T_L2), rgba="0.7 0.7 0.75 1")],
        )
    )
    # shank: tube (1.4 kg) + wheel motor & planetary at its foot (1.2 kg), along -z at q = 0
    m, c, I = compose(
        [
            (T_M_SHANK_TUBE, (0.0, 0.0, -0.5 * T_L3), box_inertia(T_M_SHANK_TUBE, 0.05, 0.05, T_L3)),
            (T_M_WHEELMOTOR, (0.0, sy * 0.025, -T_L3), cyl_inertia(T_M_WHEELMOTOR, 0.045, 0.05, "y")),
        ]
    )
    rb.add_link(
        Link(
            f"{pre}_shank_link",
            m,
            tuple(c),
            I,
            visuals=[
                Geom("box", (0.05, 0.05, T_L3), (0.0, 0.0, -0.5 * T_L3), rgba="0.7 0.7 0.75 1"),
                Geom("cylinder", (0.045, 0.05), (0.0, sy * 0.025, -T_L3), "y", "0.2 0.2 0.2 1"),
            ],
        )
    )
    # wheel: rim + tyre + output flange, solid cylinder r = 0.075, w = 0.05
    wheel = Geom("cylinder", (WHEEL_R, WHEEL_W), (0.0, 0.0, 0.0), "y", "0.1 0.1 0.1 1")
    rb.add_link(
        Link(
            f"{pre}_wheel_link",
            T_M_WHEEL,
            (0.0, 0.0, 0.0),
            cyl_inertia(T_M_WHEEL, WHEEL_R, WHEEL_W, "y"),
            visuals=[wheel],
            contact=wheel,
            friction=1.0,
        )
    )
    th = T_STAND_THETA
    # front legs: thigh forward-up (HFE > 0), knee back to a vertical shank (KFE < 0); hind mirrored
    hfe_lim = (-1.2, 1.6) if sx > 0 else (-1.6, 1.2)
    kfe_lim = (-2.6, -0.15) if sx > 0 else (0.15, 2.6)
    rb.add_joint(
        Joint(f"{pre}_haa", "revolute", "base_link", f"{pre}_hip_link", (sx * HAA_X, sy * HAA_Y, 0.0),
              (1.0, 0.0, 0.0), -HAA_LIMIT, HAA_LIMIT, HAA_EFFORT, LEG_VELOCITY)
    )
    rb.add_joint(
        Joint(f"{pre}_hfe", "revolute", f"{pre}_hip_link", f"{pre}_thigh_link", (0.0, sy * T_HFE_Y, 0.0),
              (0.0, 1.0, 0.0), *hfe_lim, HFE_EFFORT, LEG_VELOCITY)
    )
    rb.add_joint(
        Joint(f"{pre}_kfe", "revolute", f"{pre}_thigh_link", f"{pre}_shank_link", (0.0, 0.0, T_L2),
              (0.0, 1.0, 0.0), *kfe_lim, KFE_EFFORT, LEG_VELOCITY)
    )
    rb.add_joint(
        Joint(f"{pre}_wfb", "continuous", f"{pre}_shank_link", f"{pre}_wheel_link", (0.0, sy * T_WHEEL_Y, -T_L3),
              (0.0, 1.0, 0.0), effort=WHEEL_EFFORT, velocity=WHEEL_VELOCITY)
    )
    rb.actuated += [f"{pre}_haa", f"{pre}_hfe", f"{pre}_kfe", f"{pre}_wfb"]
    rb.q_stand.update({f"{pre}_haa": 0.0, f"{pre}_hfe": sx * th, f"{pre}_kfe": -sx * th, f"{pre}_wfb": 0.0})


T_BASE_MASS = 100.0 - 4 * 8.6  # 65.6 kg: thesis total ~100 kg, legs ~8.6 kg each


def build_towr(name="towr_isir"):
    rb = Robot(name)
    add_base(rb, T_BASE_MASS)
    for pre, sx, sy in LEGS:
        add_towr_leg(rb, pre, sx, sy)
    return rb


# --------------------------------------------------------------------------------------------
# 6-DOF manipulator on the TowrISIR base (ch. 3: ~7 kg, robot ~107 kg)
# --------------------------------------------------------------------------------------------
ARM_MOUNT_XYZ = (0.20, 0.0, 0.5 * BASE_BOX[2])  # on the top plate, 20 cm ahead of the base origin
# (joint name, axis, offset from the previous joint [m], link mass [kg], link length for inertia,
#  radius, lower, upper, effort [N m], velocity [rad/s])
ARM = [
    ("arm_j1", (0.0, 0.0, 1.0), (0.0, 0.0, 0.06), 1.4, 0.10, 0.05, -math.pi, math.pi, 40.0, 3.14),  # shoulder yaw
    ("arm_j2", (0.0, 1.0, 0.0), (0.0, 0.0, 0.08), 1.6, 0.35, 0.04, -2.0, 2.0, 60.0, 3.14),  # shoulder pitch
    ("arm_j3", (0.0, 1.0, 0.0), (0.0, 0.0, 0.35), 1.2, 0.18, 0.035, -2.6, 2.6, 40.0, 3.14),  # elbow pitch
    ("arm_j4", (0.0, 0.0, 1.0), (0.0, 0.0, 0.18), 0.7, 0.12, 0.03, -math.pi, math.pi, 12.0, 3.14),  # wrist roll
    ("arm_j5", (0.0, 1.0, 0.0), (0.0, 0.0, 0.12), 0.6, 0.06, 0.03, -2.0, 2.0, 12.0, 3.14),  # wrist pitch
    ("arm_j6", (0.0, 0.0, 1.0), (0.0, 0.0, 0.06), 0.5, 0.08, 0.03, -math.pi, math.pi, 8.0, 3.14),  # flange roll
]
ARM_MOUNT_MASS = 1.0  # flange + shoulder housing bolted to the base (total arm 1.0 + 6.0 = 7.0 kg)
ARM_EE_XYZ = (0.0, 0.0, 0.08)  # tool centre point 8 cm past the last joint
# The tool: a massless sphere centred on the tool frame (a sphere, not a pad: its contact normal does
# not depend on the compliant wrist orientation, so pressing on a door leaf, a wall or a rail works at
# any angle), with a smooth low-friction cap (PTFE-like, mu 0.1) that sets the friction of its contacts
# (priority 1: MuJoCo otherwise takes the larger of the two geoms'). With the wall's 0.5 the sliding
# friction, 4 cm off the wrist axes, spun the light flange (2.25e-4 kg m^2) into a stick-slip cycle
# that lifted the tool off the wall one tick in five. The cap is also soft: its contact impedance ramps
# from 0 at first touch to MuJoCo's 0.95 over 5 mm of penetration (solimp), where MuJoCo's default
# (0.9 at first touch) made a tool pressed by its impedance chatter on and off the surface every few
# steps (25 % of the ticks on the handrail, at ~24 N).
ARM_TOOL_RADIUS = 0.04
ARM_TOOL_FRICTION = 0.1
ARM_TOOL_MJCF = 'priority="1" solimp="0.01 0.95 0.005"'
# stand posture of the arm: upper arm up, forearm forward, wrist pointing down (compact, CoM over base)
ARM_STAND = {"arm_j1": 0.0, "arm_j2": 0.0, "arm_j3": 1.5708, "arm_j4": 0.0, "arm_j5": 1.5708, "arm_j6": 0.0}


def build_towr_arm():
    rb = build_towr("towr_isir_arm")
    rb.add_link(
        Link("arm_mount_link", ARM_MOUNT_MASS, (0.0, 0.0, 0.03), cyl_inertia(ARM_MOUNT_MASS, 0.06, 0.06, "z"),
             visuals=[Geom("cylinder", (0.06, 0.06), (0.0, 0.0, 0.03), "z", "0.9 0.9 0.9 1")])
    )
    # The fixed mount joint's name sorts after "hr_*" so the arm joints come after the legs in
    # Pinocchio's order: q = [x_b, q_g (legs+wheels), q_m (arm)] as thesis (3.1).
    rb.add_joint(Joint("manipulator_mount", "fixed", "base_link", "arm_mount_link", ARM_MOUNT_XYZ))
    parent = "arm_mount_link"
    for i, (jn, ax, off, m, L, r, lo, hi, eff, vel) in enumerate(ARM, start=1):
        ln = f"arm_link{i}"
        # link = tube of length L along +z from its joint, CoM at mid-length
        # each arm link collides with the world (door, wall, handrail, desk), not with the robot itself
        tube = Geom("cylinder", (r, L), (0.0, 0.0, 0.5 * L), "z", "0.9 0.9 0.9 1")
        rb.add_link(Link(ln, m, (0.0, 0.0, 0.5 * L), cyl_inertia(m, r, L, "z"), visuals=[tube], contact=tube,
                         friction=ARM_TOOL_FRICTION))
        rb.add_joint(Joint(jn, "revolute", parent, ln, off, ax, lo, hi, eff, vel))
        rb.actuated.append(jn)
        parent = ln
    rb.add_link(Link("arm_ee", contact=Geom("sphere", (ARM_TOOL_RADIUS,), (0.0, 0.0, 0.0), rgba="0.8 0.2 0.2 1"),
                     friction=ARM_TOOL_FRICTION, contact_mjcf=ARM_TOOL_MJCF))  # massless tool frame + its sphere
    rb.add_joint(Joint("arm_ee_joint", "fixed", parent, "arm_ee", ARM_EE_XYZ))
    rb.q_stand.update(ARM_STAND)
    return rb


# --------------------------------------------------------------------------------------------
# QuadISIR leg (Table 5.1): HAA, HFE, KFE, Ankle; parallelogram q_ankle = -q_kfe
# --------------------------------------------------------------------------------------------
Q_L1, Q_L2, Q_L3, Q_L4 = 0.1215, 0.250, 0.200, 0.250  # Table 5.1
Q_M1, Q_M2, Q_M3, Q_M4 = 1.6, 3.6, 1.2, 1.2  # Table 5.1
Q_BASE_HEIGHT = 0.53  # thesis Fig. 5.11 nominal base height
FOOT_R = 0.02  # foot sphere radius (MuJoCo contact geom); the contact frame is the sphere centre
Q_KFE_LIM = (-2.8, -0.3)  # front legs, inter-link knee angle (hind mirrored)
Q_HFE_LIM = (-1.2, 1.6)


def quad_stand_angles():
    """Stand posture: foot straight below the HFE, tip depth = base height - foot radius.

    With the parallelogram the foot is  (l2 + l4) u(a) + l3 u(b)  below the HFE, u(t) = (-sin t, -cos t)
    (x, z), a = q_hfe, b = q_hfe + q_kfe.  Solve  x = 0,  z = -(H - r_f)."""
    D = Q_BASE_HEIGHT - FOOT_R
    A = Q_L2 + Q_L4
    # A sin a + l3 sin b = 0 ;  A cos a + l3 cos b = D   ->  (A^2 + D^2 - l3^2) = 2 A D cos a
    ca = (A * A + D * D - Q_L3 * Q_L3) / (2 * A * D)
    a = math.acos(ca)
    b = math.atan2(-A * math.sin(a), D - A * ca)
    return a, b - a


def add_quad_leg(rb: Robot, pre, sx, sy):
    rb.add_link(
        Link(f"{pre}_hip_link", Q_M1, (0.0, sy * Q_L1 / 3.0, 0.0), box_inertia(Q_M1, 0.10, Q_L1, 0.10),
             visuals=[Geom("box", (0.10, Q_L1, 0.10), (0.0, sy * 0.5 * Q_L1, 0.0), rgba="0.8 0.4 0.1 1")])
    )
    rb.add_link(
        Link(f"{pre}_thigh_link", Q_M2, (0.0, 0.0, -Q_L2 / 3.0), box_inertia(Q_M2, 0.07, 0.06, Q_L2),
             visuals=[Geom("box", (0.07, 0.06, Q_L2), (0.0, 0.0, -0.5 * Q_L2), rgba="0.7 0.7 0.75 1")])
    )
    rb.add_link(
        Link(f"{pre}_shank_link", Q_M3, (0.0, 0.0, -2.0 * Q_L3 / 3.0), box_inertia(Q_M3, 0.04, 0.04, Q_L3),
             visuals=[Geom("box", (0.04, 0.04, Q_L3), (0.0, 0.0, -0.5 * Q_L3), rgba="0.7 0.7 0.75 1")])
    )
    rb.add_link(
        Link(f"{pre}_ankle_link", Q_M4, (0.0, 0.0, -Q_L4 / 3.0), box_inertia(Q_M4, 0.04, 0.04, Q_L4),
             visuals=[Geom("box", (0.04, 0.04, Q_L4), (0.0, 0.0, -0.5 * Q_L4), rgba="0.5 0.5 0.55 1")])
    )
    foot = Geom("sphere", (FOOT_R,), (0.0, 0.0, 0.0), rgba="0.1 0.1 0.1 1")
    rb.add_link(Link(f"{pre}_foot", contact=foot, friction=1.0))
    hfe_lim = Q_HFE_LIM if sx > 0 else (-Q_HFE_LIM[1], -Q_HFE_LIM[0])
    kfe_lim = Q_KFE_LIM if sx > 0 else (-Q_KFE_LIM[1], -Q_KFE_LIM[0])
    ank_lim = (-kfe_lim[1], -kfe_lim[0])
    rb.add_joint(Joint(f"{pre}_haa", "revolute", "base_link", f"{pre}_hip_link", (sx * HAA_X, sy * HAA_Y, 0.0),
                       (1.0, 0.0, 0.0), -HAA_LIMIT, HAA_LIMIT, HAA_EFFORT, LEG_VELOCITY))
    rb.add_joint(Joint(f"{pre}_hfe", "revolute", f"{pre}_hip_link", f"{pre}_thigh_link", (0.0, sy * Q_L1, 0.0),
                       (0.0, 1.0, 0.0), *hfe_lim, HFE_EFFORT, LEG_VELOCITY))
    rb.add_joint(Joint(f"{pre}_kfe", "revolute", f"{pre}_thigh_link", f"{pre}_shank_link", (0.0, 0.0, -Q_L2),
                       (0.0, 1.0, 0.0), *kfe_lim, KFE_EFFORT, LEG_VELOCITY))
    # passive ankle: effort 0 (no actuator; its torque comes from the parallelogram rod)
    rb.add_joint(Joint(f"{pre}_ankle", "revolute", f"{pre}_shank_link", f"{pre}_ankle_link", (0.0, 0.0, -Q_L3),
                       (0.0, 1.0, 0.0), *ank_lim, 0.0, LEG_VELOCITY))
    rb.add_joint(Joint(f"{pre}_foot_joint", "fixed", f"{pre}_ankle_link", f"{pre}_foot", (0.0, 0.0, -Q_L4)))
    rb.actuated += [f"{pre}_haa", f"{pre}_hfe", f"{pre}_kfe"]
    rb.couplings.append((f"{pre}_ankle", f"{pre}_kfe", -1.0))
    a, k = quad_stand_angles()
    rb.q_stand.update({f"{pre}_haa": 0.0, f"{pre}_hfe": sx * a, f"{pre}_kfe": sx * k, f"{pre}_ankle": -sx * k})


def build_quad():
    rb = Robot("quad_isir")
    add_base(rb, T_BASE_MASS)  # "same base" as TowrISIR (thesis 5.2, appendix A)
    for pre, sx, sy in LEGS:
        add_quad_leg(rb, pre, sx, sy)
    return rb


# --------------------------------------------------------------------------------------------
# writers
# --------------------------------------------------------------------------------------------
def f(x):
    """Deterministic short float formatting (exact round-trip)."""
    x = float(x)
    if x == 0.0:
        return "0"
    return f"{x:.12g}"  # 12 significant digits: drops 0.13999999999999999-style noise


def fv(v):
    return " ".join(f(x) for x in v)


def inertia_vals(I):
    I = 0.5 * (I + I.T)
    return dict(ixx=I[0, 0], iyy=I[1, 1], izz=I[2, 2], ixy=I[0, 1], ixz=I[0, 2], iyz=I[1, 2])


def urdf_geom(g: Geom):
    rpy = {"x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}[g.axis]
    if g.kind == "box":
        shape = f'<box size="{fv(g.size)}"/>'
        rpy = (0.0, 0.0, 0.0)
    elif g.kind == "cylinder":
        shape = f'<cylinder radius="{f(g.size[0])}" length="{f(g.size[1])}"/>'
    else:
        shape = f'<sphere radius="{f(g.size[0])}"/>'
        rpy = (0.0, 0.0, 0.0)
    return f'<origin xyz="{fv(g.xyz)}" rpy="{fv(rpy)}"/><geometry>{shape}</geometry>'


def write_urdf(rb: Robot, path):
    L = [
        '<?xml version="1.0"?>',
        f"<!-- GENERATED by robots/build_robots.py (do not edit); numbers and reasons: robot.toml -->",
        f'<robot name="{rb.name}">',
    ]
    for jn in ["base_link"] + [j.child for j in rb.ordered_joints()]:
        l = rb.links[jn]
        L.append(f'  <link name="{l.name}">')
        if l.mass > 0:
            iv = inertia_vals(l.inertia)
            L.append("    <inertial>")
            L.append(f'      <origin xyz="{fv(l.com)}" rpy="0 0 0"/>')
            L.append(f'      <mass value="{f(l.mass)}"/>')
            L.append(
                "      <inertia " + " ".join(f'{k}="{f(iv[k])}"' for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")) + "/>"
            )
            L.append("    </inertial>")
        for g in l.visuals:
            L.append(f'    <visual>{urdf_geom(g)}</visual>')
        if l.contact is not None:
            L.append(f'    <collision>{urdf_geom(l.contact)}</collision>')
        L.append("  </link>")
    for j in rb.ordered_joints():
        L.append(f'  <joint name="{j.name}" type="{j.type}">')
        L.append(f'    <parent link="{j.parent}"/>')
        L.append(f'    <child link="{j.child}"/>')
        L.append(f'    <origin xyz="{fv(j.xyz)}" rpy="{fv(j.rpy)}"/>')
        if j.type != "fixed":
            L.append(f'    <axis xyz="{fv(j.axis)}"/>')
        if j.type == "revolute":
            L.append(f'    <limit lower="{f(j.lower)}" upper="{f(j.upper)}" effort="{f(j.effort)}" velocity="{f(j.velocity)}"/>')
        elif j.type == "continuous":
            L.append(f'    <limit effort="{f(j.effort)}" velocity="{f(j.velocity)}"/>')
        L.append("  </joint>")
    L.append("</robot>")
    with open(path, "w") as fh:
        fh.write("\n".join(L) + "\n")


def mj_geom(g: Geom, contact, friction=1.0):
    attrs = []
    if g.kind == "box":
        attrs.append(f'type="box" size="{fv([0.5 * s for s in g.size])}"')
    elif g.kind == "cylinder":
        attrs.append(f'type="cylinder" size="{f(g.size[0])} {f(0.5 * g.size[1])}"')
        if g.axis != "z":
            q = {"x": (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0), "y": (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)}[g.axis]
            attrs.append(f'quat="{fv(q)}"')
    else:
        attrs.append(f'type="sphere" size="{f(g.size[0])}"')
    attrs.append(f'pos="{fv(g.xyz)}"')
    if contact:
        attrs.append(f'contype="1" conaffinity="0" condim="3" friction="{f(friction)} 0.005 0.0001" group="0"')
    else:
        attrs.append('contype="0" conaffinity="0" group="1"')
    attrs.append(f'rgba="{g.rgba}"')
    return "<geom " + " ".join(attrs) + "/>"


# Parallelogram equality: stiff (time constant 2 dt, impedance 0.99-0.999).  With MuJoCo's default
# solref 0.02 the light ankle lets the coupling stretch by 0.17 rad under the standing load; with
# these values the violation stays ~3e-4 rad (tests/harness/test_robots.py, PD stand test).
EQ_SOL = 'solref="0.002 1" solimp="0.99 0.999 0.001"'

# No-slip post-pass on the friction constraints: MuJoCo's soft contacts otherwise let a tyre creep
# sideways under a steady lateral load (the legs' ~70 N internal forces of the minimum-torque stance):
# over 13 s of slopes the wheels crept apart and the hips splayed to 0.6 rad. Rubber on ground does not
# creep like that; 4 no-slip iterations remove it (MuJoCo docs: option/noslip_iterations).
NOSLIP_ITERATIONS = 4

# Coulomb friction as a circle: MuJoCo's default pyramidal cone is the diamond |f_t| + |f_b| <= mu f_n,
# which holds a force along a diagonal of the contact frame to mu / sqrt(2) of the circle's. On the
# wheels that pyramid made towr_artificial fall at mu <= 0.8 (its stairs need the traction); with the
# elliptic cone it passes down to mu ~ 0.65 (robustness campaigns, wbcgen campaign).
CONE = "elliptic"


def write_mjcf(rb: Robot, path):
    L = [
        f"<!-- GENERATED by robots/build_robots.py (do not edit); same tree as {rb.name}.urdf -->",
        f'<mujoco model="{rb.name}">',
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81" noslip_iterations="{NOSLIP_ITERATIONS}" cone="{CONE}"/>',
        '  <default><joint armature="0" damping="0" frictionloss="0"/></default>',
        "  <visual><global offwidth=\"1280\" offheight=\"720\"/></visual>",
        "  <asset>",
        '    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.3 0.4 0.5" width="512" height="512"/>',
        '    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>',
        "  </asset>",
        "  <worldbody>",
        '    <light pos="0 0 4" dir="0 0 -1" directional="true"/>',
        f'    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1" condim="3" friction="{f(rb.floor_friction)} 0.005 0.0001"/>',
    ]

    def inertial(l, ind):
        iv = inertia_vals(l.inertia)
        full = " ".join(f(iv[k]) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
        return f'{ind}<inertial pos="{fv(l.com)}" mass="{f(l.mass)}" fullinertia="{full}"/>'

    def body(lname, j, ind):
        l = rb.links[lname]
        if j is None:
            L.append(f'{ind}<body name="{lname}" pos="0 0 {f(rb.base_height)}">')
            L.append(f'{ind}  <freejoint name="root"/>')
        else:
            quat = R_to_quat_wxyz(rpy_to_R(j.rpy))
            qa = f' quat="{fv(quat)}"' if any(abs(x) > 0 for x in j.rpy) else ""
            L.append(f'{ind}<body name="{lname}" pos="{fv(j.xyz)}"{qa}>')
            if j.type in ("revolute", "continuous"):
                rng = f' range="{f(j.lower)} {f(j.upper)}"' if j.type == "revolute" else ""
                L.append(f'{ind}  <joint name="{j.name}" type="hinge" axis="{fv(j.axis)}"{rng}/>')
        L.append(inertial(l, ind + "  "))
        for g in l.visuals:
            if g is not l.contact:  # the wheel's visual is its contact geom
                L.append(ind + "  " + mj_geom(g, False))
        if l.contact is not None:
            L.append(ind + "  " + mj_geom(l.contact, True, l.friction))
        for cj in rb.children(lname):
            c = rb.links[cj.child]
            if c.mass <= 0:
                # massless leaf link (foot / end effector) -> site (+ contact geom) in this body
                assert not rb.children(c.name), "massless link with children not supported"
                L.append(f'{ind}  <site name="{c.name}" pos="{fv(cj.xyz)}" size="0.01"/>')
                if c.contact is not None:
                    g = Geom(c.contact.kind, c.contact.size, tuple(np.add(cj.xyz, c.contact.xyz)), c.contact.axis, c.contact.rgba)
                    geom = mj_geom(g, True, c.friction).replace("<geom ", f'<geom name="{c.name}_geom" ')
                    L.append(ind + "  " + (geom.replace("/>", f" {c.contact_mjcf}/>") if c.contact_mjcf else geom))
            else:
                body(cj.child, cj, ind + "  ")
        L.append(f"{ind}</body>")

    body("base_link", None, "    ")
    L.append("  </worldbody>")
    if rb.couplings:
        L.append("  <equality>")
        for jn, master, ratio in rb.couplings:
            L.append(f'    <joint name="{jn}_coupling" joint1="{jn}" joint2="{master}" polycoef="0 {f(ratio)} 0 0 0" {EQ_SOL}/>')
        L.append("  </equality>")
    L.append("  <actuator>")
    jmap = {j.name: j for j in rb.joints}
    for jn in rb.actuated:
        e = jmap[jn].effort
        L.append(f'    <motor name="{jn}_motor" joint="{jn}" gear="1" ctrlrange="{f(-e)} {f(e)}"/>')
    L.append("  </actuator>")
    # stand keyframe: qpos in MuJoCo order (free joint pos, quat wxyz, hinge angles)
    qpos = [0.0, 0.0, rb.base_height, 1.0, 0.0, 0.0, 0.0] + [
        rb.q_stand.get(j.name, 0.0) for j in rb.ordered_joints() if j.type != "fixed"
    ]
    L.append("  <keyframe>")
    L.append(f'    <key name="stand" qpos="{fv(qpos)}"/>')
    L.append("  </keyframe>")
    L.append("</mujoco>")
    with open(path, "w") as fh:
        fh.write("\n".join(L) + "\n")


def finalize(rb: Robot):
    """Place the stand keyframe so that the lowest wheel/foot point touches z = 0."""
    z = rb.lowest_contact_z(rb.q_stand, (0.0, 0.0, 0.0))
    rb.base_height = round(-z, 12)
    return rb


def report(rb: Robot, quad_links=None):
    com, m = rb.com(rb.q_stand, (0.0, 0.0, rb.base_height))
    s = f"{rb.name}: mass {m:.3f} kg, base height {rb.base_height:.4f} m, CoM z {com[2]:.4f} m"
    if quad_links is not None:
        cq, mq = rb.com(rb.q_stand, (0.0, 0.0, rb.base_height), quad_links)
        s += f", quadruped CoM z {cq[2]:.4f} m ({mq:.2f} kg)"
    return s


def build_all(out_dir=HERE):
    robots = [finalize(build_towr()), finalize(build_towr_arm()), finalize(build_quad())]
    for rb in robots:
        d = os.path.join(out_dir, rb.name)
        os.makedirs(d, exist_ok=True)
        write_urdf(rb, os.path.join(d, f"{rb.name}.urdf"))
        write_mjcf(rb, os.path.join(d, f"{rb.name}.xml"))
    return robots


if __name__ == "__main__":
    rbs = build_all()
    for rb in rbs:
        ql = [n for n in rb.links if not n.startswith("arm_link")] if rb.name == "towr_isir_arm" else None
        print(report(rb, ql))
        print("  q_stand:", {k: round(v, 6) for k, v in rb.q_stand.items()})
