"""The estimator on MuJoCo's own sensors: standing still and trotting."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.control.standing import StandingController
from stepstone.errors import ConfigError, SimulationError
from stepstone.estimation.base_estimator import BaseEstimatorConfig, BaseStateEstimator
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.robot import a1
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


class _BesideWithTorques(_Beside):
    """The estimator beside a ground-truth controller, given the torques applied since
    the last reading; keeps, per step, the filter's foot points placed with the true pose
    (world) and the feet's contact."""

    def __init__(self, inner: Controller, config: BaseEstimatorConfig) -> None:
        super().__init__(inner, config)
        self.tau: FloatArray | None = None
        self.points_world: list[FloatArray] = []
        self.contact: list[np.ndarray] = []

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        self.estimator.update(readings, self.tau)
        truth = readings.oracle
        assert truth is not None
        R, p = truth.base.R_world_body, truth.base.p_world
        self.points_world.append(p + self.estimator.stationary_feet_body @ R.T)
        self.contact.append(readings.foot_contact.copy())
        limit = a1.MOTOR_TORQUE_LIMIT_NM  # what MuJoCo applies (ctrlrange)
        self.tau = np.clip(self.inner.step(t_s, readings), -limit, limit)
        return self.tau


def _stance_travel_mm(ctrl: _BesideWithTorques, after_s: float) -> FloatArray:
    """Per settled stance (from ``after_s`` after touchdown to lift-off), the horizontal
    travel of the point the filter treats as fixed, mm, all legs pooled."""
    pts, contact = np.array(ctrl.points_world), np.array(ctrl.contact)
    skip = round(after_s / 0.002)
    travel = []
    for leg in range(4):
        on = np.flatnonzero(contact[:, leg])
        for run in np.split(on, np.flatnonzero(np.diff(on) > 1) + 1)[1:-1]:  # whole stances
            if run.size > skip + 20 and run[0] > 500:  # past the first second
                d = pts[run[-1], leg, :2] - pts[run[skip], leg, :2]
                travel.append(1e3 * float(np.linalg.norm(d)))
    return np.array(travel)


def test_the_creep_model_keeps_the_stance_feet_where_mujoco_holds_them() -> None:
    # MuJoCo's soft friction lets a loaded foot creep (-c f_t); with the model the point
    # the filter is told is fixed moves less over a stance than with rolling alone.
    results = {}
    for c in (0.0, 1.5e-3):
        trot = TrotController(TrotControllerConfig(command=VelocityCommand(vx_mps=0.4)))
        ctrl = _BesideWithTorques(trot, BaseEstimatorConfig(creep_mps_per_n=c))
        run_trial(_world(), ctrl, RunConfig(duration_s=6.0, record=False))
        results[c] = _stance_travel_mm(ctrl, after_s=0.03)
    plain, creep = results[0.0], results[1.5e-3]
    assert plain.size > 20 and plain.size == creep.size
    # Measured: 1.08 mm → 0.20 mm median over 30 stances at 0.4 m/s on flat ground.
    assert np.median(creep) < 0.5 * np.median(plain), (np.median(plain), np.median(creep))


def test_creep_and_release_are_checked() -> None:
    with pytest.raises(ConfigError, match="creep_mps_per_n"):
        BaseEstimatorConfig(creep_mps_per_n=-1e-3)
    with pytest.raises(ConfigError, match="landing_release_s"):
        BaseEstimatorConfig(landing_release_s=float("nan"))
