"""The paper's two pictures of a stone trial (its Fig. panels B and C), as PNG files.

* :func:`plot_stone_map` — top-down: the robot's last elevation map (heights; unknown
  grey) with its steppable mask, the stones' true outlines, every planned touchdown
  (circles) and every actual one (crosses: green on a stone, red in a gap), and the
  trunk's true path.
* :func:`plot_forward_velocity` — the forward CoM velocity over time: the library's
  re-targeted reference (the MPC's reference at each cycle), the estimate and the truth,
  with the times the trunk passes over each gap shaded.

matplotlib's Agg canvas only (no pyplot, no global state).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from stepstone.sim.types import Outcome


def _figure(width_in: float, height_in: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(fig)
    return fig


def plot_stone_map(
    path: str | Path,
    terrain: Any,
    controller: Any,
    outcome: Outcome,
    trunk_xy_world: np.ndarray,
    title: str = "",
) -> Path:
    """Panel (B): map, mask, stones, planned and actual footholds, trunk path."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Polygon

    fig = _figure(11.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_facecolor("#b5b5b5")
    source = controller.footholds_source
    pipeline = getattr(source, "pipeline", None)
    if pipeline is not None:
        snap = pipeline.map.snapshot()
        height = np.ma.masked_invalid(np.asarray(snap.height, dtype=np.float64))
        image = ax.imshow(
            height.T, origin="lower", extent=snap.geometry.extent, cmap="magma",
            interpolation="nearest", vmin=-0.25, vmax=0.05,
        )  # fmt: skip
        fig.colorbar(image, ax=ax, label="map height (m)", fraction=0.03, pad=0.01)
    fmap = controller.last_map
    if fmap is not None:
        mask = np.ma.masked_where(~fmap.steppable, fmap.steppable.astype(float))
        ax.imshow(
            mask.T, origin="lower", extent=fmap.geometry.extent,
            cmap=ListedColormap(["#39d353"]), alpha=0.5, interpolation="nearest",
        )  # fmt: skip
    for box in terrain.boxes:
        ax.add_patch(Polygon(box.corners_xy(), closed=True, fill=False, ec="white", lw=0.8))
    planned = [
        plan.next_targets_world[side]
        for _, plan in controller.plans
        if plan.feasible
        for side in range(2)
    ]
    if planned:
        p = np.array(planned)
        ax.scatter(p[:, 0], p[:, 1], s=22, facecolors="none", edgecolors="#1f77ff",
                   lw=0.9, label="planned touchdowns")  # fmt: skip
    steps = [f for f in outcome.footsteps]
    if steps:
        xy = np.array([f.p_world[:2] for f in steps])
        on = np.array([f.surface != "gap" for f in steps])
        ax.scatter(xy[on, 0], xy[on, 1], marker="x", s=18, c="#00a000", lw=1.0,
                   label="actual touchdowns")  # fmt: skip
        if (~on).any():
            ax.scatter(xy[~on, 0], xy[~on, 1], marker="x", s=40, c="red", lw=1.5,
                       label="touchdown in a gap")  # fmt: skip
    ax.plot(trunk_xy_world[:, 0], trunk_xy_world[:, 1], c="#ffd400", lw=1.2, label="trunk")
    x0 = min(b.extent_x()[0] for b in terrain.boxes)
    x1 = max(b.extent_x()[1] for b in terrain.boxes)
    ax.set_xlim(max(x0, -0.7), min(x1, float(trunk_xy_world[:, 0].max()) + 1.0))
    ax.set_ylim(-0.45, 0.45)
    ax.set_aspect("equal")
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.set_title(title or "elevation map, steppable mask (green), footholds, trunk path")
    ax.legend(loc="upper right", fontsize=7, ncol=4)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out


def plot_forward_velocity(
    path: str | Path,
    terrain: Any,
    controller: Any,
    t_s: np.ndarray,
    trunk_x_world: np.ndarray,
    trunk_vx_world: np.ndarray,
    title: str = "",
) -> Path:
    """Panel (C): forward CoM velocity — reference, estimate, truth — gaps shaded."""
    fig = _figure(9.0, 3.4)
    ax = fig.add_subplot(1, 1, 1)
    log = np.array(controller.velocity_log) if controller.velocity_log else np.zeros((0, 4))
    for lo, hi, _ in terrain.gaps_x():
        inside = (trunk_x_world >= lo) & (trunk_x_world <= hi)
        if inside.any():
            ax.axvspan(t_s[inside][0], t_s[inside][-1], color="#dddddd", lw=0)
    ax.plot(t_s, trunk_vx_world, c="#888888", lw=0.8, label="truth (trunk)")
    if len(log):
        ax.plot(log[:, 0], log[:, 2], c="#1f77b4", lw=1.0, label="estimate (CoM)")
        ax.step(log[:, 0], log[:, 1], where="post", c="#d62728", lw=1.4,
                label="library reference (re-targeted)")  # fmt: skip
    ax.set_xlabel("time (s)")
    ax.set_ylabel("forward velocity (m/s)")
    ax.set_title(title or "forward CoM velocity (grey bands: trunk over a gap)")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out
