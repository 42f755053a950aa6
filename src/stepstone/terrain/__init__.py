"""stepstone.terrain: seeded stepping-stone courses and their ground truth.

``make_terrain(TerrainConfig(kind=..., seed=...))`` gives a :class:`Terrain`: its boxes
(steppable top faces, all at z = 0 — except the extra ``slope`` kind, an inclined
plane for orientation tests), the pit floor height, ``is_steppable`` /
``top_height`` queries, the gaps along x, and ``mjcf()`` geoms for ``<worldbody>``.
``plot_terrain`` (in ``stepstone.terrain.plot``) draws it top-down;
``course_feasibility`` (in ``stepstone.terrain.feasibility``) says whether each foot line
can cross it keeping the edge margin, and the largest swing it needs. See
``stepstone.terrain.generators`` for how each kind is built.
"""

from stepstone.terrain.box import BOX_KINDS, Box
from stepstone.terrain.config import (
    ALL_TERRAIN_KINDS,
    BLOCK_LENGTH_M,
    BLOCK_WIDTH_M,
    NOMINAL_FOOT_Y_M,
    TERRAIN_KINDS,
    TerrainConfig,
)
from stepstone.terrain.feasibility import (
    CourseFeasibility,
    FootLineFeasibility,
    course_feasibility,
    shrunk_face_x_interval,
)
from stepstone.terrain.generators import make_terrain
from stepstone.terrain.mjcf import CONAFFINITY, CONTYPE, FLOOR_GEOM_NAME
from stepstone.terrain.plot import plot_terrain
from stepstone.terrain.terrain import Terrain

__all__ = [
    "ALL_TERRAIN_KINDS",
    "BLOCK_LENGTH_M",
    "BLOCK_WIDTH_M",
    "BOX_KINDS",
    "CONAFFINITY",
    "CONTYPE",
    "FLOOR_GEOM_NAME",
    "NOMINAL_FOOT_Y_M",
    "TERRAIN_KINDS",
    "Box",
    "CourseFeasibility",
    "FootLineFeasibility",
    "Terrain",
    "TerrainConfig",
    "course_feasibility",
    "make_terrain",
    "plot_terrain",
    "shrunk_face_x_interval",
]
