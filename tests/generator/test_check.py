"""`wbcgen check` end to end: generate, build with the real compiler, load through CasADi's entry points
and compare every function with Pinocchio to 1e-9 — on our three robots, on public robots of other
shapes (example-robot-data) and on random robots no one has seen."""
import os
import subprocess
import sys

import pytest

from codegen.check import TOLERANCE, check
from codegen.spec import load_spec
from conftest import REPO, example_robot
from urdf_factory import random_urdf

PUBLIC = {
    "solo12": ("solo_description/robots/solo12.urdf", ["FL_FOOT", "HR_FOOT"]),                  # quadruped
    "talos_reduced": ("talos_data/robots/talos_reduced.urdf", ["left_sole_link", "gripper_left_joint"]),  # humanoid
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum_continuous.urdf", []),  # continuous
    "panda": ("panda_description/urdf/panda.urdf", ["panda_hand"]),                                # arm, fixed joints
}


def assert_all_within(worst):
    bad = {fn: err for fn, err in worst.items() if not err <= TOLERANCE}
    assert not bad, bad
    assert len(worst) >= 9


@pytest.mark.parametrize("robot", ["towr_isir", "towr_isir_arm", "quad_isir"])
@pytest.mark.slow
def test_thesis_robots(robot):
    spec = load_spec(os.path.join(REPO, "robots", robot, "robot.toml"))
    assert_all_within(check(spec.urdf, spec=spec, samples=8))


def mimic_spec(tmp_path, urdf, name, frames):
    """robot.toml declaring every <mimic> of a moving joint as a [[couplings]] entry (read with
    ElementTree, independently of codegen.model), as wbcgen asks for a URDF with mimic joints."""
    import xml.etree.ElementTree as ET
    lines = [f'[robot]\nname = "{name}"\nurdf = "{urdf}"\nframes = {frames!r}\n'.replace("'", '"')]
    for j in ET.parse(urdf).getroot().findall("joint"):
        m = j.find("mimic")
        if m is not None and j.get("type") != "fixed":
            lines.append(f'[[couplings]]\njoint = "{j.get("name")}"\nmaster = "{m.get("joint")}"\n'
                         f'ratio = {float(m.get("multiplier", 1.0))!r}\n')
    path = tmp_path / "robot.toml"
    path.write_text("\n".join(lines))
    return load_spec(str(path)), len(lines) - 1


@pytest.mark.parametrize("robot", sorted(PUBLIC))
@pytest.mark.slow
def test_public_robots(robot, tmp_path):
    rel, frames = PUBLIC[robot]
    spec, n_mimic = mimic_spec(tmp_path, example_robot(rel), robot, frames)
    assert n_mimic > 0 or robot != "panda"       # panda_finger_joint2 mimics panda_finger_joint1
    assert_all_within(check(spec.urdf, spec=spec, samples=6))


@pytest.mark.parametrize("seed", [11, 12])
def test_random_robots(write_urdf, seed):
    text, links = random_urdf(seed, 11, name=f"rand{seed}")
    assert_all_within(check(write_urdf(text), frames=links[1:4], samples=6))


def test_cli_check_prints_a_line_per_function(write_urdf):
    text, links = random_urdf(3, 5, name="clibot")
    proc = subprocess.run([sys.executable, "-m", "codegen.cli", "check", write_urdf(text), "--frames", links[2],
                           "--samples", "3"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[-1].startswith("13 passed, 0 failed")
    assert sum(1 for l in lines if l.startswith("clibot_") and l.endswith(" ok")) == 13
