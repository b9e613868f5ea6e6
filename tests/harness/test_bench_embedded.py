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
    cross.build(robot, "cortex_m7", str(tmp_path), len(q), len(v), extra_cflags="-fstack-usage -fcallgraph-info=su")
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
    # the worst stack chain of the step: a real call path of the graph, its frames those of -fstack-usage
    graph = E.call_graph(gen)
    su = {fn: n for n, fn in frames}
    assert E.entry_points(robot, graph[0]) == [f"{robot}_wbc_step", f"{robot}_wbc_motion"]
    depth, chain, external = E.worst_stack_chain(*graph, f"{robot}_wbc_step", E.indirect_calls(robot))
    assert chain[0][0] == f"{robot}_wbc_step" and depth == sum(n for _, n in chain) and len(chain) >= 3
    for (a, _), (b, _) in zip(chain, chain[1:]):
        assert any(b in callees or E.INDIRECT in callees for (f, fn), callees in graph[1].items() if fn == a)
    # the motion generator reaches its CasADi kernel only through the descriptor's pointer
    _, mchain, _ = E.worst_stack_chain(*graph, f"{robot}_wbc_motion", E.indirect_calls(robot))
    kernels = [fn.rsplit(":", 1)[-1] for fn, _ in mchain]
    assert any(fn.startswith((f"{robot}_motion_f", f"{robot}_wbc_kernels_f")) for fn in kernels), mchain
    assert all(su[fn] == n for fn, n in chain if fn in su)
    assert depth > max(n for _, n in chain)
    assert external and all((f, e) not in graph[0] for e in external for f, _ in graph[0])   # libm, libc


def test_worst_stack_chain_resolution():
    """Calls resolve to the caller's file first (static functions), then to the single definer; what no
    object defines counts 0 and is listed; recursion is an error, not an endless walk."""
    frames = {("a.ci", "root"): 100, ("a.ci", "helper"): 50, ("b.ci", "helper"): 900, ("b.ci", "deep"): 300,
              ("b.ci", "leaf"): 10}
    calls = {("a.ci", "root"): ["helper", "deep", "sin"], ("a.ci", "helper"): ["leaf"], ("b.ci", "deep"): ["leaf"]}
    depth, chain, external = E.worst_stack_chain(frames, calls, "root")
    assert (depth, chain, external) == (410, [("root", 100), ("deep", 300), ("leaf", 10)], ["sin"])
    # an indirect call: the uncalled static functions of the caller's file, and of the files named for it
    frames.update({("a.ci", "a.c:table0"): 700, ("c.ci", "c.c:wrapper"): 2000, ("c.ci", "c.c:called"): 5000})
    calls[("a.ci", "helper")] = ["leaf", E.INDIRECT]
    calls[("c.ci", "c.c:wrapper")] = ["c.c:called"]
    assert E.worst_stack_chain(frames, calls, "root")[0] == 100 + 50 + 700
    assert E.worst_stack_chain(frames, calls, "root", {"a.ci": ("c.ci",)})[1] == [
        ("root", 100), ("helper", 50), ("c.c:wrapper", 2000), ("c.c:called", 5000)]
    calls[("b.ci", "leaf")] = ["deep"]
    with pytest.raises(ValueError, match="recursive"):
        E.worst_stack_chain(frames, calls, "root")
