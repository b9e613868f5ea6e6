"""The scenarios in MuJoCo with the generated C controllers, against their pass thresholds
(metrics.THRESHOLDS): the ch. 3 ones (towr_stand, towr_roll_flat) full length with every controller;
the ch. 4 rough terrains shortened to their first features, with the thesis' controller and with P-HQP
(the full runs are `wbcgen sim SCENARIO`, `wbcgen sweep SCENARIO --seeds N`)."""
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
@pytest.mark.slow
def test_towr_stand(controller, tmp_path):
    scn = scenarios.get("towr_stand")
    m = run.run(scn, run.make_controller(controller, scn.robot, scn.period), out_dir=str(tmp_path), plots=False)
    assert_thresholds(m)
    assert m["sim_seconds"] >= 5.0


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.slow
def test_towr_roll_flat(controller, tmp_path):
    """Stand 1 s, roll 5 m at 1 m/s, stop: the CoM follows the moving reference."""
    scn = scenarios.get("towr_roll_flat")
    m = run.run(scn, run.make_controller(controller, scn.robot, scn.period), out_dir=str(tmp_path), plots=False)
    assert_thresholds(m)
    log = np.load(tmp_path / "log.npz")
    assert abs(log["com"][-1, 0] - log["com"][0, 0] - 5.0) < 0.02    # it rolled the 5 m


# seconds of each rough-terrain scenario run in CI: past its first features
ROUGH_SHORT = {"towr_artificial": 6.0,    # ramp up, bump under the bar (squat)
               "towr_slopes3d": 6.0,      # the first slope, 0.3 m up
               "towr_altitude": 8.0,      # bar (squat), the 10 deg slope with stones
               "towr_asymmetric": 8.0}    # twisted entry, the sideways-tilted slope


@pytest.mark.parametrize("controller", ["default", "phqp"])
@pytest.mark.parametrize("name", sorted(ROUGH_SHORT))
@pytest.mark.slow
def test_rough_terrain_short(name, controller, tmp_path):
    """The ch. 4 thresholds (metrics.THRESHOLDS["ch4"]) on the first seconds of each ch. 4 scenario:
    motion generator + torque controller, both generated C, on terrain the controller is not told."""
    scn = scenarios.get(name)
    kind = scn.controller if controller == "default" else controller
    ctrl = run.make_controller(kind, scn.robot, scn.period, scn.generator)
    m = run.run(scn, ctrl, ROUGH_SHORT[name], out_dir=str(tmp_path), plots=False)
    assert m["passed"], m["failed_checks"]
    assert m["sim_seconds"] >= ROUGH_SHORT[name] - 0.01
    log = np.load(tmp_path / "log.npz")
    x0 = log["com"][0, 0]
    assert log["com"][-1, 0] - x0 > 0.8 * scn.trip(ROUGH_SHORT[name])[0]   # it went forward
    if name in ("towr_artificial", "towr_altitude"):                    # it squatted under the bar
        assert np.max(log["com_rel_z_ref"]) > log["com_rel_z_ref"][0] + 0.003


def test_bench_tick_smoke(capsys):
    """`wbcgen bench tick` runs the C driver and the Python reference in one run and prints the ratio."""
    from sim_harness.bench import tick
    assert tick.main(["towr_isir", "--ticks", "50", "--python-ticks", "3", "--runs", "2"]) == 0
    out = capsys.readouterr().out
    assert "C tick total" in out and "Python reference" in out and "speed-up" in out
    assert "worst state" in out and "median <= 40 us:" in out and "QP failures in the C run: 0" in out


def test_bench_tick_runs_a_profile_with_its_own_tasks(capsys):
    """`wbcgen bench tick towr_isir_arm --controller phwqp --profile rough_terrain_split`: the P-HWQP
    hierarchy of thesis Fig. 3.6 (level 1 = CoM + angular momentum), timed beside the thesis' 1.35 ms."""
    from sim_harness.bench import tick
    assert tick.main(["towr_isir_arm", "--controller", "phwqp", "--profile", "rough_terrain_split", "--ticks", "40",
                      "--python-ticks", "2", "--runs", "1"]) == 0
    out = capsys.readouterr().out
    assert "[gain_profiles.rough_terrain_split], phwqp, 3 levels, 4 tasks" in out
    assert "at most 1350 us per tick for phwqp" in out and "QP failures in the C run: 0" in out
