"""`wbcgen init` (codegen/init_spec.py): the short robot.toml it writes loads, names every foot, takes the
SRDF's standing posture (read here independently), and bad input is one line."""
import os
import subprocess
import sys

import pytest

from codegen.errors import WbcgenError
from codegen.init_spec import init
from codegen.spec import load_control, load_spec
from conftest import example_robot
from legged_specs import ROBOTS, standing

FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]


@pytest.fixture(scope="module")
def solo():
    return tuple(example_robot(p) for p in ROBOTS["solo12"][:2])


def test_written_spec_loads_with_the_srdf_posture(solo, tmp_path):
    urdf, srdf = solo
    out = tmp_path / "sub" / "robot.toml"
    text = init(urdf, FEET, 0.016, str(out), srdf=srdf, name="solo12")
    assert out.read_text() == text and len(text.splitlines()) < 50
    spec = load_spec(str(out))
    assert spec.name == "solo12" and [c.frame for c in spec.contacts] == FEET
    assert all(c.type == "point" and c.radius == 0.016 for c in spec.contacts)
    assert spec.q_stand == standing(srdf)
    assert os.path.samefile(spec.urdf, urdf)
    assert len(load_control(spec).tasks) == 6


def test_without_srdf_the_zero_posture(solo, tmp_path):
    urdf, _ = solo
    out = tmp_path / "robot.toml"
    init(urdf, FEET, 0.02, str(out))
    spec = load_spec(str(out))
    assert set(spec.q_stand.values()) == {0.0} and len(spec.q_stand) == 12


def test_bad_input_is_one_line(solo, tmp_path):
    urdf, srdf = solo
    with pytest.raises(WbcgenError, match="--contacts: no frame 'NOPE'"):
        init(urdf, ["NOPE"], 0.02, str(tmp_path / "a.toml"))
    with pytest.raises(WbcgenError, match="no group_state 'flying'"):
        init(urdf, FEET, 0.02, str(tmp_path / "b.toml"), srdf=srdf, state="flying")
    evil = tmp_path / "evil.srdf"
    evil.write_text('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x "y">]><robot/>')
    with pytest.raises(WbcgenError, match="DOCTYPE"):
        init(urdf, FEET, 0.02, str(tmp_path / "c.toml"), srdf=str(evil))
    assert not (tmp_path / "a.toml").exists() and not (tmp_path / "c.toml").exists()


def test_command_line(solo, tmp_path):
    urdf, srdf = solo
    out = tmp_path / "robot.toml"
    p = subprocess.run([sys.executable, "-m", "sim_harness.cli", "init", urdf, "--contacts", ",".join(FEET),
                        "--radius", "0.016", "--srdf", srdf, "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "wrote" in p.stdout and out.is_file()
    p = subprocess.run([sys.executable, "-m", "sim_harness.cli", "init", urdf, "--contacts", "X", "--out",
                        str(tmp_path / "x.toml")], capture_output=True, text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
