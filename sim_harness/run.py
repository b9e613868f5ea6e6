"""Closed-loop MuJoCo run of a controller on a scenario: `wbcgen sim SCENARIO --out DIR`.

Controller interface (narrow on purpose):

    controller.actuated_joints            list of joint names, the order of tau
    controller.step(q, v, ref, t) -> (tau, info)
        q (7 + n), v (6 + n) in our convention (sim_harness/mujoco_robot.py), ref = Scenario.reference
        info: optional "qp_status" (list of ints, 0 ok, < 0 failure), "contact_forces" (3 nc),
              "tick_us" (float, the controller's own timing of its C tick), "tick_cpu_us" (its thread CPU time)

Each control tick (period 2 ms = 2 MuJoCo steps of 1 ms): read the state, build the reference,
call the controller, apply tau (clipped to the motor ranges), step. Outputs in DIR: log.npz (every
tick), metrics.json (metrics.py) and the Fig. 4.5-style PNGs (plots.py).
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time

import numpy as np

from codegen import abi
from codegen import cli_args as A
from codegen.atomic import atomic_dir
from codegen.errors import WbcgenError

from . import metrics as metrics_mod
from . import arm_compare, perturb, quad_trot, scenarios
from .mujoco_robot import MujocoRobot

CONTROLLERS = [*abi.controllers(), "pd"]     # the C controllers and the harness PD stand-in
# the phases of a loop tick whose wall time run() sums (metrics "wall_phases_s"; wbcgen bench sim)
PHASES = ("state", "references", "controller", "actuation", "logging", "physics", "fall_check")


class ControllerUnavailable(RuntimeError):
    pass


def make_controller(name: str, robot, period: float = scenarios.CONTROL_PERIOD, generator: str | None = None,
                    profile: str | None = None, real: str | None = None):
    """Controller by name for a robot (name or MujocoRobot). 'pd' is the harness' stand-in; the
    others come from sim_harness.controllers.make(name, robot_name, period). With a motion
    ``generator`` ("wholebody" | "wheel", the ch. 4 scenarios) the controller runs behind it
    (sim_harness/rolling.py), with the robot.toml gain ``profile`` (default: the loop's). ``real``:
    "float" for the C controller built with WBC_REAL=float (default: WBCGEN_REAL, else double)."""
    robot_name = robot if isinstance(robot, str) else robot.name
    if generator is not None and name != "pd":
        from .rolling import PROFILE, RollingController
        return RollingController(robot_name, name, generator, profile=profile or PROFILE, real=real)
    if name == "pd":
        from .pd_controller import PDController
        return PDController(robot_name)
    try:
        controllers = importlib.import_module("sim_harness.controllers")  # the generated-C controllers
    except ModuleNotFoundError as e:
        if e.name in ("sim_harness.controllers",):
            raise ControllerUnavailable(f"controller {name!r} needs sim_harness.controllers, which is not "
                                        f"available yet (use --controller pd)") from e
        raise ControllerUnavailable(f"controller {name!r}: sim_harness.controllers failed to import: {e}") from e
    except ImportError as e:
        raise ControllerUnavailable(f"controller {name!r}: sim_harness.controllers failed to import: {e}") from e
    return controllers.make(name, robot_name, period, real=real)


def _as_array(x, n=None):
    a = np.asarray(x, dtype=float).reshape(-1)
    if n is not None and a.size != n:
        raise ValueError(f"expected {n} values, got {a.size}")
    return a


def run(scenario, controller, seconds: float | None = None, out_dir: str | None = None,
        plots: bool = True, robot: MujocoRobot | None = None, perturbation=None, log: dict | None = None) -> dict:
    """Run `controller` on `scenario` (a Scenario or its name) for `seconds` (default the
    scenario's). Writes log.npz, metrics.json and PNGs to out_dir when given. Returns the metrics.
    ``perturbation`` (sim_harness/perturb.py): the simulated robot changed, its pushes added to the
    scenario's, the controller reading noisy encoders and writing delayed torques; the log keeps the
    true state. ``log``: a dict that receives the per-tick log (the arrays of log.npz)."""
    scn = scenarios.get(scenario) if isinstance(scenario, str) else scenario
    seconds = scn.seconds if seconds is None else float(seconds)
    if robot is None:
        robot = MujocoRobot(scn.robot, terrain=scn.terrain)
    if perturbation is not None:
        perturb.apply(perturbation, robot)
        scn.pushes = [*scn.pushes, *perturbation.pushes]
    robot.reset("stand")
    scn.start(robot)
    substeps = max(1, int(round(scn.period / robot.dt)))
    period = substeps * robot.dt
    n_ticks = int(round(seconds / period))
    joints = list(controller.actuated_joints)
    na, nc, nw = len(joints), len(robot.contacts), robot.wheel_angles().size
    L = {
        "t": np.zeros(n_ticks), "q": np.zeros((n_ticks, robot.nq)), "v": np.zeros((n_ticks, robot.nv)),
        "tau": np.zeros((n_ticks, na)), "tau_cmd": np.zeros((n_ticks, na)),
        "com": np.zeros((n_ticks, 3)), "com_ref": np.zeros((n_ticks, 3)),
        "com_vel": np.zeros((n_ticks, 3)), "com_vel_ref": np.zeros((n_ticks, 3)),
        "wheel": np.zeros((n_ticks, nw)), "wheel_ref": np.zeros((n_ticks, nw)),
        "fn": np.zeros((n_ticks, nc)), "fc_cmd": np.full((n_ticks, 3 * nc), np.nan),
        "contact_z": np.zeros((n_ticks, nc)), "ground_z": np.zeros(n_ticks), "rpy": np.zeros((n_ticks, 3)),
        "qp_fail": np.zeros(n_ticks, bool), "qp_status_min": np.zeros(n_ticks, int),
        "tick_us": np.zeros(n_ticks), "tick_cpu_us": np.full(n_ticks, np.nan), "step_wall_us": np.zeros(n_ticks),
        "motion_us": np.zeros(n_ticks), "wheel_vel_ref": np.full((n_ticks, nw), np.nan),
        "wheel_rate": np.zeros((n_ticks, nw)), "world_qpos": np.zeros((n_ticks, robot.world_qadr.size)),
        "clipped": np.zeros(n_ticks, int),
        "wall": np.zeros(n_ticks), "other_fn": np.zeros(n_ticks),
        "com_rel_z": np.zeros(n_ticks), "com_rel_z_ref": np.full(n_ticks, np.nan),
        "heading": np.tile([np.cos(scn.yaw0), np.sin(scn.yaw0), 0.0], (n_ticks, 1)),
        "flat": np.ones(n_ticks, bool),
    }
    fell, fell_time, k_end = False, None, n_ticks
    sensing = perturb.Sensing(perturbation, robot.nq, robot.nv, na)
    phase = [0.0] * len(PHASES)   # wall seconds per phase of the loop (wbcgen bench sim)
    wall0 = time.perf_counter()
    for k in range(n_ticks):
        p0 = time.perf_counter()
        t = robot.time
        q, v = robot.state()
        qs, vs = sensing.read(q, v)
        com, com_vel = robot.com(), robot.com_vel()
        p1 = time.perf_counter()
        scn.events(robot, t)
        ref = scn.reference(t, {"q": qs, "v": vs, "com": com, "com_vel": com_vel})
        c0 = time.perf_counter()
        tau, info = controller.step(qs.copy(), vs.copy(), ref, t)
        c1 = time.perf_counter()
        info = info or {}
        tau = _as_array(tau, na)
        applied = robot.apply(sensing.write(tau), joints)
        p3 = time.perf_counter()
        # log the state this tick acted on
        L["t"][k], L["q"][k], L["v"][k] = t, q, v
        L["tau"][k], L["tau_cmd"][k] = applied, tau
        L["com"][k], L["com_ref"][k] = com, ref["com_pos"]
        L["com_vel"][k], L["com_vel_ref"][k] = com_vel, ref["com_vel"]
        L["wheel"][k], L["wheel_ref"][k] = robot.wheel_angles(), ref["wheel_pos"]
        L["wheel_rate"][k] = robot.wheel_rates()
        L["world_qpos"][k] = robot.data.qpos[robot.world_qadr]
        L["fn"][k], L["contact_z"][k] = robot.contact_normal_forces(), robot.contact_points_z()
        L["other_fn"][k] = robot.other_contact_force()
        L["ground_z"][k] = float(np.asarray(ref.get("ground_z", 0.0)).reshape(-1)[0])
        L["rpy"][k] = robot.base_rpy()
        L["com_rel_z"][k] = scenarios.com_rel(robot)[2]
        if "height" in ref:
            L["com_rel_z_ref"][k] = float(ref["height"])
        if scn.terrain is not None:
            L["flat"][k] = bool(scn.terrain.flat(float(ref["com_pos"][0])))
        st = info.get("qp_status")
        if st is not None and len(st):
            L["qp_status_min"][k] = int(np.min(st))
            L["qp_fail"][k] = bool(np.min(st) < 0)
        if info.get("contact_forces") is not None:
            fc = _as_array(info["contact_forces"])
            L["fc_cmd"][k, :min(fc.size, 3 * nc)] = fc[:3 * nc]
        L["step_wall_us"][k] = (c1 - c0) * 1e6
        L["tick_us"][k] = float(info["tick_us"]) if info.get("tick_us") is not None else (c1 - c0) * 1e6
        if info.get("tick_cpu_us") is not None:
            L["tick_cpu_us"][k] = float(info["tick_cpu_us"])
        L["motion_us"][k] = float(info.get("motion_us", 0.0))
        if info.get("wheel_vel_ref") is not None:
            L["wheel_vel_ref"][k] = info["wheel_vel_ref"]
        L["clipped"][k] = robot.last_clipped
        for key, val in (scn.probe(robot, ref) if hasattr(scn, "probe") else {}).items():
            if key not in L:
                L[key] = np.zeros((n_ticks, np.size(val)))
            L[key][k] = val
        p4 = time.perf_counter()
        robot.step(substeps)
        p5 = time.perf_counter()
        L["wall"][k] = p5 - wall0
        qn, _ = robot.state()
        fell_here = metrics_mod.fell_now(qn, robot.base_rpy(), robot.nominal_base_height, L["ground_z"][k])
        p6 = time.perf_counter()
        for i, dt in enumerate((p1 - p0, c0 - p1, c1 - c0, p3 - c1, p4 - p3, p5 - p4, p6 - p5)):
            phase[i] += dt
        if fell_here:
            fell, fell_time, k_end = True, robot.time, k + 1
            break
    wall = time.perf_counter() - wall0
    L = {key: val[:k_end] for key, val in L.items()}
    L["period"] = period
    if log is not None:
        log.update(L)
    m = metrics_mod.compute(L, fell, fell_time, wall)
    if hasattr(scn, "extra_metrics"):
        m.update(scn.extra_metrics(L))
    m.update({"scenario": scn.name, "robot": scn.robot, "controller": getattr(controller, "name", type(controller).__name__),
              "period_s": period, "requested_seconds": seconds, "wall_seconds": wall,
              "contacts": robot.contact_names, "seed": scn.seed})
    m["wall_phases_s"] = dict(zip(PHASES, phase))
    if perturbation is not None:
        m["perturbation"] = perturbation.as_dict()
    m["failed_checks"] = metrics_mod.failed_checks(m, metrics_mod.THRESHOLDS[scn.thresholds])
    m["passed"] = not m["failed_checks"]
    if out_dir is not None:
        os.makedirs(out_dir, exist_ok=True)
        meta = {"tau_joints": np.array(joints), "contact_names": np.array(robot.contact_names),
                "joint_names": np.array(robot.joint_names), "period": np.array(period),
                "scenario": np.array(scn.name), "seed": np.array(-1 if scn.seed is None else scn.seed),
                "robot": np.array(scn.robot)}
        if scn.terrain is not None:
            meta["features"] = np.array(json.dumps(getattr(scn.terrain, "features", [])))
        np.savez_compressed(os.path.join(out_dir, "log.npz"), **{**L, **meta})
        with open(os.path.join(out_dir, "metrics.json"), "w") as fh:
            json.dump(m, fh, indent=1)
        if plots:
            from . import plots as plots_mod
            L.update(meta)
            pngs = plots_mod.make_all(L, out_dir, f"{scn.name} / {m['controller']}")
            if hasattr(scn, "extra_plots"):
                pngs += scn.extra_plots(L, out_dir, f"{scn.name} / {m['controller']}")
            m["plots"] = [os.path.basename(p) for p in pngs]
            with open(os.path.join(out_dir, "metrics.json"), "w") as fh:
                json.dump(m, fh, indent=1)
    return m


OUTPUTS = ("log.npz", "metrics.json", "*.png", "run.mp4")     # what `wbcgen sim` writes into --out


def parser() -> argparse.ArgumentParser:
    ap = A.Parser(prog="wbcgen sim", description="closed-loop MuJoCo run of a scenario")
    ap.add_argument("scenario", choices=[*scenarios.names(), "weight_shift", *quad_trot.SCENARIOS, *arm_compare.NAMES],
                    help="weight_shift runs any robot from --spec FILE.toml (wbcgen sim weight_shift --help); "
                         "quad_* are QuadISIR's trots of thesis ch. 5 (wbcgen sim quad_trot --help); "
                         "arm_compare and hierarchy are the two-run comparisons of thesis ch. 3")
    ap.add_argument("--out", required=True, type=A.out_dir(OUTPUTS, "wbcgen sim"),
                    help="output folder (log.npz, metrics.json, PNGs), replaced as a whole at the end")
    ap.add_argument("--controller", choices=CONTROLLERS, default=None,
                    help="default: the scenario's (pd = harness stand-in, not the thesis controller)")
    ap.add_argument("--seconds", type=A.positive_float(A.MAX_SIM_SECONDS), default=None,
                    help=f"default: the scenario's (at least one control period, at most {A.MAX_SIM_SECONDS:g})")
    ap.add_argument("--seed", type=A.nonneg_int(), default=None,
                    help="terrain / push seed (default: the canonical layout)")
    ap.add_argument("--push", action="append", type=A.push, metavar="FORCE_N,START_S,DURATION_S,DIRECTION_DEG",
                    help="a horizontal force on the base (direction 0 = +x, 90 = +y); repeatable; replaces the "
                         "scenario's own pushes")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--video", action="store_true", help="also render DIR/run.mp4 (offscreen MuJoCo)")
    perturb.add_sim_options(ap)
    return ap


def check_seconds(seconds: float | None, scn, command: str = "sim") -> None:
    """A run shorter than one control tick would log nothing."""
    if seconds is not None and int(round(seconds / scn.period)) < 1:
        raise WbcgenError(command, "--seconds", f"{seconds:g} is shorter than one control period "
                                                f"({scn.period:g} s)")


@A.reports_errors
def main(argv: list[str] | None = None) -> int:
    """wbcgen sim SCENARIO --out DIR [--controller NAME] [--seconds T] [--seed N] [--video]; exit code 0
    when the run passes the scenario's thresholds, 1 when it misses one, 2 on bad input, and the earlier
    content of DIR stays as it was unless the run completes."""
    if argv and argv[0] == "weight_shift":     # any robot from its robot.toml (sim_harness/weight_shift.py)
        from . import weight_shift
        return weight_shift.main(argv[1:])
    if argv and argv[0] in quad_trot.SCENARIOS:  # thesis ch. 5 on QuadISIR (sim_harness/quad_trot.py)
        return quad_trot.main(argv[0], argv[1:])
    if argv and argv[0] in arm_compare.NAMES:    # thesis Fig. 3.8 / 3.9 (sim_harness/arm_compare.py)
        return arm_compare.main(argv[0], argv[1:])
    a = parser().parse_args(argv)
    scn = scenarios.get(a.scenario, seed=a.perturb_seed if a.seed is None else a.seed)
    if a.push:
        scn.pushes = [(t0, dur, list(f)) for t0, dur, f in a.push]
    check_seconds(a.seconds, scn)
    p = perturb.from_args(a, scn.robot, scn.seconds if a.seconds is None else a.seconds)
    name = a.controller or scn.controller
    with atomic_dir(a.out) as tmp:
        try:
            ctrl = make_controller(name, scn.robot, scn.period, scn.generator, scn.profile)
        except ControllerUnavailable as e:
            raise WbcgenError("sim", "--controller", str(e)) from None
        if not hasattr(ctrl, "name"):
            try:
                ctrl.name = name
            except AttributeError:
                pass
        m = run(scn, ctrl, a.seconds, tmp, plots=not a.no_plots, perturbation=p)
        print(f"{scn.name} ({scn.robot}) with controller {name}: {m['sim_seconds']:.3f} s simulated"
              + (f", FELL at {m['fell_time_s']:.3f} s" if m["fell"] else ""))
        keys = [*metrics_mod.METRIC_KEYS, *(k for k in getattr(scn, "METRIC_KEYS", ()) if k in m)]
        for line in metrics_mod.summary_lines({k: m[k] for k in keys}):
            print(line)
        print("PASSED" if m["passed"] else "FAILED: " + "; ".join(m["failed_checks"]))
        if a.video:
            from . import video
            log = np.load(os.path.join(tmp, "log.npz"))
            video.render(scn.robot, scn.terrain, log["q"], float(log["period"]), os.path.join(tmp, "run.mp4"),
                         world_qpos=log["world_qpos"],
                         shown_as=os.path.join(os.path.abspath(a.out), "run.mp4"))
    print(f"outputs: {os.path.abspath(a.out)}/ (log.npz, metrics.json, "
          f"{', '.join(m.get('plots', []))})")
    return 0 if m["passed"] else 1


if __name__ == "__main__":
    sys.exit(A.run_main(main))
