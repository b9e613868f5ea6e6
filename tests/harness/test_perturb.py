"""sim_harness/perturb.py: the payload is the rigid-body sum MuJoCo itself computes for a welded point mass;
the draws are deterministic and inside their ranges; the other model changes land where they should; the
encoder noise has its standard deviation and the delay gives the torque of the tick before."""
import dataclasses
import os
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from sim_harness import perturb as P
from sim_harness.mujoco_robot import MujocoRobot, robot_spec


def _full_mass_matrix(m, d) -> np.ndarray:
    """M column by column (mj_mulM: the same in every MuJoCo version, whatever its storage of M)."""
    M, e, col = np.zeros((m.nv, m.nv)), np.zeros(m.nv), np.zeros(m.nv)
    for i in range(m.nv):
        e[:] = 0.0
        e[i] = 1.0
        mujoco.mj_mulM(m, d, col, e)
        M[:, i] = col
    return M


def test_point_mass_equals_a_welded_body_in_mujoco():
    """add_point_mass on the base gives the joint-space inertia (mj_fullM) and CoM that MuJoCo computes for
    the same MJCF with a massless-inertia child body welded to the base at the same point."""
    spec = robot_spec("towr_isir")
    root = ET.parse(spec.mjcf).getroot()
    m0 = mujoco.MjModel.from_xml_path(spec.mjcf)
    base = int(m0.jnt_bodyid[0])
    mass, offset = 7.3, np.array([0.021, -0.013, 0.017])
    point = m0.body_ipos[base] + offset
    body = next(b for b in root.iter("body") if b.get("name") == m0.body(base).name)
    child = ET.SubElement(body, "body", name="payload", pos=" ".join(f"{x:.17g}" for x in point))
    ET.SubElement(child, "inertial", pos="0 0 0", mass=f"{mass:.17g}", diaginertia="1e-12 1e-12 1e-12")
    xml = ET.tostring(root, encoding="unicode")
    cwd = os.getcwd()
    os.chdir(os.path.dirname(spec.mjcf))   # the MJCF's relative asset paths
    try:
        ref = mujoco.MjModel.from_xml_string(xml)
    finally:
        os.chdir(cwd)
    ours = mujoco.MjModel.from_xml_path(spec.mjcf)
    P.add_point_mass(ours, base, mass, offset)
    mujoco.mj_setConst(ours, mujoco.MjData(ours))   # as perturb.apply: the subtree masses, from the new masses
    rng = np.random.default_rng(3)
    for _ in range(3):
        qpos = m0.qpos0.copy()
        qpos[3:7] = rng.normal(size=4)
        qpos[3:7] /= np.linalg.norm(qpos[3:7])
        qpos[7:] += rng.uniform(-0.5, 0.5, m0.nq - 7)
        out = []
        for m in (ref, ours):
            d = mujoco.MjData(m)
            d.qpos[:] = qpos
            mujoco.mj_forward(m, d)
            out.append((_full_mass_matrix(m, d), d.subtree_com[base].copy()))
        assert np.allclose(out[0][0], out[1][0], rtol=0, atol=1e-9 * np.abs(out[0][0]).max())
        assert np.allclose(out[0][1], out[1][1], rtol=0, atol=1e-12)


def test_draws_are_deterministic_and_in_their_ranges():
    r = P.Ranges()
    robot = MujocoRobot("towr_isir")
    mass = float(np.sum(robot.model.body_mass))
    for seed in range(40):
        p = P.draw(seed, r, "towr_isir", 20.0)
        assert p.as_dict() == P.draw(seed, r, "towr_isir", 20.0).as_dict()
        assert 0 <= p.payload_kg <= r.payload_frac * mass
        assert np.linalg.norm(p.payload_offset) <= r.payload_offset_m + 1e-15
        assert all(abs(f - 1) <= r.mass_scale for f in p.mass_factors.values())
        assert set(p.mass_factors) == {robot.model.body(b).name for b in range(1, robot.model.nbody)
                                       if robot.model.body_mass[b] > 0}
        assert r.friction[0] <= p.friction <= r.friction[1]
        assert set(p.motor_factors) == set(robot.actuated_joints)
        assert all(abs(f - 1) <= r.motor_scale for f in p.motor_factors.values())
        assert p.delay in (0, 1) and len(p.pushes) <= r.max_pushes
        for t0, dur, f in p.pushes:
            assert 1.0 <= t0 <= 20.0 - 2.0 - dur and dur == r.push_duration_s
            assert np.linalg.norm(f) <= r.push_max_n and f[2] == 0.0
    seen = [P.draw(s, r, "towr_isir", 20.0) for s in range(40)]
    assert len({p.payload_kg for p in seen}) == 40 and {p.delay for p in seen} == {0, 1}
    assert 5 <= sum(bool(p.pushes) for p in seen) <= 35


def test_apply_changes_the_simulated_robot_only_as_drawn():
    r = P.Ranges()
    p = P.draw(5, r, "towr_isir", 20.0)
    nominal, robot = MujocoRobot("towr_isir"), MujocoRobot("towr_isir")
    P.apply(p, robot)
    m0, m = nominal.model, robot.model
    base = robot.base_body
    expected_mass = sum(m0.body_mass[m0.body(b).id] * f for b, f in p.mass_factors.items()) + p.payload_kg
    assert np.sum(m.body_mass) == pytest.approx(expected_mass, rel=1e-12)
    assert robot.total_mass == pytest.approx(expected_mass, rel=1e-12)
    for b, f in p.mass_factors.items():
        i = m.body(b).id
        if i != base:
            assert m.body_mass[i] == pytest.approx(m0.body_mass[i] * f, rel=1e-14)
            assert np.allclose(m.body_inertia[i], m0.body_inertia[i] * f, rtol=1e-14)
    assert np.all(m.geom_friction[:, 0] == p.friction)
    assert np.array_equal(m.geom_friction[:, 1:], m0.geom_friction[:, 1:])
    for j, f in p.motor_factors.items():
        a = robot.actuator_of[j]
        assert m.actuator_gear[a, 0] == pytest.approx(m0.actuator_gear[a, 0] * f, rel=1e-15)


def test_sensing_noise_and_delay():
    p = P.draw(2, dataclasses.replace(P.Ranges(), max_delay=0), "towr_isir", 20.0)
    p = dataclasses.replace(p, delay=1, q_noise=1e-3, v_noise=2e-2)
    nq, nv = 23, 22
    s = P.Sensing(p, nq, nv, 3)
    q, v = np.zeros(nq), np.zeros(nv)
    dq = np.array([s.read(q, v)[0] for _ in range(3000)])
    dv = np.array([s.read(q, v)[1] for _ in range(3000)])
    assert np.all(dq[:, :7] == 0) and np.all(dv[:, :6] == 0)       # the base state is left exact
    assert np.std(dq[:, 7:]) == pytest.approx(1e-3, rel=0.05)
    assert np.std(dv[:, 6:]) == pytest.approx(2e-2, rel=0.05)
    taus = [np.full(3, float(k)) for k in range(1, 5)]
    out = [s.write(t) for t in taus]
    assert np.all(out[0] == 0) and all(np.array_equal(out[k], taus[k - 1]) for k in range(1, 4))
    none = P.Sensing(None, nq, nv, 3)
    assert none.read(q, v)[0] is q and none.write(taus[0]) is taus[0]
