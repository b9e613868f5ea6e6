"""The issue-4 scenarios in MuJoCo, full length, with every thesis controller running as the generated
C tick, against the issue's thresholds (also: `wbcgen sim towr_stand|towr_roll_flat --controller C`)."""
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
def test_towr_stand(controller, tmp_path):
    scn = scenarios.get("towr_stand")
    m = run.run(scn, run.make_controller(controller, scn.robot, scn.period), out_dir=str(tmp_path), plots=False)
    assert_thresholds(m)
    assert m["sim_seconds"] >= 5.0


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_towr_roll_flat(controller, tmp_path):
    """Stand 1 s, roll 5 m at 1 m/s, stop: the CoM follows the moving reference."""
    scn = scenarios.get("towr_roll_flat")
    m = run.run(scn, run.make_controller(controller, scn.robot, scn.period), out_dir=str(tmp_path), plots=False)
    assert_thresholds(m)
    log = np.load(tmp_path / "log.npz")
    assert abs(log["com"][-1, 0] - log["com"][0, 0] - 5.0) < 0.02    # it rolled the 5 m


def test_bench_tick_smoke(capsys):
    """`wbcgen bench tick` runs the C driver and the Python reference in one run and prints the ratio."""
    from sim_harness.bench import tick
    assert tick.main(["towr_isir", "--ticks", "50", "--python-ticks", "3"]) == 0
    out = capsys.readouterr().out
    assert "C tick total" in out and "Python reference" in out and "speed-up" in out
