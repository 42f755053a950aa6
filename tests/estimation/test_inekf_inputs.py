"""Bad configuration and malformed sensor readings raise the right error with a clear message."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from stepstone.errors import ConfigError, SensorError, StepstoneError
from stepstone.estimation import (
    BaseEstimate,
    ImuSample,
    InEKFConfig,
    InvariantEKF,
    LegMeasurement,
    foot_covariance_from_encoders,
)
from tests.estimation.inekf_sim import FEET_BODY


def _initial(**changes: Any) -> BaseEstimate:
    fields: dict[str, Any] = {
        "R_world_body": np.eye(3),
        "v_world": np.zeros(3),
        "p_world": np.array([0.0, 0.0, 0.28]),
        "covariance": InEKFConfig().initial_covariance(),
    }
    fields.update(changes)
    return BaseEstimate(**fields)


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("gyro_noise_density", -0.1, "allowed"),
        ("accel_noise_density", float("nan"), "finite"),
        ("foot_slip_noise_density", float("inf"), "finite"),
        ("gyro_bias_random_walk", "small", "real number"),
        ("initial_accel_bias_std", True, "real number"),
        ("kinematic_noise_std_m", 0.0, "allowed (0"),
        ("gravity_mps2", -9.81, "allowed (0"),
        ("estimate_bias", "yes", "True or False"),
    ],
)
def test_bad_config_raises_config_error_naming_the_field(
    field: str, value: object, expected: str
) -> None:
    with pytest.raises(ConfigError) as info:
        InEKFConfig(**{field: value})  # type: ignore[arg-type]
    assert field in str(info.value)
    assert expected in str(info.value)
    assert isinstance(info.value, StepstoneError)


def test_zero_process_noise_is_allowed_and_defaults_are_valid() -> None:
    cfg = InEKFConfig(gyro_noise_density=0.0, accel_noise_density=0.0, foot_slip_noise_density=0)
    assert cfg.gyro_noise_density == 0.0
    cov = InEKFConfig().initial_covariance()
    assert cov.shape == (9, 9)
    np.testing.assert_allclose(np.diag(cov)[[0, 3, 6]], [0.05**2, 0.1**2, 0.01**2])


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"gyro_body": [0.0, np.nan, 0.0]}, "gyro_body contains NaN"),
        ({"accel_body": [0.0, 0.0, np.inf]}, "accel_body contains NaN or inf"),
        ({"gyro_body": [0.0, 0.0]}, "gyro_body has shape (2,)"),
        ({"accel_body": "abc"}, "accel_body must be a real array"),
        ({"dt_s": 0.0}, "dt_s=0.0 is out of range"),
        ({"dt_s": -0.001}, "out of range"),
        ({"dt_s": float("nan")}, "out of range"),
        ({"dt_s": 2.0}, "allowed (0, 1.0]"),
        ({"dt_s": None}, "dt_s=None is not a number"),
    ],
)
def test_bad_imu_sample_raises_sensor_error(kwargs: dict[str, Any], expected: str) -> None:
    fields: dict[str, Any] = {"gyro_body": np.zeros(3), "accel_body": [0, 0, 9.81], "dt_s": 1e-3}
    fields.update(kwargs)
    with pytest.raises(SensorError) as info:
        ImuSample(**fields)
    assert expected in str(info.value)


def test_imu_sample_stores_read_only_float_copies() -> None:
    gyro = np.zeros(3)
    imu = ImuSample(gyro, [0, 0, 9.81], 1e-3)  # type: ignore[arg-type]
    gyro[0] = 1.0
    assert imu.gyro_body[0] == 0.0
    assert imu.accel_body.dtype == np.float64
    with pytest.raises(ValueError):
        imu.accel_body[0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"contact": [True, False, True]}, "contact has shape (3,)"),
        ({"contact": [1, 0, 2, 0]}, "booleans (or 0/1) only"),
        ({"p_foot_body": np.full((4, 3), np.nan)}, "p_foot_body contains NaN"),
        ({"p_foot_body": np.zeros((4, 2))}, "p_foot_body has shape (4, 2)"),
        ({"cov_foot_body": np.zeros((4, 3))}, "cov_foot_body has shape (4, 3)"),
        ({"cov_foot_body": np.tile(np.triu(np.ones((3, 3))), (4, 1, 1))}, "not symmetric"),
        ({"cov_foot_body": np.tile(-np.eye(3), (4, 1, 1))}, "negative eigenvalue"),
    ],
)
def test_bad_leg_measurement_raises_sensor_error(kwargs: dict[str, Any], expected: str) -> None:
    fields: dict[str, Any] = {"contact": np.ones(4, dtype=bool), "p_foot_body": FEET_BODY}
    fields.update(kwargs)
    with pytest.raises(SensorError) as info:
        LegMeasurement(**fields)
    assert expected in str(info.value)


def test_leg_measurement_accepts_zero_one_contacts() -> None:
    legs = LegMeasurement(np.array([1, 0, 0, 1]), FEET_BODY)
    assert legs.contact.dtype == np.bool_
    assert legs.contact.tolist() == [True, False, False, True]


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"R_world_body": np.eye(3) * 2.0}, "not a rotation"),
        ({"R_world_body": np.diag([1.0, 1.0, -1.0])}, "not a rotation"),
        ({"covariance": np.triu(np.ones((9, 9)))}, "not symmetric"),
        ({"covariance": -np.eye(9)}, "negative eigenvalue"),
    ],
)
def test_bad_initial_estimate_raises_config_error(kwargs: dict[str, Any], expected: str) -> None:
    with pytest.raises(ConfigError) as info:
        InvariantEKF(InEKFConfig(), _initial(**kwargs))
    assert expected in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"p_world": [0.0, np.nan, 0.0]}, "p_world contains NaN"),
        ({"covariance": np.eye(6)}, "covariance has shape (6, 6)"),
        ({"t_s": float("inf")}, "t_s=inf is not allowed"),
    ],
)
def test_malformed_base_estimate_raises_config_error(kwargs: dict[str, Any], expected: str) -> None:
    with pytest.raises(ConfigError) as info:
        _initial(**kwargs)
    assert expected in str(info.value)


def test_filter_rejects_wrong_argument_types() -> None:
    with pytest.raises(ConfigError, match="InEKFConfig"):
        InvariantEKF({"gyro_noise_density": 0.01}, _initial())  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="BaseEstimate"):
        InvariantEKF(InEKFConfig(), np.eye(5))  # type: ignore[arg-type]


def test_encoder_covariance_is_j_sigma_jt() -> None:
    rng = np.random.default_rng(0)
    jac = rng.normal(size=(4, 3, 3))
    std = np.array([0.01, 0.02, 0.03])
    cov = foot_covariance_from_encoders(jac, std)
    for leg in range(4):
        np.testing.assert_allclose(cov[leg], jac[leg] @ np.diag(std**2) @ jac[leg].T)
    LegMeasurement(np.ones(4, dtype=bool), FEET_BODY, cov)  # a valid covariance
    with pytest.raises(ConfigError, match="encoder_std_rad"):
        foot_covariance_from_encoders(jac, -0.01)
    with pytest.raises(SensorError, match="jacobians_body"):
        foot_covariance_from_encoders(np.zeros((4, 3)), 0.01)


def test_singular_innovation_covariance_raises_sensor_error() -> None:
    """Zero prior, zero process noise and a zero kinematic covariance leave S singular."""
    cfg = InEKFConfig(
        gyro_noise_density=0.0,
        accel_noise_density=0.0,
        foot_slip_noise_density=0.0,
        estimate_bias=False,
    )
    ekf = InvariantEKF(cfg, _initial(covariance=np.zeros((9, 9))))
    legs = LegMeasurement(np.ones(4, dtype=bool), FEET_BODY, np.zeros((4, 3, 3)))
    ekf.correct(legs)  # adds the feet
    with pytest.raises(SensorError, match="not positive definite"):
        ekf.correct(legs)


def test_filter_methods_reject_raw_arrays() -> None:
    ekf = InvariantEKF(InEKFConfig(), _initial())
    with pytest.raises(SensorError, match="needs an ImuSample"):
        ekf.propagate(np.zeros(7))  # type: ignore[arg-type]
    with pytest.raises(SensorError, match="needs a LegMeasurement"):
        ekf.correct(np.ones(4, dtype=bool))  # type: ignore[arg-type]


def test_a_diverged_state_raises_sensor_error_not_a_nan_estimate() -> None:
    """The estimate is built from the filter's own numbers without re-checking them, so a
    state that overflowed must still be caught (here: 1.7e308 m/s² twice overflows v)."""
    ekf = InvariantEKF(InEKFConfig(estimate_bias=False), _initial())
    huge = ImuSample(np.zeros(3), np.array([1.7e308, 0.0, 0.0]), 1.0)
    with np.errstate(over="ignore", invalid="ignore"):  # the overflow is the point
        ekf.propagate(huge)
        ekf.propagate(huge)
    with pytest.raises(SensorError, match="no longer finite"):
        ekf.estimate()


def test_estimate_is_a_read_only_snapshot() -> None:
    """Later steps (which change the filter's arrays in place) leave an estimate as it was."""
    ekf = InvariantEKF(InEKFConfig(), _initial())
    est = ekf.estimate()
    before = (est.R_world_body.copy(), est.p_world.copy(), est.covariance.copy())
    for arr in (est.R_world_body, est.v_world, est.p_world, est.covariance, est.bias_gyro):
        assert not arr.flags.writeable
    ekf.propagate(ImuSample(np.array([0.1, 0.2, 0.3]), np.array([1.0, 0.0, 9.81]), 0.01))
    ekf.correct(LegMeasurement(np.ones(4, dtype=bool), FEET_BODY))
    assert not np.array_equal(ekf.estimate().p_world, before[1])
    np.testing.assert_array_equal(est.R_world_body, before[0])
    np.testing.assert_array_equal(est.p_world, before[1])
    np.testing.assert_array_equal(est.covariance, before[2])
