"""Symmetry-aware pruning (codegen/symmetry.py): a joint angle leaves a kernel only when the model
makes the kernel independent of it — checked against the unpruned kernel on random states, each with
its own random value of the pruned angle (≤ 1e-13 relative), and against the rule's negatives
(an asymmetric leaf, a non-leaf, a frame of the leaf read by the kernel)."""
from __future__ import annotations

import json
import os

import casadi as ca
import numpy as np
import pytest

from codegen import symmetry
from codegen.errors import WbcgenError
from codegen.kernels import build_kernels
from codegen.model import load_urdf

# a tilted wheel axis (not a coordinate axis) through the wheel origin, CoM on it; its inertia
# α a aᵀ + β (1 − a aᵀ)
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
ALPHA, BETA = 0.02, 0.013


def _inertia_xml(m, com, I):
    I = [[repr(float(x)) for x in row] for row in np.asarray(I, dtype=float)]
    com = " ".join(repr(float(x)) for x in com)
    return (f'<inertial><origin xyz="{com}"/><mass value="{m}"/>'
            f'<inertia ixx="{I[0][0]}" ixy="{I[0][1]}" ixz="{I[0][2]}" iyy="{I[1][1]}" '
            f'iyz="{I[1][2]}" izz="{I[2][2]}"/></inertial>')


def _robot(wheel_I=None, wheel_com=None) -> str:
    aa = np.outer(AXIS, AXIS)
    I_w = ALPHA * aa + BETA * (np.eye(3) - aa) if wheel_I is None else wheel_I
    com_w = 0.03 * AXIS if wheel_com is None else wheel_com
    box = np.diag([0.03, 0.02, 0.01])
    ax = " ".join(repr(float(x)) for x in AXIS)
    return f"""<robot name="sym">
  <link name="base">{_inertia_xml(5.0, (0.01, 0.02, 0.0), np.diag([0.2, 0.3, 0.25]))}</link>
  <link name="arm">{_inertia_xml(1.0, (0.1, 0.0, 0.05), box)}</link>
  <link name="wheel">{_inertia_xml(0.7, com_w, I_w)}</link>
  <link name="paddle">{_inertia_xml(0.4, (0.0, 0.05, 0.0), box)}</link>
  <link name="hub">{_inertia_xml(0.5, (0.0, 0.0, 0.0), np.diag([0.01, 0.01, 0.02]))}</link>
  <link name="tip">{_inertia_xml(0.2, (0.02, 0.0, 0.0), box)}</link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 0 0.1"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="spin" type="continuous"><parent link="arm"/><child link="wheel"/>
    <origin xyz="0.3 0.05 0" rpy="0.2 -0.4 0.7"/><axis xyz="{ax}"/></joint>
  <joint name="flap" type="continuous"><parent link="arm"/><child link="paddle"/>
    <origin xyz="0.3 -0.05 0"/><axis xyz="0 0 1"/></joint>
  <joint name="turn" type="continuous"><parent link="base"/><child link="hub"/>
    <origin xyz="-0.2 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="tipj" type="revolute"><parent link="hub"/><child link="tip"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
</robot>"""


def _random(f, rng):
    x = []
    for i in range(f.n_in()):
        v = rng.uniform(-3.0, 3.0, f.nnz_in(i))
        if i == 0:
            v[3:7] /= np.linalg.norm(v[3:7])
        x.append(v)
    return x


def test_only_the_axisymmetric_leaf_is_symmetric(write_urdf):
    model = load_urdf(write_urdf(_robot()))
    # "flap": a leaf, not axisymmetric; "turn": axisymmetric but not a leaf (tip hangs below it)
    assert list(symmetric_names(model)) == ["spin"]
    skew = np.diag([0.02, 0.013, 0.014])
    assert not symmetric_names(load_urdf(write_urdf(_robot(wheel_I=skew), "skew.urdf")))
    off_axis = 0.03 * AXIS + np.array([0.0, 0.001, 0.0])
    assert not symmetric_names(load_urdf(write_urdf(_robot(wheel_com=off_axis), "off.urdf")))


def symmetric_names(model):
    return list(symmetry.symmetric_leaves(model).values())


def test_pruned_kernels_equal_the_unpruned_on_random_states(write_urdf):
    model = load_urdf(write_urdf(_robot()))
    q_index = {b.name: b.idx_q for b in model.joints}
    spin = q_index["spin"]
    kernels = build_kernels(model, "sym", {"wheel": "wheel", "arm": "arm"})
    rng = np.random.default_rng(7)
    pruned_any = []
    for k in kernels:
        joints = symmetry.prunable(model, k.reads)
        g = symmetry.prune(k.function, q_index, joints, model, "test")
        if joints:
            pruned_any.append(k.function.name())
            assert spin not in symmetry.read_entries(g)
        for _ in range(10):
            x = _random(k.function, rng)
            ref = k.function.call([ca.DM(v) for v in x])
            if joints:
                x[0][spin] = rng.uniform(-50, 50)       # the pruned angle takes any value
            got = g.call([ca.DM(v) for v in x])
            for r, o in zip(ref, got):
                r, o = np.array(r.full()), np.array(o.full())
                assert np.max(np.abs(r - o), initial=0.0) <= 1e-13 * max(1.0, np.max(np.abs(r), initial=0.0)), \
                    k.function.name()
    assert {"sym_mass_matrix", "sym_nonlinear_effects", "sym_gravity", "sym_inverse_dynamics",
            "sym_centroidal_map", "sym_centroidal_bias", "sym_arm_jacobian"} <= set(pruned_any)
    # the wheel's own frame functions read its rotation: never pruned
    assert not any(n.startswith("sym_wheel_") for n in pruned_any)


def test_a_frame_read_on_the_axis_keeps_the_pruning(write_urdf):
    """A wheel contact's reading (origin on the axis, direction along it) is invariant; a wheel frame
    read whole, or an axis that is not the joint's, is not."""
    model = load_urdf(write_urdf(_robot()))
    R = np.asarray(model.frame("wheel").placement.R)
    along = tuple(float(x) for x in R.T @ model.bodies[model.frame("wheel").body].axis)
    assert symmetry.prunable(model, (symmetry.FrameRead("wheel", "origin_axis", along),)) == ["spin"]
    assert symmetry.prunable(model, (symmetry.FrameRead("wheel", "origin_axis", (1.0, 0.0, 0.0)),)) == []
    assert symmetry.prunable(model, (symmetry.FrameRead("wheel", "full"),)) == []
    assert symmetry.prunable(model, None) == []


def test_the_guard_refuses_a_joint_the_kernel_depends_on(write_urdf):
    model = load_urdf(write_urdf(_robot()))
    q_index = {b.name: b.idx_q for b in model.joints}
    M = build_kernels(model, "sym", {})[0].function
    with pytest.raises(WbcgenError, match="symmetry rule does not hold"):
        symmetry.prune(M, q_index, ["flap"], model, "test")


@pytest.mark.parametrize("robot", ["towr_isir"])
def test_committed_manifest_lists_the_wheels(robot):
    root = os.path.join(os.path.dirname(__file__), "..", "..", "generated_c", robot)
    with open(os.path.join(root, "manifest.json")) as fh:
        man = json.load(fh)
    wheels = [j for j in man["joints"] if j.endswith("_wfb")]
    idx = {j: man["joint_idx_q"][k] for k, j in enumerate(man["joints"])}
    for fn in (f"{robot}_mass_matrix", f"{robot}_nonlinear_effects", f"{robot}_wbc_kernels"):
        sig = man["signatures"][fn]
        assert sorted(sig["pruned"]) == sorted(wheels), fn
        assert not set(sig["trig"]["angles"]) & {idx[w] for w in wheels}, fn
    # a wheel's own frame functions read its rotation: the wheel angle stays
    rot = man["signatures"][f"{robot}_fl_wheel_link_rotation"]
    assert "fl_wfb" not in rot["pruned"] and idx["fl_wfb"] in rot["trig"]["angles"]
