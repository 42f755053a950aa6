"""Depth images to footholds: the perception stage as one object.

:class:`PerceptionPipeline` takes a :class:`~stepstone.sim.depth_image.DepthImage` and a
:class:`BasePose` (the InEKF estimate, or ground truth for the pose oracle), fuses the
image into the :class:`ElevationMap`, and segments the map into a :class:`FootholdMap`.

Frames: the depth camera reports points in the optical (OpenCV) frame — x right, y down,
z forward — while :class:`CameraExtrinsics` (read from the MJCF camera) maps MuJoCo's
camera frame — x right, y up, looking along −z — to the trunk.  The two differ by
diag(1, −1, −1); :func:`optical_to_mujoco_camera` applies it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stepstone.perception.elevation_map import ElevationMap, ElevationMapConfig
from stepstone.perception.footholds import FootholdMap
from stepstone.perception.fusion import FusionStats
from stepstone.perception.points import BasePose, CameraExtrinsics, camera_points_to_world
from stepstone.perception.segmentation import SegmentationConfig, segment_steppable
from stepstone.perception.self_filter import SelfFilter, SelfFilterConfig
from stepstone.sim.depth_image import DepthImage, camera_frame_points
from stepstone.sim.depth_noise import DepthNoiseModel
from stepstone.sim.types import FloatArray

_OPTICAL_TO_MUJOCO = np.array([1.0, -1.0, -1.0])


def optical_to_mujoco_camera(points_optical: FloatArray) -> FloatArray:
    """(N, 3) points from the optical frame (x right, y down, z fwd) to MuJoCo's camera frame."""
    return np.asarray(points_optical, dtype=np.float64) * _OPTICAL_TO_MUJOCO


class PerceptionPipeline:
    """Depth image + base pose -> elevation map -> footholds."""

    def __init__(
        self,
        model: Any,
        noise_model: DepthNoiseModel,
        map_config: ElevationMapConfig | None = None,
        segmentation: SegmentationConfig | None = None,
        self_filter: SelfFilterConfig | None = None,
    ) -> None:
        self.extrinsics = CameraExtrinsics.from_mujoco(model)
        self.noise_model = noise_model
        self.map = ElevationMap(map_config or ElevationMapConfig())
        self.segmentation = segmentation or SegmentationConfig()
        self.self_filter = SelfFilter(model, self_filter)
        self.self_points = 0  # points dropped as the robot's own body, all frames

    def integrate(
        self, image: DepthImage, pose: BasePose, q_joints: FloatArray | None = None
    ) -> FusionStats:
        """Fuse one depth image, seen from ``pose`` (estimated or true), into the map.

        ``q_joints``: the 12 joint angles when the image was captured (rad); given, the
        points on the robot's own body are dropped first (:mod:`.self_filter`)."""
        points = camera_frame_points(image)
        if q_joints is not None and self.self_filter.config.enabled:
            ext = self.extrinsics
            body = optical_to_mujoco_camera(points) @ ext.R_body_cam.T + ext.p_body_cam
            own = self.self_filter.body_mask(body, q_joints)
            if own.any():
                self.self_points += int(own.sum())
                points = points[~own]
        depth = points[:, 2]
        # Depth noise acts on the optical-axis depth d; along the ray of length |c| it is
        # sigma_d |c| / d (points.py's convention for var_range).
        ray_sq = np.einsum("ij,ij->i", points, points)
        var_range = self.noise_model.per_pixel_variance(depth) * ray_sq / (depth * depth)
        cloud = camera_points_to_world(
            optical_to_mujoco_camera(points), var_range, self.extrinsics, pose
        )
        return self.map.update(cloud, pose)

    def footholds(self, ground_height_m: float = 0.0) -> FootholdMap:
        """Segment the current map (steppable band around ``ground_height_m``)."""
        seg = segment_steppable(
            self.map.snapshot(), self.segmentation, reference_height_m=ground_height_m
        )
        return FootholdMap.from_segmentation(seg)
