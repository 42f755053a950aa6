"""Values that flow into and out of the invariant EKF (frozen dataclasses of numpy arrays).

Frames: *body* is the IMU frame (x forward, y left, z up), *world* is z up with gravity
``(0, 0, -9.81)`` m/s^2. Leg order is FR, FL, RR, RL (index 0..3).

* :class:`ImuSample` -- one IMU reading held constant over ``dt_s`` (zero-order hold):
  ``gyro_body`` (rad/s) and ``accel_body``, the *specific force* in m/s^2
  (``R^T (a_world - g_world)``: ``+9.81`` on z for a level robot at rest, as MuJoCo's
  accelerometer reports).
* :class:`LegMeasurement` -- binary contact per leg and the forward-kinematics foot
  positions ``p_foot_body`` (m, body frame), optionally with their covariances (m^2).
* :class:`BaseEstimate` -- the filter's base state: ``R_world_body``, ``v_world`` (m/s),
  ``p_world`` (m), the (9, 9) covariance of the right-invariant error
  ``xi = log(X_hat X^-1)`` ordered (rotation, velocity, position; world frame), the biases
  (body frame; zero when biases are not estimated) and the time ``t_s``.

Readings are validated on construction: a wrong shape or a NaN/inf raises
:class:`~stepstone.errors.SensorError`; a malformed ``BaseEstimate`` raises
:class:`~stepstone.errors.ConfigError` (it is how a filter is configured to start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError, SensorError, StepstoneError

FloatArray = NDArray[np.float64]
N_LEGS = 4
MAX_IMU_DT_S = 1.0
_T = TypeVar("_T")


def unchecked(cls: type[_T], **values: Any) -> _T:
    """An instance of one of these frozen classes built without its checks.

    Only for values the package computed itself from readings that were checked on the
    way in (:class:`~stepstone.sim.types.SensorReadings` rejects NaN, inf and bad
    shapes): the estimator does this at 500 Hz, where the checks cost more than the
    filter. Arrays are stored as given: pass copies the caller will not change.
    """
    obj = object.__new__(cls)
    for name, value in values.items():
        object.__setattr__(obj, name, value)
    return obj


def _array(
    name: str, value: object, shape: tuple[int, ...], error: type[StepstoneError]
) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be a real array of shape {shape}: {exc}") from None
    if arr.shape != shape:
        raise error(f"{name} has shape {arr.shape}: shape {shape} is required")
    if not np.isfinite(arr).all():
        raise error(f"{name} contains NaN or inf: every entry must be finite")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class ImuSample:
    """One IMU reading: ``gyro_body`` (3,) rad/s, ``accel_body`` (3,) m/s^2 specific force,
    held over ``dt_s`` seconds (0 < dt_s <= 1)."""

    gyro_body: FloatArray
    accel_body: FloatArray
    dt_s: float

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "gyro_body", _array("gyro_body", self.gyro_body, (3,), SensorError)
        )
        object.__setattr__(
            self, "accel_body", _array("accel_body", self.accel_body, (3,), SensorError)
        )
        try:
            dt = float(self.dt_s)
        except (TypeError, ValueError):
            raise SensorError(
                f"dt_s={self.dt_s!r} is not a number: a duration in s is required"
            ) from None
        if not (0.0 < dt <= MAX_IMU_DT_S):  # also rejects NaN
            raise SensorError(f"dt_s={self.dt_s!r} is out of range: allowed (0, {MAX_IMU_DT_S}] s")
        object.__setattr__(self, "dt_s", dt)


@dataclass(frozen=True)
class LegMeasurement:
    """Contact flags (4,) bool and foot positions ``p_foot_body`` (4, 3) m, legs FR, FL, RR, RL.

    ``cov_foot_body`` (4, 3, 3) m^2, if given, is the covariance of each foot position
    (symmetric positive semi-definite); otherwise the filter uses
    ``InEKFConfig.kinematic_noise_std_m``. See :func:`foot_covariance_from_encoders`.
    """

    contact: NDArray[np.bool_]
    p_foot_body: FloatArray
    cov_foot_body: FloatArray | None = None

    def __post_init__(self) -> None:
        contact = np.array(self.contact)
        if contact.shape != (N_LEGS,):
            raise SensorError(f"contact has shape {contact.shape}: shape ({N_LEGS},) is required")
        if contact.dtype != np.bool_:
            if contact.dtype.kind not in "iuf" or not np.isin(contact, (0, 1)).all():
                raise SensorError(f"contact={contact!r} is not allowed: booleans (or 0/1) only")
            contact = contact.astype(np.bool_)
        contact.setflags(write=False)
        object.__setattr__(self, "contact", contact)
        object.__setattr__(
            self, "p_foot_body", _array("p_foot_body", self.p_foot_body, (N_LEGS, 3), SensorError)
        )
        if self.cov_foot_body is not None:
            cov = _array("cov_foot_body", self.cov_foot_body, (N_LEGS, 3, 3), SensorError)
            scale = max(1.0, float(np.abs(cov).max()))
            # max |C - Cᵀ| rather than np.allclose: this runs at every kinematic reading
            if float(np.abs(cov - cov.transpose(0, 2, 1)).max()) > 1e-12 * scale:
                raise SensorError(
                    "cov_foot_body is not symmetric: each 3x3 block must equal its transpose"
                )
            if float(np.linalg.eigvalsh(cov).min()) < -1e-12 * scale:
                raise SensorError(
                    "cov_foot_body has a negative eigenvalue: each block must be positive "
                    "semi-definite"
                )
            object.__setattr__(self, "cov_foot_body", cov)


def _zeros3() -> FloatArray:
    return np.zeros(3)


@dataclass(frozen=True)
class BaseEstimate:
    """Base state and the (9, 9) covariance of its right-invariant error (R, v, p order)."""

    R_world_body: FloatArray
    v_world: FloatArray
    p_world: FloatArray
    covariance: FloatArray
    bias_gyro: FloatArray = field(default_factory=_zeros3)
    bias_accel: FloatArray = field(default_factory=_zeros3)
    t_s: float = 0.0

    def __post_init__(self) -> None:
        shapes = {
            "R_world_body": (3, 3),
            "v_world": (3,),
            "p_world": (3,),
            "covariance": (9, 9),
            "bias_gyro": (3,),
            "bias_accel": (3,),
        }
        for name, shape in shapes.items():
            object.__setattr__(self, name, _array(name, getattr(self, name), shape, ConfigError))
        try:
            t = float(self.t_s)
        except (TypeError, ValueError):
            raise ConfigError(
                f"t_s={self.t_s!r} is not a number: a time in s is required"
            ) from None
        if not math.isfinite(t):
            raise ConfigError(f"t_s={self.t_s!r} is not allowed: the time must be finite")
        object.__setattr__(self, "t_s", t)


def foot_covariance_from_encoders(
    jacobians_body: FloatArray, encoder_std_rad: float | FloatArray
) -> FloatArray:
    """Foot-position covariances ``J Σ_q J^T`` (4, 3, 3) m^2 from encoder noise.

    ``jacobians_body`` (4, 3, 3) are the leg Jacobians d p_foot_body / d q_leg (e.g. from
    ``stepstone.robot.kinematics.LegKinematics.foot_jacobians_body``), ``encoder_std_rad``
    the std of each joint angle (a scalar, or (3,) per joint of a leg).
    """
    jac = _array("jacobians_body", jacobians_body, (N_LEGS, 3, 3), SensorError)
    std = np.broadcast_to(np.asarray(encoder_std_rad, dtype=np.float64), (3,))
    if not (np.isfinite(std).all() and (std >= 0.0).all()):
        raise ConfigError(f"encoder_std_rad={encoder_std_rad!r}: finite values >= 0 are required")
    return encoder_covariance(jac, std)


def encoder_covariance(
    jacobians_body: FloatArray, encoder_std_rad: float | FloatArray
) -> FloatArray:
    """:func:`foot_covariance_from_encoders` without its checks (``encoder_std_rad``
    (3,) or a scalar, both already validated): ``J diag(std)² Jᵀ`` per leg."""
    scaled = jacobians_body * encoder_std_rad  # scales the columns: J diag(std)
    return np.asarray(scaled @ scaled.transpose(0, 2, 1), dtype=np.float64)
