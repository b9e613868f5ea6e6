"""libFuzzer over each robot's whole generated step (runtime_c/tests/fuzz_step.c): the generated kernel,
<robot>_wbc_step.c and the runtime under ASan + UBSan, fed fuzzed states, references, settings,
configs and work buffers; the harness aborts on a crash, UB, a non-finite or stale torque, a torque
beyond the limits, a wrong info or motion-generator status (properties listed in fuzz_step.c).

Build: the runtime, the step and the harness with -g -O1 and every sanitizer; the CasADi kernels
(200 kB of straight-line arithmetic each, minutes under UBSan at -O1) with -O0 and ASan only.
WBC_FUZZ_STEP_SECONDS sets the fuzzing time per robot (default 8).
"""
from __future__ import annotations

import concurrent.futures as cf
import glob
import json
import os
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # also run as a script

RUNTIME = os.path.join(REPO, "runtime_c")
HARNESS = os.path.join(RUNTIME, "tests", "fuzz_step.c")
CORPUS = os.path.join(RUNTIME, "tests", "fuzz_step_corpus")
ROBOTS = sorted(os.path.basename(os.path.dirname(p))
                for p in glob.glob(os.path.join(REPO, "generated_c", "*", "*_wbc_step.c")))
SECONDS = int(os.environ.get("WBC_FUZZ_STEP_SECONDS", "8"))
SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
STD = ["-std=c99", "-g"]


def _run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert p.returncode == 0, f"{' '.join(cmd)}\n{p.stdout[-2000:]}\n{p.stderr[-4000:]}"
    return p


def _need_libfuzzer(tmp):
    if shutil.which("clang") is None:
        pytest.skip("clang not installed (make setup installs clang and libclang-rt-14-dev)")
    src = os.path.join(RUNTIME, "tests", "libfuzzer_probe.c")
    p = subprocess.run(["clang", "-fsanitize=fuzzer,address,undefined", str(src), "-o", str(tmp / "probe")],
                       capture_output=True, text=True)
    if p.returncode != 0:
        pytest.skip("clang's libFuzzer runtime is missing (apt-get install libclang-rt-14-dev): "
                    + p.stderr.strip().splitlines()[-1])


def q_stand(robot):
    """The minimal joints' angles at stand (the fuzzed state is the controller's, codegen/mechanism.py)."""
    from sim_harness.oracle import load_control_model
    cm = load_control_model(robot)
    q = np.r_[np.zeros(6), 1.0, cm.q_stand]
    return [float(x) for x in cm.minimal(q, np.zeros(cm.pmodel.nv))[0][7:]]


def robot_flags(robot):
    """-D flags of the fuzz driver from the robot's manifest: the tree's sizes and the minimal coordinates
    when it has couplings, FZ_NO_MOTION without a motion generator."""
    with open(os.path.join(REPO, "generated_c", robot, "manifest.json")) as fh:
        m = json.load(fh)
    ctrl, flags = m["controller"], []
    if len(ctrl["minimal_v"]) < m["nv"]:
        flags += [f"-DFZ_TREE_NQ={m['nq']}", f"-DFZ_TREE_NV={m['nv']}",
                  "-DFZ_MINIMAL_Q=" + ",".join(map(str, ctrl["minimal_q"])),
                  "-DFZ_MINIMAL_V=" + ",".join(map(str, ctrl["minimal_v"]))]
    if not ctrl.get("motion"):
        flags.append("-DFZ_NO_MOTION")
    return flags


def build(out_dir, robots=ROBOTS):
    """Compile the fuzzer of every robot into out_dir (two compilers at a time): robot -> executable."""
    out_dir = pathlib.Path(out_dir)
    jobs, links, rt_objs = [], {}, []
    # largest first: the two compilers stay busy to the end
    for src in sorted(glob.glob(os.path.join(RUNTIME, "src", "*.c")), key=os.path.getsize, reverse=True):
        obj = out_dir / f"rt_{os.path.basename(src)}.o"
        jobs.append(["clang", *STD, "-O1", "-fsanitize=fuzzer-no-link", *SAN, "-I", f"{RUNTIME}/include",
                     "-c", src, "-o", str(obj)])
        rt_objs.append(str(obj))
    for robot in robots:
        gen = os.path.join(REPO, "generated_c", robot)
        inc = ["-I", gen, "-I", f"{RUNTIME}/include"]
        objs = []
        # the tick, motion and leg-CoM kernels (and their parts, if the generator split them)
        kernels = sorted(glob.glob(f"{gen}/src/{robot}_wbc_kernels*.c") + glob.glob(f"{gen}/src/{robot}_motion*.c")
                         + glob.glob(f"{gen}/src/{robot}_leg_com*.c"))
        assert kernels, f"{robot}: no kernel sources"
        for src in kernels:
            obj = out_dir / f"{robot}_{os.path.basename(src)}.o"
            jobs.append(["clang", *STD, "-O0", "-fsanitize=address", "-w", "-c", src, "-o", str(obj)])
            objs.append(str(obj))
        stand = ",".join(repr(x) for x in q_stand(robot))
        for src, extra in ((f"{gen}/{robot}_wbc_step.c", []),
                           (HARNESS, ["-Wall", "-Wextra", "-Werror", f"-DROBOT={robot}", f"-DFZ_Q_STAND={stand}",
                                      *robot_flags(robot)])):
            obj = out_dir / f"{robot}_{os.path.basename(src)}.o"
            jobs.append(["clang", *STD, "-O1", "-fsanitize=fuzzer-no-link", *SAN, *extra, *inc, "-c", src,
                         "-o", str(obj)])
            objs.append(str(obj))
        links[robot] = objs
    with cf.ThreadPoolExecutor(max_workers=2) as ex:
        list(ex.map(_run, jobs))
    exes = {}
    for robot, objs in links.items():
        exe = out_dir / f"fuzz_step_{robot}"
        _run(["clang", "-fsanitize=fuzzer", *SAN, *objs, *rt_objs, "-lm", "-o", str(exe)])
        exes[robot] = exe
    return exes


@pytest.fixture(scope="module")
def fuzzers(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fuzz_step")
    _need_libfuzzer(tmp)
    assert ROBOTS, "no generated_c/<robot>/<robot>_wbc_step.c"
    return build(tmp)


def test_corpus_is_small_and_present():
    seeds = glob.glob(os.path.join(CORPUS, "*"))
    assert 3 <= len(seeds) <= 16
    assert all(os.path.getsize(s) <= 512 for s in seeds)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.slow
def test_fuzz_step(fuzzers, robot, tmp_path):
    exe = fuzzers[robot]
    work_corpus = tmp_path / "corpus"
    work_corpus.mkdir()
    art = tmp_path / "artifacts"
    art.mkdir()
    p = subprocess.run([str(exe), f"-max_total_time={SECONDS}", "-max_len=2048", "-timeout=10",
                        "-rss_limit_mb=2048", "-print_final_stats=1", f"-artifact_prefix={art}/",
                        str(work_corpus), CORPUS],
                       capture_output=True, text=True, timeout=SECONDS + 120,
                       env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=1",
                                UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"))
    crashes = sorted(os.listdir(art))
    tail = p.stderr[-6000:]
    assert p.returncode == 0 and not crashes, f"{robot}: exit {p.returncode}, artifacts {crashes}\n{tail}"
    execs = re.search(r"stat::number_of_executed_units:\s*(\d+)", p.stderr)
    assert execs and int(execs.group(1)) >= 100, f"{robot}: too few runs\n{tail}"


if __name__ == "__main__":  # python tests/runtime/test_fuzz_step.py OUT_DIR: build the fuzzers to run by hand
    import sys
    sys.path.insert(0, REPO)
    for robot, exe in build(sys.argv[1]).items():
        print(robot, exe)
