"""Independent references for the InEKF tests: exact rigid-body truth and synthetic sensors.

The truth integrates the IMU kinematics ``dR/dt = R hat(w)``, ``dv/dt = R a + g``,
``dp/dt = v`` with the reading held constant over each step (zero-order hold), using
scipy's rotation-vector exponential and 6-point Gauss-Legendre quadrature of
``∫ R(s) a ds`` and ``∫ (dt - s) R(s) a ds`` -- not the filter's Γ functions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
G_WORLD = np.array([0.0, 0.0, -9.81])
# Nominal A1-like foot positions in the body frame, legs FR, FL, RR, RL.
FEET_BODY = np.array(
    [[0.18, -0.13, -0.28], [0.18, 0.13, -0.28], [-0.18, -0.13, -0.28], [-0.18, 0.13, -0.28]]
)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)


@dataclass
class Truth:
    """Rigid-body state (world frame) of the IMU."""

    R: FloatArray
    v: FloatArray
    p: FloatArray


def exact_step(truth: Truth, omega_body: FloatArray, accel_body: FloatArray, dt: float) -> Truth:
    """Advance the truth over ``dt`` with the reading held constant."""
    s = 0.5 * dt * (_GL_X + 1.0)
    w = 0.5 * dt * _GL_W
    rots = Rotation.from_rotvec(s[:, None] * omega_body[None, :]).as_matrix()  # (6, 3, 3)
    ra = truth.R @ (rots @ accel_body).T  # (3, 6): R(s_j) a
    v = truth.v + ra @ w + G_WORLD * dt
    p = truth.p + truth.v * dt + ra @ (w * (dt - s)) + 0.5 * G_WORLD * dt * dt
    r = truth.R @ Rotation.from_rotvec(omega_body * dt).as_matrix()
    return Truth(r, v, p)


def smooth_motion(t: float, wiggle: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """Body angular velocity (rad/s) and world linear acceleration (m/s^2) at time ``t``.

    Small 2 Hz oscillations in every axis (zero-mean acceleration), so a body started at
    0.5 m/s forward keeps trotting forward at about that speed, bobbing and rocking.
    """
    f = 2.0 * np.pi * 2.0  # 2 Hz body oscillation, like a trot at 0.25 s per step
    omega = wiggle * np.array(
        [0.3 * np.sin(f * t), 0.25 * np.sin(f * t + 1.0), 0.15 * np.cos(0.5 * f * t)]
    )
    acc = wiggle * np.array(
        [0.4 * np.cos(f * t), 0.3 * np.cos(f * t + 0.5), 0.5 * np.sin(2.0 * f * t)]
    )
    return omega, acc


def true_imu(
    truth: Truth, t: float, dt: float, wiggle: float = 1.0
) -> tuple[FloatArray, FloatArray]:
    """Noise-free gyro and specific-force readings for the step [t, t + dt].

    The specific force ``R^T (a_world - g)`` uses the rotation at the middle of the step,
    so the integrated truth stays close to the analytic motion.
    """
    omega, acc = smooth_motion(t + 0.5 * dt, wiggle=wiggle)
    r_mid = truth.R @ Rotation.from_rotvec(omega * 0.5 * dt).as_matrix()
    return omega, r_mid.T @ (acc - G_WORLD)


def trot_contacts(t: float, period_s: float = 0.25, overlap_s: float = 0.02) -> BoolArray:
    """Trot contact flags: FR+RL, then FL+RR, each for ``period_s``; all four near a switch."""
    phase = t % (2.0 * period_s)
    first = phase < period_s
    near_switch = min(phase % period_s, period_s - phase % period_s) < 0.5 * overlap_s
    if near_switch:
        return np.ones(4, dtype=bool)
    return np.array([first, not first, not first, first])


def rotation_error(r_hat: FloatArray, r: FloatArray) -> float:
    """Angle (rad) of ``R_hat R^T``."""
    return float(np.linalg.norm(Rotation.from_matrix(r_hat @ r.T).as_rotvec()))


@dataclass
class Trajectory:
    """A truth trajectory sampled at ``t[k] = k dt``; readings ``omega[k]``, ``accel[k]``
    are held over [t[k], t[k+1]]."""

    dt: float
    R: FloatArray  # (n + 1, 3, 3)
    v: FloatArray  # (n + 1, 3)
    p: FloatArray  # (n + 1, 3)
    omega: FloatArray  # (n, 3)
    accel: FloatArray  # (n, 3)


def simulate_truth(
    duration_s: float, dt: float, wiggle: float = 1.0, v0: FloatArray | None = None
) -> Trajectory:
    """Integrate :func:`smooth_motion` from level at (0, 0, 0.28) m with velocity ``v0``."""
    n = round(duration_s / dt)
    v_init = np.array([0.5, 0.0, 0.0]) if v0 is None else np.asarray(v0, dtype=np.float64)
    truth = Truth(np.eye(3), v_init, np.array([0.0, 0.0, 0.28]))
    rs, vs, ps, ws, accs = [truth.R], [truth.v], [truth.p], [], []
    for k in range(n):
        w, a = true_imu(truth, k * dt, dt, wiggle)
        truth = exact_step(truth, w, a, dt)
        rs.append(truth.R)
        vs.append(truth.v)
        ps.append(truth.p)
        ws.append(w)
        accs.append(a)
    return Trajectory(dt, np.array(rs), np.array(vs), np.array(ps), np.array(ws), np.array(accs))


def state_matrix(r: FloatArray, v: FloatArray, p: FloatArray) -> FloatArray:
    """SE_2(3) matrix [[R, v, p], [0, I]]."""
    out = np.eye(5)
    out[:3, :3] = r
    out[:3, 3] = v
    out[:3, 4] = p
    return out
