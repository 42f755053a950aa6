"""One solid block or platform of a course, described by its rectangular top face."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError, check_choice

BOX_KINDS: tuple[str, ...] = ("start", "stone", "goal", "floor")


def as_points_xy(xy_world: ArrayLike) -> NDArray[np.float64]:
    """Return ``xy_world`` as a float array of shape (..., 2); raise ConfigError otherwise."""
    xy = np.asarray(xy_world, dtype=np.float64)
    if xy.ndim == 0 or xy.shape[-1] != 2:
        raise ConfigError(f"xy_world must have shape (..., 2), got {xy.shape}")
    return xy


@dataclass(frozen=True)
class Box:
    """A box whose top face is a rectangle at height ``top_z``.

    Attributes:
        name: unique name, also the MuJoCo geom name (``"start"``, ``"stone_003_L"``…).
        kind: one of ``"start"``, ``"stone"``, ``"goal"``, ``"floor"``.
        center_xy: world (x, y) of the centre of the top face, m.
        size_xy: full lengths of the top face along the box's own x and y axes, m.
        yaw_rad: rotation of the box's own x axis from world x, about world z, rad.
        top_z: world height of the top face, m.
        height_m: height of the box below its top face, m (0 for a plane).
    """

    name: str
    kind: str
    center_xy: tuple[float, float]
    size_xy: tuple[float, float]
    yaw_rad: float
    top_z: float
    height_m: float

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigError("Box name must be a non-empty string")
        check_choice("kind", self.kind, BOX_KINDS)
        cx, cy = (float(v) for v in self.center_xy)
        sx, sy = (float(v) for v in self.size_xy)
        values = (cx, cy, sx, sy, float(self.yaw_rad), float(self.top_z), float(self.height_m))
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"Box {self.name!r}: all numbers must be finite, got {values}")
        if sx <= 0.0 or sy <= 0.0:
            raise ConfigError(f"Box {self.name!r}: size_xy={self.size_xy!r} must be > 0")
        if self.height_m < 0.0:
            raise ConfigError(f"Box {self.name!r}: height_m={self.height_m!r} must be >= 0")
        object.__setattr__(self, "center_xy", (cx, cy))
        object.__setattr__(self, "size_xy", (sx, sy))
        object.__setattr__(self, "yaw_rad", float(self.yaw_rad))
        object.__setattr__(self, "top_z", float(self.top_z))
        object.__setattr__(self, "height_m", float(self.height_m))

    def to_local(self, xy_world: ArrayLike) -> NDArray[np.float64]:
        """Coordinates (..., 2) of world points in the box's own frame (origin at centre)."""
        xy = as_points_xy(xy_world)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx = xy[..., 0] - self.center_xy[0]
        dy = xy[..., 1] - self.center_xy[1]
        return np.stack((c * dx + s * dy, -s * dx + c * dy), axis=-1)

    def contains(self, xy_world: ArrayLike, margin_m: float = 0.0) -> NDArray[np.bool_]:
        """Whether each point (..., 2) lies on the top face shrunk by ``margin_m`` on every side.

        Edges count as inside. A negative margin grows the face; a margin of half the
        smaller side or more leaves (almost) nothing.
        """
        local = self.to_local(xy_world)
        hx = 0.5 * self.size_xy[0] - margin_m
        hy = 0.5 * self.size_xy[1] - margin_m
        inside: NDArray[np.bool_] = (np.abs(local[..., 0]) <= hx) & (np.abs(local[..., 1]) <= hy)
        return inside

    def corners_xy(self, margin_m: float = 0.0) -> NDArray[np.float64]:
        """World (x, y) of the 4 corners (4, 2) of the top face shrunk by ``margin_m``,
        counter-clockwise; degenerate (collapsed to a point or line) if the margin is too big.
        """
        hx = max(0.5 * self.size_xy[0] - margin_m, 0.0)
        hy = max(0.5 * self.size_xy[1] - margin_m, 0.0)
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        rot = np.array([[c, -s], [s, c]])
        out: NDArray[np.float64] = local @ rot.T + np.asarray(self.center_xy)
        return out

    def extent_x(self) -> tuple[float, float]:
        """(x_min, x_max) of the top face in world x, m."""
        c, s = abs(math.cos(self.yaw_rad)), abs(math.sin(self.yaw_rad))
        half = 0.5 * (c * self.size_xy[0] + s * self.size_xy[1])
        return (self.center_xy[0] - half, self.center_xy[0] + half)

    def extent_y(self) -> tuple[float, float]:
        """(y_min, y_max) of the top face in world y, m."""
        c, s = abs(math.cos(self.yaw_rad)), abs(math.sin(self.yaw_rad))
        half = 0.5 * (s * self.size_xy[0] + c * self.size_xy[1])
        return (self.center_xy[1] - half, self.center_xy[1] + half)
