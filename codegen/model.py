"""RobotModel: a URDF loaded into plain, frozen data (thesis §2.1.1, Fig. 2.3, Table 2.1).

A floating-base tree in topological order, the way Pinocchio loads the same URDF with a free-flyer root:

- body 0 is the floating base (the URDF root link), moved by the 6-DOF free-flyer joint ``root_joint``;
- bodies 1..N are the moving joints (revolute, continuous, prismatic) in depth-first pre-order, the
  children of a link visited in byte order of their joint names (urdfdom keeps joints in a sorted map);
- a fixed joint is merged into its parent body: the child's inertia is added to the parent's and its
  link and joint become frames of the parent body;
- every link and every joint is a named frame (body index + constant placement in the body frame).

Conventions (DESIGN.md §3): ``q = [p_b (3), quat (x, y, z, w), one value per 1-DOF joint]``,
``v = [v_b (3, base frame), ω_b (3, base frame), joint rates]`` so nq = nv + 1. A continuous joint takes
one angle in ``q`` (Pinocchio stores cos/sin; the cross-checks map it).

Placements are cleaned before any expression is built: rotation and translation entries within 1e-11
of 0 or ±1 (round-off such as cos of a 12-digit π/2) are snapped, which lets CasADi fold them
(DESIGN.md §8: −15 % time on HyQ). Inertias keep their exact values.
"""
from __future__ import annotations

import contextlib
import io
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from .errors import WbcgenError

MOVING_TYPES = ("revolute", "continuous", "prismatic")
SNAP_TOL = 1e-11

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


@dataclass(frozen=True)
class Placement:
    """A rigid transform parent_M_child: x_parent = R x_child + p."""

    R: Mat3
    p: Vec3

    @staticmethod
    def identity() -> "Placement":
        return Placement(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), (0.0, 0.0, 0.0))

    def compose(self, other: "Placement") -> "Placement":
        R1, R2 = np.array(self.R), np.array(other.R)
        return Placement(_mat3(R1 @ R2), _vec3(R1 @ np.array(other.p) + np.array(self.p)))


@dataclass(frozen=True)
class Inertia:
    """Rigid-body inertia in a body frame: mass, CoM ``com`` (3), rotational inertia about the CoM
    ``I_com`` (3×3) with axes of the body frame — the data of the spatial inertia (2.6)."""

    mass: float
    com: Vec3
    I_com: Mat3

    @staticmethod
    def zero() -> "Inertia":
        return Inertia(0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3)

    def transformed(self, X: Placement) -> "Inertia":
        """The same inertia expressed in the frame where ``X`` places this one (2.8)."""
        R = np.array(X.R)
        return Inertia(self.mass, tuple(float(x) for x in R @ np.array(self.com) + np.array(X.p)),
                       tuple(tuple(float(x) for x in row) for row in R @ np.array(self.I_com) @ R.T))

    def __add__(self, other: "Inertia") -> "Inertia":
        m = self.mass + other.mass
        if m <= 0.0:
            I0 = np.array(self.I_com) + np.array(other.I_com)
            return Inertia(0.0, (0.0, 0.0, 0.0), tuple(tuple(float(x) for x in row) for row in I0))
        c = (self.mass * np.array(self.com) + other.mass * np.array(other.com)) / m
        I = np.zeros((3, 3))
        for part in (self, other):
            d = np.array(part.com) - c
            I += np.array(part.I_com) + part.mass * (d @ d * np.eye(3) - np.outer(d, d))
        return Inertia(m, tuple(float(x) for x in c), tuple(tuple(float(x) for x in row) for row in I))


@dataclass(frozen=True)
class Body:
    """One moving body: the joint that moves it and everything rigidly attached (fixed joints merged).

    ``placement`` is parent-body frame → joint frame at q = 0; ``axis`` is the unit joint axis in the
    joint frame; ``idx_q``/``idx_v`` index the joint's coordinate in q and v.
    """

    name: str            # joint name ("root_joint" for the free-flyer)
    link: str            # URDF link that carries the joint frame
    jtype: str           # "free_flyer" | "revolute" | "continuous" | "prismatic"
    parent: int          # parent body index, -1 for the base
    placement: Placement
    axis: Vec3
    inertia: Inertia
    idx_q: int
    idx_v: int
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf


@dataclass(frozen=True)
class Frame:
    """A named frame rigidly attached to body ``body`` at ``placement`` (body frame → this frame)."""

    name: str
    kind: str            # "link" | "joint"
    body: int
    placement: Placement


@dataclass(frozen=True)
class RobotModel:
    name: str
    source: str          # path of the URDF it came from
    bodies: tuple[Body, ...]
    frames: tuple[Frame, ...]
    nq: int
    nv: int

    @property
    def joints(self) -> tuple[Body, ...]:
        """The 1-DOF joints in q/v order (every body but the base)."""
        return self.bodies[1:]

    @property
    def total_mass(self) -> float:
        return sum(b.inertia.mass for b in self.bodies)

    def frame(self, name: str) -> Frame:
        """The frame called ``name``; a link frame wins over a joint frame of the same name."""
        found = [f for f in self.frames if f.name == name]
        if not found:
            raise KeyError(name)
        return sorted(found, key=lambda f: f.kind != "link")[0]

    def subtree_of(self, i: int) -> tuple[int, ...]:
        """Bodies of the sub-tree rooted at body i, i included (the set c*(i) of Table 2.1)."""
        out = [i]
        for j in range(i + 1, len(self.bodies)):
            if self.bodies[j].parent in out:
                out.append(j)
        return tuple(out)


# ----------------------------------------------------------------------------------------------------
# Loading

def load_urdf(path: str | os.PathLike) -> RobotModel:
    """Load a URDF file into a RobotModel with a free-flyer root; raise WbcgenError on bad input."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise WbcgenError(path, "file", "no such file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise WbcgenError(path, "xml", f"not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise WbcgenError(path, f"<{root.tag}>", "the root element must be <robot>")
    _check_elements(path, root)
    try:
        import yourdfpy
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            urdf = yourdfpy.URDF.load(path, build_scene_graph=False, load_meshes=False,
                                      build_collision_scene_graph=False, load_collision_meshes=False)
    except WbcgenError:
        raise
    except Exception as exc:  # yourdfpy's own parse errors
        raise WbcgenError(path, "urdf", f"cannot be parsed ({type(exc).__name__}: {exc})") from None
    return _build(path, urdf.robot)


def _check_elements(path: str, root: ET.Element) -> None:
    """Checks yourdfpy lets through silently: names, joint types, numbers."""
    for tag in ("link", "joint"):
        seen = set()
        for el in root.findall(tag):
            name = el.get("name")
            if not name:
                raise WbcgenError(path, f"<{tag}>", "missing attribute 'name'")
            if name in seen:
                raise WbcgenError(path, f"{tag} '{name}'", f"duplicate {tag} name")
            seen.add(name)
    for el in root.findall("joint"):
        name, jtype = el.get("name"), el.get("type")
        if jtype not in MOVING_TYPES + ("fixed",):
            raise WbcgenError(path, f"joint '{name}'", f"unsupported joint type '{jtype}' "
                              "(expected revolute, continuous, prismatic or fixed)")
        for sub in ("parent", "child"):
            s = el.find(sub)
            if s is None or not s.get("link"):
                raise WbcgenError(path, f"joint '{name}'", f"missing <{sub} link=...>")
    for el in root.iter():
        for key, text in el.attrib.items():
            if key in ("xyz", "rpy", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
                       "lower", "upper", "effort", "velocity"):
                try:
                    vals = [float(t) for t in text.split()]
                except ValueError:
                    vals = None
                if vals is None or not vals or not all(math.isfinite(x) for x in vals):
                    owner = _owner(root, el)
                    raise WbcgenError(path, f"{owner}<{el.tag} {key}>", f"not a finite number: {text!r}")


def _owner(root: ET.Element, target: ET.Element) -> str:
    for tag in ("link", "joint"):
        for el in root.findall(tag):
            if any(x is target for x in el.iter()):
                return f"{tag} '{el.get('name')}' "
    return ""


def _build(path: str, robot) -> RobotModel:
    links = {l.name: l for l in robot.links}
    joints = {j.name: j for j in robot.joints}
    parent_joint: dict[str, object] = {}
    for j in robot.joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise WbcgenError(path, f"joint '{j.name}'", f"refers to unknown link '{end}'")
        if j.child in parent_joint:
            raise WbcgenError(path, f"link '{j.child}'", f"is the child of two joints "
                              f"('{parent_joint[j.child].name}' and '{j.name}'): closed loops are not supported")
        parent_joint[j.child] = j
    roots = [l.name for l in robot.links if l.name not in parent_joint]
    if not robot.links:
        raise WbcgenError(path, "robot", "no <link>")
    if not roots:
        raise WbcgenError(path, "robot", "every link has a parent joint: the joints form a cycle")
    if len(roots) > 1:
        raise WbcgenError(path, "robot", f"{len(roots)} root links ({', '.join(roots[:4])}): a URDF tree has one")
    children: dict[str, list] = {name: [] for name in links}
    for j in robot.joints:
        children[j.parent].append(j)
    for lst in children.values():
        lst.sort(key=lambda j: j.name.encode())

    inertias = {name: _link_inertia(path, l) for name, l in links.items()}
    bodies: list[dict] = []
    frames: list[Frame] = []
    visited: set[str] = set()

    base = dict(name="root_joint", link=roots[0], jtype="free_flyer", parent=-1,
                placement=Placement.identity(), axis=(0.0, 0.0, 0.0), inertia=Inertia.zero(),
                idx_q=0, idx_v=0, limits={})
    bodies.append(base)
    frames.append(Frame("root_joint", "joint", 0, Placement.identity()))

    def attach(link_name: str, body: int, X: Placement) -> None:
        """Put link ``link_name`` (at X in body frame) and its subtree onto the model."""
        if link_name in visited:
            raise WbcgenError(path, f"link '{link_name}'", "visited twice: the joints form a cycle")
        visited.add(link_name)
        frames.append(Frame(link_name, "link", body, X))
        bodies[body]["inertia"] = bodies[body]["inertia"] + inertias[link_name].transformed(X)
        for j in children[link_name]:
            Xj = X.compose(_origin(j.origin))
            if j.type == "fixed":
                frames.append(Frame(j.name, "joint", body, Xj))
                attach(j.child, body, Xj)
                continue
            axis = _unit_axis(path, j)
            idx = len(bodies) - 1
            lim = j.limit
            b = dict(name=j.name, link=j.child, jtype=j.type, parent=body, placement=Xj, axis=axis,
                     inertia=Inertia.zero(), idx_q=7 + idx, idx_v=6 + idx,
                     limits=_limits(path, j, lim))
            bodies.append(b)
            k = len(bodies) - 1
            frames.append(Frame(j.name, "joint", k, Placement.identity()))
            attach(j.child, k, Placement.identity())

    attach(roots[0], 0, Placement.identity())
    unreached = [n for n in links if n not in visited]
    if unreached:
        raise WbcgenError(path, f"link '{unreached[0]}'", "not reachable from the root: the joints form a cycle")

    frozen = tuple(Body(name=b["name"], link=b["link"], jtype=b["jtype"], parent=b["parent"],
                        placement=b["placement"], axis=b["axis"], inertia=_clean_inertia(b["inertia"]),
                        idx_q=b["idx_q"], idx_v=b["idx_v"], **b["limits"]) for b in bodies)
    n = len(frozen) - 1
    return RobotModel(name=robot.name or "robot", source=path, bodies=frozen, frames=tuple(frames),
                      nq=7 + n, nv=6 + n)


def _limits(path: str, j, lim) -> dict:
    out = {}
    if lim is None:
        return out
    for key in ("effort", "velocity"):
        val = getattr(lim, key, None)
        if val is not None:
            if val < 0:
                raise WbcgenError(path, f"joint '{j.name}' <limit {key}>", f"negative value {val}")
            out[key] = float(val)
    if j.type in ("revolute", "prismatic") and lim.lower is not None and lim.upper is not None:
        if lim.lower > lim.upper:
            raise WbcgenError(path, f"joint '{j.name}' <limit>", f"lower {lim.lower} > upper {lim.upper}")
        out["lower"], out["upper"] = float(lim.lower), float(lim.upper)
    return out


def _unit_axis(path: str, j) -> Vec3:
    axis = np.array([1.0, 0.0, 0.0] if j.axis is None else j.axis, dtype=float)
    norm = float(np.linalg.norm(axis))
    if not norm > 1e-12:
        raise WbcgenError(path, f"joint '{j.name}' <axis>", "zero axis")
    return _vec3(axis / norm)


def _origin(T) -> Placement:
    if T is None:
        return Placement.identity()
    T = np.asarray(T, dtype=float)
    return Placement(_mat3(T[:3, :3]), _vec3(T[:3, 3]))


def _link_inertia(path: str, link) -> Inertia:
    inertial = link.inertial
    if inertial is None:
        return Inertia.zero()
    m = float(inertial.mass or 0.0)
    if m < 0:
        raise WbcgenError(path, f"link '{link.name}' <mass>", f"negative mass {m}")
    I = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    eig = np.linalg.eigvalsh(I)
    scale = max(1.0, float(np.max(np.abs(eig))))
    if eig[0] < -1e-12 * scale:
        raise WbcgenError(path, f"link '{link.name}' <inertia>",
                          f"not positive definite (eigenvalues {', '.join(f'{e:.4g}' for e in eig)})")
    T = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    R = T[:3, :3]
    return Inertia(m, tuple(float(x) for x in T[:3, 3]), tuple(tuple(float(x) for x in row) for row in R @ I @ R.T))


def _clean_inertia(I: Inertia) -> Inertia:
    """Inertias keep their exact values (a tiny product of inertia is data, not round-off)."""
    return Inertia(float(I.mass), tuple(float(x) for x in I.com),
                   tuple(tuple(float(x) for x in row) for row in np.asarray(I.I_com)))


def _snap(x: float) -> float:
    for target in (0.0, 1.0, -1.0):
        if abs(x - target) < SNAP_TOL:
            return target
    return float(x)


def _vec3(a) -> Vec3:
    return tuple(_snap(float(x)) for x in np.asarray(a).reshape(3))  # type: ignore[return-value]


def _mat3(a) -> Mat3:
    a = np.asarray(a).reshape(3, 3)
    return tuple(tuple(_snap(float(x)) for x in row) for row in a)  # type: ignore[return-value]
