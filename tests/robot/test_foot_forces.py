"""Ground forces on the feet from the joint torques, against MuJoCo's contact forces."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.control.standing import StandingController
from stepstone.errors import ConfigError
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics
from stepstone.sim.types import BoolArray, FloatArray, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.trot import TrotController, TrotControllerConfig
from stepstone.terrain import TerrainConfig, make_terrain
from tests.sim.contact_forces import foot_contact_forces


def _implied_and_true(
    world: World, controller: StandingController | TrotController, seconds: float
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """(n, 4, 3) forces from the applied torques and from MuJoCo's contacts, world, and
    (n, 4) feet in contact for ≥ 30 ms and not lifting off within 20 ms, one per step."""
    kin = LegKinematics()
    readings: SensorReadings = world.reset()
    controller.reset(readings)
    implied, true, contact = [], [], []
    steps = int(seconds / 0.002)
    for _ in range(steps):
        tau = controller.step(readings.t_s, readings)
        readings = world.step(tau, n_substeps=2)
        truth = readings.oracle
        assert truth is not None
        R = truth.base.R_world_body
        applied = world.data.actuator_force.copy()  # the torques after MuJoCo's clipping
        implied.append(kin.foot_forces_body(truth.q_joints, applied, R) @ R.T)
        true.append(foot_contact_forces(world))
        contact.append(truth.foot_contact.copy())
    c = np.array(contact)
    settled = c.copy()
    for k in range(1, 16):  # in contact 30 ms before and 20 ms after (10 steps of 2 ms)
        settled[k:] &= c[:-k]
        if k <= 10:
            settled[:-k] &= c[k:]
    return np.array(implied), np.array(true), settled


def _world() -> World:
    return World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))


def test_standing_feet_forces_match_mujoco_and_carry_the_weight() -> None:
    implied, true, settled = _implied_and_true(_world(), StandingController(), 2.0)
    assert settled[-1].all()
    err = np.linalg.norm(implied[-50:] - true[-50:], axis=2)
    assert err.max() < 1.0, f"per-foot force error {err.max():.2f} N"
    weight = a1.total_mass_kg() * 9.81
    assert abs(true[-1][:, 2].sum() - weight) < 0.02 * weight  # the reference itself


def test_trotting_stance_forces_match_mujoco() -> None:
    trot = TrotController(TrotControllerConfig(command=VelocityCommand(vx_mps=0.4)))
    implied, true, settled = _implied_and_true(_world(), trot, 3.0)
    settled[:500] = False  # skip the first second (the trot starting)
    assert settled.sum() > 1000
    diff = (implied - true)[settled]
    rms = np.sqrt(np.mean(diff**2, axis=0))
    tangential = true[settled][:, :2]
    assert np.all(rms[:2] < 2.0), f"horizontal RMS error {rms[:2]} N"
    assert rms[2] < 5.0, f"vertical RMS error {rms[2]:.2f} N"
    # The horizontal forces vary by more than the error: the comparison means something.
    assert np.all(tangential.std(axis=0) > 2.0 * rms[:2])


def test_foot_forces_reject_bad_torques() -> None:
    kin = LegKinematics()
    with pytest.raises(ConfigError, match="tau_nm"):
        kin.foot_forces_body(a1.NOMINAL_JOINT_ANGLES_RAD, np.full(12, np.nan), np.eye(3))
    with pytest.raises(ConfigError, match="tau_nm"):
        kin.foot_forces_body(a1.NOMINAL_JOINT_ANGLES_RAD, np.zeros(11), np.eye(3))
