"""Top-down picture of an elevation map with its steppable mask and footholds (PNG).

Like panel (B) of the paper's staggered-terrain figure: the height as a colour map
(unknown cells grey), the steppable cells as a translucent green overlay, footholds as
dots (green where steppable, red crosses elsewhere), the robot as a triangle pointing
along its heading. Axes are world x and y in metres. matplotlib's Agg canvas only (no
pyplot, no global state).
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from stepstone.perception.elevation_map import ElevationSnapshot
from stepstone.perception.footholds import FootholdMap
from stepstone.perception.grid import as_xy


def plot_foothold_map(
    snapshot: ElevationSnapshot,
    footholds: FootholdMap | None = None,
    path: str | Path | None = None,
    foothold_xy: ArrayLike | None = None,
    robot_xy: ArrayLike | None = None,
    robot_yaw_rad: float = 0.0,
    title: str | None = None,
) -> bytes:
    """Draw ``snapshot`` (heights, m) with the mask of ``footholds`` (if given, on any
    grid), the points ``foothold_xy`` (N, 2) and the robot at ``robot_xy`` (2,), world m.
    Returns the PNG bytes and writes them to ``path`` if given."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    g = snapshot.geometry
    x0, x1, y0, y1 = g.extent
    width_in = 8.0
    fig = Figure(figsize=(width_in, max(3.0, width_in * (y1 - y0) / (x1 - x0))))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.set_facecolor("#9a9a9a")  # unknown cells
    height = np.ma.masked_invalid(np.asarray(snapshot.height, dtype=np.float64))
    image = ax.imshow(
        height.T, origin="lower", extent=g.extent, cmap="magma", interpolation="nearest"
    )
    fig.colorbar(image, ax=ax, label="height (m)", fraction=0.04, pad=0.02)
    if footholds is not None:
        mask = np.ma.masked_where(~footholds.steppable, footholds.steppable.astype(float))
        ax.imshow(
            mask.T,
            origin="lower",
            extent=footholds.geometry.extent,
            cmap=ListedColormap(["#39d353"]),
            alpha=0.55,
            interpolation="nearest",
            vmin=0.0,
            vmax=1.0,
        )
    if foothold_xy is not None:
        xy = as_xy(foothold_xy, "foothold_xy").reshape(-1, 2)
        ok = footholds.is_steppable(xy) if footholds is not None else np.ones(len(xy), bool)
        ax.plot(xy[ok, 0], xy[ok, 1], "o", color="#0b6e1f", mec="white", ms=7, label="foothold")
        if (~ok).any():
            ax.plot(xy[~ok, 0], xy[~ok, 1], "x", color="#d62728", ms=9, mew=2.5, label="off mask")
    if robot_xy is not None:
        rx, ry = as_xy(robot_xy, "robot_xy").reshape(2)
        c, s = math.cos(robot_yaw_rad), math.sin(robot_yaw_rad)
        tri = np.array([[0.12, 0.0], [-0.06, 0.05], [-0.06, -0.05]]) @ np.array([[c, s], [-s, c]])
        ax.fill(rx + tri[:, 0], ry + tri[:, 1], color="#ff7f0e", ec="black", label="robot")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)
    if foothold_xy is not None or robot_xy is not None:
        ax.legend(loc="upper right", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    data = buf.getvalue()
    if path is not None:
        Path(path).write_bytes(data)
    return data
