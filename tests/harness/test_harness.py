"""sim_harness: state mapping MuJoCo -> our convention (vs Pinocchio), scenario references (finite
differences), contact force reading (sums to the weight), a short closed-loop run writing its outputs."""
from __future__ import annotations

import json
import math
import os
import sys

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

from sim_harness import metrics, run, scenarios  # noqa: E402
from sim_harness.mujoco_robot import MujocoRobot  # noqa: E402
from sim_harness.pd_controller import PDController, pinocchio_model, to_pinocchio_q  # noqa: E402

ROBOTS = ["towr_isir", "quad_isir"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return MujocoRobot(request.param)


def _random_mj_state(r: MujocoRobot, rng):
    m, d = r.model, r.data
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    d.qpos[:] = m.qpos0
    d.qpos[0:3] = rng.uniform(-1, 1, 3)
    d.qpos[3:7] = quat  # MuJoCo (w, x, y, z)
    for j, a in zip(r.joint_names, r.qadr):
        jid = m.joint(j).id
        lo, hi = (m.jnt_range[jid] if m.jnt_limited[jid] else (-math.pi, math.pi))
        d.qpos[a] = rng.uniform(lo, hi)
    d.qvel[:] = rng.normal(size=m.nv)
    mujoco.mj_forward(m, d)


def test_state_mapping_vs_pinocchio(robot):
    """q, v from MuJoCo, fed to Pinocchio, give MuJoCo's base pose and each contact body's position
    and velocity (LOCAL_WORLD_ALIGNED == mj_objectVelocity world-aligned at the body origin)."""
    r = robot
    model = pinocchio_model(r.name)
    data = model.createData()
    assert [model.names[i] for i in range(2, model.njoints)] == r.joint_names
    rng = np.random.default_rng(3)
    for _ in range(5):
        _random_mj_state(r, rng)
        q, v = r.state()
        assert q.shape == (r.nq,) and v.shape == (r.nv,)
        qp = to_pinocchio_q(model, q)
        pin.forwardKinematics(model, data, qp, v)
        pin.updateFramePlacements(model, data)
        fb = model.getFrameId("base_link")
        assert np.allclose(data.oMf[fb].translation, r.body_position("base_link"), atol=1e-10)
        assert np.allclose(data.oMf[fb].rotation, r.base_rotation(), atol=1e-10)
        vb = pin.getFrameVelocity(model, data, fb, pin.LOCAL_WORLD_ALIGNED)
        vb_mj = r.body_velocity_world("base_link")
        assert np.allclose(vb.linear, vb_mj[:3], atol=1e-9) and np.allclose(vb.angular, vb_mj[3:], atol=1e-9)
        for i, c in enumerate(r.contacts):
            body = r.model.body(r.contact_body[i]).name
            f = model.getFrameId(body)
            assert np.allclose(data.oMf[f].translation, r.body_position(body), atol=1e-10)
            vf = pin.getFrameVelocity(model, data, f, pin.LOCAL_WORLD_ALIGNED)
            vm = r.body_velocity_world(body)
            assert np.allclose(vf.linear, vm[:3], atol=1e-9), (body, vf.linear, vm[:3])
            assert np.allclose(vf.angular, vm[3:], atol=1e-9)
            # the contact frame itself (wheel centre / foot site)
            fc = model.getFrameId(c.frame)
            assert np.allclose(data.oMf[fc].translation, r.contact_frame_positions()[i], atol=1e-10)
        # CoM
        assert np.allclose(pin.centerOfMass(model, data, qp, v), r.com(), atol=1e-10)
        assert np.allclose(data.vcom[0], r.com_vel(), atol=1e-9)
        # round trip
        q2, v2 = q.copy(), v.copy()
        r.set_state(q2, v2)
        q3, v3 = r.state()
        assert np.allclose(q3, q2, atol=1e-12) and np.allclose(v3, v2, atol=1e-12)


@pytest.mark.parametrize("name", scenarios.names())
def test_references_smooth_and_consistent(name):
    scn = scenarios.get(name)
    r = MujocoRobot(scn.robot, terrain=scn.terrain)
    scn.start(r)
    h = 1e-5
    ts = np.concatenate([np.linspace(0.0, scn.seconds, 2001)[1:-1],
                         [t + e for t in (1.0, 2.0, 6.0, 7.0) for e in (-1e-3, 1e-3)]])
    prev, t_prev = None, None
    for t in ts:
        a, m, b = scn.reference(t - h), scn.reference(t), scn.reference(t + h)
        pairs = [("com_pos", "com_vel", "com_acc"), ("wheel_pos", "wheel_vel", "wheel_acc")]
        if "height" in m:
            pairs.append(("height", "height_vel", "height_acc"))
        for p, dp, ddp in pairs:
            assert np.allclose((np.asarray(b[p]) - a[p]) / (2 * h), m[dp], atol=1e-6), (name, t, p)
            assert np.allclose((np.asarray(b[dp]) - a[dp]) / (2 * h), m[ddp], atol=1e-4), (name, t, dp)
        for k in ("com_pos", "com_vel", "com_acc", "wheel_pos", "wheel_vel", "wheel_acc",
                  "base_rpy", "base_omega", "q_stand"):
            assert np.all(np.isfinite(m[k]))
        assert m["wheel_pos"].shape == (4,) and m["q_stand"].shape == (len(r.joint_names),)
        if prev is not None:  # continuous acceleration: bounded jerk (< 15 m/s^3) between samples
            assert np.all(np.abs(m["com_acc"] - prev["com_acc"]) < 15.0 * abs(t - t_prev) + 1e-9), (name, t)
        prev, t_prev = m, t
    ref0 = scn.reference(0.0)
    assert np.allclose(ref0["com_pos"], r.com())
    if name == "towr_roll_flat":
        end = scn.reference(scn.seconds)
        assert abs(end["com_pos"][0] - ref0["com_pos"][0] - 5.0) < 1e-12
        assert np.allclose(end["com_vel"], 0) and np.allclose(end["com_acc"], 0)
        assert abs(scn.reference(4.0)["com_vel"][0] - 1.0) < 1e-12
        assert abs(end["com_pos"][2] - ref0["com_pos"][2]) < 1e-12
        # +y wheel axis: positive spin rolls toward +x, angle = distance / radius
        assert np.allclose(end["wheel_pos"] - ref0["wheel_pos"], 5.0 / 0.075)


def test_contact_forces_sum_to_weight_at_stand():
    r = MujocoRobot("towr_isir")
    c = PDController("towr_isir")
    scn = scenarios.get("towr_stand")
    scn.start(r)
    for _ in range(500):  # 1 s at 2 ms
        q, v = r.state()
        tau, _ = c.step(q, v, scn.reference(r.time), r.time)
        r.apply(tau, c.actuated_joints)
        r.step(2)
    fn = r.contact_normal_forces()
    assert fn.shape == (4,) and np.all(fn > 0)
    assert abs(fn.sum() - r.weight) < 0.05 * r.weight, (fn, r.weight)
    assert r.other_contact_force() == 0.0  # the torso does not touch


def test_apply_clips_and_counts():
    r = MujocoRobot("towr_isir")
    joints = ["fl_haa", "fl_wfb"]
    out = r.apply([1e4, -1e4], joints)
    assert np.allclose(out, [150.0, -40.0]) and r.clip_entries == 2 and r.last_clipped == 2
    with pytest.raises(ValueError):
        r.apply([0.0], joints)


def test_push_applies_for_its_duration():
    r = MujocoRobot("towr_isir")
    r.push([0.0, 180.0, 0.0], duration=0.01)
    r.step(5)
    assert r.data.xfrc_applied[r.base_body, 1] == 180.0
    r.step(10)
    assert np.all(r.data.xfrc_applied == 0.0)


@pytest.mark.slow
def test_towr_stand_run_writes_outputs(tmp_path):
    out = tmp_path / "stand"
    m = run.run("towr_stand", PDController("towr_isir"), seconds=1.0, out_dir=str(out))
    for k in metrics.METRIC_KEYS:
        assert k in m
    disk = json.loads((out / "metrics.json").read_text())
    for k in ("fell", "com_rms_err_m", "com_max_err_m", "min_normal_force_N", "qp_failures", "tick_us_median",
              "tick_us_max", "realtime_factor", "torque_clip_fraction", "wheel_contact_fraction",
              "com_rel_height_rms_err_m", "base_tilt_max_rad"):
        assert k in disk, k
    assert disk["fell"] is False and disk["ticks"] == 500
    assert len(disk["com_rms_err_m"]) == 3 and len(disk["min_normal_force_N"]) == 4
    assert disk["com_max_err_m"] < 0.01 and min(disk["min_normal_force_N"]) > 100.0
    log = np.load(out / "log.npz")
    assert log["q"].shape == (500, 23) and log["tau"].shape == (500, 16) and log["fn"].shape == (500, 4)
    for p in disk["plots"]:
        assert (out / p).stat().st_size > 1000
    assert "overview.png" in disk["plots"]


def test_fall_is_detected():
    class Limp:
        actuated_joints = ["fl_haa"]

        def step(self, q, v, ref, t):
            return np.zeros(1), {"qp_status": [-1], "tick_us": 1.0}

    m = run.run("towr_stand", Limp(), seconds=3.0)
    assert m["fell"] and m["fell_time_s"] < 3.0 and m["qp_failures"] == m["ticks"]


def test_main_reports_missing_controller_module(tmp_path, monkeypatch, capsys):
    import sim_harness
    monkeypatch.setitem(sys.modules, "sim_harness.controllers", None)
    monkeypatch.delattr(sim_harness, "controllers", raising=False)
    assert run.main(["towr_stand", "--out", str(tmp_path), "--controller", "phqp"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sim_harness.controllers" in err[0]


def test_main_pd_cli(tmp_path, capsys):
    assert run.main(["towr_stand", "--out", str(tmp_path), "--controller", "pd", "--seconds", "0.2",
                     "--no-plots"]) == 0
    assert (tmp_path / "metrics.json").exists() and "outputs:" in capsys.readouterr().out


def test_quad_point_feet_run():
    """The harness also drives a robot without wheels (QuadISIR: foot spheres, coupled ankles)."""
    scn = scenarios.Scenario("quad_stand_test", "quad_isir", 0.5)
    c = PDController("quad_isir")
    assert "fl_ankle" not in c.actuated_joints and len(c.actuated_joints) == 12
    r = MujocoRobot("quad_isir")
    m = run.run(scn, c, robot=r)
    assert not m["fell"] and m["com_max_err_m"] < 0.01
    fn = r.contact_normal_forces()
    assert np.all(fn > 0) and abs(fn.sum() - r.weight) < 0.05 * r.weight
