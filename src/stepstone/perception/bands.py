"""The planner's view of a foothold map: scores in distance bands ahead of the robot.

:func:`band_scores` compares a :class:`~stepstone.perception.footholds.FootholdMap` with
the terrain's ground truth (``Terrain.is_steppable(xy, margin_m)``: each top face shrunk
by the margin) over the cells of ``region`` whose centre lies ``lo``–``hi`` m ahead of the
base along its heading (only cells ahead: the planner's next steps), per band:
precision, recall and IoU of the steppable mask; for ``n_queries`` nominal footholds drawn
uniformly in the band (|lateral| ≤ 0.25 m, inside ``region``), the fraction of
``nearest_steppable(·, 0.1 m)`` answers inside the margin, more than 1 cm inside it
(closer to an edge than margin − 1 cm), and in a gap; and the fraction
of stones (with at least 4 truly steppable cells in the band) whose mask holds at least
half of those cells ("seen with a usable mask").

A map kept in an estimator's frame (the closed loop's) is scored where it is used: the
base pose, heading and queries are in the map's frame, and ``to_world`` maps its xy into
the world's (the estimate's drift against the truth) before the ground truth is read.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stepstone.perception.footholds import FootholdMap

BANDS_M = ((0.2, 0.5), (0.5, 0.8), (0.8, 1.2))
"""Distance bands ahead of the base, m."""


def band_scores(
    footholds: FootholdMap,
    terrain: Any,
    base_xy: tuple[float, float],
    heading_rad: float,
    region: NDArray[np.bool_],
    rng: np.random.Generator,
    margin_m: float = 0.05,
    n_queries: int = 100,
    to_world: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None,
) -> dict[str, float]:
    """Scores ``{band}_{name}`` (band ``"0.2-0.5"`` …; names precision, recall, iou,
    answers, inside_margin, inside_margin_1cm, in_gap, stones, usable_stones) of the module
    docstring;
    ``to_world`` maps (..., 2) xy of the map's frame to the world's (default: the same)."""
    world = (lambda xy: xy) if to_world is None else to_world
    g = footholds.geometry
    c_map = g.centers_xy()
    c = world(c_map)  # where each cell really is
    ch, sh = math.cos(heading_rad), math.sin(heading_rad)
    rel = c_map - np.asarray(base_xy)
    ahead = rel[..., 0] * ch + rel[..., 1] * sh
    truth = terrain.is_steppable(c, margin_m=margin_m)
    mask = footholds.steppable
    out: dict[str, float] = {}
    for lo, hi in BANDS_M:
        key = f"{lo:.1f}-{hi:.1f}"
        band = region & (ahead >= lo) & (ahead < hi)
        tp = np.count_nonzero(mask & truth & band)
        fp = np.count_nonzero(mask & ~truth & band)
        fn = np.count_nonzero(~mask & truth & band)
        out[f"{key}_precision"] = tp / (tp + fp) if tp + fp else 1.0
        out[f"{key}_recall"] = tp / (tp + fn) if tp + fn else 1.0
        out[f"{key}_iou"] = tp / (tp + fp + fn) if tp + fp + fn else 1.0
        a = rng.uniform(lo, hi, n_queries)
        b = rng.uniform(-0.25, 0.25, n_queries)
        q = np.column_stack([base_xy[0] + a * ch - b * sh, base_xy[1] + a * sh + b * ch])
        ix, iy, inside = g.cell_index(q)
        q = q[inside & region[ix, iy]]
        ans = footholds.nearest_steppable(q, 0.1)
        xy = world(ans.xy_world[ans.found])
        n = max(xy.shape[0], 1)
        out[f"{key}_answers"] = float(xy.shape[0])
        out[f"{key}_inside_margin"] = (
            float(np.count_nonzero(~terrain.is_steppable(xy, margin_m=margin_m - 1e-9))) / n
        )
        out[f"{key}_inside_margin_1cm"] = (
            float(np.count_nonzero(~terrain.is_steppable(xy, margin_m=margin_m - 0.01))) / n
        )
        out[f"{key}_in_gap"] = float(np.count_nonzero(~terrain.is_steppable(xy))) / n
        stones = usable = 0
        for box in terrain.stones:
            on = truth & band & box.contains(c)
            k = np.count_nonzero(on)
            if k >= 4:
                stones += 1
                usable += int(np.count_nonzero(on & mask) >= 0.5 * k)
        out[f"{key}_stones"] = float(stones)
        out[f"{key}_usable_stones"] = float(usable)
    return out
