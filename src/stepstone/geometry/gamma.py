"""Hartley's Γ functions: SO(3)'s exponential and its first two time integrals.

For a rotation vector ``phi`` (rad) with angle ``t = |phi|`` (Hartley et al. 2020, eq. 9)::

    Γ0(phi) = I + sin t / t  hat(phi) + (1 - cos t) / t^2        hat(phi)^2   (= exp)
    Γ1(phi) = I + (1 - cos t) / t^2 hat(phi) + (t - sin t) / t^3  hat(phi)^2   (left Jacobian)
    Γ2(phi) = I/2 + (t - sin t) / t^3 hat(phi) + (t^2 + 2 cos t - 2) / (2 t^4) hat(phi)^2

They integrate a rotation that turns at a constant rate: ``∫0^dt exp(w s) ds = Γ1(w dt) dt``
and ``∫0^dt ∫0^s exp(w r) dr ds = Γ2(w dt) dt^2`` — the InEKF's IMU step. The coefficients
are :func:`stepstone.geometry.so3.coefficients` (Taylor series below 0.1 rad, which Γ2's
last coefficient needs). Γ0 and Γ1 are :func:`so3.exp <stepstone.geometry.so3.exp>` and
:func:`so3.left_jacobian <stepstone.geometry.so3.left_jacobian>`; here they are computed
together, with ``hat(phi)^2 = phi phi^T - t^2 I``, in one matrix product
(:func:`gammas`) or, for the filter's 1 kHz path, with Python floats
(:func:`integration_matrix`, :func:`exp_and_left_jacobian_rows`). Inputs are trusted (no
validation): they come from the filter's own arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from stepstone.geometry.so3 import coefficients

FloatArray = NDArray[np.float64]


def _gamma_stack(phi: FloatArray, count: int) -> FloatArray:
    """The first ``count`` of (Γ0, Γ1, Γ2) as a (count, 3, 3) array, in one matrix product.

    Uses ``hat(phi)^2 = phi phi^T - t^2 I``, so ``Γ = (α - γ t^2) I + β hat(phi) + γ phi phi^T``.
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    t2 = x * x + y * y + z * z
    a, b, c, d = coefficients(math.sqrt(t2))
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
    """Hartley's ``(Γ0, Γ1, Γ2)`` of a rotation vector ``phi`` (rad), stacked as (3, 3, 3)."""
    return _gamma_stack(phi, 3)


def exp_and_left_jacobian(phi: FloatArray) -> FloatArray:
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
    ``phi = w dt`` (rad), ``a`` the body-frame specific force (m/s²), ``dt`` in s; computed
    with Python floats (faster than many tiny numpy calls).
    """
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    ax, ay, az = float(a[0]), float(a[1]), float(a[2])
    t2 = x * x + y * y + z * z
    c0, c1, c2, c3 = coefficients(math.sqrt(t2))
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


def exp_and_left_jacobian_rows(phi: FloatArray) -> FloatArray:
    """``[Γ0(phi) | Γ1(phi)]`` as one (3, 6) array, computed with Python floats."""
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    t2 = x * x + y * y + z * z
    c0, c1, c2, _ = coefficients(math.sqrt(t2))
    g0 = _gamma_entries(x, y, z, 1.0 - c1 * t2, c0, c1)
    g1 = _gamma_entries(x, y, z, 1.0 - c2 * t2, c1, c2)
    return np.array([g0[0] + g1[0], g0[1] + g1[1], g0[2] + g1[2]])
