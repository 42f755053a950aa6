"""Rotation matrices from and to headings, ZYX Euler angles and (w, x, y, z) quaternions.

Conventions (DESIGN.md): quaternions are (w, x, y, z) as in MuJoCo; ZYX Euler angles are
``theta = (roll φ, pitch θ, yaw ψ)`` in rad with ``R_world_body = R_z(ψ) R_y(θ) R_x(φ)``
(the paper's coordinates of the gait library and the convex baseline). Euler angles appear
only there and in plots: control and estimation work with matrices (:mod:`so3`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def yaw_of(R_world_body: npt.ArrayLike) -> float:
    """Heading (ZYX yaw) of a rotation matrix, rad in (−π, π]: the angle of the body x
    axis projected onto the world xy plane."""
    R = np.asarray(R_world_body, dtype=np.float64)
    return float(math.atan2(R[1, 0], R[0, 0]))


def rot_z(yaw_rad: float | npt.ArrayLike) -> FloatArray:
    """``R_z(ψ)``, the rotation about z by ``yaw_rad``: (3, 3) for a number, shape
    ``yaw.shape + (3, 3)`` for an array of yaws."""
    if isinstance(yaw_rad, (float, int)):  # the planners' case, with math (fast, scalar)
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    y = np.asarray(yaw_rad, dtype=np.float64)
    cy, sy, z, o = np.cos(y), np.sin(y), np.zeros_like(y), np.ones_like(y)
    return np.stack([cy, -sy, z, sy, cy, z, z, z, o], axis=-1).reshape(*y.shape, 3, 3)


def euler_zyx_from_matrix(R_world_body: npt.ArrayLike) -> tuple[float, float, float]:
    """(roll, pitch, yaw) rad with ``R = R_z(yaw) R_y(pitch) R_x(roll)``: roll and yaw in
    (−π, π], pitch in [−π/2, π/2] (at ±π/2, gimbal lock, roll and yaw share one angle)."""
    (r00, _, _), (r10, _, _), (r20, r21, r22) = np.asarray(R_world_body, dtype=np.float64).tolist()
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    return math.atan2(r21, r22), pitch, math.atan2(r10, r00)


def matrix_from_euler_zyx(theta_rad: npt.ArrayLike) -> FloatArray:
    """``R_z(yaw) R_y(pitch) R_x(roll)`` (3, 3) for ``theta_rad = (roll, pitch, yaw)``."""
    theta = np.asarray(theta_rad, dtype=np.float64)
    cr, sr = np.cos(theta[0]), np.sin(theta[0])
    cp, sp = np.cos(theta[1]), np.sin(theta[1])
    cy, sy = np.cos(theta[2]), np.sin(theta[2])
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def omega_body_from_euler_zyx_rates(
    theta_rad: npt.ArrayLike, dtheta_radps: npt.ArrayLike
) -> FloatArray:
    """Body angular velocity ``ω_body = E(Θ) Θ̇`` (rad/s) of ZYX Euler angles and their rates,
    ``E = [[1, 0, −sin θ], [0, cos φ, sin φ cos θ], [0, −sin φ, cos φ cos θ]]``; both
    arguments (..., 3), the result too."""
    th = np.asarray(theta_rad, dtype=np.float64)
    dth = np.asarray(dtheta_radps, dtype=np.float64)
    cr, sr = np.cos(th[..., 0]), np.sin(th[..., 0])
    cp, sp = np.cos(th[..., 1]), np.sin(th[..., 1])
    return np.stack(
        [
            dth[..., 0] - sp * dth[..., 2],
            cr * dth[..., 1] + sr * cp * dth[..., 2],
            -sr * dth[..., 1] + cr * cp * dth[..., 2],
        ],
        axis=-1,
    )


def quat_wxyz_from_half_angles(cos_half: Sequence[Any], sin_half: Sequence[Any]) -> tuple[Any, ...]:
    """(w, x, y, z) of ``R_z(yaw) R_y(pitch) R_x(roll)`` from the cosines and sines of
    (roll/2, pitch/2, yaw/2). Plain arithmetic, so it serves numbers and symbols alike:
    :func:`stepstone.trajopt.euler.euler_zyx_to_quat` passes CasADi expressions."""
    cr, cp, cy = cos_half
    sr, sp, sy = sin_half
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )


def quat_wxyz_from_euler_zyx(theta_rad: npt.ArrayLike) -> FloatArray:
    """Unit quaternion (w, x, y, z) of ``R_z(yaw) R_y(pitch) R_x(roll)``, theta = (roll,
    pitch, yaw) rad."""
    half = [float(a) / 2 for a in np.asarray(theta_rad, dtype=np.float64)]
    cos_half, sin_half = [math.cos(a) for a in half], [math.sin(a) for a in half]
    return np.array(quat_wxyz_from_half_angles(cos_half, sin_half), dtype=np.float64)


def matrix_from_quat_wxyz(quat_wxyz: npt.ArrayLike) -> FloatArray:
    """Rotation matrix of a (w, x, y, z) quaternion, normalised first: (4,) -> (3, 3), or a
    stack (..., 4) -> (..., 3, 3). The same arithmetic as MuJoCo's ``mju_quat2Mat``."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    q = q / (np.linalg.norm(q) if q.ndim == 1 else np.linalg.norm(q, axis=-1, keepdims=True))
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    ww, wx, wy, wz = w * w, w * x, w * y, w * z
    xx, xy, xz, yy, yz, zz = x * x, x * y, x * z, y * y, y * z, z * z
    entries = [
        (ww - yy) + (xx - zz), 2 * (xy - wz), 2 * (xz + wy),
        2 * (xy + wz), (ww + yy) - (xx + zz), 2 * (yz - wx),
        2 * (xz - wy), 2 * (yz + wx), (ww - yy) - (xx - zz),
    ]  # fmt: skip
    return np.stack(entries, axis=-1).reshape(*q.shape[:-1], 3, 3)


def quat_wxyz_from_matrix(R: npt.ArrayLike) -> FloatArray:
    """Unit quaternion (w, x, y, z) with w ≥ 0 of a (3, 3) rotation matrix (Shepperd's
    method: the largest of |w|, |x|, |y|, |z| is taken from the diagonal, the rest from
    the off-diagonal sums and differences, so it is accurate for every rotation)."""
    # Python floats: the same IEEE arithmetic as numpy scalars, without their overhead.
    m = np.asarray(R, dtype=np.float64).tolist()
    trace = m[0][0] + m[1][1] + m[2][2]
    diag = (m[0][0], m[1][1], m[2][2])
    i = max(range(3), key=diag.__getitem__)  # the first largest, as np.argmax
    if trace >= diag[i]:
        w = 0.5 * math.sqrt(max(0.0, 1.0 + trace))
        q = [w, (m[2][1] - m[1][2]) / (4 * w), (m[0][2] - m[2][0]) / (4 * w),
             (m[1][0] - m[0][1]) / (4 * w)]  # fmt: skip
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        v = 0.5 * math.sqrt(max(0.0, 1.0 + m[i][i] - m[j][j] - m[k][k]))
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (m[k][j] - m[j][k]) / (4 * v)
        q[1 + i], q[1 + j], q[1 + k] = (
            v,
            (m[j][i] + m[i][j]) / (4 * v),
            (m[k][i] + m[i][k]) / (4 * v),
        )
    out = np.array(q, dtype=np.float64)
    return -out if out[0] < 0.0 else out
