"""Seeded generators of the paper's terrains (Agrawal et al. 2022, Sec. V).

Every course is made of the paper's 6 × 16 inch concrete blocks (``block_length_m`` ×
``block_width_m`` top face, ``block_height_m`` tall). All top faces are at z = 0; the
pit floor is a plane at z = -pit_depth (default -block_height_m, the blocks stand on
it). The start platform's top face spans x ∈ [start_front_x_m - start_length_m,
start_front_x_m] (default [-0.65, 0.35]), y ∈ ±platform_width_m / 2 (default ±0.5);
the robot spawns at (0, 0) on it, facing +x. The first gap begins at its front edge.
After the last stone and one more gap the goal platform spans x ∈ [goal_x, goal_x +
goal_length_m] with the same width. Every gap along x is drawn uniformly from
[gap_min_m, gap_max_m].

Kinds:

``aligned``
    One row = one block with its long side across (along world y), centred on y = 0
    (it covers y ∈ ±0.2032, the A1's feet are at y ≈ ±0.13). ``n_stones`` rows with
    ``n_stones + 1`` gaps; left and right legs see the same gaps. Names ``stone_007``.

``staggered``
    Two lanes of ``n_stones`` blocks each, long side across: the left lane tiles
    y ∈ [0, block_width_m] (names ``stone_007_L``), the right lane y ∈ [-block_width_m,
    0] (``stone_007_R``), so the left feet (y ≈ +0.13) step on the left lane and the
    right feet on the right lane. One lane's ``n_stones + 1`` gaps are drawn
    independently and uniformly; the other lane's gaps are drawn in a random order,
    each uniformly from the part of [gap_min_m, gap_max_m] that still lets the lane's
    gaps add up to the first lane's total, so that both lanes end at the same goal
    platform with every gap (the last included) inside the range. Which lane is drawn
    freely is itself random. Left and right step lengths therefore differ.

``random``
    ``n_stones`` rows along x, each row separated from the previous one by a gap in the
    range. A row is, with probability ``random_along_prob``, a pair of blocks with the
    long side along x (yaw = π/2; row length block_width_m), one per side, whose
    centres sit at |y| = 0.13 + u, u ~ U[-lateral_offset_max_m, lateral_offset_max_m]
    drawn per side and clipped so that the block stays on its own side of y = 0 (names
    ``stone_007_L``/``_R``); otherwise one block with the long side across (yaw = 0; row
    length block_length_m) shifted laterally by u ~ U[-lateral_offset_max_m,
    lateral_offset_max_m] (name ``stone_007``). Crossability: in every row each side
    offers a face whose 5 cm edge-margin strip lies within lateral_offset_max_m - 0.023 m
    (default 5.7 cm) of the nominal foot line y = ±0.13, so a trotting A1 crosses with
    lateral foot adjustments of a few centimetres, but must make them. The gaps (for
    ``Terrain.gaps_x``) are the x-intervals between consecutive rows.

``flat``
    The ground alone: one ``floor`` box (and the plane at z = 0) spanning x ∈
    [start_front_x_m - start_length_m, flat_length_m + goal_length_m], y ∈
    ±platform_width_m / 2; ``goal_x = flat_length_m``; ``floor_z = 0``.

``slope``
    An inclined plane z = x·tan(slope_deg) rising along +x, through z = 0 at the spawn
    point: the robot starts on the slope itself (no level platform). One ``floor`` box
    named ``slope`` holds its footprint, x ∈ [start_front_x_m - start_length_m,
    flat_length_m + goal_length_m], y ∈ ±platform_width_m / 2, with ``top_z = 0`` (the
    height at x = 0) and ``Terrain.slope_rad`` the tilt; in MuJoCo it is a tilted box
    ``block_height_m`` thick. ``goal_x = flat_length_m`` (horizontal distance up the
    slope); the ground plane, ``floor_z``, is ``block_height_m`` below the slope's low
    (-x) edge, so the ramp stands on it there as the stones stand on the pit floor (and
    at 0° the plane does not coincide with the face).
    Nothing is random.

Randomness only through ``numpy.random.default_rng(config.seed)``: the same config gives
the same Terrain, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from stepstone.terrain.box import Box
from stepstone.terrain.config import NOMINAL_FOOT_Y_M, TerrainConfig
from stepstone.terrain.terrain import Terrain

_TOP_Z = 0.0


def _stone(cfg: TerrainConfig, name: str, x: float, y: float, yaw: float) -> Box:
    return Box(
        name=name,
        kind="stone",
        center_xy=(x, y),
        size_xy=(cfg.block_length_m, cfg.block_width_m),
        yaw_rad=yaw,
        top_z=_TOP_Z,
        height_m=cfg.block_height_m,
    )


def _platform(cfg: TerrainConfig, name: str, x0: float, x1: float) -> Box:
    return Box(
        name=name,
        kind=name,
        center_xy=(0.5 * (x0 + x1), 0.0),
        size_xy=(x1 - x0, cfg.platform_width_m),
        yaw_rad=0.0,
        top_z=_TOP_Z,
        height_m=cfg.block_height_m,
    )


def gaps_with_sum(
    rng: np.random.Generator, n: int, total: float, low: float, high: float
) -> NDArray[np.float64]:
    """``n`` values in [low, high] adding up to ``total`` (which must lie in
    [n·low, n·high]): in a random order, each drawn uniformly from the sub-interval that
    keeps the remaining total reachable; the last takes what is left."""
    gaps = np.empty(n)
    remaining = total
    order = rng.permutation(n)
    for k, idx in enumerate(order):
        rest = n - k - 1
        if rest == 0:
            gaps[idx] = min(max(remaining, low), high)
            break
        a = max(low, remaining - rest * high)
        b = min(high, remaining - rest * low)
        gaps[idx] = min(max(rng.uniform(a, max(a, b)), low), high)  # clip: rounding
        remaining -= gaps[idx]
    return gaps


def _lane(
    cfg: TerrainConfig, gaps: NDArray[np.float64], y: float, suffix: str
) -> tuple[list[Box], float]:
    """Blocks (long side across) at lateral centre ``y`` separated by ``gaps[:-1]``;
    returns them and the x where the last gap ends."""
    stones: list[Box] = []
    x = cfg.start_front_x_m
    for i, gap in enumerate(gaps[:-1]):
        x0 = x + float(gap)
        stones.append(_stone(cfg, f"stone_{i:03d}{suffix}", x0 + 0.5 * cfg.block_length_m, y, 0.0))
        x = x0 + cfg.block_length_m
    return stones, x + float(gaps[-1])


def _aligned(cfg: TerrainConfig, rng: np.random.Generator) -> tuple[list[Box], float]:
    gaps = rng.uniform(cfg.gap_min_m, cfg.gap_max_m, size=cfg.n_stones + 1)
    return _lane(cfg, gaps, 0.0, "")


def _staggered(cfg: TerrainConfig, rng: np.random.Generator) -> tuple[list[Box], float]:
    n = cfg.n_stones + 1
    free = rng.uniform(cfg.gap_min_m, cfg.gap_max_m, size=n)
    tied = gaps_with_sum(rng, n, float(free.sum()), cfg.gap_min_m, cfg.gap_max_m)
    gaps_left, gaps_right = (free, tied) if rng.random() < 0.5 else (tied, free)
    half = 0.5 * cfg.block_width_m
    left, goal_x = _lane(cfg, gaps_left, half, "_L")
    right, _ = _lane(cfg, gaps_right, -half, "_R")
    stones = sorted(left + right, key=lambda b: (b.center_xy[0], b.name))
    return stones, goal_x


def _random(cfg: TerrainConfig, rng: np.random.Generator) -> tuple[list[Box], float]:
    omax = cfg.lateral_offset_max_m
    half_short = 0.5 * cfg.block_length_m
    y_lo = max(NOMINAL_FOOT_Y_M - omax, half_short)
    y_hi = max(NOMINAL_FOOT_Y_M + omax, half_short)
    stones: list[Box] = []
    x = cfg.start_front_x_m
    for i in range(cfg.n_stones):
        x0 = x + float(rng.uniform(cfg.gap_min_m, cfg.gap_max_m))
        if rng.random() < cfg.random_along_prob:
            row_len = cfg.block_width_m
            xc = x0 + 0.5 * row_len
            for suffix, sign in (("_L", 1.0), ("_R", -1.0)):
                y = sign * float(rng.uniform(y_lo, y_hi))
                stones.append(_stone(cfg, f"stone_{i:03d}{suffix}", xc, y, 0.5 * math.pi))
        else:
            row_len = cfg.block_length_m
            y = float(rng.uniform(-omax, omax))
            stones.append(_stone(cfg, f"stone_{i:03d}", x0 + 0.5 * row_len, y, 0.0))
        x = x0 + row_len
    return stones, x + float(rng.uniform(cfg.gap_min_m, cfg.gap_max_m))


def _flat(cfg: TerrainConfig) -> Terrain:
    x0, x1 = cfg.start_back_x, cfg.flat_length_m + cfg.goal_length_m
    floor = Box(
        name="floor",
        kind="floor",
        center_xy=(0.5 * (x0 + x1), 0.0),
        size_xy=(x1 - x0, cfg.platform_width_m),
        yaw_rad=0.0,
        top_z=_TOP_Z,
        height_m=0.0,
    )
    return Terrain(
        config=cfg, boxes=(floor,), floor_z=_TOP_Z, goal_x=cfg.flat_length_m, length_x=x1
    )


def _slope(cfg: TerrainConfig) -> Terrain:
    x0, x1 = cfg.start_back_x, cfg.flat_length_m + cfg.goal_length_m
    slope = Box(
        name="slope",
        kind="floor",
        center_xy=(0.5 * (x0 + x1), 0.0),
        size_xy=(x1 - x0, cfg.platform_width_m),
        yaw_rad=0.0,
        top_z=_TOP_Z,
        height_m=cfg.block_height_m,
    )
    return Terrain(
        config=cfg,
        boxes=(slope,),
        floor_z=_TOP_Z + x0 * math.tan(cfg.slope_rad) - cfg.block_height_m,
        goal_x=cfg.flat_length_m,
        length_x=x1,
        slope_rad=cfg.slope_rad,
    )


def make_terrain(config: TerrainConfig) -> Terrain:
    """Build the course ``config`` describes; the same config gives an identical Terrain."""
    if config.kind == "flat":
        return _flat(config)
    if config.kind == "slope":
        return _slope(config)
    rng = np.random.default_rng(config.seed)
    build = {"aligned": _aligned, "staggered": _staggered, "random": _random}[config.kind]
    stones, goal_x = build(config, rng)
    start = _platform(config, "start", config.start_back_x, config.start_front_x_m)
    length_x = goal_x + config.goal_length_m
    goal = _platform(config, "goal", goal_x, length_x)
    return Terrain(
        config=config,
        boxes=(start, *stones, goal),
        floor_z=_TOP_Z - config.pit_depth,
        goal_x=goal_x,
        length_x=length_x,
    )
