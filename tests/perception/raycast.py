"""Ray-cast depth points from a ``World``'s ``depth_camera`` (test helper).

Independent of ``stepstone.sim.depth_camera``: a pinhole camera with MuJoCo's intrinsics
(``fovy`` of the model's camera, square pixels, ``width × height``), one ray per pixel
centre cast with ``mujoco.mj_multiRay`` from the camera's world pose (``cam_xpos``,
``cam_xmat``). Points are returned in the MuJoCo camera frame (x right, y up, looking
along -z; depth d = -z, m). Hits on the robot itself and rays that hit nothing are dropped.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from stepstone.robot import a1
from stepstone.sim.world import World

FloatArray = NDArray[np.float64]
WIDTH, HEIGHT = 424, 240


class DepthPoints(NamedTuple):
    """Camera-frame points (N, 3) m, their variance along the ray (N,) m², the number of
    pixels cast, and the camera's world pose (position (3,), rotation (3, 3))."""

    points_cam: FloatArray
    var_range_m2: FloatArray
    n_pixels: int
    cam_pos_world: FloatArray
    cam_R_world: FloatArray


def pixel_rays_cam(width: int, height: int, fovy_deg: float) -> FloatArray:
    """Unit ray directions (height·width, 3) through the pixel centres, camera frame."""
    f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2.0)
    u = (np.arange(width) + 0.5 - width / 2.0) / f
    v = (height / 2.0 - np.arange(height) - 0.5) / f
    uu, vv = np.meshgrid(u, v)
    d = np.stack([uu.ravel(), vv.ravel(), -np.ones(uu.size)], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def set_trunk_pose(
    world: World, xyz: tuple[float, float, float], yaw_rad: float = 0.0, pitch_rad: float = 0.0
) -> None:
    """Put the trunk at ``xyz`` (world, m) with the given yaw and pitch, legs in the nominal
    standing pose, and update the kinematics (no physics step)."""
    d = world.data
    d.qpos[0:3] = xyz
    q_yaw = np.array([np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2)])
    q_pitch = np.array([np.cos(pitch_rad / 2), 0.0, np.sin(pitch_rad / 2), 0.0])
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, q_yaw, q_pitch)
    d.qpos[3:7] = quat
    d.qpos[7:19] = a1.NOMINAL_JOINT_ANGLES_RAD
    mujoco.mj_kinematics(world.model, d)
    mujoco.mj_camlight(world.model, d)


def range_variance(points_cam: FloatArray, sigma0_m: float, sigma2_per_m: float) -> FloatArray:
    """Variance along the ray of the depth model σ(d) = σ0 + σ2 d² (d = -z, m)."""
    depth = -points_cam[:, 2]
    rng_over_depth = np.linalg.norm(points_cam, axis=1) / depth
    return ((sigma0_m + sigma2_per_m * depth**2) * rng_over_depth) ** 2


def cast_depth(
    world: World,
    width: int = WIDTH,
    height: int = HEIGHT,
    rng: np.random.Generator | None = None,
    sigma0_m: float = 0.001,
    sigma2_per_m: float = 0.0025,
    dropout: float = 0.0,
    max_range_m: float = 10.0,
) -> DepthPoints:
    """Cast one ray per pixel; with ``rng``, add depth noise N(0, σ(d)²) along each ray and
    drop a fraction ``dropout`` of the pixels. The returned variance is the model's,
    whether or not noise was added."""
    m, d = world.model, world.data
    cam = m.camera("depth_camera")
    pos = d.cam_xpos[cam.id].copy()
    R = d.cam_xmat[cam.id].reshape(3, 3).copy()
    rays = pixel_rays_cam(width, height, float(m.cam_fovy[cam.id]))
    vec = (rays @ R.T).ravel()
    n = rays.shape[0]
    geomid = np.zeros(n, dtype=np.int32)
    dist = np.zeros(n)
    trunk = m.body("trunk").id
    mujoco.mj_multiRay(m, d, pos, vec, None, True, trunk, geomid, dist, None, n, max_range_m)
    hit = dist >= 0.0
    hit &= np.where(hit, m.geom_bodyid[np.maximum(geomid, 0)] == 0, False)
    pts = rays[hit] * dist[hit, None]
    if rng is not None:
        keep = rng.random(pts.shape[0]) >= dropout
        pts = pts[keep]
        depth = -pts[:, 2]
        sigma = sigma0_m + sigma2_per_m * depth**2
        scale = (depth + rng.normal(size=depth.size) * sigma) / depth
        pts = pts * scale[:, None]
    var = range_variance(pts, sigma0_m, sigma2_per_m)
    return DepthPoints(pts, var, n, pos, R)
