"""Scripted walks for the perception tests and benchmark (test helper).

The A1 in its nominal standing pose glides along +x at a fixed height (no physics: the
trunk is placed kinematically each frame), ray-cast depth frames
(:mod:`tests.perception.raycast`) are turned into world points with the *true* pose and
fused into one :class:`ElevationMap` per sensing variant (noise-free, noisy, noisy with
outliers), all from the same ray casts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from stepstone.perception import (
    BasePose,
    CameraExtrinsics,
    ElevationMap,
    ElevationMapConfig,
    FusionStats,
    PointCloud,
    camera_points_to_world,
)
from stepstone.robot import a1
from stepstone.sim.world import World
from stepstone.terrain import Terrain, TerrainConfig, make_terrain
from tests.perception.raycast import cast_depth, range_variance, set_trunk_pose

FloatArray = NDArray[np.float64]
SIGMA0_M, SIGMA2_PER_M = 0.001, 0.0025  # depth noise σ(d) = σ0 + σ2 d²


@dataclass
class Walk:
    """The maps after a walk and what was fed to them."""

    terrain: Terrain
    maps: dict[str, ElevationMap]
    pose: BasePose
    stats: dict[str, list[FusionStats]] = field(default_factory=dict)
    n_outliers: int = 0
    cam_poses: list[tuple[FloatArray, FloatArray]] = field(default_factory=list)
    image_size: tuple[int, int] = (0, 0)
    fovy_deg: float = 0.0


def add_noise(
    points_cam: FloatArray, rng: np.random.Generator, dropout: float
) -> tuple[FloatArray, FloatArray]:
    """Depth noise N(0, σ(d)²) along each ray, a fraction ``dropout`` of pixels dropped;
    returns the points and the model's variance along the ray."""
    pts = points_cam[rng.random(points_cam.shape[0]) >= dropout]
    depth = -pts[:, 2]
    sigma = SIGMA0_M + SIGMA2_PER_M * depth**2
    pts = pts * ((depth + rng.normal(size=depth.size) * sigma) / depth)[:, None]
    return pts, range_variance(pts, SIGMA0_M, SIGMA2_PER_M)


def walk(
    kind: str,
    seed: int = 0,
    distance_m: float = 1.2,
    step_m: float = 0.02,
    width: int = 212,
    height: int = 120,
    variants: tuple[str, ...] = ("clean", "noisy"),
    outlier_fraction: float = 0.05,
    map_config: ElevationMapConfig | None = None,
) -> Walk:
    """Walk ``distance_m`` from the spawn point in steps of ``step_m`` (one frame each);
    variants: ``clean`` (exact points), ``noisy`` (σ(d) noise, 1 % dropouts),
    ``outliers`` (noisy plus, for a random ``outlier_fraction`` of the points, a copy
    moved by U(-0.3, 0.3) m in z; ``Walk.n_outliers`` counts those inside the map)."""
    terrain = make_terrain(TerrainConfig(kind=kind, seed=seed))
    world = World(terrain)
    ext = CameraExtrinsics.from_mujoco(world.model)
    rng = np.random.default_rng(seed)
    maps = {v: ElevationMap(map_config) for v in variants}
    result = Walk(terrain, maps, BasePose(np.eye(3), np.zeros(3), np.zeros((6, 6))))
    result.stats = {v: [] for v in variants}
    result.image_size = (width, height)
    result.fovy_deg = float(world.model.cam_fovy[world.model.camera("depth_camera").id])
    n = round(distance_m / step_m) + 1
    for k in range(n):
        set_trunk_pose(world, (k * step_m, 0.0, a1.NOMINAL_STANDING_HEIGHT_M))
        pose = BasePose.from_ground_truth(world.ground_truth().base)
        clean = cast_depth(world, width, height)
        result.cam_poses.append((clean.cam_pos_world, clean.cam_R_world))
        noisy_pts, noisy_var = add_noise(clean.points_cam, rng, 0.01)
        for v in variants:
            if v == "clean":
                cloud = camera_points_to_world(clean.points_cam, clean.var_range_m2, ext, pose)
            else:
                cloud = camera_points_to_world(noisy_pts, noisy_var, ext, pose)
            maps[v].move_with(pose)
            if v == "outliers":  # extra points: copies of 5 % of them, moved in z
                hit = np.flatnonzero(rng.random(len(cloud)) < outlier_fraction)
                extra = cloud.xyz_world[hit].copy()
                extra[:, 2] += rng.uniform(-0.3, 0.3, hit.size)
                inside = maps[v].geometry.cell_index(extra[:, :2])[2]
                result.n_outliers += int(inside.sum())
                var_xy = cloud.var_xy_m2
                cloud = PointCloud(
                    np.vstack([cloud.xyz_world, extra]),
                    np.concatenate([cloud.var_z_m2, cloud.var_z_m2[hit]]),
                    None if var_xy is None else np.concatenate([var_xy, var_xy[hit]]),
                )
            result.stats[v].append(maps[v].integrate(cloud))
        result.pose = pose
    return result
