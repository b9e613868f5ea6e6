"""The generated legged motion generator of one tick (quad_isir_wbc_trot: the leg-CoM kernel, then
runtime_c/src/wbc_trot.c) against the NumPy oracles composed independently — the leg-CoM model of
sim_harness/leg_com_oracle.py (L_i, Q_i, (5.30)) and the generator of sim_harness/legged_generator.py
(Algorithm 2, the bump, the base profile, the swing solve) — and the defining equation (5.62) on the real
robot; the struct layouts of wbc_trot.h against the C compiler; bad input."""
import ctypes as ct
import os
import subprocess

import numpy as np
import pytest

from codegen.build import runtime_dir
from codegen.leg_com import build_leg_com_kernel, layout
from codegen.mechanism import mechanism
from codegen.spec import load_spec
from sim_harness import leg_com_oracle as LO
from sim_harness import legged_generator as G
from sim_harness import oracle as R
from sim_harness import trot as TR

T_B = 0.5


@pytest.fixture(scope="module")
def model():
    spec = load_spec(R.spec_path("quad_isir"))
    m = spec.model()
    mech = mechanism(m, spec.couplings)
    return spec, m, mech, layout(m, spec, mech), build_leg_com_kernel(m, mech, spec.name, spec).function


def plan():
    return TR.Plan(p0=np.array([0.0, 0.0, 0.53]), yaw0=0.1, segments=[(0.8, (0.3, -0.1, 0.0)), (2.0, (0.3, -0.1, 0.0))],
                   yaw_segments=[(1.0, 0.2)])


def state(cm, rng):
    q = np.r_[0.01, -0.02, 0.52, 0.0, 0.0, 0.05, 1.0, cm.q_stand + 0.03 * rng.normal(size=len(cm.q_stand))]
    q[3:7] /= np.linalg.norm(q[3:7])
    return cm.tree(q, 0.2 * rng.normal(size=cm.pmodel.nv))


def oracle_tick(model, gen, t, s_contact, q, v, H):
    """The references of wbc_trot.h composed from the NumPy oracles, at (q, v) of the tree."""
    spec, m, mech, lay, f = model
    qm, vm = mech.q_min(q), mech.v_min(v)
    out = LO.evaluate(f, qm, vm)
    gait = G.Gait(T_b=T_B, T_sw=gen.params.T_sw, sigma=gen.params.sigma, H=H, H_Gb=H + gen.params.bump)
    g = gait.tick(t, s_contact)
    p, v_b, a_b = G.BaseProfile(0.0, plan().p0, np.zeros(3), [d for d, _ in plan().segments],
                                [np.asarray(x) for _, x in plan().segments]).eval(t)
    yaw = G.BaseProfile(0.0, [0.1], [0.0], [1.0], [[0.2]]).eval(t)
    pGb = G.bump(H, H + gen.params.bump, g["h_start"], gen.params.T_sw, g["phase"])
    R_b = out["R_b"]
    w_b = vm[3:6]
    a_base = np.r_[R_b.T @ a_b - np.cross(w_b, vm[0:3]), R_b.T @ np.r_[0.0, 0.0, yaw[2][0]]]
    legs, omegas = [], []
    for i in range(4):
        L, Q = LO.virtual_joint(out, lay, i)
        view = LO.leg(out, lay, i)
        cols = list(view.columns)
        qd = vm[cols]
        if g["s_control"][i]:
            _, qdd = LO.stance_rates(out, lay, i, vm[0:6], a_base)
        else:
            qdd = np.zeros(3)
        mo = LO.stance_motion(out, lay, i, qd, qdd)
        legs.append(G.Leg(p=view.p, pd=mo["p_dot"], pdd=mo["p_ddot"], Ibar=view.I, L=L, Q=Q))
        omegas.append(view.J[3:6, :] @ vm)
    # e (5.43a) generalised: momentum_rate's velocity-only part, base axes (a = 0)
    e = R_b.T @ LO.momentum_rate(out, lay, vm, np.zeros(mech.nv))[3:6] - _angular_acc_free(out, lay, vm)
    inp = G.LeggedInput(m=lay.legs[0].mass, m_G=lay.total_mass, R_bG=R_b.T, p_G=out["p_G_base"], Ibar_G=out["I_G"],
                        omega_b=w_b, domega_b=a_base[3:6], omega_G=np.linalg.solve(out["I_G"], out["h_G"][3:6]), e=e,
                        p_Gb=np.r_[0, 0, pGb[0]], dp_Gb=np.r_[0, 0, pGb[1]], ddp_Gb=np.r_[0, 0, pGb[2]], legs=legs,
                        m_b_c_b=lay.base_mass * lay.base_com)
    B = np.array([gen.params.trot.B[i][:] for i in range(4)])
    sw = G.swing(inp, g["s_control"], 1.0, (0.5, 0.5), B)
    return dict(s_control=g["s_control"], base_pos=p, yaw=yaw[0][0], p_Gb_z=pGb, swing=sw, legs=legs, out=out,
                lay=lay)


def _angular_acc_free(out, lay, vm):
    """The leg-acceleration part of k̇_G at a = 0 (J̇ terms): momentum_rate at a = 0 minus its velocity-only
    part e is exactly these; subtracting them leaves e. (Σ Ī_i J̇_i v̲ rows 3:6 and the legs' J̇^a, p̈ terms.)"""
    v = np.asarray(vm)
    pG = out["p_G_base"]
    tot = np.zeros(3)
    for i in range(len(lay.legs)):
        g = LO.leg(out, lay, i)
        tot = tot + g.I @ g.Jdot_v[3:6] - np.cross(pG - g.p, g.m * g.Jdot_v_rel[0:3])
    return tot


def test_struct_layouts_match_the_compiler(tmp_path):
    src = tmp_path / "sizes.c"
    src.write_text('#include <stdio.h>\n#include "wbc_trot.h"\nint main(void){printf("%zu %zu %zu %zu",'
                   'sizeof(wbc_trot_params), sizeof(wbc_trot_plan), sizeof(wbc_trot_state), sizeof(wbc_trot_output));'
                   'return 0;}\n')
    exe = tmp_path / "sizes"
    subprocess.run(["gcc", "-I", os.path.join(runtime_dir(), "include"), str(src), "-o", str(exe)], check=True)
    sizes = [int(x) for x in subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()]
    assert sizes == [ct.sizeof(TR.Params), ct.sizeof(TR.PlanStruct), ct.sizeof(TR.State), ct.sizeof(TR.Output)]


def test_tick_matches_the_composed_oracles(model):
    """Before T_b: four-foot stance, the base plan; after: S_control of Algorithm 2, p_Gb_z of the bump, the
    swing legs of (5.73)-(5.77) — C = oracle to 1e-9 (relative), and (5.62) on the real robot."""
    spec, m, mech, lay, f = model
    cm = R.load_control_model("quad_isir")
    rng = np.random.default_rng(3)
    gen = TR.GeneratedTrot("quad_isir", plan(), T_b=T_B, bump=0.002)
    q, v = state(cm, rng)
    ref, o = gen.step(0.2, [1, 1, 1, 1], q, v)       # before T_b
    assert o["status"] == 0 and list(o["s_control"]) == [1, 1, 1, 1] and o["n_level"] == 1
    ref, o = gen.step(T_B, [1, 1, 1, 1], q, v)       # the first tick of the trot: H latched
    H = o["H"]
    t = T_B + 0.06
    ref, o = gen.step(t, [0, 1, 1, 0], q, v)
    ex = oracle_tick(model, gen, t, [0, 1, 1, 0], q, v, H)
    assert o["status"] == 0
    assert list(o["s_control"]) == list(ex["s_control"]) == [0, 1, 1, 0]
    assert np.allclose(o["base_pos"], ex["base_pos"], atol=1e-12) and abs(o["yaw"][0] - ex["yaw"]) < 1e-12
    assert np.allclose(o["p_Gb_z"], ex["p_Gb_z"], rtol=1e-12, atol=1e-14)
    sw = ex["swing"]
    for k, leg in enumerate(sw["swing"]):
        for key, want in (("leg_pos", sw["p_sw"][k]), ("leg_vel", sw["v_sw"][k]), ("leg_acc", sw["a_sw"][k])):
            got = o[key].reshape(4, 3)[leg]
            assert np.abs(got - want).max() <= 1e-9 * max(1.0, np.abs(want).max()), (key, leg)
    assert np.abs(o["com_ang_vel"] - sw["omega_G"]).max() <= 1e-9 * max(1.0, np.abs(sw["omega_G"]).max())
    assert np.abs(o["com_ang_acc"] - sw["domega_G"]).max() <= 1e-8 * max(1.0, np.abs(sw["domega_G"]).max())
    # (5.62) with the base CoM: m Σ p̃_i (swing desired, stance actual) + m_b c_b = m_G R_bᵀ p_Gb
    legs = o["leg_pos"].reshape(4, 3)
    R_b = ex["out"]["R_b"]
    lhs = lay.legs[0].mass * legs.sum(0) + lay.base_mass * lay.base_com
    assert np.abs(lhs - lay.total_mass * R_b.T @ np.r_[0.0, 0.0, o["p_Gb_z"][0]]).max() < 1e-9


def test_bad_input_gives_a_status_and_all_stance(model):
    cm = R.load_control_model("quad_isir")
    gen = TR.GeneratedTrot("quad_isir", plan(), T_b=T_B, bump=0.002)
    q, v = state(cm, np.random.default_rng(1))
    v_bad = v.copy()
    v_bad[8] = np.nan
    q_bad = q.copy()
    q_bad[20] = np.inf                                   # hr_hfe
    for qq, vv in ((q, v_bad), (q_bad, v)):
        _, o = gen.step(T_B + 0.1, [0, 1, 1, 0], qq, vv)
        assert o["status"] != 0 and list(o["s_control"]) == [1, 1, 1, 1]
        assert not np.any(o["leg_pos"]) and not np.any(o["com_pos"])
    q_coupled = q.copy()
    q_coupled[22] = np.inf                               # hr_ankle: set by the coupling, never read
    assert gen.step(T_B + 0.1, [0, 1, 1, 0], q_coupled, v)[1]["status"] == 0
    gen.params.nv = 5
    _, o = gen.step(T_B + 0.1, [0, 1, 1, 0], q, v)
    assert o["status"] != 0


def test_foothold_feedback_moves_the_swing_feet_by_d(model):
    """The foothold feedback of wbc_trot.h: with gains, the two swing legs' references move together by
    the mean of the leg-CoM shifts that move each foot by d = -(kp e_p + kv e_v) (base axes), those shifts
    taken from Pinocchio's subtree-CoM and foot Jacobians; zero gains leave the thesis' references."""
    import pinocchio as pin
    cm = R.load_control_model("quad_isir")
    rng = np.random.default_rng(11)
    q, v = state(cm, rng)
    kp, kv = np.array([0.3, 0.7]), np.array([0.2, 0.1])
    outs = []
    for gains in (False, True):
        gen = TR.GeneratedTrot("quad_isir", plan(), T_b=T_B, bump=0.002)
        if gains:
            gen.params.foothold_kp[:] = list(kp)
            gen.params.foothold_kv[:] = list(kv)
            gen.params.foothold_max[:] = [1.0, 1.0]
        gen.step(T_B, [1, 1, 1, 1], q, v)
        outs.append(gen.step(T_B + 0.06, [0, 1, 1, 0], q, v)[1])
    plain, fed = outs
    assert plain["status"] == fed["status"] == 0
    pm = cm.pmodel
    data = pm.createData()
    qp = R.pinocchio_q(cm, q)
    pin.computeJointJacobians(pm, data, qp)
    pin.updateFramePlacements(pm, data)
    R_b = data.oMi[1].rotation
    e_p = R_b.T @ np.r_[fed["base_pos"][0:2] - q[0:2], 0.0]
    e_v = R_b.T @ fed["base_vel"] - v[0:3]              # v: the base's velocity in base axes
    d = np.r_[-(kp * e_p[0:2] + kv * e_v[0:2]), 0.0]
    meas = R.leg_measurements(cm, q, v)
    shifts = []
    for leg in (0, 3):                                  # fl, hr swing
        cols = list(gen.params.leg_v[leg])
        J_leg = (meas[leg][1] @ cm.T)[:, cols]
        J6 = pin.getFrameJacobian(pm, data, cm.contact_frames[leg], pin.LOCAL_WORLD_ALIGNED)
        r = np.array([0.0, 0.0, -cm.contacts[leg].radius])   # the contact point: the sphere's lowest point
        J_point = J6[0:3] - np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]]) @ J6[3:6]
        J_foot = (R_b.T @ J_point @ cm.T)[:, cols]
        shifts.append(J_leg @ np.linalg.solve(J_foot, d))
    mean = 0.5 * (shifts[0] + shifts[1])
    moved = (fed["leg_pos"] - plain["leg_pos"]).reshape(4, 3)
    sum_moved = 0.5 * (moved[0] + moved[3])
    want = R_b.T @ np.r_[(R_b @ mean)[0:2], 0.0]        # S_xy in world axes, seen in base axes
    assert np.abs(mean[0:2]).max() > 1e-4              # the feedback does something here
    assert np.abs(sum_moved - want).max() <= 1e-9 * np.abs(want).max()
    assert np.array_equal(moved[1], np.zeros(3)) and np.array_equal(moved[2], np.zeros(3))   # stance: actual
