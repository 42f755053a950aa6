"""The rotation group SO(3): hat/vee, exponential and logarithm, and their Jacobians.

Rotations are (3, 3) float arrays ``R`` with ``RᵀR = I`` and ``det R = +1``; tangent
vectors ("rotation vectors", exponential coordinates) are (3,) arrays in radians.
These functions are frame-agnostic: for ``R = R_world_body`` a vector ``phi`` used as
``R exp(phi)`` is expressed in the *body* frame (right perturbation), and as
``exp(phi) R`` in the *world* frame (left perturbation). The geometric MPC of Agrawal et
al. (ICRA 2022, "Geometric Model Predictive Control for Stance Legs") uses the right
(body-frame) convention throughout: the orientation update ``R_{k+1} = R_k ΔR_k`` with
``ΔR_k = exp(Δt ω̂_k)`` and the variation ``δR = R^d η̂`` of its eq. (variation_rotmat).

Formulas, with ``θ = |φ|``:

* ``hat(a) b = a × b``; ``vee`` is its inverse on skew-symmetric matrices.
* ``exp(φ) = I + (sin θ/θ) φ̂ + ((1 − cos θ)/θ²) φ̂²``  (Rodrigues).
* ``log(R)``: the φ with ``|φ| ≤ π`` and ``exp(φ) = R``; near π the axis is read
  from the symmetric part of ``R`` (the skew part vanishes there).
* right Jacobian ``J_r(φ) = I − ((1 − cos θ)/θ²) φ̂ + ((θ − sin θ)/θ³) φ̂²`` so that
  ``exp(φ + δ) ≈ exp(φ) exp(J_r(φ) δ)``; left Jacobian ``J_l(φ) = J_r(−φ) = exp(φ) J_r(φ)``
  so that ``exp(φ + δ) ≈ exp(J_l(φ) δ) exp(φ)``;
  ``J_r⁻¹(φ) = I + ½ φ̂ + (1/θ² − (1 + cos θ)/(2θ sin θ)) φ̂²`` (singular at θ = 2π).

Small angles. Every coefficient switches from its closed form to its Taylor series below
a fixed angle, so every function is accurate to rounding at and near 0:

* :func:`coefficients` (the Rodrigues coefficients, and the fourth one of Hartley's Γ2,
  :mod:`stepstone.geometry.gamma`): four-term series below :data:`SERIES_BELOW_RAD`
  = 0.1 rad. Γ2's ``(θ² + 2 cos θ − 2)/(2θ⁴)`` loses ~4 digits per decade of θ to
  cancellation, so its closed form is good to ~2e-11 only from 0.1 up; the series'
  largest relative error there is 3e-14 (in sin θ/θ, which multiplies a φ̂ of norm
  ≤ 0.1: ≤ 3e-15 in ``exp``). The InEKF's numerics are these exactly.
* θ/sin θ in :func:`log` and the J⁻¹ coefficient: three-term series below
  :data:`SHORT_SERIES_BELOW_RAD` = 1e-2 rad (truncation ≤ 2e-15 there).
* The batched maps (:mod:`stepstone.geometry.so3_batch`) have their own, documented there.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from stepstone.errors import ConfigError

FloatArray = npt.NDArray[np.float64]

#: rad: below it :func:`coefficients` uses its four-term Taylor series (module docstring).
SERIES_BELOW_RAD = 0.1
#: rad: below it θ/sin θ (in :func:`log`) and the J⁻¹ coefficient use three-term series.
SHORT_SERIES_BELOW_RAD = 1e-2


def _as_vec3(name: str, value: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise ConfigError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ConfigError(f"{name} must be finite, got {arr}")
    return arr


def _as_mat3(name: str, value: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3, 3):
        raise ConfigError(f"{name} must have shape (3, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ConfigError(f"{name} must be finite, got {arr}")
    return arr


def hat(v: npt.ArrayLike) -> FloatArray:
    """Skew-symmetric matrix ``v̂`` with ``v̂ b = v × b`` (v: (3,), any frame)."""
    x, y, z = _as_vec3("v", v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(M: npt.ArrayLike) -> FloatArray:
    """Inverse of :func:`hat`: the vector of the skew part ``½(M − Mᵀ)`` of a (3, 3) M.

    For skew-symmetric M this reads off ``(M[2,1], M[0,2], M[1,0])``; for any other M it
    returns the vee of its skew-symmetric part (the projection onto so(3)).
    """
    m = _as_mat3("M", M)
    return 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])


def coefficients(theta: float) -> tuple[float, float, float, float]:
    """(sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³, (θ² + 2 cos θ − 2)/(2θ⁴)) for θ ≥ 0.

    The Rodrigues coefficients of exp and the Jacobians, and the fourth of Hartley's Γ2;
    Taylor series below :data:`SERIES_BELOW_RAD` (module docstring).
    """
    if theta < SERIES_BELOW_RAD:
        t2 = theta * theta
        return (
            1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0)),
            0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)),
            1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)),
            1.0 / 24.0 - t2 / 720.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0)),
        )
    s, c = math.sin(theta), math.cos(theta)
    t2 = theta * theta
    return (
        s / theta,
        (1.0 - c) / t2,
        (theta - s) / (t2 * theta),
        (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2),
    )


def rodrigues_coefficients(theta: float) -> tuple[float, float, float]:
    """(sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³): the first three of :func:`coefficients`."""
    a, b, c, _ = coefficients(theta)
    return a, b, c


def exp(phi: npt.ArrayLike) -> FloatArray:
    """Rotation matrix ``exp(φ̂)`` of the rotation vector φ (rad), by Rodrigues' formula."""
    p = _as_vec3("phi", phi)
    a, b, _, _ = coefficients(float(np.linalg.norm(p)))
    K = hat(p)
    return np.eye(3) + a * K + b * (K @ K)


def log(R: npt.ArrayLike) -> FloatArray:
    """Rotation vector φ with ``|φ| ≤ π`` and ``exp(φ̂) = R`` (R: (3, 3) rotation matrix).

    The angle is ``atan2(|w|, (tr R − 1)/2)`` with ``w = vee(R)`` (= sin θ · axis), which
    is accurate over the whole range. For θ > π/2 the axis ``n`` comes from the symmetric
    part, ``(R + Rᵀ)/2 = cos θ I + (1 − cos θ) n nᵀ``, its sign from w. At θ = π exactly
    both ±π·n are logarithms; one of them is returned.
    """
    m = _as_mat3("R", R)
    w = vee(m)
    s = float(np.linalg.norm(w))
    c = 0.5 * (float(np.trace(m)) - 1.0)
    theta = math.atan2(s, c)
    if theta < SHORT_SERIES_BELOW_RAD:
        t2 = theta * theta
        return w * (1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0)  # θ / sin θ
    if c >= 0.0:
        return w * (theta / s)
    nnT = (0.5 * (m + m.T) - c * np.eye(3)) / (1.0 - c)
    i = int(np.argmax(np.diag(nnT)))
    n = nnT[:, i] / math.sqrt(max(nnT[i, i], 1e-300))
    n = n / float(np.linalg.norm(n))
    if float(n @ w) < 0.0:
        n = -n
    return theta * n


def right_jacobian(phi: npt.ArrayLike) -> FloatArray:
    """Right Jacobian ``J_r(φ)``: ``exp(φ + δ) = exp(φ) exp(J_r(φ) δ) + O(|δ|²)``."""
    p = _as_vec3("phi", phi)
    _, b, c, _ = coefficients(float(np.linalg.norm(p)))
    K = hat(p)
    return np.eye(3) - b * K + c * (K @ K)


def left_jacobian(phi: npt.ArrayLike) -> FloatArray:
    """Left Jacobian ``J_l(φ) = J_r(−φ)``: ``exp(φ + δ) = exp(J_l(φ) δ) exp(φ) + O(|δ|²)``."""
    p = _as_vec3("phi", phi)
    _, b, c, _ = coefficients(float(np.linalg.norm(p)))
    K = hat(p)
    return np.eye(3) + b * K + c * (K @ K)


def _inverse_coefficient(theta: float) -> float:
    """1/θ² − (1 + cos θ)/(2θ sin θ) = (1 − (θ/2) cot(θ/2))/θ²."""
    if theta < SHORT_SERIES_BELOW_RAD:
        t2 = theta * theta
        return 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    half = 0.5 * theta
    return (1.0 - half * math.cos(half) / math.sin(half)) / theta**2


def _check_invertible(theta: float) -> None:
    if theta >= 2.0 * math.pi - 1e-6:
        raise ConfigError(f"|phi|={theta!r} rad: the SO(3) Jacobian is singular; need |phi| < 2π")


def right_jacobian_inv(phi: npt.ArrayLike) -> FloatArray:
    """Inverse right Jacobian ``J_r(φ)⁻¹`` (defined for |φ| < 2π)."""
    p = _as_vec3("phi", phi)
    theta = float(np.linalg.norm(p))
    _check_invertible(theta)
    K = hat(p)
    return np.eye(3) + 0.5 * K + _inverse_coefficient(theta) * (K @ K)


def left_jacobian_inv(phi: npt.ArrayLike) -> FloatArray:
    """Inverse left Jacobian ``J_l(φ)⁻¹ = J_r(−φ)⁻¹`` (defined for |φ| < 2π)."""
    p = _as_vec3("phi", phi)
    theta = float(np.linalg.norm(p))
    _check_invertible(theta)
    K = hat(p)
    return np.eye(3) - 0.5 * K + _inverse_coefficient(theta) * (K @ K)


def project_to_so3(M: npt.ArrayLike) -> FloatArray:
    """Nearest rotation to M in the Frobenius norm: ``U diag(1, 1, det(U Vᵀ)) Vᵀ`` (SVD)."""
    m = _as_mat3("M", M)
    U, _, Vt = np.linalg.svd(m)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(U @ Vt))) or 1.0])
    return np.asarray(U @ D @ Vt, dtype=np.float64)
