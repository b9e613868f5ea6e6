"""The C tick (runtime_c/src/wbc_tick.c) against the Python reference (sim_harness/oracle.py),
fed with the reference's own measurements (the generated kernel's outputs, computed by Pinocchio)."""
import numpy as np
import pytest

from sim_harness import oracle as R
from sim_harness.ctick import CTick, load_library
from test_oracle import reference, state

ROBOTS = ("towr_isir", "towr_isir_arm")


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


@pytest.fixture(scope="module")
def lib():
    return load_library()


_CMS = {}


def control_model(robot):
    if robot not in _CMS:
        _CMS[robot] = R.load_control_model(robot)
    return _CMS[robot]


def controller(robot, kind, projector="qr", cm=None):
    """The reference controller on ``cm`` (default: the robot's cached control model)."""
    cm = control_model(robot) if cm is None else cm
    rc = R.OracleController.__new__(R.OracleController)
    rc.cm, rc.kind, rc.projector, rc.actuated_joints = cm, kind, projector, cm.actuated
    return rc


def tick_input(cm, seed, calm=False):
    """A random state and references; ``calm``: near standing, small references — where each level's
    QP is well posed (a state that saturates the higher levels pins the lower ones with multipliers
    of 1e6 and more, and no two QP solvers then agree beyond their tolerances)."""
    q, v = state(cm, seed, speed=0.02, noise=0.01) if calm else state(cm, seed)
    meas = R.measure(cm, q, v)
    ref = reference(meas, seed)
    if calm:
        ref = {k: 0.1 * x if k.endswith(("_vel", "_acc")) else x for k, x in ref.items()}
        ref["com_pos"] = meas.com + 0.1 * (ref["com_pos"] - meas.com)
    if "arm_ee" in meas.frames:   # move the arm target off the current pose
        rng = np.random.default_rng(200 + seed)
        ref["arm_pos"] = meas.frames["arm_ee"][0] + 0.02 * rng.normal(size=3)
        ref["arm_vel"] = 0.05 * rng.normal(size=6)
    return q, v, meas, ref


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("projector", ("qr", "direct", "osc"))
def test_pinv_tick_and_intermediates_match_reference(lib, robot, projector):
    rc = controller(robot, "pinv", projector)
    c = CTick(rc.cm, "pinv", projector, lib=lib)
    for seed in range(3):
        q, v, meas, ref = tick_input(rc.cm, seed)
        out = rc.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        assert co["status"] == 0, co["message"]
        vw = c.views()
        cd = out["cd"]
        # contact dynamics (2.49), (2.57)-(2.58)
        assert rel(vw["Minv"], meas.Minv) < 1e-8
        assert rel(vw["Lc"], cd.Lambda_c) < 1e-8
        assert rel(vw["Jbar_c"], cd.Jbar_c) < 1e-8
        assert rel(vw["N_c"], cd.N_c) < 1e-8
        assert rel(vw["h_c"], cd.h_c) < 1e-8
        # prioritization (2.69) and impedances (3.4)-(3.10)
        for k, (t, p) in enumerate(zip(out["tasks"], out["pri"])):
            ct_ = vw["tasks"][k]
            assert rel(ct_["J"], t.J) < 1e-12
            assert rel(ct_["xdd"], t.xdd_ref) < 1e-12
            assert rel(vw["tau_im"][k], t.tau_im) < 1e-8, t.name
            assert rel(ct_["J_pre"], p.J_pre) < 1e-8, t.name
            assert rel(ct_["Lambda"], p.Lambda) < 1e-8, t.name
            assert rel(ct_["JbarT"], p.JbarT) < 1e-8, t.name
            assert rel(ct_["h_pre"], p.h_pre) < 1e-8, t.name
            assert rel(ct_["N_pre"], p.N_pre) < 1e-8, t.name
        assert rel(vw["tau_ind"], out["tau_indirect"]) < 1e-8
        assert rel(vw["Gamma"], out["Gamma"]) < 1e-8
        assert rel(vw["W"], out["W"]) < 1e-8
        # (3.13) and the implied contact force
        assert rel(co["tau"], out["tau"]) < 1e-8
        assert rel(co["Fc"], out["Fc"]) < 1e-8


# wbc_qp returns NUMERICAL_ERROR on level 2 (wheels, H cond ~5e9) of towr_isir_arm at this state,
# also when given the reference's own QP (Clarabel: solved); the tick then reports WBC_TICK_QP_FAILED.
@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("kind", ("phqp", "phwqp"))
def test_hierarchical_qp_tick_matches_reference(lib, robot, kind):
    """P-HQP / P-HWQP: tau and F_c to 1e-8 relative, on calm and on random states (the reference's
    QPs are Clarabel's answers finished by an exact active-set polish)."""
    rc = controller(robot, kind)
    c = CTick(rc.cm, kind, lib=lib)
    compared = 0
    for seed in range(5):
        q, v, meas, ref = tick_input(rc.cm, seed, calm=seed % 2 == 0)
        out = rc.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        n_levels = len({t.level for t in rc.cm.control.tasks}) if kind == "phwqp" else len(rc.cm.control.tasks)
        assert len(co["qp_status"]) == n_levels
        assert co["status"] == 0, (seed, co["message"], co["qp_status"])
        assert all(s == 0 for s in out["qp_status"])
        compared += 1
        assert rel(co["tau"], out["tau"]) < 1e-8, seed
        assert rel(co["Fc"], out["Fc"]) < 1e-8, seed
    assert compared == 5


@pytest.mark.parametrize("robot", ROBOTS)
def test_pwqp_tick_solves_the_reference_qp(lib, robot, monkeypatch):
    """P-WQP: the C's tau equals the reference's to 1e-8, and is checked on the reference's own QP
    (H, g, rows): feasible, objective no worse than the reference's, and equal to the unconstrained
    minimizer when that one is feasible."""
    cap = []
    orig = R.solve_qp

    def spy(H, g, A, lb, ub):
        x, st = orig(H, g, A, lb, ub)
        cap.append((H, g, A, lb, ub, x, st))
        return x, st

    monkeypatch.setattr(R, "solve_qp", spy)
    rc = controller(robot, "pwqp")
    c = CTick(rc.cm, "pwqp", lib=lib)
    for seed in range(4):
        q, v, meas, ref = tick_input(rc.cm, seed)
        cap.clear()
        out = rc.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        assert co["status"] == 0, co["message"]
        H, g, A, lb, ub, x_ref, st = cap[0]
        x = co["tau"]

        def f(y):
            return 0.5 * y @ H @ y + g @ y

        viol = max(float(np.max(A @ x - ub)), float(np.max(lb - A @ x)))
        assert viol < 1e-9 * (1 + np.max(np.abs(A @ x)))
        assert f(x) <= f(x_ref) + 1e-10 * abs(f(x_ref))
        x_free = np.linalg.solve(H, -g)
        if max(float(np.max(A @ x_free - ub)), float(np.max(lb - A @ x_free))) <= 0:
            assert rel(x, x_free) < 1e-8
        assert rel(x, out["tau"]) < 1e-8, seed
        # the implied contact force is that of tau
        Fc = -out["cd"].Jbar_c.T @ rc.cm.S.T @ x + out["cd"].h_c + out["cd"].Jbar_c.T @ out["Gamma"]
        assert rel(co["Fc"], Fc) < 1e-8


def test_nonfinite_input_is_a_status_and_zero_torque(lib):
    rc = controller("towr_isir", "phqp")
    c = CTick(rc.cm, "phqp", lib=lib)
    q, v, meas, ref = tick_input(rc.cm, 0)
    v = v.copy()
    v[3] = np.nan
    co = c.compute_from_measurements(meas, q, v, ref)
    assert co["status"] == -4 and np.all(co["tau"] == 0.0)
    q, v, meas, ref = tick_input(rc.cm, 0)
    meas.M[2, 2] = np.inf
    co = c.compute_from_measurements(meas, q, v, ref)
    assert co["status"] == -4 and np.all(co["tau"] == 0.0)
    q, v, meas, ref = tick_input(rc.cm, 0)
    ref["com_acc"] = np.array([0.0, np.nan, 0.0])
    co = c.compute_from_measurements(meas, q, v, ref)
    assert co["status"] == -4 and np.all(co["tau"] == 0.0)
    assert "NaN" in co["message"]


def test_work_too_small_is_a_status(lib):
    import ctypes as ct

    from sim_harness import ctick
    rc = controller("towr_isir", "pinv")
    c = CTick(rc.cm, "pinv", lib=lib)
    q, v, meas, ref = tick_input(rc.cm, 0)
    c.work = np.zeros(c.work_size // 16)
    co = c.compute_from_measurements(meas, q, v, ref)
    assert co["status"] == -3 and np.all(co["tau"] == 0.0)
    assert lib.wbc_tick_work_size(ct.byref(ctick.Config())) == 0


@pytest.mark.parametrize("kind", ("pinv", "phqp"))
def test_rough_terrain_profile_matches_reference(lib, kind):
    """The ch. 4 impedances of [gain_profiles.rough_terrain]: (4.31) altitude on p~_G[z] (the
    centroidal task's own), (4.34b) wheel centres level along z_b, and the centroidal angular
    feed-forward — C tick = Python reference to 1e-8 (own impedances, indirect sum, Gamma, tau)."""
    cm = R.load_control_model("towr_isir", "rough_terrain")
    assert cm.control.gains["rel_height_kp"][0] > 0 and cm.control.gains["level_z_kp"][0] > 0
    rc = controller("towr_isir", kind, cm=cm)
    c = CTick(cm, kind, lib=lib)
    for seed in range(4):
        q, v, meas, ref = tick_input(cm, seed, calm=True)
        rng = np.random.default_rng(300 + seed)
        h, _ = R.height_jacobian(cm, meas)
        ref.update(height=h + 0.01 * rng.normal(), height_vel=0.05 * rng.normal(), com_ang_acc=0.1 * rng.normal(size=3),
                   wheel_rel=[p + 0.01 * rng.normal(size=3) for p in cm.wheel_rel_nominal])
        out = rc.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        assert co["status"] == 0, co["message"]
        vw = c.views()
        for k, t in enumerate(out["tasks"]):
            assert rel(vw["tau_im"][k], t.tau_im) < 1e-8, t.name
            assert rel(vw["tasks"][k]["xdd"], t.xdd_ref) < 1e-12, t.name
        assert rel(vw["tau_ind"], out["tau_indirect"]) < 1e-8
        assert rel(vw["Gamma"], out["Gamma"]) < 1e-8
        assert rel(co["tau"], out["tau"]) < 1e-8
    # the altitude impedance is there: without the height reference the centroidal torque differs
    ref.pop("height")
    assert rel(rc.compute(q, v, ref)["tasks"][0].tau_im, out["tasks"][0].tau_im) > 1e-3


@pytest.mark.parametrize("kind", ("pinv", "phqp"))
def test_actuated_joint_order_is_a_relabelling(lib, kind):
    """The actuated joints in reverse order (S' no longer a block of the identity: the tick's general
    selection path): C = reference to 1e-8, and the torques are the same torques, relabelled."""
    import dataclasses
    base = control_model("towr_isir_arm")
    perm = np.arange(base.na)[::-1]
    cm = dataclasses.replace(base, actuated=[base.actuated[i] for i in perm], S=base.S[perm],
                             q_lower=base.q_lower[perm], q_upper=base.q_upper[perm],
                             v_max=base.v_max[perm], tau_max=base.tau_max[perm])
    rc0 = controller("towr_isir_arm", kind)
    rc = controller("towr_isir_arm", kind, cm=cm)
    c = CTick(cm, kind, lib=lib)
    for seed in range(3):
        q, v, meas, ref = tick_input(cm, seed, calm=True)
        out, out0 = rc.compute(q, v, ref), rc0.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        assert co["status"] == 0, co["message"]
        assert rel(co["tau"], out["tau"]) < 1e-8, seed
        assert rel(co["tau"], out0["tau"][perm]) < 1e-8, seed
