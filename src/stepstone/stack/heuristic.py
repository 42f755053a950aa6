"""The paper's Heuristic baseline on stepping stones (Agrawal et al. ICRA 2022, §V: the
baseline of Xie et al.'s GLiDE, run with motion_imitation's implementation).

"The closest stepping location to a Raibert-like footstep and a Jacobian linearized
rigid-body model, without any motion libraries": it only moves the footholds and keeps a
constant commanded CoM velocity. :class:`HeuristicStoneController` is the
:class:`~stepstone.stack.stones.StoneTrotController` (its InEKF state, camera map,
controlled stop, schedule, MPC and swing legs) with the library's gait selection swapped
out through its hooks:

* the MPC's reference is the nominal constant-velocity one
  (:class:`~stepstone.planning.nominal_reference.NominalReference`) at the command — no
  re-targeting, no integral correction, no path steering;
* the schedule is the fixed :class:`~stepstone.planning.gait_schedule.TrotConfig` trot;
* every MPC cycle each leg's next touchdown is motion_imitation's Raibert foothold
  (:func:`raibert_foothold_xy`) at the hip where the constant-velocity reference puts it
  at touchdown, moved to the nearest steppable cell of the map
  (:meth:`~stepstone.perception.footholds.FootholdMap.nearest_steppable`) within
  ``search_radius_m``. The map is segmented once per trot step, at its QS phase (as the
  other stone trots do). A leg about to swing with no steppable cell that near, an
  estimator past ``max_velocity_std_mps``, foot switches silent for ``max_no_contact_s``
  or a lost camera stream is the controlled stop (in QS, all feet down);
  a swinging leg whose new query finds none keeps its last (steppable) target.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from stepstone.errors import ConfigError
from stepstone.perception.footholds import FootholdMap
from stepstone.planning.footstep_types import LEG_NAMES
from stepstone.planning.gait_schedule import PHASE_CONTACTS
from stepstone.planning.nominal_reference import (
    NominalReference,
    VelocityCommand,
    hip_footprint_body,
)
from stepstone.robot import a1
from stepstone.robot.single_body import RigidBodyState
from stepstone.sim.types import BoolArray, FloatArray, SensorReadings
from stepstone.stack.heuristic_config import HeuristicStoneConfig
from stepstone.stack.stones import StoneTrotController
from stepstone.stack.stones_config import StoneTrotConfig

__all__ = ["HeuristicStep", "HeuristicStoneConfig", "HeuristicStoneController"]


def raibert_foothold_xy(
    hip_xy_world: npt.ArrayLike,
    v_hip_xy_world: npt.ArrayLike,
    v_cmd_hip_xy_world: npt.ArrayLike,
    stance_duration_s: float,
    gain_s: float,
) -> FloatArray:
    """motion_imitation's Raibert foothold (world xy, m):
    ``p = p_hip + v T_stance / 2 + k (v − v_cmd)``, v the hip's measured horizontal
    velocity, v_cmd the commanded one (m/s), T_stance and k in s."""
    hip = np.asarray(hip_xy_world, dtype=np.float64)
    v = np.asarray(v_hip_xy_world, dtype=np.float64)
    v_cmd = np.asarray(v_cmd_hip_xy_world, dtype=np.float64)
    out: FloatArray = hip + 0.5 * stance_duration_s * v + gain_s * (v - v_cmd)
    return out


class HeuristicStep(NamedTuple):
    """One trot step's decision, at its QS phase (read like a
    :class:`~stepstone.planning.footstep_types.FootstepPlan` by the stone plots):
    ``next_legs`` the pair about to swing, ``nominal_world`` (2, 2) their Raibert
    footholds, ``next_targets_world`` (2, 2) the nearest steppable points (the nominal
    where none was found), ``found`` (2,), ``feasible`` both found, ``reason`` why not."""

    next_legs: tuple[int, int]
    nominal_world: FloatArray
    next_targets_world: FloatArray
    found: BoolArray
    feasible: bool
    reason: str


class HeuristicStoneController(StoneTrotController):
    """Satisfies :class:`stepstone.sim.loop.Controller`; see the module docstring."""

    def __init__(self, config: HeuristicStoneConfig | None = None, terrain: Any = None) -> None:
        cfg = HeuristicStoneConfig() if config is None else config
        if not isinstance(cfg, HeuristicStoneConfig):
            raise ConfigError(
                f"HeuristicStoneController takes a HeuristicStoneConfig, not a {type(cfg).__name__}"
            )
        self.heuristic = cfg
        super().__init__(cfg, terrain)
        self.name = "heuristic"

    # --- hooks of StoneTrotController ---------------------------------------------------
    def _init_gait_selection(self, cfg: StoneTrotConfig) -> None:
        if not isinstance(self.reference, NominalReference):
            raise ConfigError("the heuristic tracks the nominal reference: trot.reference")
        self.nominal = self.reference
        self.search_radius_m = self.heuristic.search_radius_m
        self._hold_height_m: float | None = None
        self._step_map: FootholdMap | None = None
        self._ground_z_m = 0.0
        #: (t_s, leg, x, y) of every swing target commanded to a swinging leg, world m.
        self.target_log: list[tuple[float, int, float, float]] = []

    @property
    def holding(self) -> bool:
        return self._hold_height_m is not None

    _waiting = False  # standing for the first depth image

    def reset(self, readings: SensorReadings) -> None:
        self._hold_height_m, self._step_map = None, None
        self._waiting = False
        self.target_log.clear()
        super().reset(readings)

    def _plan_footholds(
        self,
        tau_s: float,
        state: RigidBodyState,
        p_feet_world: FloatArray,
        readings: SensorReadings,
    ) -> FloatArray:
        if self._awaiting_first_image() and not self._camera_trouble(readings.t_s):
            # A late camera: stand until its first image is in the map, as the stone
            # trot does (planned before it, every step would stop at the start).
            if not self._waiting:
                self._waiting = True
                self._stop("", tau_s, p_feet_world)
                self._hold_since_s = None  # standing, not stopped
            self._planned_step = -1
            return self._footholds
        if self._waiting:  # the image is in: walk on from the next step's QS
            if self.schedule.phase_at(tau_s).phase_index % 2:
                return self._footholds
            self._waiting, self._hold_height_m = False, None
            self.stop_decision = ""
        if self.holding:
            self._check_stop(tau_s)
            return self._footholds
        phase = self.schedule.phase_at(tau_s)
        nominal = self.raibert_footholds(tau_s, state)
        cfg = self.schedule.config
        step = int(np.floor(tau_s / (cfg.qs_duration_s + cfg.ds_duration_s) + 1e-9))
        if phase.phase_index % 2 == 0 and step != self._planned_step:
            self._planned_step = step
            swing_next = np.flatnonzero(~PHASE_CONTACTS[(phase.phase_index + 1) % 4])
            reason = self._decide_step(tau_s, nominal, p_feet_world, swing_next)
            if reason:
                self._stop(reason, tau_s, p_feet_world)
                return self._footholds
        return self._snap(tau_s, nominal, ~PHASE_CONTACTS[phase.phase_index])

    def _reference_trajectory(self, desired: RigidBodyState, tau_s: float) -> list[RigidBodyState]:
        cmd = self.config.command  # constant: the heuristic never re-targets the velocity
        if self._hold_height_m is not None:
            cmd = VelocityCommand(height_m=self._hold_height_m)  # stand still over the feet
        ref = self.nominal.trajectory(desired, cmd, tau_s)
        self.velocity_log.append(
            (self._t0 + tau_s, ref[0].v_world[0], desired.v_world[0], desired.p_world[0])
        )
        return ref

    # --- the heuristic ------------------------------------------------------------------
    def raibert_footholds(self, tau_s: float, state: RigidBodyState) -> FloatArray:
        """(4, 2) world xy of every leg's next touchdown after schedule time ``tau_s``:
        :func:`raibert_foothold_xy` at the hip the constant-velocity reference (from the
        measured ``state``) reaches at touchdown, with the hip's yaw-rate velocity."""
        cmd = self.config.command
        yaw_rate = float((state.R_world_body @ state.omega_body)[2])
        out = np.empty((4, 2))
        for leg in range(4):
            tau_td = self.schedule.next_touchdown_s(tau_s, leg) - tau_s
            ref = self.nominal.state_at(state, cmd, tau_td)
            r_hip = (ref.R_world_body @ hip_footprint_body(leg))[:2]
            twist = np.array([-r_hip[1], r_hip[0]])  # ẑ × r: the hip's velocity per rad/s
            out[leg] = raibert_foothold_xy(
                ref.p_world[:2] + r_hip,
                state.v_world[:2] + yaw_rate * twist,
                ref.v_world[:2] + cmd.yaw_rate_radps * twist,
                self.schedule.stance_duration_s,
                self.config.raibert_gain_s,
            )
        return out

    def _decide_step(
        self, tau_s: float, nominal: FloatArray, p_feet_world: FloatArray, swing_next: Any
    ) -> str:
        """At a step's QS: segment the map, and say why the pair about to swing cannot
        go ("" when it can)."""
        t_s = self._t0 + tau_s
        reason = self._estimator_trouble(t_s) or self._camera_trouble(t_s)
        if reason:
            return reason
        # The stones' level in the state's frame: the feet, all down in this QS.
        self._ground_z_m = float(p_feet_world[:, 2].mean()) - a1.FOOT_RADIUS_M
        fmap = self.footholds_source.footholds(self._ground_z_m)
        self._step_map = self.last_map = fmap
        near = fmap.nearest_steppable(nominal[swing_next], self.search_radius_m)
        missing = [
            f"{LEG_NAMES[leg]} at ({nominal[leg, 0]:.2f}, {nominal[leg, 1]:.2f})"
            for leg, found in zip(swing_next, near.found, strict=True)
            if not found
        ]
        reason = ""
        if missing:
            reason = (
                f"no steppable foothold within search_radius_m={self.search_radius_m:g} m of "
                f"the Raibert foothold of {', '.join(missing)} m: stopping rather than "
                "stepping blind"
            )
        legs = (int(swing_next[0]), int(swing_next[1]))
        step = HeuristicStep(
            legs, nominal[swing_next], near.xy_world, near.found, not missing, reason
        )
        self.plans.append((tau_s, step))  # type: ignore[arg-type]  # read as a FootstepPlan
        return reason

    def _snap(self, tau_s: float, nominal: FloatArray, swinging: BoolArray) -> FloatArray:
        """(4, 3) footholds: each Raibert point moved to the nearest steppable cell of the
        step's map; a swinging leg with none keeps its last target, a standing one (whose
        next swing is checked at its QS) its Raibert point, for the MPC's horizon."""
        assert self._step_map is not None
        near = self._step_map.nearest_steppable(nominal, self.search_radius_m)
        xy = np.where(near.found[:, None], near.xy_world, nominal)
        keep = swinging & ~near.found
        xy[keep] = self._footholds[keep, :2]
        for leg in np.flatnonzero(swinging):
            self.target_log.append((self._t0 + tau_s, int(leg), xy[leg, 0], xy[leg, 1]))
        self._footholds = np.column_stack([xy, np.full(4, self._ground_z_m + a1.FOOT_RADIUS_M)])
        return self._footholds

    def _stop(self, reason: str, tau_s: float, p_feet_world: FloatArray) -> None:
        """The controlled stop: all feet down where they are, the trunk held over them."""
        self.stop_decision = reason
        self._hold_since_s = tau_s
        z = float(self._base.p_world[2]) if self._base is not None else a1.NOMINAL_STANDING_HEIGHT_M
        self._hold_height_m = float(np.clip(z, 0.15, 0.35))
        self._footholds = np.column_stack([p_feet_world[:, :2], np.full(4, a1.FOOT_RADIUS_M)])
