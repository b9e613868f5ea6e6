"""`wbcgen bench tick ROBOT`: the generated C control tick against the Python reference, same run.

States: a slowly varying sequence around the robot's standing posture (what a control loop sees:
joint angles drifting by ~0.05 rad, small velocities), the same for both implementations. The C
driver (tick_bench.c, gcc -O2, linked with generated_c/ROBOT/build/libROBOT_wbc.a) reports per tick:
the whole tick, the generated kernel alone, and the QP-free pinv tick (so tick − pinv tick ≈ the QP
cascade with its constraint rows). The Python reference (sim_harness/reference.py) is timed on a
subset of the same states. Prints medians, max and the speed-up.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..reference import ReferenceController, measure
from ..wbc_library import REPO, build_library

HERE = os.path.dirname(os.path.abspath(__file__))
CONTROLLERS = {"pinv": 0, "pwqp": 1, "phqp": 2, "phwqp": 3}


def states(cm, T, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    phase = rng.uniform(0, 2 * np.pi, len(cm.q_stand))
    for k in range(T):
        s = np.sin(2 * np.pi * k / 500 + phase)
        q = np.r_[0.0, 0.0, 0.44, 0.0, 0.0, 0.0, 1.0, cm.q_stand + 0.05 * s]
        v = np.r_[0.01 * rng.normal(size=6), 0.05 * np.cos(2 * np.pi * k / 500 + phase)]
        out.append((q, v))
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="wbcgen bench tick", description=__doc__.splitlines()[0])
    ap.add_argument("robot", nargs="?", default="towr_isir_arm")
    ap.add_argument("--controller", default="phqp", choices=sorted(CONTROLLERS))
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--python-ticks", type=int, default=100)
    a = ap.parse_args(argv)
    ref_ctrl = ReferenceController(a.robot, a.controller)
    cm = ref_ctrl.cm
    build_library(a.robot)
    seq = states(cm, a.ticks)
    m0 = measure(cm, *seq[0])
    nw = len(cm.wheel_v)
    with tempfile.TemporaryDirectory(prefix="wbcgen-tick-") as tmp:
        blob = [float(len(seq))]
        for q, v in seq:
            blob += list(q) + list(v) + list(m0.com) + [0.0] * nw
        np.array(blob).tofile(os.path.join(tmp, "states.bin"))
        gen = os.path.join(REPO, "generated_c", a.robot)
        exe = os.path.join(tmp, "tick_bench")
        subprocess.run(["gcc", "-O2", "-std=c99", f"-DROBOT={a.robot}", "-I", gen, "-I",
                        os.path.join(REPO, "runtime_c", "include"), os.path.join(HERE, "tick_bench.c"),
                        os.path.join(gen, "build", f"lib{a.robot}_wbc.a"), "-lm", "-o", exe], check=True)
        subprocess.run([exe, os.path.join(tmp, "states.bin"), os.path.join(tmp, "out.txt"),
                        str(CONTROLLERS[a.controller])], check=True)
        res = np.loadtxt(os.path.join(tmp, "out.txt"))
    total, kernel, pinv = res[:, 0], res[:, 1], res[:, 2]
    failures = int(np.sum(res[:, 3] != 0))
    py = []
    ref = dict(com_pos=m0.com, com_vel=np.zeros(3), com_acc=np.zeros(3), wheel_pos=np.zeros(nw),
               wheel_vel=np.zeros(nw), wheel_acc=np.zeros(nw))
    for q, v in seq[: a.python_ticks]:
        t0 = time.perf_counter()
        ref_ctrl.compute(q, v, ref)
        py.append((time.perf_counter() - t0) * 1e6)
    py = np.array(py)
    print(f"tick benchmark: {a.robot}, {a.controller}, {len(cm.control.levels())} levels, n = {cm.n}, "
          f"na = {cm.na}; {len(seq)} slowly varying states (C), {len(py)} of them (Python)")
    print(f"  {'':34s} {'median':>10s} {'max':>10s}")
    print(f"  {'C tick total [us]':34s} {np.median(total):10.1f} {np.max(total):10.1f}")
    print(f"  {'  generated kernel [us]':34s} {np.median(kernel):10.1f} {np.max(kernel):10.1f}")
    print(f"  {'  pinv tick (no QP) [us]':34s} {np.median(pinv):10.1f} {np.max(pinv):10.1f}")
    print(f"  {'  => QP cascade + rows [us]':34s} {np.median(total) - np.median(pinv):10.1f}")
    print(f"  {'Python reference [us]':34s} {np.median(py):10.1f} {np.max(py):10.1f}")
    print(f"  speed-up (median Python / median C): {np.median(py) / np.median(total):.0f}x")
    print(f"  targets: median <= 40 us, max <= 150 us, >= 100x;  QP failures in the C run: {failures}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
