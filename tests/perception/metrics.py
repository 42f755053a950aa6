"""Ground-truth masks and scores for the perception tests (test helper).

``union_steppable`` is the steppable set as a foot sees it: the *union* of the terrain's
top faces shrunk by the margin (a point is steppable when the square of half-side
``margin_m`` around it lies on the faces). For separate boxes it equals
``Terrain.is_steppable(xy, margin_m)``; where two faces touch (the staggered lanes meet at
y = 0) it has no phantom edge along the seam, which no sensor can see. Exact for
axis-aligned boxes whose interiors do not overlap (every generated course): the square
lies on the union iff the areas it shares with the boxes add up to its own area.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from stepstone.perception import GridGeometry
from stepstone.terrain import Terrain

BoolArray = NDArray[np.bool_]


def union_steppable(
    terrain: Terrain, geometry: GridGeometry, margins_m: tuple[float, ...]
) -> list[BoolArray]:
    """For each margin, the (n_x, n_y) mask of cell centres whose margin-square lies on
    the union of the top faces."""
    centers = geometry.centers_xy()
    px, py = centers[..., 0], centers[..., 1]
    out = []
    for m in margins_m:
        area = np.zeros(geometry.shape)
        for b in terrain.boxes:
            quarter = round(b.yaw_rad / (0.5 * math.pi))
            assert abs(b.yaw_rad - quarter * 0.5 * math.pi) < 1e-9, "axis-aligned boxes only"
            (x0, x1), (y0, y1) = b.extent_x(), b.extent_y()
            ox = np.clip(np.minimum(x1, px + m) - np.maximum(x0, px - m), 0.0, None)
            oy = np.clip(np.minimum(y1, py + m) - np.maximum(y0, py - m), 0.0, None)
            area += ox * oy
        if m > 0.0:
            out.append(area >= (2.0 * m) ** 2 * (1.0 - 1e-9))
        else:
            out.append(terrain.is_steppable(centers, margin_m=0.0))
    return out


def iou(a: BoolArray, b: BoolArray, region: BoolArray) -> float:
    """Intersection over union of masks ``a`` and ``b`` inside ``region``."""
    inter = np.count_nonzero(a & b & region)
    union = np.count_nonzero((a | b) & region)
    return 1.0 if union == 0 else inter / union


def mask_scores(
    pred: BoolArray, terrain: Terrain, geometry: GridGeometry, margin_m: float, region: BoolArray
) -> tuple[float, float]:
    """(strict IoU, one-cell-tolerant IoU) of ``pred`` against the union ground truth in
    ``region``. The tolerant score ignores the cells whose centre is within one cell of
    the ground truth's boundary (where the answer depends on where an edge falls inside
    a cell, which a grid of that resolution cannot resolve)."""
    h = geometry.resolution_m
    inner, gt, outer = union_steppable(terrain, geometry, (margin_m + h, margin_m, margin_m - h))
    band = outer & ~inner
    return iou(pred, gt, region), iou(pred, gt, region & ~band)
