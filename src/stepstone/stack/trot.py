"""A trotting controller: gait schedule + stance MPC (GVMPC or convex) + Bézier swing legs.

Each control step (the run loop's rate) it reads the trunk state (for now the ground
truth, ``WorldConfig(oracle=True)``, until the estimator is wired in), the joint
encoders, and:

* every ``mpc_period_s``: builds the reference (the nominal velocity reference started
  from the measured position and the *desired* heading, which integrates the commanded
  yaw rate, so heading errors are corrected rather than forgotten), the contact schedule
  and foot positions over the horizon, and solves the stance MPC for ground-reaction
  forces;
* stance legs: tau = -J^T R^T lambda (see :mod:`stepstone.control.stance`);
* swing legs: a Bézier foot trajectory from the lift-off position to the Raibert
  foothold (re-targeted until ``freeze_target_phase``), tracked by the task-space PD of
  the paper.  A swing foot whose contact sensor fires after ``early_touchdown_phase``
  has landed early: it becomes a stance foot at once (driving a landed foot along its
  swing path pushes the trunk sideways through friction).

Its configuration, the MPC factory and the contact patterns are in
:mod:`stepstone.stack.trot_config`; the swing legs' bookkeeping in
:mod:`stepstone.stack.swing_legs`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from stepstone.control.mpc_types import MpcProblem
from stepstone.control.stance import clip_torques
from stepstone.errors import ConfigError
from stepstone.geometry import rot_z, yaw_of
from stepstone.planning.gait_schedule import PHASE_CONTACTS, GaitPhase, TrotSchedule
from stepstone.planning.library_reference import LibraryReference
from stepstone.planning.nominal_reference import (
    NominalReference,
    ReferenceConfig,
    VelocityCommand,
    horizon_foot_positions,
)
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics
from stepstone.robot.single_body import RigidBodyState, a1_single_body
from stepstone.sim.types import BaseState, FloatArray, SensorReadings
from stepstone.stack.swing_legs import SwingLegs
from stepstone.stack.trot_config import (
    MPC_KINDS,
    REFERENCES,
    TrotControllerConfig,
    make_mpc,
    nominal_contact_patterns,
)

__all__ = [
    "MPC_KINDS",
    "REFERENCES",
    "TrotController",
    "TrotControllerConfig",
    "make_mpc",
    "nominal_contact_patterns",
]


class TrotController:
    """Satisfies :class:`stepstone.sim.loop.Controller`."""

    def __init__(self, config: TrotControllerConfig | None = None) -> None:
        cfg = config or TrotControllerConfig()
        ref_config = ReferenceConfig(
            horizon=cfg.mpc_config.horizon,
            dt_s=cfg.mpc_config.dt_s,
            raibert_gain_s=cfg.raibert_gain_s,
        )
        self.reference: NominalReference | LibraryReference
        if cfg.reference == "library":
            from stepstone.library.gait_library import GaitLibrary

            library = GaitLibrary.load(cfg.library_path)
            self.reference = LibraryReference(library, cfg.command, ref_config)
            trot = self.reference.trot_config  # the gait's own timing
        else:
            self.reference = NominalReference(ref_config)
            trot = cfg.trot
        self.config = cfg
        self.name = f"trot-{cfg.mpc}" + ("-library" if cfg.reference == "library" else "")
        self.mpc = make_mpc(cfg.mpc, cfg.mpc_config)
        self.schedule = TrotSchedule(trot)
        prepare = getattr(self.mpc, "prepare", None)
        if prepare is not None:  # GVMPC: set up the gait's QP patterns now, not mid-trot
            prepare(nominal_contact_patterns(cfg, trot))
        self._kin = LegKinematics()
        self._com_body = a1_single_body().com_offset_body_m
        self._forces = np.zeros((4, 3))
        self._swing = SwingLegs(cfg.swing, cfg.freeze_target_phase, self.schedule.swing_duration_s)
        self._footholds = np.zeros((4, 3))
        self._t0 = 0.0
        self._next_mpc_s = 0.0
        self._desired_yaw = 0.0
        self._velocity_correction = np.zeros(2)  # heading frame, m/s
        self._last_t = 0.0
        self.solve_times_s: list[float] = []
        self.update_times_s: list[float] = []

    @property
    def swing_targets_world(self) -> FloatArray:
        """(4, 3) each leg's swing target (its next touchdown: the foot-sphere centre), m, in
        the frame of the state the controller uses (a copy)."""
        return self._footholds.copy()

    # --- state (hooks: a stack controller overrides these) ------------------------------
    def _base_state(self, readings: SensorReadings) -> BaseState:
        """The trunk state this step: here the ground truth."""
        if readings.oracle is None:
            raise ConfigError(
                "the trot controller needs the trunk state: run with WorldConfig(oracle=True)"
            )
        return readings.oracle.base

    def _com_state(self, base: BaseState) -> RigidBodyState:
        R = base.R_world_body
        p_com = base.p_world + R @ self._com_body
        w, c = base.omega_body, self._com_body
        w_cross_c = np.array(
            [w[1] * c[2] - w[2] * c[1], w[2] * c[0] - w[0] * c[2], w[0] * c[1] - w[1] * c[0]]
        )
        v_com = base.v_world + R @ w_cross_c
        return RigidBodyState(p_com, v_com, R, base.omega_body)

    def reset(self, readings: SensorReadings) -> None:
        state = self._com_state(self._base_state(readings))
        self._t0 = readings.t_s
        self._next_mpc_s = readings.t_s
        self._last_t = readings.t_s
        self._desired_yaw = yaw_of(state.R_world_body)
        self._velocity_correction = np.zeros(2)
        self._swing.reset()
        self._forces = np.zeros((4, 3))

    def _advance_desired_pose(self, t_s: float, state: RigidBodyState) -> RigidBodyState:
        """The measured position with the desired heading (the commanded yaw rate
        integrated), and the integral velocity correction updated.

        The reference restarts at the measured xy each cycle (a velocity reference: a
        position lead makes the MPC push sideways against the footholds and the trunk
        runs off laterally); only the heading is tracked as a pose.
        """
        cfg, cmd, dt = self.config, self.config.command, t_s - self._last_t
        self._last_t = t_s
        self._desired_yaw += dt * cmd.yaw_rate_radps
        heading = rot_z(self._desired_yaw)[:2, :2]
        v_heading = heading.T @ state.v_world[:2]
        error = np.array([cmd.vx_mps, cmd.vy_mps]) - v_heading
        limit = cfg.max_velocity_correction_mps
        self._velocity_correction = np.clip(
            self._velocity_correction + dt * cfg.velocity_integral_gain * error, -limit, limit
        )
        return RigidBodyState(
            state.p_world, state.v_world, rot_z(self._desired_yaw), state.omega_body
        )

    def _reference_command(self) -> VelocityCommand:
        cmd, corr = self.config.command, self._velocity_correction
        if not np.any(corr):
            return cmd
        return replace(
            cmd,
            vx_mps=float(np.clip(cmd.vx_mps + corr[0], -2.0, 2.0)),
            vy_mps=float(np.clip(cmd.vy_mps + corr[1], -1.0, 1.0)),
        )

    # --- one step -------------------------------------------------------------------
    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        cfg = self.config
        base = self._base_state(readings)
        R = base.R_world_body
        tau_s = t_s - self._t0
        q, dq = readings.q_joints, readings.dq_joints
        J = self._kin.foot_jacobians_body(q)
        p_feet_body = self._kin.foot_positions_body(q)
        p_feet_world = base.p_world + p_feet_body @ R.T
        phase = self.schedule.phase_at(tau_s)  # one lookup serves contacts and swing phases
        contact = self._contact_at(phase, readings.foot_contact)
        if t_s + 1e-9 >= self._next_mpc_s:
            self._next_mpc_s += cfg.mpc_period_s
            # The trunk state, the desired heading and the velocity integral are only
            # needed here, at the MPC rate.
            state = self._com_state(base)
            desired = self._advance_desired_pose(t_s, state)
            self._footholds = self._plan_footholds(tau_s, state, p_feet_world, readings)
            self._solve_mpc(tau_s, state, desired, p_feet_world, self._footholds, contact)
        # Every leg's torque is Jᵀ f for a trunk-frame foot force f: −Rᵀλ in stance (see
        # stance.stance_torques), the task-space PD force in swing (swing.swing_torques).
        f_body = self._forces @ R
        np.negative(f_body, out=f_body)
        swing = ~contact
        if swing.any():
            f_swing = self._swing.forces(
                swing, phase.fraction, self._footholds, J, p_feet_body, p_feet_world, dq, base
            )
            f_body[swing] = f_swing[swing]
        self._swing.active = swing  # a leg in contact has ended its swing
        torques = np.matmul(f_body[:, None, :], J).reshape(a1.N_JOINTS)  # rows: (Jᵀ f)ᵀ
        if cfg.leg_gravity_compensation:
            torques += self._kin.gravity_torques(q, R)
        if not math.isfinite(float(torques.sum())):
            clip_torques(torques)  # raises the clear error
        limit = a1.MOTOR_TORQUE_LIMIT_NM
        return np.minimum(np.maximum(torques, -limit, out=torques), limit, out=torques)

    def _solve_mpc(
        self,
        tau_s: float,
        state: RigidBodyState,
        desired: RigidBodyState,
        p_feet_world: FloatArray,
        footholds: FloatArray,
        contact_now: np.ndarray,
    ) -> None:
        mc = self.config.mpc_config
        ref = self._reference_trajectory(desired, tau_s)
        contact_h = self._horizon_contacts(tau_s)
        for leg in np.flatnonzero(contact_now & ~contact_h[0]):  # landed early: stance
            stance_rows = np.flatnonzero(contact_h[:, leg])
            until = stance_rows[0] if stance_rows.size else mc.horizon
            contact_h[:until, leg] = True
        feet_h = horizon_foot_positions(
            self.schedule, tau_s, mc.horizon, mc.dt_s, p_feet_world, footholds
        )
        feet_h[..., 2] = 0.0  # forces act at the contact point (flat ground for now)
        solution = self.mpc.solve(MpcProblem(state, ref, contact_h, feet_h))
        self._forces = solution.forces_world
        self.solve_times_s.append(solution.solve_time_s)
        self.update_times_s.append(solution.update_time_s)

    def _plan_footholds(
        self,
        tau_s: float,
        state: RigidBodyState,
        p_feet_world: FloatArray,
        readings: SensorReadings,
    ) -> FloatArray:
        """(4, 3) every leg's next touchdown: the reference's Raibert footholds from the
        *measured* state (capture-point logic: a foot placed under the desired path
        instead lets a drifting trunk fall further away)."""
        return self.reference.footholds(
            tau_s, self.schedule, state, self._reference_command(), a1.FOOT_RADIUS_M
        )

    def _reference_trajectory(self, desired: RigidBodyState, tau_s: float) -> list[RigidBodyState]:
        return self.reference.trajectory(desired, self._reference_command(), tau_s)

    def _horizon_contacts(self, tau_s: float) -> np.ndarray:
        mc = self.config.mpc_config
        return self.schedule.horizon_contacts(tau_s, mc.horizon, mc.dt_s)

    def _contact(self, tau_s: float, sensed: np.ndarray) -> np.ndarray:
        """Scheduled contacts, plus swing feet that have touched down late in their swing."""
        return self._contact_at(self.schedule.phase_at(tau_s), sensed)

    def _contact_at(self, phase: GaitPhase, sensed: np.ndarray) -> np.ndarray:
        contact = PHASE_CONTACTS[phase.phase_index].copy()
        # Every swinging leg is at the same swing phase: the phase's own fraction.
        if phase.fraction >= self.config.early_touchdown_phase:
            contact |= sensed
        return contact
