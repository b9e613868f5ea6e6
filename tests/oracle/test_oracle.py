"""The thesis' own claims, checked on the Python reference controllers (sim_harness/oracle.py)
at random states of TowrISIR (and of TowrISIR with its arm)."""
import numpy as np
import pytest

from codegen import centroidal as cen
from codegen import dynamics as dyn
from codegen.model import load_urdf
from sim_harness.oracle import OracleController, measure


def state(cm, seed, speed=0.2, noise=0.05):
    """A standing-like state: nominal joints + noise, level base, random velocities."""
    rng = np.random.default_rng(seed)
    q = np.r_[0.0, 0.0, 0.44, 0.0, 0.0, 0.0, 1.0, cm.q_stand + noise * rng.normal(size=len(cm.q_stand))]
    rot = rng.normal(size=3) * 0.05
    half = np.linalg.norm(rot) / 2
    q[3:7] = np.r_[np.sin(half) * rot / (2 * half), np.cos(half)]
    return q, speed * rng.normal(size=cm.n)


def reference(meas, seed=0):
    rng = np.random.default_rng(100 + seed)
    return dict(com_pos=meas.com + 0.01 * rng.normal(size=3), com_vel=0.05 * rng.normal(size=3),
                com_acc=0.2 * rng.normal(size=3), wheel_pos=0.1 * rng.normal(size=4),
                wheel_vel=rng.normal(size=4), wheel_acc=rng.normal(size=4))


@pytest.fixture(scope="module")
def towr():
    return OracleController("towr_isir", "pinv")


@pytest.mark.parametrize("seed", range(3))
def test_three_projectors_give_the_same_torque(towr, seed):
    """§2.2.3 (Righetti 2011b): direct, operational-space and QR projectors, same τ."""
    q, v = state(towr.cm, seed)
    ref = reference(measure(towr.cm, q, v), seed)
    taus = {}
    for p in ("qr", "direct", "osc"):
        towr.projector = p
        taus[p] = towr.compute(q, v, ref)["tau"]
    towr.projector = "qr"
    scale = np.max(np.abs(taus["qr"]))
    assert np.max(np.abs(taus["direct"] - taus["qr"])) < 1e-9 * scale
    assert np.max(np.abs(taus["osc"] - taus["qr"])) < 1e-9 * scale


@pytest.mark.parametrize("seed", range(3))
def test_pic_decoupling(towr, seed):
    """(3.11): each level's operational-space impedance force J̄_{i|pre}ᵀ Γ is that level's own
    impedance plus the indirect ones — decoupled from the other levels' impedances."""
    q, v = state(towr.cm, seed)
    out = towr.compute(q, v, reference(measure(towr.cm, q, v), seed))
    for t, p in zip(out["tasks"], out["pri"]):
        lhs = p.JbarT @ out["Gamma"]
        rhs = p.JbarT @ (t.tau_im + out["tau_indirect"])
        assert np.allclose(lhs, rhs, atol=1e-8 * max(1.0, np.max(np.abs(rhs))))


@pytest.mark.parametrize("kind", ["pinv", "pwqp", "phqp", "phwqp"])
def test_torque_satisfies_contact_constraint(kind):
    """(3.20b): the q̈ implied by τ keeps the contacts: J_c q̈ + J̇_c q̇ = 0."""
    c = OracleController("towr_isir", kind)
    q, v = state(c.cm, 5)
    out = c.compute(q, v, reference(measure(c.cm, q, v), 5))
    assert all(s == 0 for s in out["qp_status"])
    m = out["meas"]
    assert np.max(np.abs(m.Jc @ out["qdd"] + m.Jc_dot_v)) < 1e-9


def real_task_acceleration(out, task_index, M, h, Jc, Jc_dot_v, S):
    """J_t q̈ + J̇_t q̇ with q̈ from the REAL dynamics (no −Γ) and contact-consistent forces."""
    tau = out["tau"]
    Minv = np.linalg.inv(M)
    Lc = np.linalg.inv(Jc @ Minv @ Jc.T)
    Fc = Lc @ (Jc @ Minv @ (h - S.T @ tau) - Jc_dot_v)
    qdd = Minv @ (S.T @ tau + Jc.T @ Fc - h)
    t = out["tasks"][task_index]
    return t.J @ qdd + t.Jdot_v


@pytest.mark.parametrize("kind", ["phqp", "pinv"])
def test_lower_level_changes_do_not_move_the_higher_level(kind):
    """Fig. 3.9: changing the wheel level's gains or references leaves the centroidal level's task
    acceleration unchanged (no inequality active: a standing state, small references)."""
    c = OracleController("towr_isir", kind)
    q, v = state(c.cm, 7, speed=0.02, noise=0.01)
    m = measure(c.cm, q, v)
    ref = dict(com_pos=m.com, com_vel=np.zeros(3), com_acc=np.zeros(3), wheel_pos=np.zeros(4),
               wheel_vel=np.zeros(4), wheel_acc=np.zeros(4))
    base = c.compute(q, v, ref)
    xdd1 = real_task_acceleration(base, 0, m.M, m.h, m.Jc, m.Jc_dot_v, c.cm.S)
    ref2 = dict(ref, wheel_pos=np.full(4, 0.02), wheel_vel=np.full(4, 0.3), wheel_acc=np.full(4, 1.0))
    changed_ref = c.compute(q, v, ref2)
    xdd2_wheels = real_task_acceleration(changed_ref, 1, m.M, m.h, m.Jc, m.Jc_dot_v, c.cm.S)
    xdd1_wheels = real_task_acceleration(base, 1, m.M, m.h, m.Jc, m.Jc_dot_v, c.cm.S)
    assert np.max(np.abs(xdd2_wheels - xdd1_wheels)) > 1e-1          # the lower level did change
    g = c.cm.control.gains
    saved = (g["wheel_kp"].copy(), g["wheel_kd"].copy())
    g["wheel_kp"][:] *= 3.0
    g["wheel_kd"][:] *= 0.3
    changed_gain = c.compute(q, v, ref2)
    g["wheel_kp"][:], g["wheel_kd"][:] = saved
    for out in (changed_ref, changed_gain):
        assert all(s == 0 for s in out["qp_status"])
        xdd = real_task_acceleration(out, 0, m.M, m.h, m.Jc, m.Jc_dot_v, c.cm.S)
        assert np.max(np.abs(xdd - xdd1)) < 1e-6 * max(1.0, np.max(np.abs(xdd1)))


def test_pwqp_one_level_equals_phqp_one_level():
    """With one task, the weighted and the hierarchical QP are the same problem."""
    out = {}
    for kind in ("pwqp", "phqp"):
        c = OracleController("towr_isir", kind)
        c.cm.control = type(c.cm.control)(**{**c.cm.control.__dict__, "tasks": c.cm.control.tasks[:1]})
        q, v = state(c.cm, 9, speed=0.02, noise=0.01)
        m = measure(c.cm, q, v)
        out[kind] = c.compute(q, v, dict(com_pos=m.com, com_vel=np.zeros(3), com_acc=np.array([0.1, 0, 0]),
                                         wheel_pos=np.zeros(4), wheel_vel=np.zeros(4), wheel_acc=np.zeros(4)))
        assert out[kind]["qp_status"] == [0]
    a, b = out["pwqp"]["tau"], out["phqp"]["tau"]
    xa = real_task_acceleration(out["pwqp"], 0, *[getattr(out["pwqp"]["meas"], k) for k in ("M", "h", "Jc", "Jc_dot_v")], c.cm.S)
    xb = real_task_acceleration(out["phqp"], 0, *[getattr(out["phqp"]["meas"], k) for k in ("M", "h", "Jc", "Jc_dot_v")], c.cm.S)
    assert np.allclose(xa, xb, atol=1e-5)


@pytest.mark.parametrize("robot", ["towr_isir", "towr_isir_arm"])
def test_centroidal_map_two_ways(robot):
    """(2.34) A_G = ¹X_Gᵀ U M equals (2.47) A_G = (J_G M⁻¹ J_Gᵀ)⁻¹ J_G."""
    import os
    from conftest import REPO
    model = load_urdf(os.path.join(REPO, "robots", robot, f"{robot}.urdf"))
    rng = np.random.default_rng(1)
    q = np.r_[rng.normal(size=3), rng.normal(size=4), rng.uniform(-1, 1, model.nv - 6)]
    q[3:7] /= np.linalg.norm(q[3:7])
    A = np.array(cen.centroidal_map(model, q), dtype=float)
    J = np.array(cen.centroidal_jacobian(model, q), dtype=float)
    M = np.array(dyn.crba(model, q)[0], dtype=float)
    A2 = np.linalg.solve(J @ np.linalg.solve(M, J.T), J)
    assert np.allclose(A, A2, atol=1e-9 * np.max(np.abs(A)))
