"""QuadISIR trotting in MuJoCo (sim_harness/quad_trot.py): the generated generator of thesis §5.3 and the
P-HQP of §5.4 in the loop, contact sets from MuJoCo's foot forces. Trotting in place is judged by the
thesis-5.5 metrics (sim_harness/trot_metrics.py); the plans of the moving scenarios end where they should."""
import math

import numpy as np
import pytest

from sim_harness import quad_trot as QT
from sim_harness import trot_metrics


def test_plans_end_where_the_thesis_says():
    """Fig. 5.11: 15.2 m forward; Fig. 5.20: 2.5 m sideways; Fig. 5.22: 3π/4 ccw then π cw = −π/4; every
    plan squats 0.53 → 0.50 m before T_b."""
    ends = {}
    for name in ("quad_trot", "quad_lateral", "quad_turn"):
        plan, T_b = QT.plan_of(QT.SCENARIOS[name], np.array([0.0, 0.0, 0.53]), 0.0)
        ends[name] = plan.end()
        assert T_b == QT.SQUAT_S + QT.STAND_S
        assert abs(ends[name][0][2] - 0.50) < 1e-12
    assert np.allclose(ends["quad_trot"][0][:2], [15.2, 0.0], atol=1e-12)
    assert np.allclose(ends["quad_lateral"][0][:2], [0.0, 2.5], atol=1e-12)
    assert abs(ends["quad_turn"][1] - (3 * math.pi / 4 - math.pi)) < 1e-12


def test_trot_in_place_first_steps():
    """T_b + 1.1 s of trotting in place: no fall, no controller failure, diagonal pairs, feet lifted clear of
    the ground, steps within σ T_sw."""
    log, m = QT.run("quad_in_place", seconds=QT.SQUAT_S + QT.STAND_S + 1.1)
    assert not m["fell"] and m["qp_failures"] == 0
    assert m["steps"] >= 3
    assert m["diagonal_fraction"] >= 0.9
    assert m["swing_clearance_min_m"] >= 0.03
    assert m["step_period_s"][1] <= 1.2 * 0.25 + 1e-9
    assert m["roll_pitch_max_rad"] < 0.02


def test_quad_in_place_passes(tmp_path):
    """The whole scenario from the command line: PASSED, exit 0, the outputs written."""
    out = tmp_path / "qip"
    assert QT.main("quad_in_place", ["--out", str(out)]) == 0
    m = trot_metrics.metrics(np.load(out / "log.npz"))
    assert m["passed"] and m["steps"] >= 25
    assert (out / "trot_gait.png").stat().st_size > 0


@pytest.mark.slow
def test_bench_times_the_generator_step(capsys):
    """`wbcgen bench tick --spec` on QuadISIR also times the generated legged generator step, with no
    failed step on the bench's states."""
    from sim_harness.bench import tick as bench
    from sim_harness.oracle import spec_path
    assert bench.main(["--spec", spec_path("quad_isir"), "--controller", "phwqp", "--ticks", "60",
                       "--python-ticks", "3", "--runs", "1"]) == 0
    out = capsys.readouterr().out
    assert "legged generator step [us]" in out
    assert "failed steps: 0" in out and "QP failures in the C run: 0" in out


@pytest.fixture(scope="module")
def full_runs(tmp_path_factory):
    """The three moving scenarios of thesis §5.5 at full length from the command line (exit codes, logs)."""
    runs = {}
    for name in ("quad_trot", "quad_lateral", "quad_turn"):
        out = tmp_path_factory.mktemp(name) / "out"
        rc = QT.main(name, ["--out", str(out), "--no-plots"])
        runs[name] = (rc, dict(np.load(out / "log.npz")))
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("name", ["quad_trot", "quad_lateral", "quad_turn"])
def test_moving_trots_pass_at_full_length(full_runs, name):
    """Fig. 5.11–5.23: every moving trot PASSES its thresholds (no fall or QP failure, the end point and
    yaw reached, roll/pitch small, diagonal pairs, feet clear) and its steps last T_sw to σ T_sw."""
    rc, log = full_runs[name]
    m = trot_metrics.metrics(log)
    assert rc == 0 and m["passed"], m["failed_checks"]
    sc = QT.SCENARIOS[name]
    assert m["step_period_s"][1] <= sc.sigma * sc.T_sw + float(log["period"]) + 1e-9   # Alg. 2 ends it at a tick


@pytest.mark.slow
def test_legs_return_to_their_start_posture(full_runs):
    """Thesis §5.5, S5-1: after the forward trot the robot "recovers to its beginning state ... because the
    impedance controller in (5.84) pulls the legs to the beginning state". Pinocchio's subtree CoMs of the
    legs (base axes), averaged over the last 0.5 s of trotting in place, are within 1 cm of those of the
    four-foot stance before T_b: within 3 mm, a tenth of the ±3 cm the 0.8 m/s stride swept them over (the
    feet swing λ_x ≈ 3.8 times further, (5.17))."""
    from sim_harness import oracle
    _, log = full_runs["quad_trot"]
    cm = oracle.load_control_model("quad_isir")
    t, q, v = log["t"], log["q"], log["v"]

    def legs(i):
        return np.array([p for p, _, _ in oracle.leg_measurements(cm, q[i], v[i])])

    start = legs(int(np.searchsorted(t, float(log["T_b"])) - 1))
    cruise = np.array([legs(i) for i in np.flatnonzero((t > 10.0) & (t < 10.5))[::5]])
    end = np.array([legs(i) for i in np.flatnonzero(t > t[-1] - 0.5)[::5]]).mean(axis=0)
    assert np.abs(cruise - start)[:, :, 0].max() > 0.025       # the legs did swing far from it
    assert np.abs(end - start)[:, :2].max() < 0.003
