"""``wbcgen bench dynamics NAME_OR_DIR``: generated kernels vs Pinocchio, timed in the same run.

Two small drivers, both at -O2, evaluate the same random valid state:

* ``dynamics_bench.c`` is compiled against the generated folder (its ``libNAME.a`` and a table of the
  functions written here) and times every function of the manifest;
* ``pinocchio_bench.cpp`` is compiled once against pin's shipped ``libpinocchio_default.so`` /
  ``libpinocchio_parsers.so`` and cached in ``~/.cache/wbcgen/`` (key: source, flags, compiler and
  Pinocchio version). It loads ``DIR/robot.urdf`` with a free-flyer root at run time, so one binary
  serves every robot, and times Pinocchio's cheapest route to each quantity.

Each driver does ``repeats`` timed loops of N calls per function (N calibrated so that one loop lasts
``--target-us``), repeats being the outer loop; the drivers are run alternately ``--rounds`` times
so that all see the same machine noise. The reported time is the **minimum over rounds of the
per-round median**: a machine that changes state between rounds (on a shared or frequency-scaled CPU
a whole process can run 1.3-1.9x slow) shows as a spread of the round medians (``round_medians_us``
in the JSON) instead of being averaged into the figure. The header names the CPU model (lscpu).

Instructions per call (deterministic, the machine-independent figure): each driver is also run once
under ``valgrind --tool=callgrind`` in its count mode (every entry called once, then ``--count-calls``
times inside ``count_entry``, the only code collected, one profile part per entry); instructions per
call = the part's total / calls. Skipped with ``--no-count`` or when valgrind is not installed.

FP contraction: the library is built as shipped (gcc's ISO-C default ``-ffp-contract=off``: the same
bits on every target). A second copy of the generated sources, built with ``-ffp-contract=fast
-march=native`` (what ``make FP_CONTRACT=fast EXTRA_CFLAGS=-march=native`` does, for users who build
for one CPU), is timed and counted in the same rounds: the ``FMA`` columns (``--no-fma`` skips it).
Both drivers also write their values at the state; they are compared and a mismatch (M off by more
than 1e-9, any other quantity off by more than 1e-9 relative to max(|ref|, 1)) is a warning.

Environment: ``WBCGEN_BENCH_NO_PINOCCHIO=1`` skips the C++ side (as ``--no-pinocchio``);
``WBCGEN_CACHE`` overrides ``~/.cache/wbcgen``; ``CC`` / ``CXX`` choose the compilers.
"""
from __future__ import annotations

import argparse
import contextlib
import glob
import hashlib
import json
import os
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO_ROOT = os.path.dirname(os.path.dirname(HERE))  # parent of the sim_harness package
C_SOURCE = os.path.join(HERE, "dynamics_bench.c")
CXX_SOURCE = os.path.join(HERE, "pinocchio_bench.cpp")

C_FLAGS = ["-O2", "-std=c99", "-Wall", "-Wextra"]
# Never -march=native here: the shipped libpinocchio_default.so is built without it (Eigen alignment).
CXX_FLAGS = ["-std=c++17", "-O2", "-DNDEBUG",
             "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DPINOCCHIO_WITH_URDFDOM",
             "-DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3", "-DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0",
             "-DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0",
             "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
             "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
EIGEN_DIRS = ["/usr/include/eigen3", "/usr/local/include/eigen3"]
PAIR_LABEL = "M + nonlinear effects"
FMA_FLAGS = ["-ffp-contract=fast", "-march=native"]
M_TOLERANCE = 1e-9
VALUE_TOLERANCE = 1e-9

# What the Pinocchio column times, per function suffix (frame functions: per frame ident).
PIN_ROUTES = {
    "mass_matrix": "crba",
    "mass_matrix[WORLD]": "crba(Convention::WORLD)",
    "nonlinear_effects": "nonLinearEffects",
    "gravity": "computeGeneralizedGravity",
    "inverse_dynamics": "rnea",
    "com": "centerOfMass(q, computeSubtreeComs=false)",
    "centroidal_map": "computeCentroidalMap",
    "centroidal_bias": "computeCentroidalMomentumTimeVariation(q, v, 0)",
    "centroidal_bias[dAg]": "computeCentroidalMapTimeVariation + dAg v",
    "centroidal_inertia": "ccrba",
    "centroidal_jacobian": "ccrba + Ig^-1 Ag",
    "position": "forwardKinematics + updateFramePlacement",
    "rotation": "forwardKinematics + updateFramePlacement",
    "jacobian": "computeFrameJacobian(LOCAL_WORLD_ALIGNED)",
    "jdot_v": "forwardKinematics(q, v, 0) + getFrameClassicalAcceleration",
    PAIR_LABEL: "crba + nonLinearEffects",
}


class BenchError(RuntimeError):
    pass


def _log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# locating things


def resolve_dir(name_or_dir: str) -> str:
    """A generated folder, or a robot name meaning ``generated_c/<name>/`` of the repository."""
    if os.path.isfile(os.path.join(name_or_dir, "manifest.json")):
        return os.path.abspath(name_or_dir)
    candidate = os.path.join(REPO_ROOT, "generated_c", name_or_dir)
    if os.path.isfile(os.path.join(candidate, "manifest.json")):
        return candidate
    raise BenchError(f"{name_or_dir}: neither a generated folder (no manifest.json) nor a robot in "
                     f"{os.path.join(REPO_ROOT, 'generated_c')}/ — run 'wbcgen generate' first")


def pinocchio_prefix() -> str | None:
    """The cmeel prefix holding pin's headers and shared libraries."""
    env = os.environ.get("WBCGEN_PINOCCHIO_PREFIX")
    candidates = [env] if env else []
    candidates += [os.path.join(p, "cmeel.prefix") for p in sys.path if p]
    for c in candidates:
        if c and os.path.isfile(os.path.join(c, "lib", "libpinocchio_default.so")) and \
                os.path.isfile(os.path.join(c, "include", "pinocchio", "config.hpp")):
            return os.path.abspath(c)
    return None


def pinocchio_version(prefix: str) -> str:
    with open(os.path.join(prefix, "include", "pinocchio", "config.hpp")) as fh:
        m = re.search(r'#\s*define\s+PINOCCHIO_VERSION\s+"([^"]+)"', fh.read())
    return m.group(1) if m else "unknown"


def cache_dir() -> str:
    d = os.environ.get("WBCGEN_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "wbcgen")
    os.makedirs(d, exist_ok=True)
    return d


def _compiler_id(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        raise BenchError(f"compiler {cc!r} not found") from None


# ---------------------------------------------------------------------------------------------
# building


def ensure_library(out_dir: str, manifest: dict) -> str:
    """Build the generated folder if its static library is missing or older than a source."""
    from codegen.build import build

    lib = os.path.join(out_dir, "build", f"lib{manifest['name']}.a")
    sources = glob.glob(os.path.join(out_dir, "src", "*.[ch]")) + [os.path.join(out_dir, f"{manifest['name']}.h")]
    if not os.path.isfile(lib) or any(os.path.getmtime(s) > os.path.getmtime(lib) for s in sources
                                      if os.path.exists(s)):
        build(out_dir)
    return lib


def benchable_functions(manifest: dict) -> list[str]:
    """Functions whose inputs are all among q (nq), v (nv), a (nv): the C driver binds them by name."""
    sizes = {"q": manifest["nq"], "v": manifest["nv"], "a": manifest["nv"]}
    out = []
    for fn in manifest["functions"]:
        sig = manifest.get("signatures", {}).get(fn)
        if sig is None or all(name in sizes and rows * cols == sizes[name] for name, rows, cols in sig["inputs"]):
            out.append(fn)
        else:
            _log(f"skipping {fn}: inputs {[i[0] for i in sig['inputs']]} are not (q, v, a)")
    return out


def cpu_has_avx512() -> bool:
    """Whether this x86 CPU has AVX-512 (/proc/cpuinfo's avx512f flag), which -march=native then uses."""
    try:
        with open("/proc/cpuinfo") as fh:
            return any(line.startswith("flags") and " avx512f" in line for line in fh)
    except OSError:
        return False


def build_c_driver(out_dir: str, manifest: dict, functions: list[str], work: str, fma: bool = False,
                   extra_flags: tuple[str, ...] = ()) -> str:
    """The C driver linked with the shipped library, or (``fma``) compiled with the generated sources
    at ``-O2 -ffp-contract=fast -march=native`` and ``extra_flags``."""
    with open(os.path.join(work, "bench_table.h"), "w") as fh:
        fh.write(f"/* generated by sim_harness/bench/dynamics.py for {manifest['name']} */\n")
        fh.write(f'#include "{manifest["name"]}.h"\n#define BENCH_FUNCTIONS \\\n')
        fh.write("".join(f"    X({fn}) \\\n" for fn in functions) + "\n")
    exe = os.path.join(work, ("dynamics_bench_fma" + "".join(extra_flags).replace("-", "_")) if fma
                       else "dynamics_bench")
    cc = os.environ.get("CC", "cc")
    if fma:
        sources = sorted(glob.glob(os.path.join(out_dir, "src", "*.c")))
        cmd = [cc, *C_FLAGS, *FMA_FLAGS, *extra_flags, "-I", out_dir, "-I", work, C_SOURCE, *sources, "-lm", "-o", exe]
    else:
        lib = ensure_library(out_dir, manifest)
        cmd = [cc, *C_FLAGS, "-I", out_dir, "-I", work, C_SOURCE, lib, "-lm", "-o", exe]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BenchError(f"compiling the C driver failed:\n{shlex.join(cmd)}\n{proc.stderr}")
    return exe


def cxx_driver_key(prefix: str, cxx: str) -> tuple[str, list[str]]:
    with open(CXX_SOURCE, "rb") as fh:
        src = fh.read()
    flags = list(CXX_FLAGS)
    h = hashlib.sha256()
    for part in (src, " ".join(flags).encode(), _compiler_id(cxx).encode(), pinocchio_version(prefix).encode(),
                 prefix.encode()):
        h.update(part)
        h.update(b"\0")
    return h.hexdigest()[:16], flags


def build_cxx_driver(prefix: str) -> str:
    """The cached Pinocchio driver, compiled on first use (~1 min, ~2.6 GB of RAM)."""
    cxx = os.environ.get("CXX", "g++")
    key, flags = cxx_driver_key(prefix, cxx)
    exe = os.path.join(cache_dir(), f"pinocchio_bench-{key}")
    if os.access(exe, os.X_OK):
        return exe
    eigen = next((d for d in EIGEN_DIRS if os.path.isfile(os.path.join(d, "Eigen", "Core"))), None)
    if eigen is None:
        raise BenchError("Eigen headers not found (install Debian package libeigen3-dev)")
    lock_path = exe + ".lock"
    with open(lock_path, "w") as lock:
        with contextlib.suppress(ImportError):
            import fcntl
            fcntl.flock(lock, fcntl.LOCK_EX)  # another process may be building the same key
        if os.access(exe, os.X_OK):
            return exe
        with tempfile.TemporaryDirectory(prefix="wbcgen-pinbench-", dir=cache_dir()) as tmp:
            inc = [prefix + "/include"]
            headers = os.path.join(prefix, "include", "urdfdom_headers")  # pip package cmeel-urdfdom-headers
            if not os.path.isfile(os.path.join(headers, "urdf_model", "model.h")):
                raise BenchError("urdfdom headers not found: pip install cmeel-urdfdom-headers")
            inc.append(headers)
            lib = os.path.join(prefix, "lib")
            cmd = [cxx, *flags, *[f"-I{d}" for d in inc], "-isystem", eigen, CXX_SOURCE,
                   "-o", os.path.join(tmp, "pinocchio_bench"), f"-L{lib}", f"-Wl,-rpath,{lib}",
                   "-lpinocchio_parsers", "-lpinocchio_default"]
            _log(f"compiling the Pinocchio driver once (~1 min, cached in {cache_dir()})")
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise BenchError(f"compiling the Pinocchio driver failed:\n{shlex.join(cmd)}\n{proc.stderr[-4000:]}")
            os.replace(os.path.join(tmp, "pinocchio_bench"), exe)
    with contextlib.suppress(OSError):
        os.remove(lock_path)
    return exe


# ---------------------------------------------------------------------------------------------
# state, running, parsing


def write_state(out_dir: str, manifest: dict, path: str, seed: int) -> dict:
    """A random valid state (joints within limits, unit quaternion), as ours and as Pinocchio's q."""
    from codegen.check import pinocchio_q, random_state
    from codegen.model import load_urdf

    model = load_urdf(os.path.join(out_dir, manifest["urdf"]))
    q, v, a = random_state(model, np.random.default_rng(seed))
    qp = pinocchio_q(model, q)
    with open(path, "w") as fh:
        for key, x in (("q", q), ("qp", qp), ("v", v), ("a", a)):
            fh.write(f"{key} {len(x)} " + " ".join(f"{t:.17g}" for t in x) + "\n")
    frames = []
    for urdf_name, ident in manifest.get("frames", {}).items():
        kind = model.frame(urdf_name).kind
        frames.append(f"{urdf_name}={ident}={'BODY' if kind == 'link' else 'JOINT'}")
    return {"q": q, "qp": qp, "v": v, "a": a, "frames": frames}


def parse_timings(text: str) -> dict[str, tuple[int, list[float]]]:
    out = {}
    for line in text.splitlines():
        parts = line.split("\t")
        if len(parts) == 3:
            out[parts[0]] = (int(parts[1]), [float(x) for x in parts[2].split()])
    return out


def parse_values(path: str) -> dict[str, np.ndarray]:
    out = {}
    with open(path) as fh:
        for line in fh:
            parts = line.split()
            if len(parts) >= 2:
                out[parts[0]] = np.array([float(x) for x in parts[2:2 + int(parts[1])]])
    return out


def cpu_model() -> str:
    """The CPU's model name as lscpu reports it (the time figures are this machine's)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, env={**os.environ, "LC_ALL": "C"}).stdout
    except OSError:
        out = ""
    for line in out.splitlines():
        if line.strip().startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return "unknown CPU"


def count_instructions(cmd: list[str], work: str, tag: str, calls: int) -> dict[str, float]:
    """Instructions per call of every entry of a driver run in count mode under callgrind.

    ``cmd`` is the driver's command with "count N" in place of "REPEATS TARGET_US"; only
    ``count_entry`` is collected and a profile part is dumped after each of its calls, so part k holds
    exactly the N calls of the k-th label the driver prints."""
    out_file = os.path.join(work, f"callgrind.{tag}.out")
    vg = ["valgrind", "--tool=callgrind", "--toggle-collect=count_entry", "--dump-after=count_entry",
          "--dump-instr=no", f"--callgrind-out-file={out_file}", "-q"]
    labels = [lab for lab in _run(vg + cmd).splitlines() if lab.strip()]
    totals = []
    for path in sorted(glob.glob(out_file + ".*"), key=lambda p: int(p.rsplit(".", 1)[1])):
        with open(path) as fh:
            m = re.search(r"^(?:summary|totals):\s+(\d+)", fh.read(), re.M)
        totals.append(int(m.group(1)) if m else 0)
    if len(totals) < len(labels):
        raise BenchError(f"callgrind wrote {len(totals)} profile parts for {len(labels)} entries")
    return {lab: totals[k] / calls for k, lab in enumerate(labels)}


def round_figure(rounds: list[list[float]]) -> float | None:
    """The minimum over rounds of each round's median: the machine's best state, never an average
    of two states."""
    meds = [statistics.median(r) for r in rounds if r]
    return min(meds) if meds else None


def _run(cmd: list[str]) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BenchError(f"{shlex.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    return proc.stdout


def compare_values(gen: dict[str, np.ndarray], ref: dict[str, np.ndarray], name: str) -> tuple[dict, list[str]]:
    errors, warnings = {}, []
    for fn, g in gen.items():
        r = ref.get(fn)
        if r is None or r.shape != g.shape:
            continue
        if fn == f"{name}_mass_matrix":
            err = float(np.max(np.abs(g - r))) if g.size else 0.0
            if not err <= M_TOLERANCE:
                warnings.append(f"generated M and Pinocchio's M differ by {err:.3g} (> {M_TOLERANCE:g}) at the bench state")
        else:
            err = float(np.max(np.abs(g - r)) / max(float(np.max(np.abs(r))), 1.0)) if g.size else 0.0
            if not err <= VALUE_TOLERANCE:
                warnings.append(f"{fn}: generated and Pinocchio differ by {err:.3g} (relative, > {VALUE_TOLERANCE:g})")
        errors[fn] = err
    return errors, warnings


def _route(fn: str, name: str, frames: dict) -> str:
    if fn == PAIR_LABEL:
        return PIN_ROUTES[PAIR_LABEL]
    short = fn[len(name) + 1:] if fn.startswith(name + "_") else fn
    if short in PIN_ROUTES:
        return PIN_ROUTES[short]
    for ident in frames.values():
        if short.startswith(ident + "_") and short[len(ident) + 1:] in PIN_ROUTES:
            return PIN_ROUTES[short[len(ident) + 1:]]
    return ""


# ---------------------------------------------------------------------------------------------
# main


def _target(text: str) -> str:
    """type= of NAME_OR_DIR: a generated folder, given as a path or as a robot of generated_c/."""
    from codegen import cli_args as A
    A.text(text)
    robot = os.path.join(REPO_ROOT, "generated_c", text)
    if not os.path.exists(text) and os.sep not in text and os.path.isdir(robot):
        return A.generated_dir(robot)
    if not os.path.exists(text) and os.sep not in text:
        robots = sorted(d for d in os.listdir(os.path.join(REPO_ROOT, "generated_c")) if not d.startswith("."))
        raise argparse.ArgumentTypeError(f"{text}: neither a folder nor a robot of generated_c/ ({', '.join(robots)})")
    return os.path.abspath(A.generated_dir(text))


def parser() -> argparse.ArgumentParser:
    from codegen import cli_args as A
    p = A.Parser(prog="wbcgen bench dynamics",
                 description="time the generated kernels against Pinocchio on the same state")
    p.add_argument("target", metavar="NAME_OR_DIR", type=_target,
                   help="generated folder, or robot name (generated_c/<name>/)")
    p.add_argument("--rounds", type=A.int_in(1, 1000), default=7, help="alternating runs of each driver (default 7)")
    p.add_argument("--repeats", type=A.int_in(1, 1000), default=3, help="timed loops per function per round (default 3)")
    p.add_argument("--target-us", type=A.float_in(1.0, 1e7), default=2000.0,
                   help="duration of one timed loop, µs (default 2000; 1 .. 1e7)")
    p.add_argument("--seed", type=A.nonneg_int(), default=0, help="seed of the random state (default 0)")
    p.add_argument("--json", metavar="PATH", type=A.out_file, help="write the results as JSON")
    p.add_argument("--no-pinocchio", action="store_true",
                   help="time the generated code only (also: WBCGEN_BENCH_NO_PINOCCHIO=1)")
    p.add_argument("--no-count", action="store_true", help="skip the callgrind instruction counts")
    p.add_argument("--count-calls", type=A.int_in(1, 100000), default=20,
                   help="calls per entry counted under callgrind (default 20)")
    p.add_argument("--no-fma", action="store_true",
                   help="skip the -ffp-contract=fast -march=native build of the generated code")
    return p


def run(args) -> dict:
    out_dir = resolve_dir(args.target)
    from codegen.build import read_manifest

    manifest = read_manifest(out_dir)
    name = manifest["name"]
    functions = benchable_functions(manifest)
    use_pin = not (args.no_pinocchio or os.environ.get("WBCGEN_BENCH_NO_PINOCCHIO", "") not in ("", "0"))
    warnings: list[str] = []
    prefix = pinocchio_prefix() if use_pin else None
    if use_pin and prefix is None:
        warnings.append("pin's cmeel prefix (libpinocchio_default.so) not found: Pinocchio column skipped")
        use_pin = False
    count = not getattr(args, "no_count", False)
    if count and shutil.which("valgrind") is None:
        warnings.append("valgrind not found: instruction counts skipped")
        count = False
    fma = not getattr(args, "no_fma", False)
    count_calls = getattr(args, "count_calls", 20)
    fma_count_flags: list[str] = []

    with tempfile.TemporaryDirectory(prefix="wbcgen-bench-") as work:
        c_exe = build_c_driver(out_dir, manifest, functions, work)
        fma_exe = None
        if fma:
            try:
                fma_exe = build_c_driver(out_dir, manifest, functions, work, fma=True)
            except BenchError as exc:
                warnings.append(f"the FP-contraction build failed, FMA columns skipped: {str(exc)[:200]}")
        cxx_exe = build_cxx_driver(prefix) if use_pin else None
        state_path = os.path.join(work, "state.txt")
        state = write_state(out_dir, manifest, state_path, args.seed)
        has_pair = f"{name}_mass_matrix" in functions and f"{name}_nonlinear_effects" in functions
        pair = [f"{name}_mass_matrix", f"{name}_nonlinear_effects"] if has_pair else []

        def c_cmd(exe, values, mode):
            return [exe, state_path, os.path.join(work, values), *mode, *pair]

        def cxx_cmd(mode):
            return [cxx_exe, os.path.join(out_dir, manifest["urdf"]), state_path,
                    os.path.join(work, "pin_values.txt"), *mode, name, *state["frames"]]

        timed = [str(args.repeats), str(args.target_us)]
        drivers = [("gen", c_cmd(c_exe, "gen_values.txt", timed))]
        if fma_exe:
            drivers.append(("fma", c_cmd(fma_exe, "fma_values.txt", timed)))
        if cxx_exe:
            drivers.append(("pin", cxx_cmd(timed)))

        samples: dict[str, dict[str, list[list[float]]]] = {w: {} for w, _ in drivers}
        calls: dict[str, dict[str, int]] = {w: {} for w, _ in drivers}
        for rnd in range(max(args.rounds, 1)):
            # rotate which driver goes first, so that none always runs on a cold/hot machine
            k = rnd % len(drivers)
            for which, cmd in drivers[k:] + drivers[:k]:
                for label, (n, us) in parse_timings(_run(cmd)).items():
                    samples[which].setdefault(label, []).append(us)
                    calls[which][label] = n

        instructions: dict[str, dict[str, float]] = {}
        if count:
            mode = ["count", str(count_calls)]
            instructions["gen"] = count_instructions(c_cmd(c_exe, "gen_values.txt", mode), work, "gen", count_calls)
            if fma_exe:
                count_exe = fma_exe
                if cpu_has_avx512():
                    # valgrind does not decode AVX-512: the FMA count is of the same build without it
                    fma_count_flags = ["-mno-avx512f"]
                    count_exe = build_c_driver(out_dir, manifest, functions, work, fma=True,
                                               extra_flags=tuple(fma_count_flags))
                instructions["fma"] = count_instructions(c_cmd(count_exe, "fma_values.txt", mode), work, "fma",
                                                         count_calls)
            if cxx_exe:
                instructions["pin"] = count_instructions(cxx_cmd(mode), work, "pin", count_calls)

        value_errors = {}
        if cxx_exe:
            value_errors, w = compare_values(parse_values(os.path.join(work, "gen_values.txt")),
                                             parse_values(os.path.join(work, "pin_values.txt")), name)
            warnings += w

    gen_samples, pin_samples = samples["gen"], samples.get("pin", {})
    fma_samples = samples.get("fma", {})
    rows = []
    labels = []
    for fn in functions:  # Pinocchio-only variants "fn[route]" go right under fn, against fn's time
        labels.append(fn)
        labels += [lab for lab in pin_samples if lab.startswith(fn + "[")]
    labels += [PAIR_LABEL] if has_pair else []
    labels += [lab for lab in pin_samples if lab not in labels]

    def flat(rounds):
        return [x for r in rounds for x in r]

    for label in labels:
        base = label.split("[")[0] if label.endswith("]") else label
        g = round_figure(gen_samples.get(base, []))
        p = round_figure(pin_samples.get(label, []))
        gi = instructions.get("gen", {}).get(base)
        pi = instructions.get("pin", {}).get(label)
        rows.append({
            "function": label,
            "generated_us": g,
            "pinocchio_us": p,
            "ratio": (p / g) if (g and p) else None,
            "generated_instructions": gi,
            "pinocchio_instructions": pi,
            "instruction_ratio": (pi / gi) if (gi and pi) else None,
            "fma_us": round_figure(fma_samples.get(base, [])),
            "fma_instructions": instructions.get("fma", {}).get(base),
            "pinocchio_route": _route(label, name, manifest.get("frames", {})) if p is not None else "",
            "generated_calls_per_loop": calls["gen"].get(base),
            "pinocchio_calls_per_loop": calls.get("pin", {}).get(label),
            "generated_min_us": min(flat(gen_samples[base])) if base in gen_samples else None,
            "pinocchio_min_us": min(flat(pin_samples[label])) if label in pin_samples else None,
            "generated_samples": len(flat(gen_samples.get(base, []))),
            "pinocchio_samples": len(flat(pin_samples.get(label, []))),
            "generated_round_medians_us": [statistics.median(r) for r in gen_samples.get(base, [])],
            "pinocchio_round_medians_us": [statistics.median(r) for r in pin_samples.get(label, [])],
            "generated_samples_us": flat(gen_samples.get(base, [])),
            "pinocchio_samples_us": flat(pin_samples.get(label, [])),
        })
    return {
        "robot": name, "dir": out_dir, "nq": manifest["nq"], "nv": manifest["nv"], "cpu": cpu_model(),
        "seed": args.seed, "rounds": args.rounds, "repeats_per_round": args.repeats, "target_us": args.target_us,
        "c_flags": " ".join(C_FLAGS), "cxx_flags": " ".join(CXX_FLAGS) if use_pin else None,
        "fma_flags": " ".join(C_FLAGS + FMA_FLAGS) if fma_exe else None,
        "fma_count_flags": " ".join(C_FLAGS + FMA_FLAGS + fma_count_flags) if fma_count_flags else None,
        "instructions_counted": bool(count), "count_calls": count_calls if count else None,
        "pinocchio_version": pinocchio_version(prefix) if prefix else None,
        "pinocchio": bool(use_pin),
        "rows": rows, "value_errors": value_errors, "warnings": warnings,
    }


def format_table(res: dict) -> str:
    def num(x, fmt):
        return fmt.format(x) if x is not None else "—"

    lines = [f"{res['robot']}: nq={res['nq']} nv={res['nv']}, {res.get('cpu', 'unknown CPU')}; time = min over "
             f"{res['rounds']} interleaved rounds of the round's median of {res['repeats_per_round']} loops of "
             f"~{res['target_us']:g} µs, -O2" + (f", Pinocchio {res['pinocchio_version']}"
                                                  if res["pinocchio"] else ", Pinocchio skipped")]
    if res.get("instructions_counted"):
        lines.append(f"instructions per call: callgrind, {res['count_calls']} calls after one warm-up call")
    if res.get("fma_flags"):
        lines.append(f"FMA columns: the generated code built with {res['fma_flags']}")
    if res.get("fma_count_flags"):
        lines.append(f"FMA instructions: counted on {res['fma_count_flags']} (valgrind decodes no AVX-512)")
    width = max(len(r["function"]) for r in res["rows"]) if res["rows"] else 10
    head = (f"{'function':<{width}}  {'generated µs':>12}  {'Pinocchio µs':>12}  {'ratio':>7}  "
            f"{'gen instr':>9}  {'pin instr':>9}  {'ratio':>7}  {'FMA µs':>8}  {'FMA instr':>9}  Pinocchio route")
    rule = "-" * (len(head) + 8)
    lines += [head, rule]
    for r in res["rows"]:
        if r["function"] == PAIR_LABEL:
            lines.append(rule)
        lines.append(f"{r['function']:<{width}}  {num(r['generated_us'], '{:12.3f}'):>12}  "
                     f"{num(r['pinocchio_us'], '{:12.3f}'):>12}  {num(r['ratio'], '{:.2f}x'):>7}  "
                     f"{num(r.get('generated_instructions'), '{:9.0f}'):>9}  "
                     f"{num(r.get('pinocchio_instructions'), '{:9.0f}'):>9}  "
                     f"{num(r.get('instruction_ratio'), '{:.2f}x'):>7}  "
                     f"{num(r.get('fma_us'), '{:8.3f}'):>8}  {num(r.get('fma_instructions'), '{:9.0f}'):>9}  "
                     f"{r['pinocchio_route']}")
    for w in res["warnings"]:
        lines.append(f"WARNING: {w}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Exit 0 with the table printed, 1 when a driver failed to build or run, 2 on bad input."""
    from codegen import cli_args as A
    from codegen.atomic import atomic_file

    @A.reports_errors
    def checked(argv):
        args = parser().parse_args(argv)
        try:
            res = run(args)
        except BenchError as exc:
            print(f"wbcgen bench dynamics: {exc}", file=sys.stderr)
            return 1
        print(format_table(res), flush=True)
        if args.json:
            with atomic_file(args.json) as tmp, open(tmp, "w") as fh:
                json.dump(res, fh, indent=2)
                fh.write("\n")
        return 0
    return checked(argv)


if __name__ == "__main__":
    from codegen.cli_args import run_main
    sys.exit(run_main(main))
