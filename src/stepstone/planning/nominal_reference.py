"""A velocity-command reference for the stance MPC, Raibert footholds, and the horizon's
foot positions (a stand-in until the gait library provides references and footholds).

Frames: world z up; the command (vx, vy) is in the *heading* frame (the trunk frame
turned by yaw only), the yaw rate about world z.  From the measured state (p0, ψ0 = yaw
of R_world_body) the reference at τ seconds ahead is

    ψ(τ) = ψ0 + ω τ,   p_xy(τ) = p0_xy + ∫₀^τ R_z(ψ(s)) v_cmd ds   (closed form: an arc),
    p_z = height_m,  R = R_z(ψ(τ)) (roll = pitch = 0),  v = R_z(ψ(τ)) v_cmd,
    omega_body = (0, 0, ω).

So the reference restarts at the measured xy and yaw each MPC cycle (a velocity
reference, not a position one).  Note ``p_world`` of :class:`RigidBodyState` is the CoM;
this reference treats the trunk origin as the CoM.

Raibert foothold for a touchdown τ_td ahead (all world frame, xy only, z = ground)::

    p = hip_xy(τ_td) + (T_st / 2) v_cmd(τ_td) + k_v (v − v_cmd) + ½ (h / g) v × ω_cmd

hip_xy(τ_td) is the leg's nominal foot point (under the thigh joint, see
:func:`hip_footprint_body`) carried by the reference pose at τ_td; v the measured trunk
velocity.  The centrifugal term uses h/g (s²), not the √(h/g) sometimes printed, so that
it is a length (as in MIT's Cheetah software).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from stepstone.errors import ConfigError, check_fields, check_range
from stepstone.geometry import rot_z, yaw_of
from stepstone.planning.gait_schedule import TIME_EPS_S, TrotSchedule
from stepstone.robot import a1
from stepstone.robot.single_body import RigidBodyState

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class VelocityCommand:
    """Desired motion: vx, vy (m/s, heading frame; |vx| <= 2, |vy| <= 1), yaw rate
    (rad/s, |.| <= 2) and trunk height above the ground (m, [0.15, 0.35])."""

    vx_mps: float = 0.0
    vy_mps: float = 0.0
    yaw_rate_radps: float = 0.0
    height_m: float = a1.NOMINAL_STANDING_HEIGHT_M

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("vx_mps", self.vx_mps, -2.0, 2.0)
        check_range("vy_mps", self.vy_mps, -1.0, 1.0)
        check_range("yaw_rate_radps", self.yaw_rate_radps, -2.0, 2.0)
        check_range("height_m", self.height_m, 0.15, 0.35)


@dataclass(frozen=True)
class ReferenceConfig:
    """horizon (steps, 1-100) and dt_s (s, [1e-3, 0.5]) of the MPC; raibert_gain_s: k_v
    (s, [0, 1]); centrifugal: add the ½ (h/g) v × ω term; gravity_mps2 (> 0)."""

    horizon: int = 10
    dt_s: float = 0.05
    raibert_gain_s: float = 0.03
    centrifugal: bool = True
    gravity_mps2: float = 9.81

    def __post_init__(self) -> None:
        check_fields(self)
        if int(self.horizon) != self.horizon or not (1 <= self.horizon <= 100):
            raise ConfigError(f"horizon={self.horizon!r} is out of range: allowed 1-100 steps")
        check_range("dt_s", self.dt_s, 1e-3, 0.5)
        check_range("raibert_gain_s", self.raibert_gain_s, 0.0, 1.0)
        check_range("gravity_mps2", self.gravity_mps2, 0.1, 100.0)


def hip_footprint_body(leg: int) -> FloatArray:
    """(3,) the leg's nominal foot point in the trunk frame, z = 0: under the thigh joint
    (hip offset plus the abduction link), where the foot sits in the nominal stance."""
    side = a1.LEG_SIDE_SIGN[leg] * (a1.HIP_OFFSET_Y_M + a1.THIGH_OFFSET_Y_M)
    return np.array([a1.LEG_FRONT_SIGN[leg] * a1.HIP_OFFSET_X_M, side, 0.0])


class NominalReference:
    """Reference states and Raibert footholds from a :class:`VelocityCommand`."""

    def __init__(self, config: ReferenceConfig | None = None) -> None:
        self.config = config or ReferenceConfig()

    def state_at(self, state: RigidBodyState, cmd: VelocityCommand, tau_s: float) -> RigidBodyState:
        """The reference ``tau_s`` seconds after ``state`` (module docstring)."""
        p, v, R = self._pose_at(state, cmd, tau_s)
        return RigidBodyState(p, v, R, np.array([0.0, 0.0, cmd.yaw_rate_radps]))

    @staticmethod
    def _pose_at(
        state: RigidBodyState, cmd: VelocityCommand, tau_s: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(p_world, v_world, R_world_body) of the reference ``tau_s`` after ``state``."""
        tau = float(tau_s)
        w = cmd.yaw_rate_radps
        psi0 = yaw_of(state.R_world_body)
        psi = psi0 + w * tau
        v_b = np.array([cmd.vx_mps, cmd.vy_mps])
        x = w * tau
        if abs(x) < 1e-6:  # ∫ R(ω s) ds / τ, by series near ω τ = 0
            c_int, s_int = tau * (1.0 - x * x / 6.0), tau * (x / 2.0 - x**3 / 24.0)
        else:
            c_int, s_int = math.sin(x) / w, (1.0 - math.cos(x)) / w
        M = np.array([[c_int, -s_int], [s_int, c_int]])  # ∫₀^τ R_2(ω s) ds
        dxy = rot_z(psi0)[:2, :2] @ M @ v_b
        p = np.array([state.p_world[0] + dxy[0], state.p_world[1] + dxy[1], cmd.height_m])
        R = rot_z(psi)
        v = R @ np.array([cmd.vx_mps, cmd.vy_mps, 0.0])
        return p, v, R

    def trajectory(
        self, state: RigidBodyState, cmd: VelocityCommand, tau_s: float = 0.0
    ) -> list[RigidBodyState]:
        """The N+1 reference states at t, t + dt, ..., t + N dt for the MPC (``tau_s``,
        the schedule time, does not matter to a constant-velocity reference)."""
        dt = self.config.dt_s
        return [self.state_at(state, cmd, k * dt) for k in range(self.config.horizon + 1)]

    def raibert_foothold(
        self,
        leg: int,
        state: RigidBodyState,
        cmd: VelocityCommand,
        time_to_touchdown_s: float,
        stance_duration_s: float,
        ground_z_m: float = 0.0,
    ) -> FloatArray:
        """(3,) world foothold of ``leg`` touching down ``time_to_touchdown_s`` from now."""
        if not (0 <= int(leg) < 4):
            raise ConfigError(f"leg={leg!r} is out of range: allowed 0..3 (FR, FL, RR, RL)")
        check_range("time_to_touchdown_s", time_to_touchdown_s, 0.0, 10.0)
        check_range("stance_duration_s", stance_duration_s, 0.0, 10.0)
        p_ref, v_cmd, R_ref = self._pose_at(state, cmd, time_to_touchdown_s)
        p = p_ref + R_ref @ hip_footprint_body(int(leg))
        v = np.array([state.v_world[0], state.v_world[1], 0.0])
        p = p + 0.5 * stance_duration_s * v_cmd + self.config.raibert_gain_s * (v - v_cmd)
        if self.config.centrifugal:
            # v × (0, 0, ω) written out (np.cross is slow for one pair of 3-vectors).
            w = cmd.yaw_rate_radps
            v_cross_omega = np.array([v[1] * w, -v[0] * w, 0.0])
            p = p + 0.5 * (cmd.height_m / self.config.gravity_mps2) * v_cross_omega
        return np.array([p[0], p[1], float(ground_z_m)])

    def footholds(
        self,
        t_s: float,
        schedule: TrotSchedule,
        state: RigidBodyState,
        cmd: VelocityCommand,
        ground_z_m: float = 0.0,
    ) -> FloatArray:
        """(4, 3) Raibert footholds of every leg's next touchdown after schedule time t_s."""
        out = np.empty((4, 3))
        for leg in range(4):
            tau = schedule.next_touchdown_s(t_s, leg) - t_s
            out[leg] = self.raibert_foothold(
                leg, state, cmd, tau, schedule.stance_duration_s, ground_z_m
            )
        return out


def horizon_foot_positions(
    schedule: TrotSchedule,
    t_s: float,
    n_steps: int,
    dt_s: float,
    p_feet_now_world: npt.ArrayLike,
    footholds_world: npt.ArrayLike,
    sample_fraction: float = 0.0,
) -> FloatArray:
    """(n_steps, 4, 3) ``p_feet_world`` for :class:`stepstone.control.mpc_types.MpcProblem`.

    Step k is sampled at t + (k + sample_fraction) dt, as in
    :meth:`TrotSchedule.horizon_contacts`.  A foot sits at its current position until its
    next touchdown after ``t_s`` and at ``footholds_world[leg]`` from then on (a later,
    second touchdown in a long horizon reuses that foothold).  Swing steps carry no force,
    so their entries (the current or planned position) are placeholders.
    """
    now = np.asarray(p_feet_now_world, dtype=np.float64)
    planned = np.asarray(footholds_world, dtype=np.float64)
    for name, arr in (("p_feet_now_world", now), ("footholds_world", planned)):
        if arr.shape != (4, 3) or not np.isfinite(arr).all():
            raise ConfigError(f"{name} must be finite with shape (4, 3), got {arr.shape}")
    steps = schedule.horizon_contacts(t_s, n_steps, dt_s, sample_fraction)  # validates
    t_k = t_s + (np.arange(len(steps)) + sample_fraction) * dt_s
    out = np.empty((len(steps), 4, 3))
    for leg in range(4):
        landed = t_k + TIME_EPS_S >= schedule.next_touchdown_s(t_s, leg)
        out[:, leg] = np.where(landed[:, None], planned[leg], now[leg])
    return out
