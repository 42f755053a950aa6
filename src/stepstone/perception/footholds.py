"""Frozen snapshots of where a foot may land, and the nearest feasible foothold.

A :class:`FootholdMap` holds a steppable mask (n_x, n_y) and heights over a
:class:`~stepstone.perception.grid.GridGeometry` (world x, y, m). It is built from a
:class:`~stepstone.perception.segmentation.Segmentation` (perception) or from the
terrain's ground truth (:func:`stepstone.perception.oracle.oracle_foothold_map`); the
planner cannot tell which.

When nothing is steppable within the search radius (or at all), :meth:`nearest_steppable`
does not raise: it returns ``found = False`` for that query, with the nominal point
unchanged in ``xy_world`` and ``distance_m = inf``, so a planner can fall back (keep the
nominal, shorten the step, stop). Off-grid points are not steppable. NaN/inf query
points raise :class:`~stepstone.errors.SensorError`; a bad radius ConfigError.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError
from stepstone.perception.grid import GridGeometry, as_xy

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class NearestFoothold(NamedTuple):
    """Answer of :meth:`FootholdMap.nearest_steppable` for queries (..., 2):
    ``xy_world`` (..., 2) m (the nominal itself when it is steppable, else the centre of
    the nearest steppable cell, else the nominal unchanged), ``found`` (...) bool,
    ``distance_m`` (...) from the nominal (inf where not found)."""

    xy_world: FloatArray
    found: BoolArray
    distance_m: FloatArray


class FootholdMap:
    """Steppable mask ``steppable`` (n_x, n_y) and ``height`` (n_x, n_y) m (NaN unknown) on
    ``geometry``; arrays are copied and read-only."""

    def __init__(self, geometry: GridGeometry, steppable: ArrayLike, height: ArrayLike) -> None:
        mask = np.array(steppable, dtype=np.bool_)
        z = np.array(height, dtype=np.float64)
        if mask.shape != geometry.shape or z.shape != geometry.shape:
            raise ConfigError(
                f"steppable {mask.shape} and height {z.shape} must both have the grid's shape "
                f"{geometry.shape}"
            )
        self.geometry = geometry
        self.steppable = mask
        self.height = z
        self.n_steppable = int(mask.sum())
        for arr in (self.steppable, self.height):
            arr.setflags(write=False)

    @classmethod
    def from_segmentation(cls, segmentation: object) -> FootholdMap:
        """From a :class:`~stepstone.perception.segmentation.Segmentation`."""
        seg = segmentation
        return cls(seg.geometry, seg.steppable, seg.height)  # type: ignore[attr-defined]

    @property
    def any_steppable(self) -> bool:
        """Whether any cell is steppable."""
        return self.n_steppable > 0

    def is_steppable(self, xy_world: ArrayLike) -> BoolArray:
        """Whether each world point (..., 2) lies in a steppable cell (False off the grid)."""
        ix, iy, inside = self.geometry.cell_index(xy_world)
        out: BoolArray = inside & self.steppable[ix, iy]
        return out

    def height_at(self, xy_world: ArrayLike) -> FloatArray:
        """Height (...) of the cell under each world point (..., 2), m; NaN off the grid."""
        return self.geometry.sample(self.height, xy_world, np.nan)

    def nearest_steppable(self, xy_nominal: ArrayLike, search_radius_m: float) -> NearestFoothold:
        """The steppable point nearest each nominal foothold (..., 2) within
        ``search_radius_m`` (see :class:`NearestFoothold` and the module docstring)."""
        xy = as_xy(xy_nominal, "xy_nominal")
        radius = float(search_radius_m)
        if not (math.isfinite(radius) and radius >= 0.0):
            raise ConfigError(f"search_radius_m={search_radius_m!r} must be finite and >= 0")
        flat = xy.reshape(-1, 2)
        out = flat.copy()
        dist = np.full(flat.shape[0], np.inf)
        if self.n_steppable:
            here = self.is_steppable(flat)
            dist[here] = 0.0
            for k in np.flatnonzero(~here):
                found_k = self._nearest_one(flat[k], radius)
                if found_k is not None:
                    out[k], dist[k] = found_k
        found = dist <= radius
        return NearestFoothold(
            out.reshape(xy.shape), found.reshape(xy.shape[:-1]), dist.reshape(xy.shape[:-1])
        )

    def _nearest_one(self, q: FloatArray, radius: float) -> tuple[FloatArray, float] | None:
        """The steppable cell centre nearest ``q`` within ``radius`` (m), by an exact
        search of the cells in the square window around it; None if there is none."""
        g = self.geometry
        h, (ox, oy) = g.resolution_m, g.origin_xy
        x0 = max(0, math.floor((q[0] - radius - ox) / h - 0.5))
        x1 = min(g.shape[0], math.ceil((q[0] + radius - ox) / h + 0.5))
        y0 = max(0, math.floor((q[1] - radius - oy) / h - 0.5))
        y1 = min(g.shape[1], math.ceil((q[1] + radius - oy) / h + 0.5))
        if x0 >= x1 or y0 >= y1:
            return None
        sx, sy = np.nonzero(self.steppable[x0:x1, y0:y1])
        if sx.size == 0:
            return None
        cx = ox + (sx + x0 + 0.5) * h
        cy = oy + (sy + y0 + 0.5) * h
        d2 = (cx - q[0]) ** 2 + (cy - q[1]) ** 2
        best = int(np.argmin(d2))
        d = math.sqrt(float(d2[best]))
        return (np.array([cx[best], cy[best]]), d) if d <= radius else None
