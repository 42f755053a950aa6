"""Noise-free behaviour against independent references.

* Perfect sensors: the truth is integrated by ``inekf_sim.exact_step`` (scipy rotations and
  Gauss-Legendre quadrature, not the filter's Γ functions) from the same piecewise-constant
  readings, so the filter's exact discretisation must agree to rounding error.
* Log-linearity (Barrau & Bonnabel 2017): for these group-affine dynamics the right-invariant
  error obeys ``xi_k = exp(A t_k) xi_0`` *exactly*, not only to first order, so the residual
  must be at rounding level for small and large ``xi_0`` alike (which is stronger than the
  ``O(|xi_0|^2)`` bound). ``exp(A t)`` comes from ``scipy.linalg.expm``.
* The bias columns of ``Phi`` are checked against central finite differences of the
  nonlinear error with respect to the initial bias error.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from stepstone.estimation import BaseEstimate, ImuSample, InEKFConfig, InvariantEKF, LegMeasurement
from stepstone.geometry import sek3_exp, sek3_inverse, sek3_log
from stepstone.geometry.so3 import hat
from tests.estimation.inekf_sim import (
    FEET_BODY,
    G_WORLD,
    Trajectory,
    rotation_error,
    simulate_truth,
    state_matrix,
    trot_contacts,
)

QUIET = InEKFConfig(
    gyro_noise_density=0.0,
    accel_noise_density=0.0,
    gyro_bias_random_walk=0.0,
    accel_bias_random_walk=0.0,
    foot_slip_noise_density=0.0,
)


@pytest.fixture(scope="module")
def fast_truth() -> Trajectory:
    """2 s at 1 kHz of a lively motion (up to ~0.3 rad/s, ~0.5 m/s^2 oscillations)."""
    return simulate_truth(2.0, 1e-3)


def _estimate_matrix(ekf: InvariantEKF) -> np.ndarray:
    e = ekf.estimate()
    return state_matrix(e.R_world_body, e.v_world, e.p_world)


def _start(cfg: InEKFConfig, x0: np.ndarray, cov: np.ndarray) -> InvariantEKF:
    return InvariantEKF(cfg, BaseEstimate(x0[:3, :3], x0[:3, 3], x0[:3, 4], cov))


@pytest.mark.parametrize("estimate_bias", [True, False])
def test_perfect_sensors_reproduce_the_true_state(
    fast_truth: Trajectory, estimate_bias: bool
) -> None:
    traj = fast_truth
    cfg = InEKFConfig(estimate_bias=estimate_bias)  # default noise, but the data are perfect
    x0 = state_matrix(traj.R[0], traj.v[0], traj.p[0])
    ekf = _start(cfg, x0, cfg.initial_covariance())
    feet_world = np.zeros((4, 3))
    in_contact = np.zeros(4, dtype=bool)
    switches, worst = 0, np.zeros(4)
    for k in range(traj.omega.shape[0]):
        ekf.propagate(ImuSample(traj.omega[k], traj.accel[k], traj.dt))
        r, p = traj.R[k + 1], traj.p[k + 1]
        contact = trot_contacts((k + 1) * traj.dt)
        touchdown = contact & ~in_contact
        feet_world[touchdown] = p + FEET_BODY[touchdown] @ r.T
        switches += int(np.any(contact != in_contact))
        in_contact = contact
        ekf.correct(LegMeasurement(contact, (feet_world - p) @ r))  # rows: R^T (d - p)
        e = ekf.estimate()
        feet_err = np.abs(ekf.foot_positions_world - feet_world[list(ekf.feet_in_state)]).max()
        worst = np.maximum(
            worst,
            [
                rotation_error(e.R_world_body, r),
                np.abs(e.v_world - traj.v[k + 1]).max(),
                np.abs(e.p_world - p).max(),
                feet_err,
            ],
        )
    assert switches >= 10
    assert np.abs(traj.p[-1] - traj.p[0])[0] > 0.9  # it really went somewhere (~1 m)
    # Exact discretisation: only rounding error remains (observed ~1e-14).
    assert worst.max() < 1e-10, worst
    if estimate_bias:
        e = ekf.estimate()
        assert np.abs(e.bias_gyro).max() < 1e-10 and np.abs(e.bias_accel).max() < 1e-10


def _nav_matrix_a() -> np.ndarray:
    a = np.zeros((9, 9))
    a[3:6, 0:3] = hat(G_WORLD)
    a[6:9, 3:6] = np.eye(3)
    return a


@pytest.mark.parametrize("size", [1e-3, 1e-1])
def test_error_propagation_is_log_linear(fast_truth: Trajectory, size: float) -> None:
    traj = fast_truth
    cfg = InEKFConfig(**{**QUIET.__dict__, "estimate_bias": False})
    rng = np.random.default_rng(7)
    xi0 = rng.normal(size=9)
    xi0 *= size / np.linalg.norm(xi0)
    x0 = state_matrix(traj.R[0], traj.v[0], traj.p[0])
    p0 = cfg.initial_covariance()
    ekf = _start(cfg, sek3_exp(xi0) @ x0, p0)  # X_hat = exp(xi0) X
    a = _nav_matrix_a()
    residuals = []
    for k in range(traj.omega.shape[0]):
        ekf.propagate(ImuSample(traj.omega[k], traj.accel[k], traj.dt))
        if (k + 1) % 250 == 0:
            t = (k + 1) * traj.dt
            x = state_matrix(traj.R[k + 1], traj.v[k + 1], traj.p[k + 1])
            xi = sek3_log(_estimate_matrix(ekf) @ sek3_inverse(x))
            phi = expm(a * t)
            residuals.append(np.linalg.norm(xi - phi @ xi0) / size)
            # The covariance is propagated with the same Phi (no process noise here).
            np.testing.assert_allclose(ekf.estimate().covariance, phi @ p0 @ phi.T, atol=1e-12)
    # Exact log-linearity: relative residual at rounding level; a first-order-only scheme
    # would leave ~|xi0| here (1e-3 and 1e-1), far above the bound.
    assert max(residuals) < 1e-8, residuals


def test_bias_columns_of_phi_match_finite_differences(fast_truth: Trajectory) -> None:
    """With only a bias prior (nav prior 0, no process noise), P_nav(t) = J J^T where
    J = d xi(t) / d zeta(0); J is taken by central differences of the nonlinear error."""
    traj = fast_truth
    n_steps = 1000  # 1 s
    x0 = state_matrix(traj.R[0], traj.v[0], traj.p[0])
    cfg = InEKFConfig(
        **{**QUIET.__dict__, "initial_gyro_bias_std": 1.0, "initial_accel_bias_std": 1.0}
    )

    def run(bias_error: np.ndarray) -> InvariantEKF:
        ekf = InvariantEKF(
            cfg,
            BaseEstimate(
                x0[:3, :3],
                x0[:3, 3],
                x0[:3, 4],
                np.zeros((9, 9)),
                bias_gyro=bias_error[:3],
                bias_accel=bias_error[3:],
            ),
        )
        for k in range(n_steps):
            ekf.propagate(ImuSample(traj.omega[k], traj.accel[k], traj.dt))
        return ekf

    x_end = state_matrix(traj.R[n_steps], traj.v[n_steps], traj.p[n_steps])
    eps = 1e-5
    jac = np.zeros((9, 6))
    for j in range(6):
        step = np.zeros(6)
        step[j] = eps
        xi_plus = sek3_log(_estimate_matrix(run(step)) @ sek3_inverse(x_end))
        xi_minus = sek3_log(_estimate_matrix(run(-step)) @ sek3_inverse(x_end))
        jac[:, j] = (xi_plus - xi_minus) / (2.0 * eps)
    full = run(np.zeros(6)).full_covariance
    # Cross-covariance E[xi zeta^T] = J Σ_b = J (sign-sensitive), and P_nav = J J^T.
    scale = np.linalg.norm(jac)
    rel_cross = np.linalg.norm(full[:9, 9:15] - jac) / scale
    rel_nav = np.linalg.norm(full[:9, :9] - jac @ jac.T) / np.linalg.norm(jac @ jac.T)
    # Phi freezes A at the start of each 1 ms step: a relative error of O(|w| dt) remains.
    assert rel_cross < 1e-3, rel_cross
    assert rel_nav < 1e-3, rel_nav
