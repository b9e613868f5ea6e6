"""Leg-CoM kinematics and the base + legs centroidal decomposition (codegen/leg_com.py,
sim_harness/leg_com_oracle.py) against Pinocchio's tree model — subtree CoMs and masses, the legs'
momenta, the centroidal momentum, its rate and composite inertia, frame velocities and classical
accelerations — and finite differences of them, at random states of the minimal coordinates expanded
to the tree; on QuadISIR (couplings, base CoM off the base origin) and on solo12 (no couplings)."""
import numpy as np
import pinocchio as pin
import pytest

from codegen import leg_com as lc
from codegen.mechanism import mechanism
from codegen.spec import load_spec
from legged_specs import short_spec
from sim_harness import leg_com_oracle as orc

QUAD = "robots/quad_isir/robot.toml"
H = 1e-6


class Setup:
    def __init__(self, path):
        self.spec = load_spec(path)
        self.model = self.spec.model()
        self.mech = mechanism(self.model, self.spec.couplings)
        self.lay = lc.layout(self.model, self.spec, self.mech)
        self.f = lc.build_leg_com_kernel(self.model, self.mech, self.spec.name, self.spec).function
        self.pm = pin.buildModelFromUrdf(self.spec.urdf, pin.JointModelFreeFlyer())
        assert list(self.pm.names)[2:] == [b.name for b in self.model.joints]
        assert all(j.nq == 1 for j in list(self.pm.joints)[2:])     # revolute only: our q is Pinocchio's
        self.roots = [self.pm.getJointId(self.model.bodies[g.root].name) for g in self.lay.legs]

    def state(self, rng, scale=0.5):
        """A random minimal (q̲, v̲) with joints inside their limits."""
        q = np.r_[rng.normal(size=3), rng.normal(size=4), np.zeros(self.mech.nq - 7)]
        q[3:7] /= np.linalg.norm(q[3:7])
        for k, name in enumerate(self.mech.joints):
            b = next(b for b in self.model.joints if b.name == name)
            lo, hi = max(b.lower, -2.0), min(b.upper, 2.0)
            q[7 + k] = rng.uniform(lo, hi)
        return q, scale * rng.normal(size=self.mech.nv)

    def full(self, q, v):
        return np.array(self.mech.q_full(list(q)), dtype=float), np.array(self.mech.v_full(list(v)), dtype=float)

    def out(self, q, v):
        return orc.evaluate(self.f, q, v)

    def along(self, q, v, t):
        """q̲ ⊕ v̲ t through Pinocchio's integrator on the tree (the coupling is linear, so it holds)."""
        qf, vf = self.full(q, v)
        return self.mech.q_min(pin.integrate(self.pm, qf, vf * t))

    # -- Pinocchio references (tree coordinates) --
    def contact_point_motion(self, d, c):
        """(J (3×nv), velocity, its rate at d's acceleration) of the foot's material point at the
        sphere's lowest point p_c = p_f + R_f o − r e_z (codegen/contacts.py), world axes, from Pinocchio's
        frame kinematics (``d`` after forwardKinematics with a and computeJointJacobians): the point
        moves over the sphere at ṙ = ω × R_f o, so d/dt(v_f + ω × r) = a_f + α × r + ω × ṙ."""
        fid = self.pm.getFrameId(c.frame)
        R_f = d.oMf[fid].rotation
        o = R_f @ np.asarray(c.offset)
        r = o - np.array([0.0, 0.0, c.radius])
        J6 = pin.getFrameJacobian(self.pm, d, fid, pin.LOCAL_WORLD_ALIGNED)
        vel = pin.getFrameVelocity(self.pm, d, fid, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(self.pm, d, fid, pin.LOCAL_WORLD_ALIGNED)
        J = J6[0:3] - pin.skew(r) @ J6[3:6]
        w = vel.angular
        return J, vel.linear + np.cross(w, r), acc.linear + np.cross(acc.angular, r) + np.cross(w, np.cross(w, o))

    def legs_pin(self, qf, vf):
        """Per leg: (mass, CoM in the base frame, Ī in base axes, angular momentum about its CoM in base
        axes) from Pinocchio's bodies of the leg's subtree."""
        d = self.pm.createData()
        pin.forwardKinematics(self.pm, d, qf, vf)
        oMb = d.oMi[1]
        out = []
        for jid in self.roots:
            Y, f = pin.Inertia.Zero(), pin.Force.Zero()
            for j in self.pm.subtrees[jid]:
                Y += d.oMi[j].act(self.pm.inertias[j])
                f += d.oMi[j].act(self.pm.inertias[j] * d.v[j])
            Yb = oMb.actInv(Y)
            c_w = Y.lever
            k_w = f.angular - np.cross(c_w, f.linear)
            out.append((Yb.mass, Yb.lever.copy(), Yb.inertia.copy(), oMb.rotation.T @ k_w))
        return out, oMb


@pytest.fixture(scope="module")
def quad():
    return Setup(QUAD)


@pytest.fixture(scope="module")
def solo(tmp_path_factory):
    return Setup(short_spec("solo12", str(tmp_path_factory.mktemp("leg_com"))))


@pytest.fixture(params=["quad", "solo"])
def robot(request):
    return request.getfixturevalue(request.param)


def test_legs(quad, solo):
    assert [g.name for g in quad.lay.legs] == ["fl", "fr", "hl", "hr"]
    assert all(len(g.columns) == 3 for g in quad.lay.legs + solo.lay.legs)
    assert quad.mech.nv == 18 and solo.mech.nv == 18
    assert np.linalg.norm(quad.lay.base_com) > 0.05                     # the case the thesis leaves out


def test_leg_mass_com_inertia(robot):
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, v = robot.state(rng)
        out = robot.out(q, v)
        ref, _ = robot.legs_pin(*robot.full(q, v))
        d = robot.pm.createData()
        pin.centerOfMass(robot.pm, d, robot.full(q, v)[0], True)
        for i, (m, c, I, _) in enumerate(ref):
            jid = robot.roots[i]
            assert out["m_leg"][i] == pytest.approx(d.mass[jid], abs=1e-12)
            c_sub = d.oMi[1].actInv(d.oMi[jid].act(d.com[jid]))    # data.com[j]: in joint j's frame
            assert np.allclose(out["p_leg"][:, i], c_sub, atol=1e-12)                          # (5.12)
            assert np.allclose(out["p_leg"][:, i], c, atol=1e-12)
            assert np.allclose(out["I_leg"][:, 3 * i:3 * i + 3], I, atol=1e-12)              # (5.23)


def test_scalar_generic_builders_on_floats(quad):
    """The same builders on floats give the kernel's numbers."""
    rng = np.random.default_rng(2)
    q, v = quad.state(rng)
    out = quad.out(q, v)
    qf, vf = quad.full(q, v)
    legs = lc.leg_states(quad.model, quad.lay, list(qf), list(vf))
    for i, s in enumerate(legs):
        assert np.allclose(np.array(s.J, dtype=float) @ quad.mech.T, out["J_leg"][6 * i:6 * i + 6], atol=1e-12)
        assert np.allclose(np.array(s.Jdot_v, dtype=float), out["Jdot_v_leg"][6 * i:6 * i + 6], atol=1e-12)


def test_leg_jacobian_against_pinocchio(robot):
    """J_i v̲ (5.22): [the leg CoM velocity, base axes (finite differences of Pinocchio's subtree CoM);
    Ī_i⁻¹ × the leg's angular momentum about its CoM]."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, v = robot.state(rng)
        out = robot.out(q, v)
        qf, vf = robot.full(q, v)
        ref, oMb = robot.legs_pin(qf, vf)

        def com_world(t):
            d = robot.pm.createData()
            pin.centerOfMass(robot.pm, d, pin.integrate(robot.pm, qf, vf * t), True)
            return np.array([d.oMi[j].act(d.com[j]) for j in robot.roots])   # data.com[j]: joint j's frame

        c_dot = (com_world(H) - com_world(-H)) / (2 * H)
        for i, (m, c, I, k) in enumerate(ref):
            Jv = out["J_leg"][6 * i:6 * i + 6] @ v
            assert np.allclose(Jv[0:3], oMb.rotation.T @ c_dot[i], atol=1e-7)
            assert np.allclose(Jv[3:6], np.linalg.solve(I, k), atol=1e-10)


def test_leg_jacobian_rate(robot):
    """J̇_i q̇ and J̇_i^a q̇_ai (5.26), (5.28b): central differences of J_i(q̲(t)) v̲ along the constrained
    motion q̲(t) = q̲ ⊕ v̲ t; Ī̇_i ω_i: differences of Pinocchio's Ī_i(q(t))."""
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, v = robot.state(rng)
        out = robot.out(q, v)
        qp, qm = robot.along(q, v, H), robot.along(q, v, -H)
        dJ = (robot.out(qp, v)["J_leg"] - robot.out(qm, v)["J_leg"]) / (2 * H)
        v_rel = np.r_[np.zeros(6), v[6:]]
        assert np.allclose(out["Jdot_v_leg"], dJ @ v, atol=1e-7)
        assert np.allclose(out["Jdot_v_rel"], dJ @ v_rel, atol=1e-7)
        Ip = [r[2] for r in robot.legs_pin(*robot.full(qp, v))[0]]
        Im = [r[2] for r in robot.legs_pin(*robot.full(qm, v))[0]]
        for i in range(len(robot.lay.legs)):
            w = (out["J_leg"][6 * i:6 * i + 6] @ v)[3:6]
            assert np.allclose(out["Idot_w_leg"][3 * i:3 * i + 3], (Ip[i] - Im[i]) @ w / (2 * H), atol=1e-7)


def test_whole_body(robot):
    """p̃_G (5.31b), Ī_G (5.33a), h_G (5.35): Pinocchio's CoM in the base frame, the rotational block of
    ccrba's Ig and computeCentroidalMomentum, world axes; the oracle's (5.39) from the leg outputs too."""
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, v = robot.state(rng)
        out = robot.out(q, v)
        qf, vf = robot.full(q, v)
        d = robot.pm.createData()
        pin.ccrba(robot.pm, d, qf, vf)
        pin.forwardKinematics(robot.pm, d, qf, vf)
        hg = np.r_[d.hg.linear, d.hg.angular]
        com = pin.centerOfMass(robot.pm, d, qf)
        assert np.allclose(out["p_G_base"], d.oMi[1].actInv(com), atol=1e-12)
        assert np.allclose(out["I_G"], d.Ig.inertia, atol=1e-10)
        assert np.allclose(out["h_G"], hg, atol=1e-10)
        assert np.allclose(orc.momentum(out, robot.lay, v), hg, atol=1e-10)
        assert np.allclose(out["R_b"], d.oMi[1].rotation, atol=1e-14)


def test_momentum_rate_decomposition(robot):
    """ḣ_G = ḣ_b + Σ ḣ_i (5.40)–(5.43) from the base and leg-CoM motions = Pinocchio's
    computeCentroidalMomentumTimeVariation at a = T v̲̇."""
    rng = np.random.default_rng(6)
    for _ in range(3):
        q, v = robot.state(rng)
        a = rng.normal(size=robot.mech.nv)
        out = robot.out(q, v)
        qf, vf = robot.full(q, v)
        af = robot.mech.T @ a
        d = robot.pm.createData()
        pin.computeCentroidalMomentumTimeVariation(robot.pm, d, qf, vf, af)
        assert np.allclose(orc.momentum_rate(out, robot.lay, v, a), np.r_[d.dhg.linear, d.dhg.angular], atol=1e-9)


def test_virtual_joint_maps(robot):
    """(5.29): ω̃_i = L_i p̃̇_i and ω̃̇_i = L_i p̃̈_i − Q_i, with p̃_i(t) and ω̃_i(t) from Pinocchio (base at
    rest, joints on θ + θ̇ t + θ̈ t²/2) differentiated numerically."""
    rng = np.random.default_rng(7)
    h = 1e-4
    for _ in range(3):
        q, v = robot.state(rng)
        acc = rng.normal(size=robot.mech.nv - 6)
        out = robot.out(q, v)                           # any base velocity: L_i, Q_i see the joints only

        def rel(t):
            qt = q.copy()
            qt[7:] += v[6:] * t + 0.5 * acc * t * t
            vt = np.r_[np.zeros(6), v[6:] + acc * t]
            ref, _ = robot.legs_pin(*robot.full(qt, vt))
            return [(c, np.linalg.solve(I, k)) for _, c, I, k in ref]

        r0, rp, rm = rel(0.0), rel(h), rel(-h)
        for i in range(len(robot.lay.legs)):
            L, Q = orc.virtual_joint(out, robot.lay, i)
            p_dot = (rp[i][0] - rm[i][0]) / (2 * h)
            p_ddot = (rp[i][0] - 2 * r0[i][0] + rm[i][0]) / h ** 2
            w_dot = (rp[i][1] - rm[i][1]) / (2 * h)
            assert np.allclose(L @ p_dot, r0[i][1], atol=1e-6)
            assert np.allclose(L @ p_ddot - Q, w_dot, atol=1e-5 * (1 + np.abs(w_dot).max()))
            p_dot_k, w_k = orc.relative_motion(out, robot.lay, i, v)
            assert np.allclose(p_dot_k, p_dot, atol=1e-6) and np.allclose(w_k, r0[i][1], atol=1e-10)


def test_stance_legs(robot):
    """(5.30): q̇_ai, q̈_ai from a base velocity and acceleration hold every foot still in Pinocchio's
    kinematics (frame velocity and classical acceleration, world axes)."""
    rng = np.random.default_rng(8)
    n_legs = len(robot.lay.legs)
    for _ in range(3):
        q, _ = robot.state(rng)
        v_b, a_b = rng.normal(size=6), rng.normal(size=6)
        v = np.r_[v_b, np.zeros(robot.mech.nv - 6)]
        out = robot.out(q, v)
        for i in range(n_legs):
            qd, _ = orc.stance_rates(out, robot.lay, i, v_b, a_b)
            v[list(robot.lay.legs[i].columns)] = qd
        out = robot.out(q, v)                           # J̇_c q̇ at the stance velocity
        a = np.r_[a_b, np.zeros(robot.mech.nv - 6)]
        for i in range(n_legs):
            qd, qdd = orc.stance_rates(out, robot.lay, i, v_b, a_b)
            assert np.allclose(qd, v[list(robot.lay.legs[i].columns)], atol=1e-12)
            a[list(robot.lay.legs[i].columns)] = qdd
        qf, vf = robot.full(q, v)
        d = robot.pm.createData()
        pin.computeJointJacobians(robot.pm, d, qf)
        pin.forwardKinematics(robot.pm, d, qf, vf, robot.mech.T @ a)
        pin.updateFramePlacements(robot.pm, d)
        for c in robot.spec.contacts:
            _, vel, acc = robot.contact_point_motion(d, c)
            assert np.allclose(vel, 0.0, atol=1e-10) and np.allclose(acc, 0.0, atol=1e-9)
        for i in range(n_legs):                         # (5.28)-(5.29) on the stance motion
            L, Q = orc.virtual_joint(out, robot.lay, i)
            cols = list(robot.lay.legs[i].columns)
            m = orc.stance_motion(out, robot.lay, i, v[cols], a[cols])
            assert np.allclose(L @ m["p_dot"], m["w"], atol=1e-10)
            assert np.allclose(L @ m["p_ddot"] - Q, m["w_dot"], atol=1e-9)


def test_design_relation(quad):
    """QuadISIR's design (5.14)–(5.18): foot = λ_i (p̃_i − ᵇp_i1) + ᵇp_i1 at random coupled postures, with
    Pinocchio's foot and leg CoM, and λ_i the closed form (5.18) (its (3,3) entry λ_x sin² + λ_y cos²)."""
    lam_x, lam_y, lam_z = quad.spec.raw["leg_design"]["lambda"]
    rng = np.random.default_rng(9)
    for _ in range(5):
        q, v = quad.state(rng)
        out = quad.out(q, v)
        qf, vf = quad.full(q, v)
        ref, oMb = quad.legs_pin(qf, vf)
        d = quad.pm.createData()
        pin.framesForwardKinematics(quad.pm, d, qf)
        for i, g in enumerate(quad.lay.legs):
            jid = quad.roots[i]
            th = qf[quad.pm.joints[jid].idx_q]
            c, s = np.cos(th), np.sin(th)
            lam_i = np.array([[lam_z, 0, 0], [0, lam_x * c * c + lam_y * s * s, (lam_x - lam_y) * c * s],
                              [0, (lam_x - lam_y) * c * s, lam_x * s * s + lam_y * c * c]])
            assert np.allclose(out["lambda_leg"][:, 3 * i:3 * i + 3], lam_i, atol=1e-12)
            hip = quad.pm.jointPlacements[jid].translation
            assert np.allclose(out["hip"][:, i], hip, atol=1e-15)
            foot = d.oMi[1].actInv(d.oMf[quad.pm.getFrameId(quad.spec.contacts[g.contacts[0]].frame)].translation)
            assert np.allclose(out["foot"][:, g.contacts[0]], foot, atol=1e-12)                      # (5.11)
            assert np.allclose(lam_i @ (ref[i][1] - hip) + hip, foot, atol=1e-9)                    # (5.17)


def test_foot_jacobian(robot):
    """J_foot, J̇_foot q̇ (5.30) = R_bᵀ × the contact point's Jacobian (times T) and the rate of its
    velocity at q̈ = 0, from Pinocchio's frame kinematics."""
    rng = np.random.default_rng(10)
    q, v = robot.state(rng)
    out = robot.out(q, v)
    qf, vf = robot.full(q, v)
    d = robot.pm.createData()
    pin.computeJointJacobians(robot.pm, d, qf)
    pin.forwardKinematics(robot.pm, d, qf, vf, np.zeros(robot.pm.nv))
    pin.updateFramePlacements(robot.pm, d)
    Rt = d.oMi[1].rotation.T
    for k, c in enumerate(robot.spec.contacts):
        J, _, acc = robot.contact_point_motion(d, c)
        assert np.allclose(out["J_foot"][3 * k:3 * k + 3], Rt @ J @ robot.mech.T, atol=1e-12)
        assert np.allclose(out["Jdot_v_foot"][3 * k:3 * k + 3], Rt @ acc, atol=1e-10)


def test_uncovered_joints_are_refused(tmp_path):
    """A joint outside every leg (an arm on the base) has no place in (5.35): one-line error."""
    from codegen.errors import WbcgenError
    spec = load_spec("robots/towr_isir_arm/robot.toml")
    model = spec.model()
    with pytest.raises(WbcgenError, match="in no leg"):
        lc.layout(model, spec, mechanism(model, spec.couplings))
