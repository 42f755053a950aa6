"""World-aligned grids of square cells, and the circular buffer the elevation map lives in.

Array convention everywhere in ``stepstone.perception``: a dense layer has shape
``(n_x, n_y)`` and element ``[ix, iy]`` is the cell whose world x lies in
``[origin_x + ix·h, origin_x + (ix + 1)·h)`` and world y in ``[origin_y + iy·h, ...)``
(h = resolution, m). Axis 0 is world x (forward), axis 1 is world y (left); plot with
``imshow(layer.T, origin="lower")``.

:class:`RollingGrid` stores layers over a window of the *world lattice* (cell ``(a, b)``
covers ``[a·h, (a + 1)·h) × [b·h, (b + 1)·h)``); world cell ``(a, b)`` lives at storage
index ``(a mod n_x, b mod n_y)``. Moving the window by whole cells therefore copies
nothing: only the rows/columns whose world cells left the window are cleared (they are
reused for the cells that enter on the other side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError, SensorError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def as_xy(xy_world: ArrayLike, name: str = "xy_world") -> FloatArray:
    """``xy_world`` as float (..., 2); SensorError for a wrong shape or NaN/inf."""
    try:
        xy = np.asarray(xy_world, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SensorError(f"{name} must be a real array of shape (..., 2): {exc}") from None
    if xy.ndim == 0 or xy.shape[-1] != 2:
        raise SensorError(f"{name} must have shape (..., 2), got {xy.shape}")
    if not np.isfinite(xy).all():
        raise SensorError(f"{name} contains NaN or inf: every coordinate must be finite")
    return xy


@dataclass(frozen=True)
class GridGeometry:
    """A world-aligned rectangle of square cells (see the module docstring for indexing).

    Attributes:
        origin_xy: world (x, y) of the min corner of cell ``[0, 0]``, m.
        resolution_m: side of a cell, m. Allowed (0, 1].
        shape: ``(n_x, n_y)`` number of cells along world x and y. Each in [1, 100000].
    """

    origin_xy: tuple[float, float]
    resolution_m: float
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        ox, oy = (float(v) for v in self.origin_xy)
        h = float(self.resolution_m)
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise ConfigError(f"origin_xy={self.origin_xy!r} must be finite")
        if not (0.0 < h <= 1.0):
            raise ConfigError(f"resolution_m={self.resolution_m!r} is out of range: allowed (0, 1]")
        nx, ny = (int(v) for v in self.shape)
        if (
            nx != self.shape[0]
            or ny != self.shape[1]
            or not (1 <= min(nx, ny) <= max(nx, ny) <= 1e5)
        ):
            raise ConfigError(f"shape={self.shape!r} must be two integers in [1, 100000]")
        object.__setattr__(self, "origin_xy", (ox, oy))
        object.__setattr__(self, "resolution_m", h)
        object.__setattr__(self, "shape", (nx, ny))

    @classmethod
    def around(
        cls, center_xy: tuple[float, float], size_xy_m: tuple[float, float], resolution_m: float
    ) -> GridGeometry:
        """The window of the world lattice (cells ``[a·h, (a+1)·h)``) of about ``size_xy_m``
        (m) whose centre is nearest ``center_xy`` (world, m)."""
        h = float(resolution_m)
        if not (0.0 < h <= 1.0):
            raise ConfigError(f"resolution_m={resolution_m!r} is out of range: allowed (0, 1]")
        nx, ny = (max(1, round(float(s) / h)) for s in size_xy_m)
        a0 = round(center_xy[0] / h - nx / 2)
        b0 = round(center_xy[1] / h - ny / 2)
        return cls((a0 * h, b0 * h), h, (nx, ny))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the covered rectangle, m (for ``imshow``)."""
        h = self.resolution_m
        (ox, oy), (nx, ny) = self.origin_xy, self.shape
        return (ox, ox + nx * h, oy, oy + ny * h)

    def centers_xy(self) -> FloatArray:
        """World (x, y) of every cell centre, shape (n_x, n_y, 2), m."""
        h = self.resolution_m
        xs = self.origin_xy[0] + (np.arange(self.shape[0]) + 0.5) * h
        ys = self.origin_xy[1] + (np.arange(self.shape[1]) + 0.5) * h
        return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)

    def cell_index(self, xy_world: ArrayLike) -> tuple[IntArray, IntArray, BoolArray]:
        """(ix, iy, inside) of the cells containing world points (..., 2); ix, iy are
        clipped into the grid where ``inside`` is False."""
        xy = as_xy(xy_world)
        h = self.resolution_m
        ix = np.floor((xy[..., 0] - self.origin_xy[0]) / h).astype(np.int64)
        iy = np.floor((xy[..., 1] - self.origin_xy[1]) / h).astype(np.int64)
        inside = (ix >= 0) & (ix < self.shape[0]) & (iy >= 0) & (iy < self.shape[1])
        return (
            np.clip(ix, 0, self.shape[0] - 1),
            np.clip(iy, 0, self.shape[1] - 1),
            np.asarray(inside, dtype=np.bool_),
        )

    def sample(self, layer: NDArray[np.generic], xy_world: ArrayLike, outside: float) -> FloatArray:
        """Values of a dense (n_x, n_y) ``layer`` at world points (..., 2); ``outside``
        where a point is off the grid."""
        ix, iy, inside = self.cell_index(xy_world)
        return np.where(inside, layer[ix, iy], outside).astype(np.float64)


class RollingGrid:
    """Named layers over a window of the world lattice that moves by whole cells.

    Args:
        resolution_m: side of a cell, m.
        shape: ``(n_x, n_y)`` cells.
        layers: ``name -> (dtype, fill value)``; every cell starts at (and is cleared to)
            its layer's fill value.
    """

    def __init__(
        self,
        resolution_m: float,
        shape: tuple[int, int],
        layers: dict[str, tuple[type[np.generic], float]],
    ) -> None:
        GridGeometry((0.0, 0.0), resolution_m, shape)  # validates
        self.resolution_m = float(resolution_m)
        self.shape = (int(shape[0]), int(shape[1]))
        self._fill = {name: fill for name, (_, fill) in layers.items()}
        self.layers: dict[str, NDArray[Any]] = {
            name: np.full(self.shape, fill, dtype=dtype) for name, (dtype, fill) in layers.items()
        }
        self.start = (0, 0)  # world lattice index (a0, b0) of the window's min corner

    @property
    def geometry(self) -> GridGeometry:
        """The window as a :class:`GridGeometry` (its dense views use this indexing)."""
        h = self.resolution_m
        return GridGeometry((self.start[0] * h, self.start[1] * h), h, self.shape)

    def clear(self) -> None:
        """Set every cell of every layer to its fill value."""
        for name, layer in self.layers.items():
            layer.fill(self._fill[name])

    def move_to(self, start: tuple[int, int]) -> int:
        """Move the window so that its min corner is world cell ``start``; clears only the
        cells that wrap around. Returns the number of cells cleared."""
        a0, b0 = int(start[0]), int(start[1])
        nx, ny = self.shape
        rows = _leaving(self.start[0], a0, nx)
        cols = _leaving(self.start[1], b0, ny)
        for name, layer in self.layers.items():
            layer[rows, :] = self._fill[name]
            layer[:, cols] = self._fill[name]
        self.start = (a0, b0)
        return int(rows.size * ny + cols.size * nx - rows.size * cols.size)

    def storage_index(self, xy_world: FloatArray) -> tuple[IntArray, BoolArray]:
        """(flat storage index, inside window) of world points (N, 2) (validated by caller)."""
        h = self.resolution_m
        a = np.floor(xy_world[:, 0] / h).astype(np.int64)
        b = np.floor(xy_world[:, 1] / h).astype(np.int64)
        da, db = a - self.start[0], b - self.start[1]
        inside = (da >= 0) & (da < self.shape[0]) & (db >= 0) & (db < self.shape[1])
        flat = (a % self.shape[0]) * self.shape[1] + (b % self.shape[1])
        return flat, inside

    def locate(self, xy_world: FloatArray) -> tuple[IntArray, IntArray, NDArray[np.uint8]]:
        """For world points (N, 2): indices of those inside the window, their flat storage
        index, and their quadrant around the cell centre, (x ≥ centre) + 2 (y ≥ centre)."""
        two_inv = 2.0 / self.resolution_m
        (a0, b0), (nx, ny) = self.start, self.shape
        # Half-cell lattice indices: cell = u >> 1, side of the centre = u & 1.
        u = np.floor(xy_world[:, 0] * two_inv).astype(np.int64)
        v = np.floor(xy_world[:, 1] * two_inv).astype(np.int64)
        u -= 2 * a0
        v -= 2 * b0
        # One unsigned comparison per axis tests 0 <= u < 2 nx (negatives wrap to huge).
        ok = u.view(np.uint64) < 2 * nx
        ok &= v.view(np.uint64) < 2 * ny
        inside = np.flatnonzero(ok)
        if inside.size < u.size:
            u, v = u[inside], v[inside]
        # Small tables from half-cell index to storage row/column offset and quadrant bit
        # (in cache): two gathers instead of a chain of whole-array integer operations.
        half_x, half_y = np.arange(2 * nx), np.arange(2 * ny)
        row = (((half_x >> 1) + a0) % nx) * ny
        col = ((half_y >> 1) + b0) % ny
        flat = row[u]
        flat += col[v]
        quadrant = (half_x & 1).astype(np.uint8)[u]
        quadrant |= (2 * (half_y & 1)).astype(np.uint8)[v]
        return inside, flat, quadrant

    def dense(self, name: str) -> NDArray[Any]:
        """A world-aligned copy (n_x, n_y) of layer ``name`` (index as :attr:`geometry`)."""
        shift = (-(self.start[0] % self.shape[0]), -(self.start[1] % self.shape[1]))
        return np.roll(self.layers[name], shift, axis=(0, 1))


def _leaving(old: int, new: int, n: int) -> IntArray:
    """Storage rows (mod n) of the world rows in window [old, old+n) but not [new, new+n)."""
    shift = new - old
    if abs(shift) >= n:
        return np.arange(n, dtype=np.int64)
    if shift >= 0:
        return np.arange(old, old + shift, dtype=np.int64) % n
    return np.arange(new + n, old + n, dtype=np.int64) % n
