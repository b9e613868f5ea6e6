"""Hostile and careless robot.toml files: each is rejected before any kernel is generated, with one line
``<file>: <table.key>: <problem>`` (and, from the command line, exit code 2 and nothing else).

Each tests/data/hostile/spec/<case>.toml is a committed robot (``base``) patched by ``[[patch]]`` old -> new
(the first occurrence), or replaced by ``text``, grown by ``append_hex`` bytes or ``pad_bytes`` of comment,
or a folder (``spec_is_folder``); ``element`` and ``problem`` are substrings the error must carry.
"""
import functools
import glob
import os
import re
import subprocess
import sys
import tomllib

import pytest

from codegen import spec as spec_mod
from codegen.errors import WbcgenError
from codegen.model import load_urdf
from codegen.spec import check_against_model, load_control, load_spec
from conftest import REPO

CASES = sorted(glob.glob(os.path.join(REPO, "tests", "data", "hostile", "spec", "*.toml")))
ROBOTS = ("towr_isir", "towr_isir_arm", "quad_isir")


@functools.lru_cache(maxsize=None)
def base_model(robot):
    return load_urdf(os.path.join(REPO, "robots", robot, f"{robot}.urdf"))


def write_case(case_path, tmp_path) -> tuple[str, dict]:
    with open(case_path, "rb") as fh:
        case = tomllib.load(fh)
    robot = case["base"]
    text = open(os.path.join(REPO, "robots", robot, "robot.toml"), encoding="utf-8").read()
    text = case.get("text", text)
    for p in case.get("patch", []):
        assert p["old"] in text, f"{os.path.basename(case_path)}: {p['old']!r} is not in {robot}/robot.toml"
        text = text.replace(p["old"], p["new"], 1)
    text = text.replace(f'urdf = "{robot}.urdf"', f'urdf = "{REPO}/robots/{robot}/{robot}.urdf"')
    data = text.encode("utf-8") + bytes.fromhex(case.get("append_hex", ""))
    pad = case.get("pad_bytes", 0)
    if pad:
        data += b"\n" + (b"#" * 1023 + b"\n") * (pad // 1024)
    path = tmp_path / "robot.toml"
    if case.get("spec_is_folder"):
        path.mkdir()
    else:
        path.write_bytes(data)
    return str(path), case


def run_checks(path, robot):
    """What ``wbcgen generate --spec`` does before it generates anything."""
    spec = load_spec(path)
    if "tasks" in spec.raw:
        load_control(spec)
    check_against_model(spec, base_model(robot))


@pytest.mark.parametrize("case_path", CASES, ids=[os.path.basename(c)[:-5] for c in CASES])
def test_hostile_spec_is_one_line(case_path, tmp_path):
    path, case = write_case(case_path, tmp_path)
    with pytest.raises(WbcgenError) as exc:
        run_checks(path, case["base"])
    msg = str(exc.value)
    assert "\n" not in msg and "\r" not in msg and len(msg) < len(path) + 400, msg
    assert msg.startswith(f"{path}: "), msg
    element, problem = msg[len(path) + 2:].split(": ", 1)
    assert case["element"] in element, msg
    assert case["problem"] in problem, msg


def test_corpus_is_large_and_every_base_robot_passes(tmp_path):
    """The corpus' bases pass unpatched: each case fails only because of its patch."""
    assert len(CASES) >= 100
    for robot in ROBOTS:
        text = open(os.path.join(REPO, "robots", robot, "robot.toml"), encoding="utf-8").read()
        p = tmp_path / f"{robot}.toml"
        p.write_text(text.replace(f'urdf = "{robot}.urdf"', f'urdf = "{REPO}/robots/{robot}/{robot}.urdf"'))
        run_checks(str(p), robot)


def test_limits_are_the_c_runtime_limits():
    header = open(os.path.join(REPO, "runtime_c", "include", "wbc_abi.h")).read()
    for name in ("WBC_MAX_NV", "WBC_MAX_NA", "WBC_MAX_CONTACTS", "WBC_MAX_TASKS", "WBC_MAX_FRAMES"):
        m = re.search(rf"#define {name} (\d+)", header)
        assert m and int(m.group(1)) == getattr(spec_mod, name), name


@pytest.mark.parametrize("case", ["weight_heavy", "wheel_joint_is_knee", "not_utf8"])
def test_cli_rejects_with_one_line_and_exit_2(case, tmp_path):
    path, _ = write_case(os.path.join(REPO, "tests", "data", "hostile", "spec", f"{case}.toml"), tmp_path)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "codegen.cli", "generate", "--spec", path, "--out", str(out)],
                       cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"wbcgen: {path}: "), r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert not os.path.exists(out / "src")     # nothing generated


# ---- structures the committed URDFs cannot show: a small cart ----------------------------------------

INERTIAL = '<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>'


def cart_urdf(n_arm: int = 0, wheel: bool = True, base_mass: bool = True) -> str:
    """base; a continuous 'spin' (axis y) carrying 'wheel', and 'rim' 0.1 m off the axis on it; a prismatic
    'slide' carrying 'slider'; a fixed 'foot'; a chain of ``n_arm`` revolute joints."""
    links = ["base", "foot"] + (["wheel", "rim", "slider"] if wheel else []) + [f"a{i}" for i in range(n_arm)]
    parts = ['<robot name="cart">'] + [f'<link name="{n}">{INERTIAL if base_mass or n not in ("base", "foot") else ""}'
                                       '</link>' for n in links]
    parts.append('<joint name="foot_joint" type="fixed"><parent link="base"/><child link="foot"/>'
                 '<origin xyz="0 0 -0.3"/></joint>')
    if wheel:
        parts += ['<joint name="spin" type="continuous"><parent link="base"/><child link="wheel"/>'
                  '<origin xyz="0.3 0.2 0"/><axis xyz="0 1 0"/><limit effort="10" velocity="10"/></joint>',
                  '<joint name="rim_joint" type="fixed"><parent link="wheel"/><child link="rim"/>'
                  '<origin xyz="0 0 0.1"/></joint>',
                  '<joint name="slide" type="prismatic"><parent link="base"/><child link="slider"/>'
                  '<axis xyz="0 0 1"/><limit effort="10" velocity="1" lower="-0.1" upper="0.1"/></joint>']
    for i in range(n_arm):
        parts.append(f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 0 else f"a{i - 1}"}"/>'
                     f'<child link="a{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>'
                     '<limit effort="10" velocity="10" lower="-1" upper="1"/></joint>')
    return "\n".join(parts + ["</robot>"])


def cart_spec(tmp_path, urdf_path, contact: str, exclude: str = "") -> str:
    p = tmp_path / "robot.toml"
    p.write_text(f'[robot]\nname = "cart"\nurdf = "{urdf_path}"\n\n[[contacts]]\nname = "c"\n{contact}\n\n'
                 f'[[tasks]]\nname = "c"\ntype = "centroidal"\nlevel = 1\n{exclude}\n'
                 '[gains]\ncom_kp = [1.0, 1.0, 1.0]\ncom_kd = [1.0, 1.0, 1.0]\nwheel_kp = 1.0\nwheel_kd = 1.0\n')
    return str(p)


WHEEL = 'type = "wheel"\nframe = "{}"\nradius = 0.1\nwheel_joint = "{}"'


POINT = 'type = "point"\nframe = "foot"'
EXCLUDE_ALL = 'exclude = ["spin", "slide"]'


@pytest.mark.parametrize("urdf,contact,exclude,element,problem", [
    (dict(), WHEEL.format("wheel", "spin"), "", None, None),
    (dict(), WHEEL.format("spin", "spin"), "", None, None),              # the joint frame is the centre too
    (dict(), WHEEL.format("rim", "spin"), "", "contacts[0].frame", "0.1 m off the axis of 'spin'"),
    (dict(), WHEEL.format("slider", "slide"), "", "contacts[0].wheel_joint", "'slide' is prismatic"),
    (dict(n_arm=57), POINT, "", "tasks", "nv = 65 > WBC_MAX_NV = 64"),
    (dict(n_arm=56), POINT, "", None, None),                              # nv = 64 still runs
    (dict(wheel=False), POINT, "", "tasks", "0 actuated joints"),
    (dict(), POINT, EXCLUDE_ALL, None, None),                             # the base still has mass
    (dict(base_mass=False), POINT, EXCLUDE_ALL, "tasks[0].exclude", "no mass is left"),
])
def test_cart_structure(write_urdf, tmp_path, urdf, contact, exclude, element, problem):
    path = cart_spec(tmp_path, write_urdf(cart_urdf(**urdf)), contact, exclude)
    spec = load_spec(path)
    model = load_urdf(spec.urdf)
    if element is None:
        check_against_model(spec, model)
        return
    with pytest.raises(WbcgenError) as exc:
        check_against_model(spec, model)
    assert str(exc.value).startswith(f"{path}: {element}: ") and problem in str(exc.value), str(exc.value)
