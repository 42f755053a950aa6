"""The trial log's table (growth, fields, dtypes) and the cheap sensor checks (still
fail loudly on NaN / inf, name the field, accept large finite values)."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import SensorError, SimulationError
from stepstone.sim.log import LOG_FIELDS, TrialLog
from stepstone.sim.types import SensorReadings
from stepstone.sim.world import World, WorldConfig, _all_finite
from stepstone.terrain import TerrainConfig, make_terrain


def _readings(**override: np.ndarray) -> SensorReadings:
    kw = {
        "gyro_body": np.zeros(3),
        "accel_body": np.array([0.0, 0.0, 9.81]),
        "q_joints": np.zeros(12),
        "dq_joints": np.zeros(12),
    }
    kw.update(override)
    return SensorReadings(
        0.0, kw["gyro_body"], kw["accel_body"], kw["q_joints"], kw["dq_joints"], np.zeros(4, bool)
    )


@pytest.mark.parametrize("field", ["gyro_body", "accel_body", "q_joints", "dq_joints"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_reading_names_its_field(field: str, bad: float) -> None:
    value = np.zeros(3 if field in ("gyro_body", "accel_body") else 12)
    value[1] = bad
    with pytest.raises(SensorError, match=field):
        _readings(**{field: value})


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_large_finite_readings_are_accepted() -> None:
    # The one-sum fast check overflows here; the exact check must clear it.
    r = _readings(q_joints=np.full(12, 1e308), dq_joints=np.full(12, -1e308))
    assert r.q_joints[0] == 1e308


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_the_worlds_finite_check_is_exact() -> None:
    assert _all_finite(np.zeros(12)) and _all_finite(np.full(12, 1e308))  # sum overflows
    for bad in (np.nan, np.inf, -np.inf):
        a = np.zeros(12)
        a[5] = bad
        assert not _all_finite(a)


def test_non_finite_torques_still_raise() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)))
    tau = np.zeros(12)
    tau[3] = np.inf
    with pytest.raises(SimulationError, match="NaN or inf"):
        world.step(tau)


def test_log_grows_past_its_capacity_and_keeps_fields_and_dtypes() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))
    log = TrialLog(capacity=3)
    rows = []
    readings = world.reset()
    for k in range(10):
        torques = np.full(12, 0.1 * k)
        readings = world.step(torques)
        assert readings.oracle is not None
        log.append(readings, readings.oracle, torques)
        rows.append((readings, readings.oracle, torques))
    arrays = log.arrays()
    assert len(log) == 10 and set(arrays) == set(LOG_FIELDS)
    assert arrays["foot_contact_sensor"].dtype == bool and arrays["torques"].dtype == np.float64
    for k, (rd, truth, torques) in enumerate(rows):
        assert arrays["t_s"][k] == truth.t_s
        np.testing.assert_array_equal(arrays["base_quat_wxyz"][k], truth.base.quat_wxyz)
        np.testing.assert_array_equal(arrays["dq_joints"][k], rd.dq_joints)
        np.testing.assert_array_equal(arrays["torques"][k], torques)
        np.testing.assert_array_equal(arrays["foot_contact_truth"][k], truth.foot_contact)
        np.testing.assert_array_equal(arrays["p_feet_world"][k], truth.p_feet_world)
    assert TrialLog().arrays()["t_s"].shape == (0,)
