"""The ch. 3 arm scenarios (sim_harness/arm_scenarios.py): the end-effector references against finite
differences and an independent rigid-body motion of the base, the metrics on hand-made logs, and the three
scenarios at full length in MuJoCo with the generated C in the loop against their thresholds."""
import numpy as np
import pinocchio as pin
import pytest

from sim_harness import arm_scenarios as A
from sim_harness import metrics, run, scenarios
from sim_harness.mujoco_robot import MujocoRobot, quat_xyzw_to_R


def test_ee_plan_rests_on_its_keyframes_and_is_c2():
    keys = [(0.0, (0.5, 0.0, 0.45)), (1.0, (0.5, 0.0, 0.45)), (2.0, (0.55, 0.4, 0.3)), (3.5, (0.2, -0.1, 0.6))]
    plan = A.EEPlan(keys, wipe=(1.5, 3.2, 0.06, 0.5))
    for t, p in keys[1:]:
        if not 1.5 < t < 3.2:
            assert np.allclose(plan(t)[0], p, atol=1e-15)
            assert np.allclose(plan(t)[1], 0.0, atol=1e-12)
    h = 1e-6
    for t in np.linspace(0.01, 3.6, 400):
        (a, da, _), (p, dp, ddp), (b, db, _) = plan(t - h), plan(t), plan(t + h)
        assert np.allclose((b - a) / (2 * h), dp, atol=1e-6), t
        assert np.allclose((db - da) / (2 * h), ddp, atol=1e-4), t
    with pytest.raises(ValueError):
        A.EEPlan([(1.0, (0, 0, 0)), (1.0, (1, 0, 0))])


def test_world_reference_follows_the_base_like_a_rigid_attachment():
    """The world reference of a base-fixed point is p_b + R_b p: its velocity must be the derivative of
    that point along the base's own motion (the base moved by its twist with Pinocchio's exp map)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        R = pin.exp3(rng.normal(size=3))
        quat = pin.Quaternion(R).coeffs()                         # x, y, z, w
        q = np.r_[rng.normal(size=3), quat, np.zeros(22)]
        v = np.r_[rng.normal(size=6), np.zeros(22)]              # base-frame linear and angular velocity
        p_rel, dp_rel = rng.normal(size=3), rng.normal(size=3)
        R_rel = pin.exp3(rng.normal(size=3))
        ref = A.world_reference(q, v, R_rel, p_rel, dp_rel, np.zeros(3))
        assert np.allclose(ref["arm_pos"], q[0:3] + quat_xyzw_to_R(q[3:7]) @ p_rel)
        assert np.allclose(ref["arm_rot"], R @ R_rel)
        h = 1e-6
        pts = []
        for s in (-h, h):
            Rs = R @ pin.exp3(v[3:6] * s)                        # body-frame angular velocity
            ps = q[0:3] + R @ v[0:3] * s
            pts.append(ps + Rs @ (p_rel + dp_rel * s))
        assert np.allclose((pts[1] - pts[0]) / (2 * h), ref["arm_vel"][0:3], atol=1e-6)
        assert np.allclose(ref["arm_vel"][3:6], R @ v[3:6])


def _log(t, fn, ee_err=0.0):
    K = t.size
    return {"t": t, "ee_fn": fn[:, None], "body_fn": np.zeros((K, 1)),
            "ee_rel": np.full((K, 3), ee_err), "ee_rel_ref": np.zeros((K, 3))}


def test_ee_metrics_count_contact_and_force_inside_the_windows():
    t = np.arange(0.0, 10.0, 0.002)
    fn = np.where((t > 2.0) & (t < 4.0), 20.0, 0.0)
    fn[(t > 3.0) & (t < 3.2)] = 0.0                       # a 0.2 s lift-off inside the window
    fn[(t > 6.0) & (t < 6.1)] = 90.0                      # a knock outside it
    m = A.ee_metrics(_log(t, fn, ee_err=0.01), [(2.0, 4.0)])
    assert abs(m["ee_contact_fraction"][0] - 0.9) < 0.005
    assert m["ee_force_N"][1] == 20.0 and abs(m["ee_force_N"][0] - 18.0) < 0.1
    assert m["ee_force_outside_max_N"] == 90.0
    assert abs(m["ee_pos_rms_err_m"] - 0.01 * np.sqrt(3)) < 1e-12
    failed = metrics.failed_checks({**m, "fell": False}, {"ee_contact_fraction": 0.95, "ee_force_outside_max_N": 50.0})
    assert len(failed) == 2


def test_the_controlled_com_is_pinocchios_quadruped_com():
    """MujocoRobot.com() of towr_isir_arm: the CoM of the bodies outside the arm (thesis (3.3)), as
    Pinocchio computes it on the model without the arm's subtree."""
    from sim_harness import oracle as O
    cm = O.load_control_model(A.ROBOT)
    r = MujocoRobot(A.ROBOT)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, v = r.state()
        q[7:] += rng.uniform(-0.3, 0.3, q.size - 7)
        v = rng.normal(size=v.size)
        r.set_state(q, v)
        data = cm.pquad.createData()
        qp = O.pinocchio_q(cm, q)
        c = pin.centerOfMass(cm.pquad, data, qp, v)
        assert np.allclose(c, r.com(), atol=1e-10)
        assert np.allclose(data.vcom[0], r.com_vel(), atol=1e-9)


@pytest.mark.parametrize("name", sorted(A.REGISTRY))
@pytest.mark.slow
def test_arm_scenario_full_length(name, tmp_path):
    """Each scenario's thresholds (metrics.THRESHOLDS[name]) at full length with the generated C motion
    generator and controller in the loop: no fall, no QP failure, the end effector in contact through its
    window without hammering, nothing else of the robot touching the world."""
    scn = scenarios.get(name)
    ctrl = run.make_controller(scn.controller, scn.robot, scn.period, scn.generator, scn.profile)
    m = run.run(scn, ctrl, out_dir=str(tmp_path), plots=False)
    assert m["passed"], m["failed_checks"]
    assert m["sim_seconds"] >= scn.seconds - 0.01
    log = np.load(tmp_path / "log.npz")
    inside = np.zeros(log["t"].size, bool)
    for t0, t1 in scn.windows:
        inside |= (log["t"] >= t0) & (log["t"] <= t1)
    assert np.mean(log["ee_fn"][inside, 0] > 0) >= 0.9
    if name == "arm_door":
        assert np.max(log["door_angle"]) > 0.5
    if name == "arm_handrail":       # it squatted under the desk, the parked arm below it
        assert np.max(log["com_rel_z_ref"]) > log["com_rel_z_ref"][0] + 0.002
