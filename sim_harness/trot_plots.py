"""Plots of a closed-loop trotting run (thesis Figs. 5.11–5.23) from its log (sim_harness/trot_metrics.py
describes the log), as PNGs with matplotlib's Agg backend:

  NAME_path.png         (a) top view: the base xy path against the reference, start and plan end marked
  NAME_position.png     (a) base and CoM x, y, z against time, actual and desired; p_Gb_z and its reference
  NAME_loops.png        (b) sagittal loops (x–z, base frame) of each leg's CoM p~_i and of each foot
  NAME_step_periods.png (c) the duration of each step against T_sw
  NAME_attitude.png     (d) roll, pitch, yaw and the yaw reference; controller failures and the fall marked
  NAME_torques.png      (e) the joint torques, one panel per group of three columns (per leg with 12)
  NAME_gait.png         (f) the gait diagram (Fig. 5.18): stance in s_control and in s_contact per leg
  NAME_errors.png       (g) Figs. 5.24, 5.26: base translation errors (x, y, z) and angular errors (roll, pitch,
                        yaw - yaw reference), the push windows and the terrain features shaded; p_Gb_z
                        against its reference with the late landings ((5.52): a step longer than T_sw) shaded
"""
from __future__ import annotations

import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import trot_metrics as TM  # noqa: E402

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
DES, ACT = dict(color="k", ls="--", lw=1.1), dict(lw=1.0)


def _trot(log) -> np.ndarray:
    t = np.asarray(log["t"], float)
    sel = t >= float(TM._get(log, "T_b", t[0] if t.size else 0.0))
    return sel if np.any(sel) else np.ones(t.size, bool)


def windows(log) -> list[tuple[str, float, float]]:
    """(label, t_start, t_end): each push (log ``pushes``) and each terrain feature of log ``features`` (the
    ticks where the base reference is within 0.6 m plus the feature's half length of it)."""
    out = []
    for t0, dur, *_ in np.asarray(TM._get(log, "pushes", np.zeros((0, 5))), float).reshape(-1, 5):
        out.append(("push", float(t0), float(t0 + dur)))
    feats = TM._get(log, "features")
    if feats is None:
        return out
    t, ref = np.asarray(log["t"], float), np.asarray(log["base_ref"], float)[:, 0:2]
    for f in json.loads(str(feats)):
        if "x_start" in f:
            near = (ref[:, 0] > f["x_start"] - 0.6) & (ref[:, 0] < f["x_end"] + 0.6)
        else:
            near = np.linalg.norm(ref - np.asarray(f["centre"]), axis=1) < 0.6 + 0.5 * f["length_m"]
        if np.any(near):
            out.append((f["name"], float(t[near][0]), float(t[near][-1])))
    return out


def _shade(ax, log, spans=None):
    for k, (label, a, b) in enumerate(windows(log) if spans is None else spans):
        ax.axvspan(a, b, color="tab:red" if label == "push" else "tab:olive", alpha=0.12, lw=0)


def late_landings(log) -> list[tuple[float, float]]:
    """(t_start, t_end) of the part of each step beyond T_sw: (5.52) keeps p_Gb_z descending there."""
    sw = TM.step_switch_times(log)
    T_sw = float(TM._get(log, "T_sw", np.nan))
    return [(a + T_sw, b) for a, b in zip(sw[:-1], sw[1:]) if b - a > T_sw]


def panel_errors(fig, log):
    t = np.asarray(log["t"], float)
    q, ref = np.asarray(log["q"], float), np.asarray(log["base_ref"], float)
    ang = TM.rpy(q[:, 3:7]) if t.size else np.zeros((0, 3))
    axes = fig.subplots(3, 1, sharex=True)
    for k, lab in enumerate("xyz"):
        axes[0].plot(t, q[:, k] - ref[:, k], label=f"{lab} - {lab}_d", **ACT)
    axes[0].set_ylabel("base error [m]")
    err = np.c_[ang[:, 0], ang[:, 1], TM.wrap(ang[:, 2] - np.asarray(log["yaw_ref"], float))]
    for k, lab in enumerate(("roll", "pitch", "yaw - yaw_d")):
        axes[1].plot(t, err[:, k], label=lab, **ACT)
    axes[1].set_ylabel("angular error [rad]")
    axes[2].plot(t, np.asarray(log["p_Gb_z_ref"], float), label="p_Gb_z desired", **DES)
    axes[2].plot(t, np.asarray(log["p_Gb_z"], float), color="tab:purple", label="p_Gb_z", **ACT)
    axes[2].set_ylabel("CoM above base [m]")
    axes[2].set_xlabel("t [s]")
    for ax in axes[0:2]:
        _shade(ax, log)
    _shade(axes[2], log, [("late", a, b) for a, b in late_landings(log)])
    axes[0].set_title("(g) tracking errors (shaded: pushes red, terrain features olive; p_Gb_z: late landings)",
                      fontsize=9)
    for ax in axes:
        ax.legend(fontsize=6, loc="upper left", ncol=3)
        ax.grid(alpha=0.3)


def panel_path(fig, log):
    ax = fig.add_subplot(1, 1, 1)
    q, ref = np.asarray(log["q"], float), np.asarray(log["base_ref"], float)
    t = np.asarray(log["t"], float)
    end = np.asarray(TM._get(log, "base_ref_end"), float)
    ax.plot(ref[:, 0], ref[:, 1], label="reference", **DES)
    ax.plot(q[:, 0], q[:, 1], color="tab:blue", label="base", **ACT)
    for k, (label, a, b) in enumerate(w for w in windows(log) if w[0] == "push"):
        sel = (t >= a) & (t <= b)
        ax.plot(q[sel, 0], q[sel, 1], color="tab:red", lw=2.0, label="pushed" if k == 0 else None)
    feats = TM._get(log, "features")
    for k, f in enumerate(json.loads(str(feats)) if feats is not None else []):
        if "centre" in f:
            ax.plot(*f["centre"], "s", color="tab:olive", ms=4, label="bump" if k <= 1 else None)
    ax.plot(q[0, 0], q[0, 1], "o", color="tab:blue", ms=5, label="start")
    ax.plot(end[0], end[1], "x", color="k", ms=8, mew=2, label="plan end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) base path, top view", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)


def panel_position(fig, log):
    t = np.asarray(log["t"], float)
    q, ref = np.asarray(log["q"], float), np.asarray(log["base_ref"], float)
    com, com_ref = np.asarray(log["com"], float), np.asarray(log["com_ref"], float)
    axes = fig.subplots(4, 1, sharex=True)
    for k, lab in enumerate("xyz"):
        ax = axes[k]
        ax.plot(t, ref[:, k], label=f"base {lab} desired", **DES)
        ax.plot(t, q[:, k], color="tab:blue", label=f"base {lab}", **ACT)
        ax.plot(t, com_ref[:, k], color="tab:gray", ls=":", lw=1.1, label=f"CoM {lab} desired")
        ax.plot(t, com[:, k], color="tab:orange", label=f"CoM {lab}", **ACT)
        ax.set_ylabel(f"{lab} [m]")
        ax.legend(fontsize=6, loc="upper left", ncol=4)
        ax.grid(alpha=0.3)
    axes[0].set_title("(a) base and CoM position", fontsize=9)
    ax = axes[3]
    ax.plot(t, np.asarray(log["p_Gb_z_ref"], float), label="p_Gb_z desired", **DES)
    ax.plot(t, np.asarray(log["p_Gb_z"], float), color="tab:purple", label="p_Gb_z", **ACT)
    ax.set_ylabel("CoM above base [m]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=6, loc="upper left", ncol=2)
    ax.grid(alpha=0.3)


def panel_loops(fig, log):
    sel = _trot(log)
    axes = fig.subplots(1, 2)
    for ax, key, title in ((axes[0], "leg_p", "leg CoM p~_i"), (axes[1], "foot_b", "foot")):
        p = np.asarray(log[key], float)[sel]
        for i, leg in enumerate(TM.LEGS):
            ax.plot(p[:, i, 0], p[:, i, 2], color=LEG_COLORS[i], lw=0.8, label=leg)
        ax.set_xlabel("x_b [m]")
        ax.set_ylabel("z_b [m]")
        ax.set_title(f"(b) {title} loops, sagittal plane (base frame)", fontsize=9)
        ax.legend(fontsize=7, ncol=4, loc="best")
        ax.grid(alpha=0.3)


def panel_step_periods(fig, log):
    ax = fig.add_subplot(1, 1, 1)
    periods = np.diff(TM.step_switch_times(log))
    T_sw = TM._get(log, "T_sw")
    if periods.size:
        ax.plot(np.arange(1, periods.size + 1), periods, "o-", color="tab:blue", ms=3, lw=0.8, label="step period")
    else:
        ax.text(0.5, 0.5, "no completed step", ha="center", va="center", transform=ax.transAxes)
    if T_sw is not None:
        ax.axhline(float(T_sw), label="T_sw", **DES)
    ax.set_xlabel("step i")
    ax.set_ylabel("duration [s]")
    ax.set_title("(c) step periods", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)


def panel_attitude(fig, log):
    t = np.asarray(log["t"], float)
    ang = TM.rpy(np.asarray(log["q"], float)[:, 3:7])
    yaw_ref = np.asarray(log["yaw_ref"], float)
    yaw = yaw_ref + TM.wrap(ang[:, 2] - yaw_ref)   # on the reference's branch: a turn past ±π does not jump
    axes = fig.subplots(2, 1, sharex=True)
    axes[0].plot(t, ang[:, 0], color="tab:blue", label="roll", **ACT)
    axes[0].plot(t, ang[:, 1], color="tab:orange", label="pitch", **ACT)
    axes[0].set_ylabel("angle [rad]")
    axes[0].set_title("(d) base roll, pitch, yaw", fontsize=9)
    axes[1].plot(t, yaw_ref, label="yaw desired", **DES)
    axes[1].plot(t, yaw, color="tab:green", label="yaw", **ACT)
    axes[1].set_ylabel("yaw [rad]")
    axes[1].set_xlabel("t [s]")
    fails = np.nonzero(np.asarray(log["status"]) != 0)[0]
    fell_t = TM._get(log, "fell_time")
    for ax in axes:
        for j, k in enumerate(fails):
            ax.axvline(t[k], color="tab:red", lw=0.6, alpha=0.6, label="controller failure" if j == 0 else None)
        if fell_t is not None:
            ax.axvline(float(fell_t), color="k", lw=1.2, label="fall")
        ax.legend(fontsize=7, loc="upper left", ncol=4)
        ax.grid(alpha=0.3)


def panel_torques(fig, log):
    t = np.asarray(log["t"], float)
    tau = np.asarray(log["tau"], float)
    groups = [list(range(k, min(k + 3, tau.shape[1]))) for k in range(0, tau.shape[1], 3)]
    per_leg = tau.shape[1] == 3 * len(TM.LEGS)
    axes = np.atleast_1d(fig.subplots(len(groups), 1, sharex=True))
    for g, (ax, cols) in enumerate(zip(axes, groups)):
        for c in cols:
            ax.plot(t, tau[:, c], lw=0.8, label=f"tau[{c}]")
        ax.set_ylabel((f"{TM.LEGS[g]} " if per_leg else "") + "[N m]")
        ax.legend(fontsize=6, loc="upper right", ncol=3)
        ax.grid(alpha=0.3)
    axes[0].set_title("(e) joint torques", fontsize=9)
    axes[-1].set_xlabel("t [s]")


def panel_gait(fig, log):
    ax = fig.add_subplot(1, 1, 1)
    t = np.asarray(log["t"], float)
    dt = float(TM._get(log, "period"))
    sc, sm = np.asarray(log["s_control"]).astype(int), np.asarray(log["s_contact"]).astype(int)
    for i, leg in enumerate(TM.LEGS):
        for s, y, h, color, lab in ((sc, i - 0.2, 0.3, LEG_COLORS[i], "s_control"),
                                    (sm, i + 0.15, 0.15, "0.3", "s_contact")):
            spans = [(t[a], t[b - 1] + dt - t[a]) for a, b in TM.runs(s[:, i] == 1)]
            ax.broken_barh(spans, (y, h), color=color, label=lab if i == 0 else None)
    ax.set_yticks(range(len(TM.LEGS)), list(TM.LEGS))
    ax.set_ylim(len(TM.LEGS) - 0.5, -0.5)
    ax.set_xlabel("t [s]")
    ax.set_title("(f) gait diagram: stance in s_control (thick) and s_contact (thin)", fontsize=9)
    ax.legend(fontsize=6, loc="upper right", ncol=2)
    ax.grid(alpha=0.3, axis="x")


PANELS = [
    ("path", panel_path, (6, 5)),
    ("position", panel_position, (9, 8)),
    ("loops", panel_loops, (10, 4.2)),
    ("step_periods", panel_step_periods, (7, 3.2)),
    ("attitude", panel_attitude, (9, 5)),
    ("torques", panel_torques, (9, 8)),
    ("gait", panel_gait, (10, 3.2)),
    ("errors", panel_errors, (9, 7)),
]


def plot(log, out_dir: str, name: str) -> list[str]:
    """Write one PNG per panel (PANELS) as out_dir/NAME_panel.png; returns their paths."""
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for panel, fn, size in PANELS:
        fig = plt.figure(figsize=size)
        try:
            fn(fig, log)
            fig.tight_layout()
            p = os.path.join(out_dir, f"{name}_{panel}.png" if name else f"{panel}.png")
            fig.savefig(p, dpi=100)
        finally:
            plt.close(fig)
        paths.append(p)
    return paths
