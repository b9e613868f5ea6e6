"""A MuJoCo model (MJCF text) built from a URDF and its robot.toml, for robots whose robot.toml names no MJCF.

The tree is the controller's own: ``codegen.model.RobotModel`` (fixed joints merged, inertias summed),
so MuJoCo simulates exactly the rigid-body system the generated kernels model. MuJoCo's URDF importer
is not used (meshes may be missing or ``package://``); no mesh is ever loaded.

What the MJCF holds:

- body 0 (the URDF root link) with ``<freejoint name="root_joint"/>``; one MJCF body per moving joint,
  named after the URDF child link of that joint, nested as the tree, in Pinocchio's body order — so
  MuJoCo's dof order is Pinocchio's;
- each body's merged inertia (``<inertial pos mass fullinertia>``); a body whose merged mass is 0 (a
  massless link) gets ``TINY_MASS`` kg and ``TINY_INERTIA`` kg m² at its origin, and a body whose
  inertia has a principal moment below MuJoCo's 1e-15 (a point mass) gets ``TINY_INERTIA`` added on
  the diagonal, because MuJoCo refuses a moving body of zero mass or inertia ("mass and inertia of
  moving bodies must be larger than mjMINVAL");
- a site (group 3) per URDF link and joint frame that is not a body (name = frame name), and ``contact_<name>``
  sites and collision geoms for the spec's contacts; every other geom is visual only (group 1,
  contype = conaffinity = 0), so the spec alone decides what touches the floor;
- one motor per actuated joint (``ctrlrange`` = ±URDF effort), ``<equality joint>`` per coupling, and a
  keyframe ``stand`` at ``spec.q_stand`` with the lowest contact on z = 0.

Conventions (docs/design.md §3): MuJoCo's free-joint ``qpos`` is ``[p (world), quat (w, x, y, z)]`` and
its ``qvel`` is ``[ṗ (world, body origin), ω (body frame)]``; Pinocchio's is ``[p, quat (x, y, z, w)]``
and ``[Rᵀ ṗ, ω (body frame)]``. With S = blkdiag(R, I₃, I), v_mj = S v_pin and M_mj = S M_pin Sᵀ.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

TINY_MASS = 1e-6          # kg, for a body the URDF gives no mass (MuJoCo needs > mjMINVAL = 1e-15)
TINY_INERTIA = 1e-10      # kg m², each principal moment of such a body
MJMINVAL = 1e-15          # MuJoCo's smallest accepted mass and principal moment
DEFAULT_POINT_RADIUS = 0.01   # m, the sphere of a point contact of radius 0 when [leg_design] names none
WHEEL_HALF_LENGTH = 0.02  # m, half the width of a wheel contact's cylinder
DEFAULT_EFFORT = 100.0    # N m (or N), the motor range of a joint whose URDF effort is 0 or missing
FRICTION = "1 0.005 0.0001"   # sliding, torsional, rolling: the project's MJCF settings (towr_isir.xml)
GREY = "0.6 0.6 0.65 1"


def _num(x: float) -> str:
    """A float as text that reads back to the same double (repr is round-trip exact)."""
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def _nums(xs) -> str:
    return " ".join(_num(x) for x in xs)


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, stable for every R)."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R)
    if t > max(R[0, 0], R[1, 1], R[2, 2]):
        w = math.sqrt(1.0 + t) / 2.0
        q = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(max(0.0, 1.0 + R[i, i] - R[j, j] - R[k, k])) * 2.0
        q = np.zeros(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4.0
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    return q / np.linalg.norm(q)


def _set_pose(el: ET.Element, R, p) -> None:
    """pos / quat attributes of a placement (child → parent), left out when they are the identity."""
    R, p = np.asarray(R, dtype=float), np.asarray(p, dtype=float)
    if np.any(p != 0.0):
        el.set("pos", _nums(p))
    if np.any(R != np.eye(3)):
        el.set("quat", _nums(_quat_wxyz(R)))


def _rot(axis, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF rpy: R = Rz(y) Ry(p) Rx(r)."""
    return _rot((0, 0, 1), y) @ _rot((0, 1, 0), p) @ _rot((1, 0, 0), r)


def _load(spec, model):
    if model is None:
        from codegen.model import load_urdf
        model = load_urdf(spec.urdf, spec.couplings)
    return model


def _body_poses(model, q: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """World (R, p) of every body with the base at the origin, level, and joints at ``q`` (name → value,
    0 for unlisted): the forward kinematics of the RobotModel (parents come before children)."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for k, b in enumerate(model.bodies):
        if k == 0:
            out.append((np.eye(3), np.zeros(3)))
            continue
        Rp, pp = out[b.parent]
        R = Rp @ np.array(b.placement.R)
        p = Rp @ np.array(b.placement.p) + pp
        x = float(q.get(b.name, 0.0))
        if b.jtype == "prismatic":
            p = p + R @ (np.array(b.axis) * x)
        else:
            R = R @ _rot(b.axis, x)
        out.append((R, p))
    return out


def _contact_geom(spec, model, c) -> dict:
    """Body, centre and axis (in the body frame) and radius of a contact's collision geom. A point contact
    of radius 0 (the frame is the touching point, not a sphere centre) still needs a sphere: it takes
    [leg_design] foot_sphere_radius ("the MJCF foot sphere"), else DEFAULT_POINT_RADIUS."""
    f = model.frame(c.frame)
    Rf, pf = np.array(f.placement.R), np.array(f.placement.p)
    if c.type == "wheel":
        a = Rf @ (np.array(c.axis) / np.linalg.norm(c.axis))
        return dict(body=f.body, centre=pf, axis=a, radius=float(c.radius), type="wheel")
    r = float(c.radius) if c.radius > 0 else (spec.foot_sphere_radius or DEFAULT_POINT_RADIUS)
    return dict(body=f.body, centre=Rf @ np.array(c.offset) + pf, radius=r, type="point")


def stand_base_height(spec, model=None) -> float:
    """Base origin height (m) at which the lowest contact geom touches z = 0 at ``spec.q_stand`` with the
    base level at the origin: minus the lowest point over every contact's collision geom (a point
    contact's sphere: centre z − r; a wheel's cylinder of axis a and half-length h: centre z −
    r √(1 − a_z²) − h |a_z|)."""
    model = _load(spec, model)
    poses = _body_poses(model, spec.q_stand)
    lowest = math.inf
    for c in spec.contacts:
        g = _contact_geom(spec, model, c)
        R, p = poses[g["body"]]
        z = float((R @ g["centre"] + p)[2])
        if g["type"] == "wheel":
            az = float((R @ g["axis"])[2])
            z -= g["radius"] * math.sqrt(max(0.0, 1.0 - az * az)) + WHEEL_HALF_LENGTH * abs(az)
        else:
            z -= g["radius"]
        lowest = min(lowest, z)
    if not math.isfinite(lowest):
        raise ValueError(f"{spec.path}: no [[contacts]]: nothing to stand on")
    return -lowest


def _inertial(body) -> ET.Element:
    """The <inertial> of a body's merged inertia, with the MuJoCo-legal floor (module docstring)."""
    I = body.inertia
    m, c, Ic = float(I.mass), np.array(I.com, dtype=float), np.array(I.I_com, dtype=float)
    if not m > 0.0:
        m, c, Ic = TINY_MASS, np.zeros(3), TINY_INERTIA * np.eye(3)
    elif np.linalg.eigvalsh(Ic)[0] < MJMINVAL:
        Ic = Ic + TINY_INERTIA * np.eye(3)
    el = ET.Element("inertial", pos=_nums(c), mass=_num(m))
    el.set("fullinertia", _nums((Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2])))
    return el


def _base_box(spec, model):
    """(half sizes, R, p) in the base frame of the visual base box: the first <box> (collision, then
    visual) of a link on the base body, else a slab spanning the base's child joints."""
    on_base = {f.name: f for f in model.frames if f.kind == "link" and f.body == 0}
    try:
        root = ET.parse(spec.urdf).getroot()
    except (OSError, ET.ParseError):
        root = None
    for kind in ("collision", "visual"):
        for link in (root.findall("link") if root is not None else []):
            if link.get("name") not in on_base:
                continue
            for g in link.findall(kind):
                box = g.find("geometry/box")
                if box is None:
                    continue
                try:
                    size = np.array([float(x) for x in box.get("size", "").split()])
                    o = g.find("origin")
                    xyz = np.array([float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
                    rpy = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
                except ValueError:
                    continue
                if size.shape != (3,) or xyz.shape != (3,) or len(rpy) != 3 or not np.all(size > 0):
                    continue
                X = on_base[link.get("name")].placement
                RX = np.array(X.R)
                return size / 2, RX @ _rpy(*rpy), RX @ xyz + np.array(X.p)
    hips = np.array([b.placement.p for b in model.bodies[1:] if b.parent == 0] or [(0.1, 0.05, 0.0)])
    lo, hi = hips.min(axis=0), hips.max(axis=0)
    half = np.maximum((hi - lo) / 2, 0.02)
    half[2] = max(0.02, 0.25 * float(max(half[0], half[1])))
    return half, np.eye(3), (hi + lo) / 2


def mjcf_from_spec(spec, model=None, timestep=0.0005) -> str:
    """MJCF XML text for a codegen.spec.RobotSpec (spec.urdf is the URDF path; model: a
    codegen.model.RobotModel already loaded from it, else loaded with codegen.model.load_urdf(spec.urdf,
    spec.couplings)). The contents and the state conventions are in the module docstring; every name from
    the URDF or robot.toml goes into an attribute through ElementTree, which escapes it."""
    model = _load(spec, model)
    bodies = model.bodies
    link_of = [b.link for b in bodies]

    root = ET.Element("mujoco", model=spec.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    ET.SubElement(root, "option", timestep=_num(timestep), integrator="implicitfast", gravity="0 0 -9.81",
                  noslip_iterations="4", cone="elliptic")   # as robots/*/*.xml: no creep, Coulomb's circle
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", armature="0", damping="0", frictionloss="0")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", condim="3", friction=FRICTION)
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth="1280", offheight="720")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", name="grid", type="2d", builtin="checker", rgb1="0.2 0.3 0.4",
                  rgb2="0.3 0.4 0.5", width="512", height="512")
    ET.SubElement(asset, "material", name="grid", texture="grid", texrepeat="1 1", texuniform="true")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 4", dir="0 0 -1", directional="true")
    ET.SubElement(world, "geom", name="floor", type="plane", size="0 0 0.05", material="grid",
                  contype="1", conaffinity="1", condim="3", friction=FRICTION)

    # the robot's size at q = 0 sets the visual capsules' radius
    poses0 = _body_poses(model, {})
    pts = [p for _, p in poses0] + [poses0[f.body][0] @ np.array(f.placement.p) + poses0[f.body][1]
                                    for f in model.frames]
    extent = float(np.max(np.ptp(np.array(pts), axis=0))) if pts else 0.0
    radius = max(0.005, 0.02 * extent)

    els: list[ET.Element] = []
    for k, b in enumerate(bodies):
        if k == 0:
            el = ET.SubElement(world, "body", name=link_of[0])
            ET.SubElement(el, "freejoint", name="root_joint")
        else:
            el = ET.SubElement(els[b.parent], "body", name=link_of[k])
            _set_pose(el, b.placement.R, b.placement.p)
            j = ET.SubElement(el, "joint", name=b.name, type="slide" if b.jtype == "prismatic" else "hinge",
                              axis=_nums(b.axis))
            if b.jtype in ("revolute", "prismatic") and math.isfinite(b.lower) and math.isfinite(b.upper):
                j.set("range", _nums((b.lower, b.upper)))
        el.append(_inertial(b))
        els.append(el)

    contacts = [(c, _contact_geom(spec, model, c)) for c in spec.contacts]
    # visual: the base box, and per body a capsule to each child body origin and each contact on it
    half, Rb, pb = _base_box(spec, model)
    box = ET.SubElement(els[0], "geom", type="box", size=_nums(half), group="1", rgba=GREY)
    _set_pose(box, Rb, pb)
    for k in range(len(bodies)):
        ends = [np.array(b.placement.p) for b in bodies if b.parent == k and k > 0]
        ends += [g["centre"] for _, g in contacts if g["body"] == k and k > 0]
        if k > 0 and not ends:   # a leaf with nothing on it: towards its frames, else its CoM
            ends = [np.array(f.placement.p) for f in model.frames if f.body == k] + [np.array(bodies[k].inertia.com)]
        for e in ends:
            if np.linalg.norm(e) > 1e-6:
                ET.SubElement(els[k], "geom", type="capsule", size=_num(radius), fromto=_nums((0, 0, 0, *e)),
                              group="1", rgba=GREY)

    # contact geoms and sites, then one site per frame that is not a body
    site_names = set()
    for c, g in contacts:
        el = els[g["body"]]
        if g["type"] == "wheel":
            a, ctr = g["axis"], g["centre"]
            ET.SubElement(el, "geom", name=f"contact_{c.name}", type="cylinder", size=_num(g["radius"]),
                          fromto=_nums((*(ctr - WHEEL_HALF_LENGTH * a), *(ctr + WHEEL_HALF_LENGTH * a))),
                          contype="1", conaffinity="1", group="0", rgba="0.1 0.1 0.1 1")
        else:
            ET.SubElement(el, "geom", name=f"contact_{c.name}", type="sphere", size=_num(g["radius"]),
                          pos=_nums(g["centre"]), contype="1", conaffinity="1", group="0", rgba="0.1 0.1 0.1 1")
        ET.SubElement(el, "site", name=f"contact_{c.name}", pos=_nums(g["centre"]), group="3")
        site_names.add(f"contact_{c.name}")
    body_names = set(link_of)
    for f in sorted(model.frames, key=lambda f: f.kind != "link"):   # a link wins a name shared with a joint
        if f.name in site_names or (f.kind == "link" and f.name in body_names):
            continue
        site = ET.SubElement(els[f.body], "site", name=f.name, group="3")   # hidden in renders by default
        _set_pose(site, f.placement.R, f.placement.p)
        site_names.add(f.name)

    coupled = {c.joint for c in spec.couplings}
    actuator = ET.SubElement(root, "actuator")
    actuated = [b for b in bodies[1:] if b.name not in coupled]
    for b in actuated:
        effort = b.effort if math.isfinite(b.effort) and b.effort > 0 else None
        if effort is None:
            actuator.append(ET.Comment(" URDF effort is 0 or missing: motor range set to ±100 "))
        ET.SubElement(actuator, "motor", name=b.name, joint=b.name, gear="1", ctrllimited="true",
                      ctrlrange=_nums((-(effort or DEFAULT_EFFORT), effort or DEFAULT_EFFORT)))
    if spec.couplings:
        eq = ET.SubElement(root, "equality")
        for c in spec.couplings:   # q[joint] = ratio * q[master]
            ET.SubElement(eq, "joint", joint1=c.joint, joint2=c.master, polycoef=_nums((0, c.ratio, 0, 0, 0)))

    qpos = [0.0, 0.0, stand_base_height(spec, model), 1.0, 0.0, 0.0, 0.0]
    qpos += [float(spec.q_stand.get(b.name, 0.0)) for b in bodies[1:]]
    keyframe = ET.SubElement(root, "keyframe")
    key = ET.SubElement(keyframe, "key", name="stand", qpos=_nums(qpos), qvel=_nums([0.0] * model.nv))
    if actuated:
        key.set("ctrl", _nums([0.0] * len(actuated)))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")
