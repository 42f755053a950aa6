"""Gait selection: γ(l0, l1) from the library at every trot step, as the MPC's reference.

The paper's "Gait Selection": at the start of each trot step (its QS phase) the footstep
planner (:mod:`stepstone.planning.footsteps`) gives the step lengths of this step, l0, and
of the next, l1; :meth:`SteppedGaitReference.select` queries the library for γ(l0, l1)
(its first swing the pair the schedule swings now) and the reference over the MPC horizon
is that gait's CoM trajectory from its own start — so the CoM velocity is re-targeted to
the chosen steps (slower before a short step, faster over a long one). A switch is
continuous in velocity: the step between the old γ's velocity and the new one's at the
switch is blended out over one trot step (:meth:`SteppedGaitReference.select`).

Timing: the trot keeps the fixed :class:`~stepstone.planning.gait_schedule.TrotSchedule`
of the equal-step gait at the commanded speed; γ is evaluated by the schedule's phase and
fraction, i.e. time-warped onto it (the library's QS phases are all 30 ms and its DS
phases 150–172 ms, so the warp is at most ≈ 13 %). This is a simplification of the paper,
where each gait brings its own phase durations.

Re-anchoring (as :class:`~stepstone.planning.library_reference.LibraryReference`): each MPC
cycle the reference starts at the measured CoM position and the desired heading ψ_d::

    p_xy(τ) = p_xy + R_z(ψ_d) (p_γ,xy(t + τ) − p_γ,xy(t)),   p_z(τ) = p_γ,z(t + τ) + (R c)_z
    v(τ) = R_z(ψ_d) v_γ(t + τ),   R(τ) = R_z(ψ_d) R_γ(t + τ),   ω(τ) = ω_γ(t + τ)

(plus, with ``path_y_m``, a lateral velocity back to the course's centre line: the
planner's foot lines are the course's, or follow the trunk from it, so the trunk is held
near that line instead of drifting off sideways; and, with ``support_gain_per_s`` > 0 and
the feet given to :meth:`~SteppedGaitReference.select`, a velocity along world x — the
courses' direction — towards where γ puts the trunk over its feet, γ's feet at the step's
start placed on the feet as they stand: re-anchored at the measured state, the
reference alone never brings back a trunk that has fallen behind its feet), with t the
time since the selected gait's start (γ unwrapped by +Δ after its 8 phases) and c the
trunk-frame CoM offset.
:meth:`hold` replaces the gait by a standing reference (zero velocity, level trunk at the
gait's height) for the controlled stop.

:func:`nominal_steps` turns the commanded speed into the planner's nominal step lengths:
the equal-step gait's footholds relative to the trunk at touchdown, placed at where the
trunk will be at each upcoming touchdown (trunk moving at the commanded speed), minus
the previous foothold of that foot — the library's nominal foothold of the paper.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.geometry import rot_z, yaw_of
from stepstone.library.step_lengths import SWING_LEGS
from stepstone.planning.gait_schedule import TrotSchedule
from stepstone.planning.nominal_reference import ReferenceConfig
from stepstone.robot.single_body import RigidBodyState, a1_single_body, trusted_state

if TYPE_CHECKING:
    from stepstone.library.gait import GaitParameters
    from stepstone.library.gait_library import GaitLibrary

FloatArray = NDArray[np.float64]
FIRST_SWING_OF_STEP: tuple[str, str] = ("FL+RR", "FR+RL")
"""The pair that swings in schedule step n: FL + RR in even steps (DS_a), RL + FR in odd."""


def touchdown_offsets_x(gait: GaitParameters) -> FloatArray:
    """(4,) x of each foot's touchdown foothold minus the trunk's x at that touchdown, m,
    in the equal-step gait ``gait`` (FR, FL, RR, RL; from its first two steps)."""
    out = np.zeros(4)
    for step in range(2):
        end = gait.evaluate_in_phase(2 * step + 1, 1.0).p_world[0]
        for leg in SWING_LEGS[step]:
            out[leg] = gait.footholds_m[step + 1, leg, 0] - end
    return out


def nominal_steps(
    p_feet_x_m: FloatArray,
    trunk_x_m: float,
    first_step: int,
    n_steps: int,
    step_period_s: float,
    time_to_touchdown_s: float,
    speed_mps: float,
    offsets_x_m: FloatArray,
) -> FloatArray:
    """(n_steps, 2) nominal (left, right) step lengths of the next ``n_steps`` steps, m.

    Step j (schedule step ``first_step + j``) lands ``time_to_touchdown_s + j ·
    step_period_s`` from now; its feet's nominal footholds are the trunk's x then (moving
    at ``speed_mps``) plus ``offsets_x_m``; a step length is measured from the foot's
    previous foothold (its current x, or its previous nominal touchdown).
    """
    last = np.array(p_feet_x_m, dtype=np.float64)
    out = np.empty((n_steps, 2))
    for j in range(n_steps):
        x_trunk = trunk_x_m + speed_mps * (time_to_touchdown_s + j * step_period_s)
        for side, leg in enumerate(SWING_LEGS[(first_step + j) % 2]):
            target = x_trunk + offsets_x_m[leg]
            out[j, side] = target - last[leg]
            last[leg] = target
    return out


class SteppedGaitReference:
    """The reference of the module docstring, re-selected every trot step."""

    def __init__(
        self, library: GaitLibrary, schedule: TrotSchedule, config: ReferenceConfig
    ) -> None:
        self.library = library
        self.schedule = schedule
        self.config = config
        self._step_s = schedule.config.qs_duration_s + schedule.config.ds_duration_s
        self._com_body = a1_single_body().com_offset_body_m
        self.gait: GaitParameters | None = None
        self._start_step = 0
        self._hold_z: float | None = None
        self.path_gain_per_s = 1.0
        self.max_path_speed_mps = 0.1
        self._blend_dv = np.zeros(3)  # the last switch's velocity step (gait frame), m/s
        self._blend_from_s = 0.0
        # The library's step-length correction (GaitLibrary.query's keep_steps); off by
        # default here: the stone trot crossed fewer courses with it (StoneTrotConfig).
        self.keep_step_lengths = False
        # The pull of the trunk over its feet (module docstring): gain 1/s, limit m/s;
        # off here, the stone trot sets it (StoneTrotConfig.support_gain_per_s).
        self.support_gain_per_s = 0.0
        self.max_support_speed_mps = 0.1
        self._feet_anchor_x: float | None = None

    @property
    def step_period_s(self) -> float:
        """One trot step (QS + DS) of the schedule, s."""
        return self._step_s

    def step_index(self, tau_s: float) -> int:
        """The schedule step at schedule time ``tau_s``."""
        return math.floor(tau_s / self._step_s + 1e-9)

    def select(
        self,
        step: int,
        l0: FloatArray,
        l1: FloatArray,
        tau_s: float | None = None,
        feet_x_m: FloatArray | None = None,
    ) -> GaitParameters:
        """γ(l0, l1) for schedule step ``step`` (its first swing the pair the schedule
        swings then); the reference follows it from that step's start.

        ``tau_s``: the schedule time of the selection. Given, and a gait already being
        followed, the switch is made continuous in velocity: the new γ's velocity there
        differs from the old one's (γ(a, b) ends its first step at the speed its own
        second step b needs, γ(b, c) starts at the speed of a cycle of b and c: 0.3 m/s
        apart at a long crossing), and the difference is blended out linearly over
        ``blend_s`` (its integral moves the reference positions with it).

        ``feet_x_m``: (4,) world x of the feet at the step's start (FR, FL, RR, RL), m:
        where γ's feet stand then, for the support pull (module docstring)."""
        if step < 0:
            raise ConfigError(f"step={step!r} must be ≥ 0")
        first = FIRST_SWING_OF_STEP[step % 2]
        old = None
        if tau_s is not None and self.gait is not None and self._hold_z is None:
            old = self._gamma(tau_s)[1] + self._blend(tau_s)[1]
        self.gait = self.library.query(
            l0, l1, first_swing=first, keep_steps=self.keep_step_lengths
        ).gait
        self._start_step = step
        self._hold_z = None
        self._feet_anchor_x = None
        if feet_x_m is not None:  # γ's feet at its start are where the feet stand now
            gamma_feet_x = self.gait.footholds_m[0, :, 0]
            self._feet_anchor_x = float(np.mean(feet_x_m) - np.mean(gamma_feet_x))
        self._blend_dv = np.zeros(3)
        if old is not None and tau_s is not None:
            self._blend_dv = old - self._gamma(tau_s)[1]
            self._blend_from_s = float(tau_s)
        return self.gait

    blend_s = 0.18
    """How long a gait switch's velocity difference takes to blend out, s (one trot
    step of the default schedule)."""

    def _blend(self, tau_s: float) -> tuple[FloatArray, FloatArray]:
        """(position, velocity) added to γ at schedule time ``tau_s`` by the last switch's
        blend: Δv·w(s) with w falling linearly from 1 to 0 over ``blend_s``, and its
        integral since the switch."""
        T = self.blend_s
        s = min(max(tau_s - self._blend_from_s, 0.0), T)
        w = 1.0 - s / T
        return self._blend_dv * (0.5 * T * (1.0 - w * w)), self._blend_dv * w

    def hold(self, height_m: float) -> None:
        """From now on a standing reference at trunk height ``height_m`` (the stop)."""
        self._hold_z = float(height_m)

    @property
    def holding(self) -> bool:
        return self._hold_z is not None

    def _gamma(self, tau_s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(p unwrapped, v, R, ω) of the selected γ at schedule time ``tau_s``."""
        assert self.gait is not None
        j = self.step_index(tau_s) - self._start_step
        phase = self.schedule.phase_at(tau_s)
        in_ds = phase.phase_index % 2
        cycles, local = divmod(max(j, 0), 4)
        if j < 0:  # before the gait's start (a re-selection a little late): its start
            local, in_ds, frac = 0, 0, 0.0
        else:
            frac = phase.fraction
        ref = self.gait.evaluate_in_phase(2 * local + in_ds, frac)
        p = ref.p_world.copy()
        p[0] += cycles * self.gait.delta_m
        return p, ref.v_world, ref.R_world_body, ref.omega_body

    def trajectory(
        self, state: RigidBodyState, tau_s: float, path_y_m: float | None = None
    ) -> list[RigidBodyState]:
        """The N + 1 reference states from schedule time ``tau_s`` (module docstring);
        ``state`` carries the measured CoM position and the desired heading. With
        ``path_y_m`` a lateral velocity ``path_gain_per_s`` × (path_y_m − y), at most
        ``max_path_speed_mps``, steers the trunk back to that line: footholds planned on
        fixed foot lines need the trunk held between them."""
        psi = yaw_of(state.R_world_body)
        Rz = rot_z(psi)
        n, dt = self.config.horizon, self.config.dt_s
        if self._hold_z is not None:  # standing needs no gait (a stop before the first step)
            p = state.p_world.copy()
            p[2] = self._hold_z + (Rz @ self._com_body)[2]
            hold = RigidBodyState(p, np.zeros(3), Rz, np.zeros(3))
            return [hold] * (n + 1)
        if self.gait is None:
            raise ConfigError("SteppedGaitReference.select() must be called first")
        p0 = self._gamma(tau_s)[0] + self._blend(tau_s)[0]
        corr = np.zeros(3)
        if path_y_m is not None:
            lim = self.max_path_speed_mps
            corr[1] = np.clip(self.path_gain_per_s * (path_y_m - state.p_world[1]), -lim, lim)
        if self._feet_anchor_x is not None and self.support_gain_per_s > 0.0:
            # Where γ puts the trunk over its feet, on the feet as they stand (the
            # re-anchoring at the measured state forgets a trunk that lags its feet).
            want_x = p0[0] + self._feet_anchor_x + (Rz @ self._com_body)[0]
            lim = self.max_support_speed_mps
            err = want_x - float(state.p_world[0])
            corr[0] = np.clip(self.support_gain_per_s * err, -lim, lim)
        out = []
        for k in range(n + 1):
            p, v, R, omega = self._gamma(tau_s + k * dt)
            dp, dv = self._blend(tau_s + k * dt)
            p, v = p + dp, v + dv
            R_ref = Rz @ R
            p_ref = state.p_world + Rz @ (p - p0) + corr * (k * dt)
            p_ref[2] = p[2] + (R_ref @ self._com_body)[2]  # γ's trunk origin → the CoM
            out.append(trusted_state(p_ref, Rz @ v + corr, R_ref, omega))  # all fresh arrays
        return out
