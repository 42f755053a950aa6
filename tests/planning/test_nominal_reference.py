"""Velocity-command reference, Raibert footholds and horizon foot positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stepstone.control.mpc_types import MpcProblem
from stepstone.errors import ConfigError
from stepstone.geometry import so3, yaw_of
from stepstone.planning.gait_schedule import TrotSchedule
from stepstone.planning.nominal_reference import (
    NominalReference,
    ReferenceConfig,
    VelocityCommand,
    hip_footprint_body,
    horizon_foot_positions,
)
from stepstone.robot import a1
from stepstone.robot.single_body import RigidBodyState

DT = 0.05


def _state(yaw: float, rng: np.random.Generator, v: tuple[float, float, float] = (0, 0, 0)):
    """A measured state with some roll/pitch and off-nominal height."""
    R = so3.exp([0.0, 0.0, yaw]) @ so3.exp([0.0, -0.08, 0.0]) @ so3.exp([0.05, 0.0, 0.0])
    p = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), 0.31])
    return RigidBodyState(p, np.array(v, float), R, rng.normal(size=3))


@pytest.mark.parametrize("seed", range(3))
def test_zero_command_holds_xy_and_yaw(seed: int) -> None:
    rng = np.random.default_rng(seed)
    yaw = rng.uniform(-3.0, 3.0)
    state = _state(yaw, rng)
    refs = NominalReference().trajectory(state, VelocityCommand(height_m=0.27))
    assert len(refs) == 11
    level = so3.exp([0.0, 0.0, yaw])
    for r in refs:
        np.testing.assert_allclose(r.p_world, [*state.p_world[:2], 0.27], atol=1e-12)
        np.testing.assert_allclose(r.R_world_body, level, atol=1e-12)  # roll = pitch = 0
        np.testing.assert_allclose(r.v_world, 0.0)
        np.testing.assert_allclose(r.omega_body, 0.0)


@pytest.mark.parametrize("yaw", [0.0, 0.8, -2.5])
def test_constant_velocity_advances_v_dt_per_step(yaw: float) -> None:
    rng = np.random.default_rng(3)
    state = _state(yaw, rng)
    cmd = VelocityCommand(vx_mps=0.4, vy_mps=-0.1)
    refs = NominalReference(ReferenceConfig(horizon=8, dt_s=DT)).trajectory(state, cmd)
    v_world = np.array([0.4 * math.cos(yaw) + 0.1 * math.sin(yaw),
                        0.4 * math.sin(yaw) - 0.1 * math.cos(yaw)])  # fmt: skip
    for k, r in enumerate(refs):
        np.testing.assert_allclose(r.p_world[:2], state.p_world[:2] + k * DT * v_world, atol=1e-12)
        np.testing.assert_allclose(r.v_world, [*v_world, 0.0], atol=1e-12)
        assert yaw_of(r.R_world_body) == pytest.approx(yaw)


def test_yaw_rate_advances_yaw_and_moves_on_a_circle() -> None:
    rng = np.random.default_rng(4)
    yaw0, w, vx = 0.3, 1.2, 0.5
    state = _state(yaw0, rng)
    refs = NominalReference().trajectory(state, VelocityCommand(vx_mps=vx, yaw_rate_radps=w))
    radius = vx / w
    centre = state.p_world[:2] + radius * np.array([-math.sin(yaw0), math.cos(yaw0)])
    for k, r in enumerate(refs):
        yaw_k = yaw0 + w * k * DT
        assert yaw_of(r.R_world_body) == pytest.approx(math.atan2(math.sin(yaw_k), math.cos(yaw_k)))
        np.testing.assert_allclose(r.omega_body, [0.0, 0.0, w])
        assert np.linalg.norm(r.p_world[:2] - centre) == pytest.approx(radius, abs=1e-12)
        np.testing.assert_allclose(r.v_world, vx * np.array([math.cos(yaw_k), math.sin(yaw_k), 0]))
    # Closed form (large rates) and series (tiny rates) both match a numerical integral.
    ref = NominalReference()
    s = np.linspace(0.0, 0.5, 20001)
    for rate in (1e-7, 1.9e-6, 2.1e-6, 0.7):
        psi = yaw0 + rate * s
        dxy = [np.trapezoid(vx * np.cos(psi), s), np.trapezoid(vx * np.sin(psi), s)]
        p = ref.state_at(state, VelocityCommand(vx_mps=vx, yaw_rate_radps=rate), 0.5).p_world
        np.testing.assert_allclose(p[:2], state.p_world[:2] + dxy, atol=1e-10)


@pytest.mark.parametrize("leg", range(4))
def test_raibert_foothold_at_commanded_velocity(leg: int) -> None:
    rng = np.random.default_rng(5)
    yaw = 0.4
    cmd = VelocityCommand(vx_mps=0.3, vy_mps=0.05)
    v = so3.exp([0, 0, yaw]) @ np.array([0.3, 0.05, 0.0])
    state = _state(yaw, rng, v=tuple(v))
    t_td, t_st = 0.2, 0.35
    p = NominalReference().raibert_foothold(leg, state, cmd, t_td, t_st, ground_z_m=-0.02)
    side = a1.LEG_SIDE_SIGN[leg] * (a1.HIP_OFFSET_Y_M + a1.THIGH_OFFSET_Y_M)
    hip_body = np.array([a1.LEG_FRONT_SIGN[leg] * a1.HIP_OFFSET_X_M, side, 0.0])
    hip_td = state.p_world + v * t_td + so3.exp([0, 0, yaw]) @ hip_body
    expected = hip_td + 0.5 * t_st * v
    np.testing.assert_allclose(p[:2], expected[:2], atol=1e-12)
    assert p[2] == -0.02
    np.testing.assert_allclose(hip_footprint_body(leg), hip_body)


def test_raibert_feedback_and_centrifugal_terms() -> None:
    rng = np.random.default_rng(6)
    cmd = VelocityCommand(vx_mps=0.5, yaw_rate_radps=1.0, height_m=0.27)
    fast = _state(0.0, rng, v=(0.7, 0.0, 0.0))
    plain = NominalReference(ReferenceConfig(raibert_gain_s=0.0, centrifugal=False))
    fb = NominalReference(ReferenceConfig(raibert_gain_s=0.1, centrifugal=False))
    cen = NominalReference(ReferenceConfig(raibert_gain_s=0.0, centrifugal=True))
    p0 = plain.raibert_foothold(0, fast, cmd, 0.1, 0.35)
    # Too fast forward: step further forward by k_v (v - v_cmd).
    # (v_cmd in the world is the command turned by the yaw at touchdown, 1.0 rad/s * 0.1 s.)
    v_cmd_td = 0.5 * np.array([math.cos(0.1), math.sin(0.1), 0.0])
    expected = 0.1 * (np.array([0.7, 0.0, 0.0]) - v_cmd_td)
    np.testing.assert_allclose(fb.raibert_foothold(0, fast, cmd, 0.1, 0.35) - p0, expected)
    # Turning left while moving forward: the foot goes to the right (−y) by ½ (h/g) v ω.
    shift = cen.raibert_foothold(0, fast, cmd, 0.1, 0.35) - p0
    np.testing.assert_allclose(shift, [0.0, -0.5 * 0.27 / 9.81 * 0.7 * 1.0, 0.0], atol=1e-12)


def test_horizon_foot_positions_switch_at_touchdown() -> None:
    sched = TrotSchedule()  # QS 0.05, DS 0.25: at t = 0.1 FL, RR swing until 0.30
    rng = np.random.default_rng(7)
    now = rng.normal(size=(4, 3))
    planned = rng.normal(size=(4, 3))
    feet = horizon_foot_positions(sched, 0.1, 10, DT, now, planned)
    assert feet.shape == (10, 4, 3)
    for k in range(10):
        for leg in (0, 3):  # FR, RL: lift off at 0.35, land at 0.60 (after the horizon)
            np.testing.assert_array_equal(feet[k, leg], now[leg])
        for leg in (1, 2):  # FL, RR land at 0.30 = step 4
            np.testing.assert_array_equal(feet[k, leg], planned[leg] if k >= 4 else now[leg])
    contact = sched.horizon_contacts(0.1, 10, DT)
    np.testing.assert_array_equal(contact[:, 1], [False] * 4 + [True] * 6)
    # The pieces assemble into an MPC problem.
    state = _state(0.0, rng)
    cmd = VelocityCommand(vx_mps=0.25)
    ref = NominalReference()
    holds = ref.footholds(0.1, sched, state, cmd)
    feet = horizon_foot_positions(sched, 0.1, 10, DT, now, holds)
    MpcProblem(state, ref.trajectory(state, cmd), contact, feet)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"vx_mps": 2.5}, "vx_mps"),
        ({"vy_mps": -1.2}, "vy_mps"),
        ({"yaw_rate_radps": 3.0}, "yaw_rate_radps"),
        ({"height_m": 0.1}, "height_m"),
        ({"height_m": 0.4}, "height_m"),
    ],
)
def test_bad_command_raises(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        VelocityCommand(**kwargs)


def test_bad_reference_config_raises() -> None:
    with pytest.raises(ConfigError, match="horizon"):
        ReferenceConfig(horizon=0)
    with pytest.raises(ConfigError, match="dt_s"):
        ReferenceConfig(dt_s=0.0)
    with pytest.raises(ConfigError, match="raibert_gain_s"):
        ReferenceConfig(raibert_gain_s=-1.0)
    with pytest.raises(ConfigError, match="footholds_world"):
        horizon_foot_positions(TrotSchedule(), 0.0, 5, DT, np.zeros((4, 3)), np.zeros((3, 3)))
