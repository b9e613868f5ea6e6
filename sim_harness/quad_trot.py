"""QuadISIR trotting, thesis §5.5 (Fig. 5.11–5.23): the generated legged motion generator of §5.3
(``quad_isir_wbc_trot``) and the generated P-HQP of §5.4 (``quad_isir_wbc_step``) in the loop, MuJoCo with
the parallelogram as an equality; the contact sets come from MuJoCo's contacts (a foot is in contact when
its normal force exceeds TOUCHDOWN_FRACTION of the weight, as a foot switch would), never from the ground.

    wbcgen sim quad_trot | quad_lateral | quad_turn | quad_in_place | quad_push --out DIR [--seconds T]
        [--push F,T0,DT,DEG ...] [--no-stepping] [--video] [--no-plots]

- ``quad_trot`` (Fig. 5.11–5.19): squat 0.53 → 0.50 m, 0 → 0.8 m/s in 1 s, 18 s at 0.8 m/s, stop in 1 s
  (15.2 m), then trot in place; T_sw = 0.25 s, σ = 1.2.
- ``quad_lateral`` (Fig. 5.20–5.21): 2.5 m sideways at 0.25 m/s (1 s ramps, 9 s at speed).
- ``quad_turn`` (Fig. 5.22–5.23): T_sw = 0.28 s, 3π/4 counter-clockwise then π clockwise at π/8 rad/s
  (1 s ramps).
- ``quad_in_place``: the end of S5-1 alone, trotting in place for 5 s (no base motion).

Choices where the thesis is silent (§5.5's introduction is lost): the squat lasts SQUAT_S and the trot
starts STAND_S after it (T_b); the bump of p_Gb_z (Table 5.2) is sized from the wanted foot lift LIFT_M by
the leg design: a swing foot rises λ_z (m_G / (2 m)) times p_Gb_z's rise when two legs share it ((5.62),
(5.17)); every run ends with REST_S of trotting in place (the reference at rest).
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, replace

import numpy as np

from codegen.spec import load_spec

from . import perturb, quad_course, trot_metrics
from .mujoco_robot import MujocoRobot
from .trot import GeneratedTrot, Plan
from .wbc_library import GeneratedTick

ROBOT = "quad_isir"
TOUCHDOWN_FRACTION = 0.005    # of the weight: the foot switch
SQUAT_S, STAND_S, REST_S = 1.0, 0.5, 3.0
SQUAT_M = 0.03                # 0.53 -> 0.50 m (Fig. 5.11)
LIFT_M = 0.06                 # wanted swing-foot lift
RAMP_S = 1.0
# quad_push's default force: "big" (thesis abstract), i.e. one the four-foot stance cannot resist. Measured
# (wbcgen sim quad_push --no-stepping): standing still, 300 N for 3 s moves the base 5 cm and it stands,
# 400 N tips it over (the tipping bound of a rigid stance, m g (w / 2) / h = 942 N x 0.24 m / 0.61 m =
# 370 N, h the base CoM height).
PUSH_N = 400.0
A_LONG = 1e6                  # T_b of a run without stepping: after any run


@dataclass(frozen=True)
class TrotScenario:
    name: str
    doc: str
    segments: tuple            # ((duration, (vx, vy)) ...) after T_b
    yaw_segments: tuple = ()   # ((duration, yaw rate) ...) after T_b
    T_sw: float = 0.25
    sigma: float = 1.2
    pushes: tuple = ()         # ((t_start, duration, force_world (3)) ...)
    stepping: bool = True      # False: the four-foot stance throughout (Algorithm 2's T_b after the run)
    course: bool = False       # True: the rough course of sim_harness/quad_course.py


def _trot(speed, cruise):
    return ((RAMP_S, (speed, 0.0)), (cruise, (speed, 0.0)), (RAMP_S, (0.0, 0.0)))


SCENARIOS = {
    "quad_trot": TrotScenario("quad_trot", "forward 15.2 m at 0.8 m/s (Fig. 5.11-5.19)", _trot(0.8, 18.0)),
    "quad_lateral": TrotScenario("quad_lateral", "2.5 m sideways at 0.25 m/s (Fig. 5.20-5.21)",
                                 ((RAMP_S, (0.0, 0.25)), (9.0, (0.0, 0.25)), (RAMP_S, (0.0, 0.0)))),
    "quad_in_place": TrotScenario("quad_in_place", "trot in place for 5 s (the end of S5-1)", ((5.0, (0.0, 0.0)),)),
    # Fig. 5.24: 0.5 m/s to 6.5 m, a lateral push over t in [9, 12] s, sigma = 1.3 (PUSH_N: see the docstring)
    "quad_push": TrotScenario("quad_push", "forward 6.5 m at 0.5 m/s, pushed sideways over t in [9, 12] s (Fig. 5.24)",
                              _trot(0.5, 12.0), sigma=1.3, pushes=((9.0, 3.0, (0.0, PUSH_N, 0.0)),)),
    # Fig. 5.25-5.26: 0.5 m/s over the three roads of sim_harness/quad_course.py, sigma = 1.6
    "quad_rough": TrotScenario("quad_rough", "0.5 m/s over stairs and bumps on three roads (Fig. 5.25-5.26)",
                               quad_course.plan_segments()[0], quad_course.plan_segments()[1], sigma=1.6,
                               course=True),
    "quad_turn": TrotScenario("quad_turn", "turn 3pi/4 ccw then pi cw at pi/8 rad/s (Fig. 5.22-5.23)", (),
                              ((RAMP_S, math.pi / 8), (5.0, math.pi / 8), (RAMP_S, 0.0),
                               (RAMP_S, -math.pi / 8), (7.0, -math.pi / 8), (RAMP_S, 0.0)), T_sw=0.28),
}


def ground_under(terrain, feet) -> np.ndarray:
    """The terrain height under each foot (4); 0 on the flat floor."""
    if terrain is None:
        return np.zeros(len(feet))
    return np.array([terrain.height(float(f[0]), float(f[1])) for f in feet])


def plan_of(sc: TrotScenario, p0, yaw0) -> tuple[Plan, float]:
    """The external reference and T_b: the squat (z), STAND_S, then the scenario's segments."""
    T_b = SQUAT_S + STAND_S
    v_z = -2.0 * SQUAT_M / SQUAT_S                 # two symmetric ramps of SQUAT_S / 2: down SQUAT_M
    segs = [(0.5 * SQUAT_S, (0.0, 0.0, v_z)), (0.5 * SQUAT_S, (0.0, 0.0, 0.0)), (STAND_S, (0.0, 0.0, 0.0))]
    segs += [(d, (v[0], v[1], 0.0)) for d, v in sc.segments]
    yaw = [(T_b, 0.0)] + list(sc.yaw_segments)
    return Plan(p0=np.asarray(p0, dtype=float), yaw0=float(yaw0), segments=segs, yaw_segments=yaw), T_b


def duration_of(name: str, seed: int | None = None) -> float:
    """How long run(name, seed=seed) lasts by default: its plan, then REST_S."""
    plan, _ = plan_of(seeded(SCENARIOS[name], seed), np.zeros(3), 0.0)
    return plan_seconds(plan) + REST_S


def plan_seconds(plan: Plan) -> float:
    """The plan's length: its longer schedule, translation or yaw."""
    return max(sum(d for d, _ in plan.segments), sum(d for d, _ in plan.yaw_segments))


def bump_for_lift(spec, lift: float) -> float:
    """H_Gb − H giving a swing foot lift of ``lift``: λ_z m_G / (2 m) per metre of p_Gb_z ((5.62), (5.17))."""
    lam = spec.raw.get("leg_design", {}).get("lambda")
    model = spec.model()
    legs = 4
    m_G = model.total_mass
    m = (m_G - model.bodies[0].inertia.mass) / legs
    lam_z = float(lam[2]) if lam else 1.0
    return lift / (lam_z * m_G / (2.0 * m))


def seeded(sc: TrotScenario, seed: int | None) -> TrotScenario:
    """quad_push with ``seed`` (None or 0: the canonical push): each push's magnitude scaled by U(0.75, 1.25),
    its direction +y or -y, its start moved by U(-1, 1) s. Other scenarios are returned as they are (the
    rough course draws its own terrain from the seed)."""
    if not seed or not sc.pushes:
        return sc
    rng = np.random.default_rng(int(seed))
    pushes = []
    for t0, dur, f in sc.pushes:
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        k = float(rng.uniform(0.75, 1.25))
        pushes.append((t0 + float(rng.uniform(-1.0, 1.0)), dur, (0.0, sign * k * float(np.linalg.norm(f)), 0.0)))
    return replace(sc, pushes=tuple(pushes))


def run(name: str, seconds: float | None = None, log_every: int = 1, lift: float = LIFT_M,
        sigma: float | None = None, profile: str | None = None, pushes=None, sc: TrotScenario | None = None,
        stepping: bool = True, seed: int | None = None, perturbation=None):
    """``pushes``: ((t_start, duration, force_world (3)) ...) replacing the scenario's; ``stepping=False``:
    the four-foot stance throughout, the base reference at rest (what the stance alone resists); ``seed``:
    the push (quad_push, see ``seeded``) or the course (quad_rough) it draws; ``perturbation``
    (sim_harness/perturb.py): the simulated robot, its sensors and actuation changed, its pushes added."""
    sc = seeded(SCENARIOS[name] if sc is None else sc, seed)
    if not stepping:
        sc = replace(sc, segments=((sum(d for d, _ in sc.segments), (0.0, 0.0)),), yaw_segments=(), stepping=False)
    terrain = quad_course.build(seed) if sc.course else None
    robot = MujocoRobot(ROBOT, terrain=terrain)
    pushes = list(sc.pushes if pushes is None else pushes)
    if perturbation is not None:
        perturb.apply(perturbation, robot)
        pushes += perturbation.pushes
    robot.reset("stand")
    for t0, dur, f in pushes:
        robot.push(np.asarray(f, float), duration=dur, start=t0)
    spec = load_spec(robot.spec.path)
    tick = GeneratedTick(ROBOT, "phwqp", profile=profile)
    q, v = robot.state()
    plan, T_b = plan_of(sc, q[0:3], 0.0)
    T_b_log = T_b                   # the metrics judge the run from the end of the squat, stepping or not
    if not sc.stepping:
        T_b = float(A_LONG)
    gen = GeneratedTrot(ROBOT, plan, T_b=T_b, sigma=sc.sigma if sigma is None else sigma,
                        bump=bump_for_lift(spec, lift), T_sw=sc.T_sw)
    period = 0.002
    n_sub = int(round(period / robot.model.opt.timestep))
    duration = plan_seconds(plan) + REST_S if seconds is None else float(seconds)
    weight = robot.weight
    keys = ("t", "q", "v", "tau", "status", "tick_us", "s_control", "s_contact", "step", "base_ref", "yaw_ref",
            "foot", "ground_z", "leg_p", "leg_ref", "foot_b", "com", "com_ref", "p_Gb_z", "p_Gb_z_ref", "gen_status", "qp_status")
    log = {k: [] for k in keys}
    t, fell_at, t_wall = 0.0, None, time.perf_counter()
    sensing = perturb.Sensing(perturbation, robot.nq, robot.nv, len(tick.actuated_joints))
    while t < duration - 1e-9:
        q, v = robot.state()
        qs, vs = sensing.read(q, v)
        s_contact = (robot.contact_forces()[:, 2] > TOUCHDOWN_FRACTION * weight).astype(int)   # load along z
        ref, out = gen.step(t, s_contact, qs, vs)
        tau, info = tick.step(qs, vs, ref)
        if out["status"] != 0:             # a failed generator step has no references: zero torque
            tau = np.zeros_like(tau)
        status = 0 if out["status"] == 0 and not any(info["qp_status"]) else 1
        robot.apply(sensing.write(tau), tick.actuated_joints)
        R_b = robot.base_rotation()
        feet = robot.contact_centres()
        feet[:, 2] -= np.array([robot.contact_radius(i) for i in range(4)])
        com = robot.com()
        if len(log["t"]) % log_every == 0:
            for key, val in (("t", t), ("q", q), ("v", v), ("tau", tau), ("status", status),
                             ("tick_us", info["tick_us"]), ("s_control", out["s_control"]), ("s_contact", s_contact),
                             ("step", out["step"]), ("base_ref", out["base_pos"]), ("yaw_ref", out["yaw"][0]),
                             ("foot", feet), ("ground_z", ground_under(terrain, feet)), ("leg_p", out["leg_now"].reshape(4, 3)),
                             ("leg_ref", out["leg_pos"].reshape(4, 3)),
                             ("foot_b", (R_b.T @ (feet - q[0:3]).T).T), ("com", com), ("com_ref", out["com_pos"]),
                             ("p_Gb_z", com[2] - q[2]), ("p_Gb_z_ref", out["p_Gb_z"][0]), ("gen_status", out["status"]),
                             ("qp_status", (list(info["qp_status"]) + [0, 0, 0])[:3])):
                log[key].append(val)
        if q[2] < 0.25 or abs(robot.base_rpy()[0]) > 0.8 or abs(robot.base_rpy()[1]) > 0.8:
            fell_at = t
            break
        robot.step(n_sub)
        t += period
    arrays = {k: np.asarray(val) for k, val in log.items()}
    end_p, end_yaw = plan.end()
    arrays.update(period=np.array(period), base_ref_end=end_p, yaw_ref_end=np.array(end_yaw),
                  wall_s=np.array(time.perf_counter() - t_wall), fell=np.array(fell_at is not None),
                  fell_time=np.array(np.nan if fell_at is None else fell_at), T_sw=np.array(sc.T_sw),
                  T_b=np.array(T_b_log))
    if terrain is not None:
        arrays.update(features=np.array(json.dumps(terrain.features)), seed=np.array(-1 if seed is None else seed))
    arrays.update(pushes=np.array([[t0, dur, *f] for t0, dur, f in pushes], dtype=float).reshape(-1, 5))
    return arrays, trot_metrics.metrics(arrays, trot_metrics.thresholds_of(name))


OUTPUTS = ("log.npz", "metrics.json", "run.mp4")


def parser(name: str):
    import argparse  # noqa: F401  (codegen.cli_args builds on it)
    from codegen import cli_args as A
    p = A.Parser(prog=f"wbcgen sim {name}", description=f"QuadISIR: {SCENARIOS[name].doc}")
    p.add_argument("--out", required=True, type=A.out_dir(OUTPUTS, f"wbcgen sim {name}"),
                   help="output folder (log.npz, metrics.json, trot_*.png), replaced at the end")
    p.add_argument("--seconds", type=A.positive_float(A.MAX_SIM_SECONDS), default=None,
                   help=f"stop after T s (default: the plan, then {REST_S:g} s of trotting in place)")
    p.add_argument("--push", action="append", type=A.push, metavar="FORCE_N,START_S,DURATION_S,DIRECTION_DEG",
                   help="a horizontal force on the base (direction 0 = +x, 90 = +y); repeatable; replaces the "
                        "scenario's own pushes")
    p.add_argument("--seed", type=A.nonneg_int(), default=None,
                   help="quad_push: the push (magnitude +-25 %%, direction +-y, start +-1 s); quad_rough: the course "
                        "(rises and heights +-30 %%, bump positions); 0 or none: the canonical one")
    perturb.add_sim_options(p)
    p.add_argument("--no-stepping", action="store_true",
                   help="stand on four feet throughout, the base reference at rest (what the stance alone resists)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--video", action="store_true", help="also render DIR/run.mp4 (offscreen MuJoCo)")
    return p


def main(name: str, argv=None) -> int:
    from codegen import cli_args as A
    from codegen.atomic import atomic_dir

    @A.reports_errors
    def _main(argv):
        a = parser(name).parse_args(argv)
        seed = a.perturb_seed if a.seed is None else a.seed
        p = perturb.from_args(a, ROBOT, duration_of(name, seed) if a.seconds is None else a.seconds)
        with atomic_dir(a.out) as tmp:
            log, m = run(name, a.seconds, pushes=a.push, stepping=not a.no_stepping, seed=seed, perturbation=p)
            if p is not None:
                m["perturbation"] = p.as_dict()
            write(tmp, log, m, plots=not a.no_plots)
            print(f"{name} (quad_isir): {m['sim_seconds']:.3f} s simulated"
                  + (f", FELL at {m['fell_time_s']:.3f} s" if m["fell"] else ""))
            for line in trot_metrics.summary_lines(m):
                print(f"  {line}")
            print("PASSED" if m["passed"] else "FAILED: " + "; ".join(m["failed_checks"]))
            if a.video:
                from . import video
                terrain = quad_course.build(seed) if SCENARIOS[name].course else None
                video.render(ROBOT, terrain, log["q"], float(log["period"]), os.path.join(tmp, "run.mp4"),
                             shown_as=os.path.join(os.path.abspath(a.out), "run.mp4"))
        print(f"outputs: {os.path.abspath(a.out)}/ (log.npz, metrics.json, trot_*.png)")
        return 0 if m["passed"] else 1
    return _main(argv)


def write(out_dir: str, log: dict, m: dict, plots: bool = True) -> list[str]:
    os.makedirs(out_dir, exist_ok=True)
    np.savez_compressed(os.path.join(out_dir, "log.npz"), **log)
    with open(os.path.join(out_dir, "metrics.json"), "w") as fh:
        json.dump(m, fh, indent=1, default=lambda x: x.tolist() if hasattr(x, "tolist") else str(x))
    files = []
    if plots:
        from .trot_plots import plot
        files = plot(log, out_dir, "trot")
    return files
