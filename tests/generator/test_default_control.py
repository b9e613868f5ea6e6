"""codegen/default_control.py and the short robot.toml: the defaults of a spec of [robot], [[contacts]] and
[nominal.q_stand] only, checked against Pinocchio (base height, task inertias) and the spec's rules
(every default can be overridden; errors stay one line)."""
import numpy as np
import pinocchio as pin
import pytest

from codegen.default_control import GRAVITY
from codegen.errors import WbcgenError
from codegen.spec import load_control, load_spec
from conftest import REPO
from legged_specs import ROBOTS, short_spec


@pytest.fixture(scope="module", params=("solo12", "go1"))
def short(request, tmp_path_factory):
    return request.param, short_spec(request.param, str(tmp_path_factory.mktemp("spec")))


def stand_data(spec):
    pm = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    q = pin.neutral(pm)
    for name, x in spec.q_stand.items():
        q[pm.joints[pm.getJointId(name)].idx_q] = x
    d = pm.createData()
    pin.framesForwardKinematics(pm, d, q)
    return pm, d, q


def test_base_height_puts_the_lowest_contact_on_the_ground(short):
    name, path = short
    spec = load_spec(path)
    pm, d, _ = stand_data(spec)
    radius = ROBOTS[name][3]
    lowest = min(d.oMf[pm.getFrameId(c.frame)].translation[2] - radius for c in spec.contacts)
    assert spec.base_height == pytest.approx(-lowest, abs=1e-12)
    assert spec.default_controller and spec.has_controller


def test_default_hierarchy(short):
    _, path = short
    control = load_control(load_spec(path))
    assert [(t.type, t.level) for t in control.tasks] == [("com", 1), ("orientation", 1)] + [("swing", 2)] * 4
    assert [t.contact for t in control.tasks if t.type == "swing"] == [c.name for c in load_spec(path).contacts]
    assert control.controller == "phqp" and control.period == 0.002 and control.friction == 0.7
    assert control.internal_forces


def test_gains_follow_the_rule_on_pinocchio_inertias(short):
    """com_kp = m ω_G², ω_G = 2 √(g / l); orientation_kp = diag(Λ_o) ω_o², Λ_o the base-orientation task
    inertia with every foot held, computed here with Pinocchio; every damping critical (k_d = 2 √(k_p Λ))."""
    _, path = short
    spec = load_spec(path)
    g = load_control(spec).gains
    pm, d, q = stand_data(spec)
    mass = pin.computeTotalMass(pm)
    com = pin.centerOfMass(pm, pm.createData(), q)
    radius = next(c.radius for c in spec.contacts)
    lowest = min(d.oMf[pm.getFrameId(c.frame)].translation[2] - radius for c in spec.contacts)
    w_G = 2.0 * np.sqrt(GRAVITY / (com[2] - lowest))
    assert np.allclose(g["com_kp"], mass * w_G ** 2, rtol=1e-9)
    assert np.allclose(g["com_kd"], 2 * mass * w_G, rtol=1e-9)
    # the orientation task's inertia, contacts held (the feet's material points at their spheres' bottoms)
    data = pm.createData()
    M = pin.crba(pm, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    pin.computeJointJacobians(pm, data, q)
    pin.updateFramePlacements(pm, data)
    rows = []
    for c in spec.contacts:
        fid = pm.getFrameId(c.frame)
        J6 = pin.getFrameJacobian(pm, data, fid, pin.LOCAL_WORLD_ALIGNED)
        rows.append(J6[0:3] - pin.skew(np.array([0.0, 0.0, -c.radius])) @ J6[3:6])
    Jc = np.vstack(rows)
    Minv = np.linalg.inv(M)
    N = np.eye(pm.nv) - Minv @ Jc.T @ np.linalg.inv(Jc @ Minv @ Jc.T) @ Jc
    Jo = np.zeros((3, pm.nv))
    Jo[:, 3:6] = np.eye(3)
    L = np.linalg.inv(Jo @ N @ Minv @ Jo.T)
    w_o = np.sqrt(g["orientation_kp"] / np.diag(L))
    assert np.allclose(w_o, w_o[0], rtol=1e-6)                       # one frequency for the three axes
    assert w_o[0] <= 2 * w_G * (1 + 1e-9)                             # 2 ω_G, or lower (the cap)
    assert np.allclose(g["orientation_kd"], 2 * np.sqrt(g["orientation_kp"] * np.diag(L)), rtol=1e-6)
    assert np.max(g["orientation_kd"]) * 0.002 / np.min(np.linalg.eigvalsh(L)) <= 0.5 + 1e-9
    # swing: the smallest eigenvalue of any foot's task inertia, the other feet held
    lam = []
    for i in range(len(rows)):
        others = np.vstack([r for j, r in enumerate(rows) if j != i])
        No = np.eye(pm.nv) - Minv @ others.T @ np.linalg.inv(others @ Minv @ others.T) @ others
        lam.append(np.min(np.linalg.eigvalsh(np.linalg.inv(rows[i] @ No @ Minv @ rows[i].T))))
    lam_s = min(lam)
    assert np.allclose(g["swing_kd"], 2 * np.sqrt(g["swing_kp"] * lam_s), rtol=1e-6)
    assert np.allclose(np.sqrt(g["swing_kp"] / lam_s), 2 * w_G, rtol=1e-6)
    assert np.all(g["base_rot_kp"] == 0) and np.all(g["wheel_rel_kp"] == 0) and g["limit_kp"][0] == 0


def test_rule_on_towr_isir_is_its_hand_tuned_order(tmp_path):
    """The rule applied to TowrISIR (its [gains] taken away) lands within 10 % of the hand-tuned CoM gains."""
    text = open(f"{REPO}/robots/towr_isir/robot.toml").read()
    head = text.split("[control]")[0].replace('urdf = "towr_isir.urdf"', f'urdf = "{REPO}/robots/towr_isir/towr_isir.urdf"')
    head = head.replace('mjcf = "towr_isir.xml"', "")
    path = tmp_path / "robot.toml"
    path.write_text(head)
    spec = load_spec(str(path))
    g = load_control(spec).gains
    assert g["com_kp"][0] == pytest.approx(9000.0, rel=0.1)
    assert g["com_kd"][0] == pytest.approx(1900.0, rel=0.1)
    assert [t.type for t in load_control(spec).tasks] == ["com", "orientation", "wheels"]
    assert spec.base_height == pytest.approx(0.44119273431, abs=1e-9)   # its robot.toml [nominal]


def test_every_default_can_be_overridden(short, tmp_path):
    name, path = short
    base = load_control(load_spec(path))
    text = open(path).read()
    over = tmp_path / "over.toml"
    over.write_text(text.replace("[nominal.q_stand]", "[nominal]\nbase_height = 0.5\n[nominal.q_stand]")
                    + "[control]\ncontroller = \"pwqp\"\nperiod = 0.001\ninternal_forces = false\n"
                    "[limits]\nfriction = 0.9\n[gains]\ncom_kp = [1.0, 2.0, 3.0]\n")
    spec = load_spec(str(over))
    c = load_control(spec)
    assert (c.controller, c.period, c.internal_forces, c.friction) == ("pwqp", 0.001, False, 0.9)
    assert list(c.gains["com_kp"]) == [1.0, 2.0, 3.0]
    assert np.array_equal(c.gains["com_kd"], base.gains["com_kd"])   # the others keep the rule
    assert spec.base_height == 0.5
    tasks = tmp_path / "tasks.toml"
    tasks.write_text(text + '[[tasks]]\nname = "c"\ntype = "com"\nlevel = 1\n')
    assert [t.name for t in load_control(load_spec(str(tasks))).tasks] == ["c"]


@pytest.mark.parametrize("extra, where", [
    ('[[tasks]]\nname = "s"\ntype = "swing"\nlevel = 1\ncontact = "nope"\n', "tasks[0].contact"),
    ('[[tasks]]\nname = "s"\ntype = "swing"\nlevel = 1\ncontact = "fl_foot"\n'
     '[[tasks]]\nname = "t"\ntype = "swing"\nlevel = 1\ncontact = "fl_foot"\n', "tasks[1].contact"),
    ('[control]\ninternal_forces = 1\n', "control.internal_forces"),
])
def test_errors_are_one_line(tmp_path, extra, where):
    path = short_spec("go1", str(tmp_path))
    with open(path, "a") as fh:
        fh.write(extra)
    with pytest.raises(WbcgenError) as e:
        load_control(load_spec(path))
    msg = str(e.value)
    assert where in msg and "\n" not in msg


def test_offset_must_be_three_numbers(tmp_path):
    path = short_spec("go1", str(tmp_path))
    text = open(path).read().replace("radius = 0.02", "radius = 0.02\noffset = [0.0, 1.0]", 1)
    with open(path, "w") as fh:
        fh.write(text)
    with pytest.raises(WbcgenError, match=r"contacts\[0\].offset: must be 3 numbers"):
        load_spec(path)
