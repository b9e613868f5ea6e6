"""The ``wbcgen`` generator commands (this module needs neither MuJoCo nor matplotlib).

    wbcgen generate URDF [--spec robot.toml] [--frames F1,F2] --out DIR [--name NAME]
    wbcgen build DIR
    wbcgen check URDF [--spec robot.toml] [--frames F1,F2] [--samples N] [--out DIR]
    wbcgen init URDF --contacts F1,F2,... [--radius R] [--srdf FILE [--state NAME]] [--name NAME] --out FILE

The console script ``wbcgen`` is sim_harness/cli.py, which adds demo, sim, sweep, video and bench to this
parser; the generator never imports the harness.

Every argument is checked before any work: numbers finite and in range, input files and folders
present and readable, output folders creatable and writable. Output folders (generate, check, sim,
sweep, demo's per-robot and per-scenario folders) are written next to their target and moved into
place at the end (codegen/atomic.py), so an interrupted or failed run leaves the earlier folder as it
was; an output file (video, bench --json) likewise. An existing output folder is replaced only when it
holds nothing but what that command writes. A generated folder's build/ (made by ``wbcgen build`` or
the harness, not by ``generate``) is carried over into the regenerated folder: make rebuilds it from
the new sources, which are newer than its objects. A run killed outright (SIGKILL, power loss) can leave
a hidden ``.NAME.wbcgen-tmp-*`` folder or file next to its target, never a half-written target.

exit codes:
  0    done; the scenario passed / every check passed
  1    a scenario missed a threshold, a seed of a sweep failed, a campaign missed its target, a check
       failed, a video was skipped (no GL, no encoder), a benchmark driver failed to build or run
  2    bad input: one line "wbcgen: <file or argument>: <element>: <problem>" on stderr
  130  interrupted (Ctrl-C); outputs of the interrupted run are not left behind
"""
from __future__ import annotations

import argparse
import sys

from . import cli_args as A
from .atomic import atomic_dir
from .errors import WbcgenError

EXIT_CODES = __doc__[__doc__.index("exit codes:"):]

# what `generate` (and `check`, which also builds) writes into its folder
GENERATED_OUTPUTS = ("src", "build", "manifest.json", "robot.urdf", "Makefile", "CMakeLists.txt", "*.h", "*.c")


def _frames(text: str | None) -> list[str]:
    return [f for f in (text or "").split(",") if f]


def _urdf_and_spec(args):
    from .spec import load_spec
    spec = load_spec(args.spec) if args.spec else None
    urdf = args.urdf or (spec.urdf if spec else None)
    if not urdf:
        raise WbcgenError(args.command, "URDF", "give a URDF file or --spec robot.toml")
    return urdf, spec


def cmd_generate(args) -> int:
    from .emit import generate
    urdf, spec = _urdf_and_spec(args)
    with atomic_dir(args.out, keep=("build",)) as tmp:
        generate(urdf, tmp, name=args.name, frames=_frames(args.frames), spec=spec)
    print(f"[wbcgen] moved into place: {args.out}", file=sys.stderr)
    return 0


def cmd_build(args) -> int:
    from .build import build
    build(args.dir, cc=args.cc, cflags=args.cflags)
    return 0


def check_into(urdf, spec, out, **kw):
    """check(); with ``out``, the generated folder is kept there (moved into place whole)."""
    from .check import check
    if out is None:
        return check(urdf, spec=spec, **kw)
    with atomic_dir(out) as tmp:
        return check(urdf, spec=spec, out_dir=tmp, **kw)


def cmd_check(args) -> int:
    from .check import TOLERANCE
    urdf, spec = _urdf_and_spec(args)
    worst = check_into(urdf, spec, args.out, frames=_frames(args.frames), name=args.name, samples=args.samples)
    width = max(len(k) for k in worst)
    print(f"{'function':<{width}}  worst relative error vs Pinocchio ({args.samples} random states)")
    for fn, err in worst.items():
        print(f"{fn:<{width}}  {err:.2e}  {'ok' if err <= TOLERANCE else 'FAIL'}")
    bad = [fn for fn, err in worst.items() if not err <= TOLERANCE]
    print(f"{len(worst) - len(bad)} passed, {len(bad)} failed (tolerance {TOLERANCE:g})")
    return 1 if bad else 0


def cmd_init(args) -> int:
    from .init_spec import init
    init(args.urdf, _frames(args.contacts), args.radius, args.out, args.srdf, args.state, args.name)
    print(f"wrote {args.out} ({len(_frames(args.contacts))} point contacts); next: "
          f"wbcgen sim weight_shift --spec {args.out} --out DIR")
    return 0


def parser(extend=None) -> argparse.ArgumentParser:
    """The generator's commands; ``extend(subparsers)`` adds more (the harness's, sim_harness/cli.py)."""
    p = A.Parser(prog="wbcgen", description="URDF -> whole-body controller in C", epilog=EXIT_CODES,
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def model_args(sp):
        sp.add_argument("urdf", nargs="?", type=A.in_file, help="URDF file (default: the spec's)")
        sp.add_argument("--spec", type=A.in_file, help="robot.toml (frames, contacts, couplings)")
        sp.add_argument("--frames", type=A.text, help="comma-separated URDF link/joint names to export kinematics for")
        sp.add_argument("--name", type=A.text, help="C prefix (default: the spec's or the URDF's robot name)")

    g = sub.add_parser("generate", help="write the C kernels of a URDF (or --spec) into --out DIR")
    model_args(g)
    g.add_argument("--out", required=True, type=A.out_dir(GENERATED_OUTPUTS, "wbcgen generate"),
                   help="output folder (replaced as a whole; its build/ is kept)")
    g.set_defaults(func=cmd_generate)
    b = sub.add_parser("build", help="compile a generated DIR into DIR/build/lib*.{so,a}")
    b.add_argument("dir", type=A.generated_dir)
    b.add_argument("--cc", type=A.text, help="C compiler (default: cc)")
    b.add_argument("--cflags", type=A.text, help="override CFLAGS")
    b.set_defaults(func=cmd_build)
    c = sub.add_parser("check", help="generate, build and compare every function with Pinocchio")
    model_args(c)
    c.add_argument("--samples", type=A.positive_int(100000), default=20, help="random states (1 .. 100000)")
    c.add_argument("--out", type=A.out_dir(GENERATED_OUTPUTS, "wbcgen check"), help="keep the generated folder here")
    c.set_defaults(func=cmd_check)
    i = sub.add_parser("init", help="write the short robot.toml of a legged robot (point feet)")
    i.add_argument("urdf", type=A.in_file, help="URDF file")
    i.add_argument("--contacts", required=True, type=A.text, help="comma-separated foot frames (URDF link names)")
    i.add_argument("--radius", type=A.float_in(0.0, 10.0), default=0.02, help="foot sphere radius [m] (default 0.02)")
    i.add_argument("--srdf", type=A.in_file, help="SRDF whose group_state gives the standing posture")
    i.add_argument("--state", type=A.text, help="the group_state's name (default: 'standing', else the first)")
    i.add_argument("--name", type=A.text, help="robot name (default: the URDF's, as a C identifier)")
    i.add_argument("--out", required=True, type=A.out_file, help="the robot.toml to write")
    i.set_defaults(func=cmd_init)
    if extend:
        extend(sub)
    return p


def main(argv: list[str] | None = None, extend=None, direct=None) -> int:
    """Run one command line; ``direct(argv)`` may return the parsed command itself (a command with its own
    parser), else ``parser(extend)`` parses it."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = (direct(argv) if direct else None) or parser(extend).parse_args(argv)
        return args.func(args)
    except WbcgenError as exc:
        print(f"wbcgen: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wbcgen: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
