"""Plots of a logged run in the style of thesis Fig. 4.5 (PNG, matplotlib Agg).

Fig. 4.5 panels: (a) CoM forward position desired/actual and its error, (b) lateral error and the
height desired/actual/error, (c) front-left wheel angle desired/actual and error, (d) front-left leg
joint torques; plus (e) the contact normal forces. As in the thesis, errors use the left axis and
positions the right axis. One PNG per panel and an overview with all of them.
"""
from __future__ import annotations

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


PANELS = [
    ("com_forward.png", panel_com_forward),
    ("com_lateral_height.png", panel_com_lateral_height),
    ("wheel_angle.png", panel_wheel),
    ("leg_torques.png", panel_torques),
    ("normal_forces.png", panel_normal_forces),
]


def make_all(log: dict, out_dir: str, title: str = "") -> list[str]:
    """Write one PNG per panel and overview.png into out_dir; returns the paths."""
    paths = []
    for fname, fn in PANELS:
        fig, ax = plt.subplots(figsize=(7, 3.2))
        fn(ax, log)
        fig.tight_layout()
        p = os.path.join(out_dir, fname)
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    fig, axes = plt.subplots(3, 2, figsize=(13, 10))
    for (_, fn), ax in zip(PANELS, axes.flat):
        fn(ax, log)
    ax = axes.flat[-1]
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
