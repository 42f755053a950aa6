"""The fault model: no fault gives today's readings bit for bit; the sensor faults
measured against the readings of a fault-free world; composition, clear errors, the
command-line names and the fault matrix.  Seeded; statistical tolerances are 5 standard
errors.  (The physics and camera faults: ``test_faults_physics.py``.)"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.overrides.dump import to_dict
from stepstone.overrides.values import from_dict
from stepstone.robot import a1
from stepstone.sim.depth_camera import DepthCameraConfig
from stepstone.sim.depth_noise import DepthNoiseConfig
from stepstone.sim.fault_model import ENCODER_FIELDS, IMU_FIELDS, faulted_sensor_noise
from stepstone.sim.faults import FAULT_MATRIX, FAULTS, FaultConfig, fault_help, parse_fault
from stepstone.sim.sensor_noise_config import SensorNoiseConfig
from stepstone.sim.types import SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import Terrain, TerrainConfig, make_terrain

QUIET = SensorNoiseConfig.noise_free()
#: A tiny ray-cast camera without noise: cheap, and every pixel's error is the fault's.
TINY_CAMERA = DepthCameraConfig(
    width=16, height=12, backend="raycast", noise=DepthNoiseConfig.noise_free()
)


@pytest.fixture(scope="module")
def random_course() -> Terrain:
    return make_terrain(TerrainConfig(kind="random", seed=4))


@pytest.fixture(scope="module")
def flat() -> Terrain:
    return make_terrain(TerrainConfig(kind="flat", seed=0))


def _hold_torques(world: World) -> np.ndarray:
    """Joint PD to the standing pose on the true state (the same physics whatever the
    sensors read)."""
    q, dq = world.data.qpos[7:19], world.data.qvel[6:18]
    return 80.0 * (a1.NOMINAL_JOINT_ANGLES_RAD - q) - 2.0 * dq


def _run(world: World, n: int, n_substeps: int = 2) -> list[SensorReadings]:
    out = [world.reset()]
    for _ in range(n):
        out.append(world.step(_hold_torques(world), n_substeps))
    return out


def _stack(readings: list[SensorReadings], name: str) -> np.ndarray:
    return np.array([getattr(r, name) for r in readings])


# --- no fault: today's world, bit for bit ------------------------------------------------
@pytest.mark.parametrize("faults", [FaultConfig(), FaultConfig(seed=7)])
def test_no_fault_is_bit_identical(random_course: Terrain, faults: FaultConfig) -> None:
    base = WorldConfig(sensor_noise=SensorNoiseConfig.a1(seed=3), camera=TINY_CAMERA)
    today = World(random_course, base)
    faulted = World(random_course, dataclasses.replace(base, faults=faults))
    assert faulted.terrain is random_course
    for name in ("body_mass", "body_inertia", "geom_friction", "geom_pos", "geom_size"):
        np.testing.assert_array_equal(getattr(faulted.model, name), getattr(today.model, name))
    a, b = _run(today, 150), _run(faulted, 150)
    for name in ("gyro_body", "accel_body", "q_joints", "dq_joints", "foot_contact"):
        np.testing.assert_array_equal(_stack(a, name), _stack(b, name))
    assert today.camera is not None and faulted.camera is not None
    np.testing.assert_array_equal(today.camera.capture().depth_m, faulted.camera.capture().depth_m)


def test_nominal_config_has_no_active_fault() -> None:
    assert FaultConfig().is_nominal and FaultConfig(seed=3).is_nominal
    # the push's shape is no fault without a push
    assert FaultConfig(push_duration_s=0.2, push_time_range_s=(0.0, 0.5)).is_nominal
    assert FaultConfig(push_impulse_ns=5.0, push_duration_s=0.2).active() == (
        "push_impulse_ns",
        "push_duration_s",
    )


# --- sensors ---------------------------------------------------------------------------------
def test_noise_scales_split_imu_and_encoders() -> None:
    base = SensorNoiseConfig.a1(seed=2)
    out = faulted_sensor_noise(base, FaultConfig(imu_noise_scale=3.0, encoder_noise_scale=0.5))
    assert out is not None and out.seed == 2
    for name in IMU_FIELDS:
        assert getattr(out, name) == pytest.approx(3.0 * getattr(base, name))
    for name in ENCODER_FIELDS:
        assert getattr(out, name) == pytest.approx(0.5 * getattr(base, name))
    assert out.joint_position_quantum_rad == base.joint_position_quantum_rad
    assert len(IMU_FIELDS) == 6 and len(ENCODER_FIELDS) == 2
    # no sensor model: the A1-class one, scaled; none needed: still none
    alone = faulted_sensor_noise(None, FaultConfig(imu_noise_scale=2.0))
    assert alone is not None
    assert (
        alone.gyro_noise_density_rps_sqrthz
        == 2.0 * SensorNoiseConfig.a1().gyro_noise_density_rps_sqrthz
    )
    assert faulted_sensor_noise(None, FaultConfig(gyro_bias_rps=0.1)) is None


def test_imu_noise_scale_multiplies_the_measured_error(flat: Terrain) -> None:
    noisy = dataclasses.replace(
        QUIET, gyro_noise_density_rps_sqrthz=1e-3, accel_noise_density_mps2_sqrthz=1e-2
    )
    truth = _run(World(flat, WorldConfig(sensor_noise=QUIET)), 50)
    err = {}
    for k in (1.0, 3.0):
        cfg = WorldConfig(sensor_noise=noisy, faults=FaultConfig(imu_noise_scale=k))
        got = _run(World(flat, cfg), 50)
        err[k] = _stack(got, "gyro_body") - _stack(truth, "gyro_body")
    assert np.abs(err[1.0]).max() > 1e-3  # the noise is there
    np.testing.assert_allclose(err[3.0], 3.0 * err[1.0], rtol=1e-6, atol=1e-12)


def test_imu_bias_is_added_per_axis(flat: Terrain) -> None:
    truth = _run(World(flat, WorldConfig(sensor_noise=QUIET)), 20)
    faults = FaultConfig(gyro_bias_rps=(0.01, -0.02, 0.03), accel_bias_mps2=0.2)
    got = _run(World(flat, WorldConfig(sensor_noise=QUIET, faults=faults)), 20)
    gyro_err = _stack(got, "gyro_body") - _stack(truth, "gyro_body")
    accel_err = _stack(got, "accel_body") - _stack(truth, "accel_body")
    np.testing.assert_allclose(gyro_err, np.tile([0.01, -0.02, 0.03], (21, 1)), atol=1e-12)
    np.testing.assert_allclose(accel_err, 0.2, atol=1e-12)
    assert faults.accel_bias_mps2 == (0.2, 0.2, 0.2)  # one number: every axis


def test_contact_flips_hit_the_configured_fraction(flat: Terrain) -> None:
    p, n = 0.05, 1000
    truth = _stack(_run(World(flat, WorldConfig(sensor_noise=QUIET)), n), "foot_contact")
    cfg = WorldConfig(sensor_noise=QUIET, faults=FaultConfig(contact_flip_fraction=p, seed=1))
    world = World(flat, cfg)
    got = _stack(_run(world, n), "foot_contact")
    flipped = float((got != truth).mean())
    assert abs(flipped - p) < 5.0 * math.sqrt(p * (1 - p) / truth.size)
    # seeded: the same flips again after a reset
    np.testing.assert_array_equal(_stack(_run(world, n), "foot_contact"), got)


def test_dead_switches_read_no_contact_from_their_time_on(flat: Terrain) -> None:
    # Standing on flat ground (2 ms per step): the true switches read contact throughout.
    truth = _stack(_run(World(flat, WorldConfig(sensor_noise=QUIET)), 100), "foot_contact")
    assert truth[20:].all()
    faults = FaultConfig(contact_dead_after_s=0.1)
    got = _stack(
        _run(World(flat, WorldConfig(sensor_noise=QUIET, faults=faults)), 100), "foot_contact"
    )
    np.testing.assert_array_equal(got[:50], truth[:50])  # t < 0.1 s: as they were
    assert not got[50:].any()  # t = 0.1 s on: every switch dead
    with pytest.raises(ConfigError, match="contact_dead_after_s"):
        FaultConfig(contact_dead_after_s=-1.0)
    assert parse_fault("contact_dead=2.5").contact_dead_after_s == 2.5


def test_contact_delay_shifts_the_switches(flat: Terrain) -> None:
    # Dropped from 5 cm: every foot lands some steps after reset.
    def drop(faults: FaultConfig | None) -> np.ndarray:
        world = World(flat, WorldConfig(sensor_noise=QUIET, faults=faults))
        world.reset()
        world.data.qpos[2] += 0.05
        mujoco.mj_forward(world.model, world.data)
        out = [world.step(_hold_torques(world)).foot_contact for _ in range(300)]
        return np.array(out)

    now, late = drop(None), drop(FaultConfig(contact_delay_ms=10.0))
    assert not now[0].any() and now[-1].all()  # a landing happens in the window
    np.testing.assert_array_equal(late[10:], now[:-10])  # 10 ms = 10 physics steps late
    assert not late[:10].any()


# --- composition, configuration, names -------------------------------------------------
def test_faults_compose_in_one_world(random_course: Terrain) -> None:
    faults = parse_fault(
        ["mass=0.1", "friction=0.6,stone_height=0.01", "gyro_bias=0.02", "contact_flip=0.5"],
        seed=4,
    )
    world = World(random_course, WorldConfig(sensor_noise=QUIET, faults=faults))
    trunk = world.model.body("trunk").id
    assert world.model.body_mass[trunk] == pytest.approx(
        1.1 * World(random_course).model.body_mass[trunk]
    )
    stone = random_course.stones[0].name
    assert world.model.geom_friction[world.model.geom(stone).id, 0] == 0.6
    assert world.terrain != random_course
    readings = _run(world, 100)
    truth = _run(
        World(
            world.terrain,
            WorldConfig(
                sensor_noise=QUIET, faults=FaultConfig(trunk_mass_error=0.1, stone_friction=0.6)
            ),
        ),
        100,
    )
    np.testing.assert_allclose(
        _stack(readings, "gyro_body") - _stack(truth, "gyro_body"), 0.02, atol=1e-12
    )
    assert (_stack(readings, "foot_contact") != _stack(truth, "foot_contact")).any()


def test_merge_and_conflicts() -> None:
    a = FaultConfig(push_impulse_ns=5.0)
    both = a.merged(FaultConfig(stone_friction=0.5, seed=3))
    assert both.push_impulse_ns == 5.0 and both.stone_friction == 0.5 and both.seed == 3
    assert a.merged(FaultConfig(push_impulse_ns=5.0)) == a
    with pytest.raises(ConfigError, match="conflict: push_impulse_ns"):
        a.merged(FaultConfig(push_impulse_ns=6.0))
    assert parse_fault("friction=0.5", base=a) == dataclasses.replace(a, stone_friction=0.5)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"imu_noise_scale": -1.0}, "imu_noise_scale=-1.0 is out of range"),
        ({"contact_flip_fraction": math.nan}, "contact_flip_fraction"),
        ({"push_impulse_ns": "5"}, "push_impulse_ns='5' is not allowed"),
        ({"gyro_bias_rps": (0.1, 0.2)}, "gyro_bias_rps"),
        ({"accel_bias_mps2": 20.0}, r"accel_bias_mps2\[0\]=20.0 is out of range"),
        ({"push_time_range_s": (3.0, 1.0)}, "earliest <= latest"),
        ({"stone_friction": 0.0}, "stone_friction=0.0 is out of range"),
        ({"stone_height_offset_m": 0.5}, "stone_height_offset_m"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
    ],
)
def test_bad_fault_config_is_a_clear_config_error(fields: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        FaultConfig(**fields)  # type: ignore[arg-type]


def test_sum_out_of_the_sensor_range_is_a_config_error(flat: Terrain) -> None:
    base = dataclasses.replace(QUIET, contact_delay_ms=80.0)
    with pytest.raises(ConfigError, match="sensor faults on this sensor model: contact_delay_ms"):
        World(flat, WorldConfig(sensor_noise=base, faults=FaultConfig(contact_delay_ms=30.0)))


def test_world_config_with_faults_round_trips_through_a_dict() -> None:
    config = WorldConfig(faults=parse_fault("push=5,gyro_bias=0.01,friction=0.6", seed=9))
    again = from_dict(WorldConfig, to_dict(config))
    assert again == config and again.faults is not None and again.faults.seed == 9


def test_parse_fault_names_values_and_errors() -> None:
    config = parse_fault("imu_noise=3,push=20")
    assert config.imu_noise_scale == 3.0 and config.push_impulse_ns == 20.0
    assert config.active() == ("imu_noise_scale", "push_impulse_ns")
    with pytest.raises(ConfigError, match="unknown name 'nope'; valid names: imu_noise") as err:
        parse_fault("nope=1")
    assert all(name in str(err.value) for name in FAULTS)
    with pytest.raises(ConfigError, match=r"must be a number in \[0, 100\] N s"):
        parse_fault("push=abc")
    with pytest.raises(ConfigError, match=r"friction .* \[0.05, 2\] coefficient"):
        parse_fault("friction=3")
    with pytest.raises(ConfigError, match="expected NAME=VALUE"):
        parse_fault("push")
    with pytest.raises(ConfigError, match="given twice"):
        parse_fault(["push=1", "push=2"])
    assert len(fault_help().splitlines()) == len(FAULTS)


def test_fault_matrix_is_each_fault_at_two_severities() -> None:
    names = {case.name for case in FAULT_MATRIX}
    assert names <= set(FAULTS)
    for name in names:
        levels = {c.severity for c in FAULT_MATRIX if c.name == name}
        assert levels == {"moderate", "severe"}, name
    for case in FAULT_MATRIX:
        config = case.config(seed=1)
        assert len(config.active()) == 1 and config.seed == 1  # each fault alone
        assert case.description and "\n" not in case.description
    specs = {c.spec for c in FAULT_MATRIX}
    assert {"push=5", "push=10", "mass=-0.2", "friction=0.4", "depth_latency=100"} <= specs


def test_a_trial_runs_under_every_fault_at_once(random_course: Terrain) -> None:
    from stepstone.control.standing import StandingController
    from stepstone.sim.loop import RunConfig, run_trial
    from stepstone.sim.types import OutcomeKind

    every = [c.spec for c in FAULT_MATRIX if c.severity == "moderate" and c.name != "mass"]
    faults = parse_fault([*every, "mass=-0.2"], seed=2)
    assert faults.push_impulse_ns == 5.0 and faults.trunk_mass_error == -0.2
    camera = dataclasses.replace(TINY_CAMERA, rate_hz=10.0)
    config = WorldConfig(sensor_noise=SensorNoiseConfig.a1(), camera=camera, faults=faults)
    faults = dataclasses.replace(faults, push_time_range_s=(0.2, 0.3))
    world = World(random_course, dataclasses.replace(config, faults=faults))
    result = run_trial(world, StandingController(), RunConfig(duration_s=0.6))
    assert result.outcome.kind is not OutcomeKind.SIM_DIVERGED, result.outcome.reason
    log = result.log.arrays() if result.log else {}
    assert all(np.isfinite(v).all() for v in log.values() if v.dtype.kind == "f")
