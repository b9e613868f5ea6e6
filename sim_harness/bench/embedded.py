"""``wbcgen bench embedded ROBOT``: instructions per control tick on a Cortex-M7, exact, beside the host's.

The generated controller is built for the Cortex-M7 as an embedded user builds it (`make static`,
arm-none-eabi-gcc -O2 -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard, sim_harness/embedded/cross.py)
and run under qemu user mode one instruction per translation block (-singlestep -d nochain,exec): every
executed Thumb-2 instruction is one trace line, and the lines between the driver's tick_begin and tick_end
(sim_harness/embedded/torque_driver.c) are that tick's instructions. The states are the tick benchmark's
(sim_harness/bench/tick.py: about the nominal posture; QuadISIR's stance sets alternate diagonally). The host
figure is callgrind's instruction count of the same driver inside ``ROBOT_wbc_step``, over the same states
(x86-64, gcc -O2). ``--real float``: the WBC_REAL=float build, on the Cortex-M7 with the single-precision
FPU (-mfpu=fpv5-sp-d16; the host's float build beside it). Printed: the mean and the worst state, and the time they take at 600 MHz if every
instruction took one cycle (a lower bound: the M7's double-precision divide and square root take more).

Then the memory a firmware needs, from the same Cortex-M7 build: text, data and bss of the library's
parts (arm-none-eabi-size: the generated kernels, ROBOT_wbc_step.c, runtime_c), the work buffers the
caller provides (ROBOT_wbc_work_size() and, where the robot has them, the motion and trot generators'),
the largest stack frames (gcc -fstack-usage) and the worst stack chain of each entry point (gcc
-fcallgraph-info=su: the deepest sum of frames along the static call graph; libm and libc callees are
named, not counted).
"""
from __future__ import annotations

import glob
import os
import re
import subprocess
import sys
import tempfile
import threading

import numpy as np

from codegen import cli_args as A
from codegen.errors import WbcgenError

from ..embedded import cross
from . import tick as B

ROBOTS = B.ROBOTS
CONTROLLERS = {"pinv": 0, "pwqp": 1, "phqp": 2, "phwqp": 3}
CLOCK_HZ = 600e6
PERIOD_S = 0.002


def count_between_marks(lines) -> list[int]:
    """Instructions between each tick_begin and the following tick_end entry in a qemu exec trace (one
    instruction per line; the symbol is the line's last word)."""
    counts, inside, n, prev = [], False, 0, ""
    for line in lines:
        sym = line.rsplit(None, 1)[-1] if line.startswith("Trace") else ""
        if not sym:
            continue
        if sym == "tick_begin" and prev != "tick_begin":
            inside, n = True, 0
        elif sym == "tick_end" and prev != "tick_end" and inside:
            counts.append(n)
            inside = False
        elif inside and sym != "tick_begin":
            n += 1
        prev = sym
    return counts


def m7_counts(exe: str, states: str, controller: int) -> list[int]:
    """Per tick: the Cortex-M7 instructions of ROBOT_wbc_step, from a qemu exec trace streamed through a
    FIFO (it would be gigabytes as a file)."""
    with tempfile.TemporaryDirectory(prefix="wbcgen-m7-") as tmp:
        fifo = os.path.join(tmp, "trace")
        os.mkfifo(fifo)
        result: list = []
        reader = threading.Thread(target=lambda: result.append(count_between_marks(open(fifo, errors="replace"))))
        reader.start()
        subprocess.run([*cross.TARGETS["cortex_m7"]["emulator"], "-singlestep", "-d", "nochain,exec", "-D", fifo,
                        exe, states, os.path.join(tmp, "out.bin"), str(controller)], check=True, capture_output=True)
        reader.join()
    return result[0]


def host_counts(exe: str, states: str, controller: int, robot: str) -> float:
    """Mean instructions per tick inside ROBOT_wbc_step on the host (callgrind, --toggle-collect)."""
    with tempfile.TemporaryDirectory(prefix="wbcgen-cg-") as tmp:
        out = os.path.join(tmp, "cg.out")
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        f"--toggle-collect={robot}_wbc_step", exe, states, os.path.join(tmp, "o.bin"), str(controller)],
                       check=True, capture_output=True)
        text = open(out).read()
    m = re.search(r"^summary:\s+(\d+)", text, re.M) or re.search(r"^totals:\s+(\d+)", text, re.M)
    return float(m.group(1))


def parts_sizes(gen: str, robot: str) -> dict:
    """{part: (text, data, bss)} of the Cortex-M7 objects of a built folder (cross.built_folder)."""
    objs = sorted(glob.glob(os.path.join(gen, "build", "static", "obj*", "*.o")))
    out = subprocess.run(["arm-none-eabi-size", *objs], capture_output=True, text=True, check=True).stdout
    parts: dict = {"generated kernels (all of src/)": [0, 0, 0], f"{robot}_wbc_step.c": [0, 0, 0], "runtime_c": [0, 0, 0]}
    for line in out.splitlines()[1:]:
        f = line.split()
        name = os.path.basename(f[5])
        part = "runtime_c" if name.startswith("rt_") else (f"{robot}_wbc_step.c" if name == f"{robot}_wbc_step.o"
                                                           else "generated kernels (all of src/)")
        for k in range(3):
            parts[part][k] += int(f[k])
    return {k: tuple(v) for k, v in parts.items()}


def largest_frames(gen: str, top: int = 3) -> list[tuple[int, str]]:
    """The ``top`` largest stack frames [bytes] and their functions (gcc -fstack-usage .su files)."""
    frames = []
    for su in glob.glob(os.path.join(gen, "build", "static", "obj*", "*.su")):
        for line in open(su):
            f = line.rsplit("\t", 2)
            if len(f) == 3 and f[1].isdigit():
                frames.append((int(f[1]), f[0].rsplit(":", 1)[-1]))
    return sorted(frames, reverse=True)[:top]


_CI_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
_CI_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
_CI_BYTES = re.compile(r"\\n(\d+) bytes \((static|dynamic[^)]*)\)")


def call_graph(gen: str) -> tuple[dict, dict]:
    """The Cortex-M7 build's call graph from gcc -fcallgraph-info=su (.ci files): ({(file, function):
    frame bytes}, {(file, function): [callee titles]}) for every function the library defines."""
    frames, calls = {}, {}
    for ci in sorted(glob.glob(os.path.join(gen, "build", "static", "obj*", "*.ci"))):
        text = open(ci).read()
        f = os.path.basename(ci)
        for title, label in _CI_NODE.findall(text):
            m = _CI_BYTES.search(label)
            if m:
                frames[(f, title)] = int(m.group(1))
        for src, dst in _CI_EDGE.findall(text):
            calls.setdefault((f, src), []).append(dst)
    return frames, calls


INDIRECT = "__indirect_call"


def worst_stack_chain(frames: dict, calls: dict, root: str, indirect: dict | None = None
                      ) -> tuple[int, list[tuple[str, int]], list[str]]:
    """(bytes, [(function, frame)] from ``root`` down, external callees) of the deepest call chain.

    A call resolves to the caller's file first (static functions), else to the one file that defines it;
    a callee no object defines (libm, memcpy) counts 0 bytes and is listed. An indirect call (the runtime's
    kernel pointers, the QP's chunk table) may reach any static function that nothing calls directly, of
    the caller's file or of the files ``indirect[caller's file]`` names (runtime_c's wbc_step.c calls the
    kernel wrappers of the generated step through its descriptors): the deepest of them is taken. A
    recursive cycle raises."""
    by_name: dict = {}
    for f, fn in frames:
        by_name.setdefault(fn, []).append(f)
    called = {c for callees in calls.values() for c in callees}
    external: set = set()
    memo: dict = {}

    def resolve(f, name):
        if (f, name) in frames:
            return [(f, name)]
        if name == INDIRECT:
            files = (f, *(indirect or {}).get(f, ()))
            return [n for n in frames if n[0] in files and ".c:" in n[1] and n[1] not in called]
        files = by_name.get(name, [])
        return [(files[0], name)] if len(files) == 1 else []

    def deepest(node, path):
        if node in path:
            raise ValueError(f"recursive call chain through {node[1]}")
        if node not in memo:
            best, chain = 0, []
            for callee in calls.get(node, []):
                targets = resolve(node[0], callee)
                if not targets:
                    external.add(callee)
                for target in targets:
                    depth, sub = deepest(target, path | {node})
                    if depth > best:
                        best, chain = depth, sub
            memo[node] = (frames[node] + best, [(node[1], frames[node])] + chain)
        return memo[node]

    start = resolve("", root)
    if len(start) != 1:
        raise ValueError(f"{root} is not in the call graph")
    depth, chain = deepest(start[0], frozenset())
    return depth, chain, sorted(external)


def work_sizes(robot: str) -> dict:
    """{buffer: bytes} of the host build: what ROBOT_wbc_work_size() and the generators' sizes return (the
    layouts hold doubles and ints only, the same on a 32-bit target)."""
    import ctypes as ct
    from ..wbc_library import build_library
    lib = ct.CDLL(build_library(robot))
    out = {}
    for what, fn in (("tick", "wbc_work_size"), ("motion generator", "wbc_motion_work_size"),
                     ("trot generator", "wbc_trot_work_size")):
        f = getattr(lib, f"{robot}_{fn}", None)
        if f is not None:
            f.restype = ct.c_size_t
            out[what] = int(f())
    return out


def main(argv=None) -> int:
    ap = A.Parser(prog="wbcgen bench embedded", description=__doc__.splitlines()[0])
    ap.add_argument("robot", choices=ROBOTS)
    ap.add_argument("--controller", choices=list(CONTROLLERS), default="phqp")
    ap.add_argument("--states", type=A.int_in(1, 500), default=20, help="recorded states (default 20)")
    ap.add_argument("--real", choices=("double", "float"), default="double",
                    help="float: the WBC_REAL=float build, single-precision FPU")
    a = ap.parse_args(argv)
    m7 = "cortex_m7_sp" if a.real == "float" else "cortex_m7"
    missing = cross.missing_tools(m7) + [t for t in ("valgrind",) if not shutil_which(t)]
    if missing:
        raise WbcgenError("bench embedded", missing[0], "not installed: make setup installs it")
    from .. import oracle as R
    cm = R.load_control_model(a.robot)
    seq = B.states(cm, a.states, seed=0)
    m0 = R.measure(cm, *seq[0])
    sets = B.diagonal_sets(m0.pc, a.states) if a.robot == "quad_isir" else B.stance_sets(len(cm.contacts), a.states)
    c = CONTROLLERS[a.controller]
    with tempfile.TemporaryDirectory(prefix="wbcgen-embedded-") as tmp:
        states = os.path.join(tmp, "states.bin")
        B.write_states(states, seq, m0.com, len(cm.wheel_v), sets, cm.minimal)
        exe = cross.build(a.robot, m7, tmp, len(seq[0][0]), len(seq[0][1]),
                          extra_cflags="-fstack-usage -fcallgraph-info=su", real=a.real)
        gen = cross.built_folder(a.robot, m7, tmp)
        m7 = np.array(m7_counts(exe, states, c))
        parts, frames = parts_sizes(gen, a.robot), largest_frames(gen)
        graph = call_graph(gen)
        chains = {fn: worst_stack_chain(*graph, fn, indirect_calls(a.robot)) for fn in entry_points(a.robot, graph[0])}
        host = host_counts(cross.build(a.robot, "host", tmp, len(seq[0][0]), len(seq[0][1]), real=a.real), states, c,
                           a.robot) / a.states
    if m7.size != a.states:
        raise WbcgenError("bench embedded", "trace", f"{m7.size} ticks counted, {a.states} run")
    worst = int(np.argmax(m7))
    print(f"{a.robot} {a.controller}, {a.real}, {a.states} states (instructions per tick of {a.robot}_wbc_step):")
    print(f"  Cortex-M7 Thumb-2 (qemu, exact): mean {m7.mean():,.0f}, worst {m7[worst]:,} (state {worst})")
    print(f"  host x86-64 (callgrind):         mean {host:,.0f}")
    for label, n in (("mean", m7.mean()), ("worst", m7[worst])):
        print(f"  at {CLOCK_HZ / 1e6:.0f} MHz, one cycle each: {label} {n / CLOCK_HZ * 1e3:.2f} ms of the "
              f"{PERIOD_S * 1e3:.0f} ms period (a lower bound)")
    print("  memory of the Cortex-M7 build [bytes]:   text     data      bss")
    for part, (text, data, bss) in parts.items():
        print(f"    {part:34s} {text:8d} {data:8d} {bss:8d}")
    for what, n in work_sizes(a.robot).items():
        print(f"    work buffer of the {what:18s} {n:8d} (8-byte aligned, the caller's)")
    print("    largest stack frames: " + ", ".join(f"{fn} {n}" for n, fn in frames))
    for fn, (depth, chain, external) in chains.items():
        print(f"    worst stack chain of {fn}: {depth} bytes: " + " > ".join(f"{os.path.basename(f)} {n}" for f, n in chain)
              + (f" (not counted: {', '.join(external)})" if external else ""))
    return 0


def indirect_calls(robot: str) -> dict:
    """Where the library's indirect calls may go beyond their own file: runtime_c/src/wbc_step.c calls the
    kernel wrappers of the generated ROBOT_wbc_step.c through its descriptors (objects rt_<file>.o)."""
    return {"rt_wbc_step.ci": (f"{robot}_wbc_step.ci",)}


def entry_points(robot: str, frames: dict) -> list[str]:
    """The library's entry points a firmware calls each tick: the step, and the motion / trot generator."""
    names = {fn for _, fn in frames}
    return [fn for fn in (f"{robot}_wbc_step", f"{robot}_wbc_motion", f"{robot}_wbc_trot") if fn in names]


def shutil_which(tool: str) -> bool:
    import shutil
    return shutil.which(tool) is not None


if __name__ == "__main__":
    sys.exit(A.run_main(main))
