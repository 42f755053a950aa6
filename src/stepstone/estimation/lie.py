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
    [
        [0, 0, 0],
        [0, 0, -1],
        [0, 1, 0],
        [0, 0, 1],
        [0, 0, 0],
        [-1, 0, 0],
        [0, -1, 0],
        [1, 0, 0],
        [0, 0, 0],
    ],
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


def _gamma_entries(
    x: float, y: float, z: float, alpha: float, beta: float, gamma: float
) -> list[list[float]]:
    """Rows of ``alpha I + beta hat(phi) + gamma phi phi^T`` for ``phi = (x, y, z)``."""
    bx, by, bz = beta * x, beta * y, beta * z
    gx, gy, gz = gamma * x, gamma * y, gamma * z
    return [
        [alpha + gx * x, gx * y - bz, gx * z + by],
        [gy * x + bz, alpha + gy * y, gy * z - bx],
        [gz * x - by, gz * y + bx, alpha + gz * z],
    ]


def integration_matrix(phi: FloatArray, a: FloatArray, dt: float) -> FloatArray:
    """The (5, 5) ``U`` with ``[R v p]+ = [R v p] U + [0, g dt, g dt^2 / 2]`` (IMU step).

    ``U = [[Γ0(phi), Γ1(phi) a dt, Γ2(phi) a dt^2], [0, 1, dt], [0, 0, 1]]`` with
    ``phi = w dt``; computed with Python floats (faster than many tiny numpy calls).
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    ax, ay, az = float(a[0]), float(a[1]), float(a[2])
    t2 = x * x + y * y + z * z
    c0, c1, c2, c3 = _coefficients(math.sqrt(t2))
    rows = _gamma_entries(x, y, z, 1.0 - c1 * t2, c0, c1)
    # Γ1 a and Γ2 a: alpha a + beta (phi x a) + gamma phi (phi . a)
    cx, cy, cz = y * az - z * ay, z * ax - x * az, x * ay - y * ax
    pa = x * ax + y * ay + z * az
    a1, a2 = (1.0 - c2 * t2) * dt, (0.5 - c3 * t2) * dt * dt
    b1, b2, g1, g2 = c1 * dt, c2 * dt * dt, c2 * pa * dt, c3 * pa * dt * dt
    rows[0] += [a1 * ax + b1 * cx + g1 * x, a2 * ax + b2 * cx + g2 * x]
    rows[1] += [a1 * ay + b1 * cy + g1 * y, a2 * ay + b2 * cy + g2 * y]
    rows[2] += [a1 * az + b1 * cz + g1 * z, a2 * az + b2 * cz + g2 * z]
    rows.append([0.0, 0.0, 0.0, 1.0, dt])
    rows.append([0.0, 0.0, 0.0, 0.0, 1.0])
    return np.array(rows)


def exp_and_jacobian_rows(phi: FloatArray) -> FloatArray:
    """``[Γ0(phi) | Γ1(phi)]`` as one (3, 6) array, computed with Python floats."""
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    t2 = x * x + y * y + z * z
    c0, c1, c2, _ = _coefficients(math.sqrt(t2))
    g0 = _gamma_entries(x, y, z, 1.0 - c1 * t2, c0, c1)
    g1 = _gamma_entries(x, y, z, 1.0 - c2 * t2, c1, c2)
    return np.array([g0[0] + g1[0], g0[1] + g1[1], g0[2] + g1[2]])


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
