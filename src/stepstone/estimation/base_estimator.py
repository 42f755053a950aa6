"""The base-state estimator the controllers and the map use: A1 sensors -> InEKF -> pose.

:class:`BaseStateEstimator` turns each :class:`~stepstone.sim.types.SensorReadings` into
the filter's inputs — the IMU sample (the IMU site is at the trunk origin, axes aligned
with the trunk) and the leg measurement (foot positions in the trunk frame from the joint
encoders through :class:`~stepstone.robot.kinematics.LegKinematics`, with their
covariance from encoder noise through the foot Jacobians; contact from the foot sensors)
— and returns the filter's :class:`BaseEstimate` of the trunk (IMU) pose and velocity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stepstone.errors import SimulationError, check_range
from stepstone.estimation.config import InEKFConfig
from stepstone.estimation.inekf import InvariantEKF
from stepstone.estimation.types import (
    BaseEstimate,
    ImuSample,
    LegMeasurement,
    foot_covariance_from_encoders,
)
from stepstone.robot.kinematics import LegKinematics
from stepstone.sim.types import BaseState, SensorReadings


@dataclass(frozen=True)
class BaseEstimatorConfig:
    """The filter's noise model and the encoder noise used for the kinematic covariance.

    encoder_std_rad: joint-angle noise behind each foot position (A1 encoders: ~1e-3 rad);
    a floor ``min_foot_std_m`` keeps the covariance from collapsing at singular poses.
    """

    inekf: InEKFConfig = field(default_factory=InEKFConfig)
    encoder_std_rad: float = 2e-3
    min_foot_std_m: float = 2e-3

    def __post_init__(self) -> None:
        check_range("encoder_std_rad", self.encoder_std_rad, 0.0, 0.5)
        check_range("min_foot_std_m", self.min_foot_std_m, 0.0, 0.5)


class BaseStateEstimator:
    """Sensor readings in, trunk pose and velocity out (one filter step per reading)."""

    def __init__(self, config: BaseEstimatorConfig | None = None) -> None:
        self.config = config or BaseEstimatorConfig()
        self._kin = LegKinematics()
        self._ekf: InvariantEKF | None = None
        self._t_last = 0.0

    def reset(self, initial: BaseState, t_s: float) -> None:
        """Start the filter at a known pose (e.g. the spawn pose on the start platform)."""
        cfg = self.config.inekf
        self._ekf = InvariantEKF(
            cfg,
            BaseEstimate(
                initial.R_world_body,
                initial.v_world,
                initial.p_world,
                cfg.initial_covariance(),
                t_s=t_s,
            ),
        )
        self._t_last = t_s

    def update(self, readings: SensorReadings) -> BaseEstimate:
        """Propagate with the IMU over the time since the last reading, then correct."""
        if self._ekf is None:
            raise SimulationError("BaseStateEstimator.reset() must be called before update()")
        dt = readings.t_s - self._t_last
        if dt > 0.0:
            self._ekf.propagate(ImuSample(readings.gyro_body, readings.accel_body, dt))
            self._t_last = readings.t_s
        q = readings.q_joints
        J = self._kin.foot_jacobians_body(q)
        cov = foot_covariance_from_encoders(J, self.config.encoder_std_rad)
        cov = cov + (self.config.min_foot_std_m**2) * np.eye(3)
        self._ekf.correct(
            LegMeasurement(readings.foot_contact, self._kin.foot_positions_body(q), cov)
        )
        return self._ekf.estimate()
