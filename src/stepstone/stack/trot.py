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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from stepstone.control.mpc_types import MpcConfig, MpcProblem, StanceMpc
from stepstone.control.stance import clip_torques
from stepstone.control.swing import SwingConfig, SwingTrajectory, bezier_weights
from stepstone.errors import ConfigError, check_choice, check_range
from stepstone.planning.gait_schedule import PHASE_CONTACTS, GaitPhase, TrotConfig, TrotSchedule
from stepstone.planning.library_reference import LibraryReference
from stepstone.planning.nominal_reference import (
    NominalReference,
    ReferenceConfig,
    VelocityCommand,
    horizon_foot_positions,
    rot_z,
    yaw_of,
)
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics
from stepstone.robot.single_body import RigidBodyState, a1_single_body
from stepstone.sim.types import BaseState, BoolArray, FloatArray, SensorReadings

MPC_KINDS = ("gvmpc", "convex")
REFERENCES = ("nominal", "library")


def make_mpc(kind: str, config: MpcConfig) -> StanceMpc:
    """A stance MPC by name, with the A1's single-rigid-body model."""
    check_choice("mpc", kind, MPC_KINDS)
    params = a1_single_body().params
    if kind == "gvmpc":
        from stepstone.control.gvmpc import Gvmpc

        return Gvmpc(config, params)
    from stepstone.control.convex_mpc import ConvexMpc

    return ConvexMpc(config, params)


def nominal_contact_patterns(
    config: TrotControllerConfig, trot: TrotConfig | None = None
) -> list[BoolArray]:
    """The distinct (N, 4) contact schedules the trot hands its MPC over one gait period,
    sampled at the MPC rate (early touchdowns add a few more at run time); ``trot``
    overrides ``config.trot`` (the library reference's own timing)."""
    schedule = TrotSchedule(trot or config.trot)
    mc = config.mpc_config
    n = max(1, round(schedule.period_s / config.mpc_period_s))
    seen: dict[bytes, BoolArray] = {}
    for i in range(n):
        c = schedule.horizon_contacts(i * config.mpc_period_s, mc.horizon, mc.dt_s)
        seen.setdefault(c.tobytes(), c)
    return list(seen.values())


@dataclass(frozen=True)
class TrotControllerConfig:
    """Everything the trot controller needs; defaults trot in place at the nominal height."""

    mpc: str = "gvmpc"
    mpc_config: MpcConfig = field(default_factory=MpcConfig)
    trot: TrotConfig = field(default_factory=TrotConfig)
    swing: SwingConfig = field(default_factory=SwingConfig)
    command: VelocityCommand = field(default_factory=VelocityCommand)
    mpc_period_s: float = 0.02  # 50 Hz: tracks as well as 100 Hz (measured) at half the cost
    raibert_gain_s: float = 0.03
    # Integral action on the planar velocity error (1/s): the reference velocity is the
    # command plus this gain times the integrated error, which removes the steady lag
    # that unmodelled leg dynamics and joint damping leave.
    velocity_integral_gain: float = 1.0
    max_velocity_correction_mps: float = 0.3
    early_touchdown_phase: float = 0.6  # a contact after this swing phase is a touchdown
    freeze_target_phase: float = 0.7  # the swing target stops moving after this phase
    # "nominal": constant-velocity reference (planning.nominal_reference); "library": the
    # gait library's equal-step trot at the commanded speed, whose phase durations are used
    # instead of ``trot`` (which must then stay at its default; planning.library_reference);
    # ``library_path`` None: the shipped library.
    reference: str = "nominal"
    library_path: str | None = None
    # Add each leg's gravity torques (trunk held; robot.kinematics.gravity_torques) to its
    # stance or swing torque: without them a stance foot pushes more than λ by its own
    # leg's weight and the trunk rides high (measured +1.4 cm over the reference at rest,
    # +0.4 cm with them).
    leg_gravity_compensation: bool = True

    def __post_init__(self) -> None:
        check_choice("mpc", self.mpc, MPC_KINDS)
        check_choice("reference", self.reference, REFERENCES)
        if self.reference == "library" and self.trot != TrotConfig():
            raise ConfigError(
                "reference='library' takes the trot's phase durations from the library "
                f"gait; leave trot at its default (got {self.trot!r})"
            )
        check_range("mpc_period_s", self.mpc_period_s, 1e-3, 0.1)
        check_range("velocity_integral_gain", self.velocity_integral_gain, 0.0, 20.0)
        check_range("max_velocity_correction_mps", self.max_velocity_correction_mps, 0.0, 1.0)
        check_range("early_touchdown_phase", self.early_touchdown_phase, 0.0, 1.0)
        check_range("freeze_target_phase", self.freeze_target_phase, 0.0, 1.0)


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
        # Swing trajectories, one per leg while it swings (SwingTrajectory builds them);
        # their control points are kept stacked so all swing legs evaluate in one product.
        self._swing_active = np.zeros(4, dtype=bool)
        self._swing_start = np.zeros((4, 3))
        self._swing_end = np.zeros((4, 3))
        # Per leg: the 6 position and 5 velocity control points (bezier_weights' order).
        self._swing_points = np.zeros((4, 11, 3))
        self._footholds = np.zeros((4, 3))
        self._kp = np.array(cfg.swing.kp, dtype=np.float64)
        self._kd = np.array(cfg.swing.kd, dtype=np.float64)
        self._t0 = 0.0
        self._next_mpc_s = 0.0
        self._desired_yaw = 0.0
        self._velocity_correction = np.zeros(2)  # heading frame, m/s
        self._last_t = 0.0
        self.solve_times_s: list[float] = []
        self.update_times_s: list[float] = []

    # --- state ----------------------------------------------------------------------
    def _com_state(self, readings: SensorReadings) -> RigidBodyState:
        if readings.oracle is None:
            raise ConfigError(
                "the trot controller needs the trunk state: run with WorldConfig(oracle=True)"
            )
        base = readings.oracle.base
        R = base.R_world_body
        p_com = base.p_world + R @ self._com_body
        w, c = base.omega_body, self._com_body
        w_cross_c = np.array(
            [w[1] * c[2] - w[2] * c[1], w[2] * c[0] - w[0] * c[2], w[0] * c[1] - w[1] * c[0]]
        )
        v_com = base.v_world + R @ w_cross_c
        return RigidBodyState(p_com, v_com, R, base.omega_body)

    def reset(self, readings: SensorReadings) -> None:
        state = self._com_state(readings)
        self._t0 = readings.t_s
        self._next_mpc_s = readings.t_s
        self._last_t = readings.t_s
        self._desired_yaw = yaw_of(state.R_world_body)
        self._velocity_correction = np.zeros(2)
        self._swing_active[:] = False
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
        oracle = readings.oracle
        if oracle is None:
            self._com_state(readings)  # raises the clear error
        assert oracle is not None
        base = oracle.base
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
            state = self._com_state(readings)
            desired = self._advance_desired_pose(t_s, state)
            # Footholds from the *measured* state (capture-point logic: a foot placed
            # under the desired path instead lets a drifting trunk fall further away).
            self._footholds = self.reference.footholds(
                tau_s, self.schedule, state, self._reference_command(), a1.FOOT_RADIUS_M
            )
            self._solve_mpc(tau_s, state, desired, p_feet_world, self._footholds, contact)
        # Every leg's torque is Jᵀ f for a trunk-frame foot force f: −Rᵀλ in stance (see
        # stance.stance_torques), the task-space PD force in swing (swing.swing_torques).
        f_body = self._forces @ R
        np.negative(f_body, out=f_body)
        swing = ~contact
        if swing.any():
            f_swing = self._swing_forces(
                swing, phase.fraction, J, p_feet_body, p_feet_world, dq, base
            )
            f_body[swing] = f_swing[swing]
        self._swing_active = swing  # a leg in contact has ended its swing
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
        ref = self.reference.trajectory(desired, self._reference_command(), tau_s)
        contact_h = self.schedule.horizon_contacts(tau_s, mc.horizon, mc.dt_s)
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

    def _contact(self, tau_s: float, sensed: np.ndarray) -> np.ndarray:
        """Scheduled contacts, plus swing feet that have touched down late in their swing."""
        return self._contact_at(self.schedule.phase_at(tau_s), sensed)

    def _contact_at(self, phase: GaitPhase, sensed: np.ndarray) -> np.ndarray:
        contact = PHASE_CONTACTS[phase.phase_index].copy()
        # Every swinging leg is at the same swing phase: the phase's own fraction.
        if phase.fraction >= self.config.early_touchdown_phase:
            contact |= sensed
        return contact

    def _swing_forces(
        self,
        swing: np.ndarray,
        phase: float,
        J: FloatArray,
        p_feet_body: FloatArray,
        p_feet_world: FloatArray,
        dq: FloatArray,
        base: BaseState,
    ) -> FloatArray:
        """(4, 3) task-space PD foot forces (trunk frame) toward each swing leg's Bézier
        target (rows of legs in stance are meaningless): swing.swing_torques' force.

        A leg starts its trajectory at its position at lift-off and is re-targeted to the
        moving foothold until ``freeze_target_phase``; all swing legs share the phase, so
        one product evaluates every leg's target.
        """
        cfg = self.config
        redo = swing & ~self._swing_active  # lift-off
        if phase < cfg.freeze_target_phase:
            d = self._swing_end - self._footholds
            redo |= swing & ((d * d).sum(axis=1) > 1e-6)  # foothold moved by > 1 mm
        if redo.any():
            for leg in np.flatnonzero(redo):
                start = self._swing_start[leg] if self._swing_active[leg] else p_feet_world[leg]
                traj = SwingTrajectory(
                    start,
                    self._footholds[leg],
                    cfg.swing.apex_height_m,
                    self.schedule.swing_duration_s,
                )
                self._swing_start[leg], self._swing_end[leg] = traj.p_start, traj.p_end
                self._swing_points[leg, :6] = traj.control_points
                self._swing_points[leg, 6:] = traj.velocity_control_points
        # World targets (position, velocity) of every leg, relative to the trunk origin,
        # then in the trunk frame: p_b = Rᵀ p_rel, v_b = Rᵀ v_rel − ω × p_b.
        pv = bezier_weights(phase, self.schedule.swing_duration_s) @ self._swing_points
        pv -= np.array([base.p_world, base.v_world])
        pv_b = pv @ base.R_world_body  # (4, 2, 3)
        w0, w1, w2 = base.omega_body.tolist()
        w_hat_t = np.array([[0.0, w2, -w1], [-w2, 0.0, w0], [w1, -w0, 0.0]])  # p ↦ ω × p
        p_des_b = pv_b[:, 0]
        v_des_b = pv_b[:, 1] - p_des_b @ w_hat_t
        v_foot_body = np.matmul(J, dq.reshape(4, 3, 1)).reshape(4, 3)
        return -self._kp * (p_feet_body - p_des_b) - self._kd * (v_foot_body - v_des_b)
