"""The ``wbcgen`` command: the generator's commands (codegen/cli.py) plus the harness's.

    wbcgen generate URDF [--spec robot.toml] [--frames F1,F2] --out DIR [--name NAME]
    wbcgen build DIR
    wbcgen check URDF [--spec robot.toml] [--frames F1,F2] [--samples N] [--out DIR]
    wbcgen init URDF --contacts F1,F2,... [--radius R] [--srdf FILE [--state NAME]] [--name NAME] --out FILE
    wbcgen demo [--robot R] [--scenario S ...] [--no-video] [--out DIR]
    wbcgen sim SCENARIO --out DIR [--controller C] [--seconds T] [--seed N] [--push F,T0,DT,DEG ...] [--perturb-seed K] [--no-plots] [--video]
    wbcgen sim weight_shift --spec robot.toml --out DIR [--controller C] [--seconds T] [--video]
    wbcgen sweep SCENARIO --seeds N [--first S] [--jobs J] [--engine local|ray] [--controller C] [--seconds T] [--out DIR]
    wbcgen campaign SCENARIO --runs N [--first K] [--engine local|ray] [--address A] [--jobs J] [--out DIR] [--resume]
    wbcgen soak SCENARIO --minutes M [--controller C] [--out FILE]
    wbcgen video RUN_DIR [--scenario S] [--seed N] [--terrain T] [--robot R] [--out FILE]
    wbcgen bench dynamics NAME_OR_DIR | wbcgen bench qp | wbcgen bench tick ROBOT | wbcgen bench tick --spec FILE
    wbcgen bench embedded ROBOT [--controller C] [--states N]
    wbcgen bench sim SCENARIO [--seconds T] [--controller C] [--json FILE]

The harness commands need the ``sim`` extra (MuJoCo, matplotlib, Clarabel, SciPy); each imports its
module only when it runs, so generate, build and check work without them. Exit codes and the one-line
errors are codegen/cli.py's.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from codegen import cli as gen_cli
from codegen import cli_args as A
from codegen.atomic import atomic_dir
from codegen.cli import GENERATED_OUTPUTS, check_into
from codegen.errors import WbcgenError

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROBOTS = ["towr_isir", "towr_isir_arm", "quad_isir"]
SIM_EXTRA = ("mujoco", "matplotlib", "clarabel", "scipy")   # pip install 'wbcgen[sim]'
OWN_PARSER = ("sim", "sweep", "campaign", "soak", "video")                      # `wbcgen sim --help` is run.py's own
BENCHES = ("dynamics", "qp", "tick", "embedded", "sim")
DEMO_SCENARIOS = {"towr_isir": ["towr_roll_flat", "towr_artificial"],   # `wbcgen demo --robot R` runs these
                  "quad_isir": ["quad_trot"]}


def _harness(command: str, module: str):
    """Import a harness module; a missing ``sim`` extra is one line, not a traceback."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        top = (exc.name or "").split(".")[0]
        if top not in SIM_EXTRA:
            raise
        raise WbcgenError(command, top, "not installed: pip install 'wbcgen[sim]'") from None


def cmd_demo(args) -> int:
    """The main job: regenerate a thesis robot, build it, cross-check it against Pinocchio, time it
    against Pinocchio's C++, then run the robot's closed-loop scenarios in MuJoCo (DEMO_SCENARIOS; TowrISIR:
    towr_roll_flat, the ch. 3 P-HQP roll, then towr_artificial, thesis Fig. 4.4; QuadISIR: quad_trot, thesis
    Fig. 5.11), plot them and render their videos."""
    run = _harness("demo", "sim_harness.run")
    scenarios = _harness("demo", "sim_harness.scenarios")

    from codegen.check import TOLERANCE
    from codegen.spec import load_spec
    quad_trot = _harness("demo", "sim_harness.quad_trot")

    def robot_of(name):
        return quad_trot.ROBOT if name in quad_trot.SCENARIOS else scenarios.get(name).robot

    out = os.path.abspath(args.out)
    scenario_names = args.scenario or DEMO_SCENARIOS.get(args.robot, [])
    known = [*scenarios.names(), *quad_trot.SCENARIOS]
    for s in scenario_names:              # every output checked before the first one is made
        if s not in known:
            raise WbcgenError("demo", "--scenario", f"unknown scenario {s!r}; one of: {', '.join(known)}")
        if robot_of(s) != args.robot:
            raise WbcgenError("demo", "--scenario", f"{s} runs {robot_of(s)}, not {args.robot}: add --robot {robot_of(s)}")
    target = os.path.join(out, args.robot)
    for folder, owned in [(target, GENERATED_OUTPUTS)] + [(os.path.join(out, s), run.OUTPUTS) for s in scenario_names]:
        try:
            A.check_out_dir(folder, owned, "wbcgen demo")
        except argparse.ArgumentTypeError as e:
            raise WbcgenError("demo", "--out", str(e)) from None
    spec = load_spec(os.path.join(REPO, "robots", args.robot, "robot.toml"))
    worst = check_into(spec.urdf, spec, target, samples=20)
    bad = [fn for fn, err in worst.items() if not err <= TOLERANCE]
    print(f"[demo] {len(worst)} generated functions of {args.robot} vs Pinocchio: worst relative error "
          f"{max(worst.values()):.1e} ({len(bad)} above {TOLERANCE:g})")
    _sync_generated(target, os.path.join(REPO, "generated_c", args.robot))
    dynamics = _harness("demo", "sim_harness.bench.dynamics")
    rc = dynamics.main([target, "--json", os.path.join(out, f"{args.robot}_bench.json")])
    tick = _harness("demo", "sim_harness.bench.tick")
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
    return _harness("sim", "sim_harness.run").main(args.rest)


def cmd_sweep(args) -> int:
    return _harness("sweep", "sim_harness.sweep").main(args.rest)


def cmd_campaign(args) -> int:
    return _harness("campaign", "sim_harness.campaign").main(args.rest)


def cmd_soak(args) -> int:
    return _harness("soak", "sim_harness.soak").main(args.rest)


def cmd_video(args) -> int:
    return _harness("video", "sim_harness.video").main(args.rest)


def cmd_bench(args) -> int:
    return _harness("bench", f"sim_harness.bench.{args.what}").main(args.rest)


COMMANDS = {"sim": cmd_sim, "sweep": cmd_sweep, "campaign": cmd_campaign, "soak": cmd_soak, "video": cmd_video}


def add_commands(sub) -> None:
    """The harness's subcommands, after the generator's (the order of ``wbcgen --help``)."""
    d = sub.add_parser("demo", help="check, benchmark and simulate a thesis robot (plots, videos)")
    d.add_argument("--robot", default="towr_isir", choices=ROBOTS)
    d.add_argument("--scenario", action="append", type=A.text,
                   help="scenario to run (repeatable; default: towr_isir: towr_roll_flat then towr_artificial; quad_isir: quad_trot)")
    d.add_argument("--no-video", action="store_true", help="skip the MP4")
    d.add_argument("--out", default=os.path.join(REPO, "out"), type=A.writable_dir)
    d.set_defaults(func=cmd_demo)
    for name, text in [("sim", "run a closed-loop MuJoCo scenario into --out DIR"),
                       ("sweep", "run a scenario over N seeds in parallel processes"),
                       ("campaign", "robustness campaign over N perturbed robots (local or Ray)"),
                       ("soak", "loop a scenario for M minutes: falls, tick time, memory"),
                       ("video", "render RUN_DIR/log.npz to an MP4 (default RUN_DIR/run.mp4)")]:
        sp = sub.add_parser(name, help=text, add_help=False)
        sp.add_argument("rest", nargs=argparse.REMAINDER)
        sp.set_defaults(func=COMMANDS[name])
    be = sub.add_parser("bench", help="benchmarks: dynamics | qp | tick | embedded | sim")
    be.add_argument("what", choices=list(BENCHES), help="the benchmark")
    be.add_argument("rest", nargs=argparse.REMAINDER, help="its arguments (see wbcgen bench WHAT --help)")
    be.set_defaults(func=cmd_bench)


def direct(argv: list[str]) -> argparse.Namespace | None:
    """sim, sweep, campaign, soak, video and bench WHAT parse their own arguments (their --help is theirs)."""
    if argv and argv[0] in OWN_PARSER:
        return argparse.Namespace(rest=argv[1:], func=COMMANDS[argv[0]])
    if len(argv) >= 2 and argv[0] == "bench" and argv[1] in BENCHES:
        return argparse.Namespace(what=argv[1], rest=argv[2:], func=cmd_bench)
    return None


def parser() -> argparse.ArgumentParser:
    return gen_cli.parser(extend=add_commands)


def main(argv: list[str] | None = None) -> int:
    return gen_cli.main(argv, extend=add_commands, direct=direct)


if __name__ == "__main__":
    sys.exit(main())
