"""The ``wbcgen`` command.

    wbcgen generate URDF [--spec robot.toml] [--frames F1,F2] --out DIR [--name NAME]
    wbcgen build DIR
    wbcgen check URDF [--spec robot.toml] [--frames F1,F2] [--samples N]
    wbcgen bench dynamics NAME_OR_DIR | wbcgen bench qp
    wbcgen sweep SCENARIO --seeds N [--jobs J] [--controller C] [--seconds T] [--out DIR]
    wbcgen video RUN_DIR [--scenario S] [--seed N] [--out FILE]

Bad input ends with one line on stderr naming the file, the element and the problem, and exit code 2.
"""
from __future__ import annotations

import argparse
import os
import sys

from .errors import WbcgenError

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _frames(text: str | None) -> list[str]:
    return [f for f in (text or "").split(",") if f]


def _urdf_and_spec(args):
    from .spec import load_spec
    spec = load_spec(args.spec) if args.spec else None
    urdf = args.urdf or (spec.urdf if spec else None)
    if not urdf:
        raise WbcgenError("wbcgen", "URDF", "give a URDF file or --spec robot.toml")
    return urdf, spec


def cmd_generate(args) -> int:
    from .emit import generate
    urdf, spec = _urdf_and_spec(args)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise WbcgenError(args.out, "--out", "exists and is not a folder")
    os.makedirs(args.out, exist_ok=True)
    generate(urdf, args.out, name=args.name, frames=_frames(args.frames), spec=spec)
    return 0


def cmd_build(args) -> int:
    from .build import build
    build(args.dir, cc=args.cc, cflags=args.cflags)
    return 0


def cmd_check(args) -> int:
    from .check import TOLERANCE, check
    urdf, spec = _urdf_and_spec(args)
    worst = check(urdf, frames=_frames(args.frames), name=args.name, spec=spec, samples=args.samples,
                  out_dir=args.out)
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
    from .check import TOLERANCE, check
    from .spec import load_spec
    out = os.path.abspath(args.out)
    spec = load_spec(os.path.join(REPO, "robots", args.robot, "robot.toml"))
    target = os.path.join(out, args.robot)
    os.makedirs(target, exist_ok=True)
    worst = check(spec.urdf, spec=spec, out_dir=target, samples=20)
    bad = [fn for fn, err in worst.items() if not err <= TOLERANCE]
    print(f"[demo] {len(worst)} generated functions of {args.robot} vs Pinocchio: worst relative error "
          f"{max(worst.values()):.1e} ({len(bad)} above {TOLERANCE:g})")
    _sync_generated(target, os.path.join(REPO, "generated_c", args.robot))
    from sim_harness.bench import dynamics
    rc = dynamics.main([target, "--json", os.path.join(out, f"{args.robot}_bench.json")])
    from sim_harness.bench import tick
    rc = tick.main([args.robot]) or rc        # the C control tick (P-HQP) vs the Python reference
    from sim_harness import run
    sim_dirs, rc_sim = [], 0
    for scenario in args.scenario or ["towr_roll_flat", "towr_artificial"]:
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
    for f in old - new:
        os.remove(os.path.join(committed, f))
    for f in new:
        os.makedirs(os.path.dirname(os.path.join(committed, f)), exist_ok=True)
        shutil.copy2(os.path.join(fresh, f), os.path.join(committed, f))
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
    if args.what == "tick":
        from sim_harness.bench import tick
        return tick.main(args.rest)
    raise WbcgenError("wbcgen bench", args.what, "unknown benchmark (dynamics, qp, tick)")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wbcgen", description="URDF -> whole-body controller in C")
    sub = p.add_subparsers(dest="command", required=True)

    def model_args(sp, urdf_required=False):
        sp.add_argument("urdf", nargs=None if urdf_required else "?", help="URDF file")
        sp.add_argument("--spec", help="robot.toml (frames, contacts, couplings)")
        sp.add_argument("--frames", help="comma-separated URDF link/joint names to export kinematics for")
        sp.add_argument("--name", help="C prefix (default: the spec's or the URDF's robot name)")

    g = sub.add_parser("generate", help="write the C kernels of a URDF into DIR")
    model_args(g)
    g.add_argument("--out", required=True, help="output folder")
    g.set_defaults(func=cmd_generate)
    b = sub.add_parser("build", help="compile DIR into DIR/build/libNAME.{so,a}")
    b.add_argument("dir")
    b.add_argument("--cc", help="C compiler (default: cc)")
    b.add_argument("--cflags", help="override CFLAGS")
    b.set_defaults(func=cmd_build)
    c = sub.add_parser("check", help="generate, build and compare every function with Pinocchio")
    model_args(c)
    c.add_argument("--samples", type=int, default=20)
    c.add_argument("--out", help="keep the generated folder here")
    c.set_defaults(func=cmd_check)
    d = sub.add_parser("demo", help="generate, build, cross-check and benchmark a thesis robot")
    d.add_argument("--robot", default="towr_isir", choices=["towr_isir", "towr_isir_arm", "quad_isir"])
    d.add_argument("--scenario", action="append",
                   help="scenario to run (repeatable; default: towr_roll_flat then towr_artificial)")
    d.add_argument("--no-video", action="store_true", help="skip the MP4")
    d.add_argument("--out", default=os.path.join(REPO, "out"))
    d.set_defaults(func=cmd_demo)
    si = sub.add_parser("sim", help="run a MuJoCo scenario: SCENARIO --out DIR [--controller C] [--seconds T]")
    si.add_argument("rest", nargs=argparse.REMAINDER)
    si.set_defaults(func=cmd_sim)
    sw = sub.add_parser("sweep", help="run a scenario over seeds in parallel: SCENARIO --seeds N [--jobs J] "
                                      "[--controller C] [--seconds T] [--out DIR]")
    sw.add_argument("rest", nargs=argparse.REMAINDER)
    sw.set_defaults(func=cmd_sweep)
    vi = sub.add_parser("video", help="render RUN_DIR/log.npz to RUN_DIR/run.mp4 [--scenario S] [--seed N]")
    vi.add_argument("rest", nargs=argparse.REMAINDER)
    vi.set_defaults(func=cmd_video)
    be = sub.add_parser("bench", help="benchmarks: dynamics NAME_OR_DIR | qp | tick ROBOT")
    be.add_argument("what", choices=["dynamics", "qp", "tick"])
    be.add_argument("rest", nargs=argparse.REMAINDER)
    be.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in ("sweep", "video"):   # their own argparse (so `wbcgen sweep --help` is theirs)
        args = argparse.Namespace(rest=argv[1:], func=cmd_sweep if argv[0] == "sweep" else cmd_video)
    else:
        args = parser().parse_args(argv)
    try:
        return args.func(args)
    except WbcgenError as exc:
        print(f"wbcgen: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wbcgen: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
