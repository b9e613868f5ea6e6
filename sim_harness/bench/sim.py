"""`wbcgen bench sim SCENARIO [--seconds T] [--controller C] [--json FILE]`: where the harness's wall time goes.

Runs the scenario once through sim_harness/run.py (the validated ctypes path, unchanged: the metrics are
those of `wbcgen sim`) and reports its real-time factor (simulated / wall seconds) and the wall time per
tick of each phase of the loop (run.PHASES): reading the state, the references, the controller call (of
which the C tick and the motion generator, as the controller times them; the rest is the ctypes wrapper),
writing the torques, logging, physics (robot.step: the mj_step calls, the pushes and the mj_forward that
makes the readings current) and the fall check.

In the same run it replays the recorded torques on a fresh copy of the same model: mj_step only, with the
same pushes, ctrl set from the log each tick; that is the physics-only real-time factor. The target
is the whole loop at >= 0.8x the physics-only factor (everything but the physics at most 25 % of
the physics' time): the line `loop / physics-only` says MET or MISSED.

The figures are wall-clock times of this machine (the CPU is named); a machine busy with other work
makes them larger and noisier, never smaller.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from codegen import cli_args as A

TARGET = 0.8


def replay_physics(scn, log: dict, ticks: int | None = None):
    """(wall seconds, the MujocoRobot) of stepping the scenario's model with the logged torques (mj_step
    only) for the log's ticks (the first ``ticks`` of them)."""
    import mujoco

    from ..mujoco_robot import MujocoRobot
    robot = MujocoRobot(scn.robot, terrain=scn.terrain)
    robot.reset("stand")
    for t0, dur, f in scn.pushes:
        robot.push(np.asarray(f, float), duration=dur, start=t0)
    joints = [str(j) for j in log["tau_joints"]] if "tau_joints" in log else robot.actuated_joints
    act = np.array([robot.actuator_of[j] for j in joints])
    substeps = max(1, int(round(float(log["period"]) / robot.dt)))
    m, d, tau = robot.model, robot.data, np.asarray(log["tau"])
    w0 = time.perf_counter()
    for k in range(tau.shape[0] if ticks is None else ticks):
        d.ctrl[act] = tau[k]
        for _ in range(substeps):
            robot._apply_pushes()
            mujoco.mj_step(m, d)
    return time.perf_counter() - w0, robot


def measure(name: str, seconds: float | None = None, controller: str | None = None) -> dict:
    from .. import run, scenarios
    from .dynamics import cpu_model
    scn = scenarios.get(name)
    cname = controller or scn.controller
    ctrl = run.make_controller(cname, scn.robot, scn.period, scn.generator, scn.profile)
    log: dict = {}
    m = run.run(scn, ctrl, seconds, None, plots=False, log=log)
    log["tau_joints"] = np.array(list(ctrl.actuated_joints))
    ticks = len(log["t"])
    physics_only, _ = replay_physics(scenarios.get(name), log)
    sim_s = ticks * float(log["period"])
    phases = {k: v / ticks * 1e6 for k, v in m["wall_phases_s"].items()}
    c_tick = float(np.sum(log["tick_us"] - log["motion_us"])) / ticks
    motion = float(np.sum(log["motion_us"])) / ticks
    loop_rtf, phys_rtf = sim_s / m["wall_seconds"], sim_s / physics_only
    return {"scenario": name, "controller": cname, "cpu": cpu_model(), "ticks": ticks, "sim_seconds": sim_s,
            "wall_seconds": m["wall_seconds"], "realtime_factor": loop_rtf,
            "physics_only_seconds": physics_only, "physics_only_realtime_factor": phys_rtf,
            "ratio": loop_rtf / phys_rtf, "target": TARGET, "target_met": loop_rtf / phys_rtf >= TARGET,
            "per_tick_us": phases, "c_tick_us": c_tick, "motion_us": motion,
            "wrapper_us": phases["controller"] - c_tick - motion, "passed": m["passed"]}


def table(r: dict) -> list[str]:
    p = r["per_tick_us"]
    total = sum(p.values())
    rows = [("state (robot.state, CoM, CoM velocity)", p["state"]), ("references (events, scenario reference)", p["references"]),
            ("controller call", p["controller"]), ("  of which the C tick", r["c_tick_us"]),
            ("  of which the motion generator", r["motion_us"]), ("  of which the ctypes wrapper", r["wrapper_us"]),
            ("actuation (clip, ctrl)", p["actuation"]), ("logging", p["logging"]),
            ("physics (mj_step, pushes, mj_forward)", p["physics"]), ("fall check", p["fall_check"])]
    out = [f"{r['scenario']} / {r['controller']}: {r['ticks']} ticks, {r['sim_seconds']:.2f} s simulated; {r['cpu']}",
           f"{'phase':<42} {'us/tick':>9} {'share':>7}"]
    out += [f"{label:<42} {us:9.1f} {100 * us / total:6.1f}%" for label, us in rows]
    out += [f"{'whole loop':<42} {total:9.1f}",
            f"real-time factor: loop {r['realtime_factor']:.2f}x, physics only (mj_step with the logged torques) "
            f"{r['physics_only_realtime_factor']:.2f}x",
            f"loop / physics-only = {r['ratio']:.3f} (target >= {r['target']:g}): " + ("MET" if r["target_met"] else "MISSED")]
    return out


def main(argv: list[str] | None = None) -> int:
    from .. import run, scenarios

    @A.reports_errors
    def _main(argv):
        ap = A.Parser(prog="wbcgen bench sim", description="the harness's real-time factor and where its wall time goes")
        ap.add_argument("scenario", choices=scenarios.names())
        ap.add_argument("--seconds", type=A.positive_float(A.MAX_SIM_SECONDS), default=None,
                        help="default: the scenario's duration")
        ap.add_argument("--controller", choices=run.CONTROLLERS, default=None, help="default: the scenario's")
        ap.add_argument("--json", type=A.out_file, default=None, help="also write the figures to this file")
        a = ap.parse_args(argv)
        run.check_seconds(a.seconds, scenarios.get(a.scenario), "bench sim")
        r = measure(a.scenario, a.seconds, a.controller)
        for line in table(r):
            print(line)
        if a.json:
            with open(a.json, "w") as fh:
                json.dump(r, fh, indent=1)
        return 0
    return _main(argv)


if __name__ == "__main__":
    sys.exit(A.run_main(main))
