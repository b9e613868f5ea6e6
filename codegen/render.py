"""manifest.json → the generated folder's glue: ``NAME.h``, ``NAME_wbc.h``, ``NAME_wbc_step.c``,
``Makefile``, ``CMakeLists.txt``.

The templates render from the manifest as written to disk (acados' pattern), so the folder describes
itself: what the C is made of is what the manifest says. The struct layouts come from codegen/abi.py.
"""
from __future__ import annotations

import json
import math
import os

import jinja2

from . import abi
from .work_size import WORK_ALIGN, work_sizes

TEMPLATES = os.path.join(os.path.dirname(__file__), "templates")


def c_double(x) -> str:
    """A double literal; the manifest's "inf" / "-inf" are INFINITY (math.h)."""
    if isinstance(x, str):
        return {"inf": "INFINITY", "-inf": "-INFINITY"}[x]
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(float(x))


def _literal(f: abi.Field, x) -> str:
    one = c_double if "real" in f.ctype else (lambda e: str(int(e)))
    if isinstance(x, list):
        return "{ " + ", ".join(one(e) for e in x) + " }"
    return one(x)


def config_arrays(config: dict, suffix: str = "", only=None) -> list[dict]:
    """The static arrays a wbc_config points to (a one-element zero array for an empty one), named
    field + suffix; ``only``: just those fields."""
    arrays = []
    for f in abi.CONFIG.fields:
        if f.ctype.endswith("*") and (only is None or f.name in only):
            values = config[f.name] or [0]
            arrays.append(dict(name=f.name + suffix, ctype=f.ctype.replace("const", "").replace("*", "").strip(),
                               size=len(values), init=_literal(f, values)))
    return arrays


def config_initializer(config: dict, gains: dict, own=None, suffix: str = "") -> list[tuple[str, str]]:
    """(field, C initializer) of a wbc_config, in the struct's order; gains override config's, and
    ``own`` (a profile's task fields) both: its arrays are named field + suffix."""
    own = own or {}
    out = []
    for f in abi.CONFIG.fields:
        if f.ctype.endswith("*"):
            out.append((f.name, f.name + (suffix if f.name in own else "")))
        else:
            out.append((f.name, _literal(f, own[f.name] if f.name in own else
                                         gains[f.name] if f.gain else config[f.name])))
    return out


def context(manifest: dict) -> dict:
    name = manifest["name"]
    ctrl = manifest.get("controller")
    joints = [dict(ident=i, idx_q=q, idx_v=v)
              for i, q, v in zip(manifest["joint_ids"], manifest["joint_idx_q"], manifest["joint_idx_v"])]
    functions = []
    for fn in manifest["functions"]:
        sig = manifest["signatures"][fn]
        functions.append(dict(name=fn, doc=sig["doc"], inputs=[f"{n}[{r}]" for n, r, _ in sig["inputs"]],
                              outputs=[f"{n}[{r}x{c}]" for n, r, c in sig["outputs"]]))
    ctx = dict(name=name, NAME=name.upper(), guard=f"WBCGEN_{name.upper()}_H", nq=manifest["nq"],
               nv=manifest["nv"], version=manifest["generator"]["wbcgen"],
               casadi_version=manifest["generator"]["casadi"], joints=joints, functions=functions,
               optimization=manifest["optimization"], has_tick=ctrl is not None, ctrl=ctrl)
    if ctrl is not None:
        cfg = ctrl["config"]
        arrays = config_arrays(cfg)
        for p in ctrl["profiles"]:
            if p.get("task_config"):
                arrays += config_arrays(p["task_config"], f"_{p['name']}", p["task_config"])
        ctx.update(arrays=arrays,
                   configs=[dict(cname=f"{name}_wbc_config", doc="", fields=config_initializer(cfg, cfg))] +
                   [dict(cname=f"{name}_wbc_config_{p['name']}",
                         doc=f"gain profile '{p['name']}' of robot.toml [gain_profiles.{p['name']}]"
                             + (", with its own tasks" if p.get("task_config") else ""),
                         fields=config_initializer(cfg, p["gains"], p.get("task_config"), f"_{p['name']}"))
                    for p in ctrl["profiles"]],
                   out_sizes=[str(n) for _, n in ctrl["kernel_outputs"]],
                   work_sizes=work_sizes(manifest), work_align=WORK_ALIGN)
        leg_sig = manifest["signatures"].get(f"{name}_leg_com")
        if leg_sig is not None:
            ctx.update(leg_out_sizes=[str(r * c) for _, r, c in leg_sig["outputs"]],
                       leg_out_names=[n for n, _, _ in leg_sig["outputs"]])
    return ctx


def render_folder(out_dir: str) -> list[str]:
    """Render every template of the folder from its manifest.json; returns the files written."""
    with open(os.path.join(out_dir, "manifest.json")) as fh:
        manifest = json.load(fh)
    ctx = context(manifest)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True)
    name = manifest["name"]
    templates = [("header.h.j2", f"{name}.h"), ("Makefile.j2", "Makefile"), ("CMakeLists.txt.j2", "CMakeLists.txt")]
    if ctx["has_tick"]:
        templates += [("wbc_step.c.j2", f"{name}_wbc_step.c"), ("wbc.h.j2", f"{name}_wbc.h")]
    for template, target in templates:
        with open(os.path.join(out_dir, target), "w") as fh:
            fh.write(env.get_template(template).render(**ctx))
    return [t for _, t in templates]
