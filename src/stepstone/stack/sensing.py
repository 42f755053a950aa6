"""What the stack knows of the world: the trunk state and where the feet may land.

Two sources, each with the robot's own pipeline and an oracle for isolating stages:

* **State** — :class:`EstimatedState` runs the contact-aided InEKF
  (:class:`~stepstone.estimation.BaseStateEstimator`) on every reading; the robot defines
  its world frame at the start: position (``start_xy_m``, the trunk height from the leg
  kinematics, feet on level ground at z = 0), roll and pitch from the accelerometer,
  yaw 0 (a course runs along +x from the spawn). :class:`OracleState` reads the ground
  truth (``--oracle state``).
* **Footholds** — :class:`CameraFootholds` fuses every depth image that arrives in the
  readings into the elevation map at the estimated pose and segments the map into a
  :class:`~stepstone.perception.FootholdMap` when the planner asks (the map's memory
  serves the hind legs); :class:`OracleFootholds` gives the terrain's ground-truth mask
  (``--oracle map``).

The map lives in the estimator's frame, as Fankhauser et al.'s robot-centric map does: an
image is fused at the estimated pose with the estimate's roll/pitch uncertainty only. The
unobservable position and yaw uncertainty grows without bound, but a map built and used
in the same drifting frame needs only the drift between seeing a stone and stepping on it,
which the map's own motion noise (``ElevationMapConfig.motion_noise_*``) accounts for;
feeding the absolute σ to every point would widen the gate and forget cells as it grows.

The start prior: the camera sees 0.3–1.6 m ahead, so the ground under and just ahead of
the robot at the start is never observed. The robot starts on a known platform (x from
``start_region_x_m[0]`` to ``[1]``, already shrunk by the edge margin): cells there that
the map has not observed count as steppable. Observed cells always follow the map.
"""

from __future__ import annotations

import bisect
from collections import deque
from typing import Any

import numpy as np

from stepstone.errors import ConfigError
from stepstone.estimation.base_estimator import BaseEstimatorConfig, BaseStateEstimator
from stepstone.estimation.types import BaseEstimate
from stepstone.geometry import quat_wxyz_from_matrix as quat_from_matrix
from stepstone.perception.footholds import FootholdMap
from stepstone.perception.grid import GridGeometry
from stepstone.perception.oracle import oracle_foothold_map
from stepstone.perception.pipeline import PerceptionPipeline
from stepstone.perception.points import BasePose
from stepstone.perception.segmentation import SegmentationConfig
from stepstone.perception.self_filter import SelfFilterConfig
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics
from stepstone.sim.depth_config import DepthCameraConfig
from stepstone.sim.depth_image import CameraIntrinsics
from stepstone.sim.depth_noise import DepthNoiseModel
from stepstone.sim.types import BaseState, FloatArray, SensorReadings

POSE_HISTORY_LENGTH = 600
"""Estimator updates kept for fusing late images (1.2 s at the 2 ms readings; the
camera's latency and a fault's together are at most 1 s)."""


def _last_at(history: deque[Any], t_s: float) -> int:
    """Index of the last entry of ``history`` (time-ordered, each a tuple starting with
    its t_s) at or before ``t_s``, or 0 (the oldest kept)."""
    times = [h[0] for h in history]
    return max(0, bisect.bisect_right(times, t_s + 1e-9) - 1)


class OracleState:
    """The trunk's true state from ``readings.oracle`` (needs ``WorldConfig(oracle=True)``)."""

    covariance: FloatArray | None = None

    def reset(self, readings: SensorReadings) -> BaseState:
        return self.update(readings)

    def update(
        self, readings: SensorReadings, joint_torques_nm: FloatArray | None = None
    ) -> BaseState:
        """The true state (``joint_torques_nm``: accepted, as the estimator's, unused)."""
        if readings.oracle is None:
            raise ConfigError(
                "the state oracle needs the ground truth: run with WorldConfig(oracle=True)"
            )
        return readings.oracle.base

    def pose(self, t_s: float | None = None) -> BasePose | None:
        return None  # the map takes the true pose from the readings


def level_start_state(readings: SensorReadings, start_xy_m: tuple[float, float]) -> BaseState:
    """The robot's own idea of its start pose, standing on the level start platform (z = 0):
    roll/pitch from the plane through its four feet (leg kinematics, millimetre-accurate,
    blind to the accelerometer's bias, which would tilt a gravity-based start by b/g:
    10 mrad for the A1-class 0.1 m/s²), yaw 0, height from the feet, at rest."""
    feet_body = LegKinematics().foot_positions_body(readings.q_joints)
    centre = feet_body.mean(axis=0)
    z = np.linalg.svd(feet_body - centre)[2][2]  # the feet plane's normal, body frame
    if z @ centre > 0.0:  # the normal points from the feet up to the trunk
        z = -z
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])  # rows: world axes in the body frame → R_world_body
    feet_world = feet_body @ R.T
    height = a1.FOOT_RADIUS_M - float(feet_world[:, 2].mean())
    p = np.array([start_xy_m[0], start_xy_m[1], height])
    return BaseState(p, quat_from_matrix(R), R, np.zeros(3), np.zeros(3))


class EstimatedState:
    """The InEKF's trunk state, with the gyro (minus its estimated bias) as ω.

    ``height_from_feet``: the filter's z drifts by about 1 cm/s on the library trot
    (measured with the state oracle beside the filter; MuJoCo's soft contacts let landing
    feet sink up to 12 mm), which moves every map cell. The height used is the filter's z
    plus an offset low-passed (time constant ``height_time_constant_s``) towards the legs'
    height above the stance feet, which stand on ground at z = 0: smooth from step to step
    like the filter, drift-free like the legs. It assumes level stones at the start
    platform's height, true of every course stepstone generates.
    """

    def __init__(
        self,
        config: BaseEstimatorConfig | None = None,
        start_xy_m: tuple[float, float] = (0, 0),
        height_from_feet: bool = True,
        height_time_constant_s: float = 0.2,
        kinematics: LegKinematics | None = None,
    ) -> None:
        self.estimator = BaseStateEstimator(config, kinematics)
        self.start_xy_m = start_xy_m
        self.height_from_feet = height_from_feet
        self.estimate: BaseEstimate | None = None
        self.map_attitude_covariance = False
        self._p_world = np.zeros(3)
        self.height_time_constant_s = height_time_constant_s
        self._z_offset = 0.0
        self._t_last: float | None = None
        # Recent (t_s, R, p, rotation covariance): an image is fused at its capture time.
        self._history: deque[tuple[float, FloatArray, FloatArray, FloatArray]] = deque(
            maxlen=POSE_HISTORY_LENGTH
        )

    @property
    def covariance(self) -> FloatArray | None:
        return None if self.estimate is None else self.estimate.covariance

    def reset(
        self,
        readings: SensorReadings,
        gyro_bias: FloatArray | None = None,
        gyro_bias_std: float | None = None,
        start: BaseState | None = None,
    ) -> BaseState:
        """Start the filter at ``start`` (default: the standing pose of ``readings``, level
        on the feet at the start), optionally from a calibrated gyro bias (rad/s) and its
        std (rad/s)."""
        if start is None:
            start = level_start_state(readings, self.start_xy_m)
        self.estimator.reset(start, readings.t_s, gyro_bias=gyro_bias, gyro_bias_std=gyro_bias_std)
        self._z_offset, self._t_last = 0.0, None
        self._history.clear()
        return self.update(readings)

    def update(
        self, readings: SensorReadings, joint_torques_nm: FloatArray | None = None
    ) -> BaseState:
        """One filter step on ``readings``; ``joint_torques_nm`` (12,): the torques
        applied since the last reading, for the estimator's creep model."""
        est = self.estimator.update(readings, joint_torques_nm)
        self.estimate = est
        R = est.R_world_body
        p = est.p_world.copy()
        contact = readings.foot_contact
        dt = 0.0 if self._t_last is None else readings.t_s - self._t_last
        self._t_last = readings.t_s
        if self.height_from_feet and contact.any():
            feet_z = self.estimator.foot_positions_body[contact] @ R[2]
            legs_z = a1.FOOT_RADIUS_M - float(feet_z.sum()) / feet_z.size
            gain = min(1.0, dt / self.height_time_constant_s)
            self._z_offset += gain * (legs_z - p[2] - self._z_offset)
        if self.height_from_feet:
            p[2] += self._z_offset
        self._p_world = p
        self._history.append((readings.t_s, R, p, est.covariance[:3, :3]))
        omega = np.asarray(readings.gyro_body) - est.bias_gyro
        return BaseState(p, quat_from_matrix(R), R, est.v_world, omega)

    def pose(self, t_s: float | None = None) -> BasePose | None:
        """The pose the map fuses images at: the estimate, with only its roll/pitch
        uncertainty (module docstring: the map lives in the estimator's drifting frame).
        ``t_s``: the estimate of the last update at or before that time (an image's
        capture time: a late image fused at the later pose would shift every cell by the
        distance walked meanwhile), or the oldest kept (``POSE_HISTORY_LENGTH`` updates)."""
        if not self._history:
            return None
        if t_s is None:
            _, R, p, cov_r = self._history[-1]
        else:
            _, R, p, cov_r = self._history[_last_at(self._history, t_s)]
        cov = np.zeros((6, 6))
        if self.map_attitude_covariance:
            level = np.diag([1.0, 1.0, 0.0])  # drop the world-yaw direction of φ
            cov[:3, :3] = level @ cov_r @ level
        return BasePose(R, p, cov)


def _with_start_prior(
    fm: FootholdMap, region_x_m: tuple[float, float] | None, ground_height_m: float = 0.0
) -> FootholdMap:
    if region_x_m is None:
        return fm
    x = fm.geometry.centers_xy()[..., 0]
    prior = (x >= region_x_m[0]) & (x <= region_x_m[1]) & np.isnan(fm.height)
    if not prior.any():
        return fm
    height = np.where(prior, ground_height_m, fm.height)
    return FootholdMap(fm.geometry, fm.steppable | prior, height)


class CameraFootholds:
    """Depth images → elevation map (at the estimated or true pose) → footholds."""

    def __init__(
        self,
        camera: DepthCameraConfig,
        robot_model: Any,
        start_region_x_m: tuple[float, float] | None = None,
        segmentation: SegmentationConfig | None = None,
        self_filter: SelfFilterConfig | None = None,
    ) -> None:
        noise = DepthNoiseModel(camera.noise, _focal_px(camera, robot_model))
        self.pipeline = PerceptionPipeline(
            robot_model, noise, segmentation=segmentation, self_filter=self_filter
        )
        self.start_region_x_m = start_region_x_m
        self.frames = 0
        # Recent (t_s, encoder angles): the legs as they stood when an image was captured.
        self._joints: deque[tuple[float, FloatArray]] = deque(maxlen=POSE_HISTORY_LENGTH)

    def observe(self, readings: SensorReadings) -> None:
        """Keep this reading's joint angles (call on every reading, image or not: a late
        image is filtered with the legs of its capture time)."""
        if self._joints and self._joints[-1][0] == readings.t_s:
            return
        self._joints.append((readings.t_s, np.array(readings.q_joints, dtype=np.float64)))

    def joints_at(self, t_s: float) -> FloatArray | None:
        """The encoder angles of the last reading at or before ``t_s`` (or the oldest kept)."""
        if not self._joints:
            return None
        return self._joints[_last_at(self._joints, t_s)][1]

    def update(self, readings: SensorReadings, pose: BasePose | None) -> None:
        self.observe(readings)
        image = readings.depth
        if image is None:
            return
        if pose is None:  # the pose oracle
            if readings.oracle is None:
                raise ConfigError("the pose oracle needs WorldConfig(oracle=True)")
            pose = BasePose.from_ground_truth(readings.oracle.base)
        self.pipeline.integrate(image, pose, self.joints_at(image.t_s))
        self.frames += 1

    def footholds(self, ground_height_m: float = 0.0) -> FootholdMap:
        """The current map segmented around ``ground_height_m`` (the stones' level in the
        map's frame: the stance feet's, so an estimator's height drift moves both)."""
        fm = self.pipeline.footholds(ground_height_m)
        return _with_start_prior(fm, self.start_region_x_m, ground_height_m)


class OracleFootholds:
    """The terrain's ground-truth mask over the whole course (``--oracle map``)."""

    def __init__(self, terrain: Any, margin_m: float = 0.05, resolution_m: float = 0.0125):
        boxes = [b for b in terrain.boxes]
        x0 = min(b.extent_x()[0] for b in boxes)
        x1 = max(b.extent_x()[1] for b in boxes)
        n_x = int(np.ceil((x1 - x0 + 1.0) / resolution_m))
        n_y = int(np.ceil(2.0 / resolution_m))
        geometry = GridGeometry((x0 - 0.5, -1.0), resolution_m, (n_x, n_y))
        self._map = oracle_foothold_map(terrain, geometry, margin_m)
        self.frames = 0

    def observe(self, readings: SensorReadings) -> None:
        return None

    def update(self, readings: SensorReadings, pose: BasePose | None) -> None:
        return None

    def footholds(self, ground_height_m: float = 0.0) -> FootholdMap:
        return self._map


def _focal_px(camera: DepthCameraConfig, robot_model: Any) -> float:
    """The camera's focal length in pixels from its MJCF field of view and image size."""
    import mujoco

    cam = mujoco.mj_name2id(robot_model, mujoco.mjtObj.mjOBJ_CAMERA, camera.camera)
    if cam < 0:
        raise ConfigError(f"camera {camera.camera!r} is not in the robot model")
    fovy = float(robot_model.cam_fovy[cam])
    return CameraIntrinsics.from_fovy(camera.width, camera.height, fovy).fx
