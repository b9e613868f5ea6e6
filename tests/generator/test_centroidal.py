"""codegen.centroidal on floats: Pinocchio's Ag, dAg·v, Ig, CoM, and the thesis' identities."""
import os

import numpy as np
import pinocchio as pin
import pytest

from codegen import centroidal as cen
from codegen import dynamics as dyn
from codegen.check import pinocchio_q, random_state
from codegen.model import load_urdf
from urdf_factory import random_urdf

from conftest import REPO  # noqa: E402


def f(a):
    return np.array(a, dtype=float)


@pytest.mark.parametrize("seed", range(4))
def test_centroidal_quantities_match_pinocchio(write_urdf, seed):
    path = write_urdf(random_urdf(200 + seed, 10)[0])
    model = load_urdf(path)
    pm = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    pd = pm.createData()
    rng = np.random.default_rng(seed)
    q, v, _ = random_state(model, rng)
    qp = pinocchio_q(model, q)
    Ag = pin.computeCentroidalMap(pm, pd, qp)
    assert np.allclose(f(cen.centroidal_map(model, q)), Ag, atol=1e-12)
    assert np.allclose(f(cen.com(model, q)), pin.centerOfMass(pm, pd, qp), atol=1e-12)
    pin.computeCentroidalMomentumTimeVariation(pm, pd, qp, v, np.zeros(model.nv))
    assert np.allclose(f(cen.centroidal_bias(model, q, v)), pd.dhg.vector, atol=1e-11)
    pin.ccrba(pm, pd, qp, v)
    assert np.allclose(f(cen.centroidal_inertia(model, q)), pd.Ig.matrix(), atol=1e-12)
    assert np.allclose(f(cen.centroidal_jacobian(model, q)), np.linalg.solve(pd.Ig.matrix(), Ag), atol=1e-10)


@pytest.mark.parametrize("seed", range(3))
def test_centroidal_identities(write_urdf, seed):
    """A_G v is the momentum: its linear part is m ṗ_G (finite differences of the CoM), J_G's first rows
    are the CoM Jacobian, and the base columns of J_G^lin are the base's CoM-velocity map."""
    model = load_urdf(write_urdf(random_urdf(300 + seed, 9)[0]))
    rng = np.random.default_rng(seed)
    q, v, _ = random_state(model, rng)
    from test_dynamics import integrate
    h = 1e-6
    pdot = (f(cen.com(model, integrate(model, q, v, h))) - f(cen.com(model, integrate(model, q, v, -h)))) / (2 * h)
    A = f(cen.centroidal_map(model, q))
    assert np.allclose(A[0:3] @ v, model.total_mass * pdot, atol=1e-6)
    assert np.allclose(f(cen.centroidal_jacobian(model, q))[0:3] @ v, pdot, atol=1e-7)
    # d/dt (A_G v) at zero acceleration = Ȧ_G v
    An = f(cen.centroidal_map(model, integrate(model, q, v, h)))
    Ap = f(cen.centroidal_map(model, integrate(model, q, v, -h)))
    assert np.allclose(f(cen.centroidal_bias(model, q, v)), (An - Ap) @ v / (2 * h), atol=1e-5)
    # (2.34) with M from CRBA equals the sum over bodies of the momenta (2.30), via RNEA's base rows
    M = f(dyn.crba(model, q)[0])
    assert np.allclose(M[0:6] @ v, f(dyn.rnea(model, q, np.zeros(model.nv), v, gravity=None))[0:6], atol=1e-11)


def test_table_4_1_recursions_match_pinocchio():
    """Table 4.1(a)/(b): Q_r q̇_r, Q_r q̈_r (the legs' share of the centroidal momentum and its rate)
    and ¹X_Gᵀ B (the velocity-product part, Ȧ_G v) against Pinocchio's Ag and dhg."""
    from sim_harness import motion_oracle as MR
    from sim_harness import oracle as R
    cm = R.load_control_model("towr_isir")
    model = load_urdf(os.path.join(REPO, "robots", "towr_isir", "towr_isir.urdf"))
    _, legs, _ = MR.joint_groups(cm)
    rng = np.random.default_rng(4)
    for _ in range(5):
        quat = rng.normal(size=4)
        q = np.r_[rng.normal(size=3), quat / np.linalg.norm(quat), cm.q_stand + 0.3 * rng.normal(size=cm.n - 6)]
        v, qd = rng.normal(size=cm.n), rng.normal(size=cm.n)
        qp = R.pinocchio_q(cm, q)
        d = cm.pmodel.createData()
        A = pin.computeCentroidalMap(cm.pmodel, d, qp)
        pin.computeCentroidalMomentumTimeVariation(cm.pmodel, d, qp, v, np.zeros(cm.n))
        a = np.array(cen.leg_momentum(model, list(q), list(qd), set(legs)), float)
        Qr, B = cen.leg_momentum_rate(model, list(q), list(v), list(qd), set(legs))
        assert np.allclose(a, A[:, legs] @ qd[legs], atol=1e-12)
        assert np.allclose(np.array(Qr, float), A[:, legs] @ qd[legs], atol=1e-12)
        assert np.allclose(np.array(B, float), d.dhg.vector, atol=1e-11)
