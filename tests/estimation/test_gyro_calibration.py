"""Standstill gyro calibration against closed-form cases: a trunk turning at a known rate
over fixed feet (what a standing controller does with a biased gyro), and its checks."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import StepstoneError
from stepstone.estimation.gyro_calibration import (
    MIN_BIAS_STD_RPS,
    WINDOW,
    GyroCalibration,
    rotation_between,
)
from stepstone.geometry import so3

FEET_WORLD = np.array([[0.18, -0.13, 0.02], [0.18, 0.13, 0.02], [-0.18, -0.13, 0.02],
                       [-0.18, 0.13, 0.02]])  # fmt: skip
TRUNK_P = np.array([0.01, 0.0, 0.30])


def _stand(bias: np.ndarray, true_rate: np.ndarray, seconds: float, seed: int) -> GyroCalibration:
    """A trunk turning at ``true_rate`` (body frame) over fixed feet, sampled at 500 Hz:
    the gyro reads the rate plus ``bias`` plus white noise, the legs the feet (plus 0.1 mm
    noise) in the trunk frame."""
    rng = np.random.default_rng(seed)
    cal = GyroCalibration()
    for t in np.arange(0.0, seconds, 0.002):
        R = so3.exp(true_rate * t)  # R_world_body
        feet_body = (FEET_WORLD - TRUNK_P) @ R  # rows: Rᵀ (feet − p)
        gyro = true_rate + bias + rng.normal(0.0, 0.02, 3)
        cal.add(float(t), gyro, feet_body + rng.normal(0.0, 1e-4, (4, 3)))
    return cal


def test_rotation_between_recovers_a_rotation() -> None:
    Q = so3.exp(np.array([0.1, -0.2, 0.3]))
    found, residual = rotation_between(FEET_WORLD, FEET_WORLD @ Q.T + 0.5)
    np.testing.assert_allclose(found, Q, atol=1e-12)
    assert residual < 1e-12


@pytest.mark.parametrize("seed", range(3))
def test_the_bias_is_the_reading_less_the_rate_the_feet_show(seed: int) -> None:
    bias = np.array([0.01, -0.02, 0.015])
    # A standing controller holding the estimated attitude turns the trunk at -bias: the
    # readings average to about zero, and only the feet tell the bias.
    cal = _stand(bias, -bias, 1.0, seed)
    assert np.abs(cal.mean_reading()).max() < 0.003
    std = cal.bias_std()
    np.testing.assert_allclose(cal.bias(), bias, atol=4 * std)
    # The readings' spread over √n (0.02 / √500) and the feet's 0.1 mm fit: 1e-3 rad/s.
    assert MIN_BIAS_STD_RPS <= std < 1.5e-3
    still = _stand(bias, np.zeros(3), 1.0, seed)
    np.testing.assert_allclose(still.bias(), bias, atol=4 * still.bias_std())


def test_too_few_or_bad_samples_are_refused() -> None:
    cal = GyroCalibration()
    with pytest.raises(StepstoneError, match="no standstill sample"):
        cal.feet_body()
    for i in range(2 * WINDOW - 1):
        cal.add(0.002 * i, np.zeros(3), FEET_WORLD - TRUNK_P)
    with pytest.raises(StepstoneError, match="at least"):
        cal.bias()
    with pytest.raises(StepstoneError, match="NaN"):
        cal.add(1.0, np.array([0.0, np.nan, 0.0]), FEET_WORLD)
    with pytest.raises(StepstoneError, match=r"\(4, 3\) feet"):
        cal.add(1.0, np.zeros(3), FEET_WORLD[:3])
