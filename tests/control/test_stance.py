"""Stance map τ = −Jᵀ Rᵀ λ: unit checks, and MuJoCo's contact solution on a standing A1.

The MuJoCo check holds the trunk with a stiff external PD wrench (a "hand", through
``xfrc_applied``) at a tilted pose, commands a ground-force distribution, and compares
the settled per-foot contact forces with the command.  With the trunk held, each leg's
static balance τ + J_wᵀ F − g_leg = 0 alone fixes its foot force F, whatever the hand
does, so the comparison tests the map itself.  The map leaves out the legs' own weight
(~1.9 kg per leg): with the leg-gravity feed-forward g_leg (MuJoCo's ``qfrc_bias`` at
rest) added, the forces agree within 1 N (measured ≤ 0.5 N, the residual of the 2 cm
foot radius: MuJoCo applies the force at the contact point, the Jacobian is the foot
centre's); without it they are off by the leg weight mapped to the foot, J_w⁻ᵀ g_leg
(measured ~3.5 N per foot), which the second test predicts.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stepstone.control.stance import clip_torques, stance_torques
from stepstone.errors import ConfigError
from stepstone.geometry import so3
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TerrainConfig, make_terrain
from tests.sim.contact_forces import foot_contact_forces


def test_torques_deliver_the_force_by_virtual_power() -> None:
    """τ · q̇ = −λ · ṗ_foot,world for every joint rate: the torques push the ground with −λ."""
    rng = np.random.default_rng(0)
    kin = LegKinematics()
    q = a1.NOMINAL_JOINT_ANGLES_RAD + rng.uniform(-0.2, 0.2, size=12)
    J = kin.foot_jacobians_body(q)
    R = so3.exp(rng.normal(scale=0.3, size=3))
    lam = rng.normal(scale=10.0, size=(4, 3))
    tau = stance_torques(J, R, lam, np.ones(4, dtype=bool))
    for _ in range(5):
        dq = rng.normal(size=12)
        p_dot_world = np.array([R @ J[i] @ dq[3 * i : 3 * i + 3] for i in range(4)])
        assert tau @ dq == pytest.approx(-np.sum(lam * p_dot_world), rel=1e-12)


def test_legs_out_of_contact_get_zero_and_torques_are_clipped() -> None:
    kin = LegKinematics()
    J = kin.foot_jacobians_body(a1.NOMINAL_JOINT_ANGLES_RAD)
    lam = np.tile([0.0, 0.0, 40.0], (4, 1))
    contact = np.array([True, False, False, True])
    tau = stance_torques(J, np.eye(3), lam, contact).reshape(4, 3)
    np.testing.assert_array_equal(tau[[1, 2]], 0.0)
    assert np.all(np.abs(tau[[0, 3]]).sum(axis=1) > 1.0)
    # Pushing down on the ground needs the knee to straighten: the calf angle (negative,
    # -1.8 rad nominal) is driven toward 0, so the calf torque is positive.
    assert np.all(tau[[0, 3], 2] > 0.0)
    big = stance_torques(J, np.eye(3), 50 * lam, np.ones(4, dtype=bool))
    assert np.max(np.abs(big)) == pytest.approx(a1.MOTOR_TORQUE_LIMIT_NM)
    raw = stance_torques(J, np.eye(3), 50 * lam, np.ones(4, dtype=bool), clip=False)
    clipped, saturated = clip_torques(raw)
    np.testing.assert_array_equal(clipped, big)
    assert saturated.any()
    np.testing.assert_array_equal(saturated, np.abs(raw) > a1.MOTOR_TORQUE_LIMIT_NM)


def test_bad_shapes_raise() -> None:
    J = np.zeros((4, 3, 3))
    with pytest.raises(ConfigError, match="forces_world"):
        stance_torques(J, np.eye(3), np.zeros((3, 3)), np.ones(4, dtype=bool))
    with pytest.raises(ConfigError, match="J_body"):
        stance_torques(np.zeros((4, 3)), np.eye(3), np.zeros((4, 3)), np.ones(4, dtype=bool))
    with pytest.raises(ConfigError, match="contact"):
        stance_torques(J, np.eye(3), np.zeros((4, 3)), np.ones(3, dtype=bool))


# --- MuJoCo contact solution ---------------------------------------------------------
HOLD_RPY = (0.06, -0.04, 0.3)  # roll, pitch, yaw of the held trunk, rad


def _settle(lam: np.ndarray, leg_gravity_ff: bool) -> tuple[np.ndarray, np.ndarray, World]:
    world = World(make_terrain(TerrainConfig(kind="flat")), WorldConfig(oracle=True))
    world.reset()
    m, d = world.model, world.data
    roll, pitch, yaw = HOLD_RPY
    R_hold = so3.exp([0, 0, yaw]) @ so3.exp([0, pitch, 0]) @ so3.exp([roll, 0, 0])
    mujoco.mju_mat2Quat(d.qpos[3:7], R_hold.reshape(-1))
    mujoco.mj_forward(m, d)
    p_hold = d.qpos[0:3].copy()
    trunk = m.body("trunk").id
    kin = LegKinematics()
    readings = world.readings()
    forces = []
    for i in range(1000):  # 1 s at 1 kHz
        assert readings.oracle is not None
        base = readings.oracle.base
        e_R = so3.log(R_hold.T @ base.R_world_body)
        d.xfrc_applied[trunk, :3] = -2e4 * (base.p_world - p_hold) - 1e3 * base.v_world
        d.xfrc_applied[trunk, 3:] = base.R_world_body @ (-500.0 * e_R - 20.0 * base.omega_body)
        J = kin.foot_jacobians_body(readings.q_joints)
        tau = stance_torques(J, base.R_world_body, lam, np.ones(4, dtype=bool))
        if leg_gravity_ff:
            tau = tau + d.qfrc_bias[6:]  # the legs' own weight (at rest: gravity only)
        readings = world.step(tau)
        if i >= 900:
            forces.append(foot_contact_forces(world))
    assert np.all(world.foot_contact_truth())
    return np.mean(forces, axis=0), np.std(forces, axis=0), world


def _commanded() -> np.ndarray:
    lam = np.tile([0.0, 0.0, a1.total_mass_kg() * 9.81 / 4.0], (4, 1))
    lam[:, 0] += [3.0, 3.0, -3.0, -3.0]  # fore-aft, sums to zero
    lam[:, 1] += [-4.0, 4.0, -4.0, 4.0]  # outward, sums to zero
    return lam


def test_mujoco_contact_forces_reproduce_the_command() -> None:
    lam = _commanded()
    mean, std, _ = _settle(lam, leg_gravity_ff=True)
    assert np.max(std) < 0.05  # settled
    err = np.linalg.norm(mean - lam, axis=1)
    assert np.all(err < 1.0), f"per-foot force error {err} N"


def test_without_feed_forward_the_error_is_the_leg_weight() -> None:
    lam = _commanded()
    mean, _, world = _settle(lam, leg_gravity_ff=False)
    d = world.data
    R = d.xmat[world.model.body("trunk").id].reshape(3, 3)
    J = LegKinematics().foot_jacobians_body(d.qpos[7:])
    g_leg = d.qfrc_bias[6:].reshape(4, 3)
    # Leg statics: (R J)ᵀ F = g_leg + (R J)ᵀ λ, so F = λ + R J⁻ᵀ g_leg.
    predicted = lam + np.array([R @ np.linalg.solve(J[i].T, g_leg[i]) for i in range(4)])
    assert np.all(np.linalg.norm(mean - predicted, axis=1) < 1.0)
    offset = np.linalg.norm(mean - lam, axis=1)
    leg_weight_n = (a1.total_mass_kg() - a1.TRUNK.mass_kg) / 4 * 9.81
    assert np.all((offset > 1.5) & (offset < leg_weight_n)), f"offsets {offset} N"
