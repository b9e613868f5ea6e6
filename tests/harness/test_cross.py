"""The generated controller off x86 (sim_harness/embedded/cross.py): `make static` with the aarch64 and the
Cortex-M7 cross-compilers, the same recorded states through ROBOT_wbc_step under qemu user mode, every
controller; aarch64 gives the host's torques bit for bit, the Cortex-M7 within 1e-9 relative (its libm may
round differently). The states: the tick benchmark's about the nominal posture, each stance set."""
import os

import numpy as np
import pytest

from sim_harness import oracle as R
from sim_harness.bench import tick as B
from sim_harness.embedded import cross

T = 2 * B.STANCE_TICKS   # two stance sets
CONTROLLERS = (0, 1, 2, 3)   # pinv, P-WQP, P-HQP, P-HWQP (wbc_abi.h)


def _states(robot, path):
    cm = R.load_control_model(robot)
    seq = B.states(cm, T, seed=4)
    nc = len(cm.contacts)
    m0 = R.measure(cm, *seq[0])
    sets = B.diagonal_sets(m0.pc, T) if robot == "quad_isir" else B.stance_sets(nc, T, seed=4, every=True)
    B.write_states(path, seq, m0.com, len(cm.wheel_v), sets, cm.minimal)
    return cm, seq


@pytest.mark.parametrize("robot", ["towr_isir", pytest.param("quad_isir", marks=pytest.mark.slow),
                                   pytest.param("towr_isir_arm", marks=pytest.mark.slow)])
def test_aarch64_and_cortex_m7_give_the_host_torques(robot, tmp_path):
    for target in cross.TARGETS:
        if cross.missing_tools(target):
            pytest.fail(f"{', '.join(cross.missing_tools(target))} not installed (make test installs it)")
    states = str(tmp_path / "states.bin")
    cm, seq = _states(robot, states)
    out = {}
    for target in cross.TARGETS:
        exe = cross.build(robot, target, str(tmp_path), len(seq[0][0]), len(seq[0][1]))
        out[target] = np.stack([cross.run(exe, target, states, c, cm.na) for c in CONTROLLERS])
    host = out["host"]
    assert host.shape == (len(CONTROLLERS), T, 1 + cm.na)
    assert np.all(host[:, :, 0] == 0), "every tick of the host run succeeds (torques, not zeros, compared)"
    assert np.abs(host[:, :, 1:]).max() > 1.0
    assert np.array_equal(out["aarch64"], host)
    scale = np.abs(host[:, :, 1:]).max(axis=2, keepdims=True)
    assert np.array_equal(out["cortex_m7"][:, :, 0], host[:, :, 0])
    assert np.max(np.abs(out["cortex_m7"][:, :, 1:] - host[:, :, 1:]) / scale) <= 1e-9


def test_make_static_compiles_without_pic_and_keeps_cflags(tmp_path):
    """`make static CC=… CFLAGS=…` (the README's embedded lines): every compile line has the given CFLAGS,
    -ffp-contract=off and no -fPIC; STATIC_DIR keeps one folder per target."""
    import subprocess
    r = subprocess.run(["make", "-n", "-B", "static", "CC=arm-none-eabi-gcc", f"CFLAGS=-std=c99 -O2 {cross.M7_FLAGS}",
                        "STATIC_DIR=build/m7"], cwd=os.path.join(cross.REPO, "generated_c", "towr_isir"),
                       capture_output=True, text=True, check=True)
    compiles = [line for line in r.stdout.splitlines() if "arm-none-eabi-gcc" in line and " -c " in line]
    assert len(compiles) > 20
    for line in compiles:
        assert cross.M7_FLAGS in line and "-ffp-contract=off" in line and "-fPIC" not in line and "build/m7/obj/" in line
    assert "build/m7/libtowr_isir_wbc.a" in r.stdout
