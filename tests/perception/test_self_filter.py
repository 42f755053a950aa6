"""The self-filter drops the robot's own points: checked against MuJoCo's own record of
which geom each pixel's ray hit (the camera's ground-truth ``robot_mask``)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stepstone.errors import ConfigError, SensorError
from stepstone.perception.pipeline import PerceptionPipeline, optical_to_mujoco_camera
from stepstone.perception.points import BasePose, CameraExtrinsics
from stepstone.perception.self_filter import SelfFilter, SelfFilterConfig
from stepstone.robot import a1, mjcf
from stepstone.robot.kinematics import LegKinematics
from stepstone.sim.depth_camera import DepthCamera, DepthCameraConfig
from stepstone.sim.depth_image import camera_frame_points
from stepstone.sim.depth_noise import DepthNoiseConfig
from stepstone.sim.world import World
from stepstone.terrain import TerrainConfig, make_terrain
from tests.perception.raycast import set_trunk_pose

# Front legs reaching forward and up into the camera's view (a swing at its highest),
# hind legs in the nominal stance.
SWING_Q = np.array([0.0, 0.1, -1.6, 0.1, -0.3, -1.2, 0.0, 0.9, -1.8, 0.0, 0.9, -1.8])


def _robot_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(mjcf.robot_xml())


def _view(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, World]:
    """A noise-free ray-cast image of a flat course with the legs at ``q``: its points in
    the trunk frame, MuJoCo's mask of the pixels that hit the robot, and the world."""
    world = World(make_terrain(TerrainConfig(kind="flat")))
    set_trunk_pose(world, (0.0, 0.0, a1.NOMINAL_STANDING_HEIGHT_M))
    world.data.qpos[7:19] = q
    mujoco.mj_kinematics(world.model, world.data)
    config = DepthCameraConfig(
        backend="raycast", width=212, height=120, noise=DepthNoiseConfig().noise_free(),
        robot_mask=True,
    )  # fmt: skip
    image = DepthCamera(world, config).capture()
    assert image.robot_mask is not None
    ext = CameraExtrinsics.from_mujoco(world.model)
    pts = optical_to_mujoco_camera(camera_frame_points(image))
    return pts @ ext.R_body_cam.T + ext.p_body_cam, image.robot_mask[image.valid], world


def test_every_point_on_the_legs_is_dropped_and_the_ground_ahead_kept() -> None:
    body, on_robot, _ = _view(SWING_Q)
    assert on_robot.sum() > 200  # the front legs are in view
    own = SelfFilter(_robot_model()).body_mask(body, SWING_Q)
    assert own[on_robot].all()
    # Ground points dropped only where they are within the margin of a leg: near the
    # feet and under the calves; the ground beyond 0.5 m ahead of the trunk is all kept.
    ground = ~on_robot
    assert own[ground].mean() < 0.05
    far = ground & (body[:, 0] > 0.5)
    assert far.sum() > 1000 and not own[far].any()


def test_the_filter_follows_the_joint_angles() -> None:
    # Filtering with the wrong joint angles (the nominal stance) misses the raised legs.
    body, on_robot, _ = _view(SWING_Q)
    f = SelfFilter(_robot_model())
    wrong = f.body_mask(body, a1.NOMINAL_JOINT_ANGLES_RAD)
    assert wrong[on_robot].mean() < 0.5
    assert f.body_mask(body, SWING_Q)[on_robot].all()


def test_geoms_are_inflated_by_the_margin() -> None:
    # A point just outside a foot sphere, inside it with the margin.
    f = SelfFilter(_robot_model(), SelfFilterConfig(margin_m=0.01))
    foot = LegKinematics().foot_positions_body(a1.NOMINAL_JOINT_ANGLES_RAD)[0]
    r = a1.FOOT_RADIUS_M
    below = foot - np.array([0.0, 0.0, r + 0.005])  # 5 mm below the sphere
    further = foot - np.array([0.0, 0.0, r + 0.015])  # 15 mm below: beyond the margin
    mask = f.body_mask(np.stack([below, further]), a1.NOMINAL_JOINT_ANGLES_RAD)
    np.testing.assert_array_equal(mask, [True, False])
    off = SelfFilter(_robot_model(), SelfFilterConfig(enabled=False))
    assert not off.body_mask(np.stack([foot]), a1.NOMINAL_JOINT_ANGLES_RAD).any()


def test_the_pipeline_keeps_the_legs_out_of_the_map() -> None:
    # Without the filter the raised front legs stand in the map as obstacles 5–25 cm
    # high; with the joint angles given, the map holds the flat ground only.
    _, _, world = _view(SWING_Q)
    config = DepthCameraConfig(
        backend="raycast", width=212, height=120, noise=DepthNoiseConfig().noise_free()
    )
    camera = DepthCamera(world, config)
    image = camera.capture()
    pose = BasePose.from_ground_truth(world.ground_truth().base)
    heights = {}
    for name, q in (("unfiltered", None), ("filtered", SWING_Q)):
        pipeline = PerceptionPipeline(world.model, camera.noise_model)
        pipeline.integrate(image, pose, q)
        snap = pipeline.map.snapshot()
        heights[name] = snap.height[snap.known]
        if q is not None:
            assert pipeline.self_points > 200
    assert np.nanmax(heights["unfiltered"]) > 0.05
    assert np.nanmax(np.abs(heights["filtered"])) < 0.005


def test_bad_input_is_refused() -> None:
    f = SelfFilter(_robot_model())
    with pytest.raises(SensorError, match="q_joints"):
        f.body_mask(np.zeros((1, 3)), np.full(12, np.nan))
    with pytest.raises(SensorError, match="points_body"):
        f.body_mask(np.zeros((3,)), a1.NOMINAL_JOINT_ANGLES_RAD)
    with pytest.raises(ConfigError, match="margin_m"):
        SelfFilterConfig(margin_m=-0.01)
    with pytest.raises(ConfigError):
        SelfFilterConfig(enabled="yes")  # type: ignore[arg-type]
