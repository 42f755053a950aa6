"""Hartley's Γ functions against independent references: scipy's rotations, Gauss-Legendre
quadrature of their defining integrals, and the SO(3) maps; the InEKF's fast float forms
against the stacked ones."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stepstone.geometry import gamma, so3

# Angles straddling the small-angle series switch (so3.SERIES_BELOW_RAD = 0.1 rad) and
# approaching pi.
ANGLES = [0.0, 1e-9, 1e-5, 1e-3, 0.05, 0.0999, 0.1001, 0.7, 2.0, 3.0, np.pi - 1e-4]


def _axis(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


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
    gam = gamma.gammas(phi)
    np.testing.assert_allclose(gam[0], Rotation.from_rotvec(phi).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(gam[1], g1, atol=1e-14)
    np.testing.assert_allclose(gam[2], g2, atol=1e-14)


@pytest.mark.parametrize("angle", ANGLES)
def test_gamma0_and_gamma1_are_exp_and_the_left_jacobian(angle: float) -> None:
    phi = angle * _axis(np.random.default_rng(4))
    g0, g1 = gamma.exp_and_left_jacobian(phi)
    np.testing.assert_allclose(g0, so3.exp(phi), atol=1e-15)
    np.testing.assert_allclose(g1, so3.left_jacobian(phi), atol=1e-15)
    np.testing.assert_array_equal(gamma.gammas(phi)[:2], np.stack([g0, g1]))


@pytest.mark.parametrize("angle", [0.0, 1e-4, 0.05, 0.5, 2.5])
def test_fast_float_forms_agree_with_gammas(angle: float) -> None:
    rng = np.random.default_rng(3)
    phi, a, dt = angle * _axis(rng), rng.normal(size=3), 0.004
    gam = gamma.gammas(phi)
    u = gamma.integration_matrix(phi, a, dt)
    np.testing.assert_allclose(u[:3, :3], gam[0], atol=1e-15)
    np.testing.assert_allclose(u[:3, 3], gam[1] @ a * dt, atol=1e-15)
    np.testing.assert_allclose(u[:3, 4], gam[2] @ a * dt * dt, atol=1e-15)
    np.testing.assert_array_equal(u[3:], [[0, 0, 0, 1, dt], [0, 0, 0, 0, 1]])
    rows = gamma.exp_and_left_jacobian_rows(phi)
    np.testing.assert_allclose(rows, np.hstack([gam[0], gam[1]]), atol=1e-15)
