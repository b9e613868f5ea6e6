"""The two comparisons of thesis ch. 3 (§3.5.2), each two closed-loop runs of the handrail course:
`wbcgen sim arm_compare --out DIR` and `wbcgen sim hierarchy --out DIR`.

- ``arm_compare`` (Fig. 3.8, S3-4): the arm_handrail course under P-WQP with the arm weighing more than
  the CoM and the wheels, and under P-HQP, with the same gains (robot.toml profile
  rough_terrain_arm_heavy). The thesis: the CoM forward error is smaller with the hierarchical scheme,
  and its lateral motion fluctuates less: ``com_fwd_rms_ratio_hqp_over_wqp`` < 1 and
  ``com_lat_p2p_ratio_hqp_over_wqp`` < 1.
- ``hierarchy`` (Fig. 3.9, S3-5): the same course under P-HQP with the arm parked ("the manipulator is
  not used"), the wheel gains of (3.5) high (rough_terrain: K_w = 10, D_w = 1) and ten times lower
  (rough_terrain_wheels_low), everything else equal. The thesis: the wheels' error is clearly larger with
  the low gains while the CoM, of higher priority, behaves nearly the same:
  ``wheel_err_rms_ratio_low_over_high`` >= 1.5 and ``com_fwd_rms_rel_diff`` = |RMS_high - RMS_low| /
  RMS_high <= 0.2. The wheel error is the velocity error against the motion generator's reference
  (metrics.wheel_velocity_error, RMS over the run and the four wheels): in the rolling loop the wheel
  impedance acts on it (the position reference (4.15) restarts from the measured angle each tick). The
  integrated error (metrics.wheel_tracking_error) is reported too: it drifts by the same ~0.066 rad per
  metre whatever the gains. The tyres sink 0.7 mm into MuJoCo's soft floor, so they roll on 74.6 mm,
  not the model's 75 mm, and turn 0.5 % more than the generator expects; no wheel gain can undo that
  while the CoM task above them sets the speed (measured on arm_door: 133.99 rad for 10 m, 133.33
  planned).

DIR gets one folder per run (log.npz, metrics.json, PNGs, as `wbcgen sim`), comparison.png and a
metrics.json with both runs' metrics, the ratios and the verdict.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np

from codegen import cli_args as A
from codegen.atomic import atomic_dir

from . import arm_scenarios, metrics
from . import run as run_mod

NAMES = ("arm_compare", "hierarchy")
LABELS = {"arm_compare": ("pwqp", "phqp"), "hierarchy": ("wheel_gains_high", "wheel_gains_low")}
CLAIMS = {   # the thesis' claims, as thresholds
    "arm_compare": {"com_fwd_rms_ratio_hqp_over_wqp": ("<", 1.0), "com_lat_p2p_ratio_hqp_over_wqp": ("<", 1.0)},
    "hierarchy": {"com_fwd_rms_rel_diff": ("<=", 0.2), "wheel_err_rms_ratio_low_over_high": (">=", 1.5)},
}


def runs(name: str) -> list[tuple[str, object, str]]:
    """(label, scenario, controller) of each run of a comparison."""
    if name == "arm_compare":
        out = []
        for label, kind in (("pwqp", "pwqp"), ("phqp", "phqp")):
            scn = arm_scenarios._handrail("arm_handrail", kind, f"Fig. 3.8: the Fig. 3.6 course under {kind}")
            scn.profile = "rough_terrain_arm_heavy"
            out.append((label, scn, kind))
        return out
    if name == "hierarchy":
        out = []
        for label, profile in (("wheel_gains_high", "rough_terrain"), ("wheel_gains_low", "rough_terrain_wheels_low")):
            scn = arm_scenarios._handrail("arm_parked", "phqp", f"Fig. 3.9: P-HQP, arm parked, {label}", park_only=True)
            scn.profile = profile
            out.append((label, scn, "phqp"))
        return out
    raise KeyError(f"unknown comparison {name!r} (known: {', '.join(NAMES)})")


def _fwd_err(log) -> np.ndarray:
    h = log["heading"][:, 0:2]
    return np.sum((log["com"][:, 0:2] - log["com_ref"][:, 0:2]) * h, axis=1)


def ratios(name: str, logs: dict) -> dict:
    """The compared quantities of the two logged runs."""
    def rms(x):
        return float(np.sqrt(np.mean(np.asarray(x) ** 2)))
    if name == "arm_compare":
        w, h = logs["pwqp"], logs["phqp"]
        lat = {k: float(np.ptp(v["com"][:, 1] - v["com_ref"][:, 1])) for k, v in logs.items()}
        return {"com_fwd_rms_ratio_hqp_over_wqp": rms(_fwd_err(h)) / rms(_fwd_err(w)),
                "com_lat_p2p_ratio_hqp_over_wqp": lat["phqp"] / lat["pwqp"],
                "com_fwd_rms_m": {k: rms(_fwd_err(v)) for k, v in logs.items()}, "com_lat_p2p_m": lat}
    fwd = {k: rms(_fwd_err(v)) for k, v in logs.items()}
    wheel = {k: rms(metrics.wheel_velocity_error(v)) for k, v in logs.items()}
    drift = {k: rms(metrics.wheel_tracking_error(v)) for k, v in logs.items()}
    return {"com_fwd_rms_rel_diff": abs(fwd["wheel_gains_high"] - fwd["wheel_gains_low"]) / fwd["wheel_gains_high"],
            "wheel_err_rms_ratio_low_over_high": wheel["wheel_gains_low"] / wheel["wheel_gains_high"],
            "com_fwd_rms_m": fwd, "wheel_vel_err_rms_rad_s": wheel, "wheel_track_err_rms_rad": drift}


def failed_claims(name: str, r: dict) -> list[str]:
    out = []
    for key, (op, limit) in CLAIMS[name].items():
        val = r[key]
        ok = {"<": val < limit, "<=": val <= limit, ">=": val >= limit}[op]
        if not ok:
            out.append(f"{key} {val:.4g} not {op} {limit:g}")
    return out


def run_comparison(name: str, out_dir: str, seconds: float | None = None, plots: bool = True) -> dict:
    """Both runs of a comparison into out_dir/<label>/, then the ratios, verdict and comparison.png."""
    logs, per_run, failed = {}, {}, []
    for label, scn, kind in runs(name):
        ctrl = run_mod.make_controller(kind, scn.robot, scn.period, scn.generator, scn.profile)
        log = {}
        m = run_mod.run(scn, ctrl, seconds, os.path.join(out_dir, label), plots=plots, log=log)
        logs[label], per_run[label] = log, m
        failed += [f"{label}: {c}" for c in m["failed_checks"]]
        print(f"  {label}: {m['sim_seconds']:.3f} s simulated, " + ("PASSED" if m["passed"] else "FAILED: "
                                                                      + "; ".join(m["failed_checks"])))
    r = ratios(name, logs)
    failed += failed_claims(name, r)
    out = {"comparison": name, **r, "runs": {k: {key: v.get(key) for key in (*metrics.METRIC_KEYS, "passed", "failed_checks",
                                                                              "controller", "ee_contact_fraction", "ee_force_N")}
                                             for k, v in per_run.items()},
           "failed_checks": failed, "passed": not failed}
    if plots:
        from . import arm_plots
        title = {"arm_compare": "Fig. 3.8: P-WQP (arm weight 10) against P-HQP, same gains",
                 "hierarchy": "Fig. 3.9: P-HQP, wheel gains high and x0.1"}[name]
        arm_plots.comparison(logs, os.path.join(out_dir, "comparison.png"), title, wheel=name == "hierarchy")
    with open(os.path.join(out_dir, "metrics.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    return out


def parser(name: str) -> argparse.ArgumentParser:
    ap = A.Parser(prog=f"wbcgen sim {name}", description=__doc__.split("\n\n")[0].replace("\n", " "))
    owned = (*LABELS[name], "comparison.png", "metrics.json")
    ap.add_argument("--out", required=True, type=A.out_dir(owned, f"wbcgen sim {name}"),
                    help="output folder (one folder per run, comparison.png, metrics.json), replaced at the end")
    ap.add_argument("--seconds", type=A.positive_float(A.MAX_SIM_SECONDS), default=None,
                    help="default: the course's full length")
    ap.add_argument("--no-plots", action="store_true")
    return ap


@A.reports_errors
def main(name: str, argv: list[str]) -> int:
    """Exit 0 when both runs pass and the thesis' claims hold, 1 otherwise, 2 on bad input."""
    a = parser(name).parse_args(argv)
    run_mod.check_seconds(a.seconds, runs(name)[0][1])
    with atomic_dir(a.out) as tmp:
        print(f"{name}: two runs of the handrail course (towr_isir_arm)")
        out = run_comparison(name, tmp, a.seconds, plots=not a.no_plots)
        for key in CLAIMS[name]:
            print(f"  {key:36s} {out[key]:.4g}")
        print("PASSED" if out["passed"] else "FAILED: " + "; ".join(out["failed_checks"]))
    print(f"outputs: {os.path.abspath(a.out)}/")
    return 0 if out["passed"] else 1
