"""MuJoCo model of a wbcgen robot, seen through the public conventions (docs/design.md §3).

State in OUR (Pinocchio) convention, sizes for n joints (nq = 7 + n, nv = 6 + n):

    q = [p_b (3, world), quat (x, y, z, w), one angle per joint in manifest order]
    v = [v_b (3, base frame), w_b (3, base frame), joint rates in manifest order]

MuJoCo's free joint stores qpos quat as (w, x, y, z), qvel[0:3] = world-frame linear velocity of
the body origin, qvel[3:6] = body-frame angular velocity; hence v_b = R^T qvel[0:3].

Contacts come from robot.toml [[contacts]]: each contact's `frame` (URDF link, or a massless link
that the MJCF turned into a site) names an MJCF body; the collision geoms of that body (contype or
conaffinity != 0) are the contact's wheel cylinder / foot sphere.

`MujocoRobot(name, terrain=t)` (t a sim_harness.terrain.Terrain) loads the same MJCF with t's assets
and worldbody geoms inserted (XML insertion; <include>s are inlined and the compiler's asset dirs made
absolute, so the robot folder stays the base path of meshes/textures). terrain=None: the MJCF as is.
"""
from __future__ import annotations

import functools
import json
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from codegen.spec import RobotSpec, load_control, load_spec

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROBOTS_DIR = os.path.join(ROOT, "robots")
GENERATED_DIR = os.path.join(ROOT, "generated_c")


@functools.cache
def robot_spec(robot_name: str) -> RobotSpec:
    """The validated robots/<name>/robot.toml: every robot number of the harness comes from here."""
    return load_spec(os.path.join(ROBOTS_DIR, robot_name, "robot.toml"))


def control_period(robot_name: str) -> float:
    """The robot's control period (s): load_control's [control] period (its default without [[tasks]])."""
    return robot_spec(robot_name).control_period


@dataclass(frozen=True)
class StandGeometry:
    """A robot's footprint at its stand posture, what courses and the planner are sized by."""
    base_height: float                       # base origin above flat ground (robot.toml [nominal])
    base_half_size: tuple[float, float, float]   # half sizes of the base collision box (MJCF)
    wheel_x: float                           # largest |x| of a contact frame in the base frame at q_stand


@functools.cache
def stand_geometry(robot_name: str) -> StandGeometry:
    """The robot's StandGeometry from its robot.toml (q_stand, base height) and MJCF (base box)."""
    spec = robot_spec(robot_name)
    m = mujoco.MjModel.from_xml_path(spec.mjcf)
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0                          # base at the origin, level: positions are in the base frame
    for joint, angle in spec.q_stand.items():
        d.qpos[m.jnt_qposadr[m.joint(joint).id]] = angle
    mujoco.mj_kinematics(m, d)
    base = int(m.jnt_bodyid[0])
    boxes = [g for g in range(m.ngeom) if m.geom_bodyid[g] == base and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
             and (m.geom_contype[g] != 0 or m.geom_conaffinity[g] != 0)]   # the base's collision box
    if len(boxes) != 1:
        raise ValueError(f"{robot_name}: the base body has {len(boxes)} collision boxes, not one")
    xs = []
    for c in spec.contacts:
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, c.frame)
        xs.append(abs(float(d.site_xpos[sid][0] if sid >= 0 else d.xpos[m.body(c.frame).id][0])))
    # to 1 nm, the precision of the robot description (forward kinematics adds ~1e-14 of round-off)
    wheel_x = round(max(xs), 9)
    return StandGeometry(spec.base_height, tuple(float(x) for x in m.geom_size[boxes[0]]), wheel_x)


def manifest_joints(robot_name: str) -> list[str]:
    """Joint names in our q/v order (generated_c/<name>/manifest.json "joints")."""
    path = os.path.join(GENERATED_DIR, robot_name, "manifest.json")
    with open(path) as fh:
        return list(json.load(fh)["joints"])


def quat_xyzw_to_R(qx: np.ndarray) -> np.ndarray:
    x, y, z, w = qx / np.linalg.norm(qx)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rpy_from_R(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll) (the thesis' (3.36) Euler angles)."""
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def _inline_includes(elem: ET.Element, base_dir: str) -> None:
    for i, child in enumerate(list(elem)):
        if child.tag == "include":
            path = os.path.join(base_dir, child.get("file"))
            inc = ET.parse(path).getroot()
            _inline_includes(inc, os.path.dirname(path))
            elem.remove(child)
            for k, sub in enumerate(list(inc) if inc.tag == "mujoco" else [inc]):
                elem.insert(i + k, sub)
        else:
            _inline_includes(child, base_dir)


def mjcf_with_terrain(mjcf_path: str, terrain) -> str:
    """The MJCF text of `mjcf_path` with terrain.assets_xml appended to <asset> and
    terrain.worldbody_xml to <worldbody>; relative asset paths keep resolving from the MJCF's folder."""
    base = os.path.dirname(os.path.abspath(mjcf_path))
    root = ET.parse(mjcf_path).getroot()
    _inline_includes(root, base)
    comps = root.findall("compiler")
    if not comps:
        comps = [ET.Element("compiler")]
        root.insert(0, comps[0])
    for comp in comps:
        for attr in ("meshdir", "texturedir", "assetdir"):
            if comp.get(attr) is not None:
                comp.set(attr, os.path.join(base, comp.get(attr)))
        if comp.get("assetdir") is None:
            comp.set("assetdir", base)
    extra = ET.fromstring(f"<mujoco><asset>{terrain.assets_xml}</asset>"
                          f"<worldbody>{terrain.worldbody_xml}</worldbody></mujoco>")
    for tag in ("asset", "worldbody"):
        dst = root.find(tag)
        if dst is None:
            dst = ET.SubElement(root, tag)
        dst.extend(list(extra.find(tag)))
    added = tuple(getattr(terrain, "extra_qpos", ()))
    if added:   # joints of the terrain's bodies come after the robot's: keyframes get their qpos0 (and qvel 0)
        for key in root.iter("key"):
            for attr, vals in (("qpos", added), ("qvel", (0.0,) * len(added))):
                if key.get(attr) is not None:
                    key.set(attr, key.get(attr) + " " + " ".join(f"{x:.17g}" for x in vals))
    return ET.tostring(root, encoding="unicode")


class MujocoRobot:
    """One MuJoCo model + data of robots/<name>/ (or of a robot.toml path: its MJCF, or the model
    sim_harness/urdf_mjcf.py builds from its URDF when it names none), read and driven in our joint
    order."""

    def __init__(self, robot_name: str, terrain=None):
        if robot_name.endswith(".toml"):
            self.spec = load_spec(robot_name)
            self.robot_dir = os.path.dirname(os.path.abspath(robot_name))
            joints = [b.name for b in self.spec.model().joints]
        else:
            self.spec = robot_spec(robot_name)
            self.robot_dir = os.path.join(ROBOTS_DIR, robot_name)
            joints = manifest_joints(robot_name)
        self.name = self.spec.name
        self.terrain = terrain
        mjcf = self.spec.mjcf
        if not mjcf:
            from .urdf_mjcf import mjcf_from_spec
            if terrain is not None:
                raise ValueError(f"{self.name}: terrains need an MJCF file (robot.toml [robot] mjcf)")
            self.model = mujoco.MjModel.from_xml_string(mjcf_from_spec(self.spec, self.spec.model()))
        elif terrain is None:
            self.model = mujoco.MjModel.from_xml_path(mjcf)
        else:
            self.model = mujoco.MjModel.from_xml_string(mjcf_with_terrain(mjcf, terrain))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.joint_names = joints
        self.n_joints = len(self.joint_names)
        self.nq, self.nv = 7 + self.n_joints, 6 + self.n_joints
        if m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"{robot_name}: MJCF joint 0 is not the free joint")
        self.base_body = int(m.jnt_bodyid[0])
        jids = [m.joint(n).id for n in self.joint_names]
        self.qadr = np.array([m.jnt_qposadr[j] for j in jids], dtype=int)
        # qpos of the world's own joints (a terrain's door hinge): what a replay of q alone would miss
        robot_q = set(range(7)) | set(int(a) for a in self.qadr)
        self.world_qadr = np.array([i for i in range(m.nq) if i not in robot_q], dtype=int)
        self.dadr = np.array([m.jnt_dofadr[j] for j in jids], dtype=int)
        # motors: joint name -> actuator id
        self.actuator_of: dict[str, int] = {}
        for a in range(m.nu):
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                self.actuator_of[m.joint(int(m.actuator_trnid[a, 0])).name] = a
        self.actuated_joints = [n for n in self.joint_names if n in self.actuator_of]
        self.ctrl_lo = m.actuator_ctrlrange[:, 0].copy()
        self.ctrl_hi = m.actuator_ctrlrange[:, 1].copy()
        # contacts in robot.toml order
        self.contacts = list(self.spec.contacts)
        self.contact_names = [c.name for c in self.contacts]
        self.contact_body = []
        self.contact_geoms: list[set[int]] = []
        for c in self.contacts:
            b = self._body_of_frame(c.frame)
            geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == b
                     and (m.geom_contype[g] != 0 or m.geom_conaffinity[g] != 0)}
            if not geoms:
                raise ValueError(f"{robot_name}: contact {c.name}: no collision geom on body {m.body(b).name}")
            self.contact_body.append(b)
            self.contact_geoms.append(geoms)
        self.geom_to_contact = {g: i for i, gs in enumerate(self.contact_geoms) for g in gs}
        self.total_mass = float(np.sum(m.body_mass))
        # the controlled CoM (thesis (3.2)-(3.3)): the bodies outside the subtrees of the centroidal
        # task's `exclude` joints (the arm of towr_isir_arm); all bodies when nothing is excluded
        roots = {int(m.jnt_bodyid[m.joint(j).id]) for t in load_control(self.spec).tasks for j in t.exclude}
        self.com_excluded_roots = sorted(b for b in roots if not self._has_ancestor_in(b, roots))
        self.weight = self.total_mass * float(-m.opt.gravity[2])
        self.nominal_base_height = self.spec.base_height
        self.dt = float(m.opt.timestep)
        self._pushes: list[tuple[float, float, int, np.ndarray]] = []
        self.clip_entries = 0
        self.apply_entries = 0
        self.last_clipped = 0
        self.reset()

    # -------------------------------------------------------------------- set-up
    def _body_of_frame(self, frame: str) -> int:
        m = self.model
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, frame)
        if bid >= 0:
            return int(bid)
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, frame)
        if sid >= 0:
            return int(m.site_bodyid[sid])
        raise ValueError(f"{self.name}: contact frame {frame!r} is neither an MJCF body nor a site")

    def reset(self, keyframe: str | None = "stand") -> None:
        """Reset to a keyframe (None: the model's qpos0), clear pushes and the clip counters."""
        if keyframe is None:
            mujoco.mj_resetData(self.model, self.data)
        else:
            mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(keyframe).id)
        self._pushes.clear()
        self.clip_entries = 0
        self.apply_entries = 0
        mujoco.mj_forward(self.model, self.data)

    # -------------------------------------------------------------------- state
    @property
    def time(self) -> float:
        return float(self.data.time)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q (nq), v (nv)) in our convention (see module docstring)."""
        d = self.data
        q = np.empty(self.nq)
        q[0:3] = d.qpos[0:3]
        q[3:6] = d.qpos[4:7]
        q[6] = d.qpos[3]
        q[7:] = d.qpos[self.qadr]
        R = quat_xyzw_to_R(q[3:7])
        v = np.empty(self.nv)
        v[0:3] = R.T @ d.qvel[0:3]
        v[3:6] = d.qvel[3:6]
        v[6:] = d.qvel[self.dadr]
        return q, v

    def set_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Inverse of state() (then mj_forward)."""
        d = self.data
        d.qpos[0:3] = q[0:3]
        d.qpos[3] = q[6]
        d.qpos[4:7] = q[3:6]
        d.qpos[self.qadr] = q[7:]
        R = quat_xyzw_to_R(np.asarray(q[3:7], float))
        d.qvel[0:3] = R @ v[0:3]
        d.qvel[3:6] = v[3:6]
        d.qvel[self.dadr] = v[6:]
        mujoco.mj_forward(self.model, self.data)

    def base_rotation(self) -> np.ndarray:
        return self.data.xmat[self.base_body].reshape(3, 3).copy()

    def base_rpy(self) -> np.ndarray:
        return rpy_from_R(self.base_rotation())

    def _has_ancestor_in(self, body: int, bodies: set) -> bool:
        b = int(self.model.body_parentid[body])
        while b > 0:
            if b in bodies:
                return True
            b = int(self.model.body_parentid[b])
        return False

    def _controlled(self, per_subtree: np.ndarray) -> np.ndarray:
        """The mass-weighted mean of a per-subtree quantity (subtree_com, subtree_linvel) over the
        controlled bodies: the base subtree's, minus the excluded subtrees' shares."""
        m = self.model.body_subtreemass
        total = m[self.base_body] * per_subtree[self.base_body]
        mass = float(m[self.base_body])
        for b in self.com_excluded_roots:
            total = total - m[b] * per_subtree[b]
            mass -= float(m[b])
        return np.array(total / mass)

    def com(self) -> np.ndarray:
        """The controlled CoM (3), world: the whole body's, or with a centroidal task that excludes
        subtrees (thesis (3.3): the quadruped bodies of towr_isir_arm) the CoM of the bodies it counts."""
        return self._controlled(self.data.subtree_com)

    def com_vel(self) -> np.ndarray:
        """The controlled CoM's velocity (3), world (linear momentum / mass of the bodies com() counts)."""
        # cvel of each body is [angular; linear] at subtree_com[0]; the linear momentum is
        # sum m_i (v_lin_i + w_i x (x_ci - c0)), which mj_subtreeVel gives as subtree_linvel.
        mujoco.mj_subtreeVel(self.model, self.data)
        return self._controlled(self.data.subtree_linvel)

    def body_velocity_world(self, body: str) -> np.ndarray:
        """[linear (3); angular (3)] of a body origin, world-aligned axes (mj_objectVelocity)."""
        res = np.zeros(6)
        # mjOBJ_XBODY: the body frame (mjOBJ_BODY would give the velocity at the body's CoM)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_XBODY,
                                 self.model.body(body).id, res, 0)
        return np.concatenate([res[3:6], res[0:3]])

    def body_position(self, body: str) -> np.ndarray:
        return self.data.xpos[self.model.body(body).id].copy()

    def contact_frame_positions(self) -> np.ndarray:
        """(n_contacts, 3) world positions of the contacts' frames (wheel centre / foot site)."""
        out = np.zeros((len(self.contacts), 3))
        for i, c in enumerate(self.contacts):
            sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, c.frame)
            out[i] = self.data.site_xpos[sid] if sid >= 0 else self.data.xpos[self.contact_body[i]]
        return out

    def contact_centres(self) -> np.ndarray:
        """(n_contacts, 3) wheel centres / foot sphere centres: the site contact_<name> of a model built
        from the URDF (the frame moved by the contact's offset), else the contact frame."""
        out = self.contact_frame_positions()
        for i, c in enumerate(self.contacts):
            sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"contact_{c.name}")
            if sid >= 0:
                out[i] = self.data.site_xpos[sid]
        return out

    def contact_points_z(self) -> np.ndarray:
        """Height of each contact's lowest point: wheel centre - r (wheel), sphere centre - r (foot)."""
        p = self.contact_centres()
        r = np.array([self.contact_radius(i) for i in range(len(self.contacts))])
        return p[:, 2] - r

    def contact_radius(self, i: int) -> float:
        """Contact i's radius: the wheel's, a point's foot sphere from robot.toml, else the MJCF sphere's."""
        c = self.contacts[i]
        if c.type == "wheel" or c.radius > 0:
            return c.radius
        return self._sphere_radius(i)

    def _sphere_radius(self, i: int) -> float:
        for g in self.contact_geoms[i]:
            if self.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
                return float(self.model.geom_size[g, 0])
        return 0.0

    def contact_forces(self) -> np.ndarray:
        """(n_contacts, 3) total force [N], world frame, that anything else exerts on each contact's geoms."""
        m, d = self.model, self.data
        out = np.zeros((len(self.contacts), 3))
        f6 = np.zeros(6)
        for k in range(d.ncon):
            con = d.contact[k]
            g1, g2 = int(con.geom1), int(con.geom2)
            i = self.geom_to_contact.get(g1, self.geom_to_contact.get(g2))
            if i is None:
                continue
            mujoco.mj_contactForce(m, d, k, f6)
            f = np.asarray(con.frame).reshape(3, 3).T @ f6[0:3]   # on geom2, the normal from geom1 to geom2
            out[i] += f if g2 in self.geom_to_contact else -f
        return out

    def contact_normal_forces(self) -> np.ndarray:
        """(n_contacts,) total normal force [N] between each contact's geoms and anything else."""
        m, d = self.model, self.data
        out = np.zeros(len(self.contacts))
        f6 = np.zeros(6)
        for k in range(d.ncon):
            con = d.contact[k]
            i = self.geom_to_contact.get(int(con.geom1), self.geom_to_contact.get(int(con.geom2)))
            if i is None:
                continue
            mujoco.mj_contactForce(m, d, k, f6)
            out[i] += f6[0]
        return out

    def geom_normal_force(self, geoms) -> float:
        """Total normal force [N] between a set of geoms (an end effector's) and anything else."""
        m, d = self.model, self.data
        geoms = set(geoms)
        tot = 0.0
        f6 = np.zeros(6)
        for k in range(d.ncon):
            con = d.contact[k]
            if (int(con.geom1) in geoms) != (int(con.geom2) in geoms):
                mujoco.mj_contactForce(m, d, k, f6)
                tot += f6[0]
        return tot

    def other_contact_force(self) -> float:
        """Total normal force on collision geoms that are NOT a declared contact (torso on floor)."""
        m, d = self.model, self.data
        tot = 0.0
        f6 = np.zeros(6)
        for k in range(d.ncon):
            con = d.contact[k]
            if int(con.geom1) in self.geom_to_contact or int(con.geom2) in self.geom_to_contact:
                continue
            mujoco.mj_contactForce(m, d, k, f6)
            tot += f6[0]
        return tot

    def wheel_angles(self) -> np.ndarray:
        """Angle of each wheel contact's wheel joint (contact order, wheel contacts only)."""
        return np.array([self.data.qpos[self.model.jnt_qposadr[self.model.joint(c.wheel_joint).id]]
                         for c in self.contacts if c.type == "wheel"])

    def wheel_rates(self) -> np.ndarray:
        """Rate of each wheel contact's wheel joint (contact order, wheel contacts only)."""
        return np.array([self.data.qvel[self.model.jnt_dofadr[self.model.joint(c.wheel_joint).id]]
                         for c in self.contacts if c.type == "wheel"])

    # -------------------------------------------------------------------- actuation
    def apply(self, tau: np.ndarray, joint_names: list[str]) -> np.ndarray:
        """Write joint torques to the motors of `joint_names` (clipped to ctrlrange); returns the
        applied (clipped) torques. Joints without a motor raise. Non-finite torques become 0."""
        tau = np.asarray(tau, dtype=float).reshape(-1)
        if tau.size != len(joint_names):
            raise ValueError(f"apply: {tau.size} torques for {len(joint_names)} joints")
        out = np.empty_like(tau)
        for k, (jn, t) in enumerate(zip(joint_names, tau)):
            a = self.actuator_of.get(jn)
            if a is None:
                raise ValueError(f"apply: joint {jn!r} has no motor")
            if not np.isfinite(t):
                t = 0.0
                self.clip_entries += 1
            c = min(max(t, self.ctrl_lo[a]), self.ctrl_hi[a])
            if c != t:
                self.clip_entries += 1
            self.data.ctrl[a] = c
            out[k] = c
        self.apply_entries += tau.size
        self.last_clipped = int(np.sum(out != tau))
        return out

    def push(self, force_world, duration: float = 0.2, body: str = "base_link",
             start: float | None = None, torque_world=None) -> None:
        """Apply a world-frame force (and optional torque) at the body's CoM via xfrc_applied from
        `start` (default: now) for `duration` seconds."""
        t0 = self.time if start is None else float(start)
        w = np.zeros(6)
        w[0:3] = force_world
        if torque_world is not None:
            w[3:6] = torque_world
        self._pushes.append((t0, t0 + float(duration), self.model.body(body).id, w))

    def _apply_pushes(self) -> None:
        self.data.xfrc_applied[:] = 0.0
        t = self.time
        for t0, t1, b, w in self._pushes:
            if t0 - 1e-12 <= t < t1 - 1e-12:
                self.data.xfrc_applied[b] += w

    def step(self, n: int = 1) -> None:
        """n physics steps (ctrl held), then mj_forward so every reading matches the new state."""
        for _ in range(n):
            self._apply_pushes()
            mujoco.mj_step(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
