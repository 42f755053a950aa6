"""SO(3) maps over stacks of vectors and matrices, for the MPC's per-cycle hot path.

Same maths as :mod:`stepstone.control.so3` (tested against it), vectorised over a
leading axis and without per-call validation: inputs are trusted (they come from the
controller's own arrays).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stepstone.control import so3

FloatArray = NDArray[np.float64]
_SMALL = 1e-4  # rad: below this, Taylor series to machine precision
_NEAR_PI = np.pi - 1e-3


def hat(v: FloatArray) -> FloatArray:
    """(n, 3) -> (n, 3, 3) skew matrices."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _coefficients(theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """sin(t)/t, (1 - cos t)/t^2, (t - sin t)/t^3 with series for small t."""
    small = theta < _SMALL
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(t)) / (t * t))
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (t - np.sin(t)) / (t * t * t))
    return a, b, c


def exp(phi: FloatArray) -> FloatArray:
    """(n, 3) rotation vectors -> (n, 3, 3) rotation matrices (Rodrigues)."""
    theta = np.linalg.norm(phi, axis=-1)
    a, b, _ = _coefficients(theta)
    K = hat(phi)
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def right_jacobian(phi: FloatArray) -> FloatArray:
    """(n, 3) -> (n, 3, 3): J_r(phi) = I - b K + c K^2, with exp(phi + d) ~ exp(phi) exp(J_r d)."""
    theta = np.linalg.norm(phi, axis=-1)
    _, b, c = _coefficients(theta)
    K = hat(phi)
    return np.eye(3) - b[..., None, None] * K + c[..., None, None] * (K @ K)


def exp_and_right_jacobian(phi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(exp(phi), J_r(phi))`` sharing one Rodrigues evaluation (the MPC needs both)."""
    theta = np.linalg.norm(phi, axis=-1)
    a, b, c = _coefficients(theta)
    K = hat(phi)
    K2 = K @ K
    eye = np.eye(3)
    bK = b[..., None, None] * K
    cK2 = c[..., None, None] * K2
    return eye + a[..., None, None] * K + b[..., None, None] * K2, eye - bK + cK2


def log(R: FloatArray) -> FloatArray:
    """(n, 3, 3) -> (n, 3) rotation vectors; near pi it defers to the scalar ``so3.log``."""
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    small = theta < _SMALL
    t = np.where(small, 1.0, theta)
    scale = np.where(small, 0.5 + theta * theta / 12.0, t / (2.0 * np.sin(np.minimum(t, _NEAR_PI))))
    out = scale[..., None] * skew
    for i in np.flatnonzero(theta > _NEAR_PI):
        out[i] = so3.log(R[i])
    return out
