"""Metrics of a closed-loop trotting run of the quadruped (thesis ch. 5: `quad_trot`, `quad_lateral`,
`quad_turn`) from its log, and their pass thresholds.

The log is a dict (or a loaded .npz) of arrays, one row per control tick, contacts in the order fl, fr,
hl, hr: t (N), period, q (N×nq: base position, quaternion (x, y, z, w), joints), base_ref (N×3),
yaw_ref (N), base_ref_end (3), yaw_ref_end, s_control (N×4: 1 stance, 0 swing, Algorithm 2),
s_contact (N×4: 1 touching), step (N: the gait's step index), foot (N×4×3, world), ground_z (N×4),
status (N: 0 ok), tick_us (N), wall_s, fell, fell_time, T_sw, T_b.

Definitions (`metrics`):
  fell, fell_time_s          from the log.
  qp_failures                ticks with status != 0.
  steps                      step intervals closed by a switch: the switch times are the ticks where
                             `step` increases, plus T_b as the start of step 1 when the index is already
                             1 before T_b (no 0 -> 1 switch); a final step that ends without an index
                             increase is not counted.
  step_period_s              [median, max] of the durations between consecutive switch times (None: < 2).
  final_base_err_m           |p_b[xy](last tick) - base_ref_end[xy]|.
  final_yaw_err_rad          yaw(last tick) - yaw_ref_end, wrapped to [-π, π] (signed; checked as |·|).
  base_xy_rms_err_m          sqrt(mean_k |p_b[xy] - base_ref[xy]|²) over all ticks.
  yaw_rms_err_rad            sqrt(mean_k wrap(yaw - yaw_ref)²) over all ticks.
  roll_pitch_max_rad         max over the ticks with t >= T_b of max(|roll|, |pitch|).
  diagonal_fraction          among the ticks with at least one swing leg in s_control, the share whose
                             swing set is exactly {fl, hr} or {fr, hl} (None: no swing tick).
  swing_clearance_min_m      per swing phase (a run of s_control = 0 of one leg) lasting >= MIN_SWING_S
                             and ended before the log's last tick: the peak of foot z - ground_z; the
                             minimum over all such phases of all legs (None: no such phase).
  swing_phases               the number of phases that enter swing_clearance_min_m.
  contact_agreement_fraction share of the ticks with t >= T_b where s_contact = s_control for every leg
                             (informative, no threshold: touchdown detection lags the plan).
  push_peak_lateral_m        with pushes (log ``pushes``, rows t_start, duration, force xyz): the largest |lateral
                             deviation| of the base from its reference after the first push starts, lateral
                             = across the path's direction (base_ref_end - base_ref[0], horizontal; the whole
                             horizontal error when the path has no length). None without pushes.
  recovered                  with pushes: the lateral deviation at the last tick is <= RECOVERED_M.
  tick_us_median, realtime_factor (simulated time / wall_s), ticks, sim_seconds, step_period_ref_s (T_sw).
Roll, pitch, yaw are the ZYX Euler angles of the base, R = Rz(yaw) Ry(pitch) Rx(roll) (3.36).
"""
from __future__ import annotations

import numpy as np

LEGS = ("fl", "fr", "hl", "hr")
DIAGONALS = ((0, 3), (1, 2))   # {fl, hr}, {fr, hl}: the trot's swing pairs (Fig. 5.10)
MIN_SWING_S = 0.05             # shorter swing phases (a chattering stance flag) have no clearance to judge

# Pass thresholds of the three trotting scenarios. Upper bounds apply to |value|; LOWER_BOUNDS keys must be
# >= their limit; `fell` must be False. A missing (None) value fails its check.
THRESHOLDS = {
    "fell": False,
    "qp_failures": 0,
    "final_base_err_m": 0.3,
    "final_yaw_err_rad": 0.15,
    "roll_pitch_max_rad": 0.15,
    "diagonal_fraction": 0.8,
    "swing_clearance_min_m": 0.03,
}
LOWER_BOUNDS = ("diagonal_fraction", "swing_clearance_min_m")
RECOVERED_M = 0.15
BOOLEAN = {"fell", "recovered"}   # must equal their threshold
# Per scenario (issue: thesis Fig. 5.24): the push run is judged on its recovery, not on the trot's tightness.
SCENARIO_THRESHOLDS = {
    "quad_push": {"fell": False, "qp_failures": 0, "final_base_err_m": 0.3, "recovered": True,
                  "roll_pitch_max_rad": 0.25},
    "quad_rough": {"fell": False, "qp_failures": 0, "final_base_err_m": 0.5, "roll_pitch_max_rad": 0.3},
}


def thresholds_of(scenario: str) -> dict:
    return SCENARIO_THRESHOLDS.get(scenario, THRESHOLDS)


def lateral_deviation(log) -> np.ndarray | None:
    """Per tick, the base's deviation from its reference across the path (see the module docstring)."""
    q = np.asarray(log["q"], float)
    ref = np.asarray(log["base_ref"], float)
    if q.shape[0] == 0:
        return None
    err = q[:, 0:2] - ref[:, 0:2]
    path = np.asarray(_get(log, "base_ref_end"), float)[0:2] - ref[0, 0:2]
    if np.linalg.norm(path) < 1e-9:
        return np.linalg.norm(err, axis=1)
    u = path / np.linalg.norm(path)
    return u[0] * err[:, 1] - u[1] * err[:, 0]


def _get(log, key, default=None):
    try:
        v = log[key]
    except (KeyError, ValueError):
        return default
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v.item()
    return default if v is None else v


def _f(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def wrap(a):
    """Angles (any shape) wrapped to [-π, π]."""
    a = np.asarray(a, float)
    return np.arctan2(np.sin(a), np.cos(a))


def rpy(quat_xyzw: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (K×3) of base quaternions (K×4, x y z w, need not be unit): R = Rz Ry Rx (3.36)."""
    qq = np.atleast_2d(np.asarray(quat_xyzw, float))
    qq = qq / np.linalg.norm(qq, axis=1, keepdims=True)
    x, y, z, w = qq.T
    r20 = 2 * (x * z - y * w)
    r21 = 2 * (y * z + x * w)
    r22 = 1 - 2 * (x * x + y * y)
    r10 = 2 * (x * y + z * w)
    r00 = 1 - 2 * (y * y + z * z)
    return np.stack([np.arctan2(r21, r22), np.arcsin(np.clip(-r20, -1.0, 1.0)), np.arctan2(r10, r00)], axis=1)


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) tick ranges where the boolean mask (K) is true."""
    m = np.r_[0, np.asarray(mask, bool).astype(np.int8), 0]
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist()))


def step_switch_times(log) -> np.ndarray:
    """The step switch times (see the module docstring): T_b for step 1 when the index is 1 before it."""
    t = np.asarray(log["t"], float)
    step = np.asarray(log["step"]).astype(int)
    if t.size == 0:
        return np.zeros(0)
    up = np.nonzero(np.diff(step) > 0)[0] + 1
    times = list(t[up])
    T_b = float(_get(log, "T_b", t[0]))
    at_b = np.nonzero(t >= T_b)[0]
    if at_b.size and step[at_b[0]] == 1 and not np.any(step[up] == 1):
        times.insert(0, T_b)   # the index is 1 through the initial stance: step 1 starts at T_b unmarked
    return np.array(sorted(times))


def swing_clearances(log) -> list[tuple[int, float, float]]:
    """(leg, duration [s], peak foot height above ground_z [m]) of every swing phase in s_control that
    lasts >= MIN_SWING_S and ends before the log's last tick."""
    s = np.asarray(log["s_control"]).astype(int)
    foot, gz = np.asarray(log["foot"], float), np.asarray(log["ground_z"], float)
    dt = float(_get(log, "period"))
    K = s.shape[0]
    out = []
    for i in range(s.shape[1]):
        for a, b in runs(s[:, i] == 0):
            dur = (b - a) * dt
            if b >= K or dur < MIN_SWING_S - 1e-9:
                continue
            out.append((i, dur, float(np.max(foot[a:b, i, 2] - gz[a:b, i]))))
    return out


def metrics(log, thresholds: dict = THRESHOLDS) -> dict:
    """The metrics of a trotting run (the module docstring defines each), with passed and failed_checks."""
    t = np.asarray(log["t"], float)
    K = int(t.size)
    dt = float(_get(log, "period"))
    q = np.asarray(log["q"], float)
    T_b = float(_get(log, "T_b", t[0] if K else 0.0))
    status = np.asarray(log["status"])
    sim_seconds = float(t[-1] - t[0] + dt) if K else 0.0
    wall = float(_get(log, "wall_s", 0.0))

    switches = step_switch_times(log)
    periods = np.diff(switches)

    ang = rpy(q[:, 3:7]) if K else np.zeros((0, 3))
    pos_err = q[:, 0:2] - np.asarray(log["base_ref"], float)[:, 0:2]
    yaw_err = wrap(ang[:, 2] - np.asarray(log["yaw_ref"], float))
    end_ref = np.asarray(_get(log, "base_ref_end"), float)
    after = t >= T_b

    s = np.asarray(log["s_control"]).astype(int)
    swing = s == 0
    any_swing = np.any(swing, axis=1)
    diag = np.zeros(K, bool)
    for pair in DIAGONALS:
        want = np.zeros(s.shape[1], bool)
        want[list(pair)] = True
        diag |= np.all(swing == want, axis=1)
    clear = swing_clearances(log)
    contact = np.asarray(log["s_contact"]).astype(int)

    m = {
        "fell": bool(_get(log, "fell", False)),
        "fell_time_s": None if _get(log, "fell_time") is None else float(_get(log, "fell_time")),
        "ticks": K,
        "sim_seconds": sim_seconds,
        "qp_failures": int(np.sum(status != 0)),
        "steps": int(max(len(switches) - 1, 0)),
        "step_period_s": [float(np.median(periods)), float(np.max(periods))] if periods.size else None,
        "step_period_ref_s": _f(_get(log, "T_sw", np.nan)),
        "final_base_err_m": _f(np.linalg.norm(q[-1, 0:2] - end_ref[0:2])) if K else None,
        "final_yaw_err_rad": _f(wrap(ang[-1, 2] - float(_get(log, "yaw_ref_end")))) if K else None,
        "base_xy_rms_err_m": _f(np.sqrt(np.mean(np.sum(pos_err ** 2, axis=1)))) if K else None,
        "yaw_rms_err_rad": _f(np.sqrt(np.mean(yaw_err ** 2))) if K else None,
        "roll_pitch_max_rad": _f(np.max(np.abs(ang[after, 0:2]))) if np.any(after) else None,
        "diagonal_fraction": _f(np.sum(diag & any_swing) / np.sum(any_swing)) if np.any(any_swing) else None,
        "swing_clearance_min_m": _f(min(c for _, _, c in clear)) if clear else None,
        "swing_phases": len(clear),
        "contact_agreement_fraction": (_f(np.mean(np.all(contact[after] == s[after], axis=1)))
                                       if np.any(after) else None),
        **push_metrics(log, t),
        "tick_us_median": _f(np.median(log["tick_us"])) if K else None,
        "realtime_factor": _f(sim_seconds / wall) if wall > 0 else None,
    }
    m["passed"], m["failed_checks"] = check(m, thresholds)
    return m


def push_metrics(log, t) -> dict:
    pushes = np.asarray(_get(log, "pushes", np.zeros((0, 5))), float).reshape(-1, 5)
    dev = lateral_deviation(log) if t.size else None
    if pushes.shape[0] == 0 or dev is None:
        return {"push_peak_lateral_m": None, "recovered": None}
    after = t >= float(np.min(pushes[:, 0]))
    return {"push_peak_lateral_m": _f(np.max(np.abs(dev[after]))) if np.any(after) else 0.0,
            "recovered": bool(abs(dev[-1]) <= RECOVERED_M)}


def check(m: dict, thresholds: dict = THRESHOLDS) -> tuple[bool, list[str]]:
    """(passed, the names of the thresholds the metrics miss)."""
    failed = []
    for key, limit in thresholds.items():
        val = m.get(key)
        if key in BOOLEAN:
            bad = val is None or bool(val) != bool(limit)
        elif val is None:
            bad = True
        elif key in LOWER_BOUNDS:
            bad = not val >= limit
        else:
            bad = not abs(val) <= limit
        if bad:
            failed.append(key)
    return not failed, failed


def summary_lines(m: dict) -> list[str]:
    def fmt(x):
        if isinstance(x, list):
            return "[" + ", ".join(fmt(e) for e in x) + "]"
        if isinstance(x, float):
            return f"{x:.4g}"
        return str(x)
    return [f"  {k:28s} {fmt(m[k])}" for k in m]
