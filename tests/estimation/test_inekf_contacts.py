"""Contact bookkeeping, covariance health and the static robot."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import SensorError
from stepstone.estimation import BaseEstimate, ImuSample, InEKFConfig, InvariantEKF, LegMeasurement
from tests.estimation.inekf_sim import FEET_BODY, G_WORLD

P0_WORLD = np.array([0.0, 0.0, 0.28])
R0 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # yawed 90 degrees


def _filter(cfg: InEKFConfig | None = None) -> InvariantEKF:
    cfg = InEKFConfig() if cfg is None else cfg
    return InvariantEKF(cfg, BaseEstimate(R0, np.zeros(3), P0_WORLD, cfg.initial_covariance()))


def _stand_imu(dt: float = 2e-3) -> ImuSample:
    return ImuSample(np.zeros(3), R0.T @ -G_WORLD, dt)


def _legs(*contact: int) -> LegMeasurement:
    return LegMeasurement(np.array(contact, dtype=bool), FEET_BODY)


def _foot_block(slot: int) -> slice:
    """Rows of the ``slot``-th foot in the state (after R, v, p)."""
    return slice(9 + 3 * slot, 12 + 3 * slot)


@pytest.mark.parametrize("estimate_bias", [True, False])
def test_feet_are_added_with_the_right_mean_and_covariance(estimate_bias: bool) -> None:
    cfg = InEKFConfig(estimate_bias=estimate_bias)
    ekf = _filter(cfg)
    nb = 6 if estimate_bias else 0
    ekf.propagate(_stand_imu())
    before = ekf.full_covariance
    assert before.shape == (9 + nb, 9 + nb)
    ekf.correct(_legs(0, 0, 0, 1))  # RL touches down first
    ekf.correct(_legs(1, 0, 0, 1))  # then FR: inserted before RL in state order
    assert ekf.feet_in_state == (0, 3)
    after = ekf.full_covariance
    assert after.shape == (15 + nb, 15 + nb)
    # New feet start at p + R s (no update happened: RL's update moved nothing, see below).
    e = ekf.estimate()
    expected = e.p_world + FEET_BODY[[0, 3]] @ e.R_world_body.T
    np.testing.assert_allclose(ekf.foot_positions_world, expected, atol=1e-12)
    # With a perfect reading the RL update has zero innovation but shrinks P; so compare the
    # FR block against the covariance *after* that update: xi_d = xi_p + R n, n ~ N(0, s^2 I).
    pos = slice(6, 9)
    fr, rl = _foot_block(0), _foot_block(1)
    kin = cfg.kinematic_noise_std_m**2
    np.testing.assert_allclose(after[fr, fr], after[pos, pos] + kin * np.eye(3), atol=1e-15)
    np.testing.assert_allclose(after[fr, rl], after[pos, rl], atol=1e-15)
    others = np.r_[0:9, 15 : 15 + nb]
    np.testing.assert_allclose(after[fr][:, others], after[pos][:, others], atol=1e-15)
    # The first foot alone (no update possible) is exactly the augmented prior.
    solo = _filter(cfg)
    solo.propagate(_stand_imu())
    solo.correct(_legs(0, 0, 0, 1))
    aug = solo.full_covariance
    idx = np.r_[0:9, 12 : 12 + nb]
    np.testing.assert_array_equal(aug[np.ix_(idx, idx)], before)
    np.testing.assert_allclose(aug[9:12, 9:12], before[6:9, 6:9] + kin * np.eye(3), atol=1e-15)


def test_feet_are_marginalised_when_contact_ends() -> None:
    ekf = _filter()
    ekf.correct(_legs(1, 1, 1, 1))
    for _ in range(5):
        ekf.propagate(_stand_imu())
        ekf.correct(_legs(1, 1, 1, 1))
    ekf.propagate(_stand_imu())
    before = ekf.full_covariance
    assert before.shape == (27, 27)
    ekf.correct(_legs(0, 0, 0, 0))  # all lift off: pure marginalisation, no update
    assert ekf.feet_in_state == ()
    keep = np.r_[0:9, 21:27]
    np.testing.assert_array_equal(ekf.full_covariance, before[np.ix_(keep, keep)])
    ekf.correct(_legs(0, 1, 1, 0))
    assert ekf.feet_in_state == (1, 2)
    assert ekf.full_covariance.shape == (21, 21)
    ekf.correct(_legs(1, 0, 1, 0))  # FL leaves, RR stays (updated), FR arrives
    assert ekf.feet_in_state == (0, 2)
    assert ekf.foot_positions_world.shape == (2, 3)


def test_correction_reduces_the_covariance() -> None:
    ekf = _filter()
    ekf.correct(_legs(1, 1, 1, 1))
    for _ in range(20):
        ekf.propagate(_stand_imu())
    before = ekf.full_covariance
    ekf.correct(_legs(1, 1, 1, 1))
    after = ekf.full_covariance
    # Loewner order: P_before - P_after is positive semi-definite, and strictly smaller trace.
    assert np.linalg.eigvalsh(before - after).min() > -1e-15
    assert np.trace(after[:9, :9]) < np.trace(before[:9, :9]) - 1e-6
    # The foot-relative position d_FR - p is what the legs measure: after the update its
    # variance is below the kinematic noise variance alone.
    sel = np.zeros((3, before.shape[0]))
    sel[:, 9:12], sel[:, 6:9] = np.eye(3), -np.eye(3)
    var_after = np.diag(sel @ after @ sel.T)
    assert (var_after < InEKFConfig().kinematic_noise_std_m ** 2).all()
    assert (var_after < np.diag(sel @ before @ sel.T)).all()


def test_given_isotropic_foot_covariance_equals_the_configured_one() -> None:
    cfg = InEKFConfig()
    a, b = _filter(cfg), _filter(cfg)
    cov = np.tile(np.eye(3) * cfg.kinematic_noise_std_m**2, (4, 1, 1))
    rng = np.random.default_rng(3)
    for k in range(30):
        contact = np.array([k % 7 != 0, True, k % 5 != 0, True])
        s = FEET_BODY + rng.normal(0.0, 0.005, size=(4, 3))
        for ekf, c in ((a, None), (b, cov)):
            ekf.propagate(_stand_imu())
            ekf.correct(LegMeasurement(contact, s, c))
    np.testing.assert_allclose(a.full_covariance, b.full_covariance, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(a.estimate().p_world, b.estimate().p_world, atol=1e-12)


def test_covariance_stays_symmetric_positive_definite_with_switching_contacts() -> None:
    cfg = InEKFConfig()
    ekf = _filter(cfg)
    rng = np.random.default_rng(11)
    dt = 2e-3
    contact = np.ones(4, dtype=bool)
    sizes = set()
    for _ in range(5000):  # 10 s at 500 Hz
        gyro = rng.normal(0.0, cfg.gyro_noise_density / np.sqrt(dt), 3)
        accel = R0.T @ -G_WORLD + rng.normal(0.0, cfg.accel_noise_density / np.sqrt(dt), 3)
        ekf.propagate(ImuSample(gyro, accel, dt))
        flip = rng.random(4) < 0.03
        contact = np.where(flip, ~contact, contact)
        s = FEET_BODY + rng.normal(0.0, cfg.kinematic_noise_std_m, (4, 3))
        ekf.correct(LegMeasurement(contact, s))
        p = ekf.full_covariance
        k = len(ekf.feet_in_state)
        assert ekf.feet_in_state == tuple(np.flatnonzero(contact))
        assert p.shape == (15 + 3 * k, 15 + 3 * k)
        sizes.add(k)
        np.testing.assert_array_equal(p, p.T)
        assert np.linalg.eigvalsh(p).min() > 0.0
    assert sizes == {0, 1, 2, 3, 4}
    assert np.isfinite(ekf.estimate().p_world).all()


@pytest.mark.parametrize("seed", range(3))
def test_static_robot_with_noisy_imu_stays_within_a_few_mm(seed: int) -> None:
    """10 s at 1 kHz, MEMS-grade IMU and 3 mm kinematics; the filter uses the same model.

    The prior is confident (the robot starts still at a known pose). Position and yaw are
    unobservable, so the drift is bounded only by how little noise leaks into them.
    """
    cfg = InEKFConfig(
        gyro_noise_density=1e-3,
        accel_noise_density=1e-2,
        foot_slip_noise_density=1e-3,
        kinematic_noise_std_m=3e-3,
        initial_rotation_std_rad=0.01,
        initial_velocity_std_mps=0.01,
        initial_position_std_m=1e-3,
    )
    ekf = _filter(cfg)
    rng = np.random.default_rng(seed)
    dt = 1e-3
    gyro = rng.normal(0.0, cfg.gyro_noise_density / np.sqrt(dt), (10_000, 3))
    accel = R0.T @ -G_WORLD + rng.normal(0.0, cfg.accel_noise_density / np.sqrt(dt), (10_000, 3))
    kin = FEET_BODY + rng.normal(0.0, cfg.kinematic_noise_std_m, (10_000, 4, 3))
    contact = np.ones(4, dtype=bool)
    worst = 0.0
    for k in range(10_000):
        ekf.propagate(ImuSample(gyro[k], accel[k], dt))
        ekf.correct(LegMeasurement(contact, kin[k]))
        worst = max(worst, float(np.linalg.norm(ekf.estimate().p_world - P0_WORLD)))
    assert worst < 5e-3, worst  # observed 2-3 mm
    e = ekf.estimate()
    assert np.linalg.norm(e.v_world) < 3.0 * np.sqrt(np.trace(e.covariance[3:6, 3:6]))
    # Without the leg corrections the same IMU noise drifts by decimetres (the test can fail).
    blind = _filter(cfg)
    for k in range(10_000):
        blind.propagate(ImuSample(gyro[k], accel[k], dt))
    assert np.linalg.norm(blind.estimate().p_world - P0_WORLD) > 0.05


def test_add_foot_noise_grows_only_the_feet_in_the_state() -> None:
    ekf = _filter()
    ekf.propagate(_stand_imu())
    ekf.correct(_legs(1, 0, 0, 1))  # FR and RL in the state
    before = ekf.full_covariance
    ekf.add_foot_noise(np.array([1e-6, 5e-6, 7e-6, 0.0]))  # FL is not in the state
    after = ekf.full_covariance
    expected = before.copy()
    expected[_foot_block(0), _foot_block(0)] += 1e-6 * np.eye(3)
    np.testing.assert_allclose(after, expected, rtol=0.0, atol=1e-18)
    with pytest.raises(SensorError, match="var_m2"):
        ekf.add_foot_noise(np.array([1e-6, 0.0, 0.0]))
    with pytest.raises(SensorError, match="var_m2"):
        ekf.add_foot_noise(np.array([-1e-6, 0.0, 0.0, 0.0]))
