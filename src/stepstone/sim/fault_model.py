"""Applying a :class:`~stepstone.sim.fault_config.FaultConfig` to one world.

The world (:class:`stepstone.sim.world.World`) does, with ``WorldConfig.faults`` set:

* before it builds the model, :func:`~stepstone.sim.fault_terrain.faulted_terrain` (the
  stone heights), :func:`faulted_sensor_noise` and :func:`faulted_camera` (the sensor
  and camera settings the faults scale, lengthen or add to);
* once the model exists, :meth:`FaultModel.apply_to_model` (the trunk's mass and inertia,
  the stones' friction);
* at every reset :meth:`FaultModel.reset` (the push's time and direction, the flip
  generator), before every physics step :meth:`FaultModel.before_physics_step` (the push,
  through ``data.xfrc_applied``), after every ``World.step`` :meth:`FaultModel.advance`
  (the contact flips of the new sample) and in every reading :meth:`FaultModel.apply`
  (the IMU bias and the flips).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from stepstone.errors import ConfigError
from stepstone.sim.depth_config import DepthCameraConfig
from stepstone.sim.fault_config import FaultConfig
from stepstone.sim.fault_terrain import fault_rng
from stepstone.sim.sensor_noise_config import SCALED_FIELDS, SensorNoiseConfig
from stepstone.sim.types import BoolArray, FloatArray
from stepstone.terrain import Terrain

__all__ = ["FaultModel", "faulted_camera", "faulted_sensor_noise"]

# Spawn keys of the random faults' generators (stepstone.sim.fault_terrain.fault_rng);
# 3 is the stone heights'.
PUSH_STREAM, CONTACT_FLIP_STREAM, FRAME_LOSS_STREAM = 0, 1, 2
#: SCALED_FIELDS split: the IMU's (white noise, bias walks, turn-on biases), the encoders'.
IMU_FIELDS = tuple(f for f in SCALED_FIELDS if f.startswith(("gyro", "accel")))
ENCODER_FIELDS = tuple(f for f in SCALED_FIELDS if f.startswith("joint"))
_N_FEET = 4


def faulted_sensor_noise(
    base: SensorNoiseConfig | None, faults: FaultConfig | None
) -> SensorNoiseConfig | None:
    """The sensor model a world with ``faults`` runs: ``base`` with its IMU and encoder
    noise scaled and its contact delay lengthened; ``base`` None gets the A1-class model
    (``SensorNoiseConfig.a1()``) when one of those faults is on, else stays None."""
    if faults is None:
        return base
    imu_k, enc_k, delay_ms = (
        faults.imu_noise_scale,
        faults.encoder_noise_scale,
        faults.contact_delay_ms,
    )
    if imu_k == 1.0 and enc_k == 1.0 and delay_ms == 0.0:
        return base
    cfg = base if base is not None else SensorNoiseConfig.a1()
    changes: dict[str, float] = {f: getattr(cfg, f) * imu_k for f in IMU_FIELDS}
    changes |= {f: getattr(cfg, f) * enc_k for f in ENCODER_FIELDS}
    changes["contact_delay_ms"] = cfg.contact_delay_ms + delay_ms
    try:
        return dataclasses.replace(cfg, **changes)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise ConfigError(f"sensor faults on this sensor model: {exc}") from None


def faulted_camera(
    base: DepthCameraConfig | None, faults: FaultConfig | None
) -> DepthCameraConfig | None:
    """The camera a world with ``faults`` runs: ``base`` with its noise scaled, extra
    pixels invalid (dropout probabilities combine: ``1 - (1 - p0)(1 - p)``), frames
    lost and delivery later.  Depth faults without a camera are a ConfigError."""
    if faults is None or not faults.needs_camera:
        return base
    if base is None:
        raise ConfigError(
            f"depth camera faults ({', '.join(n for n in faults.active() if 'depth' in n)}) "
            "need a camera: set WorldConfig.camera"
        )
    p0, p = base.noise.dropout_fraction, faults.depth_invalid_fraction
    noise = dataclasses.replace(
        base.noise.scaled(faults.depth_noise_scale),
        dropout_fraction=1.0 - (1.0 - p0) * (1.0 - p),
    )
    try:
        return dataclasses.replace(
            base,
            noise=noise,
            latency_s=base.latency_s + 1e-3 * faults.depth_latency_ms,
            frame_loss_fraction=faults.depth_frame_loss_fraction,
        )
    except ConfigError as exc:
        raise ConfigError(f"depth camera faults on this camera: {exc}") from None


class FaultModel:
    """The faults of one world that act while it runs (module docstring).  Not
    thread-safe.  physics_dt_s: the world's physics step, s."""

    def __init__(self, faults: FaultConfig, physics_dt_s: float) -> None:
        if not isinstance(faults, FaultConfig):
            raise ConfigError(f"faults must be a FaultConfig, got {faults!r}")
        self.faults = faults
        self.physics_dt_s = float(physics_dt_s)
        self.gyro_bias_rps = np.array(faults.gyro_bias_rps, dtype=np.float64)
        self.accel_bias_mps2 = np.array(faults.accel_bias_mps2, dtype=np.float64)
        self._biased = bool(self.gyro_bias_rps.any() or self.accel_bias_mps2.any())
        # The push: a whole number of physics steps carrying exactly the impulse.
        self.push_steps = max(1, math.floor(faults.push_duration_s / physics_dt_s + 0.5))
        self.push_force_n = faults.push_impulse_ns / (self.push_steps * physics_dt_s)
        self.has_push = faults.push_impulse_ns > 0.0
        self._trunk_id = -1
        self.reset()

    # --- the model ---------------------------------------------------------------------
    def apply_to_model(self, model: mujoco.MjModel, terrain: Terrain) -> bool:
        """Scale the trunk's mass and inertia and set the stones' friction in ``model``
        (built from ``terrain``).  True if a mass changed (the caller then runs
        ``mj_setConst``, which derives the subtree masses and inertia weights)."""
        f = self.faults
        self._trunk_id = trunk = int(model.body("trunk").id)
        if f.stone_friction is not None:
            for stone in terrain.stones:
                model.geom_friction[model.geom(stone.name).id, 0] = f.stone_friction
        if f.trunk_mass_error == 0.0:
            return False
        model.body_mass[trunk] *= 1.0 + f.trunk_mass_error
        model.body_inertia[trunk] *= 1.0 + f.trunk_mass_error
        return True

    # --- running -------------------------------------------------------------------------
    def reset(self) -> None:
        """Restart every generator from the seed: the push's start step and sign, the
        first sample's contact flips."""
        f = self.faults
        rng = fault_rng(f.seed, PUSH_STREAM)
        lo, hi = f.push_time_range_s
        start_s = float(rng.uniform(lo, hi))
        self.push_start_step = math.floor(start_s / self.physics_dt_s + 0.5)
        self.push_sign = 1.0 if rng.random() < 0.5 else -1.0
        self._step = 0
        self._flip_rng = fault_rng(f.seed, CONTACT_FLIP_STREAM)
        self._flips = self._draw_flips()

    @property
    def push_start_s(self) -> float:
        """Simulated time after reset at which the push starts, s."""
        return self.push_start_step * self.physics_dt_s

    def before_physics_step(self, data: mujoco.MjData) -> None:
        """Set or clear the push force on the trunk for the coming physics step."""
        k, start = self._step, self.push_start_step
        if k == start:
            data.xfrc_applied[self._trunk_id, 1] = self.push_sign * self.push_force_n
        elif k == start + self.push_steps:
            data.xfrc_applied[self._trunk_id, 1] = 0.0
        self._step = k + 1

    def advance(self) -> None:
        """A new sample (one ``World.step``): draw its contact flips."""
        self._flips = self._draw_flips()

    def _draw_flips(self) -> BoolArray | None:
        p = self.faults.contact_flip_fraction
        if p == 0.0:
            return None
        return np.asarray(self._flip_rng.random(_N_FEET) < p)

    def apply(
        self,
        gyro_body: FloatArray,
        accel_body: FloatArray,
        foot_contact: BoolArray,
        t_s: float,
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """This sample's gyro (rad/s), accelerometer (m/s^2, body frame) and switch
        readings with the bias added, the flips applied and, from
        ``contact_dead_after_s`` on (``t_s``: the sample's time after reset, s), every
        switch dead (draws nothing)."""
        if self._biased:
            gyro_body = gyro_body + self.gyro_bias_rps
            accel_body = accel_body + self.accel_bias_mps2
        if self._flips is not None:
            foot_contact = foot_contact ^ self._flips
        dead = self.faults.contact_dead_after_s
        if dead is not None and t_s >= dead - 1e-9:
            foot_contact = np.zeros_like(foot_contact)
        return gyro_body, accel_body, foot_contact

    @property
    def flips(self) -> BoolArray:
        """(4,) which switches this sample flips (ground truth)."""
        return np.zeros(_N_FEET, dtype=bool) if self._flips is None else self._flips.copy()
