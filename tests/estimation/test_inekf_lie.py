"""SO(3) / SE_K(3) helpers against independent references (scipy rotations, expm, quadrature)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from stepstone.estimation import lie

# Angles straddling the small-angle series switch (0.1 rad) and approaching pi.
ANGLES = [0.0, 1e-9, 1e-5, 1e-3, 0.05, 0.0999, 0.1001, 0.7, 2.0, 3.0, np.pi - 1e-4]


def _axis(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def _algebra(xi: np.ndarray) -> np.ndarray:
    """The Lie-algebra matrix of xi = (phi, nu_1..nu_K) on SE_K(3)."""
    k = xi.shape[0] // 3 - 1
    out = np.zeros((3 + k, 3 + k))
    out[:3, :3] = lie.hat(xi[:3])
    out[:3, 3:] = xi[3:].reshape(k, 3).T
    return out


def _random_state(rng: np.random.Generator, k: int) -> np.ndarray:
    r = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    return lie.sek3_matrix(r, rng.normal(size=(3, k)))


def test_hat_is_the_cross_product_and_vee_inverts_it() -> None:
    rng = np.random.default_rng(0)
    w, x = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(lie.hat(w) @ x, np.cross(w, x), atol=1e-15)
    np.testing.assert_allclose(lie.vee(lie.hat(w)), w, atol=1e-15)
    cols = rng.normal(size=(3, 5))
    stacked = lie.hat_columns(cols)
    for j in range(5):
        np.testing.assert_array_equal(stacked[j], lie.hat(cols[:, j]))


@pytest.mark.parametrize("angle", ANGLES)
def test_so3_exp_matches_scipy_and_log_inverts_it(angle: float) -> None:
    rng = np.random.default_rng(1)
    phi = angle * _axis(rng)
    r = lie.so3_exp(phi)
    np.testing.assert_allclose(r, Rotation.from_rotvec(phi).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(lie.so3_log(r), phi, atol=1e-9 if angle > 3.0 else 1e-13)


def test_so3_log_at_exactly_pi_returns_an_angle_pi_rotation() -> None:
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    r = Rotation.from_rotvec(np.pi * axis).as_matrix()
    phi = lie.so3_log(r)
    assert np.linalg.norm(phi) == pytest.approx(np.pi)
    np.testing.assert_allclose(lie.so3_exp(phi), r, atol=1e-12)


@pytest.mark.parametrize("angle", ANGLES)
def test_gammas_are_the_integrals_of_the_rotation(angle: float) -> None:
    """Γ1 = ∫0^1 exp(phi s) ds and Γ2 = ∫0^1 (1 - s) exp(phi s) ds (Gauss-Legendre)."""
    rng = np.random.default_rng(2)
    phi = angle * _axis(rng)
    x, w = np.polynomial.legendre.leggauss(20)
    s, w = 0.5 * (x + 1.0), 0.5 * w
    rots = Rotation.from_rotvec(s[:, None] * phi[None, :]).as_matrix()
    g1 = np.einsum("i,ijk->jk", w, rots)
    g2 = np.einsum("i,ijk->jk", w * (1.0 - s), rots)
    gam = lie.gammas(phi)
    np.testing.assert_allclose(gam[0], Rotation.from_rotvec(phi).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(gam[1], g1, atol=1e-14)
    np.testing.assert_allclose(gam[2], g2, atol=1e-14)


@pytest.mark.parametrize("angle", [0.0, 1e-4, 0.05, 0.5, 2.5])
def test_fast_float_forms_agree_with_gammas(angle: float) -> None:
    rng = np.random.default_rng(3)
    phi, a, dt = angle * _axis(rng), rng.normal(size=3), 0.004
    gam = lie.gammas(phi)
    u = lie.integration_matrix(phi, a, dt)
    np.testing.assert_allclose(u[:3, :3], gam[0], atol=1e-15)
    np.testing.assert_allclose(u[:3, 3], gam[1] @ a * dt, atol=1e-15)
    np.testing.assert_allclose(u[:3, 4], gam[2] @ a * dt * dt, atol=1e-15)
    np.testing.assert_array_equal(u[3:], [[0, 0, 0, 1, dt], [0, 0, 0, 0, 1]])
    rows = lie.exp_and_jacobian_rows(phi)
    np.testing.assert_allclose(rows, np.hstack([gam[0], gam[1]]), atol=1e-15)


@pytest.mark.parametrize("k", [1, 2, 3, 6])
@pytest.mark.parametrize("seed", range(4))
def test_sek3_exp_matches_expm_and_log_round_trips(k: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    xi = rng.normal(size=3 + 3 * k)
    xi[:3] *= 2.5 / max(1.0, float(np.linalg.norm(xi[:3])))  # keep |phi| < pi
    x = lie.sek3_exp(xi)
    np.testing.assert_allclose(x, expm(_algebra(xi)), atol=1e-12)
    np.testing.assert_allclose(lie.sek3_log(x), xi, atol=1e-11)
    np.testing.assert_allclose(x @ lie.sek3_inverse(x), np.eye(3 + k), atol=1e-12)


@pytest.mark.parametrize("k", [2, 3, 6])
@pytest.mark.parametrize("seed", range(4))
def test_adjoint_identity_on_sek3(k: int, seed: int) -> None:
    """Ad_X exp(xi) = X exp(xi) X^-1, i.e. exp(Ad_X xi) == X exp(xi) X^-1 (expm reference)."""
    rng = np.random.default_rng(10 + seed)
    x = _random_state(rng, k)
    xi = 0.7 * rng.normal(size=3 + 3 * k)
    lhs = expm(_algebra(lie.sek3_adjoint(x) @ xi))
    rhs = x @ expm(_algebra(xi)) @ np.linalg.inv(x)
    np.testing.assert_allclose(lhs, rhs, atol=1e-11)
    # and the infinitesimal version: X xi^ X^-1 = (Ad_X xi)^
    np.testing.assert_allclose(
        _algebra(lie.sek3_adjoint(x) @ xi), x @ _algebra(xi) @ np.linalg.inv(x), atol=1e-12
    )
