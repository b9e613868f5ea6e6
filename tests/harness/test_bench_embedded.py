"""`wbcgen bench embedded` (sim_harness/bench/embedded.py): its Cortex-M7 instruction counter on a loop whose
instructions the disassembler lists (1000 more iterations count 1000 times the loop's length), and its
memory report against arm-none-eabi-size's own totals."""
import os
import re
import shutil
import subprocess

import pytest

from sim_harness.bench import embedded as E
from sim_harness.embedded import cross

LOOP = r"""
volatile long tick_marks;
void tick_begin(long t); void tick_end(long t);
__attribute__((noinline)) void tick_begin(long t) { tick_marks = t; }
__attribute__((noinline)) void tick_end(long t) { tick_marks = -t; }
__attribute__((noinline)) int work(int n) { int i; volatile int x = 0; for (i = 0; i < n; ++i) x += i; return x; }
int main(int argc, char **argv) { int r; (void)argv; tick_begin(0); r = work(1000 * argc); tick_end(0); return r & 1; }
"""


def test_counts_every_executed_instruction_once(tmp_path):
    for tool in ("arm-none-eabi-gcc", "arm-none-eabi-objdump", "qemu-arm-static"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} not installed (make test installs it)")
    src, exe = tmp_path / "loop.c", tmp_path / "loop"
    src.write_text(LOOP)
    t = cross.TARGETS["cortex_m7"]
    subprocess.run([t["cc"], *t["cflags"].split(), str(src), *t["ldflags"], "-o", str(exe)], check=True)
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", str(exe)], capture_output=True, text=True, check=True).stdout
    body = dis.split("<work>:")[1].split("\n\n")[0]
    addrs = [int(a, 16) for a in re.findall(r"^\s*([0-9a-f]+):", body, re.M)]
    back = re.search(r"^\s*([0-9a-f]+):.*\tb(?:ne|lt|gt|cc|cs|hi|ls)(?:\.n|\.w)?\s+([0-9a-f]+)", body, re.M)
    start, end = int(back.group(2), 16), int(back.group(1), 16)
    loop_len = sum(start <= a <= end for a in addrs)
    counts = []
    for extra in ([], ["x"]):                       # argc 1, then 2: 1000 more iterations
        log = tmp_path / f"trace{len(extra)}.log"
        subprocess.run([*t["emulator"], "-singlestep", "-d", "nochain,exec", "-D", str(log), str(exe), *extra])
        counts += E.count_between_marks(open(log))
    assert len(counts) == 2
    assert counts[1] - counts[0] == 1000 * loop_len


def test_memory_report_adds_up_to_the_library(tmp_path):
    """The parts of the Cortex-M7 library (kernels, step, runtime) add up to arm-none-eabi-size's totals of
    lib<robot>_wbc.a; the stack frames come from -fstack-usage and include the step's."""
    robot = "towr_isir"
    from sim_harness import oracle as R
    from sim_harness.bench import tick as B
    (q, v), = B.states(R.load_control_model(robot), 1)
    cross.build(robot, "cortex_m7", str(tmp_path), len(q), len(v), extra_cflags="-fstack-usage")
    gen = cross.built_folder(robot, "cortex_m7", str(tmp_path))
    parts = E.parts_sizes(gen, robot)
    lib = os.path.join(gen, "build", "static", f"lib{robot}_wbc.a")
    total = subprocess.run(["arm-none-eabi-size", "-t", lib], capture_output=True, text=True, check=True).stdout
    want = [int(x) for x in total.strip().splitlines()[-1].split()[:3]]
    assert [sum(p[k] for p in parts.values()) for k in range(3)] == want
    assert all(p[0] > 0 for p in parts.values())
    frames = E.largest_frames(gen, top=1000)
    assert frames and frames == sorted(frames, reverse=True)
    assert any(fn == f"{robot}_wbc_step_with" or fn.startswith("wbc_step") for _, fn in frames)
