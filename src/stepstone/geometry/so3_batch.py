"""SO(3) maps over stacks of vectors and matrices, for the MPC's per-cycle hot path.

Same maths as :mod:`stepstone.geometry.so3` (tested against it), vectorised over leading
axes and without per-call validation: inputs are trusted (they come from the
controller's own arrays).

Small angles: the coefficients switch to two-term Taylor series below
:data:`SERIES_BELOW_RAD` = 1e-4 rad, where the truncation (≤ θ⁴/120 relative) is below
rounding, and the closed forms' cancellation costs at most ~1e-7 relative in
(θ − sin θ)/θ³, i.e. ~1e-16 in ``J_r`` (the coefficient multiplies ``φ̂²``, of norm θ²). The
point of the low switch is speed: the MPC's ``|Δt ω|`` is almost never below it, so the
common call evaluates the closed forms only. Near π, :func:`log` defers to the scalar
:func:`stepstone.geometry.so3.log`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stepstone.geometry import so3

FloatArray = NDArray[np.float64]

#: rad: below it the batched coefficients (and :func:`log`) use two-term series.
SERIES_BELOW_RAD = 1e-4
_NEAR_PI = np.pi - 1e-3


# hat(v) = v @ _HAT_GENERATORS, reshaped: one matrix product instead of six assignments.
_HAT_GENERATORS = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ]
)
_EYE3 = np.eye(3)


def hat(v: FloatArray) -> FloatArray:
    """(..., 3) -> (..., 3, 3) skew matrices, ``hat(v) @ b == cross(v, b)``."""
    return np.asarray(v @ _HAT_GENERATORS).reshape(*v.shape[:-1], 3, 3)


def vee(M: FloatArray) -> FloatArray:
    """(..., 3, 3) -> (..., 3): the vee of the skew part ``½(M − Mᵀ)`` (inverse of :func:`hat`)."""
    S = M - M.swapaxes(-1, -2)
    return np.asarray(0.5 * S[..., [2, 0, 1], [1, 2, 0]])


def _coefficients(theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """sin(t)/t, (1 - cos t)/t^2, (t - sin t)/t^3 with series for small t."""
    t2 = theta * theta
    if theta.size and float(theta.min()) >= SERIES_BELOW_RAD:  # the common case: no series
        s = np.sin(theta)
        return s / theta, (1.0 - np.cos(theta)) / t2, (theta - s) / (t2 * theta)
    small = theta < SERIES_BELOW_RAD
    t = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(t)) / (t * t))
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (t - np.sin(t)) / (t * t * t))
    return a, b, c


def exp(phi: FloatArray) -> FloatArray:
    """(..., 3) rotation vectors (rad) -> (..., 3, 3) rotation matrices (Rodrigues)."""
    theta = np.linalg.norm(phi, axis=-1)
    a, b, _ = _coefficients(theta)
    K = hat(phi)
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def right_jacobian(phi: FloatArray) -> FloatArray:
    """(..., 3) -> (..., 3, 3): J_r(phi) = I - b K + c K², exp(phi + d) ≈ exp(phi) exp(J_r d)."""
    theta = np.linalg.norm(phi, axis=-1)
    _, b, c = _coefficients(theta)
    K = hat(phi)
    return np.eye(3) - b[..., None, None] * K + c[..., None, None] * (K @ K)


def exp_and_right_jacobian(phi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(exp(phi), J_r(phi))`` sharing one Rodrigues evaluation (the MPC needs both)."""
    theta = np.sqrt(np.einsum("...i,...i->...", phi, phi))
    a, b, c = _coefficients(theta)
    K = hat(phi)
    K2 = K @ K
    b = b[..., None, None]
    return _EYE3 + a[..., None, None] * K + b * K2, _EYE3 - b * K + c[..., None, None] * K2


def log(R: FloatArray) -> FloatArray:
    """(n, 3, 3) -> (n, 3) rotation vectors (|φ| ≤ π); near π the scalar ``so3.log``."""
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    W = R - R.swapaxes(-1, -2)
    skew = W[..., [2, 0, 1], [1, 2, 0]]  # (R − Rᵀ)^∨ = 2 sin θ · axis
    small = theta < SERIES_BELOW_RAD
    if not small.any():
        scale = theta / (2.0 * np.sin(np.minimum(theta, _NEAR_PI)))
    else:
        t = np.where(small, 1.0, theta)
        exact = t / (2.0 * np.sin(np.minimum(t, _NEAR_PI)))
        scale = np.where(small, 0.5 + theta * theta / 12.0, exact)
    out = scale[..., None] * skew
    if float(theta.max(initial=0.0)) > _NEAR_PI:
        for i in np.flatnonzero(theta > _NEAR_PI):
            out[i] = so3.log(R[i])
    return out
