"""LEG tasks (thesis (5.83)–(5.84): a swing leg's CoM relative to the base, with the tendon back to its
q_stand position) on QuadISIR in its minimal coordinates: the generated step against the oracle
(sim_harness/oracle.py) for every controller and stance set, the oracle's leg kinematics against finite
differences of Pinocchio, and the QR projector of two point feet (the support-line rotation no torque
reaches) against numpy's pseudo-inverse."""
import numpy as np
import pinocchio as pin
import pytest

from sim_harness import oracle as R
from sim_harness.ctick import CTick
from sim_harness.wbc_library import GeneratedTick

KINDS = ("pinv", "pwqp", "phqp", "phwqp")
SETS = ([1, 1, 1, 1], [0, 1, 1, 0], [1, 0, 0, 1], [1, 1, 1, 0], [0, 1, 1, 1], [1, 1, 0, 1])


@pytest.fixture(scope="module")
def cm():
    return R.load_control_model("quad_isir")


def state(cm, rng, scale=0.02):
    q = np.r_[0.0, 0.0, 0.53, 0.0, 0.0, 0.0, 1.0, cm.q_stand + scale * rng.normal(size=len(cm.q_stand))]
    return q, 0.1 * rng.normal(size=cm.pmodel.nv)


def leg_reference(cm, meas, mask, rng):
    lp = np.array([p for p, _, _ in meas.legs])
    return dict(com_pos=meas.com + 0.005 * rng.normal(size=3), com_vel=np.zeros(3), com_acc=0.1 * rng.normal(size=3),
                wheel_pos=np.zeros(0), wheel_vel=np.zeros(0), wheel_acc=np.zeros(0), base_rot=np.eye(3),
                base_omega=np.zeros(3), contact_active=np.array(mask), leg_pos=lp + 0.01 * rng.normal(size=lp.shape),
                leg_vel=0.1 * rng.normal(size=lp.shape), leg_acc=0.3 * rng.normal(size=lp.shape))


@pytest.mark.parametrize("kind", KINDS)
def test_generated_step_matches_the_oracle(cm, kind):
    """tau to 1e-8 (relative) with the swing legs' LEG tasks on, every stance set of the trot and walk."""
    gen, rc = GeneratedTick("quad_isir", kind), R.OracleController("quad_isir", kind)
    rng = np.random.default_rng(2)
    compared = 0
    for k in range(12):
        mask = SETS[k % len(SETS)]
        q, v = state(cm, rng)
        ref = leg_reference(cm, R.measure(cm, q, v), mask, rng)
        a = rc.compute(q, v, ref)
        tau, info = gen.step(q, v, ref)
        if any(a["qp_status"]):        # the oracle's QP gave up (rare on these random references): no reference
            continue
        assert not any(info["qp_status"]), info["qp_status"]
        scale = max(1.0, np.abs(a["tau"]).max())
        assert np.abs(tau - a["tau"]).max() <= 1e-8 * scale, (k, mask)
        compared += 1
    assert compared >= 9


def test_leg_task_torque_is_off_for_stance_legs(cm):
    """By default a LEG task is on only while its contact is out of the stance set: with every foot in stance
    the LEG references change nothing."""
    gen = GeneratedTick("quad_isir", "phqp")
    rng = np.random.default_rng(4)
    q, v = state(cm, rng)
    ref = leg_reference(cm, R.measure(cm, q, v), [1, 1, 1, 1], rng)
    tau0, _ = gen.step(q, v, ref)
    ref2 = dict(ref, leg_pos=ref["leg_pos"] + 0.05, leg_acc=ref["leg_acc"] + 1.0)
    tau1, _ = gen.step(q, v, ref2)
    np.testing.assert_array_equal(tau0, tau1)
    swing = dict(ref2, contact_active=np.array([0, 1, 1, 0]))
    ref_s = dict(ref, contact_active=np.array([0, 1, 1, 0]))
    assert np.abs(gen.step(q, v, swing)[0] - gen.step(q, v, ref_s)[0]).max() > 1.0


def test_oracle_leg_kinematics_against_finite_differences(cm):
    """p̃_i (the subtree CoM in the base frame), J_p v̲ and J̇_p v̲ of the oracle against central differences of
    Pinocchio's subtree CoM along a constrained motion q(t) = q ⊕ t T v̲ (the base moving too)."""
    rng = np.random.default_rng(9)
    q, v = state(cm, rng, 0.2)
    q[3:7] = [0.1, -0.05, 0.2, 1.0]
    q[3:7] /= np.linalg.norm(q[3:7])
    q, v = cm.tree(q, v)
    pm = cm.pmodel

    def p_rel(t):
        qp = pin.integrate(pm, R.pinocchio_q(cm, q), t * v)
        d = pm.createData()
        pin.centerOfMass(pm, d, qp, True)
        R_b, p_b = d.oMi[1].rotation, d.oMi[1].translation
        return [R_b.T @ (d.oMi[j].act(d.com[j]) - p_b) for j in cm.leg_joints]   # com[j]: joint j's frame

    h = 1e-4
    p0, pp, pm_ = p_rel(0.0), p_rel(h), p_rel(-h)
    vm = cm.minimal(q, v)[1]
    legs = R.measure(cm, q, v).legs
    for i, (p, J, Jdv) in enumerate(legs):
        assert np.abs(p - p0[i]).max() < 1e-12
        assert np.abs(J @ vm - (pp[i] - pm_[i]) / (2 * h)).max() < 1e-6
        assert np.abs(Jdv - (pp[i] - 2 * p0[i] + pm_[i]) / h ** 2).max() < 1e-4


def test_qr_projector_of_two_point_feet_matches_numpy(cm):
    """Two point feet leave J_c E rank-deficient (a rotation about the line through them): the QR projector
    then takes the pseudo-inverse path. A Cholesky pivot test once let a singular J_c E through in about one
    state in 60 (a torque 30 N m off); every state here must match."""
    rc, c = R.OracleController("quad_isir", "pinv"), CTick(cm, "pinv")
    rng = np.random.default_rng(5)
    off = {"leg_fl": 0, "leg_fr": 0, "leg_hl": 0, "leg_hr": 0}
    for k in range(60):
        q, v = state(cm, rng)
        meas = R.measure(cm, q, v)
        ref = dict(com_pos=meas.com, com_vel=np.zeros(3), com_acc=np.zeros(3), wheel_pos=np.zeros(0),
                   wheel_vel=np.zeros(0), wheel_acc=np.zeros(0), base_rot=np.eye(3), base_omega=np.zeros(3),
                   contact_active=np.array(SETS[1 + k % 2]), task_active=off)
        a, b = rc.compute(q, v, ref), c.compute_from_measurements(meas, q, v, ref)
        assert b["status"] == 0
        assert np.abs(a["tau"] - b["tau"]).max() <= 1e-8 * max(1.0, np.abs(a["tau"]).max()), k


def _leg_coms(cm, q):
    """Pinocchio's subtree CoMs of the four legs relative to the base origin, base axes (no wbcgen code)."""
    data = cm.pmodel.createData()
    pin.centerOfMass(cm.pmodel, data, R.pinocchio_q(cm, q), True)
    R_b, p_b = data.oMi[1].rotation, data.oMi[1].translation
    return np.array([R_b.T @ (data.oMi[j].act(data.com[j]) - p_b) for j in cm.leg_joints])


def test_leg_pair_impedance_is_the_gradient_of_its_springs(cm):
    """(5.85)–(5.86) with D = 0 and v = 0 is a spring: Γ = −∂V/∂q̲ with V = ½ Σ_rows K_axis e², the six rows
    of the thesis written here from the leg CoMs of Pinocchio (swing FL, HR: the x rows pair each with the
    stance leg of its side, the y rows with that of its end, z holds the swing legs level). The gradient by
    central differences in the minimal coordinates (the couplings follow their masters)."""
    import dataclasses
    kp = np.array([500.0, 700.0, 900.0])
    cmk = dataclasses.replace(cm, control=dataclasses.replace(
        cm.control, gains={**cm.control.gains, "leg_pair_kp": kp, "leg_pair_kd": np.zeros(3)}))
    names = [c.name for c in cm.contacts]
    fl, fr, hl, hr = (names.index(x) for x in ("fl", "fr", "hl", "hr"))
    rest = cm.leg_rest

    def potential(q):
        qt, _ = cm.tree(q, np.zeros(cm.pmodel.nv))      # the coupled joints follow their masters
        p = _leg_coms(cm, qt)
        d = p - rest
        e = [(0, d[fl, 0] + d[hl, 0]), (1, d[fl, 1] + d[fr, 1]), (2, p[fl, 2] - p[hr, 2]),
             (0, d[hr, 0] + d[fr, 0]), (1, d[hr, 1] + d[hl, 1]), (2, p[hr, 2] - p[fl, 2])]
        return 0.5 * sum(kp[ax] * x * x for ax, x in e)

    rng = np.random.default_rng(5)
    q, v = state(cm, rng, scale=0.05)
    q, v = cm.tree(q, v)
    zero = np.zeros(cm.pmodel.nv)
    meas = R.in_stance(cm, R.measure(cm, q, zero), {"contact_active": [0, 1, 1, 0]})
    tau = R.leg_pair_impedance(cmk, meas, np.zeros(cm.n), {"contact_active": [0, 1, 1, 0]})
    grad = np.zeros(cm.n)
    for j in range(6, cm.n):            # the minimal joints (the base moves no leg CoM relative to the base)
        dq = np.zeros(len(q))
        dq[cm.kept_q[j + 1]] = 1e-6
        grad[j] = (potential(q + dq) - potential(q - dq)) / 2e-6
    assert np.abs(tau[:6]).max() == 0.0
    assert np.abs(tau + grad).max() <= 1e-5 * max(1.0, np.abs(grad).max())
    assert np.abs(grad).max() > 1.0                                  # the springs are stretched
    for mask in ([1, 1, 1, 1], [0, 1, 1, 1], [0, 0, 1, 1]):           # no diagonal pair swinging: off
        m = R.in_stance(cm, R.measure(cm, q, v), {"contact_active": mask})
        assert not np.any(R.leg_pair_impedance(cmk, m, v, {"contact_active": mask}))


@pytest.mark.parametrize("mask", [[1, 1, 1, 1], [0, 1, 1, 0], [1, 0, 0, 1], [0, 1, 1, 1]])
def test_table_5_3_degrees_of_freedom(cm, mask):
    """Thesis Table 5.3: mechanism 4 + contacts 3 n_st + centroidal 6 + swing legs 3 n_sw = 22 in stance,
    trot and walk, and that hierarchy fixes every one of the tree's 22 velocities: the stacked Jacobians
    (tree coordinates, all from Pinocchio: the couplings' rows, the stance feet, the centroidal momentum
    map, the swing legs' CoMs relative to the base) are square and of full rank."""
    pm = cm.pmodel
    rng = np.random.default_rng(7)
    q, v = cm.tree(*state(cm, rng))
    qp = R.pinocchio_q(cm, q)
    data = pm.createData()
    pin.computeJointJacobians(pm, data, qp)
    pin.updateFramePlacements(pm, data)
    J_m = np.zeros((len(cm.coupled), pm.nv))
    for r, (j, m, ratio) in enumerate(cm.coupled):     # q_j = ratio q_m, revolute: v index = q index - 1
        J_m[r, j - 1], J_m[r, m - 1] = 1.0, -ratio
    J_c = [pin.getFrameJacobian(pm, data, f, pin.LOCAL_WORLD_ALIGNED)[0:3]
           for i, f in enumerate(cm.contact_frames) if mask[i]]
    A_G = pin.computeCentroidalMap(pm, data, qp)
    legs = R.leg_measurements(cm, q, v)
    J_sw = [legs[i][1] for i in range(4) if not mask[i]]
    stack = np.vstack([J_m, *J_c, A_G, *J_sw])
    assert len(cm.coupled) == 4 and pm.nv == 22
    assert stack.shape == (22, 22)
    s = np.linalg.svd(stack, compute_uv=False)
    assert s[-1] > 1e-6 * s[0]
