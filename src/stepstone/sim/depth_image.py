"""Depth images: the pinhole intrinsics, the image value, and back-projection.

Frames and units.  The camera frame ``C`` is OpenCV's: origin at the optical centre,
x right, y down, z forward along the optical axis.  (MuJoCo's own camera frame has y up
and looks along -z; ``R_world_C = R_world_mjcam @ diag(1, -1, -1)``.)  Pixel (u, v) is
column u, row v, row 0 at the top, with its centre at integer coordinates, so a pinhole
camera with square pixels and MuJoCo's vertical field of view ``fovy`` has
``fy = fx = (H / 2) / tan(fovy / 2)``, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``; the
horizontal field of view follows from the aspect ratio (88.8 deg at 424 x 240).  Depth is
the z-distance along the optical axis, in metres.  Invalid pixels are NaN.  Times in s.

This module is the bottom of the camera's modules (numpy only): :mod:`stepstone.sim.types`
imports :class:`DepthImage` for ``SensorReadings.depth``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import SensorError, check_range

FloatArray = NDArray[np.float64]  # the same aliases as stepstone.sim.types (which imports
BoolArray = NDArray[np.bool_]  # this module, so it cannot be imported from here)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics, px (OpenCV convention; see the module docstring)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float) -> CameraIntrinsics:
        """Square pixels and MuJoCo's vertical field of view ``fovy_deg`` (degrees)."""
        check_range("fovy_deg", fovy_deg, 1.0, 179.0)
        f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
        return cls(width, height, f, f, 0.5 * (width - 1), 0.5 * (height - 1))

    @property
    def K(self) -> FloatArray:
        """The 3 x 3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov_rad(self) -> float:
        return 2.0 * math.atan(0.5 * self.width / self.fx)

    @property
    def vfov_rad(self) -> float:
        return 2.0 * math.atan(0.5 * self.height / self.fy)

    def rays(self) -> FloatArray:
        """(H, W, 3) ray of every pixel in the camera frame, scaled to z = 1 (read-only:
        made once per intrinsics, as every image of a camera deprojects through them)."""
        return _rays(self)


@lru_cache(maxsize=8)
def _rays(intr: CameraIntrinsics) -> FloatArray:
    u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
    x, y = (u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy
    rays = np.stack([x, y, np.ones_like(x)], axis=-1)
    rays.setflags(write=False)
    return rays


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class DepthImage:
    """One depth image.  ``depth_m`` (H, W) z-depth, NaN where invalid; ``valid`` its
    finite pixels; ``t_s`` capture time; ``T_world_camera`` the 4 x 4 pose of frame C at
    capture and ``robot_mask`` (or None) the pixels seeing the robot: both ground truth,
    so both are None in the ``SensorReadings.depth`` of a run without the oracle
    (:meth:`without_ground_truth`)."""

    depth_m: FloatArray
    t_s: float
    intrinsics: CameraIntrinsics
    T_world_camera: FloatArray | None
    valid: BoolArray
    robot_mask: BoolArray | None = None

    def __post_init__(self) -> None:
        shape = (self.intrinsics.height, self.intrinsics.width)
        depth = np.asarray(self.depth_m, dtype=np.float64)
        valid = np.asarray(self.valid, dtype=bool)
        if depth.shape != shape or valid.shape != shape:
            raise SensorError(
                f"depth_m and valid must be {shape}, got {depth.shape}, {valid.shape}"
            )
        if not np.array_equal(valid, np.isfinite(depth)) or (depth[valid] <= 0.0).any():
            raise SensorError("valid must be exactly the finite pixels of depth_m, all > 0 m")
        if self.T_world_camera is not None:
            T = np.asarray(self.T_world_camera, dtype=np.float64)
            if T.shape != (4, 4) or not np.isfinite(T).all():
                raise SensorError(f"T_world_camera must be a finite 4x4 matrix, got {T.shape}")
            object.__setattr__(self, "T_world_camera", _readonly(T))
        if not math.isfinite(self.t_s):
            raise SensorError(f"t_s must be finite, got {self.t_s}")
        object.__setattr__(self, "depth_m", _readonly(depth))
        object.__setattr__(self, "valid", _readonly(valid))
        if self.robot_mask is not None:
            mask = np.asarray(self.robot_mask, dtype=bool)
            if mask.shape != shape:
                raise SensorError(f"robot_mask must be {shape}, got {mask.shape}")
            object.__setattr__(self, "robot_mask", _readonly(mask))

    def without_ground_truth(self) -> DepthImage:
        """This image as the robot senses it: the same (read-only, shared) pixels, no
        ``T_world_camera``, no ``robot_mask``."""
        out = copy.copy(self)
        object.__setattr__(out, "T_world_camera", None)
        object.__setattr__(out, "robot_mask", None)
        return out


def camera_frame_points(image: DepthImage) -> FloatArray:
    """(N, 3) points of the valid pixels in frame C (x right, y down, z forward), m, in
    row-major pixel order (the order of ``image.depth_m[image.valid]``)."""
    z = image.depth_m[image.valid]
    out: FloatArray = image.intrinsics.rays()[image.valid] * z[:, None]
    return out


def to_world(points_cam: FloatArray, T_world_camera: FloatArray | None) -> FloatArray:
    """Points (N, 3) in frame C mapped to the world frame by the 4 x 4 ``T_world_camera``
    (a ground-truth pose: None, as in an image without ground truth, raises SensorError)."""
    if T_world_camera is None:
        raise SensorError(
            "no camera pose: the image carries no ground truth (a run without the oracle); "
            "map it with an estimated pose instead"
        )
    p = np.asarray(points_cam, dtype=np.float64)
    T = np.asarray(T_world_camera, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or T.shape != (4, 4):
        raise SensorError(f"need points (N, 3) and a 4x4 pose, got {p.shape} and {T.shape}")
    if not (np.isfinite(p).all() and np.isfinite(T).all()):
        raise SensorError("points_cam and T_world_camera must be finite (drop invalid pixels)")
    out: FloatArray = p @ T[:3, :3].T + T[:3, 3]
    return out
