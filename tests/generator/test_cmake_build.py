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


def test_cmake_bare_metal_static_library(tmp_path):
    """CMAKE_SYSTEM_NAME=Generic with arm-none-eabi-gcc (the README's Cortex-M7 lines): only the static
    libraries, strict C99 (no GNU extensions, which would let gcc contract into FMAs), -ffp-contract=off
    and no -fPIC on every object, and the library links into a bare-metal program (no heap, no stdio)."""
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.fail("arm-none-eabi-gcc is not installed (make test installs it)")
    robot = "towr_isir"
    m7 = "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard"
    subprocess.run(["cmake", "-S", os.path.join(REPO, "generated_c", robot), "-B", str(tmp_path),
                    "-DCMAKE_SYSTEM_NAME=Generic", "-DCMAKE_C_COMPILER=arm-none-eabi-gcc",
                    "-DCMAKE_TRY_COMPILE_TARGET_TYPE=STATIC_LIBRARY", f"-DCMAKE_C_FLAGS={m7}",
                    "-DCMAKE_BUILD_TYPE=Release", f"-DWBCGEN_RUNTIME={os.path.join(REPO, 'runtime_c')}"],
                   check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(tmp_path), "-j2", "--target", f"{robot}_wbc_static"], check=True,
                   capture_output=True)
    for part in (f"{robot}_objects", f"{robot}_wbc_objects"):
        flags = (tmp_path / "CMakeFiles" / f"{part}.dir" / "flags.make").read_text()
        assert "-std=c99" in flags and "gnu99" not in flags and "-ffp-contract=off" in flags and "-fPIC" not in flags
    assert not (tmp_path / f"lib{robot}_wbc.so").exists()
    main = tmp_path / "main.c"
    main.write_text('#include "towr_isir_wbc.h"\nstatic double work[1 << 15];\n'
                    'int main(void) { double q[64] = {0}, v[64] = {0}, tau[64]; wbc_reference r = {0};\n'
                    '  q[6] = 1.0; return towr_isir_wbc_step(q, v, &r, 0, work, sizeof work, tau, 0); }\n')
    subprocess.run(["arm-none-eabi-gcc", *m7.split(), "-O2", "-I", os.path.join(REPO, "generated_c", robot),
                    "-I", os.path.join(REPO, "runtime_c", "include"), str(main), str(tmp_path / f"lib{robot}_wbc.a"),
                    "-lm", "-specs=nano.specs", "-specs=nosys.specs", "-Wl,--gc-sections", "-o", str(tmp_path / "fw.elf")],
                   check=True, capture_output=True)
    nm = subprocess.run(["arm-none-eabi-nm", str(tmp_path / "fw.elf")], capture_output=True, text=True, check=True).stdout
    assert " towr_isir_wbc_step" in nm
    for bad in ("malloc", "printf", "fopen"):
        assert f" {bad}\n" not in nm and f" _{bad}_r\n" not in nm
