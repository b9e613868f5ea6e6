"""The single-precision controller (runtime_c/include/wbc_real.h, `make wbc REAL=float`): one switch for
kernels, runtime and generated step; float torques against the double build's; the closed loop."""
import ctypes as ct
import os
import subprocess

import numpy as np
import pytest

from conftest import REPO
from sim_harness.wbc_library import GeneratedTick, build_library, generated_folder, library_real
from test_tick import controller, tick_input

ROBOT = "towr_isir"
SEEDS = range(8)          # random states: even seeds near standing, odd ones anywhere in the limits
RUNTIME = os.path.join(REPO, "runtime_c")


def rel_norm(a, b):
    """|a - b| / |b| (2-norms)."""
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def _gcc(*args, cwd=REPO):
    return subprocess.run(["gcc", "-fsyntax-only", "-std=c99", "-Wall", "-Wextra", "-pedantic", *args],
                          cwd=cwd, capture_output=True, text=True)


def test_float_build_promotes_nothing_to_double():
    """Runtime, generated step and every kernel of a float build: no implicit float -> double
    (-Wdouble-promotion as an error), so no double arithmetic is left on a single-precision FPU."""
    gen = generated_folder(ROBOT)
    srcs = sorted(os.path.join(RUNTIME, "src", f) for f in os.listdir(os.path.join(RUNTIME, "src")) if f.endswith(".c"))
    srcs += [os.path.join(gen, f"{ROBOT}_wbc_step.c")]
    srcs += sorted(os.path.join(gen, "src", f) for f in os.listdir(os.path.join(gen, "src")) if f.endswith(".c"))
    r = _gcc("-Wdouble-promotion", "-Werror", "-DWBC_REAL=float", f"-I{RUNTIME}/include", f"-I{gen}", *srcs)
    assert r.returncode == 0, r.stderr[-3000:]
    subprocess.run(["make", "-s", "-C", RUNTIME, "float"], check=True, capture_output=True)   # + -Wconversion


def test_one_switch_and_its_errors():
    """casadi_real follows WBC_REAL; setting casadi_real alone, or a WBC_REAL other than double / float,
    stops the compilation; `make REAL=...` accepts double and float only, in one line."""
    gen = generated_folder(ROBOT)
    step = os.path.join(gen, f"{ROBOT}_wbc_step.c")
    inc = [f"-I{RUNTIME}/include", f"-I{gen}"]
    assert _gcc("-DWBC_REAL=float", *inc, step).returncode == 0
    alone = _gcc("-Dcasadi_real=float", *inc, step)
    assert alone.returncode != 0 and "casadi_real_is_wbc_real" in alone.stderr
    other = _gcc("-DWBC_REAL=int", *inc, step)
    assert other.returncode != 0 and "WBC_REAL must be double or float" in other.stderr
    mk = subprocess.run(["make", "-s", "-C", gen, "REAL=half", "wbc"], capture_output=True, text=True)
    assert mk.returncode != 0
    assert [ln for ln in mk.stderr.splitlines() if "REAL must be double or float" in ln], mk.stderr


def test_float_library_is_its_own_file_and_says_so():
    lf, ld = build_library(ROBOT, real="float"), build_library(ROBOT)
    assert lf.endswith(f"lib{ROBOT}_wbc_float.so") and ld.endswith(f"lib{ROBOT}_wbc.so") and os.path.exists(ld)
    assert ct.c_int.in_dll(ct.CDLL(lf), "wbc_real_size").value == 4
    assert ct.c_int.in_dll(ct.CDLL(ld), "wbc_real_size").value == 8
    g = GeneratedTick(ROBOT, "phqp", library=lf)             # a library path: read as what it was built as
    assert g.ra.real is ct.c_float and library_real(g.lib).dtype == np.float32
    # the work constants of <robot>_wbc.h (the double sizes) are enough for the float build
    size = getattr(g.lib, f"{ROBOT}_wbc_work_size")
    size.restype = ct.c_size_t
    header = open(os.path.join(generated_folder(ROBOT), f"{ROBOT}_wbc.h")).read()
    const = int(header.split(f"#define {ROBOT.upper()}_WBC_WORK_BYTES ")[1].split("u")[0])
    assert 0 < size() <= const


@pytest.mark.parametrize("kind", ["pinv", "phqp", "phwqp"])
def test_float_torques_follow_double(kind):
    """Float torques within 1e-3 of the double build's (norm-wise, relative to the double torque), status
    OK, on random states near standing and anywhere in the limits."""
    gd, gf, rc = GeneratedTick(ROBOT, kind), GeneratedTick(ROBOT, kind, real="float"), controller(ROBOT, kind)
    for seed in SEEDS:
        q, v, _, ref = tick_input(rc.cm, seed, calm=seed % 2 == 0)
        d, f = gd.compute(q, v, ref), gf.compute(q, v, ref)
        assert d["status"] == 0 and f["status"] == 0, (d["message"], f["message"])
        assert f["tau"].dtype == np.float64
        assert rel_norm(f["tau"], d["tau"]) < 1e-3, (seed, rel_norm(f["tau"], d["tau"]))
        assert rel_norm(f["Fc"], d["Fc"]) < 1e-3, seed


def _with_regularization(g, reg):
    g.config = type(g.config).from_buffer_copy(g.config)    # the library's config is const
    g.config.regularization = reg
    return g


def test_float_pwqp_follows_double_with_an_eps_sized_regularization():
    """P-WQP puts every task in one QP on tau with no projector: its internal-force torques are fixed by
    the regularization alone, so the float error grows as eps / regularization (measured: 3e-2 at the
    robot.toml 1e-6, 3e-3 at 1e-5, 3e-4 at 1e-4). With regularization 1e-4 in both builds: within 1e-3."""
    gd = _with_regularization(GeneratedTick(ROBOT, "pwqp"), 1e-4)
    gf = _with_regularization(GeneratedTick(ROBOT, "pwqp", real="float"), 1e-4)
    rc = controller(ROBOT, "pwqp")
    for seed in SEEDS:
        q, v, _, ref = tick_input(rc.cm, seed, calm=seed % 2 == 0)
        d, f = gd.compute(q, v, ref), gf.compute(q, v, ref)
        assert d["status"] == 0 and f["status"] == 0, (d["message"], f["message"])
        assert rel_norm(f["tau"], d["tau"]) < 1e-3, (seed, rel_norm(f["tau"], d["tau"]))


@pytest.mark.xfail(strict=True, reason="P-WQP at the robot.toml regularization 1e-6: float error ~eps/1e-6 = 3e-2 "
                                       "(normal equations without a projector); not yet within 1e-3")
def test_float_pwqp_follows_double_at_the_robot_regularization():
    gd, gf, rc = GeneratedTick(ROBOT, "pwqp"), GeneratedTick(ROBOT, "pwqp", real="float"), controller(ROBOT, "pwqp")
    for seed in SEEDS:
        q, v, _, ref = tick_input(rc.cm, seed, calm=seed % 2 == 0)
        d, f = gd.compute(q, v, ref), gf.compute(q, v, ref)
        assert f["status"] == 0
        assert rel_norm(f["tau"], d["tau"]) < 1e-3


def test_float_motion_generator_follows_double():
    """The ch. 4 motion generators of the float library against the double one's."""
    from sim_harness.motion_oracle import MotionRef
    from sim_harness.wbc_library import GeneratedMotion
    md, mf, rc = GeneratedMotion(ROBOT), GeneratedMotion(ROBOT, real="float"), controller(ROBOT, "phqp")
    for seed in SEEDS:
        q, v, _, _ = tick_input(rc.cm, seed, calm=True)
        ref = MotionRef(com_vel=np.array([0.3, 0.1 * (seed % 3 - 1)]), com_acc=np.array([0.2, 0.0]))
        for gen in ("wholebody", "wheel"):
            d, f = md.generate(q, v, ref, gen), mf.generate(q, v, ref, gen)
            assert d["status"] == 0 and f["status"] == 0, (gen, d["message"], f["message"])
            for key in ("upsilon", "upsilon_dot", "wheel_vel", "wheel_acc"):
                assert rel_norm(f[key], d[key]) < 1e-3, (seed, gen, key, rel_norm(f[key], d[key]))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["towr_roll_flat", "towr_artificial"])
def test_float_controller_in_the_loop_passes(name):
    """The scenario's own controller (and motion generator), built in float, over the full scenario."""
    from sim_harness import run, scenarios
    scn = scenarios.get(name)
    ctrl = run.make_controller(scn.controller, scn.robot, scn.period, scn.generator, scn.profile, real="float")
    tick = getattr(ctrl, "tick", ctrl)
    assert tick.ra.real is ct.c_float
    m = run.run(scn, ctrl, None, None, plots=False)
    assert m["passed"], m["failed_checks"]
    assert m["sim_seconds"] >= scn.seconds - 1e-6


@pytest.mark.slow
def test_float_cortex_m7_single_precision_fpu(tmp_path):
    """`make static REAL=float` for a Cortex-M7 with the single-precision FPU (fpv5-sp-d16): the library's
    objects call no double-precision routine (no soft-float __aeabi_d*, no double libm): all its arithmetic
    is on the FPU. Under qemu its P-HQP torques, like the host float build's, are the double build's within
    1e-3 (the two float builds round differently: newlib's float libm, other instruction selection)."""
    from sim_harness import oracle as R
    from sim_harness.bench import tick as B
    from sim_harness.embedded import cross
    if cross.missing_tools("cortex_m7_sp"):
        pytest.fail(f"{', '.join(cross.missing_tools('cortex_m7_sp'))} not installed (make test installs it)")
    cm = R.load_control_model(ROBOT)
    seq = B.states(cm, 20, seed=0)
    m0 = R.measure(cm, *seq[0])
    states = str(tmp_path / "states.bin")
    B.write_states(states, seq, m0.com, len(cm.wheel_v), B.stance_sets(len(cm.contacts), 20), cm.minimal)
    nq, nv = len(seq[0][0]), len(seq[0][1])
    m7 = cross.build(ROBOT, "cortex_m7_sp", str(tmp_path), nq, nv, real="float")
    objs = os.path.join(cross.built_folder(ROBOT, "cortex_m7_sp", str(tmp_path)), "build", "static", "obj_float")
    undefined = subprocess.run(["arm-none-eabi-nm", "-u", *[os.path.join(objs, f) for f in sorted(os.listdir(objs))]],
                               capture_output=True, text=True, check=True).stdout.split()
    double = [s for s in undefined if s.startswith("__aeabi_d") or s.endswith("df3") or s.endswith("df2")
              or s in ("sin", "cos", "sqrt", "acos", "atan2", "fabs", "exp", "log")]
    assert not double, double
    assert "sqrtf" in undefined
    out = {"m7": cross.run(m7, "cortex_m7_sp", states, 2, cm.na)}
    out["host"] = cross.run(cross.build(ROBOT, "host", str(tmp_path), nq, nv, real="float"), "host", states, 2, cm.na)
    out["double"] = cross.run(cross.build(ROBOT, "host", str(tmp_path / "d"), nq, nv), "host", states, 2, cm.na)
    assert np.all(out["m7"][:, 0] == 0) and np.all(out["host"][:, 0] == 0) and np.all(out["double"][:, 0] == 0)
    for t in range(len(seq)):
        assert rel_norm(out["m7"][t, 1:], out["double"][t, 1:]) < 1e-3, t
        assert rel_norm(out["host"][t, 1:], out["double"][t, 1:]) < 1e-3, t
