"""The example firmware (examples/cortex_m7): built with its own Makefile and run on qemu-system-arm's
mps2-an500 (a Cortex-M7, semihosting), it prints each tick's status, instruction count and torques (the
bit patterns of the doubles); those torques equal the host's run of the same states file through
sim_harness/embedded/torque_driver.c (P-HQP) within 1e-9 relative (newlib's libm against glibc's), the
instruction counts are the tick's size (hundreds of thousands, not the counter's overhead), and the stack's
high-water mark stays inside the linker script's stack."""
import os
import re
import shutil
import struct
import subprocess

import numpy as np
import pytest

from sim_harness import oracle as R
from sim_harness.bench import tick as B
from sim_harness.embedded import cross

EXAMPLE = os.path.join(cross.REPO, "examples", "cortex_m7")
PHQP = 2   # wbc_abi.h: the controller the firmware's settings NULL select


def _run_firmware(build):
    for tool in ("arm-none-eabi-gcc", "qemu-system-arm"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} not installed (make test installs it)")
    r = subprocess.run(["make", "-s", "-C", EXAMPLE, "run", f"BUILD={build}"], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return r.stdout


def _parse(out):
    ticks = [line.split() for line in out.splitlines() if line.startswith("tick ")]
    status = np.array([int(t[3]) for t in ticks])
    instructions = np.array([int(t[5]) for t in ticks])
    tau = np.array([[struct.unpack(">d", bytes.fromhex(h))[0] for h in t[7:]] for t in ticks])
    return status, instructions, tau


@pytest.mark.slow
def test_firmware_on_qemu_gives_the_host_torques(tmp_path):
    build = str(tmp_path / "m7")
    out = _run_firmware(build)
    status, instructions, tau = _parse(out)
    assert len(status) == 8 and np.all(status == 0), out[-3000:]
    cm = R.load_control_model("towr_isir")
    assert tau.shape == (8, cm.na)
    seq = B.states(cm, 1, seed=4)   # the simulated robot's q and v sizes (the driver's TREE_NQ, TREE_NV)
    exe = cross.build("towr_isir", "host", str(tmp_path), len(seq[0][0]), len(seq[0][1]))
    host = cross.run(exe, "host", os.path.join(build, "states.bin"), PHQP, cm.na)
    assert np.all(host[:, 0] == 0)
    scale = np.abs(host[:, 1:]).max(axis=1, keepdims=True)
    assert scale.min() > 1.0
    assert np.max(np.abs(tau - host[:, 1:]) / scale) <= 1e-9
    # the counts: a P-HQP tick of this robot is 0.3-1.0 M Thumb-2 instructions (bench embedded measures
    # the same build), so a counter that ran off or counted nothing fails here
    assert np.all((instructions > 100_000) & (instructions < 5_000_000)), instructions
    summary = re.search(r"instructions per tick min (\d+) mean (\d+) max (\d+)", out)
    assert summary and int(summary.group(1)) == instructions.min() and int(summary.group(3)) == instructions.max()
    stack = re.search(r"stack (\d+) of (\d+) bytes used", out)
    assert stack and 1024 < int(stack.group(1)) < int(stack.group(2))
    region = re.search(r"work (\d+) bytes of a (\d+)-byte buffer in (DTCM|AXI SRAM)", out)
    assert region and region.group(1) == region.group(2)
