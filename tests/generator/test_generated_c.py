"""generated_c/<robot>: the committed code is what the generator makes today, it builds, and MuJoCo's
mass matrix of each robot's MJCF equals the committed generated M (URDF and MJCF: one system)."""
import filecmp
import os
import shutil

import casadi as ca
import mujoco
import numpy as np
import pytest

from codegen.build import build
from codegen.emit import generate
from codegen.spec import load_spec
from conftest import REPO
from test_robots import full_mass_matrix

ROBOTS = ["towr_isir", "towr_isir_arm", "quad_isir"]


def tree_differences(a, b):
    cmp = filecmp.dircmp(a, b, ignore=["build"])
    out = [os.path.join(a, f) for f in cmp.left_only + cmp.right_only]
    _, mismatch, errors = filecmp.cmpfiles(a, b, cmp.common_files, shallow=False)
    out += [os.path.join(a, f) for f in mismatch + errors]
    for sub in cmp.common_dirs:
        out += tree_differences(os.path.join(a, sub), os.path.join(b, sub))
    return out


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.slow
def test_committed_code_equals_regenerated(robot, tmp_path):
    spec = load_spec(os.path.join(REPO, "robots", robot, "robot.toml"))
    generate(spec.urdf, str(tmp_path), spec=spec)
    diff = tree_differences(os.path.join(REPO, "generated_c", robot), str(tmp_path))
    assert not diff, f"regenerate with: wbcgen generate --spec robots/{robot}/robot.toml --out generated_c/{robot}; {diff}"


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.slow
def test_mujoco_mass_matrix_equals_generated(robot, tmp_path):
    spec = load_spec(os.path.join(REPO, "robots", robot, "robot.toml"))
    src = os.path.join(REPO, "generated_c", robot)
    shutil.copytree(src, tmp_path / robot, ignore=shutil.ignore_patterns("build"))
    lib = build(str(tmp_path / robot))
    mass_matrix = ca.external(f"{robot}_mass_matrix", lib)
    mj = mujoco.MjModel.from_xml_path(spec.mjcf)
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = np.zeros(mj.nq)
        q[0:3] = rng.uniform(-1, 1, 3)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)          # MuJoCo (w, x, y, z)
        q[3:7] = quat
        lo, hi = mj.jnt_range[1:, 0], mj.jnt_range[1:, 1]
        limited = mj.jnt_limited[1:].astype(bool)
        q[7:] = np.where(limited, rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi)), rng.uniform(-np.pi, np.pi, mj.nv - 6))
        data.qpos[:] = q
        mujoco.mj_forward(mj, data)
        M_mj = full_mass_matrix(mj, data)
        # MuJoCo's free joint: qvel = [world linear, body angular]; ours: [body linear, body angular]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, quat)
        T = np.eye(mj.nv)
        T[0:3, 0:3] = R.reshape(3, 3)
        ours_q = np.r_[q[0:3], quat[1:4], quat[0], q[7:]]
        M = np.array(mass_matrix(ours_q))
        assert np.max(np.abs(M - T.T @ M_mj @ T)) <= 1e-9 * np.max(np.abs(M))
        assert abs(M[0, 0] - mujoco.mj_getTotalmass(mj)) < 1e-9
