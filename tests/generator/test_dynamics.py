"""codegen.dynamics on floats (the same code that builds the SX) against Pinocchio and against
independent identities: CRBA vs RNEA, Jacobians vs finite differences, J̇v vs finite differences."""
import numpy as np
import pinocchio as pin
import pytest

from codegen import dynamics as dyn
from codegen.check import pinocchio_q, random_state
from codegen.model import load_urdf
from urdf_factory import random_urdf


def f(a):
    return np.array(a, dtype=float)


@pytest.fixture(params=range(4))
def robot(request, write_urdf):
    path = write_urdf(random_urdf(100 + request.param, 10)[0])
    model = load_urdf(path)
    pm = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    return model, pm, pm.createData(), np.random.default_rng(request.param)


def test_crba_and_rnea_match_pinocchio(robot):
    model, pm, pd, rng = robot
    for _ in range(3):
        q, v, a = random_state(model, rng)
        qp = pinocchio_q(model, q)
        M = pin.crba(pm, pd, qp)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.allclose(f(dyn.crba(model, q)[0]), M, atol=1e-12, rtol=0)
        assert np.allclose(f(dyn.rnea(model, q, v, a)), pin.rnea(pm, pd, qp, v, a), atol=1e-11, rtol=0)


def test_crba_equals_rnea_columns(robot):
    """M e_k = RNEA(q, 0, e_k) − G(q): two algorithms, one matrix."""
    model, _, _, rng = robot
    q, _, _ = random_state(model, rng)
    zero = np.zeros(model.nv)
    G = f(dyn.rnea(model, q, zero, zero))
    M = f(dyn.crba(model, q)[0])
    for k in range(model.nv):
        e = np.eye(model.nv)[k]
        assert np.allclose(M[:, k], f(dyn.rnea(model, q, zero, e)) - G, atol=1e-12)
    assert np.allclose(M, M.T) and np.linalg.eigvalsh(M)[0] > 0


def integrate(model, q, v, dt):
    """q ⊕ v dt (base: local velocity, quaternion by the exponential map)."""
    qn = q.copy()
    R = f(dyn.base_placement(q)[0])
    qn[0:3] += R @ v[0:3] * dt
    w = v[3:6] * dt
    angle = np.linalg.norm(w)
    dq = np.r_[np.sin(angle / 2) * w / angle, np.cos(angle / 2)] if angle > 0 else np.r_[0, 0, 0, 1.0]
    x, y, z, s = q[3:7]
    a, b, c, d = dq
    qn[3:7] = [s * a + x * d + y * c - z * b, s * b - x * c + y * d + z * a,
               s * c + x * b - y * a + z * d, s * d - x * a - y * b - z * c]
    qn[7:] += v[6:] * dt
    return qn


def test_frame_jacobian_and_jdot_v_by_finite_differences(robot):
    model, _, _, rng = robot
    q, v, _ = random_state(model, rng)
    h = 1e-6
    for frame in model.frames[::3]:
        J = f(dyn.frame_jacobian(model, q, frame))
        pos = lambda qq: f(dyn.frame_placement_world(model, dyn.world_placements(model, qq), frame)[1])
        fd = (pos(integrate(model, q, v, h)) - pos(integrate(model, q, v, -h))) / (2 * h)
        assert np.allclose(J[0:3] @ v, fd, atol=1e-7)
        # classical acceleration at zero joint acceleration: d/dt (J v) along the motion with v fixed
        # in the joint and base-local coordinates
        Jn = f(dyn.frame_jacobian(model, integrate(model, q, v, h), frame))
        Jp = f(dyn.frame_jacobian(model, integrate(model, q, v, -h), frame))
        assert np.allclose(f(dyn.frame_jdot_v(model, q, v, frame)), (Jn - Jp) @ v / (2 * h), atol=1e-6)
