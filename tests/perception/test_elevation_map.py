"""The elevation map: memory of cells out of view, motion noise, queries, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stepstone.errors import ConfigError, SensorError
from stepstone.perception import (
    BasePose,
    CameraExtrinsics,
    ElevationMap,
    ElevationMapConfig,
    PointCloud,
    camera_points_to_world,
)
from stepstone.robot import a1
from stepstone.sim.world import World
from stepstone.terrain import TerrainConfig, make_terrain
from tests.perception.metrics import union_steppable
from tests.perception.raycast import cast_depth, set_trunk_pose


def _pose(x: float, yaw: float = 0.0) -> BasePose:
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return BasePose(R, np.array([x, 0.0, a1.NOMINAL_STANDING_HEIGHT_M]), np.zeros((6, 6)))


def test_map_keeps_a_stone_it_no_longer_sees() -> None:
    terrain = make_terrain(TerrainConfig(kind="aligned", seed=4))
    world = World(terrain)
    ext = CameraExtrinsics.from_mujoco(world.model)
    cfg = ElevationMapConfig()
    emap = ElevationMap(cfg)
    for _ in range(3):  # observe from the spawn point
        set_trunk_pose(world, (0.0, 0.0, a1.NOMINAL_STANDING_HEIGHT_M))
        pose = BasePose.from_ground_truth(world.ground_truth().base)
        d = cast_depth(world, 212, 120)
        emap.update(camera_points_to_world(d.points_cam, d.var_range_m2, ext, pose), pose)
    behind = np.array([[-0.5, 0.0, 0.0], [-0.3, 0.1, 0.0]])  # e.g. felt by the feet
    emap.integrate(PointCloud(behind, np.full(2, 1e-6)))
    before = emap.snapshot()
    g0 = before.geometry
    tops = union_steppable(terrain, g0, (0.02,))[0] & before.known
    cx0 = g0.centers_xy()[..., 0]
    tops &= (cx0 > 0.25) & (cx0 < 0.95)  # seen by the camera; behind its view after the walk
    assert tops.sum() > 300
    xy = g0.centers_xy()[tops]
    h0, v0 = emap.height_at(xy), emap.variance_at(xy)
    np.testing.assert_allclose(h0, terrain.top_height(xy), atol=1e-9)
    # Walk 1 m forward in 5 cm steps, fusing only what the camera sees from there on.
    cleared = 0
    for k in range(1, 21):
        set_trunk_pose(world, (0.05 * k, 0.0, a1.NOMINAL_STANDING_HEIGHT_M))
        pose = BasePose.from_ground_truth(world.ground_truth().base)
        cleared += emap.move_with(pose)
        if k == 20:
            d = cast_depth(world, 212, 120)
            stats = emap.integrate(camera_points_to_world(d.points_cam, d.var_range_m2, ext, pose))
            assert stats.n_accepted > 1000
    g1 = emap.geometry
    assert g1.origin_xy[0] - g0.origin_xy[0] == pytest.approx(1.0)
    assert g1.extent[0] < xy[:, 0].min()  # still inside the window, now behind the robot
    np.testing.assert_allclose(emap.height_at(xy), h0, atol=1e-12)
    np.testing.assert_allclose(emap.variance_at(xy), v0 + cfg.motion_noise_m2_per_m * 1.0)
    # Only the cells that left the window (1 m of rows) were cleared, those behind with them.
    assert cleared == round(1.0 / cfg.resolution_m) * cfg.shape[1]
    assert np.isfinite(before.height_at(behind[:, :2])).all()
    assert np.isnan(emap.height_at(behind[:, :2])).all()


def test_variance_grows_with_translation_and_rotation() -> None:
    cfg = ElevationMapConfig(motion_noise_m2_per_m=2e-4, motion_noise_m2_per_rad=5e-4)
    emap = ElevationMap(cfg)
    xy = np.array([[0.3, 0.1], [0.5, -0.2]])
    emap.update(PointCloud(np.c_[xy, [0.0, 0.0]], np.full(2, 1e-6)), _pose(0.0))
    v0 = emap.variance_at(xy)
    emap.move_with(_pose(0.1, yaw=0.2))
    np.testing.assert_allclose(emap.variance_at(xy), v0 + 2e-4 * 0.1 + 5e-4 * 0.2)
    emap.move_with(_pose(0.1, yaw=0.2))  # no motion, no noise
    np.testing.assert_allclose(emap.variance_at(xy), v0 + 2e-4 * 0.1 + 5e-4 * 0.2)


def test_a_trot_s_sway_adds_no_motion_noise() -> None:
    # 20 s of a trot in place at 15 Hz: the trunk bobs ±1 cm, rocks ±3° in roll and pitch,
    # wobbles ±2° in yaw and sways ±1 cm sideways — none of it is travel (the frame-by-
    # frame 3-D path of it is metres and radians). Then 0.5 m of walking forward adds
    # its 0.5 m (counted in steps of motion_noise_step_m, so up to one step short).
    cfg = ElevationMapConfig()
    emap = ElevationMap(cfg)
    xy = np.array([[0.31, 0.11], [0.51, -0.21]])  # cell centres, not their corners
    emap.update(PointCloud(np.c_[xy, [0.0, 0.0]], np.full(2, 1e-6)), _pose(0.0))
    v0 = emap.variance_at(xy)
    assert np.isfinite(v0).all()
    for k in range(300):
        phase = 2 * math.pi * 2.5 * k / 15.0 + 0.7 * k  # 2.5 Hz steps, aliased by 15 Hz
        roll, pitch, yaw = 0.05 * math.sin(phase), 0.05 * math.cos(phase), 0.035 * math.sin(k)
        R = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()
        p = np.array([0.0, 0.01 * math.sin(1.3 * k), 0.3 + 0.01 * math.cos(phase)])
        emap.move_with(BasePose(R, p, np.zeros((6, 6))))
    np.testing.assert_allclose(emap.variance_at(xy), v0)
    for k in range(1, 51):
        emap.move_with(_pose(0.01 * k))
    added = float(emap.variance_at(xy)[0] - v0[0])
    per_m = cfg.motion_noise_m2_per_m
    assert 0.5 * per_m - cfg.motion_noise_step_m * per_m - 1e-12 <= added <= 0.5 * per_m + 1e-12


def test_cells_whose_variance_grows_too_large_are_forgotten() -> None:
    emap = ElevationMap(ElevationMapConfig(max_variance_m2=1e-4, motion_noise_m2_per_m=1e-3))
    xy = np.array([[0.5, 0.0]])
    emap.update(PointCloud(np.array([[0.5, 0.0, 0.1]]), np.array([1e-6])), _pose(0.0))
    emap.move_with(_pose(0.05))
    assert np.isfinite(emap.height_at(xy)).all()
    emap.move_with(_pose(0.2))
    assert np.isnan(emap.height_at(xy)).all() and np.isinf(emap.variance_at(xy)).all()


def test_queries_and_snapshot_agree_and_the_window_follows_the_robot() -> None:
    emap = ElevationMap(ElevationMapConfig(resolution_m=0.02, length_x_m=1.0, length_y_m=0.6))
    rng = np.random.default_rng(0)
    pose = _pose(2.0, yaw=math.pi / 2)  # facing +y: the window is centred 0.4 m to the left
    g = emap.geometry
    emap.move_with(pose)
    g = emap.geometry
    assert g.shape == (50, 30)
    cx, cy = 0.5 * (g.extent[0] + g.extent[1]), 0.5 * (g.extent[2] + g.extent[3])
    assert (cx, cy) == pytest.approx((2.0, 0.4), abs=0.011)
    xy = rng.uniform([g.extent[0], g.extent[2]], [g.extent[1], g.extent[3]], size=(500, 2))
    z = rng.normal(size=500) * 0.01
    emap.integrate(PointCloud(np.c_[xy, z], np.full(500, 1e-4)))
    snap = emap.snapshot()
    centers = g.centers_xy()
    np.testing.assert_array_equal(emap.height_at(centers), snap.height)
    np.testing.assert_array_equal(emap.variance_at(centers), snap.variance)
    np.testing.assert_array_equal(snap.known, np.isfinite(snap.height))
    np.testing.assert_array_equal(snap.height_at(centers), snap.height)
    far = np.array([[10.0, 10.0]])
    assert np.isnan(emap.height_at(far)).all() and np.isinf(emap.variance_at(far)).all()
    with pytest.raises(ValueError):
        snap.height[0, 0] = 1.0  # read-only views
    emap.reset()
    assert not emap.snapshot().known.any()


def test_bad_queries_and_points_raise() -> None:
    emap = ElevationMap()
    with pytest.raises(SensorError):
        emap.height_at(np.array([np.nan, 0.0]))
    with pytest.raises(SensorError):
        emap.variance_at(np.zeros(3))
    with pytest.raises(SensorError):
        PointCloud(np.array([[0.0, 0.0, np.inf]]), np.ones(1))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"resolution_m": 0.0},
        {"resolution_m": float("nan")},
        {"length_x_m": 0.05},
        {"mahalanobis_gate": 0.5},
        {"reinit_after_frames": 0},
        {"reinit_after_frames": 2.5},
        {"motion_noise_m2_per_m": -1.0},
        {"center_offset_body_m": (0.1,)},
        {"max_variance_m2": 0.0},
    ],
)
def test_bad_config_raises(kwargs: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        ElevationMapConfig(**kwargs)  # type: ignore[arg-type]
