"""Metrics of a logged run (the dict of arrays that run.py saves as log.npz).

On the ch. 4 terrains the CoM height is held relative to the base (p~_G[z], `com_rel_height_rms_err_m`);
their world-frame `com_ref` keeps the start height, so `com_rms_err_m[2]` there is the climb, not an
error — the forward error is `com_fwd_rms_err_m` (overall) and `com_fwd_rms_err_flat_m`.

Log arrays (K ticks): t (K), q (K, nq), v (K, nv), tau (K, na) applied (clipped), tau_cmd (K, na),
com, com_ref (K, 3), wheel, wheel_ref (K, nw), fn (K, nc) normal forces, qp_fail (K) bool,
tick_us (K), rpy (K, 3), contact_z (K, nc), ground_z (K), clipped (K) entries clipped per tick.
"""
from __future__ import annotations

import numpy as np

METRIC_KEYS = [
    "fell", "fell_time_s", "ticks", "sim_seconds", "com_rms_err_m", "com_max_err_m",
    "min_normal_force_N", "qp_failures", "tick_us_median", "tick_us_max", "realtime_factor",
    "torque_clip_fraction", "wheel_contact_fraction", "com_rel_height_rms_err_m", "base_tilt_max_rad",
    "wheel_rms_err_rad", "max_abs_torque_Nm", "com_fwd_rms_err_m", "com_fwd_rms_err_flat_m",
    "base_roll_pitch_max_rad", "wheel_track_rms_err_rad", "wheel_track_final_err_rad", "wheel_vel_rms_err_rad_s",
]

# Pass thresholds of the ch. 3 scenarios (flat ground) and the ch. 4 terrains; a scenario names one.
# the ch. 3 arm scenarios (sim_harness/arm_scenarios.py): compliant contact (no hammering, 150 N, in the
# windows or on the way in), nothing but the tool and the wheels touches the world
_ARM = {"fell": False, "qp_failures": 0, "wheel_contact_fraction": 0.99, "ee_contact_fraction": 0.9,
        "ee_force_N": 150.0, "ee_force_outside_max_N": 150.0, "collision_max_N": 1.0}
THRESHOLDS = {
    "ch3": {"fell": False, "min_normal_force_N": 0.0, "com_rms_err_m": 0.02, "qp_failures": 0},
    "arm_door": {**_ARM, "door_angle_max_rad": 0.5},
    "arm_wall": dict(_ARM),
    "arm_handrail": dict(_ARM),
    "arm_parked": {"fell": False, "qp_failures": 0, "wheel_contact_fraction": 0.99, "collision_max_N": 1.0},
    "ch4": {"fell": False, "wheel_contact_fraction": 0.99, "com_fwd_rms_err_flat_m": 0.03,
            "com_fwd_rms_err_m": 0.08, "com_rel_height_rms_err_m": 0.02, "qp_failures": 0,
            "base_roll_pitch_max_rad": 0.35},
}


AT_LEAST = ("wheel_contact_fraction", "ee_contact_fraction", "door_angle_max_rad")   # limits from below


def failed_checks(m: dict, thresholds: dict) -> list[str]:
    """The thresholds a run misses, one readable string each (empty: passed)."""
    out = []
    for key, limit in thresholds.items():
        val = m.get(key)
        if key == "fell":
            if val:
                out.append(f"fell at {m.get('fell_time_s')} s")
        elif key == "min_normal_force_N":
            if not val or any(x is None or x <= limit for x in val):
                out.append(f"min_normal_force_N {val} not all > {limit}")
        elif key in AT_LEAST:
            vals = val if isinstance(val, list) else [val]
            if not vals or any(x is None or x < limit for x in vals):
                out.append(f"{key} {val} < {limit}")
        else:
            vals = val if isinstance(val, list) else [val]
            if any(x is None or x > limit for x in vals):
                out.append(f"{key} {val} > {limit}")
    return out


def fell_now(q: np.ndarray, rpy: np.ndarray, nominal_base_height: float, ground_z: float = 0.0) -> bool:
    """Fall criterion: base height < 50 % nominal, |roll| or |pitch| > 0.8 rad, or any NaN."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(rpy))):
        return True
    if q[2] - ground_z < 0.5 * nominal_base_height:
        return True
    return bool(abs(rpy[0]) > 0.8 or abs(rpy[1]) > 0.8)


def tilt(q: np.ndarray) -> np.ndarray:
    """Angle between base z and world z for each row of q (K, nq): acos(R_zz)."""
    x, y = q[:, 3], q[:, 4]
    n2 = np.sum(q[:, 3:7] ** 2, axis=1)
    rzz = 1.0 - 2.0 * (x * x + y * y) / n2
    return np.arccos(np.clip(rzz, -1.0, 1.0))


def _f(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


SETTLE_S = 0.1  # min_normal_force_N ignores the first 0.1 s (touch-down from the keyframe)


def wheel_tracking_error(log: dict) -> np.ndarray | None:
    """(K, nw) position error of the wheel joints against the motion generator's wheel velocity
    reference (4.14), integrated: e(t) = sum of q̇_w^d dt - (q_w(t) - q_w(0)). The generator's position
    reference (4.15) restarts from the measured angle every tick, so this is the error the wheel task's
    impedance (3.5) leaves over a run (thesis Fig. 3.7(c), 3.9(b)). None without a generator."""
    ref = log.get("wheel_vel_ref")
    if ref is None or not ref.size or not np.all(np.isfinite(ref)):
        return None
    dt = float(log.get("period", 0.0))
    planned = np.vstack([np.zeros((1, ref.shape[1])), np.cumsum(ref[:-1] * dt, axis=0)])
    return planned - (log["wheel"] - log["wheel"][0])


def wheel_velocity_error(log: dict) -> np.ndarray | None:
    """(K, nw) q̇_w^d - q̇_w: the wheel joints' velocity error against the motion generator's reference
    (4.14), the error the wheel impedance (3.5) acts on in the rolling loop (its position reference (4.15)
    restarts from the measured angle each tick). None without a generator."""
    ref = log.get("wheel_vel_ref")
    if ref is None or not ref.size or not np.all(np.isfinite(ref)) or "wheel_rate" not in log:
        return None
    return ref - log["wheel_rate"]


def compute(log: dict, fell: bool, fell_time: float | None, wall_seconds: float) -> dict:
    K = int(log["t"].size)
    settled = log["t"] >= log["t"][0] + SETTLE_S if K else np.zeros(0, bool)
    if K and not np.any(settled):
        settled[:] = True
    sim_seconds = float(log["t"][-1] - log["t"][0] + log.get("period", 0.0)) if K else 0.0
    err = log["com"] - log["com_ref"]
    fn = log["fn"]
    if "com_rel_z_ref" in log and K and np.all(np.isfinite(log["com_rel_z_ref"])):
        rel, rel_ref = log["com_rel_z"], log["com_rel_z_ref"]          # p~_G[z] (4.18), ch. 4 scenarios
    else:   # CoM height above the contacts against the reference above the ground
        rel = log["com"][:, 2] - np.mean(log["contact_z"], axis=1) if fn.shape[1] else log["com"][:, 2]
        rel_ref = log["com_ref"][:, 2] - log["ground_z"]
    heading = log.get("heading")
    if heading is None or not K:
        fwd = err[:, 0] if K else np.zeros(0)
    else:
        fwd = np.sum(err[:, 0:2] * heading[:, 0:2], axis=1)
    flat = log.get("flat")
    flat = np.ones(K, bool) if flat is None else np.asarray(flat, bool)
    werr = log["wheel"] - log["wheel_ref"]
    wte = wheel_tracking_error(log) if K else None
    wve = wheel_velocity_error(log) if K else None
    n_tau = log["tau"].size
    return {
        "fell": bool(fell),
        "fell_time_s": fell_time,
        "ticks": K,
        "sim_seconds": sim_seconds,
        "com_rms_err_m": [_f(x) for x in np.sqrt(np.mean(err ** 2, axis=0))] if K else [None] * 3,
        "com_max_err_m": _f(np.max(np.linalg.norm(err, axis=1))) if K else None,
        "min_normal_force_N": [_f(x) for x in np.min(fn[settled], axis=0)] if K else [],
        "qp_failures": int(np.sum(log["qp_fail"])),
        "tick_us_median": _f(np.median(log["tick_us"])) if K else None,
        "tick_us_max": _f(np.max(log["tick_us"])) if K else None,
        "realtime_factor": _f(sim_seconds / wall_seconds) if wall_seconds > 0 else None,
        "torque_clip_fraction": float(np.sum(log["clipped"]) / n_tau) if n_tau else 0.0,
        "wheel_contact_fraction": float(np.mean(np.all(fn > 0.0, axis=1))) if K else 0.0,
        "com_rel_height_rms_err_m": _f(np.sqrt(np.mean((rel - rel_ref) ** 2))) if K else None,
        "base_tilt_max_rad": _f(np.max(tilt(log["q"]))) if K else None,
        "wheel_rms_err_rad": [_f(x) for x in np.sqrt(np.mean(werr ** 2, axis=0))] if K else [],
        "max_abs_torque_Nm": _f(np.max(np.abs(log["tau"]))) if n_tau else None,
        "com_fwd_rms_err_m": _f(np.sqrt(np.mean(fwd ** 2))) if K else None,
        "com_fwd_rms_err_flat_m": _f(np.sqrt(np.mean(fwd[flat] ** 2))) if K and np.any(flat) else None,
        "base_roll_pitch_max_rad": _f(np.max(np.abs(log["rpy"][:, 0:2]))) if K else None,
        "wheel_track_rms_err_rad": None if wte is None else [_f(x) for x in np.sqrt(np.mean(wte ** 2, axis=0))],
        "wheel_track_final_err_rad": None if wte is None else [_f(x) for x in np.abs(wte[-1])],
        "wheel_vel_rms_err_rad_s": None if wve is None else [_f(x) for x in np.sqrt(np.mean(wve ** 2, axis=0))],
    }


def summary_lines(m: dict) -> list[str]:
    def fmt(x):
        if isinstance(x, list):
            return "[" + ", ".join(fmt(e) for e in x) + "]"
        if isinstance(x, float):
            return f"{x:.4g}"
        return str(x)
    return [f"  {k:28s} {fmt(m[k])}" for k in m]
