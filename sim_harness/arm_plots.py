"""Plots of the ch. 3 arm scenarios, like thesis Fig. 3.5 and 3.7 (PNG, matplotlib Agg).

Fig. 3.5 / 3.7 panels: (a) quadruped-CoM forward position desired / actual and error, (b) CoM height
(above the base along z_b, the altitude task) desired / actual, (c) front-left wheel tracking error
against the motion generator's velocity reference, (d) the end effector's position and orientation
errors in the base frame; plus (e) the tool's normal contact force with the contact windows shaded,
and the door's opening angle when there is a door. Errors on the left axis, positions on the right,
as in the thesis. The comparison runs (Fig. 3.8, 3.9) have their own figure, :func:`comparison`.
"""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import metrics  # noqa: E402
from .plots import ACT_COLOR, DES_COLOR, ERR_COLOR, _twin  # noqa: E402


def _shade(ax, windows) -> None:
    for t0, t1 in windows:
        ax.axvspan(t0, t1, color="tab:orange", alpha=0.15, lw=0)


def _fwd(log) -> tuple[np.ndarray, np.ndarray]:
    h = log["heading"][:, 0:2]
    return np.sum(log["com_ref"][:, 0:2] * h, axis=1), np.sum(log["com"][:, 0:2] * h, axis=1)


def panel_com(ax, log):
    des, act = _fwd(log)
    _twin(ax, log["t"], act - des, des, act, "error [m]", "x_G [m]", "(a) CoM forward position")


def panel_height(ax, log):
    t = log["t"]
    ax.plot(t, log["com_rel_z"] - log["com_rel_z_ref"], color=ERR_COLOR, lw=1.0, label="error")
    ax.set_ylabel("error [m]", color=ERR_COLOR)
    ax2 = ax.twinx()
    ax2.plot(t, log["com"][:, 2], color=ACT_COLOR, lw=1.0, label="CoM height (world)")
    ax2.set_ylabel("z_G [m]")
    ax.set_title("(b) CoM height above the base along z_b: error; CoM height", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def panel_wheel(ax, log):
    e = metrics.wheel_tracking_error(log)
    t = log["t"]
    if e is None:
        ax.set_title("(c) wheel tracking error: no motion generator in the loop", fontsize=9)
        return
    ax.plot(t, e[:, 0], color=ERR_COLOR, lw=1.0, label="FL error")
    ax.set_ylabel("error [rad]", color=ERR_COLOR)
    ax2 = ax.twinx()
    ax2.plot(t, log["wheel"][:, 0], color=ACT_COLOR, lw=1.0, label="FL angle")
    ax2.set_ylabel("q_w [rad]")
    ax.set_title("(c) front-left wheel: error against the generator's reference (4.14), angle", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def panel_ee(ax, log, windows):
    t = log["t"]
    e = log["ee_rel"] - log["ee_rel_ref"]
    for i, (c, n) in enumerate(zip(("tab:red", "tab:green", "tab:blue"), "xyz")):
        ax.plot(t, e[:, i], color=c, lw=1.0, label=f"{n} error")
    ax.set_ylabel("position error [m]")
    ax2 = ax.twinx()
    for i, (c, n) in enumerate(zip(("tab:red", "tab:green", "tab:blue"), ("roll", "pitch", "yaw"))):
        ax2.plot(t, log["ee_rot_err"][:, i], color=c, ls=":", lw=1.0, label=f"{n} error")
    ax2.set_ylabel("orientation error [rad]")
    _shade(ax, windows)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=6, ncol=2)
    ax.set_title("(d) end effector in the base frame: position and orientation errors", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def panel_force(ax, log, windows):
    t = log["t"]
    ax.plot(t, log["ee_fn"][:, 0], color=DES_COLOR, lw=1.0, label="end-effector normal force")
    ax.set_ylabel("force [N]")
    _shade(ax, windows)
    if "door_angle" in log:
        ax2 = ax.twinx()
        ax2.plot(t, log["door_angle"][:, 0], color=ACT_COLOR, lw=1.0, label="door angle")
        ax2.set_ylabel("door angle [rad]", color=ACT_COLOR)
    ax.set_title("(e) contact force on the end effector (contact windows shaded)", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)


def make_all(log: dict, out_dir: str, title: str, windows) -> list[str]:
    """arm_*.png in out_dir, one per panel plus the overview arm_overview.png; returns the paths."""
    panels = [("arm_com_forward", lambda ax: panel_com(ax, log)), ("arm_height", lambda ax: panel_height(ax, log)),
              ("arm_wheel", lambda ax: panel_wheel(ax, log)), ("arm_end_effector", lambda ax: panel_ee(ax, log, windows)),
              ("arm_contact_force", lambda ax: panel_force(ax, log, windows))]
    out = []
    for name, draw in panels:
        fig, ax = plt.subplots(figsize=(7, 3.2))
        draw(ax)
        fig.suptitle(title, fontsize=9)
        fig.tight_layout()
        out.append(os.path.join(out_dir, f"{name}.png"))
        fig.savefig(out[-1], dpi=110)
        plt.close(fig)
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.6 * len(panels)))
    for ax, (_, draw) in zip(axes, panels):
        draw(ax)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out.append(os.path.join(out_dir, "arm_overview.png"))
    fig.savefig(out[-1], dpi=100)
    plt.close(fig)
    return out


def comparison(logs: dict, out_path: str, title: str, wheel: bool) -> str:
    """Fig. 3.8 / 3.9: the CoM forward error of each run, and the CoM lateral error (Fig. 3.8) or the
    front-left wheel tracking error (``wheel``, Fig. 3.9). ``logs``: {label: log}."""
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for label, log in logs.items():
        des, act = _fwd(log)
        axes[0].plot(log["t"], act - des, lw=1.0, label=label)
        if wheel:
            e = metrics.wheel_tracking_error(log)
            axes[1].plot(log["t"], e[:, 0], lw=1.0, label=label)
        else:
            axes[1].plot(log["t"], log["com"][:, 1] - log["com_ref"][:, 1], lw=1.0, label=label)
    axes[0].set_ylabel("CoM forward error [m]")
    axes[1].set_ylabel("FL wheel error [rad]" if wheel else "CoM lateral error [m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path
