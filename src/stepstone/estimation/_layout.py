"""Per-size constants and work buffers of the InEKF (private to ``inekf``).

A state with ``k`` feet has error dimension ``n = 9 + 3k (+ 6 biases)``, ordered
(rotation, velocity, position, feet.., gyro bias, accel bias). Everything that depends
only on ``k`` and ``dt`` is built once here: ``exp(N dt)``, the bias-block factor
``-(I dt + N dt^2/2 + N^2 dt^3/6)``, the noise factor ``F`` with ``F F^T = Ĝ Q Ĝ^T dt``,
the measurement matrix ``H`` and scratch arrays that ``propagate``/``correct`` fill.
"""

from __future__ import annotations

import numpy as np

from stepstone.estimation.config import FloatArray, InEKFConfig
from stepstone.geometry.so3 import hat

NAV = 9  # rotation, velocity, position


class Layout:
    """Constant matrices and work buffers for a state with ``k`` feet (one per k)."""

    def __init__(self, k: int, cfg: InEKFConfig) -> None:
        self.k = k
        self.nn = nn = NAV + 3 * k
        self.n = n = nn + (6 if cfg.estimate_bias else 0)
        q = np.zeros(n)  # the diagonal part of Ĝ Q Ĝ^T per second
        q[3:6] = cfg.accel_noise_density**2
        q[NAV:nn] = cfg.foot_slip_noise_density**2
        q[nn : nn + 3] = cfg.gyro_bias_random_walk**2
        q[nn + 3 :] = cfg.accel_bias_random_walk**2
        self._q_sqrt = np.sqrt(q)
        self._sigma_g = cfg.gyro_noise_density
        # Ĝ Q Ĝ^T dt = F F^T, F = sqrt(dt) [σ_g Λ | diag(sqrt q)]; Λ's lower rows vary.
        self.noise_factor = np.zeros((n, 3 + n))
        self.sigma_g_sqrt_dt = 0.0
        self.lam = np.zeros((nn, 3))  # Λ = (I, hat(v), hat(p), hat(d_i)..)
        self.lam[:3] = np.eye(3)
        self.bias_in = np.zeros((nn, 6))  # [Λ R | E_v R] = -B
        h = np.zeros((3 * k, n))
        for j in range(k):
            h[3 * j : 3 * j + 3, 6:9] = -np.eye(3)
            h[3 * j : 3 * j + 3, NAV + 3 * j : NAV + 3 * j + 3] = np.eye(3)
        self.h = h
        self.feet_diagonal = np.arange(NAV, nn)  # the feet's diagonal entries of P
        self.ht = np.ascontiguousarray(h.T)
        self.kin_noise = np.eye(3 * k) * cfg.kinematic_noise_std_m**2
        # (row, column) of every entry of the k diagonal 3x3 blocks of S, block by block
        # in row-major order: S[blocks] += noise.ravel() adds all k noise blocks at once.
        blk, row, col = np.meshgrid(np.arange(k), np.arange(3), np.arange(3), indexing="ij")
        self.blocks = ((3 * blk + row).ravel(), (3 * blk + col).ravel())
        self.rhs = np.zeros((3 * k, n + 1))  # [H P | z], multiplied by L^-1
        self.lift = np.zeros((6, 5 + k))  # [[X], [0 | Δ]] for exp(δ) X
        self._dt = -1.0
        self.phi = np.eye(n)
        self.t_neg = np.zeros((nn, nn))
        self.gravity_step = np.zeros((3, 5))

    def set_dt(self, dt: float, g: FloatArray) -> None:
        """Cache everything that depends on dt only: exp(N dt), the bias-block factor, F."""
        if dt == self._dt:
            return
        i3, g_hat, dt2 = np.eye(3), hat(g), dt * dt
        phi = np.eye(self.n)
        phi[3:6, 0:3] = g_hat * dt
        phi[6:9, 0:3] = g_hat * (0.5 * dt2)
        phi[6:9, 3:6] = i3 * dt
        t = np.eye(self.nn) * dt  # I dt + N dt^2/2 + N^2 dt^3/6
        t[3:6, 0:3] = g_hat * (0.5 * dt2)
        t[6:9, 0:3] = g_hat * (dt2 * dt / 6.0)
        t[6:9, 3:6] = i3 * (0.5 * dt2)
        root = np.sqrt(dt)
        self.sigma_g_sqrt_dt = self._sigma_g * root
        self.noise_factor[:3, :3] = i3 * self.sigma_g_sqrt_dt
        self.noise_factor[:, 3:] = np.diag(self._q_sqrt * root)
        self.gravity_step[:, 3] = g * dt
        self.gravity_step[:, 4] = g * (0.5 * dt2)
        self.phi, self.t_neg, self._dt = phi, -t, dt
