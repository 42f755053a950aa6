"""stepstone.estimation: contact-aided invariant EKF for the base state.

The filter (Hartley et al., IJRR 2020) estimates ``R_world_body``, ``v_world`` and
``p_world`` of the IMU (and the world positions of the feet in contact, and optionally the
IMU biases) from IMU samples and leg forward kinematics with binary contact::

    ekf = InvariantEKF(InEKFConfig(), BaseEstimate(R, v, p, InEKFConfig().initial_covariance()))
    ekf.propagate(ImuSample(gyro_body, accel_body, dt_s))
    ekf.correct(LegMeasurement(contact, p_foot_body))
    est = ekf.estimate()

See ``inekf`` for the model, ``types`` for frames and units, ``config`` for the noise model.
"""

from stepstone.estimation.config import InEKFConfig
from stepstone.estimation.inekf import InvariantEKF
from stepstone.estimation.types import (
    BaseEstimate,
    ImuSample,
    LegMeasurement,
    foot_covariance_from_encoders,
)

__all__ = [
    "BaseEstimate",
    "ImuSample",
    "InEKFConfig",
    "InvariantEKF",
    "LegMeasurement",
    "foot_covariance_from_encoders",
]
