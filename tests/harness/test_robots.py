"""The three thesis robots: URDF (Pinocchio) and MJCF (MuJoCo) describe the same multibody system,
robot.toml is consistent with them, and the numbers match the thesis (W. Du 2020).

Mapping Pinocchio <-> MuJoCo (docs/design.md §3):
  Pinocchio q = [p (3, world), quat (x, y, z, w), joints],  continuous joint -> (cos, sin)
            v = [v_b (3, base frame), w_b (3, base frame), joint rates]
  MuJoCo qpos = [p (3, world), quat (w, x, y, z), hinge angles]
         qvel = [v (3, world), w (3, base frame), hinge rates]
  so qvel_mj = T v_pin with T = blkdiag(R_wb, I3, I) and M_pin = T^T M_mj T.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from codegen.spec import load_spec

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

from conftest import REPO as ROOT  # noqa: E402
ROBOTS_DIR = os.path.join(ROOT, "robots")
NAMES = ["towr_isir", "towr_isir_arm", "quad_isir"]


def spec(name):
    return load_spec(os.path.join(ROBOTS_DIR, name, "robot.toml"))


def load(name):
    s = spec(name)
    model = pin.buildModelFromUrdf(s.urdf, pin.JointModelFreeFlyer())
    mj = mujoco.MjModel.from_xml_path(s.mjcf)
    return s, model, mj


@pytest.fixture(scope="module", params=NAMES)
def robot(request):
    return (request.param,) + load(request.param)


def pin_joint_names(model):
    return [model.names[i] for i in range(2, model.njoints)]


def mj_joint_names(mj):
    return [mj.joint(i).name for i in range(1, mj.njnt)]


def full_mass_matrix(mj, mjd):
    """Dense M after mj_forward; mj_fullM(m, d, dst) in MuJoCo 4.x, mj_fullM(m, dst, d.qM) in 3.x."""
    M = np.zeros((mj.nv, mj.nv))
    if hasattr(mjd, "qM"):
        mujoco.mj_fullM(mj, M, mjd.qM)
    else:
        mujoco.mj_fullM(mj, mjd, M)
    return M


def random_state(model, mj, rng, coupled=()):
    """A random state as (q_pin, v_pin, qpos_mj, qvel_mj, T)."""
    names = pin_joint_names(model)
    ang = {}
    for i, n in enumerate(names, start=2):
        jm = model.joints[i]
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        if jm.nq == 2:  # continuous
            ang[n] = rng.uniform(-math.pi, math.pi)
        else:
            ang[n] = rng.uniform(lo, hi)
    for j, m, r in coupled:
        ang[j] = r * ang[m]
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)  # (x, y, z, w)
    pos = rng.uniform(-1, 1, 3)
    q = np.zeros(model.nq)
    q[:3], q[3:7] = pos, quat
    for i, n in enumerate(names, start=2):
        jm = model.joints[i]
        if jm.nq == 2:
            q[jm.idx_q : jm.idx_q + 2] = [math.cos(ang[n]), math.sin(ang[n])]
        else:
            q[jm.idx_q] = ang[n]
    v = rng.normal(size=model.nv)
    qpos = np.concatenate([pos, [quat[3], quat[0], quat[1], quat[2]], [ang[n] for n in names]])
    R = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
    T = np.eye(model.nv)
    T[:3, :3] = R
    qvel = T @ v
    return q, v, qpos, qvel, T


# ------------------------------------------------------------------------------------------------
# URDF <-> MJCF equivalence
# ------------------------------------------------------------------------------------------------
def test_sizes_and_joint_order(robot):
    name, s, model, mj = robot
    n_expect = {"towr_isir": 22, "towr_isir_arm": 28, "quad_isir": 22}[name]
    assert model.nv == mj.nv == n_expect
    n_cont = sum(1 for i in range(2, model.njoints) if model.joints[i].nq == 2)
    assert model.nq == mj.nq + n_cont  # (cos, sin) per continuous joint, quat 4 in both
    assert pin_joint_names(model) == mj_joint_names(mj)
    assert mj.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and mj.joint(0).name == "root"
    assert mj.body(mj.jnt_bodyid[0]).name == "base_link"
    assert model.frames[model.getFrameId("base_link")].parentJoint == 1  # free-flyer body


def test_total_mass_and_body_inertias(robot):
    name, s, model, mj = robot
    m_pin = sum(model.inertias[i].mass for i in range(model.njoints))
    assert abs(m_pin - mj.body_mass.sum()) < 1e-9 * m_pin
    # per moving body: mass equal (Pinocchio merges fixed links into their parent joint body)
    for i in range(1, model.njoints):
        jn = model.names[i]
        bid = mj.jnt_bodyid[mj.joint("root" if jn == "root_joint" else jn).id]
        sub = [b for b in range(mj.nbody) if b == bid or _welded_to(mj, b, bid)]
        assert abs(model.inertias[i].mass - sum(mj.body_mass[b] for b in sub)) < 1e-9


def _welded_to(mj, b, bid):
    """True if body b is attached to bid through joint-less bodies only."""
    while b != 0 and mj.body_jntnum[b] == 0:
        b = mj.body_parentid[b]
        if b == bid:
            return True
    return False


def test_mass_matrix_equal_at_random_states(robot):
    name, s, model, mj = robot
    data, mjd = model.createData(), mujoco.MjData(mj)
    rng = np.random.default_rng(1234)
    coupled = [(c.joint, c.master, c.ratio) for c in s.couplings]
    for k in range(8):
        q, v, qpos, qvel, T = random_state(model, mj, rng, coupled if k % 2 else ())
        M_pin = pin.crba(model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        mjd.qpos[:], mjd.qvel[:] = qpos, qvel
        mujoco.mj_forward(mj, mjd)
        M_mj = full_mass_matrix(mj, mjd)
        M_map = T.T @ M_mj @ T
        err = np.abs(M_pin - M_map).max() / np.abs(M_pin).max()
        assert err < 1e-9, f"{name}: relative mass-matrix error {err:.2e}"
        # kinematics too: every MuJoCo body origin = the Pinocchio frame of the same link
        pin.framesForwardKinematics(model, data, q)
        for b in range(1, mj.nbody):
            fid = model.getFrameId(mj.body(b).name)
            assert np.allclose(data.oMf[fid].translation, mjd.xpos[b], atol=1e-10)
            assert np.allclose(data.oMf[fid].rotation, mjd.xmat[b].reshape(3, 3), atol=1e-10)
        # gravity, mapped: g_pin = T^T g_mj (with v != 0 the bias terms differ by T^T M_mj dT/dt v
        # because T depends on the attitude, so compare at v = 0)
        g_pin = pin.computeGeneralizedGravity(model, data, q)
        mjd.qvel[:] = 0
        mujoco.mj_forward(mj, mjd)
        assert np.allclose(g_pin, T.T @ mjd.qfrc_bias, atol=1e-8 * max(1.0, np.abs(g_pin).max()))


def test_sites_match_massless_links(robot):
    name, s, model, mj = robot
    data, mjd = model.createData(), mujoco.MjData(mj)
    rng = np.random.default_rng(7)
    q, v, qpos, qvel, T = random_state(model, mj, rng)
    pin.framesForwardKinematics(model, data, q)
    mjd.qpos[:] = qpos
    mujoco.mj_forward(mj, mjd)
    for i in range(mj.nsite):
        fid = model.getFrameId(mj.site(i).name)
        assert fid < model.nframes
        assert np.allclose(data.oMf[fid].translation, mjd.site_xpos[i], atol=1e-10)


def test_urdf_inertials_physical(robot):
    name, s, model, mj = robot
    for i in range(1, model.njoints):
        I = model.inertias[i].inertia
        ev = np.linalg.eigvalsh(I)
        assert ev.min() > 0
        a, b, c = sorted(ev)
        assert a + b >= c - 1e-12  # triangle inequality
    for b in range(1, mj.nbody):
        if mj.body_mass[b] > 0:
            d = mj.body_inertia[b]
            assert d.min() > 0 and d[0] + d[1] >= d[2] - 1e-12 and d[0] + d[2] >= d[1] - 1e-12


def test_mjcf_settings(robot):
    name, s, model, mj = robot
    assert mj.opt.timestep == 0.001
    assert mj.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert np.all(mj.dof_armature == 0) and np.all(mj.dof_damping == 0)
    nu = {"towr_isir": 16, "towr_isir_arm": 22, "quad_isir": 12}[name]
    assert mj.nu == nu
    for a in range(mj.nu):
        jn = mj.joint(mj.actuator_trnid[a, 0]).name
        jid = model.getJointId(jn)
        eff = model.effortLimit[model.joints[jid].idx_v]
        assert np.allclose(mj.actuator_ctrlrange[a], [-eff, eff]) and eff > 0
    # joint ranges equal the URDF limits (revolute joints)
    for j in range(1, mj.njnt):
        jm = model.joints[model.getJointId(mj.joint(j).name)]
        if jm.nq == 1:
            assert mj.jnt_limited[j]
            assert np.allclose(mj.jnt_range[j], [model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]])
        else:
            assert not mj.jnt_limited[j]


# ------------------------------------------------------------------------------------------------
# robot.toml
# ------------------------------------------------------------------------------------------------
def test_spec_references_exist(robot):
    name, s, model, mj = robot
    assert s.name == name and s.name.isidentifier()
    frames = {model.frames[i].name for i in range(model.nframes)}
    joints = set(pin_joint_names(model))
    for fr in s.frames:
        assert fr in frames, fr
    assert len(s.contacts) == 4
    for c in s.contacts:
        assert c.frame in frames
        if c.type == "wheel":
            assert c.wheel_joint in joints and abs(c.radius - 0.075) < 1e-12
            jm = model.joints[model.getJointId(c.wheel_joint)]
            # the wheel link frame is the child of the wheel joint, axis given in that frame
            assert model.frames[model.getFrameId(c.frame)].parentJoint == model.getJointId(c.wheel_joint)
            assert np.allclose(mj.jnt_axis[mj.joint(c.wheel_joint).id], c.axis)
            assert jm.nq == 2  # continuous
        else:
            assert c.type == "point"
    for c in s.couplings:
        assert c.joint in joints and c.master in joints
    assert 0.1 < s.friction < 2.0
    # stand configuration covers every joint and lies inside the limits
    qs = s.q_stand
    assert set(qs) == joints
    for jn, val in qs.items():
        jm = model.joints[model.getJointId(jn)]
        if jm.nq == 1:
            assert model.lowerPositionLimit[jm.idx_q] <= val <= model.upperPositionLimit[jm.idx_q], jn
    for c in s.couplings:
        assert abs(qs[c.joint] - c.ratio * qs[c.master]) < 1e-9


def stand_q(model, s):
    qs = s.q_stand
    q = pin.neutral(model)
    q[2] = s.base_height
    for jn, val in qs.items():
        jm = model.joints[model.getJointId(jn)]
        if jm.nq == 2:
            q[jm.idx_q : jm.idx_q + 2] = [math.cos(val), math.sin(val)]
        else:
            q[jm.idx_q] = val
    return q


def test_stand_keyframe_touches_ground(robot):
    name, s, model, mj = robot
    d = mujoco.MjData(mj)
    k = mj.key("stand").id
    mujoco.mj_resetDataKeyframe(mj, d, k)
    mujoco.mj_forward(mj, d)
    # keyframe == robot.toml nominal posture
    names = mj_joint_names(mj)
    qs = s.q_stand
    assert np.allclose(d.qpos[7:], [qs[n] for n in names], atol=1e-9)
    assert abs(d.qpos[2] - s.base_height) < 1e-9
    # lowest point of each contact geom (wheel cylinder / foot sphere) within 2 mm of the plane
    lows = []
    floor = mj.geom("floor").id
    for g in range(mj.ngeom):
        if (g == floor or mj.geom_contype[g] == 0 or mj.geom_bodyid[g] == mj.body("base_link").id
                or mj.body(mj.geom_bodyid[g]).name.startswith("arm_")):
            continue  # only wheels / feet (the torso box is a fall bumper, the arm's links and tool touch objects)
        c, R = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3)
        if mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            lows.append(c[2] - mj.geom_size[g, 0])
        elif mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            a = R[:, 2]
            r, h = mj.geom_size[g, 0], mj.geom_size[g, 1]
            lows.append(c[2] - r * math.sqrt(max(0.0, 1 - a[2] ** 2)) - h * abs(a[2]))
    assert len(lows) == 4
    assert all(abs(z) < 2e-3 for z in lows), lows
    # nominal CoM (Pinocchio) equals the spec's com_height
    data = model.createData()
    q = stand_q(model, s)
    com = pin.centerOfMass(model, data, q)
    if name == "towr_isir_arm":
        # thesis ch. 3 controls the quadruped CoM (bodies except the manipulator)
        quad = [i for i in range(1, model.njoints) if not model.names[i].startswith("arm_")]
        m = sum(model.inertias[i].mass for i in quad)
        pin.forwardKinematics(model, data, q)
        com = sum(model.inertias[i].mass * data.oMi[i].act(model.inertias[i].lever) for i in quad) / m
    assert abs(com[2] - s.com_height) < 1e-3


def test_zero_torque_sim_no_nan(robot):
    name, s, model, mj = robot
    d = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, d, mj.key("stand").id)
    for _ in range(1000):
        mujoco.mj_step(mj, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert d.qpos[2] > 0.05  # base stays above the floor (no tunnelling)


def test_joint_pd_holds_stand_within_torque_limits(robot):
    """A stiff joint PD around q_stand (torques clipped to the motor ctrlrange) keeps the robot
    standing for 2 s: the effort limits carry the robot and the MJCF coupling works."""
    name, s, model, mj = robot
    d = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, d, mj.key("stand").id)
    q0 = d.qpos.copy()
    qadr = [mj.jnt_qposadr[mj.actuator_trnid[a, 0]] for a in range(mj.nu)]
    dadr = [mj.jnt_dofadr[mj.actuator_trnid[a, 0]] for a in range(mj.nu)]
    mujoco.mj_forward(mj, d)
    Mii = np.diag(full_mass_matrix(mj, d))[dadr]
    kp, kd = 1.0e4 * Mii, 200.0 * Mii  # 100 rad/s, critically damped per joint (stable at dt = 1 ms)
    tau_max = 0.0
    for _ in range(2000):
        tau = kp * (q0[qadr] - d.qpos[qadr]) - kd * d.qvel[dadr]
        d.ctrl[:] = np.clip(tau, mj.actuator_ctrlrange[:, 0], mj.actuator_ctrlrange[:, 1])
        mujoco.mj_step(mj, d)
        tau_max = max(tau_max, float(np.max(np.abs(d.ctrl[: mj.nu]) / mj.actuator_ctrlrange[:, 1])))
    assert np.all(np.isfinite(d.qpos))
    assert abs(d.qpos[2] - q0[2]) < 0.03, (d.qpos[2], q0[2])
    assert tau_max < 1.0  # never saturated
    for c in s.couplings:
        qa = d.qpos[mj.jnt_qposadr[mj.joint(c.joint).id]]
        qm = d.qpos[mj.jnt_qposadr[mj.joint(c.master).id]]
        assert abs(qa - c.ratio * qm) < 1e-3


# ------------------------------------------------------------------------------------------------
# thesis numbers
# ------------------------------------------------------------------------------------------------
def _subtree_mass(model, root_joint):
    ids = [i for i in range(1, model.njoints) if _is_in_subtree(model, i, root_joint)]
    return sum(model.inertias[i].mass for i in ids)


def _is_in_subtree(model, i, root):
    while i > 0:
        if i == root:
            return True
        i = model.parents[i]
    return False


@pytest.mark.parametrize("name", ["towr_isir", "towr_isir_arm"])
def test_towr_numbers(name):
    s, model, mj = load(name)
    data = model.createData()
    total = sum(model.inertias[i].mass for i in range(model.njoints))
    legs = [_subtree_mass(model, model.getJointId(f"{p}_haa")) for p in ("fl", "fr", "hl", "hr")]
    for m in legs:
        assert abs(m - 8.6) <= 0.5  # thesis 2.1: leg ~8.6 kg (incl. wheel)
    if name == "towr_isir":
        assert abs(total - 100.0) <= 5.0  # thesis 2.1: ~100 kg
    else:
        arm = _subtree_mass(model, model.getJointId("arm_j1"))
        mount = model.inertias[1].mass - mj.body_mass[mj.body("base_link").id]
        assert abs(arm + mount - 7.0) <= 0.5  # thesis fig. 3.1: manipulator ~7 kg
        assert abs(total - 107.0) <= 5.0  # thesis fig. 3.1: ~107 kg
        assert model.nv - 6 == 22 and mj.nu == 22  # n = 28, 22 actuated
    # wheel diameter 150 mm
    wheel_geoms = [g for g in range(mj.ngeom) if mj.geom_contype[g] and mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
                   and not mj.body(mj.geom_bodyid[g]).name.startswith("arm_")]
    assert len(wheel_geoms) == 4 and np.allclose(mj.geom_size[wheel_geoms, 0], 0.075)
    # envelope at stand: length ~1.06 m, width ~0.55 m (+-3 cm), ch. 3 CoM height 0.4735 m (+-5 mm)
    q = stand_q(model, s)
    mjd = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, mjd, mj.key("stand").id)
    mujoco.mj_forward(mj, mjd)
    xs, ys = [], []
    for g in wheel_geoms:
        c = mjd.geom_xpos[g]
        xs += [c[0] - 0.075, c[0] + 0.075]
        ys += [c[1] - 0.025, c[1] + 0.025]
    assert abs((max(xs) - min(xs)) - 1.06) < 0.03
    assert abs((max(ys) - min(ys)) - 0.55) < 0.03
    assert abs(s.com_height - 0.4735) < 5e-3
    # M configuration: knees above the hips, height ~0.8 m at the knee housing (+-5 cm)
    pin.framesForwardKinematics(model, data, q)
    for p in ("fl", "fr", "hl", "hr"):
        knee = data.oMf[model.getFrameId(f"{p}_shank_link")].translation
        hip = data.oMf[model.getFrameId(f"{p}_thigh_link")].translation
        assert knee[2] > hip[2]
        assert abs(knee[2] + 0.04 - 0.8) < 0.05


def test_quad_numbers():
    s, model, mj = load("quad_isir")
    data = model.createData()
    masses = {}
    for p in ("fl", "fr", "hl", "hr"):
        for part, m in (("hip_link", 1.6), ("thigh_link", 3.6), ("shank_link", 1.2), ("ankle_link", 1.2)):
            bid = mj.body(f"{p}_{part}").id
            assert mj.body_mass[bid] == pytest.approx(m, abs=1e-12)  # Table 5.1 exact
            masses[(p, part)] = m
    total = sum(model.inertias[i].mass for i in range(model.njoints))
    assert abs(total - 100.0) <= 5.0
    assert mj.neq == 4 and mj.nu == 12
    assert abs(s.base_height - 0.53) < 1e-9
    # lambda design (5.14)-(5.16): foot = lambda * leg CoM in the HAA frame, lambda ~ diag(1.164, 3.8, 3.8)
    # (thesis HAA-frame x = lateral; the other two are sagittal), for any posture obeying the coupling
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = pin.neutral(model)
        for p in ("fl", "fr", "hl", "hr"):
            for jn in ("haa", "hfe", "kfe"):
                jm = model.joints[model.getJointId(f"{p}_{jn}")]
                q[jm.idx_q] = rng.uniform(model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q])
            q[model.joints[model.getJointId(f"{p}_ankle")].idx_q] = -q[model.joints[model.getJointId(f"{p}_kfe")].idx_q]
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for p in ("fl", "fr", "hl", "hr"):
            ih = model.getJointId(f"{p}_haa")
            oMh = data.oMi[ih]
            leg = [i for i in range(1, model.njoints) if _is_in_subtree(model, i, ih)]
            m = sum(model.inertias[i].mass for i in leg)
            com_w = sum(model.inertias[i].mass * data.oMi[i].act(model.inertias[i].lever) for i in leg) / m
            com_h = oMh.actInv(com_w)
            foot_h = oMh.actInv(data.oMf[model.getFrameId(f"{p}_foot")].translation)
            lam = np.array([3.8, 7.6 / (6.0 + 1.6 / 3.0), 3.8])  # (x sagittal, y lateral = 1.1633, z sagittal)
            assert np.allclose(foot_h, lam * com_h, atol=1e-12)


def test_generator_is_reproducible(tmp_path):
    """Re-running build_robots.py reproduces the committed files byte for byte."""
    code = (
        "import sys; sys.path.insert(0, %r); import build_robots as b; b.build_all(%r)" % (ROBOTS_DIR, str(tmp_path))
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    for n in NAMES:
        for ext in ("urdf", "xml"):
            a = open(os.path.join(ROBOTS_DIR, n, f"{n}.{ext}")).read()
            b = open(os.path.join(tmp_path, n, f"{n}.{ext}")).read()
            assert a == b, f"{n}.{ext} is stale: run python robots/build_robots.py"


@pytest.mark.parametrize("name", NAMES)
def test_files_are_strict_xml(name):
    """Strict XML parsers (ElementTree, lxml in yourdfpy) accept both files (no '--' in comments...)."""
    import xml.etree.ElementTree as ET

    for ext in ("urdf", "xml"):
        ET.parse(os.path.join(ROBOTS_DIR, name, f"{name}.{ext}"))
    root = ET.parse(os.path.join(ROBOTS_DIR, name, f"{name}.urdf")).getroot()
    assert not root.findall(".//mimic") and not root.findall(".//mesh")
    for link in root.findall("link"):
        inert = link.find("inertial")
        if inert is not None:
            assert inert.find("origin") is not None and float(inert.find("mass").get("value")) > 0
    for j in root.findall("joint"):
        lim = j.find("limit")
        if j.get("type") == "revolute":
            assert all(lim.get(k) is not None for k in ("lower", "upper", "effort", "velocity"))
        elif j.get("type") == "continuous":
            assert lim.get("effort") is not None and lim.get("velocity") is not None
