"""The ch. 4 motion generators (codegen/motion.py, runtime_c/src/wbc_motion.c, NAME_wbc_motion).

Oracles: the Pinocchio reference of the same systems (sim_harness/motion_oracle.py) for the
generated C, and — independent of both — Pinocchio kinematics differentiated numerically along the
generated motion for each block row of the Ω system (momentum model, wheel-centre constraint, contact
constraint, references), at the velocity and at the acceleration level.
"""
import numpy as np
import pinocchio as pin
import pytest

from sim_harness import motion_oracle as MR
from sim_harness import oracle as R
from sim_harness.wbc_library import GeneratedMotion

ROBOTS = ["towr_isir", "towr_isir_arm"]


class OracleAndC:
    """The generated C motion generators of a robot beside the oracle's control model of it."""

    def __init__(self, robot):
        self.c = GeneratedMotion(robot)
        self.cm = R.load_control_model(robot)

    def generate(self, q, v, ref, generator):
        return self.c.generate(q, v, ref, generator)


@pytest.fixture(scope="module", params=ROBOTS)
def gen(request):
    return OracleAndC(request.param)


def random_state(cm, rng):
    n = cm.n
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    q = np.r_[rng.normal(size=3) * 0.3, quat, cm.q_stand + 0.25 * rng.normal(size=n - 6)]
    return q, rng.normal(size=n)


def random_ref(cm, rng, joints=False):
    return MR.MotionRef(com_vel=rng.normal(size=2), com_acc=rng.normal(size=2), height_vel=float(rng.normal()) * 0.1,
                        height_acc=float(rng.normal()), base_omega=0.2 * rng.normal(size=3),
                        base_omega_dot=rng.normal(size=3),
                        joint_vel=rng.normal(size=cm.n - 6) if joints else None,
                        joint_acc=rng.normal(size=cm.n - 6) if joints else None)


@pytest.mark.parametrize("generator", ["wholebody", "wheel"])
def test_c_equals_pinocchio_reference(gen, generator):
    rng = np.random.default_rng(1)
    for trial in range(8):
        q, v = random_state(gen.cm, rng)
        ref = random_ref(gen.cm, rng, joints=trial % 2 == 1)
        out = gen.generate(q, v, ref, generator)
        assert out["status"] == 0, out["message"]
        Y, Yd = MR.generate(gen.cm, q, v, ref, generator)
        assert np.allclose(out["upsilon"], Y, rtol=0, atol=1e-9 * (1 + np.max(np.abs(Y))))
        assert np.allclose(out["upsilon_dot"], Yd, rtol=0, atol=1e-9 * (1 + np.max(np.abs(Yd))))
        assert out["residual_vel"] < 1e-9 and out["residual_acc"] < 1e-9


class Along:
    """Pinocchio kinematics along q(t) = q ⊕ (t v + t²/2 a), v(t) = v + t a (body velocity v + t a +
    O(t²)): central differences of any function of (q, v) give its rate under (v, a)."""

    def __init__(self, cm, q, v, a, h1=1e-6, h2=5e-5):
        self.cm, self.q, self.v, self.a, self.h1, self.h2 = cm, q, v, a, h1, h2
        self.pq = R.pinocchio_q(cm, q)

    def state(self, t):
        pm = self.cm.pmodel
        qp = pin.integrate(pm, self.pq, t * self.v + 0.5 * t * t * self.a)
        return qp, self.v + t * self.a

    def d1(self, f):
        h = self.h1
        return (f(*self.state(h)) - f(*self.state(-h))) / (2 * h)

    def d2(self, f):
        h = self.h2
        return (f(*self.state(h)) - 2 * f(*self.state(0.0)) + f(*self.state(-h))) / (h * h)


def kin(cm, qp, v=None):
    pm = cm.pmodel
    d = pm.createData()
    pin.forwardKinematics(pm, d, qp, np.zeros(pm.nv) if v is None else v)
    pin.updateFramePlacements(pm, d)
    return d


def com_rel(cm, qp, v=None):
    d = kin(cm, qp)
    c = pin.centerOfMass(cm.pquad, cm.pquad.createData(), qp)
    return d.oMi[1].rotation.T @ (c - d.oMi[1].translation)


def wheel_rel_x(cm, qp, v=None):
    d = kin(cm, qp)
    Rb, pb = d.oMi[1].rotation, d.oMi[1].translation
    return np.array([(Rb.T @ (d.oMf[f].translation - pb))[0] for c, f in zip(cm.contacts, cm.contact_frames)
                     if c.type == "wheel"])


def contact_velocity(cm, qp, v):
    """Velocity of each wheel's material point at the estimated contact (2.17): J_c v via Pinocchio."""
    pm = cm.pmodel
    d = pm.createData()
    pin.forwardKinematics(pm, d, qp, v)
    pin.computeJointJacobians(pm, d, qp)
    pin.updateFramePlacements(pm, d)
    Jc, _, _, _ = R.contact_kinematics(cm, d, qp, v)
    return Jc @ v


def momentum(cm, qp, v):
    d = cm.pquad.createData()
    return pin.computeCentroidalMomentum(cm.pquad, d, qp, v).vector.copy()   # [l; k]


@pytest.mark.parametrize("robot", ROBOTS)
def test_wholebody_solution_satisfies_every_block_row(robot):
    """(4.24)-(4.29): the velocity-level solution Y and the acceleration-level Ydot of the generated C
    satisfy the momentum model, the wheel-centre x_b constraint, the contact constraint and the
    references — each row checked on Pinocchio kinematics differentiated numerically."""
    g = OracleAndC(robot)
    cm = g.cm
    rng = np.random.default_rng(7)
    mass = sum(i.mass for i in cm.pquad.inertias)
    for _ in range(3):
        q, v = random_state(cm, rng)
        v *= 0.3                                        # moderate rates: finite differences stay accurate
        ref = random_ref(cm, rng, joints=True)
        out = g.generate(q, v, ref, "wholebody")
        assert out["status"] == 0
        Y, Yd = out["upsilon"], out["upsilon_dot"]
        vd, ad = Y[6:], Yd[6:]
        _, _, others = MR.joint_groups(cm)
        # --- velocity level: rates along q(t) = q ⊕ t vd
        along = Along(cm, q, vd, np.zeros(cm.n))
        hG = momentum(cm, along.pq, vd)
        Ibar = cm.pquad.createData()
        pin.ccrba(cm.pquad, Ibar, along.pq, vd)
        Irot = Ibar.Ig.matrix()[3:6, 3:6]
        assert np.allclose(mass * Y[0:3], hG[0:3], atol=1e-8), "momentum model, linear (4.3)"
        assert np.allclose(Irot @ Y[3:6], hG[3:6], atol=1e-8), "momentum model, angular (4.3)"
        assert np.allclose(along.d1(lambda qp, _: wheel_rel_x(cm, qp)), 0.0, atol=1e-6), "wheel centres (4.21a)"
        assert np.allclose(contact_velocity(cm, along.pq, vd), 0.0, atol=1e-9), "contacts (2.23b)"
        assert np.allclose(Y[0:2], ref.com_vel, atol=1e-9), "CoM x, y reference (4.2a)"
        assert abs(along.d1(lambda qp, _: com_rel(cm, qp))[2] - ref.height_vel) < 1e-6, "altitude (4.18a)"
        assert np.allclose(vd[3:6], ref.base_omega, atol=1e-9), "base angular reference"
        for i in others:
            assert abs(vd[i] - ref.joint_vel[i - 6]) < 1e-9
        # --- acceleration level: second rates along q ⊕ (t v + t^2/2 ad), actual v
        along = Along(cm, q, v, ad)
        assert np.allclose(along.d2(lambda qp, _: pin.centerOfMass(cm.pquad, cm.pquad.createData(), qp)), Yd[0:3],
                           atol=2e-4 * (1 + np.max(np.abs(Yd[0:3])))), "centroidal dynamics, linear (4.10)"
        kdot = along.d1(lambda qp, vv: momentum(cm, qp, vv))[3:6]
        Ibar = cm.pquad.createData()
        pin.ccrba(cm.pquad, Ibar, R.pinocchio_q(cm, q), v)
        assert np.allclose(Ibar.Ig.matrix()[3:6, 3:6] @ Yd[3:6], kdot, atol=2e-4 * (1 + np.max(np.abs(kdot)))), \
            "centroidal dynamics, angular: Ibar omegadot_G = kdot_G"
        assert np.allclose(along.d2(lambda qp, _: wheel_rel_x(cm, qp)), 0.0, atol=2e-4), "wheel centres (4.21b)"
        assert np.allclose(along.d1(lambda qp, vv: contact_velocity(cm, qp, vv)), 0.0, atol=2e-4), "contacts (2.24c)"
        assert np.allclose(Yd[0:2], ref.com_acc, atol=1e-9), "CoM x, y acceleration reference (4.29c)"
        assert abs(along.d2(lambda qp, _: com_rel(cm, qp))[2] - ref.height_acc) < 2e-4 * (1 + abs(ref.height_acc)), \
            "altitude (4.18b)"
        assert np.allclose(ad[3:6], ref.base_omega_dot, atol=1e-9)


def test_wheel_generator_is_the_constrained_least_squares_solution(gen):
    """(4.5)-(4.8), (4.11)-(4.14): the exact rows hold and the contact rows are fitted in least squares:
    A'(A Y - b) lies in the row space of C (KKT), for both levels."""
    cm = gen.cm
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v = random_state(cm, rng)
        ref = random_ref(cm, rng)
        out = gen.generate(q, v, ref, "wheel")
        C, dv, da, A, bv, ba = MR.wheel_system(cm, q, v, ref)
        for Y, d, b in ((out["upsilon"], dv, bv), (out["upsilon_dot"], da, ba)):
            assert np.allclose(C @ Y, d, atol=1e-9)
            gr = A.T @ (A @ Y - b)
            lam = np.linalg.lstsq(C.T, gr, rcond=None)[0]
            assert np.linalg.norm(C.T @ lam - gr) < 1e-8 * (1 + np.linalg.norm(gr))
        # the legs' motion is the given one (thesis: zero) and the base turns as asked
        _, legs, _ = MR.joint_groups(cm)
        assert np.allclose(out["upsilon"][[6 + i for i in legs]], 0.0, atol=1e-12)
        assert np.allclose(out["upsilon"][9:12], ref.base_omega, atol=1e-12)


def test_wheel_position_estimate_4_15(gen):
    cm = gen.cm
    rng = np.random.default_rng(5)
    q, v = random_state(cm, rng)
    out = gen.generate(q, v, random_ref(cm, rng), "wholebody")
    dt = cm.control.period
    qw = np.array([q[i + 1] for i in cm.wheel_v])
    assert np.allclose(out["wheel_pos_next"], qw + dt * out["wheel_vel"] + 0.5 * dt * dt * out["wheel_acc"], atol=1e-12)
    assert np.allclose(out["wheel_vel"], out["upsilon"][6 + np.array(cm.wheel_v)])


def test_bad_input_is_a_status(gen):
    cm = gen.cm
    rng = np.random.default_rng(9)
    q, v = random_state(cm, rng)
    ref = random_ref(cm, rng)
    for bad in ("q", "v", "ref"):
        qq, vv, rr = q.copy(), v.copy(), MR.MotionRef(**ref.__dict__)
        if bad == "q":
            qq[8] = np.nan
        elif bad == "v":
            vv[2] = np.inf
        else:
            rr.height_acc = np.nan
        out = gen.generate(qq, vv, rr, "wholebody")
        assert out["status"] == -4 and np.all(out["upsilon"] == 0) and np.all(np.isfinite(out["upsilon_dot"]))
    import ctypes as ct
    from sim_harness.wbc_library import MotionOutput, MotionReference
    o = MotionOutput()
    r = MotionReference()
    c = gen.c
    st = c.fn(q.ctypes.data_as(ct.POINTER(ct.c_double)), v.ctypes.data_as(ct.POINTER(ct.c_double)), ct.byref(r), 7,
              c.work.ctypes.data, c.work.nbytes, ct.byref(o))
    assert st == -7 and c.lib.wbc_motion_status_message(st).decode() == "unknown generator"
    st = c.fn(q.ctypes.data_as(ct.POINTER(ct.c_double)), v.ctypes.data_as(ct.POINTER(ct.c_double)), ct.byref(r), 0,
              c.work.ctypes.data, 16, ct.byref(o))
    assert st == -3


def test_altitude_jacobian_4_18a():
    """J_h of the altitude impedance (4.31) (reference.height_jacobian, mirrored by the C tick) is the
    Jacobian of p~_G[z] = e_z' R_b'(p_G - p_b): checked by differentiating Pinocchio's CoM numerically."""
    cm = R.load_control_model("towr_isir")
    rng = np.random.default_rng(11)
    for _ in range(4):
        q, v = random_state(cm, rng)
        h, J = R.height_jacobian(cm, R.measure(cm, q, v))
        along = Along(cm, q, v, np.zeros(cm.n))
        assert abs(h - com_rel(cm, along.pq)[2]) < 1e-12
        assert abs(J @ v - along.d1(lambda qp, _: com_rel(cm, qp))[2]) < 1e-7 * (1 + np.linalg.norm(v))
