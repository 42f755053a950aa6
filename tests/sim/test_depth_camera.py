"""The depth camera: rendered vs ray-cast depth, back-projection onto the true terrain,
exact depth on an analytic plane, coverage, rate and latency, and clear errors."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stepstone.errors import ConfigError, SensorError
from stepstone.robot import mjcf
from stepstone.sim.depth_camera import (
    CameraIntrinsics,
    DepthCamera,
    DepthCameraConfig,
    DepthImage,
    camera_frame_points,
    to_world,
)
from stepstone.sim.depth_noise import DepthNoiseConfig
from stepstone.sim.world import World
from stepstone.terrain import Terrain, TerrainConfig, make_terrain

SMALL = {"width": 212, "height": 120}
EXACT = DepthNoiseConfig.noise_free()


def exact_config(backend: str, **kwargs: object) -> DepthCameraConfig:
    base: dict[str, object] = dict(SMALL, backend=backend, noise=EXACT, robot_mask=True)
    base.update(min_range_m=0.02)  # also compare the (very near) hip cylinders
    base.update(kwargs)
    return DepthCameraConfig(**base)  # type: ignore[arg-type]


def make_camera(world: World, config: DepthCameraConfig) -> DepthCamera:
    if config.backend != "render":
        return DepthCamera(world, config)
    try:
        return DepthCamera(world, config)
    except ConfigError as exc:
        pytest.skip(f"offscreen rendering (EGL/OSMesa) unavailable here: {exc}")


@pytest.fixture(scope="module")
def aligned_world() -> World:
    return World(make_terrain(TerrainConfig(kind="aligned", seed=3)))


@pytest.fixture(scope="module")
def flat_world() -> World:
    return World(make_terrain(TerrainConfig(kind="flat", seed=0)))


@pytest.fixture(scope="module")
def pair(aligned_world: World) -> Iterator[tuple[DepthImage, DepthImage]]:
    """Noise-free images of the A1 standing on an aligned course: (render, raycast)."""
    render = make_camera(aligned_world, exact_config("render"))
    with render:
        yield render.capture(), DepthCamera(aligned_world, exact_config("raycast")).capture()


def test_intrinsics_follow_fovy_and_aspect() -> None:
    k = CameraIntrinsics.from_fovy(424, 240, 58.0)
    assert k.fy == pytest.approx(120.0 / math.tan(math.radians(29.0)))
    assert k.fx == k.fy and (k.cx, k.cy) == (211.5, 119.5)
    assert math.degrees(k.vfov_rad) == pytest.approx(58.0)
    assert math.degrees(k.hfov_rad) == pytest.approx(88.80, abs=0.01)  # D435: ~87 deg
    rays = k.rays()
    np.testing.assert_allclose(k.K @ rays[7, 300], [300, 7, 1])  # projects back to (u, v)


def test_render_and_raycast_agree(pair: tuple[DepthImage, DepthImage]) -> None:
    rendered, cast = pair
    assert rendered.T_world_camera is not None and cast.T_world_camera is not None
    np.testing.assert_allclose(rendered.T_world_camera, cast.T_world_camera, atol=1e-12)
    assert (rendered.valid == cast.valid).mean() >= 0.99
    both = rendered.valid & cast.valid
    assert both.mean() > 0.9
    diff = np.abs(rendered.depth_m - cast.depth_m)[both]
    assert np.median(diff) < 1e-3
    assert (diff < 0.01).mean() >= 0.99
    assert rendered.robot_mask is not None and cast.robot_mask is not None
    assert (rendered.robot_mask == cast.robot_mask).mean() >= 0.99


def off_edges(terrain: Terrain, xy: np.ndarray, margin_m: float = 0.01) -> np.ndarray:
    """Points whose surroundings (+-margin in x and y) all have the same top height."""
    h = terrain.top_height(xy)
    same = np.ones(len(xy), dtype=bool)
    for d in ([1, 0], [-1, 0], [0, 1], [0, -1]):
        same &= terrain.top_height(xy + margin_m * np.array(d)) == h
    return same


@pytest.mark.parametrize("which", [0, 1], ids=["render", "raycast"])
def test_back_projection_lands_on_true_surfaces(
    aligned_world: World, pair: tuple[DepthImage, DepthImage], which: int
) -> None:
    image = pair[which]
    assert image.robot_mask is not None
    p_world = to_world(camera_frame_points(image), image.T_world_camera)
    terrain = aligned_world.terrain
    not_robot = ~image.robot_mask[image.valid]
    keep = not_robot & off_edges(terrain, p_world[:, :2])
    assert keep.sum() > 0.5 * not_robot.sum()
    err = p_world[keep, 2] - terrain.top_height(p_world[keep, :2])
    assert np.abs(err).max() < 1e-3
    assert (p_world[keep, 2] < -0.1).any() and (p_world[keep, 2] > -0.01).any()  # pit and tops
    # The rest, near edges: on a top face, or on a box's vertical face (at an edge's x or y).
    rest = p_world[not_robot & ~keep]
    on_top = np.abs(rest[:, 2] - terrain.top_height(rest[:, :2])) < 1e-3
    edges_x = np.array([x for b in terrain.boxes for x in b.extent_x()])
    edges_y = np.array([y for b in terrain.boxes for y in b.extent_y()])
    at_x = np.abs(rest[:, :1] - edges_x).min(axis=1) < 1e-3
    at_y = np.abs(rest[:, 1:2] - edges_y).min(axis=1) < 1e-3
    between = (rest[:, 2] > terrain.floor_z - 1e-3) & (rest[:, 2] < 1e-3)
    assert (on_top | ((at_x | at_y) & between)).all()


@pytest.mark.parametrize("backend,tol_m", [("raycast", 1e-8), ("render", 3e-5)])
def test_exact_depth_on_analytic_plane(flat_world: World, backend: str, tol_m: float) -> None:
    # An arbitrary trunk pose; the camera recomputes kinematics itself (no mj_forward).
    R_wb = Rotation.from_euler("xyz", [0.1, 0.15, 0.3])
    p_wb = np.array([0.2, 0.1, 0.6])
    flat_world.data.qpos[:3] = p_wb
    flat_world.data.qpos[3:7] = np.roll(R_wb.as_quat(), 1)  # (x, y, z, w) -> (w, x, y, z)
    try:
        image = make_camera(flat_world, exact_config(backend)).capture()
    finally:
        flat_world.reset()
    # Camera pose from the MJCF's constants: OpenCV x = -body y, z pitched down.
    c, s = math.cos(mjcf.CAMERA_PITCH_DOWN_RAD), math.sin(mjcf.CAMERA_PITCH_DOWN_RAD)
    R_bc = np.array([[0, -1, 0], [-s, 0, -c], [c, 0, -s]], dtype=float).T
    R_wc = R_wb.as_matrix() @ R_bc
    p_wc = p_wb + R_wb.apply(mjcf.CAMERA_POS_BODY_M)
    assert image.T_world_camera is not None
    np.testing.assert_allclose(image.T_world_camera[:3, :3], R_wc, atol=1e-12)
    np.testing.assert_allclose(image.T_world_camera[:3, 3], p_wc, atol=1e-12)
    # Plane z = 0: pixel ray r (z = 1 in C) meets it at depth t = -p_z / (R r)_z.
    w = image.intrinsics.rays() @ R_wc.T
    with np.errstate(divide="ignore"):
        t = np.where(w[..., 2] < 0, -p_wc[2] / w[..., 2], np.inf)
    hit_xy = p_wc[:2] + t[..., None] * w[..., :2]
    x0, x1, y0, y1 = flat_world.terrain.bounds_xy()

    def within(margin_m: float) -> np.ndarray:
        x, y = hit_xy[..., 0], hit_xy[..., 1]
        lo_x, hi_x, lo_y, hi_y = x0 + margin_m, x1 - margin_m, y0 + margin_m, y1 - margin_m
        return (x > lo_x) & (x < hi_x) & (y > lo_y) & (y < hi_y)

    inside, outside = within(0.01), ~within(-0.01)
    assert image.robot_mask is not None
    check = inside & (t < 2.9) & ~image.robot_mask
    assert check.sum() > 2000 and image.valid[check].all()
    assert np.abs(image.depth_m[check] - t[check]).max() < tol_m
    assert not image.valid[outside & ~image.robot_mask].any()  # nothing else to see


def test_sees_ground_from_0p3_to_1p5_m_ahead(flat_world: World) -> None:
    image = DepthCamera(flat_world, exact_config("raycast", max_range_m=3.0)).capture()
    assert image.robot_mask is not None
    centre = np.zeros_like(image.valid)
    centre[:, [SMALL["width"] // 2 - 1, SMALL["width"] // 2]] = True  # the centre column
    ground = image.valid & ~image.robot_mask
    points = to_world(camera_frame_points(image), image.T_world_camera)[centre[image.valid]]
    np.testing.assert_allclose(points[:, 2], 0.0, atol=1e-9)
    ahead = points[:, 0] - flat_world.data.qpos[0]
    assert ground[centre].all()
    assert 0.25 <= ahead.min() <= 0.35 and 1.5 <= ahead.max() <= 1.8


def test_robot_hides_little_of_the_view_at_nominal_stance(flat_world: World) -> None:
    image = DepthCamera(
        flat_world, exact_config("raycast", **{"width": 53, "height": 30})
    ).capture()
    assert image.robot_mask is not None
    assert image.robot_mask.mean() < 0.02


def step_and_poll(
    world: World, camera: DepthCamera, seconds: float
) -> list[tuple[float, DepthImage]]:
    world.reset()
    camera.reset()
    p_cam: dict[float, np.ndarray] = {}
    out = []
    R = np.zeros(9)
    for _ in range(round(seconds / world.model.opt.timestep) + 1):
        mujoco.mju_quat2Mat(R, world.data.qpos[3:7])
        p_cam[world.t_s] = world.data.qpos[:3] + R.reshape(3, 3) @ mjcf.CAMERA_POS_BODY_M
        image = camera.poll()
        if image is not None:
            out.append((world.t_s, image))
            assert image.T_world_camera is not None
            np.testing.assert_allclose(image.T_world_camera[:3, 3], p_cam[image.t_s], atol=1e-9)
        world.step(np.zeros(12))  # the unpowered robot sags: the camera moves
    return out


def test_poll_rate_is_30_hz_of_sim_time(flat_world: World) -> None:
    cfg = DepthCameraConfig(width=16, height=12, backend="raycast")
    camera = DepthCamera(flat_world, cfg)
    assert camera.is_due(0.0)
    got = step_and_poll(flat_world, camera, 1.0)
    t_capture = np.array([im.t_s for _, im in got])
    assert len(got) == 31 and t_capture[0] == 0.0  # t = 0, 1/30, ..., 1 s
    assert all(t == im.t_s for t, im in got)  # no latency
    dt = flat_world.model.opt.timestep
    np.testing.assert_allclose(t_capture - np.arange(31) / 30.0, 0.0, atol=dt + 1e-9)
    last = t_capture[-1]
    assert not camera.is_due(last + 1 / 30 - 2 * dt) and camera.is_due(last + 1 / 30)


def test_latency_returns_the_image_captured_latency_earlier(flat_world: World) -> None:
    cfg = DepthCameraConfig(width=16, height=12, backend="raycast", latency_s=0.05)
    got = step_and_poll(flat_world, DepthCamera(flat_world, cfg), 1.0)
    assert len(got) == 29  # captured at 0 .. 0.95 s, each delivered 50 ms later
    lag = np.array([t - im.t_s for t, im in got])
    dt = flat_world.model.opt.timestep
    assert lag.min() >= 0.05 - 1e-9 and lag.max() <= 0.05 + dt + 1e-9
    assert got[0][1].t_s == 0.0


def test_noise_is_seeded(flat_world: World) -> None:
    cfg = DepthCameraConfig(width=53, height=30, backend="raycast", seed=11)
    a, b = (DepthCamera(flat_world, cfg).capture() for _ in range(2))
    c = DepthCamera(flat_world, cfg, rng=np.random.default_rng(12)).capture()
    np.testing.assert_array_equal(a.depth_m, b.depth_m)
    assert not np.array_equal(a.depth_m, c.depth_m, equal_nan=True)
    assert a.robot_mask is None
    with pytest.raises(ValueError, match="read-only"):
        a.depth_m[0, 0] = 1.0


def test_auto_falls_back_to_raycast(
    flat_world: World, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def no_gl(*args: object, **kwargs: object) -> None:
        raise RuntimeError("no OpenGL platform")

    monkeypatch.setattr(mujoco, "Renderer", no_gl)
    with caplog.at_level(logging.WARNING):
        camera = DepthCamera(flat_world, DepthCameraConfig(width=16, height=12))
    assert camera.backend == "raycast" and "no OpenGL" in (camera.fallback_reason or "")
    assert "ray casting" in caplog.text
    with pytest.raises(ConfigError, match="backend='render'"):
        DepthCamera(flat_world, DepthCameraConfig(width=16, height=12, backend="render"))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"rate_hz": 0.0},
        {"rate_hz": math.nan},
        {"width": 0},
        {"width": 212.0},
        {"height": True},
        {"backend": "gpu"},
        {"min_range_m": -0.1},
        {"max_range_m": 0.05},
        {"latency_s": -0.01},
        {"noise": {"dropout_fraction": 0.1}},
    ],
)
def test_bad_config_raises(kwargs: dict[str, object]) -> None:
    with pytest.raises(ConfigError, match="|".join(kwargs)):
        DepthCameraConfig(**kwargs)  # type: ignore[arg-type]


def test_nan_and_malformed_inputs_raise(flat_world: World) -> None:
    with pytest.raises(ConfigError, match="nope"):
        DepthCamera(flat_world, DepthCameraConfig(camera="nope", backend="raycast"))
    camera = DepthCamera(flat_world, DepthCameraConfig(width=16, height=12, backend="raycast"))
    image = camera.capture()
    with pytest.raises(SensorError, match="finite"):
        to_world(np.array([[0.0, np.nan, 1.0]]), image.T_world_camera)
    with pytest.raises(SensorError, match=r"points \(N, 3\)"):
        to_world(np.ones((4, 2)), image.T_world_camera)
    bad_valid = np.ones_like(image.valid)
    with pytest.raises(SensorError, match="valid"):
        DepthImage(image.depth_m, 0.0, image.intrinsics, image.T_world_camera, bad_valid)
    T_nan = np.full((4, 4), np.nan)
    with pytest.raises(SensorError, match="T_world_camera"):
        DepthImage(image.depth_m, 0.0, image.intrinsics, T_nan, image.valid)
    flat_world.data.qpos[0] = np.nan
    try:
        with pytest.raises(SensorError, match="NaN"):
            camera.capture()
    finally:
        flat_world.reset()
