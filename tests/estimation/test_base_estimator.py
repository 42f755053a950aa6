"""The estimator on MuJoCo's own sensors: standing still and trotting."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.control.standing import StandingController
from stepstone.errors import ConfigError, SimulationError
from stepstone.estimation.base_estimator import BaseEstimatorConfig, BaseStateEstimator
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import Controller, RunConfig, run_trial
from stepstone.sim.types import FloatArray, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.trot import TrotController, TrotControllerConfig
from stepstone.terrain import TerrainConfig, make_terrain


class _Beside:
    """Runs a controller on ground truth and the estimator beside it."""

    def __init__(self, inner: Controller, config: BaseEstimatorConfig | None = None) -> None:
        self.inner = inner
        self.estimator = BaseStateEstimator(config)
        self.errors: list[FloatArray] = []

    def reset(self, readings: SensorReadings) -> None:
        assert readings.oracle is not None
        self.estimator.reset(readings.oracle.base, readings.t_s)
        self.inner.reset(readings)

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        est = self.estimator.update(readings)
        assert readings.oracle is not None
        self.errors.append(est.p_world - readings.oracle.base.p_world)
        return self.inner.step(t_s, readings)


def _world() -> World:
    return World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))


def test_standing_robot_estimate_stays_put() -> None:
    ctrl = _Beside(StandingController())
    run_trial(_world(), ctrl, RunConfig(duration_s=3.0, record=False))
    assert np.abs(np.array(ctrl.errors)).max() < 0.01


@pytest.mark.parametrize("rolling_feet", [True, False])
def test_trot_drift_with_and_without_the_rolling_foot_correction(rolling_feet: bool) -> None:
    # The sphere feet roll over the ground during stance: without the correction the
    # filter's "a foot in contact stays put" model loses ~6 % of the distance walked.
    trot = TrotController(TrotControllerConfig(command=VelocityCommand(vx_mps=0.5)))
    ctrl = _Beside(trot, BaseEstimatorConfig(rolling_feet=rolling_feet))
    run_trial(_world(), ctrl, RunConfig(duration_s=4.0, record=False))
    drift = np.linalg.norm(ctrl.errors[-1][:2]) / (0.5 * 4.0)
    if rolling_feet:
        assert drift < 0.02
    else:
        assert 0.03 < drift < 0.10


def test_update_before_reset_and_bad_config() -> None:
    with pytest.raises(SimulationError, match="reset"):
        BaseStateEstimator().update(_world().readings())
    with pytest.raises(ConfigError, match="encoder_std_rad"):
        BaseEstimatorConfig(encoder_std_rad=-1.0)
    with pytest.raises(ConfigError, match="settle_s"):
        BaseEstimatorConfig(settle_s=-0.1)
    with pytest.raises(ConfigError, match="settle_slip_noise_density"):
        BaseEstimatorConfig(settle_slip_noise_density=float("nan"))
