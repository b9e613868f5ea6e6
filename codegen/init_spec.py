"""``wbcgen init URDF --contacts F1,F2,... [--radius R] [--srdf FILE [--state NAME]] --out robot.toml``:
the short robot.toml of a legged robot (codegen/default_control.py gives it a controller), written so
that it loads: the URDF path relative to the file, one point contact per foot frame, the standing posture
from an SRDF ``group_state`` (the first one named "standing", else the first, else the one given) or the
URDF's zero posture. The file is checked against the URDF before it is written.
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET

from .atomic import atomic_file
from .errors import WbcgenError
from .names import c_identifier

MAX_SRDF_BYTES = 1 << 22


def srdf_state(path: str, state: str | None) -> dict[str, float]:
    """Joint angles of an SRDF group_state (root_joint and non-numeric values aside)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_SRDF_BYTES + 1)
    except OSError as exc:
        raise WbcgenError(path, "file", f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_SRDF_BYTES:
        raise WbcgenError(path, "file", f"larger than {MAX_SRDF_BYTES} bytes: not an SRDF")
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise WbcgenError(path, "file", "has a DOCTYPE or ENTITY declaration (not accepted)")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise WbcgenError(path, "xml", f"not well-formed ({exc})") from None
    states = list(root.iter("group_state"))
    if state is not None:
        chosen = [s for s in states if s.get("name") == state]
        if not chosen:
            known = ", ".join(sorted({s.get("name", "?") for s in states})) or "none"
            raise WbcgenError(path, "group_state", f"no group_state {state!r} (known: {known})")
    else:
        chosen = [s for s in states if s.get("name") == "standing"] or states
        if not chosen:
            raise WbcgenError(path, "group_state", "no group_state: give the posture in [nominal.q_stand]")
    out = {}
    for j in chosen[0].iter("joint"):
        name, value = j.get("name"), j.get("value", "")
        if not name or name == "root_joint" or len(value.split()) != 1:
            continue
        try:
            out[name] = float(value)
        except ValueError:
            raise WbcgenError(path, f"group_state.joint {name!r}", f"value {value!r} is not a number") from None
    return out


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def spec_text(urdf: str, out: str, name: str, frames: list[str], radius: float, q_stand: dict) -> str:
    rel = os.path.relpath(os.path.abspath(urdf), os.path.dirname(os.path.abspath(out)))
    lines = ["# written by wbcgen init: the default controller (docs/default_controller.md) fills in the rest",
             "[robot]", f"name = {_toml_string(name)}", f"urdf = {_toml_string(rel)}"]
    used = set()
    for f in frames:
        cname = c_identifier(f.lower(), "foot")
        while cname in used:
            cname += "_"
        used.add(cname)
        lines += ["", "[[contacts]]", f"name = {_toml_string(cname)}", 'type = "point"',
                  f"frame = {_toml_string(f)}", f"radius = {radius!r}"]
    lines += ["", "[nominal.q_stand]"] + [f"{_toml_string(j)} = {x!r}" for j, x in q_stand.items()]
    return "\n".join(lines) + "\n"


def init(urdf: str, contacts: list[str], radius: float, out: str, srdf: str | None = None,
         state: str | None = None, name: str | None = None) -> str:
    from .model import load_urdf
    from .spec import check_against_model, load_spec
    model = load_urdf(urdf)
    frames = {f.name for f in model.frames}
    for f in contacts:
        if f not in frames:
            raise WbcgenError(urdf, "--contacts", f"no frame {f!r} in {os.path.basename(urdf)}")
    joints = {b.name for b in model.joints}
    q = {}
    if srdf is not None:
        q = {j: x for j, x in srdf_state(srdf, state).items() if j in joints}
        if not q:
            raise WbcgenError(srdf, "group_state", f"names none of the joints of {os.path.basename(urdf)}")
    else:
        q = {b.name: 0.0 for b in model.joints}
    name = name or c_identifier(model.name, "robot")
    text = spec_text(urdf, out, name, contacts, radius, q)
    with atomic_file(out) as tmp:
        with open(tmp, "w") as fh:
            fh.write(text)
        spec = load_spec(tmp)
        check_against_model(spec, model)
    return text
