"""The depth camera's two backends: MuJoCo's offscreen renderer and its ray caster.

``RenderBackend`` renders z-depth offscreen through EGL or OSMesa (``mujoco.Renderer``)
on a private copy of the model with its own near plane; ``RaycastBackend`` casts one ray
per pixel with ``mujoco.mj_multiRay`` (no OpenGL needed, slower).  Both see the same
geoms (the renderer's default geom groups 0-2, static bodies included, no sites), the
robot's own geoms included: neither excludes the robot (a real camera sees its own legs
too), so the two agree pixel for pixel except along silhouette edges.  MuJoCo's depth
buffer, linearised, is the z-distance along the optical axis; the ray caster casts
``R_world_C (x/z, y/z, 1)`` and ``mj_multiRay`` returns distance in units of that vector,
i.e. z as well (frames: :mod:`stepstone.sim.depth_image`).

Each backend has ``depth(data, opt, max_m)`` (an (H, W) image, NaN where nothing was hit)
and ``hit_geoms(data)`` (the geom id seen by each pixel of the last image, -1 for none).
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from stepstone.sim.depth_image import CameraIntrinsics, FloatArray

MJ_FROM_CV = np.diag([1.0, -1.0, -1.0])  # OpenCV camera axes expressed in MuJoCo's
_RENDER_ZNEAR_M = 0.005  # near clipping plane of the renderer (below any allowed min range)


class RaycastBackend:
    """Casts one ray per pixel with ``mj_multiRay``."""

    def __init__(self, model: mujoco.MjModel, cam_id: int, intr: CameraIntrinsics) -> None:
        self.model, self.cam_id = model, cam_id
        self.rays_mj = (intr.rays() @ MJ_FROM_CV).reshape(-1, 3)  # MuJoCo camera frame
        self.n = self.rays_mj.shape[0]
        self.max_norm = float(np.linalg.norm(self.rays_mj, axis=1).max())
        self.geomid = np.zeros(self.n, dtype=np.int32)
        self.dist = np.zeros(self.n)
        self.shape = (intr.height, intr.width)

    def depth(self, data: mujoco.MjData, opt: mujoco.MjvOption, max_m: float) -> FloatArray:
        R = data.cam_xmat[self.cam_id].reshape(3, 3)
        vec = np.ascontiguousarray(self.rays_mj @ R.T).reshape(-1)
        pnt = data.cam_xpos[self.cam_id].copy()
        static = bool(opt.flags[mujoco.mjtVisFlag.mjVIS_STATIC])
        groups = opt.geomgroup.astype(np.uint8)
        cutoff = 1.01 * max_m * self.max_norm
        out = (self.geomid, self.dist, None, self.n, cutoff)
        mujoco.mj_multiRay(self.model, data, pnt, vec, groups, static, -1, *out)
        z = np.where(self.geomid >= 0, self.dist, np.nan)
        return z.reshape(self.shape)

    def hit_geoms(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W) id of the geom each pixel's ray hit first in the last cast, -1 for none."""
        return self.geomid.reshape(self.shape).copy()


class RenderBackend:
    """Offscreen depth rendering on a private copy of the model (own near plane)."""

    def __init__(self, model: mujoco.MjModel, cam_id: int, intr: CameraIntrinsics) -> None:
        self.model = copy.copy(model)  # only visual settings change; physics untouched
        self.model.vis.map.znear = _RENDER_ZNEAR_M / self.model.stat.extent
        glob = self.model.vis.global_
        glob.offwidth, glob.offheight = (
            max(glob.offwidth, intr.width),
            max(glob.offheight, intr.height),
        )
        self.cam_id = cam_id
        self.renderer = mujoco.Renderer(self.model, intr.height, intr.width)
        self.renderer.enable_depth_rendering()

    def depth(self, data: mujoco.MjData, opt: mujoco.MjvOption, max_m: float) -> FloatArray:
        r = self.renderer
        r.update_scene(data, camera=self.cam_id, scene_option=opt)
        for flag in ("mjRND_SKYBOX", "mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_FOG"):
            r.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = False
        z = r.render().astype(np.float64)
        return np.where(z > 0.0, z, np.nan)

    def hit_geoms(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W) id of the geom seen by each pixel of the last scene, -1 for none."""
        self.renderer.enable_segmentation_rendering()
        try:
            seg = self.renderer.render()
        finally:
            self.renderer.enable_depth_rendering()
        is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
        return np.where(is_geom, seg[..., 0], -1)

    def close(self) -> None:
        self.renderer.close()
