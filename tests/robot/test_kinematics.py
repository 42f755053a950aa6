"""Leg kinematics: Jacobians against central finite differences of foot positions."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import StepstoneError
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics


@pytest.fixture(scope="module")
def kin() -> LegKinematics:
    return LegKinematics()


def test_nominal_feet_are_under_the_hips(kin: LegKinematics) -> None:
    p = kin.foot_positions_body(a1.NOMINAL_JOINT_ANGLES_RAD)
    for leg in range(4):
        hip = a1.hip_position_body(leg)
        assert p[leg, 0] == pytest.approx(hip[0], abs=1e-9)
        assert p[leg, 1] == pytest.approx(hip[1] + a1.LEG_SIDE_SIGN[leg] * a1.THIGH_OFFSET_Y_M)
        assert p[leg, 2] == pytest.approx(-(a1.NOMINAL_STANDING_HEIGHT_M - a1.FOOT_RADIUS_M))


@pytest.mark.parametrize("seed", range(5))
def test_foot_jacobians_match_finite_differences(kin: LegKinematics, seed: int) -> None:
    rng = np.random.default_rng(seed)
    lo, hi = a1.JOINT_RANGES_RAD[:, 0], a1.JOINT_RANGES_RAD[:, 1]
    q = rng.uniform(lo + 0.1, np.minimum(hi - 0.1, lo + 2.5))
    J = kin.foot_jacobians_body(q)
    eps = 1e-6
    for leg in range(4):
        for j in range(3):
            dq = np.zeros(12)
            dq[3 * leg + j] = eps
            fd = (kin.foot_positions_body(q + dq) - kin.foot_positions_body(q - dq)) / (2 * eps)
            np.testing.assert_allclose(J[leg][:, j], fd[leg], atol=1e-8)
            # A leg's joints move only that leg's foot.
            others = np.delete(fd, leg, axis=0)
            np.testing.assert_allclose(others, 0.0, atol=1e-12)


def test_world_positions_apply_the_trunk_pose(kin: LegKinematics) -> None:
    q = a1.NOMINAL_JOINT_ANGLES_RAD
    yaw = 0.7
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    p = np.array([1.0, -2.0, 0.3])
    world = kin.foot_positions_world(q, p, R)
    body = kin.foot_positions_body(q)
    np.testing.assert_allclose(world, p + body @ R.T)


def test_bad_joint_vector_is_rejected(kin: LegKinematics) -> None:
    with pytest.raises(StepstoneError, match="q_joints"):
        kin.foot_positions_body(np.zeros(11))
    with pytest.raises(StepstoneError, match="q_joints"):
        kin.foot_positions_body(np.full(12, np.nan))


def _potential(kin: LegKinematics, q: np.ndarray, g_body: np.ndarray) -> float:
    """V(q) = −Σ m_b g·c_b over every body (trunk frame, trunk held), J."""
    kin.foot_positions_body(q)  # poses the private model
    m = kin.model.body_mass
    return float(-np.sum(m * (kin.data.xipos @ g_body)))


@pytest.mark.parametrize("seed", range(3))
def test_gravity_torques_are_the_gradient_of_the_potential(kin: LegKinematics, seed: int) -> None:
    rng = np.random.default_rng(seed)
    lo, hi = a1.JOINT_RANGES_RAD[:, 0], a1.JOINT_RANGES_RAD[:, 1]
    q = rng.uniform(lo + 0.1, np.minimum(hi - 0.1, lo + 2.5))
    roll, pitch = rng.uniform(-0.4, 0.4, 2)
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    R = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]) @ np.array(
        [[1, 0, 0], [0, cr, -sr], [0, sr, cr]]
    )
    g_body = R.T @ np.array([0.0, 0.0, -9.81])
    tau = kin.gravity_torques(q, R)
    eps = 1e-6
    fd = np.empty(12)
    for j in range(12):
        dq = np.zeros(12)
        dq[j] = eps
        fd[j] = (_potential(kin, q + dq, g_body) - _potential(kin, q - dq, g_body)) / (2 * eps)
    np.testing.assert_allclose(tau, fd, atol=1e-7)
    assert np.abs(tau).max() > 0.1  # the legs do weigh something
    # Level trunk, nominal stance: the hip (abduction) torques are small, thigh/calf not.
    level = kin.gravity_torques(a1.NOMINAL_JOINT_ANGLES_RAD, np.eye(3)).reshape(4, 3)
    assert np.abs(level[:, 1:]).max() > 0.1


def test_the_pose_cache_answers_only_the_same_angles() -> None:
    """The controllers ask several times per reading; a cached pose must never answer
    other angles (a changed array in place, a near copy), and a failed call keeps none."""
    kin, fresh = LegKinematics(), LegKinematics()
    q = a1.NOMINAL_JOINT_ANGLES_RAD.copy()
    first = kin.foot_positions_body(q)
    np.testing.assert_array_equal(kin.foot_positions_body(q.copy()), first)
    q[4] += 1e-9  # changed in place: the same array object, other angles
    np.testing.assert_array_equal(kin.foot_positions_body(q), fresh.foot_positions_body(q))
    assert not np.array_equal(kin.foot_positions_body(q), first)
    bad = q.copy()
    bad[0] = np.nan
    with pytest.raises(StepstoneError, match="q_joints"):
        kin.foot_jacobians_body(bad)
    np.testing.assert_array_equal(kin.foot_jacobians_body(q), fresh.foot_jacobians_body(q))


def test_the_jacobian_cache_follows_the_pose_and_hands_out_copies() -> None:
    """The estimator and the controller share one instance: a Jacobian kept for a pose is
    the one a fresh model computes, another pose recomputes it, and a caller that writes
    into its array does not change the next caller's."""
    kin, fresh = LegKinematics(), LegKinematics()
    rng = np.random.default_rng(11)
    q = a1.NOMINAL_JOINT_ANGLES_RAD.copy()
    first = kin.foot_jacobians_body(q)
    first[:] = 0.0  # the caller's copy
    np.testing.assert_array_equal(kin.foot_jacobians_body(q), fresh.foot_jacobians_body(q))
    for _ in range(3):
        q = q + rng.normal(0.0, 0.05, q.shape)
        kin.foot_positions_body(q)  # poses first, Jacobians asked for after
        np.testing.assert_array_equal(kin.foot_jacobians_body(q), fresh.foot_jacobians_body(q))
