"""codegen.model: URDF loading, Pinocchio's body order and fixed-joint merging, and one-line errors."""
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from codegen.errors import WbcgenError
from codegen.model import load_urdf
from urdf_factory import random_urdf

INERTIAL = ('<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/>'
            '</inertial>')


def link(name, inertial=INERTIAL):
    return f'<link name="{name}">{inertial}</link>'


def joint(name, parent, child, jtype="revolute", extra='<axis xyz="0 0 1"/>'):
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
            f'{extra}<limit effort="1" velocity="1" lower="-1" upper="1"/></joint>')


def robot(*parts):
    return '<robot name="r">' + "".join(parts) + "</robot>"


@pytest.mark.parametrize("seed", range(6))
def test_body_order_frames_and_mass_match_pinocchio(write_urdf, seed):
    path = write_urdf(random_urdf(seed, 12)[0])
    model = load_urdf(path)
    pm = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    assert [b.name for b in model.bodies] == list(pm.names)[1:]
    assert model.nv == pm.nv
    assert model.nq == pm.nv + 1
    assert abs(model.total_mass - sum(I.mass for I in pm.inertias)) < 1e-12
    for b, parent in zip(model.bodies[1:], list(pm.parents)[2:]):
        assert b.parent == parent - 1
    pin_frames = {(f.name, str(f.type)) for f in pm.frames} - {("universe", "FIXED_JOINT")}
    ours = {(f.name, "BODY" if f.kind == "link" else "?") for f in model.frames}
    assert {n for n, _ in pin_frames} == {n for n, _ in ours}


def test_children_are_visited_in_joint_name_byte_order(write_urdf):
    path = write_urdf(robot(link("base"), link("z1"), link("a1"), link("m1"),
                            joint("zz", "base", "z1"), joint("B", "base", "m1"), joint("aa", "base", "a1")))
    assert [b.name for b in load_urdf(path).joints] == ["B", "aa", "zz"]


def test_fixed_joints_merge_into_parent(write_urdf):
    path = write_urdf(robot(link("base"), link("tool"), link("arm"),
                            joint("j", "base", "arm"),
                            '<joint name="mount" type="fixed"><parent link="arm"/><child link="tool"/>'
                            '<origin xyz="0 0 0.5" rpy="0.3 0 0"/></joint>'))
    model = load_urdf(path)
    assert len(model.bodies) == 2
    arm = model.bodies[1].inertia
    assert arm.mass == pytest.approx(2.0)
    assert arm.com[2] == pytest.approx(0.25)
    assert model.frame("tool").body == 1 and model.frame("mount").kind == "joint"
    pm = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    assert np.allclose(pm.inertias[2].matrix(), _pin_matrix(arm), atol=1e-12)


def _pin_matrix(I):
    return pin.Inertia(I.mass, np.array(I.com), np.array(I.I_com)).matrix()


def test_meshes_missing_or_package_urls_load(write_urdf):
    text = robot('<link name="base">' + INERTIAL + '<visual><geometry><mesh filename="package://nope/x.stl"/>'
                 '</geometry></visual><collision><geometry><mesh filename="/no/such/file.dae"/></geometry>'
                 '</collision></link>')
    assert load_urdf(write_urdf(text)).nv == 6


BAD = {
    "bad_xml": ('<robot name="r"><link name="a">', "xml", "not well-formed"),
    "cycle": (robot(link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a")), "robot", "cycle"),
    "two_roots": (robot(link("a"), link("b")), "robot", "2 root links"),
    "unknown_type": (robot(link("a"), link("b"), joint("j", "a", "b", "spherical")), "joint 'j'",
                     "unsupported joint type 'spherical'"),
    "negative_mass": (robot(link("a", '<inertial><mass value="-2"/><inertia ixx="1" iyy="1" izz="1" ixy="0" '
                                      'ixz="0" iyz="0"/></inertial>')), "link 'a'", "negative mass"),
    "indefinite_inertia": (robot(link("a", '<inertial><mass value="2"/><inertia ixx="1" iyy="-1" izz="1" ixy="0" '
                                           'ixz="0" iyz="0"/></inertial>')), "link 'a'", "not positive definite"),
    "unknown_link": (robot(link("a"), joint("j", "a", "ghost")), "joint 'j'", "unknown link 'ghost'"),
    "two_parents": (robot(link("a"), link("b"), link("c"), joint("j1", "a", "c"), joint("j2", "b", "c")),
                    "link 'c'", "child of two joints"),
    "nan_origin": (robot(link("a"), link("b"), joint("j", "a", "b", extra='<origin xyz="0 nan 0"/>')),
                   "joint 'j'", "not a finite number"),
    "not_a_number": (robot(link("a", '<inertial><mass value="heavy"/></inertial>')), "link 'a'",
                     "not a finite number"),
    "zero_axis": (robot(link("a"), link("b"), joint("j", "a", "b", extra='<axis xyz="0 0 0"/>')),
                  "joint 'j' <axis>", "zero axis"),
    "lower_above_upper": (robot(link("a"), link("b"),
                                '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
                                '<limit effort="1" velocity="1" lower="1" upper="-1"/></joint>'),
                          "joint 'j' <limit>", "lower 1.0 > upper -1.0"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_urdf_is_one_clear_error(write_urdf, case):
    text, element, problem = BAD[case]
    path = write_urdf(text, f"{case}.urdf")
    with pytest.raises(WbcgenError) as exc:
        load_urdf(path)
    msg = str(exc.value)
    assert msg.startswith(path) and element in msg and problem in msg and "\n" not in msg


@pytest.mark.parametrize("case", ["bad_xml", "cycle", "negative_mass", "unknown_type"])
def test_cli_exit_code_2_and_one_line(write_urdf, tmp_path, case):
    path = write_urdf(BAD[case][0], f"{case}.urdf")
    proc = subprocess.run([sys.executable, "-m", "codegen.cli", "generate", path, "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and path in lines[0] and "Traceback" not in proc.stderr


def _model_data(model):
    return [(b.name, b.parent, b.placement, b.axis, b.inertia) for b in model.bodies], model.frames


def test_utf8_bom_and_a_bare_doctype_load_like_the_plain_file(tmp_path):
    text = robot(link("base"), link("arm"), joint("j", "base", "arm"))
    plain = tmp_path / "plain.urdf"
    plain.write_text(text, encoding="utf-8")
    bom = tmp_path / "bom.urdf"
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    doctype = tmp_path / "doctype.urdf"
    doctype.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<!DOCTYPE robot>\n' + text, encoding="utf-8")
    for other in (bom, doctype):
        assert _model_data(load_urdf(other)) == _model_data(load_urdf(plain))
        assert pin.buildModelFromUrdf(str(other), pin.JointModelFreeFlyer()).nv == 7


def test_xacro_output_keeps_its_namespace_declaration_and_loads(write_urdf):
    # xacro writes xmlns:xacro on <robot> even after expanding everything; comments may keep ${...}
    text = ('<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><!-- ${prefix} was base -->'
            + link("base") + "</robot>")
    assert load_urdf(write_urdf(text)).nv == 6


def test_a_long_chain_loads_without_recursion(write_urdf):
    n = 1500     # beyond Python's default recursion limit of 1000
    parts = [link(f"l{k}") for k in range(n)]
    parts += [joint(f"j{k}", f"l{k - 1}", f"l{k}", "fixed" if k % 3 == 0 else "revolute") for k in range(1, n)]
    model = load_urdf(write_urdf(robot(*parts)))
    moving = [k for k in range(1, n) if k % 3]
    assert [b.name for b in model.joints] == [f"j{k}" for k in moving]
    assert all(b.parent == i for i, b in enumerate(model.bodies[1:]))
    assert model.total_mass == pytest.approx(n)


def test_placeholder_and_rounded_inertias_pass_the_triangle_check(write_urdf):
    # 1e-6 in every entry (principal moments 0, 0, 3e-6) on a sensor link, as HyQ, ANYmal and Go1 ship;
    # a flat plate rounded to 3 digits (0.0833 + 0.0833 < 0.1667)
    dummy = ('<inertial><mass value="1e-6"/><inertia ixx="1e-6" ixy="1e-6" ixz="1e-6" iyy="1e-6" iyz="1e-6" '
             'izz="1e-6"/></inertial>')
    plate = ('<inertial><mass value="1"/><inertia ixx="0.0833" iyy="0.0833" izz="0.1667" ixy="0" ixz="0" '
             'iyz="0"/></inertial>')
    model = load_urdf(write_urdf(robot(link("base", plate), link("imu", dummy),
                                       joint("mount", "base", "imu", "fixed", ""))))
    assert model.total_mass == pytest.approx(1.0 + 1e-6)
    with pytest.raises(WbcgenError, match="triangle inequality"):   # the same placeholder alone is a body
        load_urdf(write_urdf(robot(link("imu", dummy)), "alone.urdf"))


def test_a_link_and_a_joint_may_share_a_name(write_urdf):
    # public robots do it (ANYmal C's LF_HAA, Z1's gripperStator); the link frame wins, as in Pinocchio's BODY frame
    model = load_urdf(write_urdf(robot(link("base"), link("arm"), joint("arm", "base", "arm"))))
    assert model.frame("arm").kind == "link" and model.nv == 7
