"""Monte-Carlo robustness campaign: `wbcgen campaign SCENARIO --runs N [--first K] [--engine local|ray]
[--address ADDR] [--jobs J] [--out DIR] [--resume] [--controller C] [--seconds T] [range options]`.

Run K (seeds FIRST .. FIRST+N-1) is the scenario with its own seed K (terrain, pushes) on a simulated robot
perturbed as sim_harness/perturb.py draws from K and the ranges; the controller keeps its nominal model.
`wbcgen sim SCENARIO --perturb-seed K` (same range options) reproduces run K exactly.

Outputs in DIR (default out/campaign/SCENARIO):
    runs/run_<K>.json    one per run, written atomically as it finishes (the result: pass, failed checks,
                         perturbation, key metrics); --resume runs only the seeds without one
    config.json          the scenario, controller, seconds and ranges (a resume must use the same)
    campaign.json        the summary: success rate, its 95 % Wilson interval, the target, every result
    runs.csv, table.txt  every run, the worst first (errors, falls, failed checks, then the passes)
    success_vs_perturbation.png   the success rate against each perturbation (quartile bins)
Exit code: 0 when the success rate meets the scenario's target (TARGETS; 90 % for the others), 1 when
not, 2 on bad input, 130 on Ctrl-C (the runs finished so far are kept: --resume goes on from there).
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import glob
import json
import math
import os
import sys
import time

from codegen import cli_args as A
from codegen.atomic import atomic_file
from codegen.errors import WbcgenError

from . import engines, perturb, sweep

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUTPUTS = ("runs", "config.json", "campaign.json", "runs.csv", "table.txt", "success_vs_perturbation.png")
TARGETS = {"towr_roll_flat": 0.99, "towr_artificial": 0.95}   # what a robust controller should reach
DEFAULT_TARGET = 0.90
MAX_RUNS = 100000


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a success rate k/n (95 % by default); (0, 1) when n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def run_file(out: str, seed: int) -> str:
    return os.path.join(out, "runs", f"run_{seed}.json")


def write_json(path: str, obj) -> None:
    with atomic_file(path) as tmp:
        with open(tmp, "w") as fh:
            json.dump(obj, fh, indent=1, default=str)


def load_runs(out: str) -> dict[int, dict]:
    """The finished runs in DIR/runs (a file that does not parse is not a finished run)."""
    runs = {}
    for path in glob.glob(os.path.join(out, "runs", "run_*.json")):
        try:
            with open(path) as fh:
                r = json.load(fh)
            runs[int(r["seed"])] = r
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return runs


def severity(r: dict) -> tuple:
    """Sort key: the worst run first (an error, then a fall (earliest first), then most failed checks)."""
    if r.get("error"):
        return (0, 0.0, 0, r["seed"])
    if r.get("fell"):
        return (1, float(r.get("fell_time_s") or 0.0), 0, r["seed"])
    if not r.get("passed"):
        return (2, 0.0, -len(r.get("failed_checks") or []), r["seed"])
    return (3, 0.0, 0, r["seed"])


def columns(results: list[dict]) -> list[str]:
    metrics = sorted({k for r in results for k in r.get("metrics", {})})
    return ["seed", "passed", "fell", "error", "failed_checks", *perturb.SUMMARY_KEYS, *metrics, "wall_s"]


def row(r: dict, cols: list[str]) -> dict:
    out = {"seed": r["seed"], "passed": bool(r.get("passed")), "fell": r.get("fell"), "error": r.get("error") or "",
           "failed_checks": "; ".join(r.get("failed_checks") or []), "wall_s": round(float(r.get("wall_s", 0)), 2)}
    out.update({k: (r.get("summary") or {}).get(k) for k in perturb.SUMMARY_KEYS})
    for k, v in (r.get("metrics") or {}).items():
        out[k] = json.dumps(v) if isinstance(v, list) else v
    return {c: out.get(c) for c in cols}


def write_table(out: str, results: list[dict]) -> None:
    cols = columns(results)
    ordered = sorted(results, key=severity)
    with atomic_file(os.path.join(out, "runs.csv")) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            for r in ordered:
                w.writerow(row(r, cols))
    short = ["seed", "passed", *perturb.SUMMARY_KEYS]
    lines = ["  ".join(f"{c:>16}" for c in short) + "  failed checks / error"]
    for r in ordered:
        vals = row(r, cols)
        cells = [f"{_cell(vals[c]):>16}" for c in short]
        lines.append("  ".join(cells) + "  " + (vals["error"] or vals["failed_checks"]))
    with atomic_file(os.path.join(out, "table.txt")) as tmp:
        with open(tmp, "w") as fh:
            fh.write("\n".join(lines) + "\n")


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def plot(out: str, results: list[dict], title: str) -> str:
    """Success rate against each perturbation: the runs in quartile bins of its value, bars with counts."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    keys = perturb.SUMMARY_KEYS
    fig, axes = plt.subplots(2, (len(keys) + 1) // 2, figsize=(4 * ((len(keys) + 1) // 2), 6.5))
    for ax, key in zip(axes.flat, keys):
        vals = np.array([float((r.get("summary") or {}).get(key, np.nan)) for r in results])
        ok = np.array([bool(r.get("passed")) for r in results])
        good = np.isfinite(vals)
        edges = np.unique(np.quantile(vals[good], [0, 0.25, 0.5, 0.75, 1.0])) if good.any() else np.array([0.0])
        if edges.size < 2:
            edges = np.array([edges[0] - 0.5, edges[0] + 0.5])
        idx = np.clip(np.searchsorted(edges, vals, side="right") - 1, 0, edges.size - 2)
        for b in range(edges.size - 1):
            sel = good & (idx == b)
            if sel.any():
                rate = ok[sel].mean()
                ax.bar(0.5 * (edges[b] + edges[b + 1]), rate, width=0.9 * (edges[b + 1] - edges[b]),
                       color="tab:green" if rate >= 0.9 else "tab:red", alpha=0.7)
                ax.text(0.5 * (edges[b] + edges[b + 1]), min(rate, 0.95) + 0.02, f"{ok[sel].sum()}/{sel.sum()}",
                        ha="center", fontsize=8)
        ax.set_ylim(0, 1.1)
        ax.set_title(key, fontsize=9)
        ax.set_ylabel("success rate")
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    path = os.path.join(out, "success_vs_perturbation.png")
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
    return path


def summarize(name: str, config: dict, results: list[dict]) -> dict:
    k, n = sum(bool(r.get("passed")) for r in results), len(results)
    lo, hi = wilson(k, n)
    target = TARGETS.get(name, DEFAULT_TARGET)
    return {"scenario": name, "config": config, "passed": k, "runs": n, "success_rate": k / n if n else 0.0,
            "wilson95": [lo, hi], "target": target, "target_met": n > 0 and k / n >= target,
            "results": sorted(results, key=severity)}


def _progress(done: int, total: int, passed: int, t0: float, r: dict) -> str:
    el = time.perf_counter() - t0
    eta = el / done * (total - done) if done else 0.0
    bar = "#" * int(20 * done / total) + "." * (20 - int(20 * done / total))
    return f"[{bar}] {done}/{total} ({passed} passed) eta {int(eta // 60)}:{int(eta % 60):02d} | " + sweep.line(r)


def campaign(name: str, seeds: list[int], ranges: perturb.Ranges, out: str, controller: str | None = None,
             seconds: float | None = None, engine: str = "local", jobs: int | None = None,
             address: str | None = None, resume: bool = False, echo=print) -> dict:
    """Run the seeds not finished in ``out`` (all of them without ``resume``), then write the summary."""
    config = {"scenario": name, "controller": controller, "seconds": seconds, "ranges": dataclasses.asdict(ranges)}
    os.makedirs(os.path.join(out, "runs"), exist_ok=True)
    cfg_path = os.path.join(out, "config.json")
    if resume and os.path.isfile(cfg_path):
        with open(cfg_path) as fh:
            old = json.load(fh)
        if old != json.loads(json.dumps(config)):
            raise WbcgenError("campaign", "--resume", f"{out} holds a campaign of other settings ({cfg_path}); "
                                                      "use the same options or another --out")
    if not resume:
        for f in glob.glob(os.path.join(out, "runs", "run_*.json")):
            os.remove(f)
    write_json(cfg_path, config)
    finished = load_runs(out) if resume else {}
    todo = [s for s in seeds if s not in finished]
    if finished:
        echo(f"resuming: {len(seeds) - len(todo)} of {len(seeds)} runs already in {out}/runs")
    tasks = [(name, s, controller, seconds, None, ranges) for s in todo]
    t0, done, passed = time.perf_counter(), 0, 0
    for r in engines.run_tasks(sweep.run_seed, tasks, engine, jobs, address):
        write_json(run_file(out, r["seed"]), r)
        done += 1
        passed += bool(r.get("passed"))
        echo(_progress(done, len(todo), passed, t0, r))
    runs = load_runs(out)
    results = [runs[s] for s in seeds if s in runs]
    summary = summarize(name, config, results)
    write_json(os.path.join(out, "campaign.json"), summary)
    write_table(out, results)
    plot(out, results, f"{name}: {summary['passed']}/{summary['runs']} passed")
    return summary


def summary_line(s: dict) -> str:
    lo, hi = s["wilson95"]
    return (f"{s['scenario']}: {s['passed']}/{s['runs']} passed = {100 * s['success_rate']:.1f} % "
            f"(95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %), target >= {100 * s['target']:.0f} %: "
            + ("MET" if s["target_met"] else "MISSED"))


def parser() -> argparse.ArgumentParser:
    from . import run, scenarios
    ap = A.Parser(prog="wbcgen campaign", description="Monte-Carlo robustness campaign: perturbed robots, "
                                                      "sensors and actuation over N seeds")
    ap.add_argument("scenario", choices=[*scenarios.names(), *sweep.trots()])
    ap.add_argument("--runs", type=A.positive_int(MAX_RUNS), required=True, help=f"number of runs N (1 .. {MAX_RUNS})")
    ap.add_argument("--first", type=A.nonneg_int(), default=0, help="first run's seed K (default 0)")
    ap.add_argument("--jobs", type=A.int_in(1, 256), default=None,
                    help="local processes / local Ray CPUs (default: os.cpu_count())")
    sweep.add_engine_options(ap)
    ap.add_argument("--out", type=A.out_dir(OUTPUTS, "wbcgen campaign"), default=None,
                    help="default: out/campaign/SCENARIO; one file per run in DIR/runs")
    ap.add_argument("--resume", action="store_true", help="run only the seeds DIR/runs has no result for")
    ap.add_argument("--controller", choices=run.CONTROLLERS, default=None, help="default: the scenario's")
    ap.add_argument("--seconds", type=A.positive_float(A.MAX_SIM_SECONDS), default=None,
                    help="default: the scenario's duration")
    perturb.add_options(ap)
    return ap


@A.reports_errors
def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    seeds, out = sweep.checked_seeds_and_out(a, a.runs, "campaign", OUTPUTS)
    print(f"campaign {a.scenario}: runs {seeds[0]}..{seeds[-1]}, engine {a.engine}, outputs in {out}/")
    try:
        s = campaign(a.scenario, seeds, perturb.ranges_from(a), out, a.controller, a.seconds, a.engine, a.jobs,
                     a.address, a.resume)
    except engines.EngineUnavailable as e:
        raise WbcgenError("campaign", "--engine", str(e)) from None
    print(summary_line(s))
    print(f"outputs: {os.path.abspath(out)}/ (campaign.json, runs.csv, table.txt, success_vs_perturbation.png, runs/)")
    return 0 if s["target_met"] else 1


if __name__ == "__main__":
    sys.exit(A.run_main(main))
