"""The replay's reference and its controller (:mod:`stepstone.trajopt.replay`).

:class:`GaitReference` is the joint reference and feed-forward torque of a gait at time
t (a cubic Hermite through each phase's nodes, torques linear between nodes);
:class:`GaitTracker` is the :class:`~stepstone.sim.stepping.Controller` that the replay
drives through the shared run-loop core (:func:`stepstone.sim.stepping.drive`): the
optimised torques plus joint PD on the encoder readings.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from stepstone.errors import ConfigError
from stepstone.robot import a1
from stepstone.sim.types import SensorReadings
from stepstone.trajopt.replay_types import FloatArray, ReplayConfig, ReplayPhase


def check_phases(phases: Sequence[ReplayPhase]) -> None:
    if len(phases) == 0:
        raise ConfigError("replay_gait needs at least one phase")
    t_end = float(phases[0].t_s[0])
    if abs(t_end) > 1e-9:
        raise ConfigError(f"the first phase must start at t = 0, not {t_end}")
    for ph in phases:
        n = len(ph.t_s)
        if n < 2 or ph.q.shape != (n, 18) or ph.dq.shape != (n, 18) or ph.tau.shape != (n, 12):
            raise ConfigError(
                f"phase {ph.name}: need t_s (N≥2,), q and dq (N, 18), tau (N, 12); got "
                f"{ph.t_s.shape}, {ph.q.shape}, {ph.dq.shape}, {ph.tau.shape}"
            )
        arrays = (ph.t_s, ph.q, ph.dq, ph.tau)
        if not all(np.isfinite(a).all() for a in arrays) or np.any(np.diff(ph.t_s) <= 0.0):
            raise ConfigError(f"phase {ph.name}: non-finite values or non-increasing t_s")
        if abs(float(ph.t_s[0]) - t_end) > 1e-9:
            raise ConfigError(f"phase {ph.name} starts at {ph.t_s[0]}, previous ended {t_end}")
        if any(leg not in range(4) for leg in ph.contacts):
            raise ConfigError(f"phase {ph.name}: contacts {ph.contacts} not among legs 0..3")
        t_end = float(ph.t_s[-1])


class GaitReference:
    """Joint reference and feed-forward torque at time t (module docstring)."""

    def __init__(self, phases: Sequence[ReplayPhase]) -> None:
        self.phases = tuple(phases)
        self.starts = np.array([float(ph.t_s[0]) for ph in phases])
        self.period = float(phases[-1].t_s[-1])

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q^d, q̇^d (18,) each, τ_opt (12,)) at t ∈ [0, T]."""
        i = int(np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.starts) - 1))
        ph = self.phases[i]
        k = int(np.clip(np.searchsorted(ph.t_s, t, side="right") - 1, 0, len(ph.t_s) - 2))
        h = float(ph.t_s[k + 1] - ph.t_s[k])
        s = float(np.clip((t - ph.t_s[k]) / h, 0.0, 1.0))
        q0, q1 = ph.q[k], ph.q[k + 1]
        v0, v1 = h * ph.dq[k], h * ph.dq[k + 1]
        s2, s3 = s * s, s * s * s
        q = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * v0
        q = q + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * v1
        dq = ((6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * v0) / h
        dq = dq + ((-6 * s2 + 6 * s) * q1 + (3 * s2 - 2 * s) * v1) / h
        tau = (1.0 - s) * ph.tau[k] + s * ph.tau[k + 1]
        return q, dq, tau


class GaitTracker:
    """τ = s τ_opt(t) + Kp (q_j^d(t) − q_j) + Kd (q̇_j^d(t) − q̇_j) on the readings' joint
    encoders (:mod:`stepstone.trajopt.replay`), over one cycle of ``ref`` and then its
    first ``t_first_s`` again (the next cycle's first phase, shifted by Δ).

    The reference time is the step count times ``dt_s`` (one step per physics step), not
    the readings' accumulated ``t_s``, so phase switches fall on exact steps.  Measures
    the largest joint tracking error (``max_track_rad``) and applied torque after the
    motors' clipping (``max_tau_nm``).
    """

    def __init__(
        self, ref: GaitReference, config: ReplayConfig, dt_s: float, t_first_s: float
    ) -> None:
        self.ref, self.config, self.dt_s, self.t_first_s = ref, config, dt_s, t_first_s
        self.n_steps, self.max_track_rad, self.max_tau_nm = 0, 0.0, 0.0

    def reset(self, readings: SensorReadings) -> None:
        self.n_steps, self.max_track_rad, self.max_tau_nm = 0, 0.0, 0.0

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        t, T, dt = self.n_steps * self.dt_s, self.ref.period, self.dt_s
        self.n_steps += 1
        if t < T - 0.5 * dt:
            qr, dqr, tau_ff = self.ref(t)
        else:  # the next cycle's first phase, shifted by Δ
            qr, dqr, tau_ff = self.ref(min(t - T, self.t_first_s))
        qd, dqd = qr[6:], dqr[6:]
        qj, dqj = readings.q_joints, readings.dq_joints
        cfg = self.config
        kp, kd = cfg.kp_nm_per_rad, cfg.kd_nms_per_rad
        tau: FloatArray = cfg.torque_scale * tau_ff + kp * (qd - qj) + kd * (dqd - dqj)
        self.max_track_rad = max(self.max_track_rad, float(np.abs(qd - qj).max()))
        limit = a1.MOTOR_TORQUE_LIMIT_NM
        self.max_tau_nm = max(self.max_tau_nm, float(np.abs(np.clip(tau, -limit, limit)).max()))
        return tau
