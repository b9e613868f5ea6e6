"""robot.toml: what a URDF cannot say (frames to export, contacts, joint couplings, limits, nominal pose).

Schema (sections later issues extend are kept as raw tables in ``RobotSpec.raw``)::

    [robot]   name = "towr_isir"; urdf = "towr_isir.urdf"; mjcf = "towr_isir.xml"; frames = [...]
    [[contacts]]  name, type = "wheel" | "point", frame, radius (wheel), wheel_joint (wheel), axis (wheel)
    [[couplings]] joint, master, ratio      # q[joint] = ratio * q[master] (QuadISIR's parallelogram)

Every error is one line naming the file, the field and the problem.
"""
from __future__ import annotations

import os

import numpy as np
import tomllib
from dataclasses import dataclass, field

from .errors import WbcgenError


@dataclass(frozen=True)
class Contact:
    name: str
    type: str
    frame: str
    radius: float = 0.0
    wheel_joint: str = ""
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)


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


def load_spec(path: str | os.PathLike) -> RobotSpec:
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except FileNotFoundError:
        raise WbcgenError(path, "file", "no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise WbcgenError(path, "toml", f"not valid TOML ({exc})") from None
    here = os.path.dirname(os.path.abspath(path))
    robot = _table(path, raw, "robot")
    name = _get(path, robot, "robot.name", str)
    urdf = os.path.join(here, _get(path, robot, "robot.urdf", str))
    mjcf = robot.get("mjcf", "")
    if not isinstance(mjcf, str):
        raise WbcgenError(path, "robot.mjcf", "must be a string")
    frames = robot.get("frames", [])
    if not isinstance(frames, list) or not all(isinstance(f, str) for f in frames):
        raise WbcgenError(path, "robot.frames", "must be a list of frame names")
    contacts = []
    for k, c in enumerate(_array(path, raw, "contacts")):
        where = f"contacts[{k}]"
        ctype = _get(path, c, f"{where}.type", str)
        if ctype not in ("wheel", "point"):
            raise WbcgenError(path, f"{where}.type", f"'{ctype}' is not 'wheel' or 'point'")
        kw = dict(name=_get(path, c, f"{where}.name", str), type=ctype, frame=_get(path, c, f"{where}.frame", str))
        if ctype == "wheel":
            kw["radius"] = float(_get(path, c, f"{where}.radius", (int, float)))
            if not kw["radius"] > 0:
                raise WbcgenError(path, f"{where}.radius", "must be > 0")
            kw["wheel_joint"] = _get(path, c, f"{where}.wheel_joint", str)
            axis = c.get("axis", [0.0, 1.0, 0.0])
            if (not isinstance(axis, list) or len(axis) != 3
                    or not all(isinstance(x, (int, float)) for x in axis)):
                raise WbcgenError(path, f"{where}.axis", "must be a list of 3 numbers")
            kw["axis"] = tuple(float(x) for x in axis)
        contacts.append(Contact(**kw))
    couplings = []
    for k, c in enumerate(_array(path, raw, "couplings")):
        where = f"couplings[{k}]"
        couplings.append(Coupling(_get(path, c, f"{where}.joint", str), _get(path, c, f"{where}.master", str),
                                  float(_get(path, c, f"{where}.ratio", (int, float)))))
    return RobotSpec(path=path, name=name, urdf=urdf, mjcf=os.path.join(here, mjcf) if mjcf else "",
                     frames=tuple(frames), contacts=tuple(contacts), couplings=tuple(couplings), raw=raw)


def check_against_model(spec: RobotSpec, model) -> None:
    """Every frame and joint the spec names exists in the URDF."""
    frame_names = {f.name for f in model.frames}
    joint_names = {b.name for b in model.joints}
    for f in spec.frames:
        if f not in frame_names:
            raise WbcgenError(spec.path, "robot.frames", f"no frame '{f}' in {os.path.basename(spec.urdf)}")
    for k, c in enumerate(spec.contacts):
        if c.frame not in frame_names:
            raise WbcgenError(spec.path, f"contacts[{k}].frame", f"no frame '{c.frame}' in the URDF")
        if c.type == "wheel" and c.wheel_joint not in joint_names:
            raise WbcgenError(spec.path, f"contacts[{k}].wheel_joint", f"no moving joint '{c.wheel_joint}'")
    for k, c in enumerate(spec.couplings):
        for key in ("joint", "master"):
            if getattr(c, key) not in joint_names:
                raise WbcgenError(spec.path, f"couplings[{k}].{key}", f"no moving joint '{getattr(c, key)}'")


def _table(path, raw, key) -> dict:
    t = raw.get(key)
    if not isinstance(t, dict):
        raise WbcgenError(path, key, "missing table [" + key + "]")
    return t


def _array(path, raw, key) -> list:
    t = raw.get(key, [])
    if not isinstance(t, list) or not all(isinstance(x, dict) for x in t):
        raise WbcgenError(path, key, f"must be an array of tables [[{key}]]")
    return t


def _get(path, table, dotted, types):
    key = dotted.rsplit(".", 1)[-1]
    if key not in table:
        raise WbcgenError(path, dotted, "missing")
    val = table[key]
    if not isinstance(val, types) or isinstance(val, bool):
        raise WbcgenError(path, dotted, f"has the wrong type ({type(val).__name__})")
    return val


# ---- control section (issue 4): tasks, gains, limits, period -----------------------------------

TASK_TYPES = ("centroidal", "wheels", "frame")
GAIN_SIZES = {"com_kp": 3, "com_kd": 3, "angmom_kd": 3, "wheel_kp": 1, "wheel_kd": 1, "base_rot_kp": 3,
              "base_rot_kd": 3, "base_pos_kp": 3, "base_pos_kd": 3, "leg_kp": 3, "leg_kd": 3,
              "arm_kp": 6, "arm_kd": 6, "limit_kp": 1, "limit_kd": 1, "limit_margin": 1,
              "rel_height_kp": 1, "rel_height_kd": 1, "level_z_kp": 1, "level_z_kd": 1}


@dataclass(frozen=True)
class TaskSpec:
    name: str
    type: str            # "centroidal" | "wheels" | "frame"
    level: int           # 1 = highest priority
    weight: float = 1.0
    frame: str = ""      # "frame" tasks
    exclude: tuple[str, ...] = ()   # "centroidal": joints whose subtrees are not counted (3.3)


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
    profiles: tuple = ()   # ((name, gains), ...): [gain_profiles.NAME] tables, each [gains] overridden

    def gains_of(self, profile: str | None) -> dict:
        """The gains of a profile (None or "default": [gains])."""
        if profile in (None, "default"):
            return self.gains
        for name, g in self.profiles:
            if name == profile:
                return g
        known = ", ".join(["default"] + [n for n, _ in self.profiles])
        raise KeyError(f"unknown gain profile {profile!r} (known: {known})")

    def levels(self) -> list[list[TaskSpec]]:
        """Tasks grouped by level, levels in priority order, tasks in file order inside a level."""
        return [[t for t in self.tasks if t.level == lv] for lv in sorted({t.level for t in self.tasks})]


def _vector(path, table, key, size, default=None, section=""):
    field = f"{section}.{key}" if section else key
    val = table.get(key, default)
    if val is None:
        raise WbcgenError(path, field, "missing")
    vals = val if isinstance(val, list) else [val]
    if len(vals) != size or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
        raise WbcgenError(path, field, f"must be {size} number{'s' if size > 1 else ''}")
    out = tuple(float(x) for x in vals)
    if any(x != x for x in out):
        raise WbcgenError(path, field, "must be a number, not NaN")
    return out


def load_control(spec: RobotSpec) -> ControlSpec:
    """The [control], [[tasks]], [gains] and [limits] sections; one-line errors."""
    path, raw = spec.path, spec.raw
    control = raw.get("control", {})
    if not isinstance(control, dict):
        raise WbcgenError(path, "control", "must be a table [control]")
    period = _vector(path, control, "period", 1, 0.002, "control")[0]
    if not period > 0:
        raise WbcgenError(path, "control.period", "must be > 0")
    tasks = []
    for k, t in enumerate(_array(path, raw, "tasks")):
        where = f"tasks[{k}]"
        ttype = _get(path, t, f"{where}.type", str)
        if ttype not in TASK_TYPES:
            raise WbcgenError(path, f"{where}.type", f"'{ttype}' is not one of {', '.join(TASK_TYPES)}")
        level = _get(path, t, f"{where}.level", int)
        if level < 1:
            raise WbcgenError(path, f"{where}.level", "must be >= 1")
        weight = float(t.get("weight", 1.0))
        if not weight > 0:
            raise WbcgenError(path, f"{where}.weight", "must be > 0")
        frame = t.get("frame", "")
        if ttype == "frame" and not (isinstance(frame, str) and frame):
            raise WbcgenError(path, f"{where}.frame", "a frame task names its frame")
        exclude = t.get("exclude", [])
        if not isinstance(exclude, list) or not all(isinstance(x, str) for x in exclude):
            raise WbcgenError(path, f"{where}.exclude", "must be a list of joint names")
        tasks.append(TaskSpec(_get(path, t, f"{where}.name", str), ttype, level, weight, frame, tuple(exclude)))
    if not tasks:
        raise WbcgenError(path, "tasks", "no [[tasks]]: the controller needs at least one")
    def gain(table, key, default, where):
        """One gain of a [gains]-like table: known, of its size, >= 0."""
        if key not in GAIN_SIZES:
            raise WbcgenError(path, f"{where}.{key}", f"unknown gain (known: {', '.join(GAIN_SIZES)})")
        x = _vector(path, table, key, GAIN_SIZES[key], default, where)
        if any(e < 0 for e in x):
            raise WbcgenError(path, f"{where}.{key}", "gains must be >= 0")
        return np.array(x)

    gains_raw = raw.get("gains", {})
    gains = {}
    for key, size in GAIN_SIZES.items():
        default = None if key.startswith(("com_", "wheel_")) else [0.0] * size
        gains[key] = gain(gains_raw, key, default if size > 1 else (default[0] if default else None), "gains")
    for key in gains_raw:
        gain(gains_raw, key, None, "gains")         # an unknown key is an error
    profiles = []
    profiles_raw = raw.get("gain_profiles", {})
    if not isinstance(profiles_raw, dict):
        raise WbcgenError(path, "gain_profiles", "must be tables [gain_profiles.NAME]")
    for pname, table in profiles_raw.items():
        where = f"gain_profiles.{pname}"
        if not isinstance(table, dict):
            raise WbcgenError(path, where, "must be a table of gains")
        if not (pname.isidentifier() and pname.isascii()) or pname == "default":
            raise WbcgenError(path, where, "a profile name is an ASCII identifier other than 'default'")
        g = dict(gains)
        for key in table:
            g[key] = gain(table, key, None, where)
        profiles.append((pname, g))
    limits = raw.get("limits", {})
    inf = float("inf")
    friction = _vector(path, limits, "friction", 1, 0.7, "limits")[0]
    if not friction > 0:
        raise WbcgenError(path, "limits.friction", "must be > 0")
    return ControlSpec(
        period=period, regularization=_vector(path, control, "regularization", 1, 1e-6, "control")[0],
        damping=_vector(path, control, "damping", 1, 1e-8, "control")[0], controller=str(control.get("controller", "phqp")),
        friction=friction, tasks=tuple(tasks), gains=gains, profiles=tuple(profiles),
        base_pos_min=_vector(path, limits, "base_pos_min", 3, [-inf] * 3, "limits"),
        base_pos_max=_vector(path, limits, "base_pos_max", 3, [inf] * 3, "limits"),
        base_rpy_min=_vector(path, limits, "base_rpy_min", 3, [-inf] * 3, "limits"),
        base_rpy_max=_vector(path, limits, "base_rpy_max", 3, [inf] * 3, "limits"))
