"""sim_harness/urdf_mjcf.py: the MJCF built from a URDF + robot.toml, cross-checked against Pinocchio (mass
matrix, frame placements), the URDF text itself (motor ranges) and MuJoCo's own collision detection
(the stand keyframe)."""
import glob
import math
import os
import sys
import xml.etree.ElementTree as ET
import xml.sax.saxutils

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

from codegen.spec import load_spec
from sim_harness.urdf_mjcf import mjcf_from_spec, stand_base_height

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
STEPS_05S = 1000          # 0.5 s at the builder's default 0.5 ms step
FEET_SOLO = ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")
FEET_GO1 = ("FL_foot", "FR_foot", "RL_foot", "RR_foot")


def _example_urdf(relpath: str) -> str:
    hits = glob.glob(os.path.join(sys.prefix, "lib", "python3*", "site-packages", "cmeel.prefix", "share",
                                  "example-robot-data", "robots", relpath))
    if not hits:
        pytest.skip(f"example-robot-data does not ship {relpath} in this venv (pip install example-robot-data)")
    return hits[0]


def _toml(tmp_path, name, urdf, feet, radius, offset, q_stand) -> str:
    lines = ["[robot]", f'name = "{name}"', f"urdf = {urdf!r}", ""]
    for foot, cname in zip(feet, ("fl", "fr", "hl", "hr")):
        lines += ["[[contacts]]", f'name = "{cname}"', 'type = "point"', f'frame = "{foot}"',
                  f"radius = {radius}", f"offset = {list(offset)}", ""]
    lines += ["[nominal.q_stand]"] + [f"{j} = {x}" for j, x in q_stand.items()]
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _solo12(tmp_path):
    urdf = _example_urdf("solo_description/robots/solo12.urdf")
    q = {}
    for leg, s in (("FL", 1), ("FR", 1), ("HL", -1), ("HR", -1)):
        q[f"{leg}_HFE"], q[f"{leg}_KFE"] = 0.8 * s, -1.6 * s
    # the sphere centre 5 mm above the FOOT frame exercises the offset
    return load_spec(_toml(tmp_path, "solo12", urdf, FEET_SOLO, 0.016, (0.0, 0.0, 0.005), q))


def _go1(tmp_path):
    urdf = _example_urdf("go1_description/urdf/go1.urdf")
    q = {}
    for leg in ("FL", "FR", "RL", "RR"):
        q[f"{leg}_thigh_joint"], q[f"{leg}_calf_joint"] = 0.8, -1.5
    return load_spec(_toml(tmp_path, "go1", urdf, FEET_GO1, 0.02, (0.0, 0.0, 0.0), q))


def _towr(tmp_path):
    return load_spec(os.path.join(REPO, "robots", "towr_isir", "robot.toml"))


def _quad_isir(tmp_path):
    return load_spec(os.path.join(REPO, "robots", "quad_isir", "robot.toml"))


ROBOTS = {"solo12": _solo12, "go1": _go1, "towr_isir": _towr, "quad_isir": _quad_isir}


@pytest.fixture(params=sorted(ROBOTS))
def built(request, tmp_path):
    spec = ROBOTS[request.param](tmp_path)
    xml = mjcf_from_spec(spec)
    return spec, xml, mujoco.MjModel.from_xml_string(xml)


def _pin_model(urdf):
    return pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())


def _random_state(pm, m, rng):
    """A random Pinocchio q (quat x, y, z, w; continuous joints as cos, sin) and the same MuJoCo qpos
    (quat w, x, y, z; every hinge one angle), joints matched by name."""
    q = np.zeros(pm.nq)
    qpos = np.zeros(m.nq)
    q[:3] = qpos[:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    q[3:7] = quat
    qpos[3:7] = quat[[3, 0, 1, 2]]
    for jid in range(2, pm.njoints):
        name, j = pm.names[jid], pm.joints[jid]
        lo, hi = pm.lowerPositionLimit[j.idx_q], pm.upperPositionLimit[j.idx_q]
        a = rng.uniform(max(lo, -math.pi), min(hi, math.pi)) if j.nq == 1 else rng.uniform(-math.pi, math.pi)
        q[j.idx_q:j.idx_q + j.nq] = (a,) if j.nq == 1 else (math.cos(a), math.sin(a))
        qpos[m.joint(name).qposadr[0]] = a
    return q, qpos


def _velocity_map(pm, m, R):
    """S (nv×nv), v_mj = S v_pin: MuJoCo's free joint takes the base linear velocity in the world frame
    (R v_b), the angular one in the base frame as Pinocchio does; joints permuted by name."""
    S = np.zeros((m.nv, pm.nv))
    S[:3, :3] = R
    S[3:6, 3:6] = np.eye(3)
    for jid in range(2, pm.njoints):
        S[m.joint(pm.names[jid]).dofadr[0], pm.joints[jid].idx_v] = 1.0
    return S


def _mass_matrices(pm, m, q, qpos):
    pd, d = pm.createData(), mujoco.MjData(m)
    Mp = pin.crba(pm, pd, q)
    Mp = np.triu(Mp) + np.triu(Mp, 1).T
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    Mm = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, Mm)
    R = pin.Quaternion(q[3:7]).toRotationMatrix()   # Quaternion(vec4) reads (x, y, z, w)
    return Mm, Mp, _velocity_map(pm, m, R)


def test_mass_matrix_equals_pinocchio(built):
    """M_mj = S M_pin Sᵀ at 6 random states, to 1e-9 relative (MuJoCo's fullinertia eigen-decomposition
    and the recursions round at ~1e-15; none of these robots has a massless body)."""
    spec, _, m = built
    pm = _pin_model(spec.urdf)
    assert m.nv == pm.nv
    rng = np.random.default_rng(7)
    for _ in range(6):
        q, qpos = _random_state(pm, m, rng)
        Mm, Mp, S = _mass_matrices(pm, m, q, qpos)
        expected = S @ Mp @ S.T
        assert np.linalg.norm(Mm - expected) <= 1e-9 * np.linalg.norm(expected)


def test_frames_are_sites_or_bodies_at_pinocchio_placements(built):
    """Every Pinocchio frame is an MJCF site or body at the same world placement (1e-10 m, 1e-10 in R),
    and each contact_<name> site is at Pinocchio's frame placement ∘ offset."""
    spec, _, m = built
    pm = _pin_model(spec.urdf)
    pd, d = pm.createData(), mujoco.MjData(m)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, qpos = _random_state(pm, m, rng)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        pin.framesForwardKinematics(pm, pd, q)
        for fid, f in enumerate(pm.frames):
            if f.name == "universe":
                continue
            X = pd.oMf[fid]
            if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f.name) >= 0:
                p, Rm = d.site(f.name).xpos, d.site(f.name).xmat.reshape(3, 3)
            else:
                p, Rm = d.body(f.name).xpos, d.body(f.name).xmat.reshape(3, 3)   # KeyError: missing frame
            np.testing.assert_allclose(p, X.translation, atol=1e-10, err_msg=f.name)
            np.testing.assert_allclose(Rm, X.rotation, atol=1e-10, err_msg=f.name)
        for c in spec.contacts:
            X = pd.oMf[pm.getFrameId(c.frame)]
            expected = X.rotation @ np.array(c.offset if c.type == "point" else (0.0, 0.0, 0.0)) + X.translation
            np.testing.assert_allclose(d.site(f"contact_{c.name}").xpos, expected, atol=1e-10, err_msg=c.name)


def _urdf_efforts(urdf):
    root = ET.parse(urdf).getroot()
    return {j.get("name"): float(j.find("limit").get("effort")) for j in root.findall("joint")
            if j.get("type") in ("revolute", "continuous", "prismatic")}


def test_motors_and_couplings(built):
    """A motor per actuated joint, ctrlrange = ±<limit effort> read from the URDF text, gear 1; a coupled
    joint has no motor and a joint equality q[joint] = ratio q[master] instead."""
    spec, _, m = built
    efforts = _urdf_efforts(spec.urdf)
    coupled = {c.joint: c for c in spec.couplings}
    motors = {m.actuator(i).name: i for i in range(m.nu)}
    assert set(motors) == set(efforts) - set(coupled)
    for name, i in motors.items():
        assert m.joint(int(m.actuator_trnid[i, 0])).name == name
        assert m.actuator_ctrllimited[i]
        np.testing.assert_array_equal(m.actuator_ctrlrange[i], [-efforts[name], efforts[name]])
        assert m.actuator_gear[i, 0] == 1.0
    assert m.neq == len(coupled)
    for k in range(m.neq):
        c = coupled[m.joint(int(m.eq_obj1id[k])).name]
        assert m.eq_type[k] == mujoco.mjtEq.mjEQ_JOINT
        assert m.joint(int(m.eq_obj2id[k])).name == c.master
        np.testing.assert_array_equal(m.eq_data[k, :5], [0.0, c.ratio, 0.0, 0.0, 0.0])


def _lowest_z(m, d, g):
    """Lowest world z of a sphere or cylinder geom (from MuJoCo's own geom pose)."""
    z, r = d.geom_xpos[g][2], m.geom_size[g][0]
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
        return z - r
    assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
    az = d.geom_xmat[g].reshape(3, 3)[2, 2]
    return z - r * math.sqrt(max(0.0, 1 - az * az)) - m.geom_size[g][1] * abs(az)


def test_stand_keyframe_touches_the_floor_and_steps(built):
    """At keyframe "stand" every contact geom's lowest point is on z = 0 (1e-9 m; these postures are
    left/right and front/hind symmetric, so all feet touch) and MuJoCo's collider finds each contact–floor
    pair at distance ~0; the joints are at q_stand; 0.5 s of zero torque keeps qpos finite."""
    spec, _, m = built
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    for j, x in spec.q_stand.items():
        assert d.qpos[m.joint(j).qposadr[0]] == x
    np.testing.assert_array_equal(d.qpos[3:7], [1, 0, 0, 0])
    floor = m.geom("floor").id
    geoms = [m.geom(f"contact_{c.name}").id for c in spec.contacts]
    m.geom_margin[geoms] = 1e-6     # report pairs within 1 µm, so an exact touch is listed
    mujoco.mj_forward(m, d)
    lows = [_lowest_z(m, d, g) for g in geoms]
    assert abs(min(lows)) <= 1e-9
    assert max(abs(z) for z in lows) <= 1e-9
    touching = {int(d.contact.geom[i][0] + d.contact.geom[i][1] - floor) for i in range(d.ncon)
                if floor in d.contact.geom[i] and abs(d.contact.dist[i]) < 1e-8}
    assert touching == set(geoms)
    assert {int(g) for i in range(d.ncon) for g in d.contact.geom[i]} <= set(geoms) | {floor}
    if spec.base_height is not None:   # the robot.toml's own number (towr_isir)
        assert abs(stand_base_height(spec) - spec.base_height) <= 1e-9
        assert abs(d.qpos[2] - spec.base_height) <= 1e-9
    m.geom_margin[geoms] = 0.0
    for _ in range(STEPS_05S):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0


def test_only_contacts_collide(built):
    """The floor and the spec's contact geoms are the only colliding geoms; the floor is the only world geom."""
    spec, _, m = built
    colliding = {m.geom(g).name for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]}
    assert colliding == {"floor"} | {f"contact_{c.name}" for c in spec.contacts}
    assert [m.geom(g).name for g in range(m.ngeom) if m.geom_bodyid[g] == 0] == ["floor"]
    assert m.geom("floor").friction[0] == 1.0
    assert all(m.geom(f"contact_{c.name}").friction[0] == 1.0 for c in spec.contacts)
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and m.joint(0).name == "root_joint"


SMALL_URDF = """<?xml version="1.0"?>
<robot name="small">
  <link name="{base}">
    <inertial><origin xyz="0.01 0 0.02" rpy="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial>
    <visual><geometry><mesh filename="package://no_such_package/meshes/base.stl"/></geometry></visual>
    <collision><geometry><mesh filename="package://no_such_package/meshes/base.dae" scale="1 1 1"/></geometry></collision>
  </link>
  <link name="{leg}">
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0005"/></inertial>
    <visual><geometry><mesh filename="package://no_such_package/meshes/leg.stl"/></geometry></visual>
  </link>
  <link name="{tip}"/>
  <link name="{foot}"/>
  <joint name="{hip}" type="revolute">
    <parent link="{base}"/><child link="{leg}"/><origin xyz="0.1 0.05 0" rpy="0.1 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="7.5" velocity="10"/>
  </joint>
  <joint name="{knee}" type="continuous">
    <parent link="{leg}"/><child link="{tip}"/><origin xyz="0 0 -0.2"/><axis xyz="1 0 0"/>
    <limit effort="0" velocity="10"/>
  </joint>
  <joint name="{foot_joint}" type="fixed">
    <parent link="{tip}"/><child link="{foot}"/><origin xyz="0 0 -0.05"/>
  </joint>
</robot>
"""
PLAIN = dict(base="base", leg="leg", tip="tip", foot="foot", hip="hip", knee="knee", foot_joint="foot_fixed")
# names with every XML special character (written escaped in the URDF, so the raw names reach the builder)
HOSTILE_RAW = dict(base="b&a<s>e", leg='l"e\'g', tip="t<i>p&", foot="f&oo<t\"/>", hip="h\"ip&<",
                   knee="k'ne>e", foot_joint="]]>&f")
MASSLESS = "tip"


def _escape(s):
    return xml.sax.saxutils.escape(s, {'"': "&quot;", "'": "&apos;"})


def _small_spec(tmp_path, names):
    urdf = tmp_path / "small.urdf"
    urdf.write_text(SMALL_URDF.format(**{k: _escape(v) for k, v in names.items()}))
    toml = tmp_path / "robot.toml"
    frame = names["foot"].replace("\\", "\\\\").replace('"', '\\"')
    toml.write_text(f'[robot]\nname = "small"\nurdf = "small.urdf"\n\n[[contacts]]\nname = "f"\ntype = "point"\n'
                    f'frame = "{frame}"\nradius = 0.0\n')
    return load_spec(str(toml))


def test_missing_package_meshes_and_a_massless_body(tmp_path):
    """package:// meshes that do not exist still give a loadable model (no mesh is read). The massless
    'tip' body (continuous joint) carries the documented 1e-6 kg / 1e-10 kg m² placeholder: M equals
    Pinocchio's with that same inertia put on its joint to 1e-9 relative; the contact of radius 0 is a
    0.01 m sphere; the joint of effort 0 gets the documented ±100 N m motor range."""
    spec = _small_spec(tmp_path, PLAIN)
    m = mujoco.MjModel.from_xml_string(mjcf_from_spec(spec))
    assert m.body("tip").mass[0] == 1e-6
    assert m.geom("contact_f").size[0] == 0.01
    np.testing.assert_array_equal(m.actuator("knee").ctrlrange, [-100.0, 100.0])
    pm = _pin_model(spec.urdf)
    pm.inertias[pm.getJointId("knee")] = pin.Inertia(1e-6, np.zeros(3), 1e-10 * np.eye(3))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qpos = _random_state(pm, m, rng)
        Mm, Mp, S = _mass_matrices(pm, m, q, qpos)
        expected = S @ Mp @ S.T
        assert np.linalg.norm(Mm - expected) <= 1e-9 * np.linalg.norm(expected)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    assert abs(d.geom("contact_f").xpos[2] - 0.01) <= 1e-12   # the default radius, on the floor


def test_xml_special_characters_in_names(tmp_path):
    """URDF names holding & < > " ' and ]]> reach MuJoCo unchanged as body, joint, site and motor names."""
    spec = _small_spec(tmp_path, HOSTILE_RAW)
    xml = mjcf_from_spec(spec)
    ET.fromstring(xml)   # well-formed
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.body(HOSTILE_RAW["base"]).id == 1
    assert m.body(HOSTILE_RAW["leg"]).parentid[0] == 1
    assert m.body(HOSTILE_RAW["tip"]).parentid[0] == m.body(HOSTILE_RAW["leg"]).id
    for j in ("hip", "knee"):
        assert m.joint(HOSTILE_RAW[j]).id >= 1
        assert m.actuator(HOSTILE_RAW[j]).trnid[0] == m.joint(HOSTILE_RAW[j]).id
    for s in ("foot", "foot_joint"):
        assert m.site(HOSTILE_RAW[s]).bodyid[0] == m.body(HOSTILE_RAW["tip"]).id
    np.testing.assert_array_equal(m.actuator(HOSTILE_RAW["hip"]).ctrlrange, [-7.5, 7.5])
