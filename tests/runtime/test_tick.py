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


# ---- the centroidal task split into com + angular_momentum (thesis Fig. 3.6, P-HWQP) ------------------

SPLIT = "rough_terrain_split"      # robots/towr_isir_arm: rough_terrain's gains, level 1 = {com, angular}


def split_input(cm, seed):
    """A calm state and references with the ch. 4 extras the rough-terrain impedances read: a CoM height
    above the base, an angular-momentum feed-forward, wheel centres relative to the base."""
    q, v, meas, ref = tick_input(cm, seed, calm=True)
    rng = np.random.default_rng(400 + seed)
    h, _ = R.height_jacobian(cm, meas)
    ref.update(height=h + 0.01 * rng.normal(), height_vel=0.05 * rng.normal(), com_ang_acc=0.1 * rng.normal(size=3),
               wheel_rel=[p + 0.01 * rng.normal(size=3) for p in cm.wheel_rel_nominal])
    return q, v, meas, ref


@pytest.mark.parametrize("kind", ("pinv", "pwqp", "phqp", "phwqp"))
def test_split_profile_tick_matches_reference(lib, kind):
    """Every controller on the split hierarchy: the C tick = the Python reference to 1e-8 (tasks, own
    impedances, Gamma, tau, F_c), both fed the reference's measurements and through the generated library
    (its kernels, the profile's compiled config and the manifest's task list for that profile)."""
    from sim_harness.wbc_library import GeneratedTick
    cm = R.load_control_model("towr_isir_arm", SPLIT)
    assert [(t.name, t.type, t.level) for t in sorted(cm.control.tasks, key=lambda t: t.level)] == [
        ("com", "com", 1), ("angular", "angular_momentum", 1), ("wheels", "wheels", 2), ("arm", "frame", 3)]
    rc = controller("towr_isir_arm", kind, cm=cm)
    c = CTick(cm, kind, lib=lib)
    g = GeneratedTick("towr_isir_arm", kind, profile=SPLIT)
    assert [name for name, _ in g.manifest.tasks] == ["com", "angular", "wheels", "arm"]
    for seed in range(3):
        q, v, meas, ref = split_input(cm, seed)
        out = rc.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        go = g.compute(q, v, ref)
        assert co["status"] == 0 and go["status"] == 0, (co["message"], go["message"])
        assert all(s == 0 for s in out["qp_status"])
        n_qp = {"pinv": 0, "pwqp": 1, "phqp": 4, "phwqp": 3}[kind]   # P-HWQP: one QP per level
        assert len(co["qp_status"]) == len(go["qp_status"]) == len(out["qp_status"]) == n_qp
        vw = c.views()
        for k, t in enumerate(out["tasks"]):
            assert rel(vw["tasks"][k]["J"], t.J) < 1e-12, t.name
            assert rel(vw["tasks"][k]["xdd"], t.xdd_ref) < 1e-12, t.name
            assert rel(vw["tau_im"][k], t.tau_im) < 1e-8, t.name
        assert rel(vw["Gamma"], out["Gamma"]) < 1e-8
        for o in (co, go):
            assert rel(o["tau"], out["tau"]) < 1e-8, (seed, kind)
            assert rel(o["Fc"], out["Fc"]) < 1e-8, (seed, kind)


def test_com_and_angular_momentum_rows_are_the_centroidal_rows(lib):
    """The two sub-tasks stacked are the centroidal task: J, J̇v, the feed-forward and the error e (of
    tau_im = J' e, J of full row rank) row for row, the own impedances summed (the altitude one (4.31) is
    the com rows'), in the C tick and in the reference; the angular error is -D_Gw k_G with k_G from
    Pinocchio's centroidal momentum of the quadruped bodies."""
    import pinocchio as pin
    whole = R.load_control_model("towr_isir_arm", "rough_terrain")       # the same gains, one centroidal task
    split = R.load_control_model("towr_isir_arm", SPLIT)
    assert all(np.array_equal(whole.control.gains[k], split.control.gains[k]) for k in whole.control.gains)
    for seed in range(3):
        q, v, meas, ref = split_input(whole, seed)
        for with_height in (False, True):
            r = dict(ref) if with_height else {k: x for k, x in ref.items() if not k.startswith("height")}
            c_whole, c_split = CTick(whole, "pinv", lib=lib), CTick(split, "pinv", lib=lib)
            assert c_whole.compute_from_measurements(meas, q, v, r)["status"] == 0
            assert c_split.compute_from_measurements(meas, q, v, r)["status"] == 0
            vw, vs = c_whole.views(), c_split.views()
            ow = controller("towr_isir_arm", "pinv", cm=whole).compute(q, v, r)
            osp = controller("towr_isir_arm", "pinv", cm=split).compute(q, v, r)
            views = {"C": ((vw["tasks"][0], vw["tau_im"][0]), [(vs["tasks"][k], vs["tau_im"][k]) for k in (0, 1)]),
                     "oracle": (({"J": ow["tasks"][0].J, "xdd": ow["tasks"][0].xdd_ref}, ow["tasks"][0].tau_im),
                                [({"J": t.J, "xdd": t.xdd_ref}, t.tau_im) for t in osp["tasks"][:2]])}
            for who, ((cen, tau_c), parts) in views.items():
                assert np.array_equal(np.vstack([p["J"] for p, _ in parts]), cen["J"]), who
                assert np.array_equal(np.concatenate([p["xdd"] for p, _ in parts]), cen["xdd"]), who
                assert rel(parts[0][1] + parts[1][1], tau_c) < 1e-12, who
                if not with_height:
                    e = np.linalg.lstsq(cen["J"].T, tau_c, rcond=None)[0]
                    e_parts = [np.linalg.lstsq(p["J"].T, t, rcond=None)[0] for p, t in parts]
                    assert rel(np.concatenate(e_parts), e) < 1e-9, who
                    # independent: k_G of the quadruped bodies from Pinocchio, e_ang = D_Gw (0 - k_G)
                    data = whole.pquad.createData()
                    k_G = pin.computeCentroidalMomentum(whole.pquad, data, R.pinocchio_q(whole, q), v).angular
                    assert rel(e_parts[1], -whole.control.gains["angmom_kd"] * k_G) < 1e-9, who
            assert np.array_equal(vs["tasks"][0]["J"], osp["tasks"][0].J) or rel(vs["tasks"][0]["J"], osp["tasks"][0].J) < 1e-12


def test_sub_tasks_of_a_level_are_prioritized_in_file_order(lib):
    """Algorithm 1 inside level 1 (C tick): the first sub-task (com) is projected by the contacts only,
    J_pre = J N_c; the second by the contacts and the first, J_pre = J N_c N_com with N_com = 1 - Jbar_com'
    ' J_pre,com; and each sub-task's operational-space force of Gamma is its own impedance plus the indirect
    ones ((3.11) per sub-task). Swapping the two sub-tasks swaps which one is projected: the order is
    visible."""
    import dataclasses
    split = R.load_control_model("towr_isir_arm", SPLIT)
    t = split.control.tasks
    swapped = dataclasses.replace(split, control=dataclasses.replace(split.control, tasks=(t[1], t[0]) + t[2:]))
    q, v, meas, ref = split_input(split, 1)
    N_c = np.eye(split.n) - np.linalg.solve(meas.Jc @ meas.Minv @ meas.Jc.T, meas.Jc @ meas.Minv).T @ meas.Jc
    J_pre = {}
    for cm in (split, swapped):
        c = CTick(cm, "phwqp", lib=lib)
        assert c.compute_from_measurements(meas, q, v, ref)["status"] == 0
        vw = c.views()
        first, second = vw["tasks"][0], vw["tasks"][1]
        assert rel(first["J_pre"], first["J"] @ N_c) < 1e-9
        N_first = np.eye(split.n) - first["JbarT"].T @ first["J_pre"]
        assert rel(second["J_pre"], second["J"] @ N_c @ N_first) < 1e-8
        for k in (0, 1):
            JbT = vw["tasks"][k]["JbarT"]
            assert rel(JbT @ vw["Gamma"], JbT @ (vw["tau_im"][k] + vw["tau_ind"])) < 1e-8
        J_pre[cm is split] = {name: vw["tasks"][k]["J_pre"] for k, name in enumerate([x.name for x in cm.control.tasks[:2]])}
    assert rel(J_pre[True]["angular"], J_pre[False]["angular"]) > 1e-6      # projected by com, or not
    assert rel(J_pre[True]["com"], J_pre[False]["com"]) > 1e-6


def test_lower_levels_do_not_move_the_split_level(lib):
    """Fig. 3.9 on the P-HWQP hierarchy of Fig. 3.6: the wheel gains ten times lower
    ([gain_profiles.rough_terrain_wheels_low]'s K_w, D_w) change the wheel level's real acceleration and
    leave both level-1 sub-tasks' (CoM, angular momentum) unchanged — q̈ of the C tick's torque under the
    real dynamics with contact-consistent forces (no inequality active at this calm state)."""
    import dataclasses
    split = R.load_control_model("towr_isir_arm", SPLIT)
    low = R.load_control_model("towr_isir_arm", "rough_terrain_wheels_low").control.gains
    slow = dataclasses.replace(split, control=dataclasses.replace(
        split.control, gains={**split.control.gains, "wheel_kp": low["wheel_kp"], "wheel_kd": low["wheel_kd"]}))
    assert low["wheel_kp"][0] * 10 == split.control.gains["wheel_kp"][0]
    q, v, meas, ref = split_input(split, 2)
    ref.update(wheel_pos=ref["wheel_pos"] + 0.05, wheel_vel=ref["wheel_vel"] + 0.5)
    acc = {}
    for name, cm in (("high", split), ("low", slow)):
        co = CTick(cm, "phwqp", lib=lib).compute_from_measurements(meas, q, v, ref)
        assert co["status"] == 0 and co["qp_status"] == [0, 0, 0]
        Lc = np.linalg.inv(meas.Jc @ meas.Minv @ meas.Jc.T)
        Fc = Lc @ (meas.Jc @ meas.Minv @ (meas.h - cm.S.T @ co["tau"]) - meas.Jc_dot_v)
        qdd = meas.Minv @ (cm.S.T @ co["tau"] + meas.Jc.T @ Fc - meas.h)
        acc[name] = meas.J_G @ qdd + meas.JG_dot_v, qdd[cm.wheel_v]
    assert rel(acc["low"][1], acc["high"][1]) > 1e-2                       # the wheel level did change
    assert rel(acc["low"][0][0:3], acc["high"][0][0:3]) < 1e-6              # CoM sub-task
    assert rel(acc["low"][0][3:6], acc["high"][0][3:6]) < 1e-6              # angular-momentum sub-task
