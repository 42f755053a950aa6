"""The A1's forward depth camera: z-depth images rendered by MuJoCo or ray cast.

Frames and units.  The camera frame ``C`` is OpenCV's: origin at the optical centre,
x right, y down, z forward along the optical axis.  (MuJoCo's own camera frame has y up
and looks along -z; ``R_world_C = R_world_mjcam @ diag(1, -1, -1)``.)  Pixel (u, v) is
column u, row v, row 0 at the top, with its centre at integer coordinates, so a pinhole
camera with square pixels and MuJoCo's vertical field of view ``fovy`` has
``fy = fx = (H / 2) / tan(fovy / 2)``, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``; the
horizontal field of view follows from the aspect ratio (88.8 deg at 424 x 240).  Depth is
the z-distance along the optical axis, in metres (MuJoCo's depth buffer, linearised, is
exactly that; the ray caster casts ``R_world_C (x/z, y/z, 1)`` and ``mj_multiRay``
returns distance in units of that vector, i.e. z).  Invalid pixels are NaN.  Times in s.

Backends: ``"render"`` (offscreen OpenGL through EGL or OSMesa, ``mujoco.Renderer``) and
``"raycast"`` (``mujoco.mj_multiRay``, no OpenGL needed, slower); ``"auto"`` tries the
renderer and falls back to ray casting with a one-line log warning.  Both see the same
geoms (the renderer's default geom groups 0-2, static bodies included, no sites), the
robot's own geoms included: neither excludes the robot (a real camera sees its own legs
too), so the two agree pixel for pixel except along silhouette edges.  With
``robot_mask=True`` each image carries the ground-truth mask of pixels that see the
robot (from the ray hits, or from an extra segmentation pass when rendering).

The image shows the robot's configuration ``qpos`` at ``world.t_s`` exactly: the camera
recomputes kinematics on a private ``MjData`` (after ``mj_step`` MuJoCo's own poses lag
``qpos`` by one step) and never writes to ``world.data``.  ``DepthImage.T_world_camera``
and ``robot_mask`` are ground truth: perception must not use them except as an oracle.
"""

from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from stepstone.errors import ConfigError, SensorError, check_choice, check_range
from stepstone.sim.depth_noise import DepthNoiseConfig, DepthNoiseModel
from stepstone.sim.types import BoolArray, FloatArray
from stepstone.sim.world import World

_LOG = logging.getLogger(__name__)
BACKENDS: tuple[str, ...] = ("auto", "render", "raycast")
_MJ_FROM_CV = np.diag([1.0, -1.0, -1.0])  # OpenCV camera axes expressed in MuJoCo's
_RENDER_ZNEAR_M = 0.005  # near clipping plane of the renderer (below any allowed min range)
_EPS_S = 1e-9


def _check_int(name: str, value: object, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(f"{name}={value!r} is out of range: allowed integers in [{low}, {high}]")
    return value


@dataclass(frozen=True)
class DepthCameraConfig:
    """Depth camera settings (defaults: a RealSense D435 at 424 x 240, 30 Hz).

    rate_hz: image rate in simulated time. Allowed [0.1, 1000].
    width, height: image size, px. Allowed integers in [4, 4096].
    backend: ``"auto"`` (render, else ray cast), ``"render"`` or ``"raycast"``.
    min_range_m: nearer returns are invalid (D435 Min-Z is ~0.1-0.3 m, less at lower
        resolutions). Allowed [0.01, 10].
    max_range_m: farther returns are invalid. Allowed (min_range_m, 50].
    noise: the D435 noise model; ``DepthNoiseConfig.noise_free()`` for exact depth.
    latency_s: delay from capture to delivery by :meth:`DepthCamera.poll`. Allowed [0, 1].
    camera: name of the MJCF camera. seed: seeds the noise generator if none is passed.
    robot_mask: also compute the ground-truth mask of pixels whose line of sight first
        meets a robot geom (whatever the range gating; one extra pass when rendering).
    """

    rate_hz: float = 30.0
    width: int = 424
    height: int = 240
    backend: str = "auto"
    min_range_m: float = 0.1
    max_range_m: float = 3.0
    noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    latency_s: float = 0.0
    camera: str = "depth_camera"
    seed: int = 0
    robot_mask: bool = False

    def __post_init__(self) -> None:
        check_range("rate_hz", self.rate_hz, 0.1, 1000.0)
        _check_int("width", self.width, 4, 4096)
        _check_int("height", self.height, 4, 4096)
        check_choice("backend", self.backend, BACKENDS)
        check_range("min_range_m", self.min_range_m, 0.01, 10.0)
        check_range("max_range_m", self.max_range_m, 0.01, 50.0)
        if self.max_range_m <= self.min_range_m:
            raise ConfigError(
                f"max_range_m={self.max_range_m!r} <= min_range_m={self.min_range_m!r}: "
                "allowed max_range_m > min_range_m"
            )
        check_range("latency_s", self.latency_s, 0.0, 1.0)
        _check_int("seed", self.seed, 0, 2**63 - 1)
        if not isinstance(self.noise, DepthNoiseConfig):
            raise ConfigError(f"noise must be a DepthNoiseConfig, got {self.noise!r}")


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
        """(H, W, 3) ray of every pixel in the camera frame, scaled to z = 1."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        x, y = (u - self.cx) / self.fx, (v - self.cy) / self.fy
        return np.stack([x, y, np.ones_like(x)], axis=-1)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class DepthImage:
    """One depth image.  ``depth_m`` (H, W) z-depth, NaN where invalid; ``valid`` its
    finite pixels; ``t_s`` capture time; ``T_world_camera`` the 4 x 4 pose of frame C at
    capture and ``robot_mask`` (or None) the pixels seeing the robot: both ground truth."""

    depth_m: FloatArray
    t_s: float
    intrinsics: CameraIntrinsics
    T_world_camera: FloatArray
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
        T = np.asarray(self.T_world_camera, dtype=np.float64)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise SensorError(f"T_world_camera must be a finite 4x4 matrix, got {T.shape}")
        if not math.isfinite(self.t_s):
            raise SensorError(f"t_s must be finite, got {self.t_s}")
        object.__setattr__(self, "depth_m", _readonly(depth))
        object.__setattr__(self, "valid", _readonly(valid))
        object.__setattr__(self, "T_world_camera", _readonly(T))
        if self.robot_mask is not None:
            mask = np.asarray(self.robot_mask, dtype=bool)
            if mask.shape != shape:
                raise SensorError(f"robot_mask must be {shape}, got {mask.shape}")
            object.__setattr__(self, "robot_mask", _readonly(mask))


def camera_frame_points(image: DepthImage) -> FloatArray:
    """(N, 3) points of the valid pixels in frame C (x right, y down, z forward), m, in
    row-major pixel order (the order of ``image.depth_m[image.valid]``)."""
    z = image.depth_m[image.valid]
    out: FloatArray = image.intrinsics.rays()[image.valid] * z[:, None]
    return out


def to_world(points_cam: FloatArray, T_world_camera: FloatArray) -> FloatArray:
    """Points (N, 3) in frame C mapped to the world frame by the 4 x 4 ``T_world_camera``."""
    p = np.asarray(points_cam, dtype=np.float64)
    T = np.asarray(T_world_camera, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or T.shape != (4, 4):
        raise SensorError(f"need points (N, 3) and a 4x4 pose, got {p.shape} and {T.shape}")
    if not (np.isfinite(p).all() and np.isfinite(T).all()):
        raise SensorError("points_cam and T_world_camera must be finite (drop invalid pixels)")
    out: FloatArray = p @ T[:3, :3].T + T[:3, 3]
    return out


class _Raycast:
    """Casts one ray per pixel with ``mj_multiRay``."""

    def __init__(self, model: mujoco.MjModel, cam_id: int, intr: CameraIntrinsics) -> None:
        self.model, self.cam_id = model, cam_id
        self.rays_mj = (intr.rays() @ _MJ_FROM_CV).reshape(-1, 3)  # MuJoCo camera frame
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


class _Render:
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


class DepthCamera:
    """The depth camera on ``world``'s robot: :meth:`capture` now, or :meth:`poll` on a
    rate and latency schedule.  ``rng`` (default ``default_rng(config.seed)``) draws the
    noise.  Call :meth:`close` (or use ``with``) to free an OpenGL context early."""

    def __init__(
        self,
        world: World,
        config: DepthCameraConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.world = world
        self.config = cfg = config or DepthCameraConfig()
        m = world.model
        self.cam_id = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, cfg.camera))
        if self.cam_id < 0:
            raise ConfigError(f"camera {cfg.camera!r} is not in the model")
        perspective = int(m.cam_projection[self.cam_id]) == int(
            mujoco.mjtProjection.mjPROJ_PERSPECTIVE
        )
        if not perspective or np.any(m.cam_sensorsize[self.cam_id] > 0):
            raise ConfigError(f"camera {cfg.camera!r}: only fovy-based perspective cameras")
        self.intrinsics = CameraIntrinsics.from_fovy(
            cfg.width, cfg.height, float(m.cam_fovy[self.cam_id])
        )
        self.noise_model = DepthNoiseModel(cfg.noise, self.intrinsics.fx)
        self.rng = rng if rng is not None else np.random.default_rng(cfg.seed)
        self._data = mujoco.MjData(m)
        self._opt = mujoco.MjvOption()
        self._opt.sitegroup[:] = 0
        trunk = m.body("trunk").id
        self._robot_geom = np.append(m.body_rootid[m.geom_bodyid] == trunk, False)  # [-1]: none
        self.fallback_reason: str | None = None
        self._backend: _Raycast | _Render = self._make_backend(cfg.backend)
        self.backend = "render" if isinstance(self._backend, _Render) else "raycast"
        self.reset()

    def _make_backend(self, backend: str) -> _Raycast | _Render:
        if backend == "raycast":
            return _Raycast(self.world.model, self.cam_id, self.intrinsics)
        try:
            return _Render(self.world.model, self.cam_id, self.intrinsics)
        except Exception as exc:  # any GL failure means "no renderer here"
            reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
            if backend == "render":
                msg = f"backend='render' but offscreen rendering failed ({reason})"
                raise ConfigError(msg + "; use backend='raycast' or 'auto'") from exc
            self.fallback_reason = reason
            _LOG.warning("depth camera: offscreen rendering unavailable (%s); ray casting", reason)
            return _Raycast(self.world.model, self.cam_id, self.intrinsics)

    # --- capture ---------------------------------------------------------------------
    def _sync(self) -> None:
        src, dst = self.world.data, self._data
        if not np.isfinite(src.qpos).all():
            raise SensorError(f"world state contains NaN or inf at t={src.time}: cannot render")
        dst.qpos[:], dst.mocap_pos[:], dst.mocap_quat[:] = src.qpos, src.mocap_pos, src.mocap_quat
        dst.time = src.time
        mujoco.mj_kinematics(self.world.model, dst)
        mujoco.mj_camlight(self.world.model, dst)

    def pose(self) -> FloatArray:
        """4 x 4 ``T_world_camera`` of frame C at the last sync (ground truth)."""
        T = np.eye(4)
        T[:3, :3] = self._data.cam_xmat[self.cam_id].reshape(3, 3) @ _MJ_FROM_CV
        T[:3, 3] = self._data.cam_xpos[self.cam_id]
        return T

    def capture(self) -> DepthImage:
        """A depth image of the world as it is now (noise from ``config.noise``)."""
        cfg = self.config
        self._sync()
        z_true = self._backend.depth(self._data, self._opt, cfg.max_range_m)
        depth = self.noise_model.apply(z_true, self.rng, cfg.min_range_m, cfg.max_range_m)
        mask = None
        if cfg.robot_mask:
            mask = self._robot_geom[self._backend.hit_geoms(self._data)]
        return DepthImage(
            depth, self.world.t_s, self.intrinsics, self.pose(), np.isfinite(depth), mask
        )

    # --- schedule --------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the schedule and the images in flight (e.g. after ``World.reset``)."""
        self._t0: float | None = None
        self._next_due_s = -math.inf
        self._last_poll_s = -math.inf
        self._queue: list[DepthImage] = []
        self.dropped_frames = 0

    def is_due(self, t_s: float) -> bool:
        """Whether a capture is due at sim time ``t_s`` (captures at t0 + k / rate_hz)."""
        return t_s >= self._next_due_s - _EPS_S

    def poll(self) -> DepthImage | None:
        """Call once per control step: captures when due, and returns the newest image
        whose latency has elapsed (captured at ``t - latency_s``, or up to one physics step
        later), or None.  Older ready images are dropped (counted in ``dropped_frames``).
        Sim time going backwards resets the schedule."""
        t = self.world.t_s
        if t < self._last_poll_s - _EPS_S:
            self.reset()
        self._last_poll_s = t
        if self.is_due(t):
            self._queue.append(self.capture())
            self._t0 = t if self._t0 is None else self._t0
            k = math.floor((t - self._t0) * self.config.rate_hz + 1e-6) + 1
            self._next_due_s = self._t0 + k / self.config.rate_hz
        ready = [im for im in self._queue if im.t_s + self.config.latency_s <= t + _EPS_S]
        if not ready:
            return None
        self._queue = self._queue[len(ready) :]
        self.dropped_frames += len(ready) - 1
        return ready[-1]

    # --- resources -------------------------------------------------------------------
    def close(self) -> None:
        if isinstance(self._backend, _Render):
            self._backend.close()

    def __enter__(self) -> DepthCamera:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
