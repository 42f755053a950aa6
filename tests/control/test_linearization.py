"""Variation-based linearization against central finite differences of the nonlinear
discrete map on the manifold, the paper's form against the exact one, and error maps."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from scipy.spatial.transform import Rotation

from stepstone.control.linearization import (
    error_state,
    error_state_log,
    linearize,
    linearize_horizon,
    reference_residual,
    retract,
    rotation_blocks,
)
from stepstone.control.rigid_body import RigidBodyParams, RigidBodyState, step_variational
from stepstone.errors import ConfigError
from stepstone.geometry import so3
from stepstone.robot.single_body import a1_single_body

FloatArray = npt.NDArray[np.float64]

A1_INERTIA = np.diag([0.0168, 0.0566, 0.0647])  # kg·m²
PARAMS = RigidBodyParams(12.45, A1_INERTIA)
DIRECTION = np.array([1.0, 3.0, 0.5]) / np.linalg.norm([1.0, 3.0, 0.5])


def _ref(rng: np.random.Generator, omega_norm: float) -> RigidBodyState:
    w = rng.normal(size=3)
    return RigidBodyState(
        rng.normal(size=3),
        rng.normal(size=3),
        Rotation.random(random_state=rng).as_matrix(),
        omega_norm * w / max(float(np.linalg.norm(w)), 1e-300),
    )


def _params_random(rng: np.random.Generator) -> RigidBodyParams:
    Q = Rotation.random(random_state=rng).as_matrix()  # a full, non-diagonal inertia
    return RigidBodyParams(float(rng.uniform(1, 20)), Q @ np.diag(rng.uniform(0.01, 0.1, 3)) @ Q.T)


def _error_map(
    params: RigidBodyParams,
    ref: RigidBodyState,
    f_ref: FloatArray,
    tau_ref: FloatArray,
    dt: float,
    dx: FloatArray,
    du: FloatArray,
) -> FloatArray:
    """The nonlinear one-step error map, built here from so3.exp/log and step_variational
    only: perturb on the manifold, propagate both, map back about the propagated reference."""
    x = RigidBodyState(
        ref.p_world + dx[0:3],
        ref.v_world + dx[3:6],
        ref.R_world_body @ so3.exp(dx[6:9]),
        ref.omega_body + dx[9:12],
    )
    r1 = step_variational(params, ref, f_ref, tau_ref, dt)
    x1 = step_variational(params, x, f_ref + du[0:3], tau_ref + du[3:6], dt)
    return np.concatenate(
        [
            x1.p_world - r1.p_world,
            x1.v_world - r1.v_world,
            so3.log(r1.R_world_body.T @ x1.R_world_body),
            x1.omega_body - r1.omega_body,
        ]
    )


def _fd_jacobians(
    params: RigidBodyParams, ref: RigidBodyState, dt: float, eps: float, seed: int
) -> tuple[FloatArray, FloatArray]:
    rng = np.random.default_rng(seed)
    f_ref, tau_ref = rng.normal(size=3) * 50.0, rng.normal(size=3)
    A, B = np.empty((12, 12)), np.empty((12, 6))
    z12, z6 = np.zeros(12), np.zeros(6)
    for j in range(12):
        e = eps * np.eye(12)[j]
        plus = _error_map(params, ref, f_ref, tau_ref, dt, e, z6)
        A[:, j] = (plus - _error_map(params, ref, f_ref, tau_ref, dt, -e, z6)) / (2 * eps)
    for j in range(6):
        e = eps * np.eye(6)[j]
        plus = _error_map(params, ref, f_ref, tau_ref, dt, z12, e)
        B[:, j] = (plus - _error_map(params, ref, f_ref, tau_ref, dt, z12, -e)) / (2 * eps)
    return A, B


@pytest.mark.parametrize("omega_norm", [0.0, 0.5, 3.0, 6.0])
@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_exact_form_matches_finite_differences_to_second_order(
    omega_norm: float, dt: float
) -> None:
    rng = np.random.default_rng(int(100 * omega_norm + 1000 * dt))
    for trial in range(3):
        params = PARAMS if trial == 0 else _params_random(rng)
        ref = _ref(rng, omega_norm)
        A, B = linearize(params, ref, dt, form="exact")
        errors = []
        for eps in (1e-1, 1e-2):
            A_fd, B_fd = _fd_jacobians(params, ref, dt, eps, seed=trial)
            errors.append(max(np.abs(A_fd - A).max(), np.abs(B_fd - B).max()))
        assert errors[1] < 1e-2 * 1e-2**2  # error < C ε² (C measured ≤ 2e-3)
        if errors[0] > 1e-9:  # truncation-dominated (all but ωᵈ = 0 with diagonal I):
            assert 70.0 < errors[0] / errors[1] < 130.0
        if omega_norm >= 3.0 and dt == 0.05:  # the paper's form fails the same check
            A_paper, _ = linearize(params, ref, dt, form="paper")
            A_fd, _ = _fd_jacobians(params, ref, dt, 1e-2, seed=trial)
            assert np.abs(A_fd - A_paper).max() > 100 * errors[1]


def test_structure_and_identity_with_left_jacobian() -> None:
    """Block structure, and exact = paper with J_l(Δt ωᵈ) in place of the identity."""
    rng = np.random.default_rng(20)
    for _ in range(20):
        params, ref, dt = _params_random(rng), _ref(rng, rng.uniform(0, 8)), rng.uniform(0.001, 0.1)
        A, B = linearize(params, ref, dt, form="exact")
        assert A.shape == (12, 12) and B.shape == (12, 6)
        inertia, Iinv, w = params.inertia_body, np.linalg.inv(params.inertia_body), ref.omega_body
        dRt, J_l = so3.exp(dt * w).T, so3.left_jacobian(dt * w)
        expected = np.eye(12)
        expected[0:3, 3:6] = dt * np.eye(3)
        expected[6:9, 6:9] = dRt
        expected[6:9, 9:12] = dt * dRt @ J_l
        expected[9:12, 9:12] = Iinv @ dRt @ (dt * so3.hat(inertia @ w) @ J_l + inertia)
        np.testing.assert_allclose(A, expected, rtol=0, atol=1e-12)
        expected_B = np.zeros((12, 6))
        expected_B[3:6, 0:3] = dt / params.mass_kg * np.eye(3)
        expected_B[9:12, 3:6] = dt * Iinv
        np.testing.assert_allclose(B, expected_B, rtol=0, atol=1e-12)
        _, B_paper = linearize(params, ref, dt, form="paper")
        np.testing.assert_array_equal(B_paper, B)


def test_paper_and_exact_coincide_at_zero_angular_velocity() -> None:
    rng = np.random.default_rng(21)
    for _ in range(20):
        params, ref, dt = _params_random(rng), _ref(rng, 0.0), rng.uniform(0.001, 0.1)
        A, B = linearize(params, ref, dt, form="exact")
        A_p, B_p = linearize(params, ref, dt, form="paper")
        np.testing.assert_allclose(A_p, A, rtol=0, atol=1e-12)
        np.testing.assert_allclose(B_p, B, rtol=0, atol=1e-12)


def _blocks_difference(omega: FloatArray, dt: float) -> tuple[float, float, float]:
    ref = RigidBodyState(np.zeros(3), np.zeros(3), np.eye(3), omega)
    A, _ = linearize(PARAMS, ref, dt, form="exact")
    A_p, _ = linearize(PARAMS, ref, dt, form="paper")
    D = np.abs(A_p - A)
    return float(D[6:9].max()), float(D[9:12].max()), float(D.max() / np.abs(A).max())


def test_paper_form_differs_by_first_order_in_dt_omega() -> None:
    """η row: ≈ ½Δt²|ωᵈ| (linear in ωᵈ); ω row: O(Δt²|ωᵈ|²) (quadratic)."""
    dt = 0.05
    small = [_blocks_difference(s * DIRECTION, dt) for s in (0.01, 0.02)]
    assert small[1][0] / small[0][0] == pytest.approx(2.0, rel=1e-3)  # linear
    assert small[1][1] / small[0][1] == pytest.approx(4.0, rel=1e-3)  # quadratic
    assert small[0][0] == pytest.approx(0.5 * dt**2 * 0.01 * DIRECTION.max(), rel=1e-3)
    _, _, rel = _blocks_difference(3.0 * DIRECTION, dt)
    assert 0.01 < rel < 0.06  # measured 3.3 % of the largest entry of A at |ωᵈ| = 3 rad/s
    halves = _blocks_difference(3.0 * DIRECTION, dt / 2)
    assert halves[2] < 0.5 * rel  # shrinks with Δt as well


def test_linear_model_predicts_a_horizon_to_second_order() -> None:
    """Over a 10-step reference (dt 0.05, |ω| ≈ 3), the stacked exact A, B predict the
    nonlinear error in log coordinates to O(ε²); the paper's form to O(ε Δt|ω|)."""
    rng = np.random.default_rng(22)
    dt, n = 0.05, 10
    refs = [RigidBodyState(np.zeros(3), np.array([0.5, 0, 0]), np.eye(3), 3.0 * DIRECTION)]
    wrenches = [
        (rng.normal(size=3) * 20 + [0, 0, 122.0], rng.normal(size=3) * 0.2) for _ in range(n)
    ]
    for f, tau in wrenches:
        refs.append(step_variational(PARAMS, refs[-1], f, tau, dt))
    A, B = linearize_horizon(PARAMS, refs[:n], dt, form="exact")
    A_p, B_p = linearize_horizon(PARAMS, refs[:n], dt, form="paper")
    assert A.shape == (n, 12, 12) and B.shape == (n, 12, 6)
    dx0, dus = rng.normal(size=12), rng.normal(size=(n, 6)) * [5, 5, 5, 0.05, 0.05, 0.05]
    errors, errors_paper = [], []
    for eps in (1e-2, 1e-3):
        x = retract(refs[0], eps * dx0)
        lin, lin_p = eps * dx0, eps * dx0
        for k, (f, tau) in enumerate(wrenches):
            x = step_variational(PARAMS, x, f + eps * dus[k, :3], tau + eps * dus[k, 3:], dt)
            lin, lin_p = (
                A[k] @ lin + B[k] @ (eps * dus[k]),
                A_p[k] @ lin_p + B_p[k] @ (eps * dus[k]),
            )
        truth = error_state_log(x, refs[n])
        errors.append(np.abs(truth - lin).max())
        errors_paper.append(np.abs(truth - lin_p).max())
    assert errors[0] / errors[1] > 50.0  # second order
    assert errors_paper[0] / errors_paper[1] < 20.0  # first order: the model error dominates
    assert errors_paper[1] > 10 * errors[1]


def test_error_state_is_the_papers_approximation() -> None:
    rng = np.random.default_rng(23)
    for _ in range(50):
        ref = _ref(rng, rng.uniform(0, 6))
        np.testing.assert_allclose(error_state(ref, ref), np.zeros(12), rtol=0, atol=1e-14)
        eta = rng.normal(size=3) * rng.uniform(0.01, 1.0)
        delta = np.concatenate([rng.normal(size=3), rng.normal(size=3), eta, rng.normal(size=3)])
        x = retract(ref, delta)
        np.testing.assert_allclose(error_state_log(x, ref), delta, rtol=0, atol=1e-13)
        e = error_state(x, ref)
        np.testing.assert_allclose(e[0:6], delta[0:6], rtol=0, atol=1e-14)
        theta = float(np.linalg.norm(eta))  # ½(RᵈᵀR − RᵀRᵈ)^∨ = (sin θ/θ) η exactly
        np.testing.assert_allclose(e[6:9], math.sin(theta) / theta * eta, rtol=0, atol=1e-14)
        # ω − RᵀRᵈωᵈ = exp(−η̂)… : transported, = δω + η × ωᵈ to first order, not δω
        transported = delta[9:12] + ref.omega_body - so3.exp(-eta) @ ref.omega_body
        np.testing.assert_allclose(e[9:12], transported, rtol=0, atol=1e-13)
    ref, eps = _ref(rng, 3.0), 1e-4
    delta = eps * rng.normal(size=12)
    e = error_state(retract(ref, delta), ref)
    first_order = delta[9:12] + np.cross(delta[6:9], ref.omega_body)
    assert np.abs(e[9:12] - first_order).max() < 10 * eps**2
    assert np.abs(e[9:12] - delta[9:12]).max() > 0.1 * eps


def test_reference_residual() -> None:
    rng = np.random.default_rng(24)
    ref = _ref(rng, 3.0)
    f, tau = rng.normal(size=3) * 30, rng.normal(size=3)
    nxt = step_variational(PARAMS, ref, f, tau, 0.05)
    np.testing.assert_allclose(
        reference_residual(PARAMS, ref, nxt, f, tau, 0.05), np.zeros(12), rtol=0, atol=1e-14
    )
    offset = rng.normal(size=12) * 0.01
    shifted = retract(nxt, -offset)
    residual = reference_residual(PARAMS, ref, shifted, f, tau, 0.05)
    np.testing.assert_allclose(residual, offset, rtol=0, atol=1e-13)


def test_bad_inputs_raise() -> None:
    ref = RigidBodyState(np.zeros(3), np.zeros(3), np.eye(3), np.ones(3))
    with pytest.raises(ConfigError, match="form"):
        linearize(PARAMS, ref, 0.05, form="jacobian")
    with pytest.raises(ConfigError, match="form"):
        linearize_horizon(PARAMS, [ref], 0.05, form="Exact")
    for dt in (0.0, -0.05, math.nan):
        with pytest.raises(ConfigError, match="dt_s"):
            linearize(PARAMS, ref, dt)
    with pytest.raises(ConfigError, match="ref_states"):
        linearize_horizon(PARAMS, [], 0.05)
    with pytest.raises(ConfigError, match="delta"):
        retract(ref, np.zeros(11))
    with pytest.raises(ConfigError, match="delta"):
        retract(ref, np.full(12, np.nan))


@pytest.mark.parametrize("form", ["exact", "paper"])
def test_rotation_blocks_equal_the_linearization(form: str) -> None:
    """The MPC's vectorised rotation blocks (geometry.so3_batch) against linearize (so3)."""
    params = a1_single_body().params
    omega = np.random.default_rng(1).normal(scale=2.0, size=(8, 3))
    blocks, dR = rotation_blocks(params, omega, 0.05, form)
    for k, w in enumerate(omega):
        A, _ = linearize(params, RigidBodyState(np.zeros(3), np.zeros(3), np.eye(3), w), 0.05, form)
        np.testing.assert_allclose(blocks[k], A[6:12, 6:12], atol=1e-14)
        np.testing.assert_allclose(dR[k], so3.exp(0.05 * w), atol=1e-15)
