"""Structural zeros (codegen/kernels.py, codegen/wrap.py): a dynamics kernel's output with structural
zeros is sparse — its pattern is the kinematic tree's (M_ij ≠ 0 only for i, j on one branch), it is
what the manifest and NAME_sparsity_out say, the C stores each nonzero once per call and never a zero,
and casadi.external still returns the right (dense-equivalent) values. The public wrapper keeps
CasADi's NULL conventions (a NULL input reads as zeros, a NULL output is skipped)."""
from __future__ import annotations

import ctypes
import json
import os
import re

import casadi as ca
import numpy as np
import pytest

from codegen.build import build
from codegen.emit import generate
from codegen.model import load_urdf

from urdf_factory import random_urdf


@pytest.fixture(scope="module")
def rand_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("zeros")
    text, links = random_urdf(5, n_links=9)
    urdf = out / "robot.urdf"
    urdf.write_text(text)
    gen = out / "gen"
    generate(str(urdf), str(gen), frames=[links[-1]])
    build(str(gen))
    return str(gen), str(urdf)


def _tree_pattern(model) -> np.ndarray:
    """M_ij may be nonzero iff the v-coordinates i, j belong to bodies of which one is an ancestor of
    (or equal to) the other; the base's six to every body."""
    owner = np.zeros(model.nv, dtype=int)
    for k, b in enumerate(model.bodies):
        for j in range(b.idx_v, b.idx_v + (6 if k == 0 else (1 if b.jtype != "fixed" else 0))):
            owner[j] = k
    anc = [set() for _ in model.bodies]
    for k, b in enumerate(model.bodies):
        p = b.parent
        anc[k].add(k)
        while p >= 0:
            anc[k].add(p)
            p = model.bodies[p].parent
    P = np.zeros((model.nv, model.nv), dtype=bool)
    for i in range(model.nv):
        for j in range(model.nv):
            P[i, j] = owner[i] in anc[owner[j]] or owner[j] in anc[owner[i]]
    return P


def test_mass_matrix_pattern_is_the_tree(rand_dir):
    """The pattern never holds an entry of two branches (the tree's zeros are structural), and holds
    every entry Pinocchio's M has nonzero; the values are Pinocchio's."""
    import pinocchio as pin
    from codegen.check import pinocchio_q

    out, urdf = rand_dir
    model = load_urdf(urdf)
    with open(os.path.join(out, "manifest.json")) as fh:
        man = json.load(fh)
    name = man["name"]
    pat = man["signatures"][f"{name}_mass_matrix"]["sparsity"]["M"]
    sp = ca.Sparsity(model.nv, model.nv, pat["colind"], pat["row"])
    inside = np.array(sp).astype(bool)
    tree = _tree_pattern(model)
    assert not np.any(inside & ~tree) and np.any(tree & ~inside)
    lib = os.path.join(out, "build", f"lib{name}.so")
    f = ca.external(f"{name}_mass_matrix", lib)
    assert f.sparsity_out(0) == sp
    pm = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    pd = pm.createData()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-1, 1, model.nq)
        q[3:7] /= np.linalg.norm(q[3:7])
        ref = pin.crba(pm, pd, pinocchio_q(model, q))
        ref = np.triu(ref) + np.triu(ref, 1).T
        M = np.array(f(q))
        assert np.max(np.abs(M - ref)) <= 1e-9 * max(1.0, np.max(np.abs(ref)))
        assert not np.any((np.abs(ref) > 1e-12) & ~inside)


def test_the_c_writes_each_nonzero_once_and_no_zero(rand_dir):
    out, _ = rand_dir
    with open(os.path.join(out, "manifest.json")) as fh:
        man = json.load(fh)
    name = man["name"]
    for fn, sig in man["signatures"].items():
        with open(os.path.join(out, "src", f"{fn}.c")) as fh:
            code = fh.read()
        for k, (oname, rows, cols) in enumerate(sig["outputs"]):
            nnz = sig["sparsity"][oname]["nnz"] if oname in sig.get("sparsity", {}) else rows * cols
            stores = re.findall(rf"res\[{k}\]\[(\d+)\]=", code)
            assert sorted(int(s) for s in stores) == list(range(nnz)), (fn, oname)
        if fn == f"{name}_mass_matrix":
            assert sig["sparsity"]["M"]["nnz"] < sig["outputs"][0][1] * sig["outputs"][0][2]


def test_null_input_reads_zeros_and_null_output_is_skipped(rand_dir):
    out, urdf = rand_dir
    with open(os.path.join(out, "manifest.json")) as fh:
        man = json.load(fh)
    name = man["name"]
    lib = ctypes.CDLL(os.path.join(out, "build", f"lib{name}.so"))
    model = load_urdf(urdf)
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, model.nq)
    q[3:7] /= np.linalg.norm(q[3:7])
    v = np.zeros(model.nv)
    PD = ctypes.POINTER(ctypes.c_double)

    def call(fn, args, n_out):
        argv = (PD * len(args))(*[a.ctypes.data_as(PD) if a is not None else PD() for a in args])
        outs = [np.full(n_out, np.nan)]
        resv = (PD * 1)(outs[0].ctypes.data_as(PD))
        assert getattr(lib, fn)(argv, resv, None, None, 0) == 0
        return outs[0]

    nle = f"{name}_nonlinear_effects"
    # (a sparse output leaves its structural zeros unwritten: NaN here on both sides)
    assert np.array_equal(call(nle, [q, None], model.nv), call(nle, [q, v], model.nv), equal_nan=True)
    assert np.array_equal(call(nle, [None, None], model.nv), call(nle, [np.zeros(model.nq), v], model.nv),
                          equal_nan=True)
    argv = (PD * 2)(q.ctypes.data_as(PD), v.ctypes.data_as(PD))
    assert getattr(lib, nle)(argv, (PD * 1)(PD()), None, None, 0) == 0      # NULL output: nothing written
