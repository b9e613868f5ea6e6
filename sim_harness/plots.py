"""Plots of a logged run in the style of thesis Fig. 4.5 (PNG, matplotlib Agg).

Fig. 4.5 panels: (a) CoM forward position desired/actual and its error, (b) lateral error and the
height desired/actual/error, (c) front-left wheel angle desired/actual and error, (d) front-left leg
joint torques; plus (e) the contact normal forces. As in the thesis, errors use the left axis and
positions the right axis. One PNG per panel and an overview with all of them.

Ch. 4 (rough terrain) panels, drawn only when the log has their keys:
  * Fig. 4.9(b) / 4.11(b): the CoM position relative to the base along z_b, desired and actual
    (`com_rel_z_ref`, `com_rel_z`), and the CoM height in the inertial frame (right axis);
  * Fig. 4.5(b) as positions: the CoM lateral position and height, desired/actual, and the ground
    height under the CoM (`ground_z`);
  * the course profile: CoM height and ground height against the forward position.
When the log has `features` (a list of {name, x_start, x_end}, or its JSON text), every time panel
shades the interval during which the actual CoM x lies over each terrain feature.
"""
from __future__ import annotations

import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ERR_COLOR, DES_COLOR, ACT_COLOR = "tab:red", "k", "tab:blue"


def _twin(ax, t, err, des, act, err_label, pos_label, title):
    ax.plot(t, err, color=ERR_COLOR, lw=1.0, label="error")
    ax.set_ylabel(err_label, color=ERR_COLOR)
    ax.tick_params(axis="y", colors=ERR_COLOR)
    ax2 = ax.twinx()
    ax2.plot(t, des, color=DES_COLOR, ls="--", lw=1.2, label="desired")
    ax2.plot(t, act, color=ACT_COLOR, lw=1.0, label="actual")
    ax2.set_ylabel(pos_label)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def panel_com_forward(ax, log):
    t = log["t"]
    _twin(ax, t, log["com"][:, 0] - log["com_ref"][:, 0], log["com_ref"][:, 0], log["com"][:, 0],
          "error [m]", "x_G [m]", "(a) CoM forward position")


def panel_com_lateral_height(ax, log):
    t = log["t"]
    ax.plot(t, log["com"][:, 1] - log["com_ref"][:, 1], color="tab:green", lw=1.0, label="lateral error")
    ax.plot(t, log["com"][:, 2] - log["com_ref"][:, 2], color=ERR_COLOR, lw=1.0, label="height error")
    ax.set_ylabel("error [m]")
    ax2 = ax.twinx()
    ax2.plot(t, log["com_ref"][:, 2], color=DES_COLOR, ls="--", lw=1.2, label="height desired")
    ax2.plot(t, log["com"][:, 2], color=ACT_COLOR, lw=1.0, label="height actual")
    ax2.set_ylabel("z_G [m]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=7)
    ax.set_title("(b) CoM lateral error and height", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def panel_wheel(ax, log):
    names = list(log["contact_names"])
    if log["wheel"].shape[1] == 0:
        ax.text(0.5, 0.5, "no wheel contacts", ha="center", va="center", transform=ax.transAxes)
        ax.set_title("(c) wheel angle", fontsize=9)
        return
    t = log["t"]
    _twin(ax, t, log["wheel"][:, 0] - log["wheel_ref"][:, 0], log["wheel_ref"][:, 0], log["wheel"][:, 0],
          "error [rad]", "angle [rad]", f"(c) {names[0]} wheel angle")


def panel_torques(ax, log):
    names = [str(n) for n in log["tau_joints"]]
    prefix = str(log["contact_names"][0]) + "_" if len(log["contact_names"]) else ""
    idx = [i for i, n in enumerate(names) if n.startswith(prefix)] or list(range(len(names)))
    for i in idx:
        ax.plot(log["t"], log["tau"][:, i], lw=1.0, label=names[i])
    ax.set_ylabel("torque [N m]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"(d) {prefix.rstrip('_') or 'all'} leg joint torques", fontsize=9)
    ax.grid(alpha=0.3)


def panel_normal_forces(ax, log):
    for i, n in enumerate(log["contact_names"]):
        ax.plot(log["t"], log["fn"][:, i], lw=1.0, label=str(n))
    ax.set_ylabel("normal force [N]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title("(e) contact normal forces", fontsize=9)
    ax.grid(alpha=0.3)


def _has(log, key) -> bool:
    try:
        a = np.asarray(log[key], dtype=float)
    except (KeyError, ValueError, TypeError):
        return False
    return a.size > 0 and bool(np.any(np.isfinite(a)))


def features(log) -> list[dict]:
    """The log's terrain features ([] when absent): a list of dicts or its JSON text (0-d array)."""
    try:
        f = log["features"]
    except (KeyError, ValueError):
        return []
    if isinstance(f, np.ndarray):
        f = f.item() if f.shape == () else list(f)
    if isinstance(f, bytes):
        f = f.decode()
    if isinstance(f, str):
        try:
            f = json.loads(f) if f.strip() else []
        except json.JSONDecodeError:
            return []
    out = []
    for d in f or []:
        if isinstance(d, dict) and "x_start" in d and "x_end" in d:
            out.append(d)
    return out


def feature_spans(log) -> list[tuple[str, float, float]]:
    """(name, t_start, t_end) while the actual CoM x is over each feature."""
    feats = features(log)
    if not feats or not _has(log, "com") or not _has(log, "t"):
        return []
    t, x = np.asarray(log["t"]), np.asarray(log["com"])[:, 0]
    out = []
    for f in feats:
        idx = np.nonzero((x >= f["x_start"]) & (x <= f["x_end"]))[0]
        if idx.size:
            out.append((str(f.get("name", "")), float(t[idx[0]]), float(t[idx[-1]])))
    return out


def shade_features(ax, log) -> None:
    """Grey spans (with their names) over the time intervals spent over terrain features."""
    spans = feature_spans(log)
    for i, (name, t0, t1) in enumerate(spans):
        ax.axvspan(t0, max(t1, t0 + 1e-3), color="0.5", alpha=0.12 if i % 2 else 0.2, lw=0, zorder=0)
        ax.text(0.5 * (t0 + t1), 0.01, name, transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                fontsize=6, color="0.3", clip_on=True)


def panel_com_rel_height(ax, log):
    """Fig. 4.9(b) / 4.11(b): p~_G[z] desired / actual, and the CoM height in the inertial frame."""
    t = log["t"]
    ax.plot(t, log["com_rel_z_ref"], color=DES_COLOR, ls="--", lw=1.2, label="p~_G[z] desired")
    ax.plot(t, log["com_rel_z"], color=ACT_COLOR, lw=1.0, label="p~_G[z] actual")
    ax.set_ylabel("CoM rel. to base, z_b [m]")
    ax2 = ax.twinx()
    ax2.plot(t, np.asarray(log["com"])[:, 2], color="tab:orange", lw=1.0, label="CoM height (inertial)")
    if _has(log, "ground_z"):
        ax2.plot(t, log["ground_z"], color="tab:brown", lw=0.8, ls=":", label="ground under CoM")
    ax2.set_ylabel("z [m]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=7)
    ax.set_title("(g) CoM relative height p~_G[z] and inertial CoM height", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def panel_com_lateral_position(ax, log):
    """Fig. 4.5(b) as positions: CoM lateral position and height, desired / actual."""
    t = log["t"]
    com, ref = np.asarray(log["com"]), np.asarray(log["com_ref"])
    ax.plot(t, ref[:, 1], color="tab:green", ls="--", lw=1.2, label="y_G desired")
    ax.plot(t, com[:, 1], color="tab:green", lw=1.0, label="y_G actual")
    ax.set_ylabel("lateral y_G [m]", color="tab:green")
    ax2 = ax.twinx()
    ax2.plot(t, ref[:, 2], color=DES_COLOR, ls="--", lw=1.2, label="z_G desired")
    ax2.plot(t, com[:, 2], color=ACT_COLOR, lw=1.0, label="z_G actual")
    if _has(log, "ground_z"):
        ax2.plot(t, log["ground_z"], color="tab:brown", lw=0.8, ls=":", label="ground under CoM")
    ax2.set_ylabel("height [m]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=7)
    ax.set_title("(h) CoM lateral position and height", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def panel_profile(ax, log):
    """The course as driven: CoM height and ground height against the CoM forward position."""
    com = np.asarray(log["com"])
    ax.plot(com[:, 0], com[:, 2], color=ACT_COLOR, lw=1.0, label="CoM height")
    ax.plot(com[:, 0], log["ground_z"], color="tab:brown", lw=1.0, label="ground under CoM")
    for i, f in enumerate(features(log)):
        ax.axvspan(f["x_start"], f["x_end"], color="0.5", alpha=0.12 if i % 2 else 0.2, lw=0, zorder=0)
        ax.text(0.5 * (f["x_start"] + f["x_end"]), 0.01, str(f.get("name", "")), transform=ax.get_xaxis_transform(),
                ha="center", va="bottom", fontsize=6, color="0.3", clip_on=True)
    ax.set_xlabel("x_G [m]")
    ax.set_ylabel("z [m]")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("(i) course profile", fontsize=9)
    ax.grid(alpha=0.3)


PANELS = [
    ("com_forward.png", panel_com_forward),
    ("com_lateral_height.png", panel_com_lateral_height),
    ("wheel_angle.png", panel_wheel),
    ("leg_torques.png", panel_torques),
    ("normal_forces.png", panel_normal_forces),
]

# (file, panel, keys it needs, is a time panel): drawn only when the log has every key
OPTIONAL_PANELS = [
    ("com_rel_height.png", panel_com_rel_height, ("com_rel_z", "com_rel_z_ref", "com", "t"), True),
    ("com_lateral_position.png", panel_com_lateral_position, ("com", "com_ref", "t"), True),
    ("course_profile.png", panel_profile, ("com", "ground_z"), False),
]


def _panels(log) -> list[tuple[str, object, bool]]:
    out = [(f, fn, True) for f, fn in PANELS]
    terrain_run = bool(features(log)) or (_has(log, "ground_z") and np.any(np.asarray(log["ground_z"]) != 0))
    for fname, fn, keys, timed in OPTIONAL_PANELS:
        if fname == "com_lateral_position.png" and not (terrain_run or _has(log, "com_rel_z_ref")):
            continue   # ch. 3 runs: keep the Fig. 4.5 set
        if fname == "course_profile.png" and not terrain_run:
            continue
        if all(_has(log, k) for k in keys):
            out.append((fname, fn, timed))
    return out


def make_all(log: dict, out_dir: str, title: str = "") -> list[str]:
    """Write one PNG per panel and overview.png into out_dir; returns the paths."""
    paths = []
    panels = _panels(log)
    for fname, fn, timed in panels:
        fig, ax = plt.subplots(figsize=(7, 3.2))
        fn(ax, log)
        if timed:
            shade_features(ax, log)
        fig.tight_layout()
        p = os.path.join(out_dir, fname)
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    rows = (len(panels) + 2) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(13, 3.33 * rows))
    for (_, fn, timed), ax in zip(panels, axes.flat):
        fn(ax, log)
        if timed:
            shade_features(ax, log)
    for ax in axes.flat[len(panels) + 1:]:
        ax.axis("off")
    ax = axes.flat[len(panels)]
    ax.plot(log["t"], log["tick_us"], lw=0.8, color="tab:purple", label="controller tick")
    fails = np.nonzero(log["qp_fail"])[0]
    if fails.size:
        ax.plot(log["t"][fails], log["tick_us"][fails], "rx", ms=4, label="QP failure")
    ax.set_ylabel("tick [us]")
    ax.set_xlabel("t [s]")
    ax.set_title("(f) controller tick time", fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    p = os.path.join(out_dir, "overview.png")
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)
    return paths
