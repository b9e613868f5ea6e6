"""Soak run: `wbcgen soak SCENARIO --minutes M [--controller C] [--out DIR]`.

Loops the scenario for M minutes of simulated time: episode after episode from the stand, the same
controller object (its library, work buffers and warm starts), the same MuJoCo model; the last episode is
cut at the M-minute mark. It reports, per simulated minute, the controller's own tick time (the C tick's,
as the run log's tick_cpu_us: the thread's CPU time, and tick_us: wall time) p50 / p99 / max and the
process's resident memory, and checks:

- no episode fell, no torque was NaN or infinite, no QP failed;
- no upward trend of the tick time: the CPU-time p99 of the last minutes is at most P99_GROWTH (1.2) x
  that of the first minutes (trend_ends: medians over up to three minutes at each end; CPU time, not wall
  time: a busy machine preempts the process, which wall time counts);
- constant memory: every resident-set sample after the first episode within RSS_BAND (5 %) of the first.

Outputs: DIR/soak.json (default out/soak/SCENARIO). Exit code 0 when every check holds, 1 when
one fails, 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from codegen import cli_args as A
from codegen.atomic import atomic_file
from codegen.errors import WbcgenError

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
P99_GROWTH = 1.2
RSS_BAND = 0.05
MAX_MINUTES = 24 * 60


def rss_bytes() -> int:
    """This process's resident set size (/proc/self/statm: pages)."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class MinuteStats:
    """Tick-time statistics per simulated minute, kept as they complete (the soak's own memory stays flat:
    only the ticks of minutes not yet complete are held)."""

    def __init__(self):
        self.minutes: list[dict] = []
        self.open: dict[int, list[np.ndarray]] = {}

    def add(self, t: np.ndarray, tick_us: np.ndarray, cpu_us: np.ndarray) -> None:
        """Ticks at times t (s from the soak's start): their wall and thread-CPU times."""
        minute = np.floor(t / 60.0 + 1e-9).astype(int)
        for k in np.unique(minute):
            sel = minute == k
            self.open.setdefault(int(k), []).append(np.stack([tick_us[sel], cpu_us[sel]]))

    def close(self, before: int | None = None) -> None:
        """Finish the minutes before minute index ``before`` (all with None)."""
        for k in sorted(self.open):
            if before is not None and k >= before:
                break
            wall, cpu = np.concatenate(self.open.pop(k), axis=1)
            self.minutes.append({"minute": k + 1, "ticks": int(wall.size), **_stats(cpu, "cpu_"), **_stats(wall, "wall_")})


def _stats(x: np.ndarray, prefix: str) -> dict:
    return {f"{prefix}p50_us": float(np.percentile(x, 50)), f"{prefix}p99_us": float(np.percentile(x, 99)),
            f"{prefix}max_us": float(x.max())}


def trend_ends(minutes: list[dict]) -> tuple[float | None, float | None]:
    """The CPU-time p99 at the start and at the end of the soak: the median over the first and the last
    k = min(3, n // 2) minutes (one minute each for n = 2 or 3), so that one noisy minute at either end
    does not decide; (None, None) with fewer than two minutes."""
    p99 = [m["cpu_p99_us"] for m in minutes]
    if len(p99) < 2:
        return None, None
    k = max(1, min(3, len(p99) // 2))
    return float(np.median(p99[:k])), float(np.median(p99[-k:]))


def checks(res: dict) -> list[str]:
    """The failed checks of a soak result (empty: it passed)."""
    failed = []
    if res["falls"]:
        failed.append(f"{res['falls']} episode(s) fell (first at episode {res['first_fall_episode']})")
    if res["nonfinite_torques"]:
        failed.append(f"{res['nonfinite_torques']} tick(s) with a NaN or infinite torque")
    if res["qp_failures"]:
        failed.append(f"{res['qp_failures']} tick(s) with a QP failure")
    first, last = trend_ends(res["minutes"])
    if first is not None and last > P99_GROWTH * first:
        failed.append(f"tick CPU time p99 grew from {first:.1f} us (first minutes) to {last:.1f} us (last minutes), "
                      f"more than {P99_GROWTH:g}x")
    rss = [s["rss_bytes"] for s in res["rss"][1:]]
    if rss and (max(rss) > (1 + RSS_BAND) * rss[0] or min(rss) < (1 - RSS_BAND) * rss[0]):
        failed.append(f"resident memory moved from {rss[0] / 2**20:.1f} MiB to {min(rss) / 2**20:.1f}-"
                      f"{max(rss) / 2**20:.1f} MiB, more than {100 * RSS_BAND:g} %")
    return failed


def soak(name: str, minutes: float, controller: str | None = None, echo=print) -> dict:
    """Loop scenario ``name`` for ``minutes`` of simulated time (see the module docstring)."""
    from . import run, scenarios
    from .mujoco_robot import MujocoRobot
    total = 60.0 * minutes
    scn = scenarios.get(name)
    cname = controller or scn.controller
    ctrl = run.make_controller(cname, scn.robot, scn.period, scn.generator, scn.profile)
    robot = MujocoRobot(scn.robot, terrain=scn.terrain)
    stats, rss = MinuteStats(), []
    falls, first_fall, nonfinite, qp_fail, episodes, done = 0, None, 0, 0, 0, 0.0
    wall0 = time.perf_counter()
    while done < total - 1e-9:
        scn = scenarios.get(name)
        length = min(scn.seconds, total - done)
        if int(round(length / scn.period)) < 1:
            break
        log: dict = {}
        m = run.run(scn, ctrl, length, None, plots=False, robot=robot, log=log)
        episodes += 1
        stats.add(done + log["t"], log["tick_us"], log["tick_cpu_us"])
        nonfinite += int(np.sum(~np.all(np.isfinite(log["tau_cmd"]), axis=1)))
        qp_fail += int(np.sum(log["qp_fail"]))
        if m["fell"]:
            falls += 1
            first_fall = first_fall or episodes
        done += length
        stats.close(before=int(np.floor(done / 60.0 + 1e-9)))
        rss.append({"episode": episodes, "sim_s": done, "rss_bytes": rss_bytes()})
        echo(f"episode {episodes}: {done:7.1f} / {total:.0f} s simulated, "
             + ("FELL" if m["fell"] else ("passed" if m["passed"] else "failed " + "; ".join(m["failed_checks"])))
             + f", rss {rss[-1]['rss_bytes'] / 2**20:.1f} MiB")
    stats.close()
    res = {"scenario": name, "controller": cname, "minutes_requested": minutes, "sim_seconds": done,
           "wall_seconds": time.perf_counter() - wall0, "episodes": episodes, "falls": falls,
           "first_fall_episode": first_fall, "nonfinite_torques": nonfinite, "qp_failures": qp_fail,
           "minutes": stats.minutes, "rss": rss}
    res["failed_checks"] = checks(res)
    res["passed"] = not res["failed_checks"]
    return res


def report(res: dict) -> list[str]:
    lines = [f"{res['scenario']} / {res['controller']}: {res['episodes']} episodes, {res['sim_seconds']:.0f} s "
             f"simulated in {res['wall_seconds']:.0f} s wall",
             "                  tick CPU time (us)         tick wall time (us)",
             "minute    ticks     p50     p99     max      p50      p99      max"]
    lines += [f"{m['minute']:>6} {m['ticks']:>8} {m['cpu_p50_us']:7.1f} {m['cpu_p99_us']:7.1f} {m['cpu_max_us']:7.1f}"
              f"  {m['wall_p50_us']:7.1f} {m['wall_p99_us']:8.1f} {m['wall_max_us']:8.1f}" for m in res["minutes"]]
    rss = [s["rss_bytes"] / 2**20 for s in res["rss"]]
    lines.append(f"resident memory: {rss[0]:.1f} MiB after episode 1, {min(rss[1:] or rss):.1f}-"
                 f"{max(rss[1:] or rss):.1f} MiB after")
    lines.append("PASSED" if res["passed"] else "FAILED: " + "; ".join(res["failed_checks"]))
    return lines


def parser() -> argparse.ArgumentParser:
    from . import run, scenarios
    ap = A.Parser(prog="wbcgen soak", description="loop a scenario for M minutes of simulated time: no fall, "
                                                  "no NaN, no QP failure, flat tick time and memory")
    ap.add_argument("scenario", choices=scenarios.names())
    ap.add_argument("--minutes", type=A.float_in(0.0, MAX_MINUTES, lo_open=True), required=True,
                    help="simulated minutes")
    ap.add_argument("--controller", choices=run.CONTROLLERS, default=None, help="default: the scenario's")
    ap.add_argument("--out", type=A.out_file, default=None, help="the result file (default out/soak/SCENARIO/soak.json)")
    return ap


@A.reports_errors
def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    out = a.out or os.path.join(REPO, "out", "soak", a.scenario, "soak.json")
    print(f"soak {a.scenario}: {a.minutes:g} simulated minutes, result in {out}")
    res = soak(a.scenario, a.minutes, a.controller)
    for line in report(res):
        print(line)
    try:
        with atomic_file(out) as tmp:
            with open(tmp, "w") as fh:
                json.dump(res, fh, indent=1)
    except OSError as e:
        raise WbcgenError(out, "--out", f"cannot write: {e.strerror or e}") from None
    return 0 if res["passed"] else 1


if __name__ == "__main__":
    sys.exit(A.run_main(main))
