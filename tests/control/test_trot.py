"""The trot controller: both stance MPCs trot on flat ground; early touchdowns; bad input."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.control.trot import TrotController, TrotControllerConfig
from stepstone.errors import ConfigError
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.types import OutcomeKind
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TerrainConfig, make_terrain


def _yaw(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = quat_wxyz.T
    return np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


@pytest.mark.parametrize("mpc", ["gvmpc", "convex"])
def test_trots_at_half_a_metre_per_second(mpc: str) -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))
    ctrl = TrotController(TrotControllerConfig(mpc=mpc, command=VelocityCommand(vx_mps=0.5)))
    result = run_trial(world, ctrl, RunConfig(duration_s=5.0))
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome.reason
    assert result.log is not None
    log = result.log.arrays()
    late = log["t_s"] > 2.5
    v = log["base_v_world"][late]
    assert abs(v[:, 0].mean() - 0.5) < 0.05  # integral action removes the lag
    assert abs(v[:, 1].mean()) < 0.05
    yaw = _yaw(log["base_quat_wxyz"])
    assert abs(yaw[-1] - yaw[0]) < 0.05
    assert ctrl.mpc.fallback_count == 0
    # It really trots: feet alternate between touchdowns.
    assert len(result.outcome.footsteps) > 20


def test_turns_on_the_spot() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))
    ctrl = TrotController(TrotControllerConfig(command=VelocityCommand(yaw_rate_radps=0.5)))
    result = run_trial(world, ctrl, RunConfig(duration_s=4.0))
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome.reason
    assert result.log is not None
    log = result.log.arrays()
    yaw = _yaw(log["base_quat_wxyz"])
    assert yaw[-1] - yaw[0] == pytest.approx(0.5 * 4.0, abs=0.15)


def test_a_swing_foot_that_lands_late_in_its_swing_becomes_a_stance_foot() -> None:
    ctrl = TrotController()
    sched = ctrl.schedule
    # DS_a: FR and RL in contact, FL and RR swinging (phase = fraction of the swing).
    t_early = sched.config.qs_duration_s + 0.3 * sched.swing_duration_s
    t_late = sched.config.qs_duration_s + 0.8 * sched.swing_duration_s
    sensed = np.array([True, True, False, False])
    np.testing.assert_array_equal(ctrl._contact(t_early, sensed), [True, False, False, True])
    np.testing.assert_array_equal(ctrl._contact(t_late, sensed), [True, True, False, True])


def test_needs_the_trunk_state() -> None:
    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)))  # no oracle
    with pytest.raises(ConfigError, match="oracle"):
        run_trial(world, TrotController(), RunConfig(duration_s=0.1))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mpc": "pid"}, "mpc"),
        ({"mpc_period_s": 0.0}, "mpc_period_s"),
        ({"early_touchdown_phase": 2.0}, "early_touchdown_phase"),
        ({"velocity_integral_gain": -1.0}, "velocity_integral_gain"),
    ],
)
def test_bad_config_names_the_parameter(kwargs: dict, name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        TrotControllerConfig(**kwargs)
