"""RobotModel: a URDF loaded into plain, frozen data (thesis §2.1.1, Fig. 2.3, Table 2.1).

A floating-base tree in topological order, the way Pinocchio loads the same URDF with a free-flyer root:

- body 0 is the floating base (the URDF root link), moved by the 6-DOF free-flyer joint ``root_joint``;
- bodies 1..N are the moving joints (revolute, continuous, prismatic) in depth-first pre-order, the
  children of a link visited in byte order of their joint names (urdfdom keeps joints in a sorted map);
- a fixed joint is merged into its parent body: the child's inertia is added to the parent's and its
  link and joint become frames of the parent body;
- every link and every joint is a named frame (body index + constant placement in the body frame).

Conventions (docs/design.md §3): ``q = [p_b (3), quat (x, y, z, w), one value per 1-DOF joint]``,
``v = [v_b (3, base frame), ω_b (3, base frame), joint rates]`` so nq = nv + 1. A continuous joint takes
one angle in ``q`` (Pinocchio stores cos/sin; the cross-checks map it).

Placements are cleaned before any expression is built: rotation and translation entries within 1e-11
of 0 or ±1 (round-off such as cos of a 12-digit π/2) are snapped, which lets CasADi fold them
(docs/design.md §8: −15 % time on HyQ). Inertias keep their exact values.
"""
from __future__ import annotations

import contextlib
import io
import math
import os
import re
import unicodedata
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
#
# Bounds on a robot description. Each is far beyond any robot (the heaviest machines that walk or roll
# under a controller weigh a few hundred tonnes, the longest arms reach tens of metres), yet small enough
# that no sum over the tree can overflow a double: MAX_LINKS links of MAX_MASS kg, each MAX_LENGTH
# further out, sum mass × distance² to at most 10^4 · 10^6 kg · (10^8 m)² = 10^26 kg m².

MAX_FILE_BYTES = 16 * 2**20   # a URDF with inline meshes stays far below; a bigger file is not a robot
MAX_DEPTH = 100               # element nesting (URDF needs 5; gazebo/ros2_control blocks a few more)
MAX_LINKS = 10_000            # the largest public robots have a few hundred; the kernels grow as links²
MAX_MASS = 1e6                # kg per link
MAX_LENGTH = 1e4              # m per joint or CoM offset coordinate
MAX_INERTIA = MAX_MASS * MAX_LENGTH ** 2   # kg m² per entry
MAX_ANGLE = 1e3               # rad per rpy angle; the angle's own rounding (1e-13 here) stays below the
                              # 1e-11 placement snap, so every sin/cos implementation gives the same R
TRIANGLE_RTOL = 1e-3          # principal moments rounded to 3-4 significant digits still pass
TRIANGLE_NEGLIGIBLE = 1e-4    # a violation this small next to the robot's largest moment is a placeholder
RESERVED_NAMES = ("root_joint", "universe")   # the free-flyer joint and Pinocchio's world frame
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
SCALAR_KEYS = ("value", *INERTIA_KEYS, "lower", "upper", "effort", "velocity", "multiplier", "offset")
SINGLE_CHILDREN = {
    "link": ("inertial",),
    "inertial": ("origin", "mass", "inertia"),
    "joint": ("origin", "parent", "child", "axis", "limit", "mimic", "dynamics", "calibration",
              "safety_controller"),
}
# Numbers as C++ reads them (urdfdom, Pinocchio): Python's float() would also take "1_000", "１" or
# "1\u00a00 0" split on a no-break space, which the other tools refuse or read differently.
DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
XML_SPACE = re.compile(r"[ \t\n\r]+")
XACRO_HINT = "unexpanded xacro: run xacro first (xacro robot.urdf.xacro > robot.urdf)"


def load_urdf(path: str | os.PathLike, couplings=()) -> RobotModel:
    """Load a URDF file into a RobotModel with a free-flyer root; raise WbcgenError on bad input.

    ``couplings`` (robot.toml ``[[couplings]]``: objects or dicts with joint, master, ratio) are the
    joint couplings the caller enforces; a ``<mimic>`` is accepted only when one of them says the same.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise WbcgenError(path, "file", "not a regular file" if os.path.exists(path) else "no such file")
    too_big = f"larger than {MAX_FILE_BYTES >> 20} MiB: not a robot description"
    try:
        if os.path.getsize(path) > MAX_FILE_BYTES:
            raise WbcgenError(path, "file", too_big)
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)   # a size of 0 can hide more (/proc, FUSE)
    except OSError as exc:
        raise WbcgenError(path, "file", f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_FILE_BYTES:
        raise WbcgenError(path, "file", too_big)
    _check_encoding(path, data)
    _prescan(path, data)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise WbcgenError(path, "xml", f"not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise WbcgenError(path, f"<{root.tag}>", "the root element must be <robot>")
    _check_elements(path, root, couplings)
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


def _check_encoding(path: str, data: bytes) -> None:
    """UTF-8 only: Pinocchio's parser (tinyxml2) reads every file as UTF-8, so any other encoding would
    give names and numbers different from ours, or no model at all."""
    for bom, name in ((b"\x00\x00\xfe\xff", "UTF-32"), (b"\xff\xfe\x00\x00", "UTF-32"),
                      (b"\xfe\xff", "UTF-16"), (b"\xff\xfe", "UTF-16")):
        if data.startswith(bom):
            raise WbcgenError(path, "file", f"{name} encoded: save it as UTF-8")
    if b"\x00" in data[:4096]:
        raise WbcgenError(path, "file", "contains NUL bytes (UTF-16/32 or binary): save it as UTF-8")
    body = data[3:] if data.startswith(b"\xef\xbb\xbf") else data
    try:
        body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise WbcgenError(path, "file", f"not UTF-8 (byte 0x{body[exc.start]:02x} at offset "
                          f"{exc.start + len(data) - len(body)}): save it as UTF-8") from None
    m = re.match(rb"\s*<\?xml[^>]*?encoding\s*=\s*[\"']([^\"']*)[\"']", body)
    if m and m.group(1).decode("ascii", "replace").lower() not in ("utf-8", "utf8", "us-ascii", "ascii"):
        raise WbcgenError(path, "<?xml encoding>", f"declares {m.group(1).decode('ascii', 'replace')!r}: "
                          "only UTF-8 is read the same by every tool; save it as UTF-8")


def _prescan(path: str, data: bytes) -> None:
    """One streaming pass before the tree is built: no DTD or entity is ever read (they could pull in
    other files or expand without bound), no unexpanded xacro, no absurd nesting."""
    from xml.parsers import expat

    parser = expat.ParserCreate()
    depth = 0

    def where() -> str:
        return f"line {parser.CurrentLineNumber}"

    def doctype(name, system_id, public_id, has_internal_subset):
        # reported before any declaration of the internal subset is parsed, so no entity is ever defined
        if system_id or public_id or has_internal_subset:
            raise WbcgenError(path, f"<!DOCTYPE {name}> ({where()})",
                              "DTDs and entities are not read: remove the DOCTYPE")

    def start(tag, attrs):
        nonlocal depth
        depth += 1
        if depth > MAX_DEPTH:
            raise WbcgenError(path, f"<{tag}> ({where()})", f"elements nested more than {MAX_DEPTH} deep")
        if tag.startswith("xacro:"):   # xacro's output keeps xmlns:xacro, but never an xacro element
            raise WbcgenError(path, f"<{tag}> ({where()})", XACRO_HINT)
        for key, val in attrs.items():
            if key.startswith("xacro:"):
                raise WbcgenError(path, f"<{tag} {key}> ({where()})", XACRO_HINT)
            if "${" in val or "$(" in val:
                raise WbcgenError(path, f"<{tag} {key}> ({where()})", f"{XACRO_HINT} (found {val!r})")

    def end(tag):
        nonlocal depth
        depth -= 1

    def text(chars):
        if "${" in chars or "$(" in chars:
            raise WbcgenError(path, f"text ({where()})", f"{XACRO_HINT} (found {chars.strip()[:60]!r})")

    parser.StartDoctypeDeclHandler = doctype
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.buffer_text = True
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise WbcgenError(path, "xml", f"not well-formed XML ({exc})") from None


def _check_name(path: str, tag: str, name: str | None) -> None:
    if not name:
        raise WbcgenError(path, f"<{tag}>", "missing attribute 'name'")
    # tab and newline are left to the C sanitizer (codegen.names); other controls and invisible
    # format characters (bidi overrides, zero-width spaces) make two different names look the same
    bad = [c for c in name if unicodedata.category(c) in ("Cc", "Cf") and c not in "\t\n\r"]
    if bad:
        raise WbcgenError(path, f"<{tag} name={name!r}>", f"control or invisible character {bad[0]!r} in the name")
    if name in RESERVED_NAMES:
        what = "the free-flyer joint" if name == "root_joint" else "Pinocchio's world frame"
        raise WbcgenError(path, f"{tag} '{name}'", f"the name is reserved for {what}: rename it")


def _check_elements(path: str, root: ET.Element, couplings=()) -> None:
    """Checks yourdfpy lets through silently: names, joint types, numbers, required and repeated elements."""
    n_links = len(root.findall("link"))
    if not n_links:
        raise WbcgenError(path, "robot", "no <link>")
    if n_links > MAX_LINKS:
        raise WbcgenError(path, "robot", f"{n_links} links: more than {MAX_LINKS}, not a robot the kernels can serve")
    for tag in ("link", "joint"):
        seen = set()
        for el in root.findall(tag):
            name = el.get("name")
            _check_name(path, tag, name)
            if name in seen:
                raise WbcgenError(path, f"{tag} '{name}'", f"duplicate {tag} name")
            seen.add(name)
    for el in root.iter():
        for key, text in el.attrib.items():
            if key in ("xyz", "rpy") or key in SCALAR_KEYS:
                tokens = XML_SPACE.split(text.strip(" \t\n\r"))
                vals = [float(t) for t in tokens] if all(DECIMAL.fullmatch(t) for t in tokens) else None
                if vals is None or not all(math.isfinite(x) for x in vals):
                    owner = _owner(root, el)
                    raise WbcgenError(path, f"{owner}<{el.tag} {key}>", f"not a finite number: {text!r}")
                want = 3 if key in ("xyz", "rpy") else 1
                if len(vals) != want:
                    owner = _owner(root, el)
                    raise WbcgenError(path, f"{owner}<{el.tag} {key}>",
                                      f"{len(vals)} numbers {text!r}, expected {want}")
    for el in root.findall("link") + root.findall("joint"):
        _check_single_children(path, el, f"{el.tag} '{el.get('name')}'")
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            _check_inertial(path, f"link '{link.get('name')}'", inertial)
    moving = {el.get("name") for el in root.findall("joint") if el.get("type") in MOVING_TYPES}
    for el in root.findall("joint"):
        name, jtype = el.get("name"), el.get("type")
        if jtype not in MOVING_TYPES + ("fixed",):
            raise WbcgenError(path, f"joint '{name}'", f"unsupported joint type '{jtype}' "
                              "(expected revolute, continuous, prismatic or fixed)")
        for sub in ("parent", "child"):
            s = el.find(sub)
            if s is None or not s.get("link"):
                raise WbcgenError(path, f"joint '{name}'", f"missing <{sub} link=...>")
        if el.find("parent").get("link") == el.find("child").get("link"):
            raise WbcgenError(path, f"joint '{name}'", f"parent and child are the same link "
                              f"'{el.find('child').get('link')}'")
        _check_limit(path, el)
        mimic = el.find("mimic")
        if mimic is not None and jtype != "fixed":   # a fixed joint has nothing to couple
            _check_mimic(path, el, mimic, moving, couplings)
    for parent, owner in [(j, f"joint '{j.get('name')}' ") for j in root.findall("joint")] + \
                         [(i, f"link '{l.get('name')}' ") for l in root.findall("link") for i in l.findall("inertial")]:
        origin = parent.find("origin")
        if origin is None:
            continue
        for key, bound, unit in (("xyz", MAX_LENGTH, "m"), ("rpy", MAX_ANGLE, "rad")):
            vals = [float(t) for t in origin.get(key, "0 0 0").split()]
            if max(abs(x) for x in vals) > bound:
                raise WbcgenError(path, f"{owner}<origin {key}>",
                                  f"{origin.get(key)!r} beyond ±{bound:g} {unit}: not a robot")
    _check_inertias(path, {link.get("name"): _inertia_matrix(link.find("inertial/inertia"))
                            for link in root.findall("link") if link.find("inertial/inertia") is not None})
    masses = [float(m.get("value")) for link in root.findall("link") for m in link.findall("inertial/mass")]
    if not sum(masses) > 0.0:   # the CoM and every mass-normalised quantity would divide by it
        raise WbcgenError(path, "robot", "total mass is 0: no link has an <inertial> with a positive <mass>")


def _check_single_children(path: str, el: ET.Element, where: str) -> None:
    for sub in SINGLE_CHILDREN.get(el.tag, ()):
        found = el.findall(sub)
        if len(found) > 1:
            raise WbcgenError(path, f"{where} <{sub}>", f"{len(found)} <{sub}> elements: only the first would be read")
        if found:
            _check_single_children(path, found[0], f"{where} <{sub}>")


def _check_inertial(path: str, owner: str, inertial: ET.Element) -> None:
    """URDF requires <mass value> and all six inertia entries (yourdfpy would read a missing mass as 0
    and a missing moment as 1; Pinocchio drops the whole inertial)."""
    mass = inertial.find("mass")
    if mass is None:
        raise WbcgenError(path, f"{owner} <inertial>", "no <mass value=...>")
    if mass.get("value") is None:
        hint = f" (write <mass value=\"{mass.text.strip()[:20]}\"/>)" if (mass.text or "").strip() else ""
        raise WbcgenError(path, f"{owner} <mass>", f"missing attribute 'value'{hint}")
    if float(mass.get("value")) < 0:
        raise WbcgenError(path, f"{owner} <mass>", f"negative mass {float(mass.get('value'))}")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise WbcgenError(path, f"{owner} <inertial>", "no <inertia ixx=... iyy=... izz=... ixy=... ixz=... iyz=...>")
    missing = [k for k in INERTIA_KEYS if inertia.get(k) is None]
    if missing:
        raise WbcgenError(path, f"{owner} <inertia>", f"missing attribute{'s' * (len(missing) > 1)} {', '.join(missing)}")
    for el, keys, bound, unit in ((mass, ("value",), MAX_MASS, "kg"), (inertia, INERTIA_KEYS, MAX_INERTIA, "kg m²")):
        for key in keys:
            if abs(float(el.get(key))) > bound:
                raise WbcgenError(path, f"{owner} <{el.tag} {key}>", f"{el.get(key)} beyond {bound:g} {unit}: not a robot")


def _check_limit(path: str, joint: ET.Element) -> None:
    """URDF requires <limit effort velocity> on revolute and prismatic joints; a missing lower or upper
    reads as 0 for Pinocchio (a locked joint) and as unbounded elsewhere, so both must be given."""
    name, jtype, lim = joint.get("name"), joint.get("type"), joint.find("limit")
    if jtype in ("revolute", "prismatic"):
        if lim is None:
            raise WbcgenError(path, f"joint '{name}'", f"a {jtype} joint needs <limit lower upper effort velocity> "
                              "(an unbounded rotation is type 'continuous')")
        missing = [k for k in ("lower", "upper") if lim.get(k) is None]
        if missing:
            raise WbcgenError(path, f"joint '{name}' <limit>", f"missing {' and '.join(missing)} (URDF reads it as 0, "
                              "a locked joint; an unbounded rotation is type 'continuous')")
    if lim is not None and jtype != "fixed":
        missing = [k for k in ("effort", "velocity") if lim.get(k) is None]
        if missing:
            raise WbcgenError(path, f"joint '{name}' <limit>", f"missing {' and '.join(missing)} (required by URDF)")


def _coupling_field(c, key: str):
    return c[key] if isinstance(c, dict) else getattr(c, key)


def _check_mimic(path: str, joint: ET.Element, mimic: ET.Element, moving: set, couplings) -> None:
    """A <mimic> joint would silently move on its own: accept it only when a declared coupling says the
    same, otherwise name the [[couplings]] entry to write."""
    name, master = joint.get("name"), mimic.get("joint")
    where = f"joint '{name}' <mimic>"
    if not master:
        raise WbcgenError(path, where, "missing attribute 'joint'")
    if master not in moving:
        raise WbcgenError(path, where, f"mimics '{master}', which is not a revolute, continuous or prismatic joint")
    ratio, offset = float(mimic.get("multiplier", "1")), float(mimic.get("offset", "0"))   # numbers checked
    if offset != 0.0:
        raise WbcgenError(path, where, f"offset {mimic.get('offset')} is not supported: a [[couplings]] entry of "
                          f"robot.toml is q[{name}] = ratio * q[{master}], without offset")
    for c in couplings:
        if (_coupling_field(c, "joint") == name and _coupling_field(c, "master") == master
                and math.isclose(float(_coupling_field(c, "ratio")), ratio, rel_tol=1e-12, abs_tol=0.0)):
            return
    raise WbcgenError(path, where, f"is not read, the joint would move on its own: declare the coupling in robot.toml, "
                      f"[[couplings]] with joint = \"{name}\", master = \"{master}\", ratio = {ratio!r}")


def _owner(root: ET.Element, target: ET.Element) -> str:
    for tag in ("link", "joint"):
        for el in root.findall(tag):
            if any(x is target for x in el.iter()):
                return f"{tag} '{el.get('name')}' "
    return ""


def _build(path: str, robot) -> RobotModel:
    links = {l.name: l for l in robot.links}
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

    # Depth-first pre-order with an explicit stack (a long chain must not hit Python's recursion
    # limit): a link puts itself on its body, then its child joints in order, each one's whole
    # subtree before the next sibling.
    stack: list[tuple] = [("link", roots[0], 0, Placement.identity())]
    while stack:
        kind, item, body, X = stack.pop()
        if kind == "link":
            if item in visited:
                raise WbcgenError(path, f"link '{item}'", "visited twice: the joints form a cycle")
            visited.add(item)
            frames.append(Frame(item, "link", body, X))
            bodies[body]["inertia"] = bodies[body]["inertia"] + inertias[item].transformed(X)
            stack.extend(("joint", j, body, X) for j in reversed(children[item]))
            continue
        j = item
        Xj = X.compose(_origin(j.origin))
        if j.type == "fixed":
            frames.append(Frame(j.name, "joint", body, Xj))
            stack.append(("link", j.child, body, Xj))
            continue
        axis = _unit_axis(path, j)
        idx = len(bodies) - 1
        bodies.append(dict(name=j.name, link=j.child, jtype=j.type, parent=body, placement=Xj, axis=axis,
                           inertia=Inertia.zero(), idx_q=7 + idx, idx_v=6 + idx,
                           limits=_limits(path, j, j.limit)))
        k = len(bodies) - 1
        frames.append(Frame(j.name, "joint", k, Placement.identity()))
        stack.append(("link", j.child, k, Placement.identity()))
    unreached = [n for n in links if n not in visited]
    if unreached:
        raise WbcgenError(path, f"link '{unreached[0]}'", "not reachable from the root: the joints form a cycle")
    for b in bodies:
        I = b["inertia"]
        if not all(math.isfinite(x) for x in (I.mass, *I.com, *np.ravel(I.I_com))):
            raise WbcgenError(path, f"link '{b['link']}'", "the merged inertia of its body is not finite")

    frozen = tuple(Body(name=b["name"], link=b["link"], jtype=b["jtype"], parent=b["parent"],
                        placement=b["placement"], axis=b["axis"], inertia=_clean_inertia(b["inertia"]),
                        idx_q=b["idx_q"], idx_v=b["idx_v"], **b["limits"]) for b in bodies)
    n = len(frozen) - 1
    return RobotModel(name=robot.name or "robot", source=path, bodies=frozen, frames=tuple(frames),
                      nq=7 + n, nv=6 + n)


def _inertia_matrix(el: ET.Element) -> np.ndarray:
    xx, xy, xz, yy, yz, zz = (float(el.get(k)) for k in INERTIA_KEYS)
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def _check_inertias(path: str, inertias: dict[str, np.ndarray]) -> None:
    """Rotational inertias are positive semi-definite, and their principal moments satisfy the triangle
    inequality a <= b + c (MuJoCo refuses a body that does not). Rounding (TRIANGLE_RTOL) and
    placeholders negligible next to the robot's largest moment (such as 1e-6 in every entry, common on
    sensor and dummy links) pass."""
    if not inertias:
        return
    eigs = {name: np.linalg.eigvalsh(I) for name, I in inertias.items()}
    for name, eig in eigs.items():
        scale = max(1.0, float(np.max(np.abs(eig))))
        if eig[0] < -1e-12 * scale:
            raise WbcgenError(path, f"link '{name}' <inertia>",
                              f"not positive definite (eigenvalues {', '.join(f'{e:.4g}' for e in eig)})")
    largest = max(float(e[2]) for e in eigs.values())
    for name, e in eigs.items():
        excess = float(e[2] - e[0] - e[1])
        if excess > TRIANGLE_RTOL * float(e[2]) and excess > TRIANGLE_NEGLIGIBLE * largest:
            raise WbcgenError(path, f"link '{name}' <inertia>",
                              f"principal moments {', '.join(f'{x:.4g}' for x in e)} violate the triangle inequality "
                              "(the largest exceeds the sum of the other two): not a rigid body")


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
    with np.errstate(over="ignore"):
        norm = float(np.linalg.norm(axis))
    if not norm > 1e-12:
        raise WbcgenError(path, f"joint '{j.name}' <axis>", "zero axis")
    if not math.isfinite(norm):   # its square overflows: dividing by it would give a zero axis
        raise WbcgenError(path, f"joint '{j.name}' <axis>", "components too large to normalise: give a unit vector")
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
    I = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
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
