"""Seed sweep of a scenario: `wbcgen sweep SCENARIO --seeds N [--jobs J] [--engine local|ray] [--address A]
[--controller C] [--seconds T] [--out DIR] [--first S]`.

Runs the scenario for seeds S .. S+N-1 (default S = 0) in parallel on the campaigns' engine
(sim_harness/engines.py: local processes by default, default J = os.cpu_count()), each exactly as
`wbcgen sim` would, with no perturbation of the robot (what `wbcgen campaign` adds):

    scn = scenarios.get(name, seed=s)
    ctrl = run.make_controller(controller or scn.controller, scn.robot, scn.period, scn.generator, scn.profile)
    m = run.run(scn, ctrl, seconds, DIR/seed_<s>, plots=False)

A seed succeeds when m["passed"] (the scenario's thresholds, metrics.py). One line per seed as it
finishes (passed / FAILED with the failed checks, fell, key metrics), then "k/N passed"; DIR/sweep.json
keeps every seed's result. Exit code 0 when every seed passed, 1 otherwise, 2 on bad arguments, 130
on Ctrl-C (the workers are stopped; DIR keeps its earlier content).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import traceback

from codegen import cli_args as A
from codegen.atomic import atomic_dir
from codegen.errors import WbcgenError

from . import engines

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# printed when present in the metrics (None / missing ones are skipped)
KEY_METRICS = [
    ("com_fwd_rms_err_flat_m", "fwd rms flat", "m"), ("com_fwd_rms_err_m", "fwd rms", "m"),
    ("com_rms_err_m", "com rms", "m"), ("com_rel_height_rms_err_m", "rel-z rms", "m"),
    ("wheel_contact_fraction", "contact", ""), ("base_roll_pitch_max_rad", "tilt max", "rad"),
    ("final_base_err_m", "final err", "m"), ("push_peak_lateral_m", "push peak", "m"),
    ("roll_pitch_max_rad", "roll/pitch max", "rad"), ("steps", "steps", ""),
    ("qp_failures", "qp fail", ""), ("sim_seconds", "sim", "s"),
]
SEEDED_TROTS = ("quad_push", "quad_rough")    # sim_harness/quad_trot.py scenarios that draw from a seed


def trots() -> tuple[str, ...]:
    """Every QuadISIR trot of sim_harness/quad_trot.py (a campaign perturbs any of them)."""
    from . import quad_trot
    return tuple(quad_trot.SCENARIOS)


def run_seed(name: str, seed: int, controller: str | None, seconds: float | None, out_dir: str | None,
             ranges=None) -> dict:
    """One seed, in the calling process; never raises (errors come back in "error"). With ``ranges``
    (sim_harness/perturb.Ranges) the simulated robot is perturbed as perturb.draw(seed, ranges, …) says
    and the result has the perturbation's "perturbation" and "summary"."""
    t0 = time.perf_counter()
    res = {"seed": seed, "passed": False, "failed_checks": [], "fell": None, "error": None, "out": out_dir,
           "metrics": {}}
    try:
        from . import perturb, run, scenarios
        p = None
        if ranges is not None:
            p = perturb.draw(seed, ranges, *scenario_robot_and_seconds(name, seed, seconds))
            res["perturbation"], res["summary"] = p.as_dict(), p.summary()
        if name in trots():
            from . import quad_trot
            if controller not in (None, "phwqp"):
                raise ValueError(f"{name} runs the generated P-HWQP of robots/quad_isir/robot.toml only")
            log, m = quad_trot.run(name, seconds, seed=seed, perturbation=p)
            if out_dir is not None:
                quad_trot.write(out_dir, log, m, plots=False)
            res.update(passed=bool(m["passed"]), failed_checks=list(m["failed_checks"]), fell=bool(m["fell"]),
                       fell_time_s=m.get("fell_time_s"), controller="phwqp",
                       metrics={k: m.get(k) for k, _, _ in KEY_METRICS if m.get(k) is not None})
            res["wall_s"] = time.perf_counter() - t0
            return res
        scn = scenarios.get(name, seed=seed)
        cname = controller or scn.controller
        ctrl = run.make_controller(cname, scn.robot, scn.period, scn.generator, scn.profile)
        if not hasattr(ctrl, "name"):
            try:
                ctrl.name = cname
            except AttributeError:
                pass
        m = run.run(scn, ctrl, seconds, out_dir, plots=False, perturbation=p)
        res["passed"] = bool(m["passed"])
        res["failed_checks"] = list(m["failed_checks"])
        res["fell"] = bool(m.get("fell"))
        res["fell_time_s"] = m.get("fell_time_s")
        res["controller"] = cname
        res["metrics"] = {k: m.get(k) for k, _, _ in KEY_METRICS if m.get(k) is not None}
    except Exception as e:  # noqa: BLE001 - a crashed seed is a failed seed, the sweep goes on
        res["error"] = f"{type(e).__name__}: {e}"
        res["traceback"] = traceback.format_exc()
    res["wall_s"] = time.perf_counter() - t0
    return res


def scenario_robot_and_seconds(name: str, seed: int | None, seconds: float | None) -> tuple[str, float]:
    """The robot a scenario runs and how long a run of it lasts (``seconds``, else the scenario's)."""
    if name in trots():
        from . import quad_trot
        robot, length = quad_trot.ROBOT, quad_trot.duration_of(name, seed)
    else:
        from . import scenarios
        scn = scenarios.get(name, seed=seed)
        robot, length = scn.robot, scn.seconds
    return robot, float(length if seconds is None else seconds)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, list):
        return "[" + ",".join(_fmt(x) for x in v) + "]"
    return str(v)


def line(res: dict) -> str:
    """One human line per seed."""
    s = f"seed {res['seed']:>3}: "
    if res.get("error"):
        return s + f"ERROR {res['error']}"
    s += "passed" if res["passed"] else "FAILED"
    if res.get("fell"):
        s += f", fell at {_fmt(res.get('fell_time_s'))} s"
    mets = [f"{label} {_fmt(res['metrics'][k])}{unit}" for k, label, unit in KEY_METRICS if k in res["metrics"]]
    if mets:
        s += " | " + ", ".join(mets)
    if not res["passed"] and res.get("failed_checks"):
        s += " | failed: " + "; ".join(res["failed_checks"])
    return s + f" ({res['wall_s']:.1f} s wall)"


OUTPUTS = ("sweep.json", "seed_*")      # what `wbcgen sweep` writes into --out
MAX_SEEDS = 10000


def sweep(name: str, seeds: list[int], controller: str | None = None, seconds: float | None = None,
          out: str | None = None, jobs: int | None = None, echo=print, engine: str = "local",
          address: str | None = None) -> list[dict]:
    """Run every seed (jobs processes; jobs 1 = in this process); returns the results sorted by seed.
    With ``out``, the seeds' folders and sweep.json appear in ``out`` together at the end (codegen.atomic)."""
    if not out:
        return _sweep(name, seeds, controller, seconds, None, None, jobs, echo, engine, address)
    with atomic_dir(out) as tmp:
        return _sweep(name, seeds, controller, seconds, tmp, out, jobs, echo, engine, address)


def _sweep(name, seeds, controller, seconds, work, out, jobs, echo, engine, address) -> list[dict]:
    jobs = max(1, min(int(jobs or os.cpu_count() or 1), len(seeds)))
    dirs = {s: (os.path.join(work, f"seed_{s}") if work else None) for s in seeds}
    shown = {s: (os.path.join(os.path.abspath(out), f"seed_{s}") if out else None) for s in seeds}
    results = []

    def done(r):
        r["out"] = shown[r["seed"]]
        echo(line(r))
        results.append(r)

    tasks = [(name, s, controller, seconds, dirs[s]) for s in seeds]
    for r in engines.run_tasks(run_seed, tasks, engine, jobs, address):
        done(r)
    results.sort(key=lambda r: r["seed"])
    k = sum(bool(r["passed"]) for r in results)
    echo(f"{name}: {k}/{len(results)} passed" + (f" (controller {controller})" if controller else ""))
    if work:
        with open(os.path.join(work, "sweep.json"), "w") as fh:
            json.dump({"scenario": name, "controller": controller, "seconds": seconds, "passed": k,
                       "total": len(results), "results": results}, fh, indent=1, default=str)
    return results


def add_engine_options(ap: argparse.ArgumentParser) -> None:
    """--engine and --address (shared with `wbcgen campaign`)."""
    ap.add_argument("--engine", choices=engines.ENGINES, default="local",
                    help="local processes (default) or Ray (pip install -e '.[sim,ray]')")
    ap.add_argument("--address", type=A.text, default=None,
                    help="Ray cluster address (default: RAY_ADDRESS, else a local Ray instance)")


def parser() -> argparse.ArgumentParser:
    from . import run, scenarios
    ap = A.Parser(prog="wbcgen sweep", description="run a scenario over seeds in parallel")
    ap.add_argument("scenario", choices=[*scenarios.names(), *SEEDED_TROTS])
    ap.add_argument("--seeds", type=A.positive_int(MAX_SEEDS), required=True,
                    help=f"number of seeds N (seeds FIRST .. FIRST+N-1; 1 .. {MAX_SEEDS})")
    ap.add_argument("--first", type=A.nonneg_int(), default=0, help="first seed (default 0)")
    ap.add_argument("--jobs", type=A.int_in(1, 256), default=None, help="parallel processes (default: os.cpu_count())")
    add_engine_options(ap)
    ap.add_argument("--controller", choices=run.CONTROLLERS, default=None, help="default: the scenario's")
    ap.add_argument("--seconds", type=A.positive_float(A.MAX_SIM_SECONDS), default=None,
                    help="default: the scenario's duration")
    ap.add_argument("--out", type=A.out_dir(OUTPUTS, "wbcgen sweep"), default=None,
                    help="default: out/sweep/SCENARIO (per seed: seed_<s>/); replaced as a whole at the end")
    return ap


def checked_seeds_and_out(a: argparse.Namespace, n: int, command: str, outputs: tuple[str, ...]) -> tuple[list, str]:
    """The seeds a.first .. a.first + n - 1 and the output folder (default out/COMMAND/SCENARIO[_CONTROLLER])
    of `wbcgen sweep` and `wbcgen campaign`, after checking the seed range, --seconds and the folder."""
    from . import run, scenarios
    if a.first + n - 1 > A.SEED_MAX:
        raise WbcgenError(command, "--first", f"seeds {a.first} .. {a.first + n - 1} go past {A.SEED_MAX}")
    if a.scenario not in trots():
        run.check_seconds(a.seconds, scenarios.get(a.scenario), command)
    out = a.out or os.path.join(REPO, "out", command, a.scenario + (f"_{a.controller}" if a.controller else ""))
    try:
        A.check_out_dir(out, outputs, f"wbcgen {command}")
    except argparse.ArgumentTypeError as e:
        raise WbcgenError(command, "--out", str(e)) from None
    return list(range(a.first, a.first + n)), out


@A.reports_errors
def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    seeds, out = checked_seeds_and_out(a, a.seeds, "sweep", OUTPUTS)
    jobs = max(1, min(int(a.jobs or os.cpu_count() or 1), len(seeds)))
    print(f"sweep {a.scenario}: seeds {seeds[0]}..{seeds[-1]}, {jobs} processes, outputs in {out}/")
    try:
        results = sweep(a.scenario, seeds, a.controller, a.seconds, out, jobs, engine=a.engine, address=a.address)
    except engines.EngineUnavailable as e:
        raise WbcgenError("sweep", "--engine", str(e)) from None
    return 0 if all(r["passed"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(A.run_main(main))
