"""Joint couplings and the controller's minimal coordinates (codegen/mechanism.py, thesis (5.7)–(5.10),
(5.19)–(5.21)).

The generated tick kernel (codegen/tick_kernels.py) gives the model in the minimal coordinates q̲, v̲
(M̲ = TᵀMT, h̲ = Tᵀh, J T). The references here are the thesis' own full-coordinate formulas, evaluated on
Pinocchio's tree model (16 independent joints for QuadISIR) with J_m built from robot.toml by this test:
N_m = 1 − J̄_m J_m, J_{a|m} = J_a N_m, M̲ = (J_{a|m} M⁻¹ J_{a|m}ᵀ)⁻¹, … — and the tree's constrained
dynamics (the KKT system of M q̈ + h = Sᵀτ + J_mᵀλ, J_m q̈ = 0)."""
import numpy as np
import pinocchio as pin
import pytest

from codegen.mechanism import mechanism
from codegen.spec import load_control, load_spec
from codegen.tick_kernels import build_tick_kernel
from legged_specs import short_spec
from sim_harness import oracle as R

# solo12 with each knee coupled to its hip flexion (q_KFE = -2 q_HFE, the SRDF standing posture obeys it):
# another robot, another ratio, the coupled joint in the middle of the leg
SOLO_COUPLINGS = [(f"{leg}_KFE", f"{leg}_HFE", -2.0) for leg in ("FL", "FR", "HL", "HR")]


@pytest.fixture(scope="module", params=("quad_isir", "solo12_coupled"))
def robot(request, tmp_path_factory):
    """(control model of the oracle, the tick kernel as a CasADi function, the spec, its path)."""
    if request.param == "quad_isir":
        path = R.spec_path("quad_isir")
    else:
        path = short_spec("solo12", str(tmp_path_factory.mktemp("spec")), SOLO_COUPLINGS)
    spec = load_spec(path)
    model = spec.model()
    kernel = build_tick_kernel(model, spec.name, spec, load_control(spec, model)).function
    return R.load_control_model(path), kernel, spec, path


def thesis_J_m(cm, spec) -> np.ndarray:
    """(5.8): one row per coupling q_j = r q_m, +1 on the joint, -r on the master (Pinocchio's v order)."""
    pm = cm.pmodel
    J = np.zeros((len(spec.couplings), pm.nv))
    for r, c in enumerate(spec.couplings):
        J[r, pm.joints[pm.getJointId(c.joint)].idx_v] = 1.0
        J[r, pm.joints[pm.getJointId(c.master)].idx_v] = -c.ratio
    return J


def random_state(cm, rng):
    """A tree state that obeys the couplings (q and v), near standing."""
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    q = np.r_[rng.normal(size=3) * 0.2, quat, cm.q_stand + 0.2 * rng.normal(size=len(cm.q_stand))]
    v = rng.normal(size=cm.pmodel.nv)
    return cm.tree(q, v)


def kernel_outputs(kernel, cm, q, v):
    qm, vm = cm.minimal(q, v)
    out = kernel(qm, vm)
    return {kernel.name_out(i): np.array(out[i]) for i in range(kernel.n_out())}


def tree_model(cm, q, v):
    """Pinocchio's tree M, h = C + G, J_c and J̇_c q̇ of every contact (the oracle's tree measurements)."""
    meas = R._measure_tree(cm, q, v)
    return meas.M, meas.h, meas.Jc, meas.Jc_dot_v


def test_parallelogram_rows_and_the_minimal_basis():
    """(5.8) for QuadISIR: J_m rows [0 0 1 1] on each leg's (HAA, HFE, KFE, Ankle), constant; T spans
    null(J_m) and J_a T = 1 (the minimal coordinates are the base and the 12 actuated joints)."""
    spec = load_spec(R.spec_path("quad_isir"))
    model = spec.model()
    mech = mechanism(model, spec.couplings)
    assert mech.J_m.shape == (4, 22) and mech.T.shape == (22, 18)
    for leg in range(4):
        np.testing.assert_array_equal(mech.J_m[leg, 6 + 4 * leg:10 + 4 * leg], [0, 0, 1, 1])
    assert np.count_nonzero(mech.J_m) == 8
    np.testing.assert_array_equal(mech.J_m @ mech.T, np.zeros((4, 18)))
    J_a = np.eye(22)[list(mech.kept_v)]
    np.testing.assert_array_equal(J_a @ mech.T, np.eye(18))
    assert mech.joints == tuple(j for j in (b.name for b in model.joints) if not j.endswith("ankle"))


def test_minimal_model_is_the_thesis_projection(robot):
    """(5.10a–d), (5.20), (5.21): the generated M̲, h̲ = C̲ + G̲, J_{c|m} and J̇_c q̇ against the thesis'
    full-coordinate formulas on Pinocchio's tree; J̄_{a|m}ᵀ = Tᵀ; Λ_{c|m} and μ_{c|m} + ρ_{c|m} of the tree
    = those of the minimal model."""
    cm, kernel, spec, _ = robot
    J_m = thesis_J_m(cm, spec)
    n = cm.pmodel.nv
    J_a = np.eye(n)[cm.kept_v]                                   # [J_b; S] (5.9): base and actuated rows
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v = random_state(cm, rng)
        M, h, Jc, Jdv = tree_model(cm, q, v)
        Minv = np.linalg.inv(M)
        N_m = np.eye(n) - Minv @ J_m.T @ np.linalg.solve(J_m @ Minv @ J_m.T, J_m)
        J_am = J_a @ N_m
        M_bar = np.linalg.inv(J_am @ Minv @ J_am.T)                        # (5.10a)
        Jbar_amT = M_bar @ J_am @ Minv                                   # (5.10b)
        out = kernel_outputs(kernel, cm, q, v)
        Mk, hk = out["M"], out["h"].ravel()
        scale = np.abs(M_bar).max()
        assert np.abs(Mk - M_bar).max() <= 1e-10 * scale
        assert np.abs(Jbar_amT - cm.T.T).max() <= 1e-10                  # J̄_{a|m}ᵀ = Tᵀ
        assert np.abs(hk - Jbar_amT @ h).max() <= 1e-10 * max(1.0, np.abs(h).max())   # (5.10c,d)
        # contacts (5.20), (5.21)
        J_cm = Jc @ N_m
        L_cm = np.linalg.inv(J_cm @ Minv @ J_cm.T)                       # (5.21a)
        Jbar_cmT = L_cm @ J_cm @ Minv                                    # (5.21b)
        mu_rho = Jbar_cmT @ h - L_cm @ Jdv                               # (5.21c) + (5.21d)
        Jck, Jdvk = out["Jc"], out["Jc_dot_v"].ravel()
        assert np.abs(Jck - Jc @ cm.T).max() <= 1e-10 * max(1.0, np.abs(Jc).max())
        assert np.abs(Jdvk - Jdv).max() <= 1e-9 * max(1.0, np.abs(Jdv).max())
        Mk_inv = np.linalg.inv(Mk)
        L_k = np.linalg.inv(Jck @ Mk_inv @ Jck.T)
        assert np.abs(L_k - L_cm).max() <= 1e-8 * np.abs(L_cm).max()
        mu_rho_k = L_k @ Jck @ Mk_inv @ hk - L_k @ Jdvk
        assert np.abs(mu_rho_k - mu_rho).max() <= 1e-8 * max(1.0, np.abs(mu_rho).max())


def test_minimal_dynamics_is_the_constrained_tree(robot):
    """(5.19) without contact: q̲̈ = M̲⁻¹(τ − C̲ − G̲) mapped to the tree, T q̲̈, is the tree's constrained
    acceleration — the KKT solve of M q̈ + h = Sᵀτ + J_mᵀλ, J_m q̈ = 0 on Pinocchio's M and h."""
    cm, kernel, spec, _ = robot
    J_m = thesis_J_m(cm, spec)
    n, k = cm.pmodel.nv, J_m.shape[0]
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, v = random_state(cm, rng)
        tau = 10.0 * rng.normal(size=cm.na)
        data = cm.pmodel.createData()
        qp = R.pinocchio_q(cm, q)
        M = pin.crba(cm.pmodel, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(cm.pmodel, data, qp, v)
        St = np.zeros((n, cm.na))
        for a, name in enumerate(cm.actuated):
            St[cm.pmodel.joints[cm.pmodel.getJointId(name)].idx_v, a] = 1.0
        kkt = np.block([[M, J_m.T], [J_m, np.zeros((k, k))]])
        qdd_tree = np.linalg.solve(kkt, np.r_[St @ tau - h, np.zeros(k)])[:n]
        out = kernel_outputs(kernel, cm, q, v)
        qdd_min = np.linalg.solve(out["M"], cm.S.T @ tau - out["h"].ravel())
        assert np.abs(cm.T @ qdd_min - qdd_tree).max() <= 1e-9 * max(1.0, np.abs(qdd_tree).max())


@pytest.mark.parametrize("kind", ("pinv", "pwqp", "phqp"))
def test_controller_acceleration_keeps_the_mechanism_and_the_stance(robot, kind):
    """The controller's q̈ (the oracle's, = the C tick's: tests/runtime) in the tree, T q̲̈, keeps the
    mechanism closed, J_m q̈ = 0 (5.7b), and the stance feet still, J_c q̈ + J̇_c q̇ = 0 (5.6b), both with the
    tree's own J_c, J̇_c q̇ from Pinocchio."""
    cm, _, spec, path = robot
    J_m = thesis_J_m(cm, spec)
    ctrl = R.OracleController(path, kind)
    rng = np.random.default_rng(11)
    for trial in range(3):
        q, v = random_state(cm, rng)
        q[0:7] = [0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 1.0]
        v *= 0.1
        meas = R.measure(cm, q, v)
        mask = np.ones(len(cm.contacts), dtype=int)
        mask[trial % len(mask)] = trial == 0         # every foot, then two stance sets of three
        ref = dict(com_pos=meas.com + 0.01, com_vel=np.zeros(3), com_acc=np.zeros(3), wheel_pos=np.zeros(0),
                   wheel_vel=np.zeros(0), wheel_acc=np.zeros(0), base_rot=np.eye(3), base_omega=np.zeros(3),
                   contact_active=mask, swing_pos=meas.pc + 0.02, swing_vel=np.zeros_like(meas.pc),
                   swing_acc=np.zeros_like(meas.pc))
        out = ctrl.compute(q, v, ref)
        qdd = cm.T @ out["qdd"]
        _, _, Jc, Jdv = tree_model(cm, q, v)
        rows = [3 * i + r for i in range(len(mask)) if mask[i] for r in range(3)]
        assert np.abs(J_m @ qdd).max() <= 1e-12 * max(1.0, np.abs(qdd).max())
        assert np.abs(Jc[rows] @ qdd + Jdv[rows]).max() <= 1e-8 * max(1.0, np.abs(qdd).max())
