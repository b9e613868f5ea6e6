"""codegen.tick_kernels / codegen.contacts: the tick's kernel against the Pinocchio-based reference
(sim_harness/reference.measure) and J̇_c v against finite differences."""
import numpy as np
import pytest

from codegen.model import load_urdf
from codegen.spec import load_control, load_spec
from codegen.tick_kernels import OUTPUTS, build_tick_kernel
from conftest import REPO
from sim_harness.oracle import load_control_model, measure


def random_state(cm, rng):
    q = np.r_[rng.normal(size=3), rng.normal(size=4), cm.q_stand + 0.2 * rng.normal(size=len(cm.q_stand))]
    q[3:7] /= np.linalg.norm(q[3:7])
    return q, rng.normal(size=cm.n)


@pytest.fixture(scope="module", params=["towr_isir", "towr_isir_arm"])
def kernel(request):
    robot = request.param
    spec = load_spec(f"{REPO}/robots/{robot}/robot.toml")
    f = build_tick_kernel(load_urdf(spec.urdf), robot, spec, load_control(spec)).function
    return robot, f, load_control_model(robot)


def evaluate(f, q, v):
    return dict(zip(OUTPUTS, [np.array(x) for x in f(q, v)]))


def test_kernel_matches_reference(kernel):
    robot, f, cm = kernel
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, v = random_state(cm, rng)
        k, m = evaluate(f, q, v), measure(cm, q, v)
        pairs = {"M": m.M, "h": m.h, "Jc": m.Jc, "Jc_dot_v": m.Jc_dot_v, "Rc": np.hstack(m.Rc), "J_G": m.J_G,
                 "JG_dot_v": m.JG_dot_v, "com": m.com, "com_vel_k": np.r_[m.com_vel, m.k_G], "R_b": m.R_b,
                 "p_b": m.p_b, "wheel_rel": np.column_stack([p for p, _ in m.wheel_rel]),
                 "J_rel": np.vstack([J for _, J in m.wheel_rel])}
        for t in cm.control.tasks:
            if t.type == "frame":
                p, R, J, Jdv = m.frames[t.frame]
                pairs.update(frame_p=p[:, None], frame_R=R, frame_J=J, frame_Jdot_v=Jdv)
        for key, ref in pairs.items():
            got = k[key].reshape(np.shape(ref)) if np.size(ref) else k[key]
            scale = max(1.0, float(np.max(np.abs(ref))))
            assert np.max(np.abs(got - ref)) <= 1e-9 * scale, (key, np.max(np.abs(got - ref)))


def test_contact_jdot_v_by_finite_differences(kernel):
    robot, f, cm = kernel
    import sys
    sys.path.insert(0, f"{REPO}/tests")
    from test_dynamics import integrate
    model = load_urdf(f"{REPO}/robots/{robot}/{robot}.urdf")
    rng = np.random.default_rng(4)
    q, v = random_state(cm, rng)
    hstep = 1e-6
    Jp = evaluate(f, integrate(model, q, v, hstep), v)["Jc"]
    Jm = evaluate(f, integrate(model, q, v, -hstep), v)["Jc"]
    assert np.allclose(evaluate(f, q, v)["Jc_dot_v"].ravel(), (Jp - Jm) @ v / (2 * hstep), atol=1e-5)


@pytest.mark.parametrize("robot", ["towr_isir", "quad_isir"])
def test_contact_kernel_and_decomposition(robot):
    """NAME_contacts: J_c and J̇_c v as the reference's; (2.21) J_c v = L [v_b; q̇_r] + L_w q̇_w."""
    from codegen.contacts import build_contact_kernel
    spec = load_spec(f"{REPO}/robots/{robot}/robot.toml")
    model = load_urdf(spec.urdf)
    f = build_contact_kernel(model, robot, spec).function
    rng = np.random.default_rng(5)
    q = np.r_[rng.normal(size=3), rng.normal(size=4), rng.uniform(-0.5, 0.5, model.nv - 6)]
    q[3:7] /= np.linalg.norm(q[3:7])
    v = rng.normal(size=model.nv)
    p_c, Jc, Jdv, L, Lw = [np.array(x) for x in f(q, v)]
    wheels = [b.idx_v for b in model.joints if b.name in {c.wheel_joint for c in spec.contacts}]
    others = [k for k in range(model.nv) if k not in wheels]
    assert np.allclose(Jc @ v, L @ v[others] + (Lw @ v[wheels] if wheels else 0.0), atol=1e-12)
    assert Lw.shape == (3 * len(spec.contacts), len(wheels))
    if robot == "towr_isir":
        cm = load_control_model(robot)
        m = measure(cm, q, v)
        assert np.allclose(Jc, m.Jc, atol=1e-10) and np.allclose(Jdv.ravel(), m.Jc_dot_v, atol=1e-9)
        assert np.allclose(p_c.T, m.pc, atol=1e-12)
        for i in range(4):      # L_w block-diagonal: wheel i moves contact i only
            assert np.count_nonzero(np.abs(Lw[:, i]) > 1e-14) <= 3
