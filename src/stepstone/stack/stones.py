"""The trot on stepping stones: the robot's own state and map, the footstep planner, gait
selection from the library, the stance MPC and the swing legs — the paper's loop.

:class:`StoneTrotController` is the :class:`~stepstone.stack.trot.TrotController` (its
schedule, MPC, swing and stance legs) with three parts swapped in:

* the trunk state from :mod:`stepstone.stack.sensing` (the InEKF on the sensors, or the
  ground truth with ``state_source="oracle"``), and the map fed by every depth image the
  readings carry (or the ground-truth mask with ``map_source="oracle"``);
* at the start of every trot step (its QS phase, at the first MPC cycle in it) the
  :class:`~stepstone.planning.footsteps.FootstepPlanner` chooses the next steps' footholds
  on the map, from the library's nominal footholds at the commanded speed
  (:func:`~stepstone.planning.gait_selection.nominal_steps`) and the feet's lines (the
  course's, moved with the trunk's sideways offset: ``foot_line_follow``); the swinging
  feet aim at them, and
  :class:`~stepstone.planning.gait_selection.SteppedGaitReference` selects γ(l0, l1) —
  the MPC's reference, its CoM velocity re-targeted to the chosen steps;
* the **controlled stop**: when the planner finds no reachable foothold sequence (a gap
  wider than the largest step, ground the camera has not seen) or the estimator's
  velocity uncertainty grows past ``max_velocity_std_mps`` (a diverging filter: its
  position and yaw σ grow without bound by nature, and the map lives in its frame, so
  they are no criterion) or, with the camera map, no depth image has come for
  ``max_image_age_s`` (a lost camera stream), the robot keeps all four feet
  on their stones, holds its trunk over them, and after ``stop_hold_s`` reports
  ``stop_reason`` — the run loop then ends the trial as ``stopped``. It never steps blind.

The trot timing is the library's equal-step gait at the commanded speed (see the time
warp in :mod:`stepstone.planning.gait_selection`).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from stepstone.errors import ConfigError
from stepstone.estimation.gyro_calibration import GyroCalibration, rotation_between
from stepstone.geometry import quat_wxyz_from_matrix as quat_from_matrix
from stepstone.perception.footholds import FootholdMap
from stepstone.planning.footsteps import FootstepPlan, FootstepPlanner
from stepstone.planning.gait_selection import (
    FIRST_SWING_OF_STEP,
    SteppedGaitReference,
    nominal_steps,
    touchdown_offsets_x,
)
from stepstone.planning.library_reference import LibraryReference
from stepstone.robot import a1, mjcf
from stepstone.robot.single_body import RigidBodyState
from stepstone.sim.types import BaseState, FloatArray, SensorReadings
from stepstone.stack.contact_filter import ContactDebounce
from stepstone.stack.sensing import CameraFootholds, EstimatedState, OracleFootholds, OracleState
from stepstone.stack.stones_config import StoneTrotConfig, with_course
from stepstone.stack.trot import TrotController
from stepstone.terrain.config import NOMINAL_FOOT_Y_M

__all__ = ["StoneTrotConfig", "StoneTrotController", "with_course"]

_MARK_TIME_MIN_OFFSET_M = 0.04
"""How far off its path the trunk must be for a blocked plan to mark time
(``blocked_mark_time_steps``), m: marking time changes nothing a replan sees but the
trunk's sideways return to its path; on the path it only delays the stop (and, measured
on the fault matrix's stops, turned most of them into feet in gaps)."""

_ESTIMATOR_SETTLE_S = 0.5
"""From reset, how long the estimator's prior may keep its velocity σ above the stop's
threshold, s."""


class StoneTrotController(TrotController):
    """Satisfies :class:`stepstone.sim.loop.Controller`; see the module docstring."""

    def __init__(self, config: StoneTrotConfig | None = None, terrain: Any = None) -> None:
        cfg = config or StoneTrotConfig()
        super().__init__(cfg.trot)
        self.stones = cfg
        self.name = f"stones-{cfg.trot.mpc}"
        self._init_gait_selection(cfg)
        self.state_source: OracleState | EstimatedState = (
            OracleState()
            if cfg.state_source == "oracle"
            else EstimatedState(cfg.estimator, kinematics=self._kin)  # one leg model for both
        )
        if cfg.map_source == "oracle":
            if terrain is None:
                raise ConfigError("map_source='oracle' needs the course: pass terrain=")
            self.footholds_source: OracleFootholds | CameraFootholds = OracleFootholds(
                terrain, cfg.margin_m
            )
        else:
            model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())
            self.footholds_source = CameraFootholds(
                cfg.camera, model, cfg.start_region_x_m, cfg.segmentation, cfg.self_filter
            )
        self._set_path(0.0)  # the course's centre line (the robot starts on it, yaw 0)
        self._planned_step = -1
        self._base: BaseState | None = None
        self._hold_since_s: float | None = None
        self.plans: list[tuple[float, FootstepPlan]] = []
        self.velocity_log: list[tuple[float, float, float, float]] = []
        self.last_map: FootholdMap | None = None
        self.stop_decision = ""
        self.stop_reason: str | None = None
        self._gyro_calibration: GyroCalibration | None = None
        self._debounce = ContactDebounce(cfg.contact_debounce_samples)
        self._start_pose: BaseState | None = None
        self.gyro_bias_calibrated: FloatArray | None = None  # rad/s, once calibrated

    def _init_gait_selection(self, cfg: StoneTrotConfig) -> None:
        """The footstep planner and the library's gait selection (hook: a stone trot
        without the library, :mod:`stepstone.stack.heuristic`, sets up its own)."""
        if not isinstance(self.reference, LibraryReference):
            raise ConfigError("StoneTrotController selects library gaits: trot.reference='library'")
        library = self.reference.library
        lo, hi = float(library.grid.values[0]), float(library.grid.values[-1])
        s0, s1 = cfg.planner.step_range_m
        if s0 < lo - 1e-9 or s1 > hi + 1e-9:
            raise ConfigError(
                f"planner.step_range_m={cfg.planner.step_range_m!r} leaves the library's "
                f"step lengths [{lo:g}, {hi:g}] m"
            )
        self.planner = FootstepPlanner(cfg.planner)
        self.stepped = SteppedGaitReference(library, self.schedule, self.reference.config)
        self.stepped.keep_step_lengths = cfg.keep_step_lengths
        self.stepped.support_gain_per_s = cfg.support_gain_per_s
        self._offsets_x = touchdown_offsets_x(self.reference.gait)

    @property
    def holding(self) -> bool:
        """Whether the controlled stop holds all four feet down (hook: see above)."""
        return self.stepped.holding

    @property
    def path_y_m(self) -> float:
        """The lateral line (world y in the state source's frame, m) the gait reference
        steers the trunk back to: the course's centre line, or, with
        ``path_follow_footholds``, one that moves towards the front feet's footholds."""
        return self._path_y

    @property
    def base(self) -> BaseState | None:
        """The base state of the last control step, in the state source's frame (the
        estimator's, or the world's with the state oracle): the frame of the map and the
        footholds."""
        return self._base

    # --- state and map -----------------------------------------------------------------
    def reset(self, readings: SensorReadings) -> None:
        self._debounce.reset(readings.foot_contact)
        self._applied_tau = None
        self._base = self.state_source.reset(readings)
        if readings.depth is not None:  # the map's pose only when an image arrives
            self.footholds_source.update(readings, self.state_source.pose(readings.depth.t_s))
        self._last_image_t_s = readings.t_s  # the stream's age counts from the start
        self._last_contact_t_s = self._reset_t_s = readings.t_s
        self._planned_step = -1
        self._hold_since_s = None
        self._pace_tau_s = None
        self._set_path(0.0)
        self._marked_time = 0  # consecutive steps marked time because the plan was blocked
        self.stop_decision, self.stop_reason = "", None
        self.plans.clear()
        self.velocity_log.clear()
        calibrate = self.stones.gyro_calibration_s > 0.0
        estimated = isinstance(self.state_source, EstimatedState)
        self._gyro_calibration = GyroCalibration() if calibrate and estimated else None
        self.gyro_bias_calibrated = None
        self._start_pose = self._base  # the filter's start: the feet stand there
        super().reset(readings)

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        tau = super().step(t_s, self._debounce.apply(readings))
        # What the motors apply until the next reading (MuJoCo clips to the same range):
        # the estimator's creep model reads the feet's ground forces from it.
        self._applied_tau = np.clip(tau, -a1.MOTOR_TORQUE_LIMIT_NM, a1.MOTOR_TORQUE_LIMIT_NM)
        return tau

    def _base_state(self, readings: SensorReadings) -> BaseState:
        if self._base is not None and self._base_t == readings.t_s:
            return self._base  # reset() and the first step() share one reading
        self._base = self.state_source.update(readings, self._applied_tau)
        self._base_t = readings.t_s
        if self._gyro_calibration is not None and isinstance(self.state_source, EstimatedState):
            # Standing still on the start platform (all four feet down while it stands).
            feet = self.state_source.estimator.foot_positions_body
            if readings.foot_contact.all():
                self._gyro_calibration.add(readings.t_s, readings.gyro_body, feet)
        if readings.foot_contact.any():
            self._last_contact_t_s = readings.t_s
        self.footholds_source.observe(readings)
        if readings.depth is not None:  # the map's pose only when an image arrives,
            pose = self.state_source.pose(readings.depth.t_s)  # taken when it was captured
            self.footholds_source.update(readings, pose)
            self._last_image_t_s = readings.t_s
        return self._base

    _base_t = float("nan")
    _applied_tau: FloatArray | None = None  # none before the first step

    # --- planning -----------------------------------------------------------------------
    def _plan_footholds(
        self,
        tau_s: float,
        state: RigidBodyState,
        p_feet_world: FloatArray,
        readings: SensorReadings,
    ) -> FloatArray:
        step = self.stepped.step_index(tau_s)
        if self.holding and self._hold_since_s is not None:  # the controlled stop
            self._check_stop(tau_s)
            return self._footholds
        if step != self._planned_step and self.schedule.phase_at(tau_s).phase_index % 2 == 0:
            self._plan_step(step, tau_s, p_feet_world, readings)
        return self._footholds

    def _plan_step(
        self, step: int, tau_s: float, p_feet_world: FloatArray, readings: SensorReadings
    ) -> None:
        self._planned_step = step
        reason = self._estimator_trouble(readings.t_s) or self._camera_trouble(readings.t_s)
        if not reason and self._gyro_calibration is not None:
            # Stand out the calibration, then restart the filter with the gyro's bias and
            # plan from its state at the next step (the footholds of this one are in the
            # old filter's frame).
            self._wait_standing(p_feet_world)
            if readings.t_s - self._reset_t_s >= self.stones.gyro_calibration_s:
                self._finish_gyro_calibration(readings)
            return
        if not reason and self._awaiting_first_image():
            # A late camera (latency): stand until its first image is in the map rather
            # than plan on ground it has not shown yet; past max_image_age_s it is lost.
            self._wait_standing(p_feet_world)
            return
        if not reason:
            # The stones' level in the state's frame: the feet, all down in this QS.
            ground = float(p_feet_world[:, 2].mean()) - a1.FOOT_RADIUS_M
            fmap = self.footholds_source.footholds(ground)
            self.last_map = fmap
            cfg, base = self.stones, self._base
            assert base is not None
            t_td = (step + 1) * self.stepped.step_period_s - tau_s  # end of this step's DS
            nominal = nominal_steps(
                p_feet_world[:, 0],
                self._paced_x(tau_s, float(base.p_world[0])),
                step,
                cfg.planner.n_steps,
                self.stepped.step_period_s,
                t_td,
                self.config.command.vx_mps,
                self._offsets_x,
            )
            lo, hi = cfg.planner.step_range_m
            args = (p_feet_world[:, :2], FIRST_SWING_OF_STEP[step % 2], np.clip(nominal, lo, hi))
            plan = self.planner.plan(*args, fmap, fmap, self._foot_lines(base))
            plan = self._second_chance(plan, args, fmap, base)
            self.plans.append((tau_s, plan))
            if plan.feasible:
                # The support pull only while the swinging pair marks time (a pull at
                # every step surged the crossings: hind feet swung short into gaps).
                still = float(np.abs(plan.l0).max()) <= cfg.planner.edge_progress_m
                feet_x = p_feet_world[:, 0] if still else None
                self.stepped.select(step, plan.l0, plan.l1, tau_s, feet_x_m=feet_x)
                feet = plan.footholds_by_leg()[:, 0, :]
                self._footholds = np.column_stack([feet, np.full(4, ground + a1.FOOT_RADIUS_M)])
                if cfg.path_follow_footholds > 0.0:  # the trunk between its front footholds
                    middle = 0.5 * float(feet[0, 1] + feet[1, 1])
                    path_y = self._path_y + cfg.path_follow_footholds * (middle - self._path_y)
                    if cfg.path_max_offset_m is not None:
                        bound = cfg.path_max_offset_m
                        path_y = min(max(path_y, -bound), bound)
                    self._set_path(path_y)
                return
            reason = plan.reason
        self.stop_decision = reason
        self._hold_since_s = tau_s
        self._stand(p_feet_world)

    def _second_chance(
        self,
        plan: FootstepPlan,
        args: tuple[FloatArray, str, FloatArray],
        fmap: FootholdMap,
        base: BaseState,
    ) -> FootstepPlan:
        """A plan that would stop, given the options' second chances (off by default);
        ``args``: the plan's feet, first swing and nominal steps."""
        cfg = self.stones
        if plan.feasible:
            self._marked_time = 0
            return plan
        off_path = abs(float(base.p_world[1]) - self._path_y) >= _MARK_TIME_MIN_OFFSET_M
        if off_path and self._marked_time < cfg.blocked_mark_time_steps:
            # A trunk off its path (pushed sideways) can leave the stones ahead outside
            # its feet's lateral band: mark time where the feet stand (their own lines)
            # while the gait reference steers the trunk back between them.
            marking = self.planner.plan(args[0], args[1], np.zeros_like(args[2]), fmap, fmap)
            if marking.feasible:
                self._marked_time += 1
                return marking
        if cfg.recentre_when_blocked:
            # Lines that followed a trunk pushed off the course can miss its stones:
            # the course's own lines before a stop (the trunk steers back to them).
            recentred = self.planner.plan(*args, fmap, fmap, self._line_y)
            if recentred.feasible:
                return recentred
        return plan

    def _finish_gyro_calibration(self, readings: SensorReadings) -> None:
        """Restart the filter with the calibrated bias, at the pose that puts the feet back
        where they stood at the start (the standing controller held the *estimated*
        attitude, so the real trunk turned at minus the bias meanwhile)."""
        calibration = self._gyro_calibration
        assert calibration is not None and isinstance(self.state_source, EstimatedState)
        assert self._start_pose is not None
        bias, std = calibration.bias(), calibration.bias_std()
        first, last = calibration.feet_body()
        R0, p0 = self._start_pose.R_world_body, self._start_pose.p_world
        feet_world = p0 + first @ R0.T
        R, _ = rotation_between(last, feet_world)  # body now → world
        p = feet_world.mean(axis=0) - R @ last.mean(axis=0)
        start = BaseState(p, quat_from_matrix(R), R, np.zeros(3), np.zeros(3))
        self._base = self.state_source.reset(
            readings, gyro_bias=bias, gyro_bias_std=std, start=start
        )
        self._reset_t_s = readings.t_s  # the new filter's prior settles from here
        self._gyro_calibration = None
        self.gyro_bias_calibrated = bias

    def _set_path(self, path_y_m: float) -> None:
        """The trunk's lateral path and the feet's lines on it (± the nominal width)."""
        self._path_y = path_y_m
        self._line_y = path_y_m + a1.LEG_SIDE_SIGN * NOMINAL_FOOT_Y_M

    def _foot_lines(self, base: BaseState) -> FloatArray:
        """(4,) world y of the feet's lines this step, m: the course's fixed lines, moved
        by ``foot_line_follow`` × the trunk's offset from the centre line."""
        shift = self.stones.foot_line_follow * (float(base.p_world[1]) - self._path_y)
        return self._line_y + shift

    def _paced_x(self, tau_s: float, trunk_x_m: float) -> float:
        """Where the commanded progression puts the trunk now, m: the nominal steps are
        planned from it. It advances at the commanded speed and never falls behind the
        trunk, nor runs more than ``pace_lead_max_m`` ahead of it. Planned from the trunk
        itself, a robot that marks time before a gap (steps of 0 cost less than the long
        crossing step) plans from a standing trunk again at the next step, and again:
        it never crosses. From the pace, its nominal steps lengthen while it waits, until
        the crossing is the cheapest plan (or the lag bound says it is blocked)."""
        vx = self.config.command.vx_mps
        if self._pace_tau_s is None:
            pace = trunk_x_m
        else:
            pace = self._pace_x_m + vx * (tau_s - self._pace_tau_s)
        pace = min(max(pace, trunk_x_m), trunk_x_m + self.stones.pace_lead_max_m)
        self._pace_x_m, self._pace_tau_s = pace, tau_s
        return pace

    _pace_x_m = 0.0
    _pace_tau_s: float | None = None
    _marked_time = 0

    def _wait_standing(self, p_feet_world: FloatArray) -> None:
        """Stand and plan again at the next step (a wait, not a stop: no stop reason;
        the pace starts again, as waiting is no lag)."""
        self._planned_step = -1
        self._pace_tau_s = None
        if not self.holding:
            self._stand(p_feet_world)

    def _stand(self, p_feet_world: FloatArray) -> None:
        """Hold the trunk at its height over all four feet where they are."""
        height = float(self._base.p_world[2]) if self._base is not None else 0.3
        self.stepped.hold(height)
        self._footholds = np.column_stack([p_feet_world[:, :2], np.full(4, a1.FOOT_RADIUS_M)])

    def _estimator_trouble(self, t_s: float) -> str:
        cov = self.state_source.covariance
        if cov is None:
            return ""
        silent = t_s - self._last_contact_t_s
        if silent > self.stones.max_no_contact_s:
            return (
                f"no foot switch has read contact for {silent:.2f} s (max_no_contact_s="
                f"{self.stones.max_no_contact_s:g}): the switches have failed and the "
                "estimator has no leg odometry, stopping"
            )
        std = float(np.sqrt(np.max(np.diag(cov)[3:6])))  # (R, v, p): the velocity block
        # The prior's σ (0.1 m/s) is where the filter starts, not trouble: the stance
        # feet bring it to ≈ 0.02 m/s in 0.2 s.
        settled = t_s - self._reset_t_s >= _ESTIMATOR_SETTLE_S
        if settled and std > self.stones.max_velocity_std_mps:
            return (
                f"the estimator's velocity σ {std:.3f} m/s exceeds max_velocity_std_mps="
                f"{self.stones.max_velocity_std_mps:g} m/s: stopping rather than stepping blind"
            )
        return ""

    _last_image_t_s = 0.0
    _last_contact_t_s = _reset_t_s = 0.0

    def _awaiting_first_image(self) -> bool:
        return isinstance(self.footholds_source, CameraFootholds) and (
            self.footholds_source.frames == 0
        )

    def _camera_trouble(self, t_s: float) -> str:
        if not isinstance(self.footholds_source, CameraFootholds):
            return ""
        age = t_s - self._last_image_t_s
        if age > self.stones.max_image_age_s:
            return (
                f"no depth image for {age:.2f} s (max_image_age_s="
                f"{self.stones.max_image_age_s:g}): the camera stream is lost, stopping"
            )
        return ""

    def _check_stop(self, tau_s: float) -> None:
        if self._hold_since_s is not None and self.stop_reason is None:
            if tau_s - self._hold_since_s >= self.stones.stop_hold_s:
                self.stop_reason = self.stop_decision

    # --- reference and contacts ---------------------------------------------------------
    def _reference_trajectory(self, desired: RigidBodyState, tau_s: float) -> list[RigidBodyState]:
        ref = self.stepped.trajectory(desired, tau_s, path_y_m=self._path_y)
        # (t, reference vx, estimated vx, estimated x) of each MPC cycle, for the plots.
        self.velocity_log.append(
            (self._t0 + tau_s, ref[0].v_world[0], desired.v_world[0], desired.p_world[0])
        )
        return ref

    def _horizon_contacts(self, tau_s: float) -> np.ndarray:
        contacts = super()._horizon_contacts(tau_s)
        if self.holding:
            contacts[:] = True
        return contacts

    def _contact_at(self, phase: Any, sensed: np.ndarray) -> np.ndarray:
        if self.holding:
            return np.ones(4, dtype=bool)
        return super()._contact_at(phase, sensed)
