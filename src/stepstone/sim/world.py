"""The MuJoCo world: the A1 standing on a terrain, stepped with joint torques.

``World.step(torques)`` advances the physics and returns only what a real A1
measures (:class:`SensorReadings`); ground truth comes from ``World.ground_truth()``
and reaches a controller only when ``WorldConfig.oracle`` is set.

The forward depth camera is part of the world when ``WorldConfig.camera`` is set
(``World.camera``, a :class:`~stepstone.sim.depth_camera.DepthCamera`; else None and
nothing is ever rendered).  It runs on its own schedule in simulated time, so the world
does not poll it: the run loop does, once per control step, and hands each new image to
the controller in ``SensorReadings.depth`` (:mod:`stepstone.sim.stepping`).

With ``WorldConfig.faults`` the world runs under those faults
(:mod:`stepstone.sim.fault_model`): ``World.terrain`` is then the course as built (with
the stone height offsets), which every reader of the course must use.
"""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from stepstone.errors import SimulationDivergedError, SimulationError
from stepstone.robot import a1, mjcf
from stepstone.sim.depth_camera import DepthCamera
from stepstone.sim.divergence import all_finite as _all_finite
from stepstone.sim.divergence import divergence_warnings as _divergence_warnings
from stepstone.sim.fault_model import (
    FRAME_LOSS_STREAM,
    FaultModel,
    faulted_camera,
    faulted_sensor_noise,
)
from stepstone.sim.fault_terrain import fault_rng, faulted_terrain
from stepstone.sim.sensor_noise import SensorNoiseModel
from stepstone.sim.soft_stones import split_soft_stones
from stepstone.sim.types import BaseState, FloatArray, GroundTruth, SensorReadings
from stepstone.sim.world_config import WorldConfig
from stepstone.terrain import Terrain

__all__ = ["World", "WorldConfig", "build_model"]


_log = logging.getLogger("stepstone.mujoco")


def _log_mujoco_warning(message: str) -> None:
    _log.warning("MuJoCo: %s", message)


# Without a handler MuJoCo appends each warning to MUJOCO_LOG.TXT in the current folder;
# send them to Python's logging instead (unless someone installed their own handler).
if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(_log_mujoco_warning)


def build_model(
    terrain: Terrain, physics_dt_s: float = 0.001, stone_sink_m: float = 0.0
) -> mujoco.MjModel:
    """Compile the A1 plus ``terrain`` into one MuJoCo model; ``stone_sink_m`` > 0 puts
    each stone on a spring (:mod:`stepstone.sim.soft_stones`), after the robot."""
    if stone_sink_m <= 0.0:
        xml = mjcf.robot_xml(timestep_s=physics_dt_s, extra_worldbody=terrain.mjcf())
        return mujoco.MjModel.from_xml_string(xml)
    static, bodies, contact = split_soft_stones(terrain, stone_sink_m)
    xml = mjcf.robot_xml(timestep_s=physics_dt_s, extra_worldbody=static)
    head, _, tail = xml.rpartition("</worldbody>")  # the stones after the robot
    xml = head + bodies + "\n  </worldbody>\n  " + contact + tail
    return mujoco.MjModel.from_xml_string(xml)


class World:
    """The A1 on a terrain.  Not thread-safe; one per process or per trial.

    ``camera`` is the depth camera of ``config.camera`` (or None); :meth:`close` (or
    ``with``) frees its OpenGL context early.
    """

    def __init__(self, terrain: Terrain, config: WorldConfig | None = None) -> None:
        self.config = c = config or WorldConfig()
        faults = c.faults
        self.terrain = faulted_terrain(terrain, faults)  # what the model and scoring see
        sink_m = 0.0 if faults is None else faults.stone_sink_m
        self.model = build_model(self.terrain, c.physics_dt_s, sink_m)
        self.fault_model: FaultModel | None = None
        mass_changed = False
        if faults is not None and not faults.is_nominal:
            self.fault_model = FaultModel(faults, c.physics_dt_s)
            mass_changed = self.fault_model.apply_to_model(self.model, self.terrain)
        self.data = mujoco.MjData(self.model)
        if mass_changed:
            mujoco.mj_setConst(self.model, self.data)  # subtree masses, inertia weights
        m = self.model
        self._trunk_id = m.body("trunk").id
        self._foot_geom = np.array([m.geom(f"{n}_foot").id for n in a1.LEG_NAMES])
        self._foot_site = np.array([m.site(f"{n}_foot").id for n in a1.LEG_NAMES])
        self._robot_geom = m.body_rootid[m.geom_bodyid] == self._trunk_id
        self._robot_geom_list: list[bool] = self._robot_geom.tolist()
        self._foot_geom_list: list[int] = self._foot_geom.tolist()
        self._adr = {m.sensor(i).name: int(m.sensor_adr[i]) for i in range(m.nsensor)}
        self._touch_adr = np.array([self._adr[f"{n}_touch"] for n in a1.LEG_NAMES])
        gyro, acc = self._adr["gyro"], self._adr["accelerometer"]
        self._gyro, self._acc = slice(gyro, gyro + 3), slice(acc, acc + 3)
        self._qj = slice(7, 7 + a1.N_JOINTS)
        self._dqj = slice(6, 6 + a1.N_JOINTS)
        self.camera_config = cam = faulted_camera(c.camera, faults)
        self.camera: DepthCamera | None = None if cam is None else DepthCamera(self, cam)
        self.sensor_noise_config = noise = faulted_sensor_noise(c.sensor_noise, faults)
        self.sensor_noise: SensorNoiseModel | None = (
            None
            if noise is None
            else SensorNoiseModel(noise, c.physics_dt_s, c.contact_threshold_n)
        )
        self.reset()

    # --- state -------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        return float(self.data.time)

    def reset(self, q_joints: FloatArray | None = None) -> SensorReadings:
        """Put the A1 at the spawn point, level, feet just touching, at rest.

        The camera, if any, forgets its schedule and images in flight and restarts its
        noise generator from ``config.camera.seed``: every trial on this world sees the
        same noise (the next poll captures the first image).  So does the sensor noise
        model, if any (from ``config.sensor_noise.seed``, with fresh turn-on biases), and
        the faults, if any (from ``config.faults.seed``: push time and sign, flips, lost
        frames).
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        x, y = self.config.spawn_xy_m
        ground_z = float(self.terrain.top_height(np.array([[x, y]]))[0])
        d.qpos[0:3] = (x, y, ground_z + a1.NOMINAL_STANDING_HEIGHT_M)
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        d.qpos[self._qj] = a1.NOMINAL_JOINT_ANGLES_RAD if q_joints is None else q_joints
        mujoco.mj_forward(m, d)
        faults = self.fault_model
        if self.camera is not None:
            loss = None if faults is None else fault_rng(faults.faults.seed, FRAME_LOSS_STREAM)
            self.camera.reset(rng=np.random.default_rng(self.camera.config.seed), loss_rng=loss)
        if self.sensor_noise is not None:
            self.sensor_noise.reset(d.sensordata[self._touch_adr])
        if faults is not None:
            faults.reset()
        return self.readings()

    def close(self) -> None:
        """Free the depth camera's OpenGL context (it captures no more images after)."""
        if self.camera is not None:
            self.camera.close()

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def step(self, torques: FloatArray, n_substeps: int = 1) -> SensorReadings:
        """Apply joint torques (N m; MuJoCo clips them to the motor limits) for
        ``n_substeps`` physics steps and return the sensor readings."""
        tau = np.asarray(torques, dtype=np.float64)
        if tau.shape != (a1.N_JOINTS,):
            raise SimulationError(f"torques must have shape (12,), got {tau.shape}")
        if not _all_finite(tau):
            raise SimulationError(f"torques contain NaN or inf: {tau}")
        self.data.ctrl[:] = tau  # MuJoCo clips to ctrlrange = +-MOTOR_TORQUE_LIMIT_NM
        model, data = self.model, self.data
        t_before = float(data.time)
        noise, faults = self.sensor_noise, self.fault_model
        touch = None if noise is None else np.empty((n_substeps, a1.N_LEGS))
        push = None if faults is None or not faults.has_push else faults
        for i in range(n_substeps):
            if push is not None:
                push.before_physics_step(data)
            mujoco.mj_step(model, data)
            if touch is not None:  # the contact switches see every physics step
                touch[i] = data.sensordata[self._touch_adr]
        # MuJoCo answers a NaN, inf or huge (> 1e10) acceleration, position or velocity by
        # resetting the state and the clock (and counting a warning): the clock tells.
        dt = model.opt.timestep
        if abs(float(data.time) - t_before - n_substeps * dt) > 0.5 * dt or not _all_finite(
            data.qpos
        ):
            raise SimulationDivergedError(
                f"simulation diverged at t={t_before:.4f} s ({_divergence_warnings(data)})",
                t_before,
            )
        if noise is not None and touch is not None:
            noise.advance(touch)
        if faults is not None:
            faults.advance()
        return self.readings()

    # --- sensing -------------------------------------------------------------------
    def readings(self) -> SensorReadings:
        """The A1's own sensors, from MuJoCo's sensor data.

        MuJoCo evaluates sensors before it integrates, so after ``step`` the IMU, encoder
        velocity and touch values describe the start of the last physics step (one
        physics step of latency, as a real sensor bus has); joint angles are current.
        With ``config.sensor_noise`` the values pass through :attr:`sensor_noise` (which
        the last ``step`` advanced; calling this again returns the same sample).
        """
        d = self.data
        s = d.sensordata
        gyro, accel = s[self._gyro].copy(), s[self._acc].copy()
        q, dq = d.qpos[self._qj].copy(), d.qvel[self._dqj].copy()
        noise = self.sensor_noise
        if noise is None:
            contact = s[self._touch_adr] > self.config.contact_threshold_n
        else:
            gyro, accel, q, dq = noise.apply(gyro, accel, q, dq)
            contact = noise.foot_contact
        if self.fault_model is not None:
            gyro, accel, contact = self.fault_model.apply(gyro, accel, contact, float(d.time))
        return SensorReadings(
            t_s=float(d.time),
            gyro_body=gyro,
            accel_body=accel,
            q_joints=q,
            dq_joints=dq,
            foot_contact=contact,
            oracle=self.ground_truth() if self.config.oracle else None,
        )

    def base_state(self) -> BaseState:
        d = self.data
        qpos, qvel = d.qpos, d.qvel
        return BaseState(
            p_world=qpos[0:3].copy(),
            quat_wxyz=qpos[3:7].copy(),
            R_world_body=d.xmat[self._trunk_id].reshape(3, 3).copy(),
            v_world=qvel[0:3].copy(),  # MuJoCo free joint: linear velocity in world
            omega_body=qvel[3:6].copy(),  # ... and angular velocity in the body frame
        )

    def ground_truth(self) -> GroundTruth:
        d = self.data
        touching = self.robot_geoms_in_contact()
        return GroundTruth(
            t_s=float(d.time),
            base=self.base_state(),
            q_joints=d.qpos[self._qj].copy(),
            dq_joints=d.qvel[self._dqj].copy(),
            p_feet_world=d.site_xpos[self._foot_site],  # fancy indexing copies
            foot_contact=self._feet_among(touching),
            robot_geoms_in_contact=touching,
        )

    def robot_geoms_in_contact(self) -> np.ndarray:
        """Robot geom ids touching the environment (one entry per contact)."""
        d = self.data
        if d.ncon == 0:
            return np.zeros(0, dtype=np.int64)
        robot = self._robot_geom_list
        # The robot's geom of each mixed pair (one geom the robot's, the other not); a few
        # contacts at a time, so plain Python beats a chain of small array operations.
        out = [a if robot[a] else b for a, b in d.contact.geom.tolist() if robot[a] != robot[b]]
        return np.array(out, dtype=np.int64)

    def foot_contact_truth(self) -> np.ndarray:
        """(4,) bool: each foot geom touches the environment (not the robot itself)."""
        return self._feet_among(self.robot_geoms_in_contact())

    def _feet_among(self, robot_geoms: np.ndarray) -> np.ndarray:
        touching = set(robot_geoms.tolist())
        return np.array([g in touching for g in self._foot_geom_list], dtype=bool)

    @property
    def foot_geom_ids(self) -> np.ndarray:
        return self._foot_geom.copy()
