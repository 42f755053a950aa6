"""ZYX-Euler coordinates against MuJoCo's Euler conversion, rotation kinematics and mj_inverse."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from stepstone.robot import a1
from stepstone.trajopt import EulerDynamics, a1_euler_dynamics
from stepstone.trajopt.euler import euler_rate_matrix
from tests.trajopt.mj_reference import FOOT_SITE_NAMES, forward, robot_model


@pytest.fixture(scope="module")
def edyn() -> EulerDynamics:
    return a1_euler_dynamics()


def _random_euler_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    theta = rng.uniform([-np.pi, -1.3, -np.pi], [np.pi, 1.3, np.pi])  # away from θ = ±π/2
    lo, hi = a1.JOINT_RANGES_RAD[:, 0], a1.JOINT_RANGES_RAD[:, 1]
    q = np.concatenate([rng.normal(size=3), theta, rng.uniform(lo, hi)])
    dq = np.concatenate([rng.normal(size=3), 2 * rng.normal(size=3), 10 * rng.normal(size=12)])
    return q, dq


def _rotation(theta: np.ndarray) -> np.ndarray:
    """Independent reference: MuJoCo's extrinsic X-Y-Z Euler = Rz(ψ) Ry(θ) Rx(φ)."""
    quat, mat = np.zeros(4), np.zeros(9)
    mujoco.mju_euler2Quat(quat, theta, "XYZ")
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


def test_quaternion_matches_mujoco_euler2quat(edyn: EulerDynamics) -> None:
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, _ = _random_euler_state(rng)
        ref = np.zeros(4)
        mujoco.mju_euler2Quat(ref, q[3:6], "XYZ")
        ours = np.array(edyn.qpos(q)).ravel()[3:7]
        assert min(np.abs(ours - ref).max(), np.abs(ours + ref).max()) < 1e-14


def test_rate_matrix_gives_body_angular_velocity() -> None:
    """R^T Ṙ = [E Θ̇]× by central differences of MuJoCo's rotation."""
    rng, h = np.random.default_rng(12), 1e-6
    for _ in range(10):
        q, dq = _random_euler_state(rng)
        th, dth = q[3:6], dq[3:6]
        r_dot = (_rotation(th + h * dth) - _rotation(th - h * dth)) / (2 * h)
        w_hat = _rotation(th).T @ r_dot
        omega = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        np.testing.assert_allclose(np.array(euler_rate_matrix(th)) @ dth, omega, atol=1e-8)


def test_euler_dynamics_match_mj_inverse(edyn: EulerDynamics) -> None:
    """D_e q̈ + b_e = Tᵀ (MuJoCo's inverse dynamics at ν = T q̇, ν̇ = T q̈ + Ṫ q̇ by FD)."""
    model = robot_model(no_constraints=True)
    model.dof_damping[:] = 0.0
    rng, h = np.random.default_rng(13), 1e-6
    for _ in range(8):
        q, dq = _random_euler_state(rng)
        ddq = 10 * rng.normal(size=18)
        nu = np.array(edyn.qvel(q, dq)).ravel()
        nu_dot = (
            np.array(edyn.qvel(q + h * dq, dq + h * ddq))
            - np.array(edyn.qvel(q - h * dq, dq - h * ddq))
        ).ravel() / (2 * h)
        data = mujoco.MjData(model)
        data.qpos[:] = np.array(edyn.qpos(q)).ravel()
        data.qvel[:], data.qacc[:] = nu, nu_dot
        mujoco.mj_inverse(model, data)
        ref = np.array(edyn.velocity_map(q)).T @ data.qfrc_inverse
        ours = np.array(edyn.mass_matrix(q)) @ ddq + np.array(edyn.bias_forces(q, dq)).ravel()
        np.testing.assert_allclose(ours, ref, atol=1e-6 * max(1.0, np.abs(ref).max()))


def _feet_along(
    edyn: EulerDynamics,
    model: mujoco.MjModel,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    t: float,
) -> np.ndarray:
    """MuJoCo's foot-site positions (3×4) at q(t) = q + t q̇ + ½ t² q̈."""
    qpos = np.array(edyn.qpos(q + t * dq + 0.5 * t * t * ddq)).ravel()
    sites = [model.site(s).id for s in FOOT_SITE_NAMES]
    return forward(model, qpos).site_xpos[sites].T.copy()


def test_euler_feet_match_mujoco_site_motion(edyn: EulerDynamics) -> None:
    """ṗ = J_e q̇ and p̈ = J_e q̈ + J̇_e q̇ against differences of site_xpos along q(t)."""
    model = robot_model()
    rng, h, hv = np.random.default_rng(14), 1e-4, 1e-6
    for _ in range(5):
        q, dq = _random_euler_state(rng)
        ddq = rng.normal(size=18)
        p_m, p_0, p_p = (_feet_along(edyn, model, q, dq, ddq, t) for t in (-h, 0.0, h))
        np.testing.assert_allclose(np.array(edyn.foot_positions(q)), p_0, atol=1e-12)
        vel = np.column_stack([np.array(J) @ dq for J in edyn.foot_jacobians(q)])
        acc = np.column_stack([np.array(J) @ ddq for J in edyn.foot_jacobians(q)])
        acc += np.array(edyn.foot_jacobian_dot_times_v(q, dq))
        vel_fd = _feet_along(edyn, model, q, dq, ddq, hv) - _feet_along(
            edyn, model, q, dq, ddq, -hv
        )
        np.testing.assert_allclose(vel, vel_fd / (2 * hv), atol=1e-7 * max(1.0, np.abs(vel).max()))
        acc_fd = (p_p - 2 * p_0 + p_m) / h**2
        np.testing.assert_allclose(acc, acc_fd, atol=2e-5 * max(1.0, np.abs(acc).max()))
