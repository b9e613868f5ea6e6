"""The ``wbcgen`` command.

    wbcgen generate URDF [--spec robot.toml] [--frames F1,F2] --out DIR [--name NAME]
    wbcgen build DIR
    wbcgen check URDF [--spec robot.toml] [--frames F1,F2] [--samples N] [--out DIR]
    wbcgen demo [--robot R] [--scenario S ...] [--no-video] [--out DIR]
    wbcgen sim SCENARIO --out DIR [--controller C] [--seconds T] [--seed N] [--no-plots] [--video]
    wbcgen sweep SCENARIO --seeds N [--first S] [--jobs J] [--controller C] [--seconds T] [--out DIR]
    wbcgen video RUN_DIR [--scenario S] [--seed N] [--terrain T] [--robot R] [--out FILE]
    wbcgen bench dynamics NAME_OR_DIR | wbcgen bench qp | wbcgen bench tick ROBOT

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
  1    a scenario missed a threshold, a seed of a sweep failed, a check failed, a video was skipped
       (no GL, no encoder), a benchmark driver failed to build or run
  2    bad input: one line "wbcgen: <file or argument>: <element>: <problem>" on stderr
  130  interrupted (Ctrl-C); outputs of the interrupted run are not left behind
"""
from __future__ import annotations

import argparse
import os
import sys

from . import cli_args as A
from .atomic import atomic_dir
from .errors import WbcgenError

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXIT_CODES = __doc__[__doc__.index("exit codes:"):]
ROBOTS = ["towr_isir", "towr_isir_arm", "quad_isir"]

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


def _check(urdf, spec, out, **kw):
    from .check import check
    if out is None:
        return check(urdf, spec=spec, **kw)
    with atomic_dir(out) as tmp:
        return check(urdf, spec=spec, out_dir=tmp, **kw)


def cmd_check(args) -> int:
    from .check import TOLERANCE
    urdf, spec = _urdf_and_spec(args)
    worst = _check(urdf, spec, args.out, frames=_frames(args.frames), name=args.name, samples=args.samples)
    width = max(len(k) for k in worst)
    print(f"{'function':<{width}}  worst relative error vs Pinocchio ({args.samples} random states)")
    for fn, err in worst.items():
        print(f"{fn:<{width}}  {err:.2e}  {'ok' if err <= TOLERANCE else 'FAIL'}")
    bad = [fn for fn, err in worst.items() if not err <= TOLERANCE]
    print(f"{len(worst) - len(bad)} passed, {len(bad)} failed (tolerance {TOLERANCE:g})")
    return 1 if bad else 0


def cmd_demo(args) -> int:
    """The main job: regenerate a thesis robot, build it, cross-check it against Pinocchio, time it
    against Pinocchio's C++, then run the closed-loop scenarios in MuJoCo (default: towr_roll_flat, the
    ch. 3 P-HQP roll, then towr_artificial, thesis Fig. 4.4), plot them and render their videos."""
    from sim_harness import run, scenarios

    from .check import TOLERANCE
    from .spec import load_spec
    out = os.path.abspath(args.out)
    scenario_names = args.scenario or ["towr_roll_flat", "towr_artificial"]
    for s in scenario_names:              # every output checked before the first one is made
        if s not in scenarios.names():
            raise WbcgenError("demo", "--scenario", f"unknown scenario {s!r}; one of: {', '.join(scenarios.names())}")
    target = os.path.join(out, args.robot)
    for folder, owned in [(target, GENERATED_OUTPUTS)] + [(os.path.join(out, s), run.OUTPUTS) for s in scenario_names]:
        try:
            A.check_out_dir(folder, owned, "wbcgen demo")
        except argparse.ArgumentTypeError as e:
            raise WbcgenError("demo", "--out", str(e)) from None
    spec = load_spec(os.path.join(REPO, "robots", args.robot, "robot.toml"))
    worst = _check(spec.urdf, spec, target, samples=20)
    bad = [fn for fn, err in worst.items() if not err <= TOLERANCE]
    print(f"[demo] {len(worst)} generated functions of {args.robot} vs Pinocchio: worst relative error "
          f"{max(worst.values()):.1e} ({len(bad)} above {TOLERANCE:g})")
    _sync_generated(target, os.path.join(REPO, "generated_c", args.robot))
    from sim_harness.bench import dynamics
    rc = dynamics.main([target, "--json", os.path.join(out, f"{args.robot}_bench.json")])
    from sim_harness.bench import tick
    rc = tick.main([args.robot]) or rc        # the C control tick (P-HQP) vs the Python reference
    sim_dirs, rc_sim = [], 0
    for scenario in scenario_names:
        sim_dirs.append(os.path.join(out, scenario))
        rc_sim = run.main([scenario, "--out", sim_dirs[-1]] + ([] if args.no_video else ["--video"])) or rc_sim
    print(f"[demo] outputs: {target} (generated C, library in build/), {out}/{args.robot}_bench.json, "
          f"{', '.join(sim_dirs)} (log.npz, metrics.json, plots, run.mp4)")
    return 1 if bad else (rc or rc_sim)


def _sync_generated(fresh: str, committed: str) -> None:
    """The simulation links generated_c/ROBOT: bring it up to date with the freshly generated folder
    (regeneration is byte-identical, so an up-to-date folder is left untouched)."""
    import filecmp
    import shutil

    def files(root):
        out = set()
        for d, dirs, names in os.walk(root):
            dirs[:] = [x for x in dirs if x != "build"]
            out.update(os.path.relpath(os.path.join(d, n), root) for n in names)
        return out

    new, old = files(fresh), files(committed) if os.path.isdir(committed) else set()
    stale = new != old or any(not filecmp.cmp(os.path.join(fresh, f), os.path.join(committed, f), shallow=False)
                              for f in new)
    if not stale:
        print(f"[demo] {committed} is up to date")
        return
    with atomic_dir(committed, keep=("build",)) as tmp:
        for f in new:
            os.makedirs(os.path.dirname(os.path.join(tmp, f)), exist_ok=True)
            shutil.copy2(os.path.join(fresh, f), os.path.join(tmp, f))
    print(f"[demo] regenerated {committed} from robots/ (it was out of date)")


def cmd_sim(args) -> int:
    from sim_harness import run
    return run.main(args.rest)


def cmd_sweep(args) -> int:
    from sim_harness import sweep
    return sweep.main(args.rest)


def cmd_video(args) -> int:
    from sim_harness import video
    return video.main(args.rest)


def cmd_bench(args) -> int:
    if args.what == "dynamics":
        from sim_harness.bench import dynamics
        return dynamics.main(args.rest)
    if args.what == "qp":
        from sim_harness.bench import qp
        return qp.main(args.rest)
    from sim_harness.bench import tick
    return tick.main(args.rest)


def parser() -> argparse.ArgumentParser:
    p = A.Parser(prog="wbcgen", description="URDF -> whole-body controller in C", epilog=EXIT_CODES,
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def model_args(sp):
        sp.add_argument("urdf", nargs="?", type=A.in_file, help="URDF file (default: the spec's)")
        sp.add_argument("--spec", type=A.in_file, help="robot.toml (frames, contacts, couplings)")
        sp.add_argument("--frames", type=A.text, help="comma-separated URDF link/joint names to export kinematics for")
        sp.add_argument("--name", type=A.text, help="C prefix (default: the spec's or the URDF's robot name)")

    g = sub.add_parser("generate", help="write the C kernels of a URDF into DIR")
    model_args(g)
    g.add_argument("--out", required=True, type=A.out_dir(GENERATED_OUTPUTS, "wbcgen generate"),
                   help="output folder (replaced as a whole; its build/ is kept)")
    g.set_defaults(func=cmd_generate)
    b = sub.add_parser("build", help="compile DIR into DIR/build/libNAME.{so,a}")
    b.add_argument("dir", type=A.generated_dir)
    b.add_argument("--cc", type=A.text, help="C compiler (default: cc)")
    b.add_argument("--cflags", type=A.text, help="override CFLAGS")
    b.set_defaults(func=cmd_build)
    c = sub.add_parser("check", help="generate, build and compare every function with Pinocchio")
    model_args(c)
    c.add_argument("--samples", type=A.positive_int(100000), default=20, help="random states (1 .. 100000)")
    c.add_argument("--out", type=A.out_dir(GENERATED_OUTPUTS, "wbcgen check"), help="keep the generated folder here")
    c.set_defaults(func=cmd_check)
    d = sub.add_parser("demo", help="generate, build, cross-check and benchmark a thesis robot")
    d.add_argument("--robot", default="towr_isir", choices=ROBOTS)
    d.add_argument("--scenario", action="append", type=A.text,
                   help="scenario to run (repeatable; default: towr_roll_flat then towr_artificial)")
    d.add_argument("--no-video", action="store_true", help="skip the MP4")
    d.add_argument("--out", default=os.path.join(REPO, "out"), type=A.writable_dir)
    d.set_defaults(func=cmd_demo)
    for name, text in [("sim", "run a MuJoCo scenario: SCENARIO --out DIR [--controller C] [--seconds T]"),
                       ("sweep", "run a scenario over seeds in parallel: SCENARIO --seeds N [--jobs J] "
                                 "[--controller C] [--seconds T] [--out DIR]"),
                       ("video", "render RUN_DIR/log.npz to RUN_DIR/run.mp4 [--scenario S] [--seed N]")]:
        sp = sub.add_parser(name, help=text, add_help=False)
        sp.add_argument("rest", nargs=argparse.REMAINDER)
        sp.set_defaults(func={"sim": cmd_sim, "sweep": cmd_sweep, "video": cmd_video}[name])
    be = sub.add_parser("bench", help="benchmarks: dynamics NAME_OR_DIR | qp | tick ROBOT", add_help=False)
    be.add_argument("what", choices=["dynamics", "qp", "tick"])
    be.add_argument("rest", nargs=argparse.REMAINDER)
    be.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if argv and argv[0] in ("sim", "sweep", "video"):   # their own parser (`wbcgen sim --help` is theirs)
            args = argparse.Namespace(rest=argv[1:], func={"sim": cmd_sim, "sweep": cmd_sweep, "video": cmd_video}[argv[0]])
        elif len(argv) >= 2 and argv[0] == "bench" and argv[1] in ("dynamics", "qp", "tick"):
            args = argparse.Namespace(what=argv[1], rest=argv[2:], func=cmd_bench)
        else:
            args = parser().parse_args(argv)
        return args.func(args)
    except WbcgenError as exc:
        print(f"wbcgen: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wbcgen: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
