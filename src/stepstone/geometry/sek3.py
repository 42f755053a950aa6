"""SE_K(3), the group of the InEKF's state (Hartley et al. 2020), K = 2 + number of feet.

An element is the matrix ``X = [[R, c_1 .. c_K], [0, I_K]]`` of size ``3 + K``; for the
InEKF ``c = (v_world, p_world, d_world_1, ...)``. A tangent vector is
``xi = (phi, nu_1, ..., nu_K)`` (3 + 3K), ``exp(xi) = [[Γ0(phi), Γ1(phi) nu_j], [0, I]]``
(:mod:`stepstone.geometry.gamma`) and the adjoint is
``Ad_X = [[R, 0], [hat(c_j) R, R (block diagonal)]]`` so that
``X exp(xi) X^-1 = exp(Ad_X xi)``. All frames are whatever frames ``R`` and ``c`` carry.
Inputs are trusted (no validation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stepstone.geometry import so3, so3_batch
from stepstone.geometry.gamma import exp_and_left_jacobian

FloatArray = NDArray[np.float64]


def sek3_exp(xi: FloatArray) -> FloatArray:
    """Matrix ``exp(xi)`` on SE_K(3) for ``xi = (phi, nu_1..nu_K)`` of length 3 + 3K."""
    n_cols = xi.shape[0] // 3 - 1
    g0, g1 = exp_and_left_jacobian(xi[:3])
    out = np.eye(3 + n_cols)
    out[:3, :3] = g0
    out[:3, 3:] = g1 @ xi[3:].reshape(n_cols, 3).T
    return out


def sek3_log(x: FloatArray) -> FloatArray:
    """Tangent vector ``(phi, nu_1..nu_K)`` of an SE_K(3) matrix (|phi| ≤ π); inverse of
    :func:`sek3_exp`."""
    phi = so3.log(x[:3, :3])
    _, g1 = exp_and_left_jacobian(phi)
    nu = np.linalg.solve(g1, x[:3, 3:])
    return np.concatenate([phi, nu.T.ravel()])


def sek3_inverse(x: FloatArray) -> FloatArray:
    """Group inverse ``[[R^T, -R^T c_j], [0, I]]``."""
    out = np.eye(x.shape[0])
    rt = x[:3, :3].T
    out[:3, :3] = rt
    out[:3, 3:] = -rt @ x[:3, 3:]
    return out


def sek3_adjoint(x: FloatArray) -> FloatArray:
    """Adjoint matrix (3 + 3K square) with ``X exp(xi) X^-1 = exp(Ad_X xi)``."""
    r = x[:3, :3]
    n_cols = x.shape[0] - 3
    n = 3 + 3 * n_cols
    ad = np.zeros((n, n))
    for j in range(n_cols + 1):  # diagonal R blocks (one per column block, K + 1 in all)
        ad[3 * j : 3 * j + 3, 3 * j : 3 * j + 3] = r
    ad[3:, :3] = (so3_batch.hat(x[:3, 3:].T) @ r).reshape(-1, 3)
    return ad


def sek3_matrix(r: FloatArray, cols: FloatArray) -> FloatArray:
    """Assemble ``[[R, c_1..c_K], [0, I]]`` from ``R`` (3, 3) and ``cols`` (3, K)."""
    n_cols = cols.shape[1]
    out = np.eye(3 + n_cols)
    out[:3, :3] = r
    out[:3, 3:] = cols
    return out
