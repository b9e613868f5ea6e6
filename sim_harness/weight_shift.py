"""Scenario ``weight_shift`` for any robot with at least 4 point contacts, from its robot.toml alone:

    wbcgen sim weight_shift --spec FILE.toml --out DIR [--controller phqp|pwqp|phwqp|pinv] [--seconds T]
                            [--video] [--no-plots]

The controller is generated from the spec into DIR/generated (codegen, the default controller of
codegen/default_control.py when the spec names no [[tasks]]), built, and run in MuJoCo with the generated
C in the loop (the model of the spec's MJCF, or of sim_harness/urdf_mjcf.py when it names none).

The schedule: stand STAND_S; then for each contact in spec order: move the CoM reference over the centroid
of the other contacts' support polygon (SHIFT_S), take the contact out of the stance set and lift its foot
``lift`` m along world z (LIFT_S, quintic), hold (HOLD_S), lower it at LOWER_SPEED until the harness
detects touchdown (the foot's normal force above TOUCHDOWN_FRACTION of the robot's weight, as a foot
switch would: the controller never knows the ground height), restore the stance set and settle
(SETTLE_S); at the end the CoM goes back over the centre of all contacts. The swing task of a contact is
on while the contact is out of the stance set (the tick's default).

metrics.json: fell, qp_failures, lifted (the contacts whose foot reached LIFTED_FRACTION of the lift above
its stance height while every other contact kept a positive normal force), com_max_err_m,
swing_max_err_m (lift and hold), min_normal_force_N (per contact, over its stance ticks after LANDING_S),
tick_us_median, passed, and the thresholds: com_max_err_m <= 10 % of the CoM height, swing_max_err_m
<= 30 % of the lift. Exit code 0 when passed, 1 when not, 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import dataclass

import numpy as np

from codegen import cli_args as A
from codegen.atomic import atomic_dir
from codegen.errors import WbcgenError

from .smooth import quintic_ramp

STAND_S, SHIFT_S, LIFT_S, HOLD_S, SETTLE_S = 1.0, 1.0, 0.6, 0.5, 0.4
LIFT_M = 0.05                 # the 5 cm
LOWER_SPEED = 0.1             # m/s toward the ground it does not know
LOWER_RAMP_S = 0.1            # the lowering speed ramps in over this time (no jump in the reference)
LOWER_MAX_M = 0.15            # give up lowering this far below the lift-off height (no ground there)
TOUCHDOWN_FRACTION = 0.005    # of the robot's weight: the foot switch's threshold
LANDING_S = 0.1               # the start, when the keyframe's feet (exactly at z = 0) load: not in the metrics
LIFTED_FRACTION = 0.8         # 4 cm of 5
OUTPUTS = ("log.npz", "metrics.json", "weight_shift.png", "run.mp4", "generated")


@dataclass
class Phase:
    name: str          # stand | shift | lift | hold | lower | settle | return
    contact: int       # the contact it concerns (-1: none)
    t0: float


def centroid(points: np.ndarray) -> np.ndarray:
    return np.mean(points, axis=0)


def polygon_margin(p: np.ndarray, poly: np.ndarray) -> float:
    """Signed distance of p (2) inside the convex hull of poly (k x 2) (>0 inside)."""
    from scipy.spatial import ConvexHull
    hull = ConvexHull(poly)
    return float(-np.max(hull.equations[:, :2] @ p + hull.equations[:, 2]))


class Schedule:
    """The references of every tick, driven by time and the touchdown events the harness reports."""

    def __init__(self, feet: np.ndarray, com: np.ndarray, lift: float = LIFT_M):
        self.feet0, self.com0, self.lift, self.nc = feet.copy(), com.copy(), lift, len(feet)
        self.stance = np.ones(self.nc, dtype=np.int32)
        self.phase = Phase("stand", -1, 0.0)
        self.com_from = com[0:2].copy()
        self.com_to = com[0:2].copy()
        self.swing0 = np.zeros(3)          # lift-off point of the swinging foot
        self.lowered_from = 0.0
        self.done = False
        self.missed_touchdown = None      # the contact whose touchdown never came (the run stops)
        self.lower_timeout = (lift + LOWER_MAX_M) / LOWER_SPEED + LOWER_RAMP_S + 1.0
        self.targets = [centroid(np.delete(feet[:, 0:2], i, axis=0)) for i in range(self.nc)]
        self.margins = [polygon_margin(self.targets[i], np.delete(feet[:, 0:2], i, axis=0)) for i in range(self.nc)]

    def _go(self, name, contact, t):
        self.phase = Phase(name, contact, t)

    def advance(self, t: float, feet_now: np.ndarray, touchdown: np.ndarray) -> None:
        """Phase changes at time t (feet_now: the contact points now, touchdown: per contact)."""
        ph, dt = self.phase, t - self.phase.t0
        nxt = ph.contact + 1
        if ph.name == "stand" and dt >= STAND_S or ph.name == "settle" and dt >= SETTLE_S:
            if nxt < self.nc:
                self.com_from, self.com_to = self.com_to.copy(), self.targets[nxt]
                self._go("shift", nxt, t)
            else:
                self.com_from, self.com_to = self.com_to.copy(), centroid(feet_now[:, 0:2])
                self._go("return", -1, t)
        elif ph.name == "shift" and dt >= SHIFT_S:
            self.stance[ph.contact] = 0
            self.swing0 = feet_now[ph.contact].copy()
            self._go("lift", ph.contact, t)
        elif ph.name == "lift" and dt >= LIFT_S:
            self._go("hold", ph.contact, t)
        elif ph.name == "hold" and dt >= HOLD_S:
            self._go("lower", ph.contact, t)
        elif ph.name == "lower" and touchdown[ph.contact]:
            self.stance[ph.contact] = 1
            self._go("settle", ph.contact, t)
        elif ph.name == "lower" and dt > self.lower_timeout:
            self.missed_touchdown = ph.contact
            self.done = True
        elif ph.name == "return" and dt >= SHIFT_S + STAND_S:
            self.done = True

    def com_reference(self, t: float):
        ph, dt = self.phase, t - self.phase.t0
        s, sd, sdd = quintic_ramp(dt / SHIFT_S) if ph.name in ("shift", "return") else (1.0, 0.0, 0.0)
        d = self.com_to - self.com_from
        pos = np.r_[self.com_from + s * d, self.com0[2]]
        vel = np.r_[sd / SHIFT_S * d, 0.0] if ph.name in ("shift", "return") else np.zeros(3)
        acc = np.r_[sdd / SHIFT_S ** 2 * d, 0.0] if ph.name in ("shift", "return") else np.zeros(3)
        return pos, vel, acc

    def swing_reference(self, t: float):
        """(pos, vel, acc) of the swinging foot's contact point, or None."""
        ph, dt = self.phase, t - self.phase.t0
        ez = np.array([0.0, 0.0, 1.0])
        if ph.name == "lift":
            s, sd, sdd = quintic_ramp(dt / LIFT_S)
            return self.swing0 + self.lift * s * ez, self.lift * sd / LIFT_S * ez, self.lift * sdd / LIFT_S ** 2 * ez
        if ph.name == "hold":
            return self.swing0 + self.lift * ez, np.zeros(3), np.zeros(3)
        if ph.name == "lower":
            # speed ramps in (quintic) over LOWER_RAMP_S, then constant; stops LOWER_MAX_M below lift-off
            T, V = LOWER_RAMP_S, LOWER_SPEED
            from .smooth import ramp_integral
            s, sd, _ = quintic_ramp(dt / T)
            down = V * T * ramp_integral(dt / T) + V * max(dt - T, 0.0)
            vel, acc = V * s, V * sd / T
            if down >= self.lift + LOWER_MAX_M:
                down, vel, acc = self.lift + LOWER_MAX_M, 0.0, 0.0
            return self.swing0 + (self.lift - down) * ez, -vel * ez, -acc * ez
        return None


def duration(nc: int) -> float:
    """The schedule's length when every touchdown comes at the lift-off height."""
    lower = LIFT_M / LOWER_SPEED + LOWER_RAMP_S / 2     # the ramp-in covers half its time at full speed
    return STAND_S + nc * (SHIFT_S + LIFT_S + HOLD_S + lower + SETTLE_S) + SHIFT_S + STAND_S


def make_controller(spec_path: str, kind: str, folder: str):
    """Generate the spec's controller into folder, build it and load it (the generated C tick)."""
    from codegen.spec import load_spec
    from .wbc_library import GeneratedTick, generate
    generate(spec_path, folder)
    return GeneratedTick(load_spec(spec_path).name, kind, folder=folder)


def run(spec_path: str, kind: str, folder: str, seconds: float | None = None) -> tuple[dict, dict, object]:
    """The closed loop; returns (log arrays, metrics, robot)."""
    from .metrics import fell_now
    from .mujoco_robot import MujocoRobot
    robot = MujocoRobot(spec_path)
    points = [i for i, c in enumerate(robot.contacts) if c.type == "point"]
    if len(points) < 4:
        raise WbcgenError(spec_path, "contacts", f"weight_shift needs at least 4 point contacts, not {len(points)}")
    ctrl = make_controller(spec_path, kind, folder)
    period = ctrl.manifest.period
    n_sub = max(1, int(round(period / robot.dt)))
    robot.reset("stand")
    # settle on the ground before the schedule starts measuring: the keyframe touches z = 0 exactly
    q, v = robot.state()
    feet = contact_points(robot)
    sched = Schedule(feet, robot.com())
    R0 = robot.base_rotation()
    yaw = np.arctan2(R0[1, 0], R0[0, 0])
    base_rot = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    weight = robot.weight
    nc = len(robot.contacts)
    log = {k: [] for k in ("t", "q", "v", "tau", "com", "com_ref", "foot", "swing_ref", "swinging", "fn",
                           "stance", "status", "tick_us", "phase")}
    limit = 2.0 * duration(nc) if seconds is None else float(seconds)
    t, fell_at = 0.0, None
    phases = ("stand", "shift", "lift", "hold", "lower", "settle", "return")
    while not sched.done and t < limit - 1e-9:
        q, v = robot.state()
        feet = contact_points(robot)
        fn = robot.contact_normal_forces()
        sched.advance(t, feet, fn > TOUCHDOWN_FRACTION * weight)
        com_pos, com_vel, com_acc = sched.com_reference(t)
        ref = dict(com_pos=com_pos, com_vel=com_vel, com_acc=com_acc, wheel_pos=np.zeros(0),
                   wheel_vel=np.zeros(0), wheel_acc=np.zeros(0), base_rot=base_rot, base_omega=np.zeros(3),
                   contact_active=sched.stance.copy())
        swing = sched.swing_reference(t)
        sp = feet.copy()
        sv, sa = np.zeros((nc, 3)), np.zeros((nc, 3))
        if swing is not None:
            i = sched.phase.contact
            sp[i], sv[i], sa[i] = swing
        ref.update(swing_pos=sp, swing_vel=sv, swing_acc=sa)
        out = ctrl.compute(q, v, ref)
        robot.apply(out["tau"], ctrl.actuated_joints)
        for key, val in (("t", t), ("q", q), ("v", v), ("tau", out["tau"]), ("com", robot.com()),
                         ("com_ref", com_pos), ("foot", feet), ("swing_ref", sp),
                         ("swinging", sched.phase.contact if swing is not None else -1), ("fn", fn),
                         ("stance", sched.stance.copy()), ("status", out["status"]), ("tick_us", out["tick_us"]),
                         ("phase", phases.index(sched.phase.name))):
            log[key].append(val)
        if fell_now(q, robot.base_rpy(), robot.nominal_base_height):
            fell_at = t
            break
        robot.step(n_sub)
        t += period
    arrays = {k: np.asarray(v) for k, v in log.items()}
    arrays["period"] = np.array(period)
    m = metrics(arrays, [c.name for c in robot.contacts], sched, fell_at, weight)
    return arrays, m, robot


def contact_points(robot) -> np.ndarray:
    """The contacts' lowest points in MuJoCo (sphere centre − r e_z)."""
    p = robot.contact_centres()
    p[:, 2] -= np.array([robot.contact_radius(i) for i in range(len(robot.contacts))])
    return p


def metrics(log: dict, names: list[str], sched: Schedule, fell_at, weight: float) -> dict:
    nc = len(names)
    stance, fn, foot, status = log["stance"], log["fn"], log["foot"], log["status"]
    lifted = []
    for i, name in enumerate(names):
        swing_ticks = np.where(stance[:, i] == 0)[0]
        if not swing_ticks.size:
            continue
        z0 = foot[swing_ticks[0], i, 2]
        others = np.delete(fn, i, axis=1)
        ok = (foot[swing_ticks, i, 2] - z0 >= LIFTED_FRACTION * sched.lift) & np.all(others[swing_ticks] > 0.0, axis=1)
        if ok.any():
            lifted.append(name)
    swinging = log["swinging"]
    err = [float(np.linalg.norm(foot[k, i] - log["swing_ref"][k, i])) for k, i in enumerate(swinging)
           if i >= 0 and log["phase"][k] in (2, 3)]   # lift and hold (lowering ends on the ground it meets)
    loaded = log["t"] >= LANDING_S
    min_fn = [float(np.min(fn[(stance[:, i] == 1) & loaded, i])) if np.any((stance[:, i] == 1) & loaded) else None
              for i in range(nc)]
    com_err = np.linalg.norm(log["com"] - log["com_ref"], axis=1)
    height = float(sched.com0[2] - np.min(sched.feet0[:, 2]))
    thresholds = dict(com_max_err_m=0.1 * height, swing_max_err_m=0.3 * sched.lift)
    m = dict(fell=fell_at is not None, fell_time_s=fell_at, ticks=int(len(log["t"])),
             sim_seconds=float(log["t"][-1]) if len(log["t"]) else 0.0,
             qp_failures=int(np.sum(status != 0)), lifted=lifted, contacts=names,
             com_max_err_m=float(np.max(com_err)) if com_err.size else None,
             swing_max_err_m=float(max(err)) if err else None, min_normal_force_N=min_fn,
             tick_us_median=float(np.median(log["tick_us"])) if len(log["tick_us"]) else None,
             support_margin_m=[float(x) for x in sched.margins], lift_m=sched.lift, thresholds=thresholds,
             completed=bool(sched.done))
    failed = []
    if m["fell"]:
        failed.append(f"fell at {fell_at:.3f} s")
    if m["qp_failures"]:
        failed.append(f"{m['qp_failures']} ticks with a failed tick/QP")
    if set(lifted) != set(names):
        failed.append(f"lifted {lifted}, not all of {names}")
    if any(x is None or not x > 0.0 for x in min_fn):
        failed.append(f"min_normal_force_N {min_fn} not all > 0")
    for key, lim in thresholds.items():
        if m[key] is None or m[key] > lim:
            failed.append(f"{key} {m[key]} > {lim:.4g}")
    if sched.missed_touchdown is not None:
        failed.append(f"no touchdown of {names[sched.missed_touchdown]} after lowering it "
                      f"{sched.lift + LOWER_MAX_M:g} m")
    m["failed_checks"], m["passed"] = failed, not failed
    return m


def plot(log: dict, names: list[str], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = log["t"]
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for k, lab in enumerate("xy"):
        ax[0].plot(t, log["com"][:, k], label=f"CoM {lab}")
        ax[0].plot(t, log["com_ref"][:, k], "--", label=f"ref {lab}")
    ax[0].set_ylabel("CoM [m]")
    ax[0].legend(ncol=4, fontsize=8)
    for i, n in enumerate(names):
        line, = ax[1].plot(t, log["foot"][:, i, 2], label=n)
        swing = log["swinging"] == i
        ax[1].plot(t[swing], log["swing_ref"][swing, i, 2], ":", color=line.get_color())
    ax[1].set_ylabel("foot height [m] (dotted: ref)")
    ax[1].legend(ncol=len(names), fontsize=8)
    for i, n in enumerate(names):
        ax[2].plot(t, log["fn"][:, i], label=n)
    ax[2].set_ylabel("normal force [N]")
    ax[2].legend(ncol=len(names), fontsize=8)
    ax[3].imshow(log["stance"].T, aspect="auto", interpolation="nearest", cmap="Greens",
                 extent=[t[0], t[-1] if len(t) > 1 else 1.0, len(names) - 0.5, -0.5])
    ax[3].set_yticks(range(len(names)), names)
    ax[3].set_ylabel("stance")
    ax[3].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def parser() -> argparse.ArgumentParser:
    p = A.Parser(prog="wbcgen sim weight_shift",
                 description="stand, then lift each foot in turn (any robot with >= 4 point contacts)")
    p.add_argument("--spec", required=True, type=A.in_file, help="the robot.toml (>= 4 point contacts)")
    p.add_argument("--out", required=True, type=A.out_dir(OUTPUTS, "wbcgen sim weight_shift"),
                   help="output folder (log.npz, metrics.json, weight_shift.png, generated/), replaced at the end")
    p.add_argument("--controller", default="phqp", choices=("phqp", "pwqp", "phwqp", "pinv"))
    p.add_argument("--seconds", type=A.positive_float(A.MAX_SIM_SECONDS), default=None,
                   help="stop after T s (default: when the schedule ends)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--video", action="store_true", help="also render DIR/run.mp4 (offscreen MuJoCo)")
    return p


@A.reports_errors
def main(argv=None) -> int:
    a = parser().parse_args(argv)
    spec_path = os.path.abspath(a.spec)
    with atomic_dir(a.out) as tmp:
        t0 = time.perf_counter()
        log, m, robot = run(spec_path, a.controller, os.path.join(tmp, "generated"), a.seconds)
        m["wall_seconds"] = time.perf_counter() - t0
        np.savez_compressed(os.path.join(tmp, "log.npz"), **log)
        with open(os.path.join(tmp, "metrics.json"), "w") as fh:
            json.dump(m, fh, indent=1)
        if not a.no_plots and len(log["t"]):
            plot(log, m["contacts"], os.path.join(tmp, "weight_shift.png"))
        print(f"weight_shift ({robot.name}) with controller {a.controller}: {m['sim_seconds']:.3f} s simulated"
              + (f", FELL at {m['fell_time_s']:.3f} s" if m["fell"] else ""))
        for key in ("lifted", "qp_failures", "com_max_err_m", "swing_max_err_m", "min_normal_force_N",
                    "tick_us_median", "support_margin_m"):
            print(f"  {key}: {m[key]}")
        print("PASSED" if m["passed"] else "FAILED: " + "; ".join(m["failed_checks"]))
        if a.video:
            from . import video
            video.render(spec_path, None, log["q"], float(log["period"]), os.path.join(tmp, "run.mp4"),
                         shown_as=os.path.join(os.path.abspath(a.out), "run.mp4"))
    print(f"outputs: {os.path.abspath(a.out)}/ (log.npz, metrics.json, weight_shift.png, generated/)")
    return 0 if m["passed"] else 1
