"""An MPC reference from the gait library: a straight trot at a commanded speed.

For a forward speed command v the reference takes the library gait γ((s, s), (s, s)) whose
speed Δ/T (distance per cycle over the period) is v — s by bisection,
:func:`equal_step_gait` — and uses its phase durations as the trot schedule (equal steps
give equal QS and equal DS phases at grid points, so the schedule is a
:class:`TrotSchedule` with the gait's mean QS and DS durations, and γ is evaluated by the
schedule's phase and fraction — time-warped onto it where an interpolated gait's phases
differ by a few ms; the library's cycle is two schedule cycles: QS0 DS0(FR + RL) QS1
DS1(FL + RR) … against the schedule's QS DS_a(FR + RL) QS DS_b(FL + RR)).

Each MPC cycle, the reference over the horizon is γ's trajectory re-anchored at the
measured position and the desired heading ψ_d (a velocity reference, as
:class:`~stepstone.planning.nominal_reference.NominalReference`), at schedule time t::

    p_xy(τ) = p_xy + R_z(ψ_d) (p_γ,xy(t + τ) − p_γ,xy(t)) + R_z(ψ_d) c_v τ,
    p_z(τ)  = p_γ,z(t + τ) + (R(τ) c)_z,   R(τ) = R_z(ψ_d + ω_cmd τ) R_γ(t + τ),
    v(τ)    = R_z(ψ_d + ω_cmd τ) (v_γ(t + τ) + c_v),   ω(τ) = ω_γ(t + τ) + (0, 0, ω_cmd)

with p_γ unwrapped over cycles (+Δ e_x per cycle), c_v = (vx − v, vy) the controller's
velocity correction (its integral action) in the heading frame, and c the trunk-frame CoM
offset: γ describes the trunk origin, the MPC the CoM (only its height matters here; the
xy offset cancels in the re-anchored differences). The commanded yaw rate turns the
reference (the library's gaits go straight). Footholds stay the Raibert ones of the
nominal reference (from the measured state); choosing them from the map is the footstep
planner's job.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.geometry import rot_z, yaw_of
from stepstone.planning.gait_schedule import TrotConfig, TrotSchedule
from stepstone.planning.nominal_reference import (
    NominalReference,
    ReferenceConfig,
    VelocityCommand,
)
from stepstone.robot.single_body import RigidBodyState, a1_single_body

if TYPE_CHECKING:  # the library (CasADi) loads only when a library reference is made
    from stepstone.library.gait import GaitParameters
    from stepstone.library.gait_library import GaitLibrary

FloatArray = NDArray[np.float64]
_BISECTION_STEPS = 40  # step length to ~1e-12 m


def equal_step_gait(library: GaitLibrary, vx_mps: float) -> tuple[GaitParameters, float]:
    """(gait, s in m) of the library gait γ((s, s), (s, s)) that travels at vx_mps.

    Its speed is Δ/T of the *interpolated* gait: between grid points the multilinear
    interpolation mixes corner gaits of different Δ = min + max of their steps, so Δ is
    not 2 s there (e.g. 0.152 m instead of 0.17 m at s = 0.085); s is found by bisection
    on that speed, which grows with s. The plain blend (``keep_steps=False``) is what the
    library trots were measured on; its step-length correction would make Δ = 2 s.
    """
    lo, hi = float(library.grid.values[0]), float(library.grid.values[-1])

    def speed(step: float) -> float:
        g = library.query((step, step), (step, step), keep_steps=False).gait
        return g.delta_m / g.period_s

    bottom, top = speed(lo), speed(hi)
    if not bottom - 1e-9 <= vx_mps <= top + 1e-9:
        raise ConfigError(
            f"vx_mps={vx_mps!r}: the gait library's straight trots cover "
            f"{bottom:.3f} to {top:.3f} m/s (step lengths {lo:g} to {hi:g} m)"
        )
    a, b = lo, hi
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if speed(mid) < vx_mps else (a, mid)
    s = 0.5 * (a + b)
    return library.query((s, s), (s, s), keep_steps=False).gait, s


class LibraryReference:
    """The reference of the module docstring, for :class:`TrotController`."""

    def __init__(
        self, library: GaitLibrary, command: VelocityCommand, config: ReferenceConfig
    ) -> None:
        if command.vy_mps != 0.0:
            raise ConfigError(
                f"vy_mps={command.vy_mps!r}: the gait library's trots go straight; use "
                "the nominal reference for lateral motion"
            )
        self.config = config
        self.library = library
        self.gait, self.step_m = equal_step_gait(library, command.vx_mps)
        qs, ds = self.gait.durations_s[0::2], self.gait.durations_s[1::2]
        #: Spread of the gait's QS and DS durations, s (0 at grid points; interpolated
        #: gaits mix corners with unequal steps): γ is time-warped onto the mean schedule.
        self.duration_spread_s = float(max(np.ptp(qs), np.ptp(ds)))
        self.trot_config = TrotConfig(
            ds_duration_s=float(ds.mean()), qs_duration_s=float(qs.mean())
        )
        self.schedule = TrotSchedule(self.trot_config)
        self._nominal = NominalReference(config)
        self._com_body = a1_single_body().com_offset_body_m
        self.speed_mps = self.gait.delta_m / self.gait.period_s

    def _gamma(self, t_s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(p unwrapped, v, R, ω) of γ at schedule time t_s: the schedule's phase and its
        fraction pick γ's phase (library phase i + 4 in every second schedule cycle)."""
        half = self.schedule.period_s  # one schedule cycle = half a library cycle
        n = math.floor(t_s / half + 1e-9)
        phase = self.schedule.phase_at(t_s)
        ref = self.gait.evaluate_in_phase(phase.phase_index + 4 * (n % 2), phase.fraction)
        p = ref.p_world.copy()
        p[0] += (n // 2) * self.gait.delta_m
        return p, ref.v_world, ref.R_world_body, ref.omega_body

    def trajectory(
        self, state: RigidBodyState, cmd: VelocityCommand, tau_s: float = 0.0
    ) -> list[RigidBodyState]:
        """The N + 1 reference states at schedule times tau_s, tau_s + dt, … (module doc);
        ``state`` carries the measured position and the desired heading, ``cmd`` the
        corrected velocity command."""
        psi0 = yaw_of(state.R_world_body)
        w = cmd.yaw_rate_radps
        corr = np.array([cmd.vx_mps - self.speed_mps, cmd.vy_mps, 0.0])
        p0, _, _, _ = self._gamma(tau_s)
        Rz0 = rot_z(psi0)
        out = []
        for k in range(self.config.horizon + 1):
            tau = k * self.config.dt_s
            p, v, R, omega = self._gamma(tau_s + tau)
            Rz = rot_z(psi0 + w * tau)
            R_ref = Rz @ R
            p_ref = state.p_world + Rz0 @ (p - p0 + corr * tau)
            p_ref[2] = p[2] + (R_ref @ self._com_body)[2]  # γ's trunk origin → the CoM
            out.append(
                RigidBodyState(p_ref, Rz @ (v + corr), R_ref, omega + np.array([0.0, 0.0, w]))
            )
        return out

    def footholds(
        self,
        t_s: float,
        schedule: TrotSchedule,
        state: RigidBodyState,
        cmd: VelocityCommand,
        ground_z_m: float = 0.0,
    ) -> FloatArray:
        """(4, 3) Raibert footholds of every leg's next touchdown (the nominal reference's)."""
        return self._nominal.footholds(t_s, schedule, state, cmd, ground_z_m)
