"""sim_harness/weight_shift.py: the schedule (pure), the command on public quadrupeds of the
example-robot-data package from a short robot.toml (closed loop, generated C in the loop, MuJoCo model
built from the URDF), and the bench of any spec."""
import json
import os

import numpy as np
import pytest

from legged_specs import short_spec
from sim_harness import weight_shift as W


def square_feet(half=0.2):
    return np.array([[half, half, 0.0], [half, -half, 0.0], [-half, half, 0.0], [-half, -half, 0.0]])


def test_schedule_lifts_every_foot_in_turn_over_the_other_feet():
    feet, com = square_feet(), np.array([0.0, 0.0, 0.3])
    s = W.Schedule(feet, com)
    dt, t, events, seen = 0.002, 0.0, [], []
    while not s.done and t < 60:
        swinging = s.phase.contact if s.phase.name in ("lower",) else -1
        # the harness's foot switch: touchdown once the reference is back at the lift-off height
        ref = s.swing_reference(t)
        touchdown = np.zeros(4, dtype=bool)
        if swinging >= 0 and ref[0][2] <= s.swing0[2]:
            touchdown[swinging] = True
        before = s.phase.name
        s.advance(t, feet, touchdown)
        if s.phase.name != before:
            events.append((s.phase.name, s.phase.contact, s.stance.copy()))
        if s.phase.name == "lift":
            seen.append(s.phase.contact)
        t += dt
    assert s.done and s.missed_touchdown is None
    names = [e[0] for e in events]
    assert names == ["shift", "lift", "hold", "lower", "settle"] * 4 + ["return"]
    for k in range(4):
        shift, lift = events[5 * k], events[5 * k + 1]
        assert shift[1] == lift[1] == k
        assert list(lift[2]) == [int(i != k) for i in range(4)]       # the lifted foot leaves the set
        assert list(events[5 * k + 4][2]) == [1, 1, 1, 1]             # and comes back on touchdown
        # the CoM target: the centroid of the other feet, inside their triangle by the reported margin
        assert np.allclose(s.targets[k], np.mean(np.delete(feet[:, :2], k, axis=0), axis=0))
        assert s.margins[k] == pytest.approx(0.2 * np.sqrt(2) / 3, rel=1e-9)   # to the diagonal edge
    assert t == pytest.approx(W.duration(4), abs=0.1)


def test_swing_reference_is_smooth_and_keeps_descending():
    s = W.Schedule(square_feet(), np.array([0.0, 0.0, 0.3]))
    s.swing0 = np.zeros(3)
    for name, t0 in (("lift", 0.0), ("hold", W.LIFT_S), ("lower", W.LIFT_S + W.HOLD_S)):
        s.phase = W.Phase(name, 0, t0)
        if name == "lift":
            p, v, a = s.swing_reference(W.LIFT_S - 1e-9)
            assert p[2] == pytest.approx(W.LIFT_M) and abs(v[2]) < 1e-6
        if name == "lower":
            p0, v0, _ = s.swing_reference(t0)
            assert p0[2] == pytest.approx(W.LIFT_M) and v0[2] == 0.0        # continuous with the hold
            p1, v1, _ = s.swing_reference(t0 + 0.3)
            assert v1[2] == pytest.approx(-W.LOWER_SPEED)                   # a constant descent
            p2, v2, _ = s.swing_reference(t0 + 10.0)
            assert p2[2] == pytest.approx(-W.LOWER_MAX_M) and v2[2] == 0.0  # and a floor far below


def run(tmp_path, robot, controller):
    spec = short_spec(robot, str(tmp_path))
    out = tmp_path / f"out_{controller}"
    rc = W.main(["--spec", spec, "--out", str(out), "--controller", controller])
    return rc, json.loads((out / "metrics.json").read_text()), out


@pytest.mark.slow
@pytest.mark.parametrize("robot, controller", [("solo12", "phqp"), ("go1", "pwqp")])
def test_weight_shift_passes_on_a_short_spec(tmp_path, robot, controller):
    """A short robot.toml of a public quadruped: stands, lifts each foot 5 cm in turn, no QP failure, no
    fall (go1's under P-WQP, solo12's under P-HQP; the other pairs run in `make demo-legged`)."""
    rc, m, out = run(tmp_path, robot, controller)
    assert rc == 0, m["failed_checks"]
    assert m["passed"] and not m["fell"] and m["qp_failures"] == 0
    assert sorted(m["lifted"]) == sorted(m["contacts"]) and len(m["contacts"]) == 4
    assert all(f > 0 for f in m["min_normal_force_N"])
    for key in ("com_max_err_m", "swing_max_err_m", "tick_us_median"):
        assert m[key] is not None
    assert (out / "weight_shift.png").stat().st_size > 10_000
    log = np.load(out / "log.npz")
    assert log["stance"].min() == 0 and log["q"].shape[1] == 19


def test_weight_shift_rejects_a_robot_without_four_point_feet(tmp_path):
    from conftest import REPO
    rc = W.main(["--spec", f"{REPO}/robots/towr_isir/robot.toml", "--out", str(tmp_path / "o"), "--seconds", "0.01"])
    assert rc == 2


def test_bench_tick_of_a_spec(tmp_path, capsys):
    """`wbcgen bench tick --spec FILE`: the generated tick of any robot against the oracle, random stance
    sets, the 20 us target line."""
    from sim_harness.bench import tick
    spec = short_spec("solo12", str(tmp_path))
    assert tick.main(["--spec", spec, "--ticks", "120", "--python-ticks", "3", "--runs", "1"]) == 0
    out = capsys.readouterr().out
    assert "solo12" in out and "stance sets drawn at random" in out and "median <= 20 us" in out
    assert "QP failures in the C run: 0" in out
    assert os.path.isfile(spec)


def test_mujoco_model_of_a_spec_has_the_generated_mass_matrix(tmp_path):
    """MujocoRobot(robot.toml) without an MJCF: the model built from the URDF, read in our convention
    (qvel = T v with T = blkdiag(R_b, 1, 1)), has M_ours = Tᵀ M_mj T equal to the generated mass matrix
    (codegen's CasADi expression, the one the C is generated from) at random states."""
    import casadi as ca
    import mujoco

    from codegen.kernels import build_kernels
    from codegen.model import load_urdf
    from sim_harness.mujoco_robot import MujocoRobot, quat_xyzw_to_R
    spec = short_spec("go1", str(tmp_path))
    robot = MujocoRobot(spec)
    model = load_urdf(robot.spec.urdf)
    mass = next(k.function for k in build_kernels(model, "go1", {}) if k.function.name() == "go1_mass_matrix")
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = np.r_[rng.normal(size=3), rng.normal(size=4), 0.4 * rng.normal(size=robot.n_joints)]
        q[3:7] /= np.linalg.norm(q[3:7])
        robot.set_state(q, np.zeros(robot.nv))
        M_mj = np.zeros((robot.model.nv, robot.model.nv))
        mujoco.mj_fullM(robot.model, robot.data, M_mj)     # MuJoCo 4: (m, d, dst)
        idx = np.r_[0:6, robot.dadr]                      # our v order in MuJoCo's dofs
        T = np.eye(robot.nv)
        T[0:3, 0:3] = quat_xyzw_to_R(q[3:7])
        M = T.T @ M_mj[np.ix_(idx, idx)] @ T
        ref = np.array(mass(ca.DM(q)))
        assert np.max(np.abs(M - ref)) <= 1e-9 * np.max(np.abs(ref))
