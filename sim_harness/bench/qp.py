"""`wbcgen bench qp`: time runtime_c's QP solver against DAQP on whole-body-size QPs.

DAQP's published C sources are fetched with `pip download --no-binary daqp --no-deps daqp` into a
temporary directory, built there together with runtime_c/src/wbc_qp.c and qp_bench.c at the same
flags (gcc -O2), and run. Nothing from DAQP is written into the repository.

Cases (see qp_bench.c): (a) cold, K random QPs of n variables and m two-sided rows; (b) warm, a
sequence of T slowly varying QPs (H, g, A and bounds all drift), each solver warm-started from
its previous tick. Prints medians in microseconds and the ratios ours / DAQP.
"""
from __future__ import annotations

import glob
import os
import pathlib
import shutil
import subprocess
import sys
import tarfile
import tempfile

from codegen import cli_args as A
from codegen.build import runtime_dir
from codegen.errors import WbcgenError

HERE = pathlib.Path(__file__).resolve().parent
RUNTIME = pathlib.Path(runtime_dir())
FLAGS = ["-O2"]


def _fetch_daqp(tmp: pathlib.Path) -> pathlib.Path:
    dl = tmp / "dl"
    dl.mkdir()
    cmd = [sys.executable, "-m", "pip", "download", "--no-binary", "daqp", "--no-deps", "daqp",
           "-d", str(dl), "-q"]
    subprocess.run(cmd, check=True)
    sdists = sorted(dl.glob("daqp-*.tar.gz"))
    if not sdists:
        raise RuntimeError("pip download gave no DAQP sdist")
    with tarfile.open(sdists[-1]) as tf:
        tf.extractall(tmp / "src")
    csrc = next((tmp / "src").glob("daqp-*/csrc"))
    return csrc


def _build(tmp: pathlib.Path, csrc: pathlib.Path, cc: str) -> pathlib.Path:
    exe = tmp / "qp_bench"
    cmd = [cc, *FLAGS, "-I", str(csrc / "include"), "-I", str(RUNTIME / "include"),
           *sorted(glob.glob(str(csrc / "src" / "*.c"))), str(RUNTIME / "src" / "wbc_qp.c"),
           str(HERE / "qp_bench.c"), "-o", str(exe), "-lm"]
    subprocess.run(cmd, check=True)
    return exe


def _parse(out: str) -> dict:
    res = {}
    for line in out.splitlines():
        p = line.split()
        if len(p) >= 4 and p[0] in ("cold", "warm") and p[2] == "median_us":
            res[(p[0], p[1])] = float(p[3])
    return res


@A.reports_errors
def main(argv: list[str]) -> int:
    """Exit 0 with the table printed (targets met or not), 2 on bad input."""
    ap = A.Parser(prog="wbcgen bench qp", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=A.int_in(1, 500), default=22, help="variables (default 22; 1 .. 500)")
    ap.add_argument("--m", type=A.int_in(1, 2000), default=92, help="two-sided rows (default 92; 1 .. 2000)")
    ap.add_argument("--cold", type=A.int_in(1, 10**6), default=1000, help="cold random QPs (default 1000)")
    ap.add_argument("--ticks", type=A.int_in(1, 10**6), default=1000, help="warm sequence length (default 1000)")
    ap.add_argument("--seed", type=A.nonneg_int(), default=1)
    ap.add_argument("--cc", type=A.text, default=os.environ.get("CC", "gcc"))
    ap.add_argument("--keep", action="store_true", help="keep the temporary build directory")
    args = ap.parse_args(argv)
    if shutil.which(args.cc) is None:
        raise WbcgenError("bench qp", "--cc", f"compiler {args.cc!r} not found")

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="wbc_qp_bench_"))
    try:
        return _bench(args, tmp)
    except (subprocess.CalledProcessError, RuntimeError) as e:
        what = f"{os.path.basename(str(e.cmd[0]))} failed (exit {e.returncode})" \
            if isinstance(e, subprocess.CalledProcessError) else str(e)
        print(f"wbcgen bench qp: {what}", file=sys.stderr)
        return 1
    finally:
        if args.keep:
            print(f"  build kept in {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def _bench(args, tmp: pathlib.Path) -> int:
    csrc = _fetch_daqp(tmp)
    exe = _build(tmp, csrc, args.cc)
    out = subprocess.run([str(exe), str(args.n), str(args.m), str(args.cold), str(args.ticks),
                          str(args.seed)], check=True, capture_output=True, text=True).stdout
    r = _parse(out)
    print(f"QP benchmark: n={args.n}, m={args.m} two-sided rows, {args.cc} {' '.join(FLAGS)} for both")
    print(f"  DAQP sources: {csrc.parent.name} (pip sdist, temporary)")
    print(f"  {'case':<6}{'wbc_qp [us]':>14}{'DAQP [us]':>12}{'ratio':>9}{'target':>9}")
    ok = True
    for case, target in (("cold", 1.5), ("warm", 1.0)):
        o, d = r[(case, "ours")], r[(case, "daqp")]
        ratio = o / d
        ok &= ratio <= target
        print(f"  {case:<6}{o:>14.2f}{d:>12.2f}{ratio:>9.2f}{'<= ' + str(target):>9}")
    for line in out.splitlines():
        if line.startswith("check") or "iter_per_tick" in line:
            print("  " + line)
    print("  targets met" if ok else "  targets NOT met")
    return 0


if __name__ == "__main__":
    raise SystemExit(A.run_main(main, sys.argv[1:]))
