"""A generated course: its boxes, ground-truth steppability and its MJCF geoms."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError
from stepstone.terrain.box import Box, as_points_xy
from stepstone.terrain.config import TerrainConfig
from stepstone.terrain.mjcf import box_geom_xml, plane_geom_xml, slope_geom_xml

PIT_MARGIN_M = 0.5
"""How far the pit floor extends beyond the course's boxes on every side, m."""

LANES: tuple[str, ...] = ("both", "left", "right")


def _gaps_between(boxes: list[Box], lane: str) -> list[tuple[float, float, str]]:
    """Gaps along x between the union of the boxes' x-extents; touching boxes give a
    zero-length gap, overlapping ones none."""
    spans = sorted(b.extent_x() for b in boxes)
    gaps: list[tuple[float, float, str]] = []
    _, hi = spans[0]
    for x0, x1 in spans[1:]:
        if x0 < hi:
            hi = max(hi, x1)
            continue
        gaps.append((hi, x0, lane))
        hi = x1
    return gaps


@dataclass(frozen=True)
class Terrain:
    """A stepping-stone course (or flat ground, or a slope) built by :func:`make_terrain`.

    Attributes:
        config: the configuration it was generated from.
        boxes: every steppable top face: ``start``, the stones in order of x, ``goal``;
            for ``flat`` a single ``floor`` box equal to the ground plane's extent; for
            ``slope`` a single ``floor`` box named ``"slope"`` whose rectangle is the
            inclined face's footprint (its xy projection) and whose ``top_z`` is the
            face's height at x = 0 (a Box only models horizontal faces; the tilt is
            ``slope_rad``).
        floor_z: world height of the pit floor (0 for flat; for slope ``block_height_m``
            below the inclined face's low, -x edge), m.
        goal_x: x where the goal platform (for flat and slope: the goal region) begins, m.
        length_x: x where the course ends (the far, +x edge of the goal platform), m.
        slope_rad: inclination of every top face, rising along +x: the face of box ``b``
            is z = b.top_z + x·tan(slope_rad) over its footprint. 0 except for ``slope``.
            Allowed [0, π/2).
    """

    config: TerrainConfig
    boxes: tuple[Box, ...]
    floor_z: float
    goal_x: float
    length_x: float
    slope_rad: float = 0.0

    def __post_init__(self) -> None:
        names = [b.name for b in self.boxes]
        if len(set(names)) != len(names):
            raise ConfigError(f"Terrain box names must be unique, got {names}")
        if not self.boxes:
            raise ConfigError("Terrain needs at least one box")
        slope = float(self.slope_rad)
        if not (0.0 <= slope < 0.5 * math.pi):  # also false for NaN
            raise ConfigError(f"slope_rad={self.slope_rad!r} is out of range: allowed [0, pi/2)")
        if slope != 0.0 and self.config.kind != "slope":
            raise ConfigError(
                f"slope_rad={self.slope_rad!r} with kind={self.config.kind!r}: "
                "allowed only for kind 'slope' (the other kinds are level)"
            )
        object.__setattr__(self, "slope_rad", slope)

    @property
    def stones(self) -> tuple[Box, ...]:
        """The boxes of kind ``"stone"``."""
        return tuple(b for b in self.boxes if b.kind == "stone")

    def box(self, name: str) -> Box:
        """The box called ``name`` (KeyError if there is none)."""
        for b in self.boxes:
            if b.name == name:
                return b
        raise KeyError(name)

    def is_steppable(self, xy_world: ArrayLike, margin_m: float = 0.0) -> NDArray[np.bool_]:
        """Whether each point (..., 2) is on some top face shrunk by ``margin_m``.

        On ``slope`` the face is the inclined plane's footprint and the margin is measured
        in that horizontal projection (along x it is ``margin_m / cos(slope_rad)`` on the
        face itself)."""
        xy = as_points_xy(xy_world)
        out = np.zeros(xy.shape[:-1], dtype=bool)
        for b in self.boxes:
            out |= b.contains(xy, margin_m)
        return out

    def top_height(self, xy_world: ArrayLike) -> NDArray[np.float64]:
        """World height (...) of the surface under each point (..., 2): the highest top face
        containing it, else the pit floor ``floor_z``. On ``slope`` the face under (x, y)
        is at ``top_z + x·tan(slope_rad)`` (x·tan(slope_rad) for the generated slope)."""
        xy = as_points_xy(xy_world)
        out = np.full(xy.shape[:-1], -np.inf)
        rise = math.tan(self.slope_rad) * xy[..., 0] if self.slope_rad != 0.0 else None
        for b in self.boxes:
            face_z = b.top_z if rise is None else b.top_z + rise
            out = np.where(b.contains(xy), np.maximum(out, face_z), out)
        result: NDArray[np.float64] = np.where(np.isfinite(out), out, self.floor_z)
        return result

    def gaps_x(self) -> list[tuple[float, float, str]]:
        """Gaps along the direction of travel as (x_start, x_end, lane), sorted by x_start.

        ``aligned`` and ``random``: the gaps between rows (lane ``"both"``: the x-intervals
        no block covers). ``staggered``: each lane's own gaps (``"left"``: the y > 0 lane,
        ``"right"``: y < 0), platforms counting for both. ``flat`` and ``slope``: none.
        """
        if self.config.kind in ("flat", "slope"):
            return []
        if self.config.kind != "staggered":
            return _gaps_between(list(self.boxes), "both")
        gaps: list[tuple[float, float, str]] = []
        for lane, suffix in (("left", "_L"), ("right", "_R")):
            lane_boxes = [b for b in self.boxes if b.kind != "stone" or b.name.endswith(suffix)]
            gaps += _gaps_between(lane_boxes, lane)
        return sorted(gaps, key=lambda g: (g[0], g[2]))

    def bounds_xy(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the floor plane, m: the boxes' extent plus
        ``PIT_MARGIN_M`` on every side; for flat and slope, exactly the ``floor`` box's
        footprint (so that, within these bounds, a vertical ray never meets the slope's
        leaning +x end face)."""
        xs = [x for b in self.boxes for x in b.extent_x()]
        ys = [y for b in self.boxes for y in b.extent_y()]
        pad = 0.0 if self.config.kind in ("flat", "slope") else PIT_MARGIN_M
        return (min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad)

    def mjcf(self) -> str:
        """``<geom/>`` elements (one per line) to paste inside ``<worldbody>``.

        The first is the plane ``"floor"`` at ``floor_z`` (for flat, the ground at z = 0;
        for slope, the ground below the foot of the ramp); then one static box per Box of
        kind start/stone/goal, named like the Box; for slope instead one tilted box named
        ``"slope"`` (see :func:`stepstone.terrain.mjcf.slope_geom_xml`).
        """
        cfg = self.config
        header = f"<!-- stepstone terrain: kind={cfg.kind} seed={cfg.seed} -->"
        if cfg.kind == "slope":
            header = f"<!-- stepstone terrain: kind=slope slope_deg={cfg.slope_deg!r} -->"
        ground = cfg.kind in ("flat", "slope")
        lines = [header, plane_geom_xml(self.bounds_xy(), self.floor_z, cfg.friction, ground)]
        if cfg.kind == "slope":
            lines += [slope_geom_xml(b, self.slope_rad, cfg.friction) for b in self.boxes]
        else:
            lines += [box_geom_xml(b, cfg.friction) for b in self.boxes if b.kind != "floor"]
        return "\n".join(lines) + "\n"
