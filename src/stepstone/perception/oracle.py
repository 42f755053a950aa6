"""Map oracles: the same products as perception, from the terrain's ground truth.

* :func:`oracle_foothold_map` — the :class:`FootholdMap` a perfect perception would give:
  a cell is steppable when its centre is on a top face shrunk by ``margin_m``
  (``Terrain.is_steppable``), its height is ``Terrain.top_height``. Swap it in for the
  perceived map (``--oracle map``) to test planning and control in isolation.
* :func:`oracle_snapshot` — an :class:`ElevationSnapshot` of the true heights (variance
  ``variance_m2``, every cell known), to feed :func:`segment_steppable` without sensing.

The pose oracle is not here: pass ``BasePose.from_ground_truth(ground_truth.base)`` to
:func:`camera_points_to_world` and :meth:`ElevationMap.update` instead of the estimate.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stepstone.errors import check_range
from stepstone.perception.elevation_map import ElevationMap, ElevationSnapshot
from stepstone.perception.footholds import FootholdMap
from stepstone.perception.grid import GridGeometry
from stepstone.perception.points import BasePose


def oracle_foothold_map(
    terrain: Any, geometry: GridGeometry, margin_m: float = 0.05
) -> FootholdMap:
    """Ground-truth :class:`FootholdMap` of ``terrain`` (a ``stepstone.terrain.Terrain``)
    over ``geometry`` with an edge margin of ``margin_m`` (m, allowed [0, 0.5])."""
    check_range("margin_m", margin_m, 0.0, 0.5)
    centers = geometry.centers_xy()
    steppable = terrain.is_steppable(centers, margin_m=margin_m)
    return FootholdMap(geometry, steppable, terrain.top_height(centers))


def oracle_snapshot(
    terrain: Any, geometry: GridGeometry, variance_m2: float = 1e-6
) -> ElevationSnapshot:
    """Ground-truth :class:`ElevationSnapshot` of ``terrain`` over ``geometry``: the top
    height at every cell centre, variance ``variance_m2`` (m², allowed (0, 1])."""
    check_range("variance_m2", variance_m2, 1e-12, 1.0)
    height = np.asarray(terrain.top_height(geometry.centers_xy()), dtype=np.float64)
    variance = np.full(geometry.shape, float(variance_m2))
    known = np.ones(geometry.shape, dtype=np.bool_)
    drop = np.zeros(geometry.shape)
    n_below = np.zeros(geometry.shape, dtype=np.int32)
    for arr in (height, variance, known, drop, n_below):
        arr.setflags(write=False)
    return ElevationSnapshot(geometry, height, variance, known, known, drop, n_below)


def oracle_geometry(elevation_map: ElevationMap, pose: BasePose) -> GridGeometry:
    """The window ``elevation_map`` would cover at ``pose`` (to build an oracle map on the
    same cells as the perceived one)."""
    a0, b0 = elevation_map.window_start_for(pose)
    h = elevation_map.config.resolution_m
    return GridGeometry((a0 * h, b0 * h), h, elevation_map.config.shape)
