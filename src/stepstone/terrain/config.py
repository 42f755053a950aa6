"""Terrain configuration: one frozen dataclass with documented defaults and validation.

All lengths in metres, angles in radians except ``slope_deg`` (degrees, as a slope is
usually quoted; the name says so). World frame: z up, x forward (direction of travel), y
left. The robot spawns at world (0, 0) on the start platform, facing +x; every steppable
top face is at z = 0, except on ``slope``, whose inclined plane passes through z = 0 at
x = 0 and rises along +x.

``TERRAIN_KINDS`` are the paper's four kinds (the default set that campaigns, tests and
benchmarks sweep); ``ALL_TERRAIN_KINDS`` adds the kinds beyond the paper (``slope``) and
is what :class:`TerrainConfig` accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stepstone.errors import ConfigError, check_choice, check_fields, check_range

TERRAIN_KINDS: tuple[str, ...] = ("aligned", "staggered", "random", "flat")
"""The paper's terrain kinds (Sec. V), the default set to sweep."""
ALL_TERRAIN_KINDS: tuple[str, ...] = (*TERRAIN_KINDS, "slope")
"""Every kind :func:`make_terrain` builds: the paper's four plus ``slope``."""

BLOCK_LENGTH_M = 0.1524
"""Short side of the paper's 6 × 16 inch concrete block (6 in), m."""
BLOCK_WIDTH_M = 0.4064
"""Long side of the block (16 in), m."""
NOMINAL_FOOT_Y_M = 0.13
"""Lateral distance of the A1's feet from its centre line in a nominal trot, m."""
START_BACK_X_MAX_M = -0.6
"""The start platform's back edge is at or behind this x (so it covers the spawn stance)."""

_MAX_SEED = 2**63 - 1


def _check_int(name: str, value: object, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name}={value!r} is not an int: allowed integers in [{low}, {high}]")
    if not (low <= value <= high):
        raise ConfigError(f"{name}={value!r} is out of range: allowed [{low}, {high}]")
    return value


@dataclass(frozen=True)
class TerrainConfig:
    """Parameters of one seeded stepping-stone course.

    Attributes:
        kind: ``"aligned"`` (one block per row, long side across, left and right legs see
            the same gaps), ``"staggered"`` (a left lane y > 0 and a right lane y < 0 with
            independent gaps), ``"random"`` (rows of blocks in random orientation with
            random lateral offsets), ``"flat"`` (the ground alone) or ``"slope"`` (an
            inclined plane rising along +x, not one of the paper's kinds).
        seed: seed of ``numpy.random.default_rng``; same seed ⇒ identical terrain. ≥ 0.
        gap_min_m: smallest gap between consecutive blocks along x, m. Allowed [0, 0.5].
        gap_max_m: largest gap, m. Allowed [0, 0.5] and ≥ ``gap_min_m``. Gaps are drawn
            uniformly from [gap_min_m, gap_max_m] (the paper: 7–18 cm).
        n_stones: number of rows of stones (per lane for staggered). Allowed [1, 200].
        block_length_m: the block's short side (6 in), m. Allowed [0.05, 1].
        block_width_m: the block's long side (16 in), m. Allowed [0.05, 2].
        block_height_m: height of every block and platform box, m. Allowed [0.02, 2].
        pit_depth_m: depth of the pit floor below the top faces, m; ``None`` means
            ``block_height_m`` (the blocks stand on the floor). Allowed [0.1, 5].
        start_front_x_m: x of the start platform's front edge (where the first gap
            begins), m. Allowed [0.35, 5].
        start_length_m: length of the start platform along x, m; its back edge
            ``start_front_x_m - start_length_m`` must be ≤ -0.6. Allowed [0.95, 20].
        goal_length_m: length of the goal platform along x, m. Allowed [1, 20].
        platform_width_m: width (along y) of the start and goal platforms, centred on
            y = 0, m. Allowed [1, 10].
        lateral_offset_max_m: largest lateral offset of a block in ``random``, m.
            Allowed [0, 0.1].
        random_along_prob: probability that a ``random`` row is a pair of blocks with the
            long side along x (else one block with the long side across). Allowed [0, 1].
        flat_length_m: for ``flat`` and ``slope``, the x at which the goal region begins
            (the goal distance from the spawn point, measured horizontally), m.
            Allowed [0.5, 100].
        slope_deg: for ``slope``, the inclination of the plane (rising along +x), degrees.
            Allowed [0, 30]; ignored by the other kinds.
        friction: sliding friction coefficient of every terrain geom. Allowed [0.05, 2].
    """

    kind: str = "aligned"
    seed: int = 0
    gap_min_m: float = 0.07
    gap_max_m: float = 0.18
    n_stones: int = 8
    block_length_m: float = BLOCK_LENGTH_M
    block_width_m: float = BLOCK_WIDTH_M
    block_height_m: float = 0.2
    pit_depth_m: float | None = None
    start_front_x_m: float = 0.35
    start_length_m: float = 1.0
    goal_length_m: float = 1.5
    platform_width_m: float = 1.0
    lateral_offset_max_m: float = 0.08
    random_along_prob: float = 0.5
    flat_length_m: float = 3.0
    friction: float = 0.8
    slope_deg: float = 15.0

    def __post_init__(self) -> None:
        check_fields(self)
        check_choice("kind", self.kind, ALL_TERRAIN_KINDS)
        _check_int("seed", self.seed, 0, _MAX_SEED)
        check_range("gap_min_m", self.gap_min_m, 0.0, 0.5)
        check_range("gap_max_m", self.gap_max_m, 0.0, 0.5)
        if self.gap_min_m > self.gap_max_m:
            raise ConfigError(
                f"gap_min_m={self.gap_min_m!r} > gap_max_m={self.gap_max_m!r}: "
                "allowed gap_min_m <= gap_max_m"
            )
        _check_int("n_stones", self.n_stones, 1, 200)
        check_range("block_length_m", self.block_length_m, 0.05, 1.0)
        check_range("block_width_m", self.block_width_m, 0.05, 2.0)
        check_range("block_height_m", self.block_height_m, 0.02, 2.0)
        if self.pit_depth_m is not None:
            check_range("pit_depth_m", self.pit_depth_m, 0.1, 5.0)
        check_range("start_front_x_m", self.start_front_x_m, 0.35, 5.0)
        check_range("start_length_m", self.start_length_m, 0.95, 20.0)
        if self.start_front_x_m - self.start_length_m > START_BACK_X_MAX_M:
            raise ConfigError(
                f"start_length_m={self.start_length_m!r} is too short for "
                f"start_front_x_m={self.start_front_x_m!r}: allowed start_length_m >= "
                f"{self.start_front_x_m - START_BACK_X_MAX_M:.4g} (back edge at x <= -0.6)"
            )
        check_range("goal_length_m", self.goal_length_m, 1.0, 20.0)
        check_range("platform_width_m", self.platform_width_m, 1.0, 10.0)
        check_range("lateral_offset_max_m", self.lateral_offset_max_m, 0.0, 0.1)
        check_range("random_along_prob", self.random_along_prob, 0.0, 1.0)
        check_range("flat_length_m", self.flat_length_m, 0.5, 100.0)
        check_range("friction", self.friction, 0.05, 2.0)
        check_range("slope_deg", self.slope_deg, 0.0, 30.0)

    @property
    def pit_depth(self) -> float:
        """Depth of the pit floor below the top faces, m (``pit_depth_m`` resolved)."""
        return self.block_height_m if self.pit_depth_m is None else float(self.pit_depth_m)

    @property
    def slope_rad(self) -> float:
        """Inclination of the ``slope`` plane, rad (``slope_deg`` in radians)."""
        return math.radians(self.slope_deg)

    @property
    def start_back_x(self) -> float:
        """x of the start platform's back edge, m."""
        return self.start_front_x_m - self.start_length_m
