"""Shortened closed-loop runs of the issue-4 scenarios in MuJoCo with every thesis controller, against
the issue's thresholds (the full-length runs are `wbcgen sim towr_stand|towr_roll_flat`)."""
import numpy as np
import pytest

from sim_harness import run, scenarios

CONTROLLERS = ["pinv", "pwqp", "phqp", "phwqp"]


def assert_thresholds(m):
    assert m["fell"] is False
    assert min(m["min_normal_force_N"]) > 0.0
    assert max(m["com_rms_err_m"]) <= 0.02
    assert m["qp_failures"] == 0
    assert m["torque_clip_fraction"] == 0.0


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_towr_stand_short(controller, tmp_path):
    scn = scenarios.get("towr_stand")
    m = run.run(scn, run.make_controller(controller, scn.robot, scn.period), seconds=1.0, out_dir=str(tmp_path))
    assert_thresholds(m)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_towr_roll_flat_short(controller, tmp_path):
    """Stand 1 s, accelerate to 1 m/s, cruise: 2.5 s; the CoM must follow the moving reference."""
    scn = scenarios.get("towr_roll_flat")
    m = run.run(scn, run.make_controller(controller, scn.robot, scn.period), seconds=2.5, out_dir=str(tmp_path))
    assert_thresholds(m)
    log = np.load(tmp_path / "log.npz")
    assert log["com"][-1, 0] - log["com"][0, 0] > 0.8          # it did roll forward
