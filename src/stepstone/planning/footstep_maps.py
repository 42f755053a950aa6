"""Map lookups of the footstep search (:mod:`.footstep_search`): candidate touchdowns
on a lattice (x along each foot's line, y its lateral offsets) against a
:class:`~stepstone.perception.footholds.FootholdMap`, batched over feet, with the cell
convention of :meth:`~stepstone.perception.grid.GridGeometry.cell_index` (so an answer
here is :meth:`FootholdMap.is_steppable`'s)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from stepstone.perception.footholds import FootholdMap

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


class MaskLookup:
    """Steppable-mask lookups of a group of feet (``feet``, a slice or index array) on one
    map: the cells of the points (x[f, a], y[f, b]) as in :meth:`GridGeometry.cell_index`,
    the y part (fixed over the swings) computed once."""

    def __init__(self, fmap: FootholdMap, feet: slice | IntArray, y: FloatArray) -> None:
        g = fmap.geometry
        self.mask, self.feet = fmap.steppable.ravel(), feet
        self.h, self.ox, (self.nx, self.ny) = g.resolution_m, g.origin_xy[0], g.shape
        iy = np.floor((y - g.origin_xy[1]) / g.resolution_m).astype(np.int64)
        self.iy = np.minimum(np.maximum(iy, 0), self.ny - 1)[:, None, :]
        self.in_y = ((iy >= 0) & (iy < self.ny))[:, None, :]

    def steppable(self, x: FloatArray) -> BoolArray:
        """(feet, A, B) whether each point is steppable (False off the grid)."""
        ix = np.floor((x - self.ox) / self.h).astype(np.int64)
        in_x = (ix >= 0) & (ix < self.nx)
        np.minimum(np.maximum(ix, 0, out=ix), self.nx - 1, out=ix)
        ix *= self.ny
        out: BoolArray = self.mask.take(ix[:, :, None] + self.iy)
        out &= in_x[:, :, None]
        out &= self.in_y
        return out


def unknown_fraction(fmap: FootholdMap, x: FloatArray, y: FloatArray) -> float:
    """The fraction of the points (x[a], y[b]) off the map's grid or on a cell of unknown
    height (0: all mapped)."""
    g = fmap.geometry
    h, (ox, oy), (nx, ny) = g.resolution_m, g.origin_xy, g.shape
    ix = np.floor((x - ox) / h).astype(np.int64)[:, None]
    iy = np.floor((y - oy) / h).astype(np.int64)[None, :]
    on_grid = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    height = fmap.height[np.clip(ix, 0, nx - 1), np.clip(iy, 0, ny - 1)]
    return float((~on_grid | np.isnan(height)).mean())


def feet_by_map(maps: Sequence[FootholdMap]) -> list[tuple[FootholdMap, slice | IntArray]]:
    """The feet on each distinct map (by identity): a slice where they are contiguous."""
    groups: dict[int, list[int]] = {}
    for f, m in enumerate(maps):
        groups.setdefault(id(m), []).append(f)
    return [
        (
            maps[fs[0]],
            slice(fs[0], fs[-1] + 1) if fs == list(range(fs[0], fs[-1] + 1)) else np.array(fs),
        )
        for fs in groups.values()
    ]
