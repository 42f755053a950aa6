"""Small private Lie-group helpers for SO(3) and SE_K(3) (the InEKF's state group).

SO(3): ``hat(w)`` is the skew matrix with ``hat(w) @ x == cross(w, x)``; ``so3_exp`` is
Rodrigues' formula and ``so3_log`` its inverse (principal branch, angle in [0, pi]).

Hartley's Γ functions (Hartley et al. 2020, eq. 9) for ``phi`` with angle ``t = |phi|``::

    Γ0(phi) = I + sin t / t  hat(phi) + (1 - cos t) / t^2        hat(phi)^2   (= exp)
    Γ1(phi) = I + (1 - cos t) / t^2 hat(phi) + (t - sin t) / t^3  hat(phi)^2   (left Jacobian)
    Γ2(phi) = I/2 + (t - sin t) / t^3 hat(phi) + (t^2 + 2 cos t - 2) / (2 t^4) hat(phi)^2

They integrate a rotation that turns at a constant rate: ``∫0^dt exp(w s) ds = Γ1(w dt) dt``
and ``∫0^dt ∫0^s exp(w r) dr ds = Γ2(w dt) dt^2``. Below ``t < 0.1`` the coefficients are
replaced by their Taylor series (the closed forms lose digits to cancellation there).

SE_K(3) (K = 2 + number of feet): the matrix ``X = [[R, c_1 .. c_K], [0, I_K]]`` of size
``3 + K``; for the InEKF ``c = (v_world, p_world, d_world_1, ...)``. A tangent vector is
``xi = (phi, nu_1, ..., nu_K)`` (3 + 3K), ``exp(xi) = [[Γ0(phi), Γ1(phi) nu_j], [0, I]]`` and
the adjoint is ``Ad_X = [[R, 0], [hat(c_j) R, R (block diagonal)]]`` so that
``X exp(xi) X^-1 = exp(Ad_X xi)``. All frames are whatever frames ``R`` and ``c`` carry.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_SMALL_ANGLE = 0.1
# hat(w).ravel() == _HAT_BASIS @ w, so a stack of column vectors maps to a stack of hats.
_HAT_BASIS = np.array(
    [[0, 0, 0], [0, 0, -1], [0, 1, 0], [0, 0, 1], [0, 0, 0], [-1, 0, 0], [0, -1, 0], [1, 0, 0]]
    + [[0, 0, 0]],
    dtype=np.float64,
)
_I3 = np.eye(3)


def hat(w: FloatArray) -> FloatArray:
    """Skew-symmetric matrix of a 3-vector: ``hat(w) @ x == np.cross(w, x)``."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def hat_columns(c: FloatArray) -> FloatArray:
    """Hats of the columns of ``c`` (3, m), stacked as (m, 3, 3), in one matrix product."""
    return (c.T @ _HAT_BASIS.T).reshape(-1, 3, 3)


def vee(m: FloatArray) -> FloatArray:
    """Inverse of :func:`hat` (reads the skew part of a 3x3 matrix)."""
    return np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]) * 0.5


def _coefficients(t: float) -> tuple[float, float, float, float]:
    """(sin t / t, (1 - cos t) / t^2, (t - sin t) / t^3, (t^2 + 2 cos t - 2) / (2 t^4))."""
    if t < _SMALL_ANGLE:
        t2 = t * t
        return (
            1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0)),
            0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)),
            1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)),
            1.0 / 24.0 - t2 / 720.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0)),
        )
    s, c = math.sin(t), math.cos(t)
    t2 = t * t
    return s / t, (1.0 - c) / t2, (t - s) / (t2 * t), (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2)


def so3_exp(phi: FloatArray) -> FloatArray:
    """Rotation matrix ``exp(hat(phi))`` (Rodrigues), ``phi`` a rotation vector in rad."""
    return _gamma_stack(phi, 1)[0]


def _gamma_stack(phi: FloatArray, count: int) -> FloatArray:
    """The first ``count`` of (Γ0, Γ1, Γ2) as a (count, 3, 3) array, in one matrix product.

    Uses ``hat(phi)^2 = phi phi^T - t^2 I``, so ``Γ = (α - γ t^2) I + β hat(phi) + γ phi phi^T``.
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    t2 = x * x + y * y + z * z
    a, b, c, d = _coefficients(math.sqrt(t2))
    coef = np.array(
        [[1.0 - b * t2, a, b], [1.0 - c * t2, b, c], [0.5 - d * t2, c, d]][:count], dtype=np.float64
    )
    basis = np.array(
        [
            [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            [0.0, -z, y, z, 0.0, -x, -y, x, 0.0],
            [x * x, x * y, x * z, x * y, y * y, y * z, x * z, y * z, z * z],
        ]
    )
    return (coef @ basis).reshape(count, 3, 3)


def gammas(phi: FloatArray) -> FloatArray:
    """Hartley's ``(Γ0, Γ1, Γ2)`` of a rotation vector ``phi``, stacked as (3, 3, 3)."""
    return _gamma_stack(phi, 3)


def so3_exp_and_jacobian(phi: FloatArray) -> FloatArray:
    """``(Γ0(phi), Γ1(phi))`` stacked as (2, 3, 3): the rotation and SO(3)'s left Jacobian."""
    return _gamma_stack(phi, 2)


def integration_factors(phi: FloatArray, a: FloatArray) -> FloatArray:
    """``[Γ0(phi) | Γ1(phi) a | Γ2(phi) a]`` as a (3, 5) array, computed with Python floats.

    This is the inner step of IMU propagation (``phi = w dt``, ``a`` the specific force);
    scalar arithmetic here is faster than a handful of tiny numpy calls.
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    ax, ay, az = float(a[0]), float(a[1]), float(a[2])
    t2 = x * x + y * y + z * z
    c0, c1, c2, c3 = _coefficients(math.sqrt(t2))
    # Γ = α I + β hat(phi) + γ phi phi^T, with (α, β, γ) per Γ as in _gamma_stack.
    al0, al1, al2 = 1.0 - c1 * t2, 1.0 - c2 * t2, 0.5 - c3 * t2
    cx, cy, cz = y * az - z * ay, z * ax - x * az, x * ay - y * ax  # phi x a
    pa = x * ax + y * ay + z * az
    c0x, c0y, c0z = c0 * x, c0 * y, c0 * z
    c1x, c1y, c1z = c1 * x, c1 * y, c1 * z
    return np.array(
        [
            [al0 + c1x * x, c1x * y - c0z, c1x * z + c0y, al1 * ax + c1 * cx + c2 * pa * x,
             al2 * ax + c2 * cx + c3 * pa * x],
            [c1y * x + c0z, al0 + c1y * y, c1y * z - c0x, al1 * ay + c1 * cy + c2 * pa * y,
             al2 * ay + c2 * cy + c3 * pa * y],
            [c1z * x - c0y, c1z * y + c0x, al0 + c1z * z, al1 * az + c1 * cz + c2 * pa * z,
             al2 * az + c2 * cz + c3 * pa * z],
        ]
    )


def so3_log(r: FloatArray) -> FloatArray:
    """Rotation vector (rad, angle in [0, pi]) of a rotation matrix; inverse of ``so3_exp``."""
    cos_t = min(1.0, max(-1.0, 0.5 * (float(np.trace(r)) - 1.0)))
    t = math.acos(cos_t)
    w = vee(r)  # = sin(t) * axis
    if t < 1e-6:
        return w * (1.0 + t * t / 6.0)
    if t < math.pi - 1e-3:
        return w * (t / math.sin(t))
    # Near pi the skew part vanishes; the axis a comes from the symmetric part instead.
    b = 0.5 * (r + r.T) - cos_t * _I3  # = (1 - cos t) a a^T
    i = int(np.argmax(np.diag(b)))
    axis = b[:, i] / float(np.linalg.norm(b[:, i]))
    if float(axis @ w) < 0.0:
        axis = -axis
    return axis * t


def sek3_exp(xi: FloatArray) -> FloatArray:
    """Matrix ``exp(xi)`` on SE_K(3) for ``xi = (phi, nu_1..nu_K)`` of length 3 + 3K."""
    n_cols = xi.shape[0] // 3 - 1
    g0, g1 = so3_exp_and_jacobian(xi[:3])
    out = np.eye(3 + n_cols)
    out[:3, :3] = g0
    out[:3, 3:] = g1 @ xi[3:].reshape(n_cols, 3).T
    return out


def sek3_log(x: FloatArray) -> FloatArray:
    """Tangent vector ``(phi, nu_1..nu_K)`` of an SE_K(3) matrix; inverse of ``sek3_exp``."""
    phi = so3_log(x[:3, :3])
    _, g1 = so3_exp_and_jacobian(phi)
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
    ad[3:, :3] = (hat_columns(x[:3, 3:]) @ r).reshape(-1, 3)
    return ad


def sek3_matrix(r: FloatArray, cols: FloatArray) -> FloatArray:
    """Assemble ``[[R, c_1..c_K], [0, I]]`` from ``R`` (3, 3) and ``cols`` (3, K)."""
    n_cols = cols.shape[1]
    out = np.eye(3 + n_cols)
    out[:3, :3] = r
    out[:3, 3:] = cols
    return out
