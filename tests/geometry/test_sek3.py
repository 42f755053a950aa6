"""SE_K(3) (the InEKF's group) against the matrix exponential of its Lie algebra (scipy's
expm): exp, log, inverse and the adjoint identity, for K = 1..6 columns."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from stepstone.geometry import sek3_adjoint, sek3_exp, sek3_inverse, sek3_log, sek3_matrix, so3


def _algebra(xi: np.ndarray) -> np.ndarray:
    """The Lie-algebra matrix of xi = (phi, nu_1..nu_K) on SE_K(3)."""
    k = xi.shape[0] // 3 - 1
    out = np.zeros((3 + k, 3 + k))
    out[:3, :3] = so3.hat(xi[:3])
    out[:3, 3:] = xi[3:].reshape(k, 3).T
    return out


def _random_state(rng: np.random.Generator, k: int) -> np.ndarray:
    r = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    return sek3_matrix(r, rng.normal(size=(3, k)))


@pytest.mark.parametrize("k", [1, 2, 3, 6])
@pytest.mark.parametrize("seed", range(4))
def test_sek3_exp_matches_expm_and_log_round_trips(k: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    xi = rng.normal(size=3 + 3 * k)
    xi[:3] *= 2.5 / max(1.0, float(np.linalg.norm(xi[:3])))  # keep |phi| < pi
    x = sek3_exp(xi)
    np.testing.assert_allclose(x, expm(_algebra(xi)), atol=1e-12)
    np.testing.assert_allclose(sek3_log(x), xi, atol=1e-11)
    np.testing.assert_allclose(x @ sek3_inverse(x), np.eye(3 + k), atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-3, 0.0999, 0.1001, 3.0])
def test_sek3_exp_at_small_and_large_angles(angle: float) -> None:
    rng = np.random.default_rng(7)
    axis = rng.normal(size=3)
    xi = np.concatenate([angle * axis / np.linalg.norm(axis), rng.normal(size=6)])
    x = sek3_exp(xi)
    np.testing.assert_allclose(x, expm(_algebra(xi)), atol=1e-13)
    np.testing.assert_allclose(sek3_log(x), xi, atol=1e-9 if angle > 3.0 - 1e-9 else 1e-12)


@pytest.mark.parametrize("k", [2, 3, 6])
@pytest.mark.parametrize("seed", range(4))
def test_adjoint_identity_on_sek3(k: int, seed: int) -> None:
    """Ad_X exp(xi) = X exp(xi) X^-1, i.e. exp(Ad_X xi) == X exp(xi) X^-1 (expm reference)."""
    rng = np.random.default_rng(10 + seed)
    x = _random_state(rng, k)
    xi = 0.7 * rng.normal(size=3 + 3 * k)
    lhs = expm(_algebra(sek3_adjoint(x) @ xi))
    rhs = x @ expm(_algebra(xi)) @ np.linalg.inv(x)
    np.testing.assert_allclose(lhs, rhs, atol=1e-11)
    # and the infinitesimal version: X xi^ X^-1 = (Ad_X xi)^
    np.testing.assert_allclose(
        _algebra(sek3_adjoint(x) @ xi), x @ _algebra(xi) @ np.linalg.inv(x), atol=1e-12
    )
