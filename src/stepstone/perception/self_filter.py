"""The robot's own body in its depth images: points on it are dropped before fusion.

A forward depth camera on a trotting A1 sees its front legs (a swinging foot ahead of
the trunk, a stance calf under the camera). Fused into the 2.5-D map, such a point
writes a 5–15 cm high "obstacle" into a stone's cell; the map keeps the upper envelope,
so the cell stays high until the camera sees it again, and once it is behind the camera
(where the hind legs will step) it stays high for good — the stone loses its steppable
strip. Elevation mappers on real robots filter their own body out first (ANYbotics'
elevation_mapping and its self-filters: a robot-model crop around the links).

:class:`SelfFilter` does it from the robot's model and its joint encoders: the model's
own collision geoms (trunk box, hip and shoulder cylinders, thigh and calf capsules,
foot spheres), posed in the trunk frame by forward kinematics at the image's joint
angles, each inflated by ``margin_m`` (encoder noise, the legs' motion within a frame,
depth noise near silhouettes); a point inside any of them is the robot. Cylinders are
tested as the capsule around them (conservative). Only points inside the body's bounding
box (inflated) are tested against the geoms: the stones ahead cost one comparison each.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError, SensorError, check_fields, check_range
from stepstone.robot import a1

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class SelfFilterConfig:
    """Parameters of :class:`SelfFilter`.

    Attributes:
        enabled: drop the robot's own points (False: keep every point, as before).
        margin_m: inflation of every body geom, m. Allowed [0, 0.1]. The default 2 cm
            covers a leg's travel in one 2 ms reading at swing speed (≈ 3 mm), encoder
            noise (< 1 mm at the foot) and the depth noise at the legs' range (≈ 2 mm at
            0.4 m), with room for the silhouettes' mixed pixels; it costs the ground
            within 2–4 cm of a stance foot, which the camera saw before the foot arrived.
    """

    enabled: bool = True
    margin_m: float = 0.02

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("margin_m", self.margin_m, 0.0, 0.1)


class SelfFilter:
    """Which points (in the trunk frame) lie on the robot at given joint angles."""

    def __init__(self, robot_model: mujoco.MjModel, config: SelfFilterConfig | None = None):
        self.config = SelfFilterConfig() if config is None else config
        if not isinstance(self.config, SelfFilterConfig):
            raise ConfigError(f"config must be a SelfFilterConfig, got {type(self.config)}")
        self.model = robot_model
        self.data = mujoco.MjData(robot_model)
        body = robot_model.geom_bodyid
        types = robot_model.geom_type
        known = (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE,
                 mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX)  # fmt: skip
        self._geoms = np.flatnonzero((body > 0) & np.isin(types, known))
        if self._geoms.size == 0:
            raise ConfigError("the robot model has no sphere, capsule, cylinder or box geoms")
        self._free = robot_model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
        if robot_model.nq != (7 if self._free else 0) + a1.N_JOINTS:
            raise ConfigError(f"the robot model has nq={robot_model.nq}: need the A1's 12 joints")

    def _pose(self, q_joints: FloatArray) -> None:
        q = np.asarray(q_joints, dtype=np.float64)
        if q.shape != (a1.N_JOINTS,) or not np.isfinite(q).all():
            raise SensorError(f"q_joints must be 12 finite joint angles, rad; got {q_joints!r}")
        d = self.data
        if self._free:
            d.qpos[:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # trunk at the origin: body frame
            d.qpos[7:] = q
        else:
            d.qpos[:] = q
        mujoco.mj_kinematics(self.model, d)

    def body_mask(self, points_body: FloatArray, q_joints: FloatArray) -> BoolArray:
        """(N,) whether each point (N, 3 in the trunk frame, m) is on the robot."""
        p = np.asarray(points_body, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise SensorError(f"points_body has shape {p.shape}: need (N, 3), m")
        out = np.zeros(len(p), dtype=np.bool_)
        if not self.config.enabled or len(p) == 0:
            return out
        self._pose(q_joints)
        m = self.config.margin_m
        centres = self.data.geom_xpos[self._geoms]
        reach = np.linalg.norm(self.model.geom_size[self._geoms], axis=1) + m
        lo = (centres - reach[:, None]).min(axis=0)
        hi = (centres + reach[:, None]).max(axis=0)
        # x first (most points lie ahead of the body's box), then y and z of those left.
        x = p[:, 0]
        near = np.flatnonzero((x >= lo[0]) & (x <= hi[0]))
        if near.size:
            rest = p[near, 1:]
            near = near[((rest >= lo[1:]) & (rest <= hi[1:])).all(axis=1)]
        if near.size == 0:
            return out
        q = p[near]
        hit = np.zeros(len(q), dtype=np.bool_)
        for g in self._geoms:
            hit |= self._inside(int(g), q, m)
        out[near] = hit
        return out

    def _inside(self, g: int, q: FloatArray, margin_m: float) -> BoolArray:
        c = self.data.geom_xpos[g]
        R = self.data.geom_xmat[g].reshape(3, 3)
        size = self.model.geom_size[g]
        kind = self.model.geom_type[g]
        d = q - c
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            return np.einsum("ij,ij->i", d, d) <= (size[0] + margin_m) ** 2
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            local = d @ R  # coordinates in the geom's frame
            return (np.abs(local) <= size + margin_m).all(axis=1)
        # Capsule, or the capsule around a cylinder: distance to the axis segment.
        axis = R[:, 2]
        t = np.clip(d @ axis, -size[1], size[1])
        r = d - t[:, None] * axis
        return np.einsum("ij,ij->i", r, r) <= (size[0] + margin_m) ** 2
