"""The trot controller: both stance MPCs trot on flat ground; early touchdowns; bad input."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.types import OutcomeKind, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.trot import TrotController, TrotControllerConfig
from stepstone.terrain import TerrainConfig, make_terrain


def _yaw(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = quat_wxyz.T
    return np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


@pytest.mark.parametrize("compensate", [True, False])
def test_leg_gravity_compensation_removes_most_of_the_height_offset(compensate: bool) -> None:
    """Trot in place: the trunk (CoM reference 0.269 m, i.e. trunk origin ≈ 0.288 m) rides
    ≈ 1.4 cm high when the legs' own weight is not compensated, ≈ 0.3 cm with it."""
    from stepstone.robot.single_body import a1_single_body

    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))
    cfg = TrotControllerConfig(leg_gravity_compensation=compensate)
    result = run_trial(world, TrotController(cfg), RunConfig(duration_s=3.0))
    assert result.outcome.kind is OutcomeKind.TIMEOUT, result.outcome.reason
    assert result.log is not None
    log = result.log.arrays()
    z = log["base_p_world"][log["t_s"] > 1.5, 2].mean()
    target = cfg.command.height_m - a1_single_body().com_offset_body_m[2]
    print(f"gravity compensation {compensate}: trunk {z:.4f} m, target {target:.4f} m")
    if compensate:
        assert abs(z - target) < 0.006
    else:
        assert z - target > 0.01  # the offset the compensation removes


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


def test_step_torques_equal_the_public_stance_and_swing_maps() -> None:
    """The controller's fused per-step path (all legs in one product) against the per-leg
    public functions: stance_torques, SwingTrajectory, world_to_body_target, swing_torques,
    plus the legs' gravity torques (LegKinematics.gravity_torques)."""
    from stepstone.control.stance import clip_torques, stance_torques
    from stepstone.control.swing import SwingTrajectory, swing_torques, world_to_body_target
    from stepstone.robot.kinematics import LegKinematics

    world = World(make_terrain(TerrainConfig(kind="flat", seed=0)), WorldConfig(oracle=True))
    ctrl = TrotController(TrotControllerConfig(command=VelocityCommand(vx_mps=0.5)))
    captured = []
    inner = ctrl.step

    def step(t_s: float, readings: SensorReadings) -> np.ndarray:
        out = inner(t_s, readings)
        swing = ctrl._swing.active.copy()
        start, end = ctrl._swing.p_start.copy(), ctrl._swing.p_end.copy()
        captured.append((t_s, readings, out.copy(), ctrl._forces.copy(), swing, start, end))
        return out

    setattr(ctrl, "step", step)  # noqa: B010
    run_trial(world, ctrl, RunConfig(duration_s=0.8, record=False))
    kin, cfg, sched = LegKinematics(), ctrl.config, ctrl.schedule
    n_swing = 0
    for t_s, rd, out, forces, swing, start, end in captured[::7]:
        assert rd.oracle is not None
        base = rd.oracle.base
        R, q, dq = base.R_world_body, rd.q_joints, rd.dq_joints.reshape(4, 3)
        J, p_body = kin.foot_jacobians_body(q), kin.foot_positions_body(q)
        ref = stance_torques(J, R, forces, ~swing, clip=False).reshape(4, 3)
        for leg in np.flatnonzero(swing):
            phase = sched.swing_phase(t_s - ctrl._t0, int(leg))
            assert phase is not None
            traj = SwingTrajectory(
                start[leg], end[leg], cfg.swing.apex_height_m, sched.swing_duration_s
            )
            p_w, v_w = traj.target_at_time(phase * sched.swing_duration_s)
            p_d, v_d = world_to_body_target(
                p_w, v_w, base.p_world, base.v_world, R, base.omega_body
            )
            ref[leg] = swing_torques(
                J[leg], p_body[leg], J[leg] @ dq[leg], p_d, v_d, cfg.swing.kp, cfg.swing.kd
            )
            n_swing += 1
        with_gravity = ref.ravel() + kin.gravity_torques(q, R)  # leg_gravity_compensation
        np.testing.assert_allclose(out, clip_torques(with_gravity)[0], rtol=1e-12, atol=1e-9)
    assert n_swing > 20


def test_the_prepared_contact_patterns_cover_the_mpc_schedule() -> None:
    from stepstone.stack.trot import nominal_contact_patterns

    cfg = TrotControllerConfig()
    patterns = {p.tobytes() for p in nominal_contact_patterns(cfg)}
    assert 1 < len(patterns) < 64
    sched, mc = TrotController(cfg).schedule, cfg.mpc_config
    for i in range(300):  # ten gait periods at the MPC rate
        c = sched.horizon_contacts(i * cfg.mpc_period_s, mc.horizon, mc.dt_s)
        assert c.tobytes() in patterns
