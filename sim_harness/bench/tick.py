"""`wbcgen bench tick ROBOT | --spec FILE.toml`: the generated C tick against the Python reference, same run.

States: a slowly varying sequence around the robot's standing posture (what a control loop sees:
joint angles drifting by ~0.05 rad, small velocities), the same for both implementations. The C
driver (tick_bench.c, gcc -O2, linked with generated_c/ROBOT/build/libROBOT_wbc.a) reports per tick:
the whole tick, the generated kernel alone, and the QP-free pinv tick (so tick − pinv tick ≈ the QP
cascade with its constraint rows). The Python reference (sim_harness/oracle.py) is timed on a
subset of the same states. Prints medians, max and the speed-up.

The C sequence is timed ``--runs`` times (each pass from a zeroed work buffer, so every pass does the
same computation per state). Two maxima are printed: the raw max over every tick of every pass, and
the worst state: the largest over the states of each state's fastest pass. On a shared machine the raw
max is the operating system's (preemptions, interrupts: the kernel alone, a fixed sequence of ~12 k
operations, shows the same spikes); the worst state is the computation's own worst case, the one a
real-time core with nothing else on it would see. Both are printed; neither hides the other.

With ``--spec FILE.toml`` (any robot, e.g. a short robot.toml of point feet) the controller is generated
into a temporary folder first, and the stance set changes every STANCE_TICKS ticks, drawn at random
among the sets of at least max(2, nc - 2) contacts (a walking robot's: every foot down, or one or two up);
the swing tasks follow the set (the tick's default). Target for a 12-joint quadruped with 4 point feet
under 2-level P-HQP: median <= 20 us and >= 100x the Python reference.

``--profile NAME`` runs a robot.toml [gain_profiles.NAME] (its gains and, if it has them, its own tasks), e.g.
``towr_isir_arm --controller phwqp --profile rough_terrain_split``: the P-HWQP hierarchy of thesis Fig. 3.6,
level 1 = {CoM, angular momentum}. For towr_isir_arm the thesis' own computation time is printed beside
(3.5.2: at most 1.2 ms per tick for P-WQP, 1.35 ms for P-HQP and P-HWQP, on an i7-7700 at 3.6 GHz).

``quad_isir`` (thesis ch. 5) is timed on the trot's stance sets (two diagonal feet down, alternating every
STANCE_TICKS ticks) under its robot.toml controller, Table 5.3's hierarchy (the centroidal task, then the
swing legs sharing one level): median <= 30 us and >= 100x the Python reference, and the legged generator
step <= 10 us.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from codegen import abi
from codegen import cli_args as A
from codegen.build import runtime_dir
from codegen.spec import load_control, load_spec

from ..oracle import OracleController, measure
from ..wbc_library import REPO, build_library

HERE = os.path.dirname(os.path.abspath(__file__))
CONTROLLERS = abi.CONTROLLER.keys()


STANCE_TICKS = 50


def stance_sets(nc: int, T: int, seed: int = 0, every: bool = False) -> np.ndarray:
    """(T, nc) stance sets: all ones, or (every) a random set of at least max(2, nc - 2) contacts drawn
    every STANCE_TICKS ticks."""
    out = np.ones((T, nc))
    if not every:
        return out
    rng = np.random.default_rng(seed)
    lo = max(2, nc - 2) if nc >= 2 else 1
    for k0 in range(0, T, STANCE_TICKS):
        m = np.zeros(nc)
        m[rng.choice(nc, size=int(rng.integers(lo, nc + 1)), replace=False)] = 1.0
        out[k0:k0 + STANCE_TICKS] = m
    return out


def write_states(path: str, seq, com, nw: int, sets, minimal) -> None:
    """The input file of tick_bench.c: T, then per tick the tree's q, v, the controller's minimal q̲, v̲
    (``minimal(q, v)``, codegen/mechanism.py), com_pos (3), wheel_pos (nw, zeros), the stance set (nc)."""
    blob = [float(len(seq))]
    for (q, v), s in zip(seq, sets):
        qm, vm = minimal(q, v)
        blob += list(q) + list(v) + list(qm) + list(vm) + list(com) + [0.0] * nw + list(s)
    np.array(blob).tofile(path)


def states(cm, T, seed=0, height=None):
    """T slowly varying states about the robot's nominal posture and base height (robot.toml [nominal])."""
    if height is None:
        height = load_spec(os.path.join(REPO, "robots", cm.name, "robot.toml")).base_height
    rng = np.random.default_rng(seed)
    out = []
    phase = rng.uniform(0, 2 * np.pi, len(cm.q_stand))
    for k in range(T):
        s = np.sin(2 * np.pi * k / 500 + phase)
        q = np.r_[0.0, 0.0, height, 0.0, 0.0, 0.0, 1.0, cm.q_stand + 0.05 * s]
        v = np.r_[0.01 * rng.normal(size=6), 0.05 * np.cos(2 * np.pi * k / 500 + phase)]
        out.append(cm.tree(q, v))                # the couplings' joints as their masters give them
    return out


ROBOTS = ("towr_isir", "towr_isir_arm", "quad_isir")     # the robots with a generated control tick


def diagonal_sets(contact_points: np.ndarray, T: int) -> np.ndarray:
    """(T, 4) the stance sets of a trot (thesis Alg. 2): two diagonal feet down, the diagonals alternating
    every STANCE_TICKS ticks. A foot's diagonal partner is the foot farthest from it in the stance."""
    p = np.asarray(contact_points, dtype=float)[:, :2]
    partner = int(np.argmax(np.linalg.norm(p - p[0], axis=1)))
    first = np.zeros(4)
    first[[0, partner]] = 1.0
    out = np.empty((T, 4))
    for k0 in range(0, T, STANCE_TICKS):
        out[k0:k0 + STANCE_TICKS] = first if (k0 // STANCE_TICKS) % 2 == 0 else 1.0 - first
    return out


def checked_profile(spec, control, profile):
    """--profile: None for [gains] and [[tasks]] (not given, or "default"), else a [gain_profiles.NAME]."""
    if profile in (None, "default"):
        return None
    if profile not in [n for n, _ in control.profiles]:
        known = ", ".join(n for n, _ in control.profiles) or "none"
        raise A.UsageError("bench tick", "--profile", f"{profile!r} is not a [gain_profiles.NAME] of {spec.name} "
                           f"(known: {known})")
    return profile


@A.reports_errors
def main(argv: list[str]) -> int:
    """Exit 0 with the table printed (targets met or not), 2 on bad input."""
    ap = A.Parser(prog="wbcgen bench tick", description=__doc__.splitlines()[0])
    ap.add_argument("robot", nargs="?", default=None, choices=ROBOTS, help="default towr_isir_arm")
    ap.add_argument("--spec", type=A.in_file, default=None,
                    help="any robot.toml instead of a thesis robot (generated into a temporary folder)")
    ap.add_argument("--controller", default=None, choices=sorted(CONTROLLERS),
                    help="default: the robot's robot.toml [control] controller")
    ap.add_argument("--profile", default=None,
                    help="a robot.toml [gain_profiles.NAME] to run (its gains and tasks); default: [gains], [[tasks]]")
    ap.add_argument("--ticks", type=A.int_in(1, 10**6), default=2000, help="C states (default 2000)")
    ap.add_argument("--python-ticks", type=A.int_in(1, 10**5), default=100, help="Python states (default 100)")
    ap.add_argument("--runs", type=A.int_in(1, 1000), default=5, help="timed passes over the C sequence (default 5)")
    a = ap.parse_args(argv)
    if a.robot is not None and a.spec is not None:
        raise A.UsageError("bench tick", "--spec", "give a robot name or --spec, not both")
    if a.profile is not None:         # before anything is generated or built
        spec = load_spec(a.spec or os.path.join(REPO, "robots", a.robot or "towr_isir_arm", "robot.toml"))
        checked_profile(spec, load_control(spec), a.profile)
    try:
        if a.spec is None:
            return _bench(a, a.robot or "towr_isir_arm", os.path.join(REPO, "generated_c", a.robot or "towr_isir_arm"))
        from ..wbc_library import generate
        with tempfile.TemporaryDirectory(prefix="wbcgen-bench-") as tmp:
            folder = os.path.join(tmp, "generated")
            generate(a.spec, folder)
            return _bench(a, os.path.abspath(a.spec), folder)
    except subprocess.CalledProcessError as e:
        err = e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes) else (e.stderr or "")
        last = err.strip().splitlines()[-1:] or [""]
        print(f"wbcgen bench tick: {os.path.basename(str(e.cmd[0]))} failed (exit {e.returncode}) {last[0]}",
              file=sys.stderr)
        return 1


def trot_times(tmp, gen, name, seq, cm, nw, runs):
    """(runs × T × 2) [µs, status] of the robot's generated legged generator (NAME_wbc_trot, trot_bench.c)
    on the states of tmp/states.bin, or None when it has none."""
    import json
    with open(os.path.join(gen, "manifest.json")) as fh:
        if not (json.load(fh).get("controller") or {}).get("trot"):
            return None
    exe = os.path.join(tmp, "trot_bench")
    qm, vm = cm.minimal(*seq[0])
    subprocess.run(["gcc", "-O2", "-std=c99", f"-DROBOT={name}", f"-DTREE_NQ={len(seq[0][0])}",
                    f"-DTREE_NV={len(seq[0][1])}", f"-DMIN_NQ={len(qm)}", f"-DMIN_NV={len(vm)}", f"-DNW={nw}",
                    f"-DNC={len(cm.contacts)}", "-I", gen, "-I", os.path.join(runtime_dir(), "include"),
                    os.path.join(HERE, "trot_bench.c"), os.path.join(gen, "build", f"lib{name}_wbc.a"), "-lm",
                    "-o", exe], check=True)
    subprocess.run([exe, os.path.join(tmp, "states.bin"), os.path.join(tmp, "trot.txt"), str(runs)], check=True)
    return np.loadtxt(os.path.join(tmp, "trot.txt"), ndmin=2).reshape(runs, len(seq), -1)


def _bench(a, robot: str, gen: str) -> int:
    """robot: a thesis robot's name or a robot.toml path; gen: its generated folder."""
    spec = load_spec(robot if robot.endswith(".toml") else os.path.join(REPO, "robots", robot, "robot.toml"))
    control = load_control(spec)
    a.controller = a.controller or control.controller     # default: the robot's [control]
    profile = checked_profile(spec, control, a.profile)
    ref_ctrl = OracleController(robot, a.controller, profile=profile)
    cm = ref_ctrl.cm
    build_library(spec.name, gen)
    seq = states(cm, a.ticks, height=spec.base_height)
    m0 = measure(cm, *seq[0])
    trotting = robot == "quad_isir"          # its target is set on the trot's stance sets (thesis Tab. 5.3)
    sets = diagonal_sets(m0.pc, len(seq)) if trotting else stance_sets(len(cm.contacts), len(seq),
                                                                         every=robot.endswith(".toml"))
    nw = len(cm.wheel_v)
    with tempfile.TemporaryDirectory(prefix="wbcgen-tick-") as tmp:
        write_states(os.path.join(tmp, "states.bin"), seq, m0.com, nw, sets, cm.minimal)
        exe = os.path.join(tmp, "tick_bench")
        tree_nq, tree_nv = len(seq[0][0]), len(seq[0][1])
        subprocess.run(["gcc", "-O2", "-std=c99", f"-DROBOT={spec.name}", f"-DTREE_NQ={tree_nq}",
                        f"-DTREE_NV={tree_nv}"] + ([f"-DPROFILE={profile}"] if profile else []) + ["-I", gen, "-I",
                        os.path.join(runtime_dir(), "include"), os.path.join(HERE, "tick_bench.c"),
                        os.path.join(gen, "build", f"lib{spec.name}_wbc.a"), "-lm", "-o", exe], check=True)
        runs = max(1, a.runs)
        subprocess.run([exe, os.path.join(tmp, "states.bin"), os.path.join(tmp, "out.txt"),
                        str(CONTROLLERS[a.controller]), str(runs)], check=True)
        res = np.loadtxt(os.path.join(tmp, "out.txt"), ndmin=2).reshape(runs, len(seq), -1)
        trot = trot_times(tmp, gen, spec.name, seq, cm, nw, runs)
    total, kernel, pinv = res[:, :, 0], res[:, :, 1], res[:, :, 2]
    failures = int(np.sum(res[0, :, 3] != 0))
    py = []
    ref = dict(com_pos=m0.com, com_vel=np.zeros(3), com_acc=np.zeros(3), wheel_pos=np.zeros(nw),
               wheel_vel=np.zeros(nw), wheel_acc=np.zeros(nw))
    for (q, v), s in list(zip(seq, sets))[: a.python_ticks]:
        ref["contact_active"] = s.astype(int)
        t0 = time.perf_counter()
        ref_ctrl.compute(q, v, ref)
        py.append((time.perf_counter() - t0) * 1e6)
    py = np.array(py)
    print(f"tick benchmark: {spec.name}" + (f" [gain_profiles.{profile}]" if profile else "") +
          f", {a.controller}, {len(cm.control.levels())} levels, {len(cm.control.tasks)} tasks, n = {cm.n}, "
          f"na = {cm.na}, {len(cm.contacts)} contacts; {len(seq)} slowly varying states x {runs} runs (C), "
          f"{len(py)} of them (Python)" + ("; trot stance sets (diagonal pairs)" if trotting
                                            else "; stance sets drawn at random" if sets.min() == 0 else ""))
    print(f"  {'':34s} {'median':>10s} {'max':>10s} {'worst state':>12s}")

    def row(name, x):
        print(f"  {name:34s} {np.median(x):10.1f} {np.max(x):10.1f} {np.max(np.min(x, axis=0)):12.1f}")
    row("C tick total [us]", total)
    row("  generated kernel [us]", kernel)
    row("  pinv tick (no QP) [us]", pinv)
    print(f"  {'  => QP cascade + rows [us]':34s} {np.median(total) - np.median(pinv):10.1f}")
    print(f"  {'Python reference [us]':34s} {np.median(py):10.1f} {np.max(py):10.1f}")
    if trot is not None:
        row("legged generator step [us]", trot[:, :, 0])
        gen_failures = int(np.sum(trot[0, :, 1] != 0))
    med, worst, raw = np.median(total), np.max(np.min(total, axis=0)), np.max(total)
    ratio = np.median(py) / med
    print(f"  speed-up (median Python / median C): {ratio:.0f}x")
    print(f"  worst state = max over the states of the fastest of the {runs} runs; max = raw, with the OS's "
          f"preemptions (see the kernel's)")
    def verdict(ok):          # a target with a failed tick is not met, however fast
        return "met" if ok and failures == 0 else "MISSED"
    if trot is not None:
        print(f"  target of the legged generator step (thesis 5.3, NAME_wbc_trot): median <= 10 us: "
              f"{'met' if np.median(trot[:, :, 0]) <= 10 and gen_failures == 0 else 'MISSED'} "
              f"({np.median(trot[:, :, 0]):.1f}); failed steps: {gen_failures}")
    if trotting:
        print(f"  targets (thesis ch. 5 trot, Table 5.3: 2 levels after the mechanism and the contacts, the swing "
              f"legs sharing level 2 as robot.toml's phwqp has them): median <= 30 us: "
              f"{verdict(med <= 30)} ({med:.1f}); >= 100x: {verdict(ratio >= 100)} ({ratio:.0f}x);  QP failures "
              f"in the C run: {failures}")
    elif robot.endswith(".toml"):
        print(f"  targets (set for a 12-joint quadruped, 4 point feet, 2-level P-HQP): median <= 20 us: "
              f"{verdict(med <= 20)} ({med:.1f}); >= 100x: {verdict(ratio >= 100)} ({ratio:.0f}x);  QP failures "
              f"in the C run: {failures}")
    else:
        if spec.name == "towr_isir_arm":
            bound = 1200.0 if a.controller == "pwqp" else 1350.0
            print(f"  thesis 3.5.2 (i7-7700, 3.6 GHz, Gazebo loop): at most {bound:.0f} us per tick for "
                  f"{a.controller}; this run: worst state {worst:.1f} us = {100 * worst / bound:.1f} % of it, "
                  f"raw max {raw:.1f} us = {100 * raw / bound:.1f} %")
        print(f"  targets (set for towr_isir_arm under 3-level P-HQP): median <= 40 us: {verdict(med <= 40)} ({med:.1f}); max <= 150 us: worst state "
              f"{verdict(worst <= 150)} ({worst:.1f}), raw {verdict(raw <= 150)} ({raw:.1f}); >= 100x: "
              f"{verdict(ratio >= 100)} ({ratio:.0f}x);  QP failures in the C run: {failures}")
    return 0


if __name__ == "__main__":
    sys.exit(A.run_main(main, sys.argv[1:]))
