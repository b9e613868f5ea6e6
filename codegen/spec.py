"""robot.toml: what a URDF cannot say (frames to export, contacts, joint couplings, limits, nominal pose,
the controller). The schema is strict: every table and key is listed below, and anything else — an
unknown key, a wrong type, a number out of range, a name the URDF does not have, a structure the
generated C cannot run — is one line ``<file>: <table.key>: <problem>`` (a ``WbcgenError``)::

    [robot]          name (C identifier), urdf, mjcf, frames = [link or joint names]
    [[contacts]]     name, type = "wheel" | "point", frame; wheel: radius, wheel_joint, axis; point: radius, offset
    [[couplings]]    joint, master, ratio      # q[joint] = ratio * q[master] (QuadISIR's parallelogram)
    [limits]         friction, base_pos_min/max, base_rpy_min/max
    [nominal]        base_height, com_height, whole_body_com_height, step_period; [nominal.q_stand] joint = angle
    [manipulator]    joints, ee_frame, mount_link                    (documentation; names are checked)
    [leg_design]     lambda, K, foot_sphere_radius                   (documentation)
    [control]        period, regularization, damping, controller, internal_forces
    [[tasks]]        name, type = "centroidal" | "com" | "angular_momentum" | "wheels" | "frame" | "orientation"
                     | "swing" | "leg", level, weight; frame (frame); exclude (centroidal, com,
                     angular_momentum); contact (swing, leg: a [[contacts]] name)
    [gains], [gain_profiles.NAME]   the keys of GAIN_SIZES; a profile also: extends = "OTHER" (start from that
                     profile's gains and tasks instead of [gains] and [[tasks]]) and
                     [[gain_profiles.NAME.tasks]] (the keys of [[tasks]]: that profile's own task list, on
                     the kernels of [[tasks]]: the same frame tasks, the same J_G exclude set, leg tasks only
                     if [[tasks]] has one)

``load_spec`` checks everything that needs no URDF (the control sections too, when [[tasks]] is there);
``check_against_model`` checks the rest against the loaded URDF, and that every profile's own tasks run on
the kernels of [[tasks]], before any kernel is generated.
"""
from __future__ import annotations

import difflib
import math
import os
import re
import tomllib
from dataclasses import dataclass, field

import numpy as np

from . import abi
from .errors import WbcgenError
from .names import c_identifier

# The fixed sizes of the C runtime (codegen/abi.py); a larger robot cannot run there.
_LIMITS = abi.constant_values()
WBC_MAX_NV, WBC_MAX_NA, WBC_MAX_CONTACTS, WBC_MAX_TASKS, WBC_MAX_FRAMES = (
    _LIMITS[k] for k in ("WBC_MAX_NV", "WBC_MAX_NA", "WBC_MAX_CONTACTS", "WBC_MAX_TASKS", "WBC_MAX_FRAMES"))
MAX_BYTES = 1 << 20          # a robot.toml is a few kB; anything near this is not one
NAME = re.compile(r"[A-Za-z0-9_.\-]{1,64}")   # contact and task names: short, printable, no spaces

TOP_KEYS = ("robot", "contacts", "couplings", "limits", "nominal", "manipulator", "leg_design", "control",
            "tasks", "gains", "gain_profiles")
ROBOT_KEYS = ("name", "urdf", "mjcf", "frames")
CONTACT_KEYS = {"wheel": ("name", "type", "frame", "radius", "wheel_joint", "axis"),
                "point": ("name", "type", "frame", "radius", "offset")}
COUPLING_KEYS = ("joint", "master", "ratio")
LIMITS_KEYS = ("friction", "base_pos_min", "base_pos_max", "base_rpy_min", "base_rpy_max")
NOMINAL_KEYS = ("base_height", "com_height", "whole_body_com_height", "step_period", "q_stand")
MANIPULATOR_KEYS = ("joints", "ee_frame", "mount_link")
LEG_DESIGN_KEYS = ("lambda", "K", "foot_sphere_radius")
CONTROL_KEYS = ("period", "regularization", "damping", "controller", "internal_forces")
CONTROLLERS = abi.controllers()                          # wbc_controller
TASK_TYPES = abi.task_types()
TASK_KEYS = {"centroidal": ("name", "type", "level", "weight", "exclude"),
             "wheels": ("name", "type", "level", "weight"),
             "frame": ("name", "type", "level", "weight", "frame"),
             "orientation": ("name", "type", "level", "weight"),
             "swing": ("name", "type", "level", "weight", "contact"),
             "leg": ("name", "type", "level", "weight", "contact"),
             "com": ("name", "type", "level", "weight", "exclude"),
             "angular_momentum": ("name", "type", "level", "weight", "exclude")}
JG_TASKS = ("centroidal", "com", "angular_momentum")   # task types on the rows of J_G (3.2)-(3.3)
CONTACT_TASKS = ("swing", "leg")   # task types that act on one contact's leg (off while it is in stance)
GAIN_SIZES = abi.gain_sizes()     # the gains of wbc_config (codegen/abi.py), in config order
REQUIRED_GAINS = ("com_kp", "com_kd", "wheel_kp", "wheel_kd")   # the others default to zero
# gains named for what they act on: the frame tasks (3.6) and the wheel centres relative to the base (3.8)
RENAMED_GAINS = {"arm_kp": "frame_kp", "arm_kd": "frame_kd", "leg_kp": "wheel_rel_kp", "leg_kd": "wheel_rel_kd"}
MAX_GAIN = 1e9               # far above any torque-controlled robot; larger products overflow the tick
WEIGHT_RANGE = (1e-6, 1e6)   # weights are relative inside a level; further apart the lighter task is
                             # below the (relative) regularization
MAX_PROFILES = 64            # [gain_profiles.*]: one const wbc_config each in NAME_wbc_step.c
PERIOD_RANGE = (1e-6, 1.0)   # s; a shorter period underflows dt^2/2 in the constraint rows
DEFAULT_PERIOD = 0.002       # s, [control] period when not given: the thesis' 2 ms


@dataclass(frozen=True)
class Contact:
    name: str
    type: str
    frame: str
    radius: float = 0.0
    wheel_joint: str = ""
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)   # point: the sphere centre in ``frame`` (m)


@dataclass(frozen=True)
class Coupling:
    joint: str
    master: str
    ratio: float


@dataclass(frozen=True)
class RobotSpec:
    path: str
    name: str
    urdf: str                      # absolute path
    mjcf: str                      # absolute path or ""
    frames: tuple[str, ...]
    contacts: tuple[Contact, ...]
    couplings: tuple[Coupling, ...]
    raw: dict = field(default_factory=dict, compare=False)
    q_stand: dict = field(default_factory=dict, compare=False)   # [nominal.q_stand], joint -> angle
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    # Typed views of sections load_spec has checked, so no caller reads ``raw``.
    def _nominal(self, key: str) -> float | None:
        x = self.raw.get("nominal", {}).get(key)
        return None if x is None else float(x)

    @property
    def base_height(self) -> float | None:
        """[nominal] base_height (m): the base origin above flat ground at q_stand; when not given, the
        height that puts the lowest contact point on z = 0 (None without contacts)."""
        given = self._nominal("base_height")
        if given is not None or not self.contacts:
            return given
        if "stand" not in self._cache:
            from .default_control import stand
            self._cache["stand"] = stand(self.model(), self)
        return self._cache["stand"].base_height

    def model(self):
        """The URDF's RobotModel (loaded once per spec)."""
        if "model" not in self._cache:
            from .model import load_urdf
            self._cache["model"] = load_urdf(self.urdf, self.couplings)
        return self._cache["model"]

    @property
    def default_controller(self) -> bool:
        """No [[tasks]], but [[contacts]] and [nominal.q_stand]: the controller of codegen/default_control.py
        (with [[couplings]], in the minimal coordinates of codegen/mechanism.py)."""
        return not self.raw.get("tasks") and bool(self.contacts) and bool(self.q_stand)

    @property
    def com_height(self) -> float | None:
        """[nominal] com_height (m): the controlled CoM above flat ground at q_stand; None if not given."""
        return self._nominal("com_height")

    @property
    def whole_body_com_height(self) -> float | None:
        """[nominal] whole_body_com_height (m), for a robot whose controlled CoM excludes a subtree."""
        return self._nominal("whole_body_com_height")

    @property
    def step_period(self) -> float | None:
        """[nominal] step_period (s) of a legged gait; None if not given."""
        return self._nominal("step_period")

    @property
    def has_controller(self) -> bool:
        """robot.toml has [[tasks]] or gets the default controller: the control tick is generated."""
        return bool(self.raw.get("tasks")) or self.default_controller

    @property
    def control_period(self) -> float:
        """[control] period (s) as load_control reads it; the default for a robot without a controller."""
        return load_control(self).period if self.has_controller else DEFAULT_PERIOD

    @property
    def friction(self) -> float:
        """[limits] friction coefficient, with the controller's default when not given."""
        return _limits(self.path, self.raw)[0]

    @property
    def foot_sphere_radius(self) -> float | None:
        """[leg_design] foot_sphere_radius (m): the MJCF foot sphere; None if not given."""
        x = self.raw.get("leg_design", {}).get("foot_sphere_radius")
        return None if x is None else float(x)


# ---- small checkers: each raises the one-line error -------------------------------------------

def _show(x, limit: int = 40) -> str:
    """A name as it may appear in a message: plain when harmless, else a short repr."""
    s = str(x)
    if NAME.fullmatch(s) and len(s) <= limit:
        return s
    r = repr(s)
    return r if len(r) <= limit else r[:limit - 3] + "..."


def _q(x) -> str:
    s = _show(x)
    return s if s.startswith(("'", '"')) else f"'{s}'"


def _type_name(val) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "list",
            dict: "table"}.get(type(val), type(val).__name__)


def _a(val) -> str:
    t = _type_name(val)
    return ("an " if t[0] in "aeiou" else "a ") + t


def _keys(path, table: dict, where: str, allowed) -> None:
    """No key but the allowed ones (a typo is an error, not a silently ignored setting)."""
    for k in table:
        if k not in allowed:
            raise WbcgenError(path, f"{where}.{_show(k)}" if where else _show(k),
                              f"unknown key (known: {', '.join(allowed)})")


def _table(path, raw, key, required=False) -> dict:
    if key not in raw:
        if required:
            raise WbcgenError(path, key, f"missing table [{key}]")
        return {}
    t = raw[key]
    if not isinstance(t, dict):
        raise WbcgenError(path, key, f"must be a table [{key}], not {_a(t)}")
    return t


def _array(path, raw, key) -> list:
    t = raw.get(key, [])
    if not isinstance(t, list) or not all(isinstance(x, dict) for x in t):
        raise WbcgenError(path, key, f"must be an array of tables [[{key}]]")
    return t


def _get(path, table, dotted, types, default=None):
    key = dotted.rsplit(".", 1)[-1]
    if key not in table:
        if default is not None:
            return default
        raise WbcgenError(path, dotted, "missing")
    val = table[key]
    if not isinstance(val, types) or isinstance(val, bool):
        raise WbcgenError(path, dotted, f"has the wrong type ({_type_name(val)})")
    return val


def _name(path, table, dotted) -> str:
    """A non-empty string; what it names is checked against the URDF later."""
    s = _get(path, table, dotted, str)
    if not s:
        raise WbcgenError(path, dotted, "must not be empty")
    return s


def _names(path, table, dotted) -> tuple[str, ...]:
    key = dotted.rsplit(".", 1)[-1]
    val = table.get(key, [])
    if not isinstance(val, list) or not all(isinstance(x, str) and x for x in val):
        raise WbcgenError(path, dotted, "must be a list of names (non-empty strings)")
    if len(set(val)) != len(val):
        seen = set()
        twice = next(x for x in val if x in seen or seen.add(x))
        raise WbcgenError(path, dotted, f"{_q(twice)} is listed twice")
    return tuple(val)


def _number(path, dotted, x, gt=None, ge=None, le=None, what="") -> float:
    """A finite number (not a boolean) within the given bounds."""
    if not isinstance(x, (int, float)) or isinstance(x, bool):
        raise WbcgenError(path, dotted, f"has the wrong type ({_type_name(x)}): must be a number")
    x = _float(path, dotted, x)
    if not math.isfinite(x):
        raise WbcgenError(path, dotted, f"must be a finite number, not {x}")
    if gt is not None and not x > gt:
        raise WbcgenError(path, dotted, f"must be > {gt:g}{what}")
    if ge is not None and not x >= ge:
        raise WbcgenError(path, dotted, f"must be >= {ge:g}{what}")
    if le is not None and not x <= le:
        raise WbcgenError(path, dotted, f"must be <= {le:g}{what}")
    return x


def _float(path, dotted, x) -> float:
    try:
        return float(x)
    except OverflowError:       # TOML integers have no size limit here
        raise WbcgenError(path, dotted, "is out of range: an integer too large for a number") from None


def _vector(path, table, key, size, default=None, section="", finite=True):
    """``size`` numbers (a bare number when size is 1); NaN never, infinities only if not ``finite``."""
    where = f"{section}.{key}" if section else key
    val = table.get(key, default)
    if val is None:
        raise WbcgenError(path, where, "missing")
    vals = val if isinstance(val, list) else [val]
    if len(vals) != size or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
        raise WbcgenError(path, where, f"must be {size} number{'s' if size > 1 else ''}")
    out = tuple(_float(path, where, x) for x in vals)
    if any(x != x for x in out):
        raise WbcgenError(path, where, "must be a number, not NaN")
    if finite and not all(math.isfinite(x) for x in out):
        raise WbcgenError(path, where, "must be finite, not inf")
    return out


def _read(path: str) -> dict:
    try:
        if os.path.isdir(path):
            raise IsADirectoryError
        if os.path.exists(path) and not os.path.isfile(path):   # a FIFO or a device: never block on it
            raise WbcgenError(path, "file", "is not a regular file")
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise WbcgenError(path, "file", "no such file") from None
    except IsADirectoryError:
        raise WbcgenError(path, "file", "is a folder, not a robot.toml") from None
    except (OSError, ValueError) as exc:
        raise WbcgenError(path, "file", f"cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if len(data) > MAX_BYTES:
        raise WbcgenError(path, "file", f"larger than {MAX_BYTES} bytes: not a robot.toml")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise WbcgenError(path, "file", f"not UTF-8 text (byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise WbcgenError(path, "toml", f"not valid TOML ({exc})") from None
    except RecursionError:
        raise WbcgenError(path, "toml", "nested too deeply") from None


def _file(path, here, robot, key) -> str:
    rel = _name(path, robot, f"robot.{key}")
    full = os.path.join(here, rel)
    if not os.path.isfile(full):
        problem = ("is a folder, not a file" if os.path.isdir(full) else "is not a regular file"
                   if os.path.exists(full) else "does not exist (relative to the robot.toml's folder)")
        raise WbcgenError(path, f"robot.{key}", f"{_q(rel)} {problem}")
    return full


# ---- load_spec -------------------------------------------------------------------------------

def load_spec(path: str | os.PathLike) -> RobotSpec:
    path = os.fspath(path)
    raw = _read(path)
    _keys(path, raw, "", TOP_KEYS)
    here = os.path.dirname(os.path.abspath(path))
    robot = _table(path, raw, "robot", required=True)
    _keys(path, robot, "robot", ROBOT_KEYS)
    name = _get(path, robot, "robot.name", str)
    if c_identifier(name) != name:
        raise WbcgenError(path, "robot.name", f"{_q(name)} is not a C identifier (letters, digits, single "
                          f"underscores, a letter first, at most 48 characters), e.g. "
                          f"'{c_identifier(name, 'robot')}'")
    urdf = _file(path, here, robot, "urdf")
    mjcf = _get(path, robot, "robot.mjcf", str, default="")    # the harness' model; codegen never opens it
    mjcf = os.path.join(here, mjcf) if mjcf else ""
    frames = _names(path, robot, "robot.frames")

    contacts = []
    seen: dict[str, dict[str, int]] = {"name": {}, "frame": {}, "wheel_joint": {}}   # first index of each
    for k, c in enumerate(_array(path, raw, "contacts")):
        where = f"contacts[{k}]"
        ctype = _get(path, c, f"{where}.type", str)
        if ctype not in CONTACT_KEYS:
            raise WbcgenError(path, f"{where}.type", f"{_q(ctype)} is not 'wheel' or 'point'")
        _keys(path, c, where, CONTACT_KEYS[ctype])
        kw = dict(name=_get(path, c, f"{where}.name", str), type=ctype, frame=_name(path, c, f"{where}.frame"))
        if not NAME.fullmatch(kw["name"]):
            raise WbcgenError(path, f"{where}.name", "a name is 1-64 letters, digits, '_', '.' or '-'")
        if kw["name"] in seen["name"]:
            raise WbcgenError(path, f"{where}.name",
                              f"{_q(kw['name'])} is also the name of contacts[{seen['name'][kw['name']]}]")
        if kw["frame"] in seen["frame"]:
            raise WbcgenError(path, f"{where}.frame", f"{_q(kw['frame'])} is also the frame of "
                              f"contacts[{seen['frame'][kw['frame']]}] (two contacts at one point make "
                              "J_c M^-1 J_c' singular)")
        seen["name"][kw["name"]], seen["frame"][kw["frame"]] = k, k
        if ctype == "wheel":
            kw["radius"] = _number(path, f"{where}.radius", _get(path, c, f"{where}.radius", (int, float)),
                                   gt=0, le=10.0, what=" m")
            kw["wheel_joint"] = _name(path, c, f"{where}.wheel_joint")
            if kw["wheel_joint"] in seen["wheel_joint"]:
                raise WbcgenError(path, f"{where}.wheel_joint", f"{_q(kw['wheel_joint'])} is also the wheel "
                                  f"joint of contacts[{seen['wheel_joint'][kw['wheel_joint']]}]")
            seen["wheel_joint"][kw["wheel_joint"]] = k
            axis = _vector(path, c, "axis", 3, [0.0, 1.0, 0.0], where)
            norm = float(np.linalg.norm(axis)) if max(abs(x) for x in axis) <= 1e6 else math.inf
            if not 1e-6 <= norm <= 1e6:
                raise WbcgenError(path, f"{where}.axis", f"must be a direction: its length {norm:g} is not "
                                  "between 1e-06 and 1e+06")
            kw["axis"] = axis
        else:   # point: a sphere of radius (default 0) centred at offset in the frame
            kw["radius"] = _number(path, f"{where}.radius", c.get("radius", 0.0), ge=0, le=10.0, what=" m")
            offset = _vector(path, c, "offset", 3, [0.0, 0.0, 0.0], where)
            if max(abs(x) for x in offset) > 10.0:
                raise WbcgenError(path, f"{where}.offset", "must be within 10 m of the frame")
            kw["offset"] = offset
        contacts.append(Contact(**kw))

    couplings = []
    for k, c in enumerate(_array(path, raw, "couplings")):
        where = f"couplings[{k}]"
        _keys(path, c, where, COUPLING_KEYS)
        joint, master = _name(path, c, f"{where}.joint"), _name(path, c, f"{where}.master")
        ratio = _number(path, f"{where}.ratio", _get(path, c, f"{where}.ratio", (int, float)), le=1e3)
        if not 1e-3 <= abs(ratio):
            raise WbcgenError(path, f"{where}.ratio", "must not be (close to) 0: |ratio| >= 0.001")
        if joint == master:
            raise WbcgenError(path, f"{where}.master", f"{_q(joint)} cannot be its own master")
        couplings.append(Coupling(joint, master, ratio))
    by_joint: dict[str, int] = {}
    for k, c in enumerate(couplings):
        if c.joint in by_joint:
            raise WbcgenError(path, f"couplings[{k}].joint", f"{_q(c.joint)} is coupled twice "
                              f"(also by couplings[{by_joint[c.joint]}])")
        by_joint[c.joint] = k
    for k, c in enumerate(couplings):
        if c.master in by_joint:
            raise WbcgenError(path, f"couplings[{k}].master", f"{_q(c.master)} is itself coupled by "
                              f"couplings[{by_joint[c.master]}]: chained couplings are not supported, name its master")
    coupled = {c.joint for c in couplings}
    for k, c in enumerate(contacts):
        if c.type == "wheel" and c.wheel_joint in coupled:
            raise WbcgenError(path, f"contacts[{k}].wheel_joint", f"{_q(c.wheel_joint)} is coupled (not "
                              "actuated): a wheel joint is driven")

    _limits(path, raw)
    q_stand = _nominal(path, raw)
    manipulator = _table(path, raw, "manipulator")
    _keys(path, manipulator, "manipulator", MANIPULATOR_KEYS)
    _names(path, manipulator, "manipulator.joints")
    for key in ("ee_frame", "mount_link"):
        if key in manipulator:
            _name(path, manipulator, f"manipulator.{key}")
    leg = _table(path, raw, "leg_design")
    _keys(path, leg, "leg_design", LEG_DESIGN_KEYS)
    if "lambda" in leg:
        _vector(path, leg, "lambda", 3, section="leg_design")
    if "K" in leg:
        _number(path, "leg_design.K", leg["K"])
    if "foot_sphere_radius" in leg:
        _number(path, "leg_design.foot_sphere_radius", leg["foot_sphere_radius"], ge=0, le=10.0, what=" m")

    spec = RobotSpec(path=path, name=name, urdf=urdf, mjcf=mjcf, frames=frames, contacts=tuple(contacts),
                     couplings=tuple(couplings), raw=raw, q_stand=q_stand)
    if "tasks" in raw:
        load_control(spec)
    elif not spec.default_controller:
        for key in ("control", "gains", "gain_profiles"):
            if key in raw:
                raise WbcgenError(path, "tasks", f"missing: [{key}] is given but no [[tasks]], so no "
                                  "controller would be generated")
    return spec


def _limits(path, raw):
    """[limits]: friction and the base pose box {"pos": (min, max), "rpy": (min, max)}; infinite bounds
    are allowed (they are the defaults), an empty box is not."""
    limits = _table(path, raw, "limits")
    _keys(path, limits, "limits", LIMITS_KEYS)
    friction = _number(path, "limits.friction", limits.get("friction", 0.7), gt=0, le=1e6)
    inf = float("inf")
    bounds = {}
    for part in ("pos", "rpy"):
        lo = _vector(path, limits, f"base_{part}_min", 3, [-inf] * 3, "limits", finite=False)
        hi = _vector(path, limits, f"base_{part}_max", 3, [inf] * 3, "limits", finite=False)
        for i in range(3):
            if not lo[i] < hi[i]:
                raise WbcgenError(path, f"limits.base_{part}_min", f"component {i} ({lo[i]:g}) is not below "
                                  f"limits.base_{part}_max's ({hi[i]:g})")
        bounds[part] = (lo, hi)
    return friction, bounds


def _nominal(path, raw) -> dict:
    nominal = _table(path, raw, "nominal")
    _keys(path, nominal, "nominal", NOMINAL_KEYS)
    for key in ("base_height", "com_height", "whole_body_com_height", "step_period"):
        if key in nominal:
            _number(path, f"nominal.{key}", nominal[key], gt=0, le=100.0)
    q_stand = nominal.get("q_stand", {})
    if not isinstance(q_stand, dict):
        raise WbcgenError(path, "nominal.q_stand", f"must be a table of joint = angle, not {_a(q_stand)}")
    return {j: _number(path, f"nominal.q_stand.{_show(j)}", x, ge=-1e3, le=1e3) for j, x in q_stand.items()}


# ---- checks against the URDF -----------------------------------------------------------------

def check_against_model(spec: RobotSpec, model) -> None:
    """Every name the spec gives exists in the URDF, and the structure fits the model and the C runtime
    (called before any kernel is generated)."""
    path = spec.path
    urdf = os.path.basename(spec.urdf)
    frame_names = {f.name for f in model.frames}
    bodies = {b.name: (k, b) for k, b in enumerate(model.bodies) if k > 0}

    def frame(where, f):
        if f not in frame_names:
            raise WbcgenError(path, where, f"no frame {_q(f)} in {urdf}")
        return model.frame(f)

    def joint(where, j):
        if j not in bodies:
            raise WbcgenError(path, where, f"no moving joint {_q(j)} in {urdf}")
        return bodies[j]

    for f in spec.frames:
        frame("robot.frames", f)
    for k, c in enumerate(spec.contacts):
        fr = frame(f"contacts[{k}].frame", c.frame)
        if c.type == "wheel":
            _check_wheel(spec, model, k, c, fr, joint(f"contacts[{k}].wheel_joint", c.wheel_joint))
    for k, c in enumerate(spec.couplings):
        for key in ("joint", "master"):
            joint(f"couplings[{k}].{key}", getattr(c, key))
    manipulator = spec.raw.get("manipulator", {})
    for j in manipulator.get("joints", []):
        joint("manipulator.joints", j)
    for key in ("ee_frame", "mount_link"):
        if key in manipulator:
            frame(f"manipulator.{key}", manipulator[key])

    q = {}
    for j, x in spec.q_stand.items():
        _, b = joint(f"nominal.q_stand.{_show(j)}", j)
        if b.jtype != "continuous" and not b.lower - 1e-9 <= x <= b.upper + 1e-9:
            raise WbcgenError(path, f"nominal.q_stand.{_show(j)}",
                              f"{x:g} is outside the joint's URDF limits [{b.lower:g}, {b.upper:g}]")
        q[j] = x
    for k, c in enumerate(spec.couplings):
        qj, qm = q.get(c.joint, 0.0), q.get(c.master, 0.0)
        if abs(qj - c.ratio * qm) > 1e-6 * max(1.0, abs(qj)):
            raise WbcgenError(path, f"nominal.q_stand.{_show(c.joint)}",
                              f"{qj:g} breaks couplings[{k}]: ratio * {_show(c.master)} = {c.ratio * qm:g}")

    if not spec.has_controller:
        return
    control = load_control(spec, model)
    na = len(model.joints) - len({c.joint for c in spec.couplings})
    nv = model.nv - len(spec.couplings)        # the controller's minimal coordinates (codegen/mechanism.py)
    if nv > WBC_MAX_NV:
        raise WbcgenError(path, "tasks", f"the URDF has nv = {nv} > WBC_MAX_NV = {WBC_MAX_NV} (without the "
                          "coupled joints): the C control tick cannot run it")
    if not 1 <= na <= WBC_MAX_NA:      # na < 1: no moving joint (a master is never coupled itself)
        raise WbcgenError(path, "tasks", f"{na} actuated joints: the C control tick needs 1..{WBC_MAX_NA}")
    if not 3 * len(spec.contacts) < nv:
        raise WbcgenError(path, "contacts", f"{len(spec.contacts)} contacts give {3 * len(spec.contacts)} "
                          f"constraint rows, not fewer than nv = {nv}: the robot could not move")
    if spec.couplings and any(c.type == "wheel" for c in spec.contacts):
        raise WbcgenError(path, "couplings", "joint couplings with wheel contacts are not supported: the wheel "
                          "motion generators of thesis ch. 4 run on the tree's coordinates")
    dropped = set()
    for k, t in enumerate(control.tasks):
        if t.type == "frame":
            frame(f"tasks[{k}].frame", t.frame)
        for j in t.exclude:
            dropped.update(model.subtree_of(joint(f"tasks[{k}].exclude", j)[0]))
    kept = sum(b.inertia.mass for i, b in enumerate(model.bodies) if i not in dropped)
    if not kept > 0:     # J_G divides by the mass of the bodies the centroidal task counts
        k = next((k for k, t in enumerate(control.tasks) if t.exclude), None)
        raise WbcgenError(path, f"tasks[{k}].exclude" if k is not None else "tasks",
                          "no mass is left for the centroidal quantities (the bodies counted are massless)")
    profiles_raw = spec.raw.get("gain_profiles", {})
    for pname, own in control.profile_tasks:
        if "tasks" in profiles_raw.get(pname, {}):      # its own list (an inherited one is checked where given)
            _check_on_kernels(path, own, control.tasks, f"gain_profiles.{pname}.tasks")


def _check_wheel(spec, model, k, c, fr, wheel) -> None:
    """The wheel joint spins the wheel: it is revolute or continuous, it moves the contact frame directly
    (the frame is on its body, nothing moves in between), its axis is the wheel axis and the frame (the
    wheel centre) is on it."""
    path, where = spec.path, f"contacts[{k}]"
    idx, b = wheel
    if b.jtype not in ("revolute", "continuous"):
        raise WbcgenError(path, f"{where}.wheel_joint", f"{_q(b.name)} is {b.jtype}: a wheel joint is "
                          "revolute or continuous")
    if fr.body != idx:
        chain, i = [], fr.body
        while i > 0:
            chain.append(model.bodies[i].name)
            i = model.bodies[i].parent
        problem = (f"{_q(b.name)} moves {_q(c.frame)} through {_q(chain[0])}: the wheel joint is the last joint "
                   f"before the wheel frame" if b.name in chain else
                   f"{_q(b.name)} does not move {_q(c.frame)} (not on its chain to the base)")
        raise WbcgenError(path, f"{where}.wheel_joint", problem)
    R, p = np.array(fr.placement.R), np.array(fr.placement.p)
    a = np.array(b.axis) / np.linalg.norm(b.axis)           # joint axis in the body (= joint) frame
    axis = R @ (np.array(c.axis) / np.linalg.norm(c.axis))  # the spec's wheel axis, same frame
    if abs(float(a @ axis)) < 1.0 - 1e-6:
        raise WbcgenError(path, f"{where}.axis", f"is not the axis of {_q(b.name)}, which is "
                          f"{np.round(R.T @ a, 6).tolist()} in {_q(c.frame)}")
    off = p - (p @ a) * a
    if np.linalg.norm(off) > 1e-6:
        raise WbcgenError(path, f"{where}.frame", f"{_q(c.frame)} is {np.linalg.norm(off):.3g} m off the axis "
                          f"of {_q(b.name)}: the wheel frame is the wheel centre")


# ---- control section: tasks, gains, limits, period ---------------------------------------------

@dataclass(frozen=True)
class TaskSpec:
    name: str
    type: str            # "centroidal" | "wheels" | "frame" | "orientation" | "swing" | "com" | "leg"
                         # | "angular_momentum"
    level: int           # 1 = highest priority
    weight: float = 1.0
    frame: str = ""      # "frame" tasks
    exclude: tuple[str, ...] = ()   # JG_TASKS: joints whose subtrees are not counted (3.3)
    contact: str = ""    # "swing", "leg": the name of the contact whose point (leg CoM) it moves


@dataclass(frozen=True)
class ControlSpec:
    period: float
    regularization: float
    damping: float
    controller: str
    friction: float
    tasks: tuple[TaskSpec, ...]
    gains: dict
    base_pos_min: tuple[float, ...]
    base_pos_max: tuple[float, ...]
    base_rpy_min: tuple[float, ...]
    base_rpy_max: tuple[float, ...]
    profiles: tuple = ()   # ((name, gains), ...): [gain_profiles.NAME] tables, each [gains] (or the gains of
                           # the profile it extends) overridden
    internal_forces: bool = False   # the QP levels also choose the internal contact forces (wbc_hqp.c)
    profile_tasks: tuple = ()   # ((name, tasks or None), ...): a profile's own (or inherited) task list;
                                # None: it runs [[tasks]]

    def gains_of(self, profile: str | None) -> dict:
        """The gains of a profile (None or "default": [gains])."""
        if profile in (None, "default"):
            return self.gains
        for name, g in self.profiles:
            if name == profile:
                return g
        known = ", ".join(["default"] + [n for n, _ in self.profiles])
        raise KeyError(f"unknown gain profile {profile!r} (known: {known})")

    def tasks_of(self, profile: str | None) -> tuple[TaskSpec, ...]:
        """The tasks of a profile (None or "default": [[tasks]]): its [[gain_profiles.NAME.tasks]], those
        of the profile it extends, or [[tasks]]."""
        if profile in (None, "default"):
            return self.tasks
        self.gains_of(profile)      # an unknown profile is a KeyError
        own = dict(self.profile_tasks).get(profile)
        return self.tasks if own is None else own

    def levels(self) -> list[list[TaskSpec]]:
        """Tasks grouped by level, levels in priority order, tasks in file order inside a level."""
        return [[t for t in self.tasks if t.level == lv] for lv in sorted({t.level for t in self.tasks})]


def kernel_exclude(tasks) -> list[str]:
    """The joints whose subtrees the kernel's J_G leaves out (M_quad of (3.3)): those the JG_TASKS of
    ``tasks`` exclude, in file order, each once."""
    out: list[str] = []
    for t in tasks:
        if t.type in JG_TASKS:
            out += [j for j in t.exclude if j not in out]
    return out


def _task(path, t, k, names: dict, prefix: str = "tasks") -> TaskSpec:
    where = f"{prefix}[{k}]"
    ttype = _get(path, t, f"{where}.type", str)
    if ttype not in TASK_TYPES:
        raise WbcgenError(path, f"{where}.type", f"{_q(ttype)} is not one of {', '.join(TASK_TYPES)}")
    _keys(path, t, where, TASK_KEYS[ttype])
    name = _get(path, t, f"{where}.name", str)
    if not NAME.fullmatch(name):
        raise WbcgenError(path, f"{where}.name", "a name is 1-64 letters, digits, '_', '.' or '-'")
    if name in names:
        raise WbcgenError(path, f"{where}.name", f"{_q(name)} is also the name of {prefix}[{names[name]}]")
    names[name] = k
    level = _get(path, t, f"{where}.level", int)
    if not 1 <= level <= WBC_MAX_TASKS:
        raise WbcgenError(path, f"{where}.level", f"must be >= 1 and <= {WBC_MAX_TASKS} (WBC_MAX_TASKS: "
                          "no more levels than tasks)")
    weight = _number(path, f"{where}.weight", t.get("weight", 1.0), gt=0)
    if not WEIGHT_RANGE[0] <= weight <= WEIGHT_RANGE[1]:
        raise WbcgenError(path, f"{where}.weight", f"must be between {WEIGHT_RANGE[0]:g} and "
                          f"{WEIGHT_RANGE[1]:g} (weights are relative inside a level)")
    frame = _name(path, t, f"{where}.frame") if ttype == "frame" else ""
    contact = _name(path, t, f"{where}.contact") if ttype in CONTACT_TASKS else ""
    exclude = _names(path, t, f"{where}.exclude")
    return TaskSpec(name, ttype, level, weight, frame, exclude, contact)


def _task_list(path, spec, items, prefix) -> tuple[TaskSpec, ...]:
    """The tasks of a [[tasks]]-like array (``prefix``: its name in messages), each checked."""
    names: dict[str, int] = {}
    return tuple(_task(path, t, k, names, prefix) for k, t in enumerate(items))


def _check_tasks(path, spec, tasks, prefix) -> None:
    """What a task list needs of the C runtime and the contacts (``prefix``: its name in messages)."""
    if not tasks:
        raise WbcgenError(path, prefix, f"no [[{prefix}]]: the controller needs at least one")
    if len(tasks) > WBC_MAX_TASKS:
        raise WbcgenError(path, prefix, f"{len(tasks)} tasks: the C runtime takes at most {WBC_MAX_TASKS} "
                          "(WBC_MAX_TASKS)")
    nf = sum(t.type == "frame" for t in tasks)
    if nf > WBC_MAX_FRAMES:
        raise WbcgenError(path, prefix, f"{nf} frame tasks: the C runtime takes at most {WBC_MAX_FRAMES} "
                          "(WBC_MAX_FRAMES)")
    if not spec.contacts:
        raise WbcgenError(path, "contacts", "no [[contacts]]: the control tick needs at least one")
    if len(spec.contacts) > WBC_MAX_CONTACTS:
        raise WbcgenError(path, "contacts", f"{len(spec.contacts)} contacts: the C runtime takes at most "
                          f"{WBC_MAX_CONTACTS} (WBC_MAX_CONTACTS)")
    contact_names = [c.name for c in spec.contacts]
    swung: dict[tuple[str, str], int] = {}
    for k, t in enumerate(tasks):
        if t.type == "wheels" and not any(c.type == "wheel" for c in spec.contacts):
            raise WbcgenError(path, f"{prefix}[{k}].type", "a 'wheels' task needs a wheel contact")
        if t.type in CONTACT_TASKS:
            if t.contact not in contact_names:
                raise WbcgenError(path, f"{prefix}[{k}].contact", f"no contact {_q(t.contact)} in [[contacts]] "
                                  f"(known: {', '.join(contact_names)})")
            if (t.type, t.contact) in swung:
                raise WbcgenError(path, f"{prefix}[{k}].contact", f"{_q(t.contact)} already has a {t.type} task "
                                  f"({prefix}[{swung[(t.type, t.contact)]}])")
            swung[(t.type, t.contact)] = k


def _check_on_kernels(path, tasks, kernel_tasks, prefix) -> None:
    """A profile's tasks run on the kernels generated for [[tasks]] (``kernel_tasks``), which every
    profile shares: the same frame tasks in the same order (one kernel frame output each), J_G with the
    one exclude set the kernel has, the leg-CoM outputs only if [[tasks]] has a leg task."""
    frames = [t.frame for t in kernel_tasks if t.type == "frame"]
    mine = [(k, t) for k, t in enumerate(tasks) if t.type == "frame"]
    for i, (k, t) in enumerate(mine):
        if i >= len(frames) or t.frame != frames[i]:
            raise WbcgenError(path, f"{prefix}[{k}].frame", f"{_q(t.frame)} is not frame task {i + 1} of [[tasks]] "
                              f"({', '.join(frames) or 'none'}): the kernels of [[tasks]], which every profile "
                              "shares, compute those frames, in that order")
    if len(mine) < len(frames):
        raise WbcgenError(path, prefix, f"{len(mine)} frame tasks, [[tasks]] has {len(frames)} "
                          f"({', '.join(frames)}): a profile has the frame tasks of the kernels it shares")
    exclude = kernel_exclude(kernel_tasks)
    for k, t in enumerate(tasks):
        if t.type in JG_TASKS and set(t.exclude) != set(exclude):
            raise WbcgenError(path, f"{prefix}[{k}].exclude", f"must be [{', '.join(exclude)}]: the kernels "
                              "every profile shares compute one J_G, with the exclude set of [[tasks]]")
        if t.type == "leg" and not any(u.type == "leg" for u in kernel_tasks):
            raise WbcgenError(path, f"{prefix}[{k}].type", "a 'leg' task needs the leg-CoM kernel outputs, "
                              "which are generated only when [[tasks]] has a leg task")


def _profiles(path, spec, raw, gains, tasks, gain) -> tuple[list, list]:
    """[gain_profiles.NAME] in file order: [(name, gains)], [(name, tasks or None)], each profile starting
    from the profile it extends (else [gains], [[tasks]]); ``gain`` checks one gain."""
    profiles_raw = raw.get("gain_profiles", {})
    if not isinstance(profiles_raw, dict):
        raise WbcgenError(path, "gain_profiles", "must be tables [gain_profiles.NAME]")
    if len(profiles_raw) > MAX_PROFILES:
        raise WbcgenError(path, "gain_profiles", f"{len(profiles_raw)} profiles: at most {MAX_PROFILES} (each is "
                          "a wbc_config compiled into the library)")
    for pname, table in profiles_raw.items():
        where = f"gain_profiles.{_show(pname)}"
        if not isinstance(table, dict):
            raise WbcgenError(path, where, "must be a table of gains")
        if not (pname.isidentifier() and pname.isascii()) or pname == "default" or len(pname) > 32:
            raise WbcgenError(path, where, "a profile name is an ASCII identifier of at most 32 characters "
                              "other than 'default'")
    done: dict[str, tuple] = {}

    def resolve(pname, chain):
        if pname in done:
            return done[pname]
        table, where = profiles_raw[pname], f"gain_profiles.{pname}"
        g0, t0 = gains, None
        if "extends" in table:
            parent = table["extends"]
            if not isinstance(parent, str):
                raise WbcgenError(path, f"{where}.extends", f"must be the name of another [gain_profiles.NAME], "
                                  f"not {_a(parent)}")
            if parent not in profiles_raw:
                known = ", ".join(n for n in profiles_raw if n != pname) or "none"
                hint = ": without extends a profile starts from [gains]" if parent == "default" else ""
                raise WbcgenError(path, f"{where}.extends", f"no profile {_q(parent)} (known: {known}){hint}")
            if parent in chain + [pname]:
                loop = (chain + [pname])[(chain + [pname]).index(parent):] + [parent]
                raise WbcgenError(path, f"{where}.extends", f"{_q(pname)} extends itself" if parent == pname
                                  else f"a cycle: {' -> '.join(_q(n) for n in loop)}")
            g0, t0 = resolve(parent, chain + [pname])
        g = dict(g0)
        for key in table:
            if key not in ("extends", "tasks"):
                g[key] = gain(table, key, None, where)
        own = t0
        if "tasks" in table:
            items = table["tasks"]
            if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
                raise WbcgenError(path, f"{where}.tasks", f"must be an array of tables [[{where}.tasks]]")
            own = _task_list(path, spec, items, f"{where}.tasks")
            _check_tasks(path, spec, own, f"{where}.tasks")
        done[pname] = (g, own)
        return done[pname]

    out = [(pname, resolve(pname, [])) for pname in profiles_raw]
    return [(n, g) for n, (g, _) in out], [(n, t) for n, (_, t) in out]


def load_control(spec: RobotSpec, model=None) -> ControlSpec:
    """The [control], [[tasks]], [gains], [gain_profiles.*] and [limits] sections; one-line errors. Without
    [[tasks]] (spec.default_controller) the tasks, and without [gains] every gain, come from
    codegen/default_control.py, computed on ``model`` (default: the spec's URDF)."""
    path, raw = spec.path, spec.raw
    control = _table(path, raw, "control")
    _keys(path, control, "control", CONTROL_KEYS)
    period = _number(path, "control.period", control.get("period", DEFAULT_PERIOD), gt=0, what=" s")
    if not PERIOD_RANGE[0] <= period <= PERIOD_RANGE[1]:
        raise WbcgenError(path, "control.period", f"must be between {PERIOD_RANGE[0]:g} and {PERIOD_RANGE[1]:g} s")
    regularization = _number(path, "control.regularization", control.get("regularization", 1e-6), gt=0, le=1.0,
                             what=" (relative to the normalized task Hessian)")
    damping = _number(path, "control.damping", control.get("damping", 1e-8), ge=0, le=1.0,
                      what=" (relative to the largest diagonal of J M^-1 J')")
    controller = _get(path, control, "control.controller", str, default="phqp")
    internal = control.get("internal_forces", spec.default_controller)
    if not isinstance(internal, bool):
        raise WbcgenError(path, "control.internal_forces", f"must be true or false, not {_a(internal)}")
    if controller not in CONTROLLERS:
        raise WbcgenError(path, "control.controller", f"{_q(controller)} is not one of {', '.join(CONTROLLERS)}")

    tasks = list(_task_list(path, spec, _array(path, raw, "tasks"), "tasks"))
    if not tasks and spec.default_controller:
        from .default_control import default_tasks
        tasks = list(default_tasks(spec))
    _check_tasks(path, spec, tasks, "tasks")

    def gain(table, key, default, where):
        """One gain of a [gains]-like table: known, of its size, finite, in [0, MAX_GAIN]."""
        if key in RENAMED_GAINS:
            raise WbcgenError(path, f"{where}.{_show(key)}", f"renamed: write {RENAMED_GAINS[key]}")
        if key not in GAIN_SIZES:
            near = difflib.get_close_matches(str(key), list(GAIN_SIZES), n=3)
            hint = f"did you mean {' or '.join(near)}? " if near else ""
            raise WbcgenError(path, f"{where}.{_show(key)}", f"unknown gain ({hint}every gain: docs/abi.md, wbc_config)")
        x = _vector(path, table, key, GAIN_SIZES[key], default, where)
        if any(e < 0 for e in x):
            raise WbcgenError(path, f"{where}.{key}", "gains must be >= 0")
        if any(e > MAX_GAIN for e in x):
            raise WbcgenError(path, f"{where}.{key}", f"gains must be <= {MAX_GAIN:g}")
        return np.array(x)

    gains_raw = _table(path, raw, "gains")
    for key in gains_raw:
        gain(gains_raw, key, None, "gains")         # an unknown key is an error
    scaled = None
    if spec.default_controller or "gains" not in raw:   # the rule of codegen/default_control.py
        from .default_control import scaled_gains
        scaled = scaled_gains(model if model is not None else spec.model(), spec, period)
    gains = {}
    for key, size in GAIN_SIZES.items():
        if scaled is not None:
            default = [float(x) for x in scaled[key]]
        else:
            default = None if key in REQUIRED_GAINS else [0.0] * size
        gains[key] = gain(gains_raw, key, default if size > 1 else (default[0] if default else None), "gains")
    profiles, profile_tasks = _profiles(path, spec, raw, gains, tuple(tasks), gain)

    friction, bounds = _limits(path, raw)
    return ControlSpec(
        period=period, regularization=regularization, damping=damping, controller=controller,
        internal_forces=internal,
        friction=friction, tasks=tuple(tasks), gains=gains, profiles=tuple(profiles),
        profile_tasks=tuple(profile_tasks),
        base_pos_min=bounds["pos"][0], base_pos_max=bounds["pos"][1],
        base_rpy_min=bounds["rpy"][0], base_rpy_max=bounds["rpy"][1])
