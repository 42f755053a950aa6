"""The depth camera in the run loop: images reach the controller in ``readings.depth`` at
the camera's rate, late by its latency, equal to a direct capture, reproducibly; no
camera, no images; and clear errors for settings that cannot work."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from stepstone.control.standing import StandingController
from stepstone.errors import ConfigError, SensorError
from stepstone.sim.depth_camera import DepthCamera, DepthCameraConfig, DepthImage
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.types import FloatArray, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TerrainConfig, make_terrain

SMALL = DepthCameraConfig(width=32, height=18, backend="raycast", seed=5)
FLAT = TerrainConfig(kind="flat", seed=0)


class Watcher:
    """Stands, and keeps every reading's (t_s, depth); optionally captures a reference
    image with ``reference`` whenever one arrives (the world is in the readings' state)."""

    def __init__(self, reference: DepthCamera | None = None) -> None:
        self.inner = StandingController()
        self.reference = reference
        self.seen: list[tuple[float, DepthImage | None]] = []
        self.pairs: list[tuple[DepthImage, DepthImage]] = []

    def reset(self, readings: SensorReadings) -> None:
        self.inner.reset(readings)
        self.seen.clear()

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        self.seen.append((t_s, readings.depth))
        if readings.depth is not None and self.reference is not None:
            self.pairs.append((readings.depth, self.reference.capture()))
        return self.inner.step(t_s, readings)

    def images(self) -> list[tuple[float, DepthImage]]:
        return [(t, im) for t, im in self.seen if im is not None]


def _run(world: World, ctrl: Watcher, seconds: float = 1.0, dt: float = 0.002) -> None:
    run_trial(world, ctrl, RunConfig(duration_s=seconds, control_dt_s=dt, record=False))


@pytest.mark.parametrize("dt", [0.002, 0.005])
def test_images_arrive_at_the_camera_rate_with_none_between(dt: float) -> None:
    world = World(make_terrain(FLAT), WorldConfig(camera=SMALL))
    ctrl = Watcher()
    _run(world, ctrl, 1.0, dt)
    got = ctrl.images()
    t_step = np.array([t for t, _ in got])
    t_capture = np.array([im.t_s for _, im in got])
    # Captures at 0, 1/30, ... at the first control step at or after each; the controller
    # sees the steps up to 1 s - dt.
    n = int(np.floor((1.0 - dt) * 30.0 + 1e-9)) + 1
    assert len(got) == n and len(ctrl.seen) == round(1.0 / dt)
    np.testing.assert_array_equal(t_step, t_capture)  # no latency: delivered when captured
    due = np.arange(n) / 30.0
    assert (t_capture >= due - 1e-9).all() and (t_capture < due + dt + 1e-9).all()
    assert len({id(im) for _, im in got}) == n  # each image once, None in between
    # Without the oracle the images carry no ground truth.
    assert all(im.T_world_camera is None and im.robot_mask is None for _, im in got)


def test_the_delivered_image_is_a_direct_capture_at_that_state() -> None:
    cfg = replace(SMALL, robot_mask=True)
    world = World(
        make_terrain(TerrainConfig(kind="aligned", seed=1)), WorldConfig(oracle=True, camera=cfg)
    )
    # A second camera with the same seed draws the same noise, image for image.
    ctrl = Watcher(reference=DepthCamera(world, cfg))
    _run(world, ctrl, 0.5)
    assert len(ctrl.pairs) == 15
    for got, direct in ctrl.pairs:
        np.testing.assert_array_equal(got.depth_m, direct.depth_m)
        assert got.t_s == direct.t_s and got.intrinsics == direct.intrinsics
        assert got.T_world_camera is not None and direct.T_world_camera is not None
        np.testing.assert_array_equal(got.T_world_camera, direct.T_world_camera)
        assert got.robot_mask is not None and direct.robot_mask is not None
        np.testing.assert_array_equal(got.robot_mask, direct.robot_mask)
    # The robot sags and settles: the images do change.
    first, last = ctrl.pairs[0][0], ctrl.pairs[-1][0]
    assert not np.array_equal(first.depth_m, last.depth_m, equal_nan=True)


@pytest.mark.parametrize("latency_s", [0.05, 0.101])
def test_latency_delays_each_image_by_the_configured_amount(latency_s: float) -> None:
    dt = 0.002
    world = World(make_terrain(FLAT), WorldConfig(camera=replace(SMALL, latency_s=latency_s)))
    ctrl = Watcher()
    _run(world, ctrl, 1.0, dt)
    got = ctrl.images()
    lag = np.array([t - im.t_s for t, im in got])
    assert lag.min() >= latency_s - 1e-9 and lag.max() < latency_s + dt + 1e-9
    assert got[0][1].t_s == 0.0 and got[0][0] >= latency_s - 1e-9
    # Nothing before the first image is due; the captures keep the camera's rate.
    assert all(im is None for t, im in ctrl.seen if t < latency_s - 1e-9)
    t_capture = np.array([im.t_s for _, im in got])
    due = np.arange(len(got)) / 30.0
    assert (t_capture >= due - 1e-9).all() and (t_capture < due + dt + 1e-9).all()
    assert len(got) == int(np.floor((1.0 - dt - latency_s) * 30.0 + 1e-9)) + 1


def test_no_camera_means_no_depth_and_no_rendering() -> None:
    world = World(make_terrain(FLAT))
    assert world.camera is None
    ctrl = Watcher()
    _run(world, ctrl, 0.3)
    assert len(ctrl.seen) == 150 and all(im is None for _, im in ctrl.seen)


def test_the_same_seed_gives_the_same_images() -> None:
    def images(world: World) -> list[DepthImage]:
        ctrl = Watcher()
        _run(world, ctrl, 0.2)
        return [im for _, im in ctrl.images()]

    world = World(make_terrain(FLAT), WorldConfig(camera=SMALL))
    a, b = images(world), images(world)  # World.reset restarts the noise
    c = images(World(make_terrain(FLAT), WorldConfig(camera=SMALL)))
    d = images(World(make_terrain(FLAT), WorldConfig(camera=replace(SMALL, seed=6))))
    assert len(a) == len(b) == len(c) == len(d) == 6
    for x, y, z in zip(a, b, c, strict=True):
        np.testing.assert_array_equal(x.depth_m, y.depth_m)
        np.testing.assert_array_equal(x.depth_m, z.depth_m)
    assert not any(
        np.array_equal(x.depth_m, w.depth_m, equal_nan=True) for x, w in zip(a, d, strict=True)
    )


def test_camera_settings_that_cannot_work_raise() -> None:
    terrain = make_terrain(FLAT)
    with pytest.raises(ConfigError, match="robot_mask"):
        WorldConfig(camera=replace(SMALL, robot_mask=True))
    with pytest.raises(ConfigError, match="camera must be a DepthCameraConfig"):
        WorldConfig(camera={"rate_hz": 30.0})  # type: ignore[arg-type]
    world = World(terrain, WorldConfig(camera=replace(SMALL, rate_hz=600.0)))
    with pytest.raises(ConfigError, match="rate_hz"):
        run_trial(world, StandingController(), RunConfig(duration_s=0.1))
    run_trial(world, StandingController(), RunConfig(duration_s=0.01, control_dt_s=0.001))
    readings = world.reset()
    with pytest.raises(SensorError, match="depth must be a DepthImage"):
        replace(readings, depth=np.zeros((18, 32)))  # type: ignore[arg-type]
