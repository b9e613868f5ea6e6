"""The generated per-robot tick (generated_c/<robot>/<robot>_wbc_step.c + runtime_c), end to end:
generated kernel + C tick against the Pinocchio-based Python reference, statuses, sanitizers."""
import glob
import os
import subprocess

import numpy as np
import pytest

from conftest import REPO
from sim_harness.oracle import measure
from sim_harness.wbc_library import GeneratedTick
from test_tick import controller, rel, tick_input

ROBOTS = ("towr_isir", "towr_isir_arm")


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("kind", ["pinv", "pwqp", "phqp", "phwqp"])
def test_generated_tick_equals_reference(robot, kind):
    g, rc = GeneratedTick(robot, kind), controller(robot, kind)
    for seed in range(4):
        q, v, _, ref = tick_input(rc.cm, seed, calm=seed % 2 == 0)
        out, co = rc.compute(q, v, ref), g.compute(q, v, ref)
        assert co["status"] == 0, co["message"]
        assert rel(co["tau"], out["tau"]) < 1e-8
        assert rel(co["Fc"], out["Fc"]) < 1e-8


def test_nan_state_is_a_status_not_a_nan_torque():
    g = GeneratedTick("towr_isir", "phqp")
    rc = controller("towr_isir", "phqp")
    q, v, _, ref = tick_input(rc.cm, 0)
    for bad in ("q", "v"):
        qq, vv = q.copy(), v.copy()
        (qq if bad == "q" else vv)[8] = np.nan
        co = g.compute(qq, vv, ref)
        assert co["status"] == -4 and np.all(co["tau"] == 0.0)
    co = g.compute(q, v, dict(ref, wheel_acc=np.full(4, np.inf)))
    assert co["status"] == -4 and np.all(np.isfinite(co["tau"]))


@pytest.mark.slow
def test_sanitized_tick_runs_clean(tmp_path):
    """ASan + UBSan build of the whole tick (kernel, QP, linear algebra, controllers) on a sequence of
    states for every controller."""
    from sim_harness.bench import tick
    robot = "towr_isir_arm"
    gen = f"{REPO}/generated_c/{robot}"
    sources = [f"{gen}/{robot}_wbc_step.c", *glob.glob(f"{gen}/src/{robot}_wbc_kernels.c"),
               *glob.glob(f"{gen}/src/{robot}_motion.c"),
               *glob.glob(f"{REPO}/runtime_c/src/*.c")]
    exe = tmp_path / "tick_asan"
    subprocess.run(["clang", "-O1", "-g", "-std=c99", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                    f"-DROBOT={robot}", "-I", gen, "-I", f"{REPO}/runtime_c/include",
                    f"{REPO}/sim_harness/bench/tick_bench.c", *sources, "-lm", "-o", str(exe)], check=True)
    rc = controller(robot, "phqp")
    seq = tick.states(rc.cm, 30)
    m0 = measure(rc.cm, *seq[0])
    tick.write_states(str(tmp_path / "states.bin"), seq, m0.com, 4, np.ones((len(seq), 4)), rc.cm.minimal)
    for ctrl in range(4):
        subprocess.run([str(exe), str(tmp_path / "states.bin"), str(tmp_path / "out.txt"), str(ctrl)], check=True,
                       env=dict(os.environ, ASAN_OPTIONS="detect_leaks=0"))
        res = np.loadtxt(tmp_path / "out.txt")
        assert np.all(res[:, 3] == 0)
