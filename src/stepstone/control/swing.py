"""Swing-leg control: a Bézier foot trajectory and the paper's task-space PD.

Agrawal et al. (ICRA 2022, "Swing leg control") track a Bézier foot trajectory that
starts at the true foot position at lift-off and ends at the planned foothold, with

    τ_sw = J_swᵀ ( −K_p (p − p_d) − K_d (ṗ − ṗ_d) ),

where p, ṗ are the foot position and velocity and J_sw the foot Jacobian, all in the
*trunk* frame (x forward, y left, z up; J from :class:`stepstone.robot.kinematics.LegKinematics`,
so ṗ = J(q) q̇ for this leg's three joints).  A trajectory planned in the world is
brought into the trunk frame by :func:`world_to_body_target`:

    p_body = Rᵀ (p_w − p_base),   v_body = Rᵀ (v_w − v_base) − ω_body × p_body,

with R = R_world_body, p_base / v_base the trunk origin's world position / velocity and
ω_body the trunk angular velocity in the trunk frame.

The curve (:class:`SwingTrajectory`) is one degree-5 Bézier in 3-D with control points

    xy: P0, P0, P0, P1, P1, P1        (zero velocity and acceleration at both ends)
    z:  z0, z0, a,  b,  z1, z1        (zero vertical velocity at both ends)

where a, b are solved so that z(½) = z_apex and ż(½) = 0: the apex is reached exactly at
mid-swing.  z_apex = max(z0, z1) + apex_height_m.  The phase s = t / duration runs 0 → 1;
derivatives are returned with respect to *time* (m/s, m/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from stepstone.errors import ConfigError, check_fields, check_range

FloatArray = NDArray[np.float64]

_BINOM5 = np.array([1.0, 5.0, 10.0, 10.0, 5.0, 1.0])
_BINOM4 = np.array([1.0, 4.0, 6.0, 4.0, 1.0])
_BINOM3 = np.array([1.0, 3.0, 3.0, 1.0])


def _vec3(name: str, value: npt.ArrayLike) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    # The sum is finite iff every entry is (for these magnitudes), and cheaper to test.
    if arr.shape != (3,) or not math.isfinite(arr.sum()):
        raise ConfigError(f"{name} must be a finite (3,) vector, got {value!r}")
    return arr


_POWERS = {n: (np.arange(n + 1, dtype=np.float64), np.arange(n, -1, -1, dtype=np.float64))
           for n in (3, 4, 5)}  # fmt: skip


def _bernstein(coeffs: FloatArray, s: float) -> FloatArray:
    i, n_minus_i = _POWERS[len(coeffs) - 1]
    return np.asarray(coeffs * s**i * (1.0 - s) ** n_minus_i, dtype=np.float64)


def bezier_weights(s: float, duration_s: float) -> FloatArray:
    """(2, 11) weights W with ``W @ [control_points; velocity_control_points]`` = (position,
    velocity) at phase ``s`` in [0, 1]: the Bernstein polynomials of degree 5 and 4 (the
    latter over ``duration_s``), evaluated in plain floats (one small array for all legs)."""
    u = 1.0 - s
    s2, u2 = s * s, u * u
    k = 1.0 / duration_s
    return np.array(
        [
            [u2 * u2 * u, 5.0 * s * u2 * u2, 10.0 * s2 * u2 * u, 10.0 * s2 * s * u2,
             5.0 * s2 * s2 * u, s2 * s2 * s, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, k * u2 * u2, k * 4.0 * s * u2 * u,
             k * 6.0 * s2 * u2, k * 4.0 * s2 * s * u, k * s2 * s2],
        ]
    )  # fmt: skip


class SwingTrajectory:
    """Foot path from ``p_start_world`` (lift-off) to ``p_end_world`` (touchdown).

    apex_height_m: height of the apex above the higher end point, allowed [0, 0.3] m.
    duration_s: swing time, allowed (0, 10] s.  Any frame works (the points' frame);
    the name says world because the planner gives world footholds.
    """

    def __init__(
        self,
        p_start_world: npt.ArrayLike,
        p_end_world: npt.ArrayLike,
        apex_height_m: float,
        duration_s: float,
    ) -> None:
        p0 = _vec3("p_start_world", p_start_world)
        p1 = _vec3("p_end_world", p_end_world)
        self.apex_height_m = check_range("apex_height_m", apex_height_m, 0.0, 0.3)
        d = float(duration_s)
        if not (math.isfinite(d) and 0.0 < d <= 10.0):
            raise ConfigError(f"duration_s={duration_s!r} is out of range: allowed (0, 10] s")
        self.duration_s = d
        self.p_start = p0
        self.p_end = p1
        z0, z1 = p0[2], p1[2]
        self.z_apex = max(z0, z1) + self.apex_height_m
        # z(1/2) = (6 z0 + 10 a + 10 b + 6 z1) / 32 = z_apex;
        # z'(1/2) ∝ 2 (b - a) - 4 (z0 - z1) = 0.
        total = (32.0 * self.z_apex - 6.0 * (z0 + z1)) / 10.0
        diff = 2.0 * (z0 - z1)
        a, b = 0.5 * (total - diff), 0.5 * (total + diff)
        ctrl = np.array([p0, p0, p0, p1, p1, p1])
        ctrl[:, 2] = (z0, z0, a, b, z1, z1)
        self.control_points = ctrl  # (6, 3)
        self._d1 = 5.0 * np.diff(ctrl, axis=0)  # (5, 3): control points of dB/ds
        self._d2 = 4.0 * np.diff(self._d1, axis=0)  # (4, 3): of d²B/ds²

    @property
    def velocity_control_points(self) -> FloatArray:
        """(5, 3) control points of dB/ds (the phase derivative; divide by the duration
        for a velocity)."""
        return self._d1

    def position(self, s: float) -> FloatArray:
        """Foot position at swing phase ``s`` (clamped to [0, 1]), m."""
        s = min(max(float(s), 0.0), 1.0)
        return _bernstein(_BINOM5, s) @ self.control_points

    def velocity(self, s: float) -> FloatArray:
        """d p / d t at swing phase ``s``, m/s (zero outside [0, 1])."""
        s = float(s)
        if not (0.0 <= s <= 1.0):
            return np.zeros(3)
        return (_bernstein(_BINOM4, s) @ self._d1) / self.duration_s

    def acceleration(self, s: float) -> FloatArray:
        """d² p / d t² at swing phase ``s``, m/s² (zero outside [0, 1])."""
        s = float(s)
        if not (0.0 <= s <= 1.0):
            return np.zeros(3)
        return (_bernstein(_BINOM3, s) @ self._d2) / self.duration_s**2

    def at_time(self, t_in_swing_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(position, velocity, acceleration) at ``t_in_swing_s`` seconds after lift-off."""
        s = float(t_in_swing_s) / self.duration_s
        return self.position(s), self.velocity(s), self.acceleration(s)

    def target_at_time(self, t_in_swing_s: float) -> tuple[FloatArray, FloatArray]:
        """(position, velocity) only: what the swing PD tracks."""
        s = float(t_in_swing_s) / self.duration_s
        return self.position(s), self.velocity(s)


def _gains(name: str, value: npt.ArrayLike) -> FloatArray:
    g = np.asarray(value, dtype=np.float64)
    if g.shape != (3,):
        g = np.broadcast_to(g, (3,)).copy()
    if not (np.isfinite(g).all() and g.min() >= 0.0):
        raise ConfigError(f"{name} must be 3 finite non-negative gains, got {value!r}")
    return g


@dataclass(frozen=True)
class SwingConfig:
    """Swing settings: apex height (m, [0, 0.3]) and the diagonal task-space PD gains in the
    trunk frame, kp (N/m, each [0, 5000]) and kd (N s/m, each [0, 200]).

    The defaults were tuned on the A1 with its trunk fixed, 500 Hz control, no
    feed-forward: a 10 cm step with an 8 cm apex in 0.25 s is tracked to about 0.9 cm
    RMS (0.7 cm at touchdown).  kp = 700, kd = 20 lags to about 1.7 cm RMS.
    """

    apex_height_m: float = 0.08
    kp: tuple[float, float, float] = (1500.0, 1500.0, 1500.0)
    kd: tuple[float, float, float] = (40.0, 40.0, 40.0)

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("apex_height_m", self.apex_height_m, 0.0, 0.3)
        for name, gains, hi in (("kp", self.kp, 5000.0), ("kd", self.kd, 200.0)):
            if len(gains) != 3:
                raise ConfigError(f"{name} must have 3 entries (x, y, z), got {gains!r}")
            for axis, g in zip("xyz", gains, strict=True):
                check_range(f"{name}[{axis}]", g, 0.0, hi)


def _stack3(name: str, value: npt.ArrayLike, n: int) -> FloatArray:
    """(n, 3) finite array from one (3,) vector (broadcast) or a stack of n."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == (3,):
        arr = np.broadcast_to(arr, (n, 3))
    if arr.shape != (n, 3) or not math.isfinite(arr.sum()):
        raise ConfigError(f"{name} must be finite with shape (3,) or ({n}, 3), got {arr.shape}")
    return arr


def _leading(J: npt.ArrayLike, name: str) -> tuple[FloatArray, int, bool]:
    arr = np.asarray(J, dtype=np.float64)
    single = arr.shape == (3, 3)
    if single:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (3, 3) or not math.isfinite(arr.sum()):
        raise ConfigError(f"{name} must be finite with shape (3, 3) or (n, 3, 3), got {arr.shape}")
    return arr, arr.shape[0], single


def swing_torques(
    J_body: npt.ArrayLike,
    p_foot_body: npt.ArrayLike,
    v_foot_body: npt.ArrayLike,
    p_des_body: npt.ArrayLike,
    v_des_body: npt.ArrayLike,
    kp: npt.ArrayLike,
    kd: npt.ArrayLike,
    f_ff_body: npt.ArrayLike | None = None,
) -> FloatArray:
    """Joint torques of swing legs: τ = Jᵀ(−K_p (p − p_d) − K_d (ṗ − ṗ_d) + f_ff), N m.

    J_body: (3, 3) foot Jacobian of one leg in the trunk frame, or (n, 3, 3) for n legs
    (then the vectors are (n, 3) or shared (3,)); positions (m) and velocities (m/s) in
    the trunk frame; kp, kd: scalars or (3,) diagonal gains; f_ff_body: optional
    feed-forward force on the foot in the trunk frame, N (default none: the paper's pure
    PD).  Returns (3,) for one leg, (n, 3) for n.
    """
    J, n, single = _leading(J_body, "J_body")
    e_p = _stack3("p_foot_body", p_foot_body, n) - _stack3("p_des_body", p_des_body, n)
    e_v = _stack3("v_foot_body", v_foot_body, n) - _stack3("v_des_body", v_des_body, n)
    ff = None if f_ff_body is None else _stack3("f_ff_body", f_ff_body, n)
    tau = pd_torques_unchecked(J, e_p, e_v, _gains("kp", kp), _gains("kd", kd), ff)
    return np.asarray(tau[0] if single else tau, dtype=np.float64)


def pd_torques_unchecked(
    J: FloatArray,
    e_p: FloatArray,
    e_v: FloatArray,
    kp: FloatArray,
    kd: FloatArray,
    f_ff: FloatArray | None = None,
) -> FloatArray:
    """Jᵀ(−K_p e_p − K_d e_v (+ f_ff)) for (n, 3, 3) Jacobians and (n, 3) errors, unchecked
    (the core of :func:`swing_torques`, for callers whose inputs are already valid)."""
    force = -kp * e_p - kd * e_v
    if f_ff is not None:
        force = force + f_ff
    return np.asarray((np.swapaxes(J, 1, 2) @ force[:, :, None])[:, :, 0])  # row l: J_lᵀ f_l


def world_to_body_target(
    p_des_world: npt.ArrayLike,
    v_des_world: npt.ArrayLike,
    p_base_world: npt.ArrayLike,
    v_base_world: npt.ArrayLike,
    R_world_body: npt.ArrayLike,
    omega_body: npt.ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """World-frame foot targets (m, m/s) as seen from the moving trunk.

    Returns ``(p_body, v_body)`` with p_body = Rᵀ(p_w − p_base) and
    v_body = Rᵀ(v_w − v_base) − ω_body × p_body (the rate of change of p_body).  The
    targets may be one (3,) point or a stack (n, 3); the trunk's pose and twist are one.
    """
    R = np.asarray(R_world_body, dtype=np.float64)
    if R.shape != (3, 3) or not math.isfinite(R.sum()):
        raise ConfigError(f"R_world_body must be a finite (3, 3) matrix, got shape {R.shape}")
    single = np.shape(p_des_world) == (3,)
    n = 1 if single else int(np.shape(p_des_world)[0])
    p_rel = _stack3("p_des_world", p_des_world, n) - _stack3("p_base_world", p_base_world, n)
    v_rel = _stack3("v_des_world", v_des_world, n) - _stack3("v_base_world", v_base_world, n)
    w = _stack3("omega_body", omega_body, 1)[0]
    p_body, v_body = to_body_unchecked(p_rel, v_rel, R, w)
    if single:
        return np.asarray(p_body[0], dtype=np.float64), np.asarray(v_body[0], dtype=np.float64)
    return np.asarray(p_body, dtype=np.float64), np.asarray(v_body, dtype=np.float64)


def to_body_unchecked(
    p_rel: FloatArray, v_rel: FloatArray, R: FloatArray, omega_body: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(Rᵀ p_rel, Rᵀ v_rel − ω × Rᵀ p_rel) row-wise for (n, 3) stacks, unchecked (the core
    of :func:`world_to_body_target`)."""
    w0, w1, w2 = omega_body.tolist()
    w_hat_t = np.array([[0.0, w2, -w1], [-w2, 0.0, w0], [w1, -w0, 0.0]])  # rows: p ↦ ω × p
    p_body = p_rel @ R  # rows: Rᵀ p
    return p_body, v_rel @ R - p_body @ w_hat_t
