"""The world: sensors against MuJoCo's own state, bad inputs, oracle opt-in."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import ConfigError, SensorError, SimulationError
from stepstone.robot import a1
from stepstone.sim.types import SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TerrainConfig, make_terrain


@pytest.fixture(scope="module")
def flat_world() -> World:
    return World(make_terrain(TerrainConfig(kind="flat", seed=0)))


def _pd(readings: SensorReadings) -> np.ndarray:
    return 80.0 * (a1.NOMINAL_JOINT_ANGLES_RAD - readings.q_joints) - 2.0 * readings.dq_joints


def _hold(world: World, seconds: float) -> SensorReadings:
    readings = world.reset()
    for _ in range(round(seconds / world.config.physics_dt_s)):
        readings = world.step(_pd(readings))
    return readings


def test_readings_are_the_real_sensors_only(flat_world: World) -> None:
    readings = flat_world.reset()
    assert readings.oracle is None
    assert readings.q_joints.shape == (12,) and readings.foot_contact.shape == (4,)
    np.testing.assert_allclose(readings.q_joints, a1.NOMINAL_JOINT_ANGLES_RAD)


def test_imu_matches_mujoco_state_when_standing(flat_world: World) -> None:
    readings = _hold(flat_world, 1.0)
    # MuJoCo evaluates sensors before integrating, so a reading describes the state at
    # the start of the last physics step (1 ms old): compare with that state.
    omega_before = flat_world.data.qvel[3:6].copy()
    readings = flat_world.step(_pd(readings))
    truth = flat_world.ground_truth()
    # Gyro = trunk angular velocity in the trunk frame (MuJoCo free-joint qvel[3:6]).
    np.testing.assert_allclose(readings.gyro_body, omega_before, atol=1e-12)
    # At rest the accelerometer reads the specific force: gravity's reaction, up in the body.
    g_body = truth.base.R_world_body.T @ np.array([0.0, 0.0, 9.81])
    np.testing.assert_allclose(readings.accel_body, g_body, atol=0.15)  # still settling
    assert readings.foot_contact.all() and truth.foot_contact.all()
    assert truth.base.p_world[2] == pytest.approx(a1.NOMINAL_STANDING_HEIGHT_M, abs=0.02)


def test_oracle_rides_along_only_when_asked() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))
    readings = world.step(np.zeros(12))
    assert readings.oracle is not None
    np.testing.assert_allclose(readings.oracle.q_joints, readings.q_joints)


def test_torques_are_clipped_to_the_motor_limit(flat_world: World) -> None:
    flat_world.reset()
    flat_world.step(np.full(12, 500.0))
    np.testing.assert_allclose(flat_world.data.actuator_force, a1.MOTOR_TORQUE_LIMIT_NM)


@pytest.mark.parametrize(
    ("torques", "match"),
    [(np.zeros(11), "shape"), (np.full(12, np.nan), "NaN")],
)
def test_bad_torques_raise(flat_world: World, torques: np.ndarray, match: str) -> None:
    with pytest.raises(SimulationError, match=match):
        flat_world.step(torques)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"physics_dt_s": 0.01}, "physics_dt_s"),
        ({"physics_dt_s": 0.0}, "physics_dt_s"),
        ({"contact_threshold_n": -1.0}, "contact_threshold_n"),
        ({"spawn_xy_m": (0.0,)}, "spawn_xy_m"),
    ],
)
def test_bad_world_config_names_the_parameter(kwargs: dict, name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        WorldConfig(**kwargs)


def test_nan_sensor_reading_is_rejected() -> None:
    with pytest.raises(SensorError, match="gyro_body"):
        SensorReadings(
            0.0,
            np.array([np.nan, 0, 0]),
            np.zeros(3),
            np.zeros(12),
            np.zeros(12),
            np.zeros(4, bool),
        )
