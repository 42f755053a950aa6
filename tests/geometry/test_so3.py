"""SO(3) tests against independent references: scipy's Rotation and matrix exponential,
numpy's cross product, exact rational Taylor series, finite differences, and the group
axioms."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import numpy.typing as npt
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from stepstone.errors import ConfigError
from stepstone.geometry import so3

FloatArray = npt.NDArray[np.float64]

# Angles that exercise the series branches, both switches (so3.SHORT_SERIES_BELOW_RAD = 0.01,
# so3.SERIES_BELOW_RAD = 0.1) and the near-π branch.
ANGLES = [0.0, 1e-12, 1e-8, 1e-5, 1e-3, 0.00999, 0.01, 0.01001, 0.05, 0.0999, 0.1, 0.1001]
ANGLES += [0.3, 1.0, 1.5, 1.6, 2.5, 3.0, math.pi - 1e-3, math.pi - 1e-6, math.pi - 1e-9]


def _unit(rng: np.random.Generator) -> FloatArray:
    u = rng.normal(size=3)
    return u / np.linalg.norm(u)


def _samples(seed: int) -> list[FloatArray]:
    """Rotation vectors with every angle of ANGLES along random axes, plus random ones."""
    rng = np.random.default_rng(seed)
    out = [theta * _unit(rng) for theta in ANGLES for _ in range(3)]
    out += [rng.uniform(0.0, math.pi) * _unit(rng) for _ in range(50)]
    return out


def _jr_reference(phi: FloatArray, sign: float) -> FloatArray:
    """∫₀¹ exp(sign · s φ̂) ds (J_r for sign −1, J_l for +1) via a block matrix exponential."""
    big = np.zeros((6, 6))
    big[:3, :3] = sign * np.array(
        [[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]]
    )
    big[:3, 3:] = np.eye(3)
    return np.asarray(scipy.linalg.expm(big)[:3, 3:])


def _is_rotation(R: FloatArray, tol: float) -> bool:
    return bool(np.abs(R.T @ R - np.eye(3)).max() < tol and abs(np.linalg.det(R) - 1.0) < tol)


def test_hat_is_cross_product_and_vee_inverts_it() -> None:
    rng = np.random.default_rng(1)
    for _ in range(100):
        a, b = rng.normal(size=3), rng.normal(size=3)
        A = so3.hat(a)
        np.testing.assert_allclose(A @ b, np.cross(a, b), rtol=0, atol=1e-14)
        np.testing.assert_array_equal(A, -A.T)
        np.testing.assert_allclose(so3.vee(A), a, rtol=0, atol=0)
        M = rng.normal(size=(3, 3))  # vee of a general matrix = vee of its skew part
        np.testing.assert_allclose(so3.hat(so3.vee(M)), 0.5 * (M - M.T), atol=1e-15, rtol=0)


def _exact_coefficients(theta: float) -> list[float]:
    """The four coefficients of so3.coefficients from their Taylor series in exact rational
    arithmetic (40 terms: converged far beyond double precision for θ ≤ 0.5)."""
    t2 = Fraction(theta) ** 2
    return [
        float(sum(Fraction((-1) ** k) * t2**k / math.factorial(2 * k + n) for k in range(40)))
        for n in (1, 2, 3, 4)
    ]


def test_coefficients_are_accurate_on_both_sides_of_the_series_switch() -> None:
    assert so3.SERIES_BELOW_RAD == 0.1
    worst = np.zeros(4)
    for theta in [*np.geomspace(1e-9, 0.5, 400), 0.0999999, 0.1, 0.1000001]:
        exact = np.array(_exact_coefficients(float(theta)))
        got = np.array(so3.coefficients(float(theta)))
        worst = np.maximum(worst, np.abs(got - exact) / exact)
    # sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³: ≤ 5e-14; Γ2's last one: its closed form
    # just above the switch is the worst (≈ 2e-11, cancellation in θ² + 2 cos θ − 2).
    assert worst[:3].max() < 5e-14, worst
    assert worst[3] < 5e-11, worst
    assert so3.coefficients(0.0) == (1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0)
    assert so3.rodrigues_coefficients(0.3) == so3.coefficients(0.3)[:3]


def test_exp_matches_scipy_and_expm() -> None:
    for phi in _samples(2):
        R = so3.exp(phi)
        np.testing.assert_allclose(R, Rotation.from_rotvec(phi).as_matrix(), rtol=0, atol=1e-14)
        np.testing.assert_allclose(R, scipy.linalg.expm(so3.hat(phi)), rtol=0, atol=1e-13)
        assert _is_rotation(R, 1e-14)


def test_log_inverts_exp_including_near_zero_and_pi() -> None:
    for phi in _samples(3):
        np.testing.assert_allclose(so3.log(so3.exp(phi)), phi, rtol=1e-12, atol=1e-14)


def test_log_matches_scipy_on_random_rotations_and_at_pi() -> None:
    rng = np.random.default_rng(4)
    for R in Rotation.random(200, random_state=rng).as_matrix():
        phi = so3.log(R)
        assert np.linalg.norm(phi) <= math.pi + 1e-12
        np.testing.assert_allclose(so3.exp(phi), R, rtol=0, atol=1e-13)
        np.testing.assert_allclose(phi, Rotation.from_matrix(R).as_rotvec(), atol=1e-13, rtol=0)
    for _ in range(20):  # θ = π exactly: ±π n are both logarithms; exp must give R back
        R = Rotation.from_rotvec(math.pi * _unit(rng)).as_matrix()
        phi = so3.log(R)
        assert abs(np.linalg.norm(phi) - math.pi) < 1e-12
        np.testing.assert_allclose(so3.exp(phi), R, rtol=0, atol=1e-13)
    # angles beyond π come back as the equivalent rotation vector of norm 2π − θ
    u = _unit(rng)
    np.testing.assert_allclose(
        so3.log(so3.exp(4.0 * u)), -(2 * math.pi - 4.0) * u, atol=1e-13, rtol=0
    )


def test_group_axioms() -> None:
    rng = np.random.default_rng(5)
    for _ in range(100):
        a, b, c = (rng.uniform(0, math.pi) * _unit(rng) for _ in range(3))
        Ra, Rb, Rc = so3.exp(a), so3.exp(b), so3.exp(c)
        assert _is_rotation(Ra @ Rb, 1e-14)  # closure
        np.testing.assert_allclose(
            (Ra @ Rb) @ Rc, Ra @ (Rb @ Rc), atol=1e-14, rtol=0
        )  # associativity
        np.testing.assert_allclose(so3.exp(np.zeros(3)) @ Ra, Ra, atol=0, rtol=0)  # identity
        np.testing.assert_allclose(so3.exp(-a) @ Ra, np.eye(3), atol=1e-14, rtol=0)  # inverse
        np.testing.assert_allclose(so3.exp(-a), Ra.T, atol=1e-15, rtol=0)
        # one-parameter subgroup and adjoint: exp(R b) = R exp(b) Rᵀ, hat(R b) = R b̂ Rᵀ
        np.testing.assert_allclose(so3.exp(0.3 * a) @ so3.exp(0.7 * a), Ra, atol=1e-14, rtol=0)
        np.testing.assert_allclose(so3.exp(Ra @ b), Ra @ Rb @ Ra.T, atol=1e-13, rtol=0)
        np.testing.assert_allclose(so3.hat(Ra @ b), Ra @ so3.hat(b) @ Ra.T, atol=1e-14, rtol=0)


def test_jacobians_match_closed_integral_reference() -> None:
    for phi in _samples(6):
        np.testing.assert_allclose(
            so3.right_jacobian(phi), _jr_reference(phi, -1.0), atol=1e-14, rtol=0
        )
        np.testing.assert_allclose(
            so3.left_jacobian(phi), _jr_reference(phi, +1.0), atol=1e-14, rtol=0
        )
        np.testing.assert_allclose(so3.left_jacobian(phi), so3.right_jacobian(-phi), atol=0, rtol=0)
        np.testing.assert_allclose(
            so3.left_jacobian(phi), so3.exp(phi) @ so3.right_jacobian(phi), atol=1e-14, rtol=0
        )


def test_right_jacobian_matches_finite_differences_of_exp() -> None:
    """exp(φ + δ) = exp(φ) exp(J_r δ): central differences of log(exp(φ)ᵀ exp(φ ± ε e_j))."""
    for phi in _samples(7)[::3]:
        if np.linalg.norm(phi) > 3.0:
            continue  # log(exp(φ)ᵀ·) is smooth there too, but keep the FD well inside
        errors = []
        for eps in (1e-3, 1e-4):
            fd = np.empty((3, 3))
            for j in range(3):
                e = np.zeros(3)
                e[j] = eps
                Rt = so3.exp(phi).T
                fd[:, j] = (so3.log(Rt @ so3.exp(phi + e)) - so3.log(Rt @ so3.exp(phi - e))) / (
                    2 * eps
                )
            errors.append(np.abs(fd - so3.right_jacobian(phi)).max())
        assert errors[0] < 1e-6
        assert errors[1] < 1e-8


def test_jacobian_inverses() -> None:
    for phi in _samples(8):
        Jr, Jl = so3.right_jacobian(phi), so3.left_jacobian(phi)
        np.testing.assert_allclose(Jr @ so3.right_jacobian_inv(phi), np.eye(3), atol=1e-13, rtol=0)
        np.testing.assert_allclose(so3.right_jacobian_inv(phi) @ Jr, np.eye(3), atol=1e-13, rtol=0)
        np.testing.assert_allclose(Jl @ so3.left_jacobian_inv(phi), np.eye(3), atol=1e-13, rtol=0)
    with pytest.raises(ConfigError, match="phi"):
        so3.right_jacobian_inv(np.array([2 * math.pi, 0.0, 0.0]))


def test_project_to_so3() -> None:
    rng = np.random.default_rng(9)
    for R in Rotation.random(50, random_state=rng).as_matrix():
        np.testing.assert_allclose(so3.project_to_so3(R), R, atol=1e-14, rtol=0)  # idempotent
        M = R + 1e-3 * rng.normal(size=(3, 3))
        P = so3.project_to_so3(M)
        assert _is_rotation(P, 1e-14)
        polar, _ = scipy.linalg.polar(M)  # independent: orthogonal polar factor (det > 0 here)
        np.testing.assert_allclose(P, polar, atol=1e-13, rtol=0)
    P = so3.project_to_so3(np.diag([1.0, 1.0, -1.0]))  # a reflection maps to a rotation
    assert _is_rotation(P, 1e-14)


@pytest.mark.parametrize("func", [so3.hat, so3.exp, so3.right_jacobian, so3.left_jacobian])
def test_bad_vectors_raise(func: object) -> None:
    assert callable(func)
    with pytest.raises(ConfigError, match=r"shape \(3,\)"):
        func(np.zeros(4))
    with pytest.raises(ConfigError, match="finite"):
        func(np.array([0.0, np.nan, 0.0]))


@pytest.mark.parametrize("func", [so3.vee, so3.log, so3.project_to_so3])
def test_bad_matrices_raise(func: object) -> None:
    assert callable(func)
    with pytest.raises(ConfigError, match=r"shape \(3, 3\)"):
        func(np.eye(4))
    with pytest.raises(ConfigError, match="finite"):
        func(np.full((3, 3), np.inf))
