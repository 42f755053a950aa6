"""Plots of a trial log: trunk state, joints, torques and contacts over time."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from stepstone.geometry import euler_zyx_from_matrix, matrix_from_quat_wxyz
from stepstone.robot import a1


def plot_run(log: dict[str, np.ndarray], path: str | Path, title: str = "") -> Path:
    """A 5-panel PNG: trunk position, trunk attitude, joint angles, torques, foot contacts."""
    path = Path(path)
    t = log["t_s"]
    fig, axes = plt.subplots(5, 1, figsize=(10, 13), sharex=True)
    p = log["base_p_world"]
    for i, name in enumerate("xyz"):
        axes[0].plot(t, p[:, i], label=f"{name} (m)")
    axes[0].set_ylabel("trunk position (m)")
    rots = matrix_from_quat_wxyz(log["base_quat_wxyz"])
    rpy = np.array([euler_zyx_from_matrix(R) for R in rots]).reshape(-1, 3)
    for i, name in enumerate(("roll", "pitch", "yaw")):
        axes[1].plot(t, np.rad2deg(rpy[:, i]), label=name)
    axes[1].set_ylabel("trunk attitude (deg)")
    q, tau = log["q_joints"], log["torques"]
    for j, name in enumerate(a1.JOINT_NAMES):
        axes[2].plot(t, q[:, j], lw=0.8, label=name)
        axes[3].plot(t, tau[:, j], lw=0.8, label=name)
    axes[2].set_ylabel("joint angle (rad)")
    axes[3].set_ylabel("torque (N m)")
    axes[3].axhline(a1.MOTOR_TORQUE_LIMIT_NM, color="k", ls=":", lw=0.8)
    axes[3].axhline(-a1.MOTOR_TORQUE_LIMIT_NM, color="k", ls=":", lw=0.8)
    contact = log["foot_contact_sensor"]
    for leg in range(a1.N_LEGS):
        axes[4].fill_between(t, leg + 0.1, leg + 0.1 + 0.8 * contact[:, leg], step="post")
    axes[4].set_yticks(np.arange(4) + 0.5, a1.LEG_NAMES)
    axes[4].set_ylabel("foot contact")
    axes[4].set_xlabel("time (s)")
    for ax in axes[:2]:
        ax.legend(loc="upper right", fontsize=8)
    for ax in axes[2:4]:
        ax.legend(loc="upper right", fontsize=6, ncol=4)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
