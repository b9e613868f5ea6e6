"""Kernels → a self-contained C folder (docs/design.md §2; acados-style generate step).

``generate(urdf, out_dir, name, frames, spec)`` writes::

    DIR/manifest.json        the saved intermediate: sizes, joints, frames, functions, signatures
    DIR/<name>.h             one header: sizes, joint indices, every function
    DIR/src/<function>.c/.h  one CasADi-generated C file per function (they build in parallel); per
                             kernel, the joint angles its symmetry makes irrelevant are dropped
                             (codegen/symmetry.py) and the (cos, sin) of the others computed once per
                             call by a vectorized routine (codegen/trig.py, codegen/wrap.py)
    DIR/Makefile, DIR/CMakeLists.txt
    DIR/robot.urdf           a copy of the source URDF (what the cross-checks load)

Output is byte-identical for identical inputs: no dates, no absolute paths, sorted JSON.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
import sys

import casadi as ca

from . import __version__, symmetry, trig, wrap
from .build import runtime_dir
from .errors import WbcgenError
from .kernels import BUILTIN_FUNCTIONS, FRAME_QUANTITIES, build_kernels
from .large_model import large_functions, split_for_stack
from .model import RobotModel, load_urdf
from .names import c_identifier, frame_identifiers, unique_identifiers
from .render import render_folder
from .spec import RobotSpec, check_against_model

_FUNC_DEF = re.compile(r"^(?:static |CASADI_SYMBOL_EXPORT )[\w \*]*?\b\w+\(([^()]*)\) ?\{$")


def progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def resolve_frames(model: RobotModel, requested: list[str], spec: RobotSpec | None, source: str) -> dict[str, str]:
    """URDF frame name → C identifier for every frame asked for (``--frames``, spec frames, contacts)."""
    names: list[str] = []
    for f in list(requested) + (list(spec.frames) + [c.frame for c in spec.contacts] if spec else []):
        if f not in names:
            names.append(f)
    known = {fr.name for fr in model.frames}
    for f in names:
        if f not in known:
            raise WbcgenError(source, "--frames", f"no link or joint named {f!r} in the URDF")
    return frame_identifiers(names, set(BUILTIN_FUNCTIONS), FRAME_QUANTITIES)


_DECLARED = re.compile(r"^(?:CASADI_SYMBOL_EXPORT |extern )?[\w \*]*?\b(\w+)\([^;{]*\)\s*;", re.M)
_MACRO = re.compile(r"^#define (\w+)(.*)$", re.M)


def _declarations(path: str) -> tuple[set[str], dict[str, str]]:
    with open(path) as fh:
        text = fh.read()
    return ({m.group(1) for m in _DECLARED.finditer(text)},
            {m.group(1): m.group(2).strip() for m in _MACRO.finditer(text)})


def check_unique_symbols(out_dir: str, source: str) -> None:
    """Every C function of the generated headers is declared by one header only and is not one of the
    runtime's, and a macro defined twice has the same value twice: a name clash (a frame named like a
    built-in function, a joint named like a macro) would otherwise link or expand the wrong thing."""
    owner: dict[str, str] = {}
    runtime: set[str] = set()
    include = os.path.join(runtime_dir(), "include")
    for fname in sorted(os.listdir(include)):
        runtime |= {f for f in _declarations(os.path.join(include, fname))[0] if f.startswith("wbc_")}
    macros: dict[str, tuple[str, str]] = {}
    headers = [f for f in sorted(os.listdir(out_dir)) if f.endswith(".h")]
    headers += [os.path.join("src", f) for f in sorted(os.listdir(os.path.join(out_dir, "src"))) if f.endswith(".h")]
    for rel in headers:
        functions, defined = _declarations(os.path.join(out_dir, rel))
        for sym in sorted(functions):
            if sym in runtime:
                raise WbcgenError(source, "names", f"the C function {sym} of {rel} is also a function of "
                                  "runtime_c: rename the robot")
            if sym in owner and owner[sym] != rel:
                raise WbcgenError(source, "names", f"the C function {sym} would be declared by both "
                                  f"{owner[sym]} and {rel}: rename the frame or the robot")
            owner[sym] = rel
        for mac, value in defined.items():
            if mac in macros and macros[mac][1] != value:
                raise WbcgenError(source, "names", f"the macro {mac} would be defined by both "
                                  f"{macros[mac][0]} and {rel}: rename the joint, frame or robot")
            macros.setdefault(mac, (rel, value))


def silence_unused_parameters(code: str) -> str:
    """Add ``(void)p;`` for each parameter of each function CasADi emits, so that the files compile
    with -Wall -Wextra -Werror (CasADi leaves iw, w and mem unused)."""
    out = []
    for line in code.splitlines():
        out.append(line)
        m = _FUNC_DEF.match(line)
        if m and m.group(1).strip() not in ("", "void"):
            params = [re.findall(r"\w+", p)[-1] for p in m.group(1).split(",")]
            out.append("  " + " ".join(f"(void){p};" for p in params))
    return "\n".join(out) + "\n"


def kernel_work(code: str, fn: str, source: str) -> dict:
    """The work the C function fn asks for (its NAME_work's sz_iw and sz_w): codegen/work_size.py sizes
    the step's buffers from them."""
    m = re.search(r"int " + re.escape(fn) + r"_work\(.*?\n\}", code, re.S)
    got = dict(re.findall(r"\*sz_(iw|w) = (\d+);", m.group(0))) if m else {}
    if set(got) != {"iw", "w"}:
        raise WbcgenError(source, fn, "the generated C has no readable NAME_work (sz_iw, sz_w)")
    return {"iw": int(got["iw"]), "w": int(got["w"])}


def output_pattern(sp: ca.Sparsity) -> dict:
    """A sparse output's pattern, compressed column (CasADi's storage of it): value k of the output
    is element (row[k], j) for colind[j] <= k < colind[j + 1]."""
    return {"nnz": int(sp.nnz()), "colind": [int(x) for x in sp.colind()], "row": [int(x) for x in sp.row()]}


def generate(urdf: str, out_dir: str, name: str | None = None, frames: list[str] | None = None,
             spec: RobotSpec | None = None) -> dict:
    model = load_urdf(urdf, couplings=spec.couplings if spec is not None else ())
    if spec is not None:
        check_against_model(spec, model)
    name = c_identifier(name or (spec.name if spec else model.name), "robot")
    frame_ids = resolve_frames(model, frames or [], spec, urdf)
    progress(f"[wbcgen] {name}: nq={model.nq} nv={model.nv}, {len(model.joints)} joints, "
             f"{len(frame_ids)} frames")
    kernels = build_kernels(model, name, frame_ids)
    if spec is not None and spec.contacts:
        from .contacts import build_contact_kernel
        from .tick_kernels import contact_reads
        kernels.append(dataclasses.replace(build_contact_kernel(model, name, spec), reads=contact_reads(spec)))
    tick_kernel, motion_rows, control = None, None, None
    if spec is not None and spec.has_controller:
        from .spec import load_control
        from .tick_kernels import build_tick_kernel
        control = load_control(spec, model)
        tick_kernel = build_tick_kernel(model, name, spec, control)
        kernels.append(tick_kernel)
        if any(c.type == "wheel" for c in spec.contacts):
            from .motion import build_motion_kernel, row_counts
            kernels.append(build_motion_kernel(model, name, spec, control))
            motion_rows = row_counts(model, spec)
        if any(t.type == "leg" for t in control.tasks):      # the legged generator of thesis 5.3
            from .leg_com import build_leg_com_kernel
            from .mechanism import mechanism
            kernels.append(build_leg_com_kernel(model, mechanism(model, spec.couplings), name, spec))

    fn_names = [k.function.name() for k in kernels]
    twice = sorted({f for f in fn_names if fn_names.count(f) > 1})
    if twice:
        raise WbcgenError(urdf, "names", f"the C function {twice[0]} would be generated twice: rename the frame")
    src = os.path.join(out_dir, "src")
    if os.path.isdir(src):
        shutil.rmtree(src)
    os.makedirs(src, exist_ok=True)
    signatures = {}
    q_tree = {b.name: b.idx_q for b in model.joints}
    for k, kern in enumerate(kernels, start=1):
        f = kern.function
        q_index = kern.q_index if kern.q_index is not None else q_tree
        read = symmetry.read_entries(f)
        pruned = [j for j in symmetry.prunable(model, kern.reads) if j in q_index and q_index[j] in read]
        f = symmetry.prune(f, q_index, pruned, model, urdf)
        split = trig.split_trig(f, f.name() + wrap.INNER_SUFFIX)
        body = split.function
        progress(f"[{k}/{len(kernels)}] {f.name()}: {body.n_instructions()} operations"
                 + (f", angles pruned: {', '.join(pruned)}" if pruned else ""))
        wrap.generate(f, split, src)
        path = os.path.join(src, f"{f.name()}.c")
        with open(path) as fh:
            code = silence_unused_parameters(fh.read())
        code = split_for_stack(code, f.name(), int(body.n_instructions()))
        with open(path, "w") as fh:
            fh.write(code)
        signatures[f.name()] = {
            "doc": kern.doc,
            "inputs": [[f.name_in(i), f.size1_in(i), f.size2_in(i)] for i in range(f.n_in())],
            "outputs": [[f.name_out(i), f.size1_out(i), f.size2_out(i)] for i in range(f.n_out())],
            "sparsity": {f.name_out(i): output_pattern(f.sparsity_out(i)) for i in range(f.n_out())
                         if not f.sparsity_out(i).is_dense()},
            "operations": int(body.n_instructions()),
            "pruned": pruned,
            "trig": {"angles": list(split.angles), "libm": split.libm},
            "work": kernel_work(code, f.name(), urdf),
        }

    with open(urdf, "rb") as fh:
        urdf_bytes = fh.read()
    with open(os.path.join(out_dir, "robot.urdf"), "wb") as fh:
        fh.write(urdf_bytes)
    joint_ids = unique_identifiers([b.name for b in model.joints])
    manifest = {
        "name": name,
        "nq": model.nq,
        "nv": model.nv,
        "joints": [b.name for b in model.joints],
        "joint_types": [b.jtype for b in model.joints],
        "joint_ids": [joint_ids[b.name] for b in model.joints],
        "joint_idx_q": [b.idx_q for b in model.joints],
        "joint_idx_v": [b.idx_v for b in model.joints],
        "frames": frame_ids,
        "functions": [k.function.name() for k in kernels],
        "signatures": signatures,
        "matrix_layout": "column-major",
        "urdf": "robot.urdf",
        "urdf_sha256": hashlib.sha256(urdf_bytes).hexdigest(),
        "total_mass": model.total_mass,
        "generator": {"wbcgen": __version__, "casadi": ca.__version__},
        "spec": _spec_summary(spec),
        "optimization": large_functions(signatures, src),
        "controller": None,
    }
    if tick_kernel is not None:
        from .tick_config import controller_manifest
        manifest["controller"] = controller_manifest(model, spec, control, tick_kernel.function, motion_rows)
    with open(os.path.join(out_dir, "manifest.json"), "w") as fh:
        json.dump(manifest, fh, indent=1, sort_keys=True)
        fh.write("\n")

    render_folder(out_dir)
    check_unique_symbols(out_dir, urdf)
    progress(f"[wbcgen] wrote {len(kernels)} functions to {out_dir}")
    return manifest


def _spec_summary(spec: RobotSpec | None):
    if spec is None:
        return None
    return {"contacts": [c.__dict__ for c in spec.contacts], "couplings": [c.__dict__ for c in spec.couplings]}
