"""The C tick with per-tick contact sets and tasks switched on and off (runtime_c/src/wbc_active.c) against
the oracle (sim_harness/oracle.py) taking the same masks: quadrupeds from a short robot.toml (point feet,
the default hierarchy of codegen/default_control.py) and TowrISIR (wheels). Fed with the oracle's own
measurements of every contact, so that only the selection and what follows it is compared."""
import numpy as np
import pytest

from legged_specs import short_spec
from sim_harness import oracle as R
from sim_harness.ctick import CTick, load_library
from test_tick import controller, rel

KINDS = ("pinv", "pwqp", "phqp", "phwqp")


@pytest.fixture(scope="module")
def lib():
    return load_library()


@pytest.fixture(scope="module", params=("solo12", "go1"))
def legged(request, tmp_path_factory):
    return R.load_control_model(short_spec(request.param, str(tmp_path_factory.mktemp("spec"))))


def masks(nc, rng):
    """Every stance set of 2 and 3 contacts, then the full one, in a random order."""
    sets = [m for m in (np.array([(b >> i) & 1 for i in range(nc)]) for b in range(1, 1 << nc))
            if m.sum() >= 2]
    rng.shuffle(sets)
    return sets


def legged_input(cm, seed, mask):
    """A state near standing and references for the CoM, the base and the swing feet."""
    rng = np.random.default_rng(seed)
    q = np.r_[0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0, cm.q_stand + 0.02 * rng.normal(size=len(cm.q_stand))]
    rot = 0.03 * rng.normal(size=3)
    q[3:7] = np.r_[np.sin(np.linalg.norm(rot) / 2) * rot / np.linalg.norm(rot), np.cos(np.linalg.norm(rot) / 2)]
    v = 0.05 * rng.normal(size=cm.n)
    meas = R.measure(cm, q, v)
    ref = dict(com_pos=meas.com + 0.005 * rng.normal(size=3), com_vel=0.02 * rng.normal(size=3),
               com_acc=0.1 * rng.normal(size=3), wheel_pos=np.zeros(0), wheel_vel=np.zeros(0),
               wheel_acc=np.zeros(0), base_rot=R.rpy_matrix(0.02 * rng.normal(size=3)),
               base_omega=0.05 * rng.normal(size=3), contact_active=mask,
               swing_pos=meas.pc + 0.01 * rng.normal(size=meas.pc.shape),
               swing_vel=0.05 * rng.normal(size=meas.pc.shape), swing_acc=0.2 * rng.normal(size=meas.pc.shape))
    return q, v, meas, ref


@pytest.mark.parametrize("kind", KINDS)
def test_random_stance_sets_match_the_oracle(lib, legged, kind):
    """tau and F_c to 1e-8 for every stance set of 2, 3 and 4 feet; the swing tasks of the feet in the
    air on (the default), a foot not in stance has zero force."""
    rc = controller(None, kind, cm=legged)
    c = CTick(legged, kind, lib=lib)
    rng = np.random.default_rng(7)
    compared = 0
    for k, mask in enumerate(masks(len(legged.contacts), rng)):
        q, v, meas, ref = legged_input(legged, k, mask)
        out = rc.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        if kind == "pinv" and co["status"] == -10:   # (3.13) knows no torque limit: the tick refuses it
            assert np.any(np.abs(out["tau"]) > legged.tau_max), mask
            assert np.all(co["tau"] == 0.0)
            continue
        compared += 1
        assert co["status"] == 0, (mask, co["message"], co["qp_status"])
        assert all(s == 0 for s in out["qp_status"]), (mask, out["qp_status"])
        assert rel(co["tau"], out["tau"]) < 1e-8, (mask, rel(co["tau"], out["tau"]))
        assert rel(co["Fc"], out["Fc"]) < 1e-8, mask
        off = np.repeat(mask == 0, 3)
        assert np.all(co["Fc"][off] == 0.0)
        assert co["info"].n_stance == int(mask.sum())
        assert len(out["tasks"]) == 2 + int((mask == 0).sum())   # com, orientation, the swing feet
    assert compared >= 8


def test_task_active_overrides_the_default(lib, legged):
    """ref["task_active"] switches tasks explicitly: the orientation task off, one swing task on for a foot
    in the air and another left off — C = oracle, and the result differs from the default's."""
    rc = controller(None, "phqp", cm=legged)
    c = CTick(legged, "phqp", lib=lib)
    mask = np.array([1, 1, 0, 0])
    q, v, meas, ref = legged_input(legged, 3, mask)
    names = [t.name for t in legged.control.tasks if t.type == "swing"]
    default = c.compute_from_measurements(meas, q, v, ref)["tau"]
    ref["task_active"] = {"orientation": False, names[2]: True, names[3]: False}
    out = rc.compute(q, v, ref)
    co = c.compute_from_measurements(meas, q, v, ref)
    assert co["status"] == 0, co["message"]
    assert [t.name for t in out["tasks"]] == ["com", names[2]]
    assert rel(co["tau"], out["tau"]) < 1e-8
    assert rel(co["tau"], default) > 1e-3


def test_warm_starts_survive_changes_of_the_set(lib, legged):
    """A sequence of ticks whose stance set changes every few ticks: warm-started, each tick gives the
    torque of a cold solve (to 1e-9 relative), so a set change never carries a stale working set."""
    warm, cold = CTick(legged, "phqp", lib=lib), CTick(legged, "phqp", lib=lib)
    cold.settings.warm_start = 0
    rng = np.random.default_rng(3)
    sets = [np.array(m) for m in ([1, 1, 1, 1], [0, 1, 1, 1], [1, 0, 1, 1], [1, 1, 1, 1], [1, 0, 0, 1])]
    for k in range(20):
        mask = sets[(k // 3) % len(sets)]
        q, v, meas, ref = legged_input(legged, 100 + k % 4, mask)
        a = warm.compute_from_measurements(meas, q, v, ref)
        b = cold.compute_from_measurements(meas, q, v, ref)
        assert a["status"] == b["status"] == 0, (k, a["message"], b["message"])
        assert rel(a["tau"], b["tau"]) < 1e-9, k
    assert rng is not None


@pytest.mark.parametrize("kind", ("phqp", "pwqp"))
def test_towr_isir_with_a_wheel_lifted(lib, kind):
    """TowrISIR's wheel contacts with one or two out of the stance set: C = oracle; with every contact in
    stance the mask changes nothing (bit for bit)."""
    from test_tick import control_model, tick_input
    cm = control_model("towr_isir")
    rc = controller("towr_isir", kind)
    c = CTick(cm, kind, lib=lib)
    for seed, mask in enumerate(([0, 1, 1, 1], [1, 1, 0, 1], [1, 0, 0, 1], [1, 1, 1, 1])):
        q, v, meas, ref = tick_input(cm, seed, calm=True)
        full = c.compute_from_measurements(meas, q, v, ref)["tau"]
        ref["contact_active"] = np.array(mask)
        out = rc.compute(q, v, ref)
        co = c.compute_from_measurements(meas, q, v, ref)
        assert co["status"] == 0, (mask, co["message"])
        assert rel(co["tau"], out["tau"]) < 1e-8, mask
        if all(mask):
            assert np.array_equal(co["tau"], full)


def test_bad_masks_are_a_status_and_zero_torque(lib, legged):
    c = CTick(legged, "phqp", lib=lib)
    q, v, meas, ref = legged_input(legged, 0, np.array([1, 1, 1, 1]))
    for mask in ([0, 0, 0, 0], [1, 2, 1, 1], [1, -1, 1, 1]):
        ref["contact_active"] = np.array(mask)
        co = c.compute_from_measurements(meas, q, v, ref)
        assert co["status"] == -12, mask
        assert np.all(co["tau"] == 0.0) and np.all(co["Fc"] == 0.0)


@pytest.mark.slow
def test_sanitized_tick_with_changing_stance_sets(tmp_path):
    """ASan + UBSan build of a short spec's generated step (solo12) on a sequence of states whose stance
    set changes every 50 ticks (2 to 4 feet), for every controller: no sanitizer report, every tick ok."""
    import glob
    import os
    import subprocess

    from conftest import REPO
    from sim_harness.bench import tick as B
    from sim_harness.wbc_library import generate
    spec = short_spec("solo12", str(tmp_path))
    gen = str(tmp_path / "gen")
    generate(spec, gen)
    sources = [f"{gen}/solo12_wbc_step.c", *glob.glob(f"{gen}/src/solo12_wbc_kernels.c"),
               *glob.glob(f"{REPO}/runtime_c/src/*.c")]
    exe = tmp_path / "tick_asan"
    subprocess.run(["clang", "-O1", "-g", "-std=c99", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                    "-DROBOT=solo12", "-I", gen, "-I", f"{REPO}/runtime_c/include",
                    f"{REPO}/sim_harness/bench/tick_bench.c", *sources, "-lm", "-o", str(exe)], check=True)
    cm = R.load_control_model(spec)
    seq = B.states(cm, 200, height=load_height(spec))
    sets = B.stance_sets(4, len(seq), every=True)
    assert sets.sum(axis=1).min() == 2 and sets.sum(axis=1).max() == 4
    m0 = R.measure(cm, *seq[0])
    B.write_states(str(tmp_path / "states.bin"), seq, m0.com, 0, sets, cm.minimal)
    for ctrl in range(4):
        subprocess.run([str(exe), str(tmp_path / "states.bin"), str(tmp_path / "out.txt"), str(ctrl)], check=True,
                       env=dict(os.environ, ASAN_OPTIONS="detect_leaks=0"))
        res = np.loadtxt(tmp_path / "out.txt")
        assert np.all(res[:, 3] == 0), (ctrl, sorted(set(res[:, 3])))


def load_height(spec):
    from codegen.spec import load_spec
    return load_spec(spec).base_height
