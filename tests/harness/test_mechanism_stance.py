"""QuadISIR standing in MuJoCo (the parallelogram an <equality joint>) on the generated C tick in the
minimal coordinates of codegen/mechanism.py: the contact force the controller estimates by (5.20),
F_c = −J̄_{c|m}ᵀ Sᵀ τ + μ_{c|m} + ρ_{c|m} (no force sensor), is the force MuJoCo's contacts exert."""
import os

import numpy as np
import pytest

from sim_harness.mujoco_robot import MujocoRobot
from sim_harness.wbc_library import GeneratedTick

# Per component, 0.1 % of the weight (0.94 N). (5.20) holds for a rigid parallelogram and rigid contacts;
# MuJoCo's equality and contacts are soft (solref 2 ms): under the 96 kg the equality gives way by
# 3e-4 rad, which moves the legs' geometry and so the internal (lateral) forces — measured 0.07 N. The
# bound is 14x that and 1/40 of the 39 N lateral internal force, so a wrong distribution fails.
FORCE_TOL_FRACTION = 1e-3


@pytest.mark.parametrize("kind", ("phqp", "pwqp"))
def test_estimated_contact_forces_are_mujocos_in_a_static_stance(kind):
    robot = MujocoRobot("quad_isir")
    robot.reset("stand")
    tick = GeneratedTick("quad_isir", kind)
    period = 0.002
    n_sub = int(round(period / robot.model.opt.timestep))
    com0 = robot.com().copy()
    ref = dict(com_pos=com0, com_vel=np.zeros(3), com_acc=np.zeros(3), wheel_pos=np.zeros(0),
               wheel_vel=np.zeros(0), wheel_acc=np.zeros(0), base_rot=np.eye(3), base_omega=np.zeros(3))
    for _ in range(600):                                   # 1.2 s: settled
        q, v = robot.state()
        tau, info = tick.step(q, v, ref)
        assert not any(info["qp_status"]), info["qp_status"]
        robot.apply(tau, tick.actuated_joints)
        robot.step(n_sub)
    q, v = robot.state()
    tau, info = tick.step(q, v, ref)
    F_c = np.asarray(info["contact_forces"]).reshape(-1, 3)
    F_mj = robot.contact_forces()
    weight = robot.weight
    # preconditions: static, the parallelogram closed up to MuJoCo's softness
    assert np.abs(v).max() < 1e-4 and np.abs(robot.data.qacc).max() < 1e-2
    ankle_gap = [q[7 + 4 * leg + 2] + q[7 + 4 * leg + 3] for leg in range(4)]
    assert max(abs(g) for g in ankle_gap) < 1e-3
    assert abs(F_mj[:, 2].sum() - weight) < 1e-3 * weight
    assert np.abs(F_c - F_mj).max() <= FORCE_TOL_FRACTION * weight, (F_c, F_mj)
    # the lateral internal forces are really there (the comparison is not of zeros)
    assert np.abs(F_mj[:, 1]).min() > 10.0


@pytest.mark.slow
def test_quad_isir_default_controller_lifts_each_foot(tmp_path):
    """QuadISIR's robot.toml without its [[tasks]] and [gains]: the default controller
    (codegen/default_control.py) in the minimal coordinates stands and lifts each foot in turn in MuJoCo."""
    from sim_harness import weight_shift
    from sim_harness.oracle import spec_path
    text = open(spec_path("quad_isir")).read()
    text = text[:text.index("[[tasks]]")] + text[text.index("[leg_design]"):]
    folder = os.path.dirname(spec_path("quad_isir"))
    text = text.replace('urdf = "quad_isir.urdf"', f'urdf = "{folder}/quad_isir.urdf"')
    text = text.replace('mjcf = "quad_isir.xml"', f'mjcf = "{folder}/quad_isir.xml"')
    path = tmp_path / "quad_default.toml"
    path.write_text(text)
    _, m, _ = weight_shift.run(str(path), "phqp", str(tmp_path / "generated"), None)
    assert m["passed"], m["failed_checks"]
