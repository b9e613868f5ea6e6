"""Point contacts (codegen/contacts.py): a foot sphere of radius r centred at ``offset`` in its frame, the
contact point its lowest point, J_c the velocity of the foot's material point there — against Pinocchio's
kinematics and finite differences of it (no wbcgen code in the references)."""
import os

import numpy as np
import pinocchio as pin
import pytest

from codegen.contacts import build_contact_kernel
from codegen.model import load_urdf
from codegen.spec import load_spec
from legged_specs import short_spec
from test_dynamics import integrate

RADIUS, OFFSET = 0.02, (0.012, -0.007, 0.019)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    folder = str(tmp_path_factory.mktemp("point"))
    path = short_spec("solo12", folder)
    text = open(path).read().replace("radius = 0.016", f"radius = {RADIUS}\noffset = {list(OFFSET)}")
    with open(path, "w") as fh:
        fh.write(text)
    spec = load_spec(path)
    model = load_urdf(spec.urdf)
    f = build_contact_kernel(model, "solo12", spec).function
    pm = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    return spec, model, f, pm


def state(pm, rng):
    q = np.r_[rng.normal(size=3), rng.normal(size=4), 0.5 * rng.normal(size=pm.nq - 7)]
    q[3:7] /= np.linalg.norm(q[3:7])
    return q, rng.normal(size=pm.nv)


def kernel(f, q, v):
    p, Jc, Jdv = (np.array(x) for x in f(q, v)[:3])
    return p, Jc, Jdv.ravel()


def placements(pm, spec, q):
    d = pm.createData()
    pin.framesForwardKinematics(pm, d, q)       # every joint of solo12 is revolute: our q is Pinocchio's
    return [d.oMf[pm.getFrameId(c.frame)].copy() for c in spec.contacts]


def test_point_is_the_lowest_point_of_the_sphere(setup):
    spec, _, f, pm = setup
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v = state(pm, rng)
        p = kernel(f, q, v)[0]
        for i, oMf in enumerate(placements(pm, spec, q)):
            centre = oMf.act(np.array(OFFSET))
            assert np.allclose(p[:, i], centre - [0.0, 0.0, RADIUS], atol=1e-12)


def test_jacobian_is_the_material_point_and_not_the_moving_lowest_point(setup):
    """J_c v = the velocity of the body point that is at p_c now (finite differences of Pinocchio's frame
    placement moving that point); the lowest point itself moves with the sphere centre instead, which
    differs by the roll term ω × (r e_z) — the choice of codegen/contacts.py (the foot may roll)."""
    spec, model, f, pm = setup
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(3):
        q, v = state(pm, rng)
        p, Jc, _ = kernel(f, q, v)
        now = placements(pm, spec, q)
        plus, minus = placements(pm, spec, integrate(model, q, v, h)), placements(pm, spec, integrate(model, q, v, -h))
        for i in range(len(spec.contacts)):
            body_point = now[i].actInv(p[:, i])
            fd = (plus[i].act(body_point) - minus[i].act(body_point)) / (2 * h)
            assert np.allclose(Jc[3 * i:3 * i + 3] @ v, fd, atol=1e-6)
            low = lambda M: M.act(np.array(OFFSET)) - [0.0, 0.0, RADIUS]
            fd_low = (low(plus[i]) - low(minus[i])) / (2 * h)
            d = pm.createData()
            pin.forwardKinematics(pm, d, q, v)
            pin.updateFramePlacements(pm, d)
            w = pin.getFrameVelocity(pm, d, pm.getFrameId(spec.contacts[i].frame), pin.LOCAL_WORLD_ALIGNED).angular
            assert np.allclose(fd_low, Jc[3 * i:3 * i + 3] @ v + np.cross(w, [0.0, 0.0, RADIUS]), atol=1e-6)
            assert np.linalg.norm(np.cross(w, [0.0, 0.0, RADIUS])) > 1e-3   # the two differ here


def test_jdot_v_by_finite_differences(setup):
    spec, model, f, pm = setup
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(3):
        q, v = state(pm, rng)
        _, _, Jdv = kernel(f, q, v)
        Jp, Jm = kernel(f, integrate(model, q, v, h), v)[1], kernel(f, integrate(model, q, v, -h), v)[1]
        assert np.allclose(Jdv, (Jp - Jm) @ v / (2 * h), atol=1e-5)


def test_radius_zero_is_the_frame_origin(tmp_path):
    """No radius and no offset: the frame origin and its translational Jacobian (Pinocchio's)."""
    path = short_spec("solo12", str(tmp_path))
    text = open(path).read().replace("radius = 0.016\n", "")
    with open(path, "w") as fh:
        fh.write(text)
    spec = load_spec(path)
    f = build_contact_kernel(load_urdf(spec.urdf), "solo12", spec).function
    pm = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    q, v = state(pm, np.random.default_rng(3))
    p, Jc, _ = kernel(f, q, v)
    d = pm.createData()
    pin.computeJointJacobians(pm, d, q)
    pin.updateFramePlacements(pm, d)
    for i, c in enumerate(spec.contacts):
        fid = pm.getFrameId(c.frame)
        assert np.allclose(p[:, i], d.oMf[fid].translation, atol=1e-12)
        assert np.allclose(Jc[3 * i:3 * i + 3], pin.getFrameJacobian(pm, d, fid, pin.LOCAL_WORLD_ALIGNED)[0:3],
                           atol=1e-12)
    assert os.path.isfile(spec.urdf)
