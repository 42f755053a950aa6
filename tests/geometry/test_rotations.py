"""Rotation helpers against independent references: scipy.spatial.transform.Rotation,
MuJoCo's own quaternion maps (mju_quat2Mat, mju_mat2Quat), finite differences, and the
symbolic ZYX forms of the trajectory optimiser."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stepstone.geometry import (
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
    matrix_from_quat_wxyz,
    omega_body_from_euler_zyx_rates,
    quat_wxyz_from_euler_zyx,
    quat_wxyz_from_matrix,
    rot_z,
    so3,
    yaw_of,
)


def _random_rotations(n: int, seed: int) -> Rotation:
    return Rotation.random(n, random_state=np.random.default_rng(seed))


def _mj_quat2mat(q: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, q)
    return out.reshape(3, 3)


def test_euler_zyx_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    for R in Rotation.random(200, random_state=rng):
        yaw, pitch, roll = R.as_euler("ZYX")
        np.testing.assert_allclose(
            euler_zyx_from_matrix(R.as_matrix()), [roll, pitch, yaw], atol=1e-12
        )


def test_matrix_from_euler_zyx_matches_scipy_and_inverts_euler_zyx() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        theta = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        R = matrix_from_euler_zyx(theta)
        expected = Rotation.from_euler("ZYX", theta[::-1]).as_matrix()
        np.testing.assert_allclose(R, expected, atol=1e-15)
        np.testing.assert_allclose(euler_zyx_from_matrix(R), theta, atol=1e-12)
    # gimbal lock: pitch ±π/2 is still read, roll and yaw share one angle
    R = matrix_from_euler_zyx(np.array([0.3, math.pi / 2, 0.0]))
    assert euler_zyx_from_matrix(R)[1] == pytest.approx(math.pi / 2)


def test_yaw_of_and_rot_z() -> None:
    for R in _random_rotations(100, 2):
        yaw = R.as_euler("ZYX")[0]
        assert yaw_of(R.as_matrix()) == pytest.approx(yaw, abs=1e-12)
    yaws = np.random.default_rng(3).uniform(-4.0, 4.0, size=(5, 2))
    stacked = rot_z(yaws)
    assert stacked.shape == (5, 2, 3, 3)
    for idx in np.ndindex(5, 2):
        y = float(yaws[idx])
        expected = Rotation.from_euler("z", y).as_matrix()
        np.testing.assert_allclose(rot_z(y), expected, atol=1e-15)
        np.testing.assert_allclose(stacked[idx], expected, atol=1e-15)
        assert yaw_of(rot_z(y)) == pytest.approx(math.atan2(math.sin(y), math.cos(y)))
    assert rot_z(1).shape == (3, 3)  # an int is a yaw too


def test_matrix_from_quat_is_mujocos_and_scipys() -> None:
    rng = np.random.default_rng(4)
    quats = rng.normal(size=(500, 4))
    unit = quats / np.linalg.norm(quats, axis=1, keepdims=True)
    stacked = matrix_from_quat_wxyz(quats)  # normalised first, like the one-at-a-time form
    for q, u, R in zip(quats, unit, stacked, strict=True):
        np.testing.assert_allclose(matrix_from_quat_wxyz(q), _mj_quat2mat(u), atol=1e-15, rtol=0)
        np.testing.assert_allclose(R, _mj_quat2mat(u), atol=1e-15, rtol=0)
        expected = Rotation.from_quat(u, scalar_first=True).as_matrix()
        np.testing.assert_allclose(R, expected, atol=1e-14)
    np.testing.assert_array_equal(matrix_from_quat_wxyz([1.0, 0.0, 0.0, 0.0]), np.eye(3))


def test_quat_from_matrix_is_mujocos_up_to_sign_and_round_trips() -> None:
    rots = list(_random_rotations(300, 5).as_matrix())
    # every branch of Shepperd's method: w, x, y or z the largest component (angles ~π)
    rots += [Rotation.from_rotvec((math.pi - 1e-3) * e).as_matrix() for e in np.eye(3)]
    rots += [Rotation.from_rotvec(math.pi * e).as_matrix() for e in np.eye(3)]
    for R in rots:
        q = quat_wxyz_from_matrix(R)
        assert q[0] >= 0.0
        assert abs(float(np.linalg.norm(q)) - 1.0) < 1e-15
        ref = np.zeros(4)
        mujoco.mju_mat2Quat(ref, R.ravel())
        np.testing.assert_allclose(q * np.sign(q @ ref), ref, atol=1e-14)  # q, −q: one R
        np.testing.assert_allclose(matrix_from_quat_wxyz(q), R, atol=1e-14)


def test_quat_from_euler_zyx_matches_scipy_and_the_matrix() -> None:
    rng = np.random.default_rng(6)
    for _ in range(200):
        theta = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        q = quat_wxyz_from_euler_zyx(theta)
        ref = Rotation.from_euler("ZYX", theta[::-1]).as_quat(scalar_first=True)
        np.testing.assert_allclose(q * np.sign(q @ ref), ref, atol=1e-15)
        np.testing.assert_allclose(
            matrix_from_quat_wxyz(q), matrix_from_euler_zyx(theta), atol=1e-14
        )


def test_omega_body_from_euler_rates_matches_finite_differences() -> None:
    """ω̂_body = Rᵀ Ṙ for R(t) = R(Θ + t Θ̇), by central differences (and stacks)."""
    rng = np.random.default_rng(7)
    thetas = rng.uniform([-3.0, -1.4, -3.0], [3.0, 1.4, 3.0], size=(20, 3))
    rates = rng.normal(size=(20, 3))
    stacked = omega_body_from_euler_zyx_rates(thetas, rates)
    h = 1e-6
    for th, dth, w in zip(thetas, rates, stacked, strict=True):
        R = matrix_from_euler_zyx(th)
        dR = (matrix_from_euler_zyx(th + h * dth) - matrix_from_euler_zyx(th - h * dth)) / (2 * h)
        np.testing.assert_allclose(w, so3.vee(R.T @ dR), atol=1e-8)
        np.testing.assert_array_equal(omega_body_from_euler_zyx_rates(th, dth), w)
