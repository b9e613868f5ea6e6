"""The generated controller built for other CPUs and run under emulation, for the cross-target equality
tests (tests/harness/test_embedded.py): the same states through ``ROBOT_wbc_step`` on the host, on aarch64
(aarch64-linux-gnu-gcc, static, qemu-aarch64-static) and on a Cortex-M7 (arm-none-eabi-gcc with
-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard, newlib-nano, arm_linux_shim.c for its system calls, run by
qemu-arm-static: Thumb-2 and VFPv5 code in qemu's user mode; no board peripherals are involved).

    exe = build(robot, target, work_dir)          # make static in a copy of generated_c/ROBOT, then the driver
    out = run(exe, target, states_bin, controller)   # (T, 1 + na): status, torques per tick

Every build is the generated Makefile's `make static` with the target's CC and CFLAGS (strict C99, no FP
contraction: the Makefile's default), the way the README tells an embedded user to build. The tools come
from apt (gcc-aarch64-linux-gnu, gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-user-static), which the
project's set-up installs.
"""
from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np

from codegen.build import runtime_dir

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
M7_FLAGS = "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard"
M7_SP_FLAGS = "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-sp-d16 -mfloat-abi=hard"   # the M7 with a single-precision FPU
TARGETS = {
    "host": dict(cc="cc", cflags="-std=c99 -O2", ldflags=[], emulator=[]),
    "aarch64": dict(cc="aarch64-linux-gnu-gcc", cflags="-std=c99 -O2", ldflags=["-static"],
                    emulator=["qemu-aarch64-static"]),
    "cortex_m7": dict(cc="arm-none-eabi-gcc", cflags=f"-std=c99 -O2 {M7_FLAGS}",
                      ldflags=["-specs=nano.specs", "-nostartfiles", os.path.join(HERE, "arm_linux_shim.c")],
                      emulator=["qemu-arm-static", "-cpu", "max"]),
}
# targets for the float build only (real="float"): not among the cross-target equality tests' TARGETS
FLOAT_TARGETS = {
    "cortex_m7_sp": dict(TARGETS["cortex_m7"], cflags=f"-std=c99 -O2 {M7_SP_FLAGS}"),
}


def _target(name: str) -> dict:
    return TARGETS[name] if name in TARGETS else FLOAT_TARGETS[name]


def missing_tools(target: str) -> list[str]:
    t = _target(target)
    return [tool for tool in [t["cc"], *t["emulator"][:1]] if shutil.which(tool) is None]


def build(robot: str, target: str, work: str, tree_nq: int, tree_nv: int, folder: str | None = None,
          extra_cflags: str = "", real: str = "double") -> str:
    """The driver for ``target``, linked with lib<robot>_wbc.a from `make static` in a copy of the
    generated folder (default generated_c/<robot>) under ``work`` (built_folder() names it); returns the
    executable's path. ``extra_cflags`` go to the library's objects only (e.g. -fstack-usage); ``real``:
    "float" builds lib<robot>_wbc_float.a (make static REAL=float) and the driver with -DWBC_REAL=float."""
    if real not in ("double", "float"):
        raise ValueError(f"unknown real type {real!r} (double or float)")
    sfx = "_float" if real == "float" else ""
    t = _target(target)
    src = folder or os.path.join(REPO, "generated_c", robot)
    gen = built_folder(robot, target, work)
    if os.path.isdir(gen):
        shutil.rmtree(gen)
    shutil.copytree(src, gen, ignore=shutil.ignore_patterns("build"))
    subprocess.run(["make", "-s", "-j2", "static", f"CC={t['cc']}", f"CFLAGS={t['cflags']}",
                    f"EXTRA_CFLAGS={extra_cflags}", f"RUNTIME={runtime_dir()}", f"REAL={real}"], cwd=gen, check=True,
                   capture_output=True)
    exe = os.path.join(work, f"torque_driver_{robot}_{target}")
    subprocess.run([t["cc"], *t["cflags"].split(), *(["-DWBC_REAL=float"] if sfx else []), f"-DROBOT={robot}", f"-DTREE_NQ={tree_nq}",
                    f"-DTREE_NV={tree_nv}", "-I", gen, "-I", os.path.join(runtime_dir(), "include"),
                    os.path.join(HERE, "torque_driver.c"), os.path.join(gen, "build", "static", f"lib{robot}_wbc{sfx}.a"),
                    *t["ldflags"], "-lm", "-o", exe], check=True, capture_output=True)
    return exe


def built_folder(robot: str, target: str, work: str) -> str:
    """The copy of the generated folder that build() made for ``target`` (its objects in build/static/obj)."""
    return os.path.join(work, f"{robot}_{target}")


def run(exe: str, target: str, states: str, controller: int, na: int) -> np.ndarray:
    """(T, 1 + na): the status and the torques of each tick of the states file."""
    out = exe + ".out"
    subprocess.run([*_target(target)["emulator"], exe, states, out, str(controller)], check=True,
                   capture_output=True, timeout=600)
    return np.fromfile(out, dtype=np.float64).reshape(-1, 1 + na)
