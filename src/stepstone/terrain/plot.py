"""Top-down PNG of a course (matplotlib, Agg canvas; pyplot and its global state unused)."""

from __future__ import annotations

from pathlib import Path

from numpy.typing import ArrayLike

from stepstone.terrain.box import as_points_xy
from stepstone.terrain.terrain import Terrain

_FACE = {"stone": "#b9b6ad", "start": "#d8c9a3", "goal": "#a9cf9f", "floor": "#c9ccc1"}
_PIT = "#3a312b"
_MAX_GAP_LABELS = 80


def plot_terrain(
    terrain: Terrain,
    path: str | Path,
    footholds_xy: ArrayLike | None = None,
    margin_m: float = 0.0,
) -> None:
    """Write a top-down picture of ``terrain`` to the PNG file ``path``.

    Steppable top faces are filled, the pit is dark; with ``margin_m > 0`` every face
    shrunk by the margin is outlined (dashed); start and goal (for flat: the goal line)
    are labelled; each gap's length is written beside it (cm); the spawn point (0, 0) is
    marked. ``footholds_xy`` (N, 2), if given, is drawn as green dots where steppable
    with the margin, red crosses elsewhere. Axes in metres, equal aspect, title with kind and seed.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon, Rectangle

    cfg = terrain.config
    x0, x1, y0, y1 = terrain.bounds_xy()
    width_in = 12.0
    height_in = max(3.0, width_in * (y1 - y0) / (x1 - x0) + 1.2)
    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    pit_color = _FACE["floor"] if cfg.kind == "flat" else _PIT
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=pit_color, edgecolor="none"))

    for b in terrain.boxes:
        face = Polygon(b.corners_xy(), closed=True, facecolor=_FACE[b.kind], edgecolor="black")
        face.set_linewidth(0.6)
        ax.add_patch(face)
        if margin_m > 0.0 and min(b.size_xy) > 2.0 * margin_m:
            inner = Polygon(b.corners_xy(margin_m), closed=True, fill=False, edgecolor="#2a7d2a")
            inner.set_linestyle("--")
            inner.set_linewidth(0.6)
            ax.add_patch(inner)
        if b.kind in ("start", "goal"):
            ax.text(*b.center_xy, b.kind, ha="center", va="center", fontsize=10, weight="bold")

    gaps = terrain.gaps_x()
    if len(gaps) <= _MAX_GAP_LABELS:
        label_y = {"both": y0 + 0.25, "left": y1 - 0.25, "right": y0 + 0.25}
        for g0, g1, lane in gaps:
            ax.text(
                0.5 * (g0 + g1),
                label_y[lane],
                f"{100.0 * (g1 - g0):.1f}",
                ha="center",
                va="center",
                fontsize=6,
                color="white",
                rotation=90,
            )

    if cfg.kind == "flat":
        ax.axvline(terrain.goal_x, color="tab:green", linestyle="--", linewidth=1.0)
        ax.text(terrain.goal_x, 0.0, " goal", ha="left", va="center", fontsize=10, weight="bold")

    ax.plot([0.0], [0.0], marker="^", color="tab:blue", markersize=7, linestyle="none")
    ax.annotate("spawn", (0.0, 0.0), xytext=(4, 4), textcoords="offset points", fontsize=7)

    if footholds_xy is not None:
        feet = as_points_xy(footholds_xy).reshape(-1, 2)
        ok = terrain.is_steppable(feet, margin_m)
        ax.plot(*feet[ok].T, "o", color="#1db31d", markersize=4, linestyle="none")
        ax.plot(*feet[~ok].T, "x", color="red", markersize=5, linestyle="none")

    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    gap_text = ""
    if cfg.kind != "flat":
        gap_text = f", gaps {cfg.gap_min_m:.3g}–{cfg.gap_max_m:.3g} m (labels in cm)"
    ax.set_title(f"{cfg.kind} terrain, seed {cfg.seed}{gap_text}")
    fig.tight_layout()
    fig.savefig(str(path), dpi=150)
