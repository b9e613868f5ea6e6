"""The generated CMakeLists.txt builds the same controller as the Makefile: lib<robot>_wbc from the
kernels, <robot>_wbc_step.c and runtime_c, giving the same torques bit for bit."""
import os
import shutil
import subprocess

import numpy as np
import pytest

from conftest import REPO
from sim_harness.wbc_library import GeneratedTick
from test_tick import controller, tick_input

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed (make setup installs it)")]


def test_cmake_controller_equals_the_makefile_one(tmp_path):
    robot = "towr_isir"
    src = os.path.join(REPO, "generated_c", robot)
    subprocess.run(["cmake", "-S", src, "-B", str(tmp_path), "-DCMAKE_C_FLAGS=-O2",
                    f"-DWBCGEN_RUNTIME={os.path.join(REPO, 'runtime_c')}"], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(tmp_path), "-j2", "--target", f"{robot}_wbc", f"{robot}_wbc_static"],
                   check=True, capture_output=True)
    lib = tmp_path / f"lib{robot}_wbc.so"
    assert lib.exists() and (tmp_path / f"lib{robot}_wbc.a").exists()
    rc = controller(robot, "phqp")
    by_cmake, by_make = GeneratedTick(robot, "phqp", library=str(lib)), GeneratedTick(robot, "phqp")
    for seed in range(3):
        q, v, _, ref = tick_input(rc.cm, seed, calm=True)
        a, b = by_cmake.compute(q, v, ref), by_make.compute(q, v, ref)
        assert a["status"] == b["status"] == 0
        assert np.array_equal(a["tau"], b["tau"])


def test_cmake_refuses_a_folder_that_is_not_the_runtime(tmp_path):
    """A generated folder copied elsewhere and configured without WBCGEN_RUNTIME stops at configure time
    with the fix in the message (not a library with unresolved runtime symbols)."""
    robot = "towr_isir"
    gen = tmp_path / "gen"
    shutil.copytree(os.path.join(REPO, "generated_c", robot), gen, ignore=shutil.ignore_patterns("build"))
    r = subprocess.run(["cmake", "-S", str(gen), "-B", str(tmp_path / "b")], capture_output=True, text=True)
    assert r.returncode != 0 and "is not wbcgen's runtime_c folder" in r.stderr, r.stderr
