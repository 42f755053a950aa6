"""MJCF text for a course: a pit-floor plane and one static box geom per Box.

Every geom is a child of ``<worldbody>`` (static), in visual/collision group 0, with
``contype="1" conaffinity="1"`` (MuJoCo's defaults, so it collides with any robot geom
that keeps the defaults), ``condim="3"`` and sliding friction from the config. Box
orientation is written as a quaternion, so the result does not depend on the
``<compiler angle=...>`` setting. No assets (textures, materials) are used.

A ``slope`` course is one tilted box (:func:`slope_geom_xml`): a ramp ``height_m`` thick
whose top face is the inclined plane over the Box's footprint.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from stepstone.errors import ConfigError
from stepstone.terrain.box import Box

CONTYPE = 1
CONAFFINITY = 1
GEOM_GROUP = 0
FLOOR_GEOM_NAME = "floor"

RGBA_STONE = (0.62, 0.61, 0.58, 1.0)
"""Light concrete grey."""
RGBA_PLATFORM = (0.52, 0.51, 0.48, 1.0)
"""Slightly darker concrete for the start and goal platforms."""
RGBA_PIT = (0.22, 0.19, 0.17, 1.0)
"""Dark floor of the pit."""
RGBA_GROUND = (0.45, 0.47, 0.42, 1.0)
"""The flat ground."""


def _num(v: float) -> str:
    """Shortest text that reads back as exactly the same float."""
    r = repr(float(v))
    return "0" if r in ("0.0", "-0.0") else r


def _vec(values: Iterable[float]) -> str:
    return " ".join(_num(v) for v in values)


def _common(friction: float, rgba: tuple[float, float, float, float]) -> str:
    return (
        f'contype="{CONTYPE}" conaffinity="{CONAFFINITY}" condim="3" group="{GEOM_GROUP}" '
        f'friction="{_num(friction)} 0.005 0.0001" rgba="{_vec(rgba)}"'
    )


def box_geom_xml(box: Box, friction: float) -> str:
    """One ``<geom type="box">`` whose top face is ``box``'s top face."""
    rgba = RGBA_STONE if box.kind == "stone" else RGBA_PLATFORM
    half = 0.5 * box.height_m
    pos = (box.center_xy[0], box.center_xy[1], box.top_z - half)
    size = (0.5 * box.size_xy[0], 0.5 * box.size_xy[1], half)
    quat = (math.cos(0.5 * box.yaw_rad), 0.0, 0.0, math.sin(0.5 * box.yaw_rad))
    return (
        f'<geom name="{box.name}" type="box" pos="{_vec(pos)}" size="{_vec(size)}" '
        f'quat="{_vec(quat)}" {_common(friction, rgba)}/>'
    )


def plane_geom_xml(
    bounds_xy: tuple[float, float, float, float], z: float, friction: float, ground: bool
) -> str:
    """The floor plane named ``"floor"`` at height ``z`` over ``bounds_xy`` (x0, x1, y0, y1).

    MuJoCo collides with a plane everywhere, but renders it and casts rays onto it only
    inside its size, i.e. inside ``bounds_xy``.
    """
    x0, x1, y0, y1 = bounds_xy
    pos = (0.5 * (x0 + x1), 0.5 * (y0 + y1), z)
    size = (0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.1)
    rgba = RGBA_GROUND if ground else RGBA_PIT
    return (
        f'<geom name="{FLOOR_GEOM_NAME}" type="plane" pos="{_vec(pos)}" size="{_vec(size)}" '
        f"{_common(friction, rgba)}/>"
    )


def slope_geom_xml(box: Box, slope_rad: float, friction: float) -> str:
    """One tilted ``<geom type="box">`` whose top face is the plane
    z = ``box.top_z`` + x·tan(``slope_rad``) over ``box``'s footprint (its xy projection).

    The box is pitched about world y so that its top face rises along +x, and is
    ``box.height_m`` thick perpendicular to that face. Its +x end face leans out beyond the
    footprint's +x edge (by ``height_m``·sin(slope_rad)), below the top face; its side
    faces are vertical. ``box.yaw_rad`` must be 0 (the slope rises along world x).
    """
    if box.yaw_rad != 0.0:
        raise ConfigError(f"slope box {box.name!r}: yaw_rad={box.yaw_rad!r}, allowed 0")
    c, s = math.cos(slope_rad), math.sin(slope_rad)
    half_t = 0.5 * box.height_m
    cx, cy = box.center_xy
    top_center_z = box.top_z + cx * math.tan(slope_rad)
    # Centre = top-face centre minus half the thickness along the face normal (-s, 0, c).
    pos = (cx + half_t * s, cy, top_center_z - half_t * c)
    size = (0.5 * box.size_xy[0] / c, 0.5 * box.size_xy[1], half_t)
    # Rotation about +y by -slope_rad maps the box's x axis to (cos, 0, sin): uphill along +x.
    quat = (math.cos(0.5 * slope_rad), 0.0, -math.sin(0.5 * slope_rad), 0.0)
    return (
        f'<geom name="{box.name}" type="box" pos="{_vec(pos)}" size="{_vec(size)}" '
        f'quat="{_vec(quat)}" {_common(friction, RGBA_GROUND)}/>'
    )
