"""Discrete rigid-body model: closed-form translation, SO(3) preservation, conserved
quantities against explicit Euler and the implicit LGVI, reference wrench, validation."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from scipy.spatial.transform import Rotation

from stepstone.control.rigid_body import (
    RigidBodyParams,
    RigidBodyState,
    angular_momentum_body,
    reference_wrench,
    rotational_kinetic_energy,
    step_explicit_euler,
    step_lie_group_variational,
    step_variational,
)
from stepstone.errors import ConfigError
from stepstone.geometry import so3

FloatArray = npt.NDArray[np.float64]

A1_INERTIA = np.diag([0.0168, 0.0566, 0.0647])  # kg·m², A1-like trunk
A1_MASS = 12.45  # kg
OMEGA0 = np.array([1.0, 3.0, 0.5])  # rad/s, mostly about the (unstable) intermediate axis
ZERO = np.zeros(3)


def _params(gravity: FloatArray | None = None) -> RigidBodyParams:
    if gravity is None:
        return RigidBodyParams(A1_MASS, A1_INERTIA)
    return RigidBodyParams(A1_MASS, A1_INERTIA, gravity)


def _random_state(rng: np.random.Generator, omega_norm: float = 2.0) -> RigidBodyState:
    w = rng.normal(size=3)
    return RigidBodyState(
        rng.normal(size=3),
        rng.normal(size=3),
        Rotation.random(random_state=rng).as_matrix(),
        omega_norm * w / np.linalg.norm(w),
    )


def _spin(omega: FloatArray = OMEGA0) -> RigidBodyState:
    return RigidBodyState(ZERO, ZERO, np.eye(3), omega)


def _energy_and_momentum(
    step: object, params: RigidBodyParams, dt: float, n: int
) -> tuple[FloatArray, FloatArray]:
    """Relative errors of ½ωᵀIω and |Iω| over n torque-free steps of ``step``."""
    assert callable(step)
    state = _spin()
    e0 = rotational_kinetic_energy(params, state)
    l0 = float(np.linalg.norm(angular_momentum_body(params, state)))
    energy, momentum = np.empty(n), np.empty(n)
    for k in range(n):
        state = step(params, state, ZERO, ZERO, dt)
        energy[k] = rotational_kinetic_energy(params, state) / e0 - 1.0
        momentum[k] = float(np.linalg.norm(angular_momentum_body(params, state))) / l0 - 1.0
    return energy, momentum


def test_gravity_points_down_and_translation_matches_closed_form() -> None:
    params = _params()
    assert params.gravity_world[2] == pytest.approx(-9.81)
    rng = np.random.default_rng(10)
    s0 = _random_state(rng)
    f = rng.normal(size=3) * 30.0
    dt, n = 0.05, 40
    s = s0
    for _ in range(n):
        s = step_variational(params, s, f, ZERO, dt)
    acc = params.gravity_world + f / A1_MASS
    # explicit in position: p_n = p_0 + n Δt v_0 + Δt² a n(n−1)/2
    np.testing.assert_allclose(s.v_world, s0.v_world + n * dt * acc, rtol=0, atol=1e-12)
    expected_p = s0.p_world + n * dt * s0.v_world + dt**2 * acc * n * (n - 1) / 2
    np.testing.assert_allclose(s.p_world, expected_p, rtol=0, atol=1e-12)
    hover = step_variational(params, _spin(ZERO), -A1_MASS * params.gravity_world, ZERO, dt)
    np.testing.assert_allclose(hover.v_world, ZERO, rtol=0, atol=1e-15)


def test_rotation_stays_on_so3_over_1e4_steps() -> None:
    params = _params()
    rng = np.random.default_rng(11)
    s = _random_state(rng, omega_norm=3.0)
    s_euler = s
    dt = 0.01
    worst = 0.0
    for k in range(10_000):
        tau = rng.normal(size=3) * 0.05
        s = step_variational(params, s, ZERO, tau, dt)
        if k < 200:
            s_euler = step_explicit_euler(params, s_euler, ZERO, tau, dt)
        if k % 100 == 0 or k == 9_999:
            R = s.R_world_body
            worst = max(worst, np.abs(R.T @ R - np.eye(3)).max(), abs(np.linalg.det(R) - 1.0))
    assert worst < 1e-10
    assert np.linalg.norm(s.omega_body) > 0.5  # the body really kept spinning
    R = s_euler.R_world_body  # the check can fail: explicit Euler leaves SO(3) fast
    assert np.abs(R.T @ R - np.eye(3)).max() > 1e-2


@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_paper_model_conserves_momentum_magnitude_exactly(dt: float) -> None:
    params = _params()
    _, momentum = _energy_and_momentum(step_variational, params, dt, 10_000)
    assert np.abs(momentum).max() < 1e-12
    _, momentum_euler = _energy_and_momentum(step_explicit_euler, params, dt, 200)
    assert momentum_euler[-1] > 1e-3  # Euler's |Iω| grows


@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_lie_group_variational_integrator_conserves_energy_euler_drifts(dt: float) -> None:
    """The implicit LGVI keeps ½ωᵀIω and |Iω| to rounding; explicit Euler's energy grows
    monotonically without bound (it overflows at Δt = 0.05, so compare early windows)."""
    params = _params()
    energy, momentum = _energy_and_momentum(step_lie_group_variational, params, dt, 10_000)
    assert np.abs(energy).max() < 1e-10
    assert np.abs(momentum).max() < 1e-12
    n_euler = 2_000 if dt == 0.01 else 100
    energy_euler, _ = _energy_and_momentum(step_explicit_euler, params, dt, n_euler)
    assert np.all(np.diff(energy_euler) > 0.0)  # growing, every step
    assert energy_euler[-1] > 1e-2
    assert energy_euler[-1] > 1e6 * np.abs(energy).max()


@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_paper_model_energy_drift_is_second_order_like_euler_but_bounded(dt: float) -> None:
    """Finding, not a wish: the paper's explicit ΔR = exp(Δt ω̂) does not conserve energy.

    Per step ½ωᵀIω grows by ½Δt² |ω × Iω|²_{I⁻¹} + O(Δt³) — the same leading term as
    explicit Euler — monotonically, until the body spins about its minor axis. Because
    |Iω| is conserved, the energy stays below |Iω|²/(2 I_min); Euler's does not.
    """
    params = _params()
    s = _spin()
    w, L = s.omega_body, A1_INERTIA @ s.omega_body
    e0 = rotational_kinetic_energy(params, s)
    predicted = 0.5 * dt**2 * float(np.cross(w, L) @ np.linalg.solve(A1_INERTIA, np.cross(w, L)))
    de_euler = rotational_kinetic_energy(params, step_explicit_euler(params, s, ZERO, ZERO, dt))
    assert de_euler - e0 == pytest.approx(predicted, rel=1e-9)  # exact for Euler
    de_paper = rotational_kinetic_energy(params, step_variational(params, s, ZERO, ZERO, dt))
    assert de_paper - e0 == pytest.approx(predicted, rel=dt * float(np.linalg.norm(w)))
    energy, _ = _energy_and_momentum(step_variational, params, dt, 10_000)
    assert np.all(np.diff(energy) > -1e-12)  # never decreases
    bound = float(L @ L) / (2 * A1_INERTIA[0, 0]) / e0 - 1.0
    assert energy[-1] > 0.5 * bound  # it really drifts (≫ "a few %")
    assert energy.max() <= bound + 1e-9
    n_euler = 10_000 if dt == 0.01 else 400
    energy_euler, _ = _energy_and_momentum(step_explicit_euler, params, dt, n_euler)
    assert energy_euler[-1] > 2.0 * bound  # Euler passes the bound the sphere imposes


def test_lgvi_solves_the_implicit_equation_and_matches_paper_model_to_first_order() -> None:
    params = _params()
    rng = np.random.default_rng(12)
    J_d = 0.5 * np.trace(A1_INERTIA) * np.eye(3) - A1_INERTIA
    for _ in range(20):
        s = _random_state(rng, omega_norm=rng.uniform(0.1, 8.0))
        dt = float(rng.uniform(0.005, 0.05))
        s1 = step_lie_group_variational(params, s, ZERO, ZERO, dt)
        F = s.R_world_body.T @ s1.R_world_body
        lhs = dt * so3.hat(A1_INERTIA @ s.omega_body)
        np.testing.assert_allclose(F @ J_d - J_d @ F.T, lhs, rtol=0, atol=1e-15)
        s2 = step_variational(params, s, ZERO, ZERO, dt)
        gap = np.abs(s2.R_world_body - s1.R_world_body).max()
        assert gap < (dt * np.linalg.norm(s.omega_body)) ** 2  # F = exp(Δt ω̂) + O(Δt²)


def test_reference_wrench_reproduces_next_state() -> None:
    params = _params()
    rng = np.random.default_rng(13)
    for _ in range(50):
        s0 = _random_state(rng, omega_norm=rng.uniform(0.0, 6.0))
        f, tau = rng.normal(size=3) * 50.0, rng.normal(size=3)
        dt = float(rng.uniform(0.01, 0.1))
        s1 = step_variational(params, s0, f, tau, dt)
        f_ref, tau_ref = reference_wrench(params, s0, s1, dt)
        np.testing.assert_allclose(f_ref, f, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tau_ref, tau, rtol=1e-12, atol=1e-12)
        again = step_variational(params, s0, f_ref, tau_ref, dt)
        for a, b in [
            (again.p_world, s1.p_world),
            (again.v_world, s1.v_world),
            (again.R_world_body, s1.R_world_body),
            (again.omega_body, s1.omega_body),
        ]:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    still = _spin(ZERO)  # standing still: f = −m g (= the paper's [m|g|; 0] upward), τ = 0
    f_ref, tau_ref = reference_wrench(params, still, still, 0.05)
    np.testing.assert_allclose(f_ref, [0.0, 0.0, A1_MASS * 9.81], rtol=1e-15)
    np.testing.assert_allclose(tau_ref, ZERO, rtol=0, atol=0)


def test_euler_and_paper_model_agree_to_first_order() -> None:
    params = _params()
    rng = np.random.default_rng(14)
    s = _random_state(rng)
    tau = rng.normal(size=3)
    gaps = []
    for dt in (1e-2, 1e-3):
        a = step_variational(params, s, ZERO, tau, dt)
        b = step_explicit_euler(params, s, ZERO, tau, dt)
        gaps.append(np.abs(a.omega_body - b.omega_body).max())
    assert 50.0 < gaps[0] / gaps[1] < 200.0  # one-step difference is O(Δt²)


@pytest.mark.parametrize(
    ("mass", "inertia", "match"),
    [
        (0.0, A1_INERTIA, "mass_kg"),
        (-1.0, A1_INERTIA, "mass_kg"),
        (math.nan, A1_INERTIA, "mass_kg"),
        (math.inf, A1_INERTIA, "mass_kg"),
        (1.0, np.diag([0.1, -0.1, 0.1]), "positive definite"),
        (1.0, np.zeros((3, 3)), "positive definite"),
        (1.0, np.array([[0.1, 0.05, 0], [0, 0.1, 0], [0, 0, 0.1]]), "symmetric"),
        (1.0, np.eye(2), "inertia_body"),
        (1.0, np.diag([0.1, np.nan, 0.1]), "inertia_body"),
    ],
)
def test_bad_params_raise(mass: float, inertia: FloatArray, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        RigidBodyParams(mass, inertia)


def test_bad_states_inputs_and_dt_raise() -> None:
    with pytest.raises(ConfigError, match="gravity_world"):
        RigidBodyParams(1.0, np.eye(3), np.zeros(2))
    with pytest.raises(ConfigError, match="p_world"):
        RigidBodyState(np.array([0.0, np.nan, 0.0]), ZERO, np.eye(3), ZERO)
    with pytest.raises(ConfigError, match="R_world_body"):
        RigidBodyState(ZERO, ZERO, np.eye(4), ZERO)
    with pytest.raises(ConfigError, match="omega_body"):
        RigidBodyState(ZERO, ZERO, np.eye(3), np.array([np.inf, 0.0, 0.0]))
    params, s = _params(), _spin()
    for dt in (0.0, -0.01, math.nan, math.inf):
        for step in (step_variational, step_explicit_euler, step_lie_group_variational):
            with pytest.raises(ConfigError, match="dt_s"):
                step(params, s, ZERO, ZERO, dt)
        with pytest.raises(ConfigError, match="dt_s"):
            reference_wrench(params, s, s, dt)
    with pytest.raises(ConfigError, match="f_world"):
        step_variational(params, s, np.zeros(2), ZERO, 0.01)
    with pytest.raises(ConfigError, match="tau_body"):
        step_variational(params, s, ZERO, np.array([0.0, 0.0, np.nan]), 0.01)


def test_state_arrays_are_private_read_only_copies() -> None:
    p = np.zeros(3)
    s = RigidBodyState(p, ZERO, np.eye(3), ZERO)
    p[0] = 1.0
    assert s.p_world[0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        s.p_world[0] = 2.0
