"""robot.toml: what a URDF cannot say (frames to export, contacts, joint couplings, limits, nominal pose).

Schema (sections later issues extend are kept as raw tables in ``RobotSpec.raw``)::

    [robot]   name = "towr_isir"; urdf = "towr_isir.urdf"; mjcf = "towr_isir.xml"; frames = [...]
    [[contacts]]  name, type = "wheel" | "point", frame, radius (wheel), wheel_joint (wheel), axis (wheel)
    [[couplings]] joint, master, ratio      # q[joint] = ratio * q[master] (QuadISIR's parallelogram)

Every error is one line naming the file, the field and the problem.
"""
from __future__ import annotations

import os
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
