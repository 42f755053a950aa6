"""The footstep planner's configuration and its answer (:mod:`.footsteps` plans).

Conventions (:mod:`stepstone.library.step_lengths`): legs FR, FL, RR, RL (0..3); a trot
step moves one diagonal pair, (left, right) = (FL, RR) or (RL, FR); its step lengths are
the world-x displacements of its left and right swinging foot, m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError, check_fields, check_range
from stepstone.library.grid import SHIPPED_VALUES_M, LibraryGrid
from stepstone.library.step_lengths import MAX_STEP_M
from stepstone.terrain.feasibility import DEFAULT_LATERAL_TOLERANCE_M

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
LEG_NAMES: tuple[str, ...] = ("FR", "FL", "RR", "RL")
FIRST_SWINGS: tuple[str, ...] = ("FL+RR", "FR+RL")
"""Which pair swings first, as in :meth:`GaitLibrary.query`: SWING_LEGS[0] = (FL, RR) or
SWING_LEGS[1] = (RL, FR)."""
LATERAL_DRIFT_ALLOWANCE_M = 0.03
"""What the planner's lateral band adds to the course's lateral tolerance for the
estimator's sideways drift against the world, m (``lateral_limit_m``)."""
DEFAULT_STEP_RANGE_M: tuple[float, float] = (min(SHIPPED_VALUES_M), max(SHIPPED_VALUES_M))
"""The step range of the default library grid, m (a planner for another library takes its
range with :meth:`FootstepPlannerConfig.from_grid`)."""
_MAX_CANDIDATES = 1000


@dataclass(frozen=True)
class FootstepPlannerConfig:
    """Parameters of :class:`FootstepPlanner` (lengths in m, weights in 1/m²).

    Attributes:
        step_range_m: (min, max) step length of one swing, m — the library's grid range
            (:meth:`from_grid`, :meth:`from_library`); min < max, max > 0, |·| ≤ 0.4.
        lateral_limit_m: largest lateral offset of a touchdown from its foot's line, m.
            Allowed [0, 0.15]. Default 9 cm: the course-feasibility oracle's lateral
            tolerance (6 cm: random courses keep a foothold within 5.7 cm of the world's
            foot lines in every row, and most of them need more than 4 cm somewhere) plus
            3 cm for the estimator's drift — the lines are fixed in the estimator's frame,
            which slides 2–3 cm sideways off the world's over a random course (measured:
            random 5041, 2.8 cm at x = 2 m), so a 6 cm band missed footholds the course
            has. Measured (``stepstone eval -t random -c gvmpc``, full stack): seeds
            3000–3039 33/40 at 6 cm, 35/40 at 9 cm, 36/40 at 11 cm; of the 22 random
            stops of Table I at 6 cm (seeds 5000–5099), 12 crossed at 9 cm.
        resolution_m: spacing of the candidate touchdowns along x (the step-length
            resolution), m. Allowed [0.001, 0.05], at most 1000 steps across the range.
            Keep it at most the map's cell (1.25 cm by default), so that no cell along a
            foot's line is skipped; finer costs time (``benchmarks/footstep_planner.py``).
        lateral_resolution_m: spacing of the lateral offsets, m. Allowed [0.001, 0.05].
        lookahead_steps_per_foot: swings planned per foot (the plan covers twice as many
            trot steps). Allowed [2, 8].
        step_weight: weight of (s − s_nominal)², 1/m². Allowed (0, 1e6].
        lateral_weight: weight of lateral², 1/m². Allowed [0, 1e6].
        known_swings: how many of a foot's next swings must land on mapped, steppable
            ground for the plan to go ahead; unmapped ground ("unknown") beyond them does
            not stop the robot (a gap does). Allowed [1, lookahead_steps_per_foot];
            ``lookahead_steps_per_foot`` stops on any unmapped cell the look-ahead reaches.
            Default 2 of the 3: on random courses, where stones off the foot lines leave
            occluded cells at the far end of the look-ahead, stopping there stopped 6 of 20
            crossable full-stack trials for good (a standing robot maps nothing new),
            while two mapped swings still prepare the crossing of a large gap.
        max_lag_m: how far a foot may fall behind its nominal progression (lift-off x
            plus the nominal step lengths so far) before the way ahead counts as blocked,
            m. Allowed [0, 2]. The default, about 1.5 nominal steps at 0.25 m/s, lets a foot
            shorten steps to line up a crossing and reports a gap wider than the largest
            step one or two steps before it.
        max_lead_m: how far a foot may land ahead of its nominal progression, m; None
            (the default here) for no bound. Allowed [0, 2]. A lead bound keeps a foot
            from crossing a gap early and then running ahead of the trunk (a hind foot
            out of reach, under the belly); the stone trot sets 15 cm
            (:class:`~stepstone.stack.stones_config.StoneTrotConfig`).
        edge_lead_m: with a lead bound, the first swing's bound for a foot standing at a
            gap's near edge, m; None (the default here) for none. The bound is measured
            from each plan's lift-off, so a foot there whose crossing is longer than its
            nominal step plus ``max_lead_m`` is planned to mark time and cross a swing
            later — at every replan, never crossing (the robot marked time 30 s on aligned
            course 7307). A foot whose first swing cannot progress within ``max_lead_m``
            (no steppable touchdown more than ``edge_progress_m`` ahead of its lift-off)
            while its nominal step is longer than that (a foot ahead of its nominal is
            waiting for the trunk, not stuck) has its bound raised to this for the plan,
            and where its first swing can then progress, takes such a step. Allowed
            [max_lead_m, 2]; the stone trot leaves it off (:class:`StoneTrotConfig`).
        edge_progress_m: the forward distance from its lift-off a first swing must reach
            not to count as standing at the edge, m. Allowed [0, 0.2]. Default 3 cm: a
            foot at a mask's edge creeps a cell or two (measured: 1 cm steps while marking
            time).
        blocked_lead_m, blocked_lag_m: the lead and lag bounds a plan that would stop is
            searched again with, m; None (the defaults here) for the bound unchanged, both
            None for no second search. A plan that would stop (some foot blocked within
            its first ``known_swings`` swings) is searched once more with these bounds, and
            the feet that stopped take that search's answer (the others keep theirs: the
            feet are independent). Only a plan that would have stopped changes. The bounds
            keep feet from crossing early (lead) and detect a gap wider than the largest
            step in time (lag), but a stop ends the walk, and feet stopped that had a way
            on: a hind foot 1–3 cm behind its stone's steppable end, its nominal step long
            enough that the lag bound made it cross from there, 1 cm beyond its largest
            step, when a short step to the edge first would have let it cross (both
            oracles, aligned 7433, 7443: "a gap wider than the largest step" at gaps of
            0.177 m); a foot whose next stone lay beyond the lead bound. Allowed
            [max_lead_m, 2] (needs a lead bound) and [max_lag_m, 2].
    """

    step_range_m: tuple[float, float] = DEFAULT_STEP_RANGE_M
    lateral_limit_m: float = DEFAULT_LATERAL_TOLERANCE_M + LATERAL_DRIFT_ALLOWANCE_M
    resolution_m: float = 0.01
    lateral_resolution_m: float = 0.01
    lookahead_steps_per_foot: int = 3
    known_swings: int = 2
    step_weight: float = 1.0
    lateral_weight: float = 4.0
    max_lag_m: float = 0.2
    max_lead_m: float | None = None
    edge_lead_m: float | None = None
    edge_progress_m: float = 0.03
    blocked_lead_m: float | None = None
    blocked_lag_m: float | None = None

    def __post_init__(self) -> None:
        check_fields(self)
        try:
            lo, hi = (float(v) for v in self.step_range_m)
        except (TypeError, ValueError):
            raise ConfigError(
                f"step_range_m={self.step_range_m!r}: need (min, max) step lengths in m"
            ) from None
        if (
            not (math.isfinite(lo) and math.isfinite(hi) and -MAX_STEP_M <= lo < hi <= MAX_STEP_M)
            or not hi > 0.0
        ):
            raise ConfigError(
                f"step_range_m={self.step_range_m!r}: need finite min < max in "
                f"[−{MAX_STEP_M}, {MAX_STEP_M}] m with max > 0"
            )
        object.__setattr__(self, "step_range_m", (lo, hi))
        check_range("lateral_limit_m", self.lateral_limit_m, 0.0, 0.15)
        check_range("resolution_m", self.resolution_m, 0.001, 0.05)
        check_range("lateral_resolution_m", self.lateral_resolution_m, 0.001, 0.05)
        n = self.lookahead_steps_per_foot
        if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 8:
            raise ConfigError(f"lookahead_steps_per_foot={n!r}: allowed integers in [2, 8]")
        k = self.known_swings
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= n:
            raise ConfigError(
                f"known_swings={k!r}: allowed integers in [1, lookahead_steps_per_foot={n}]"
            )
        check_range("step_weight", self.step_weight, 1e-12, 1e6)
        check_range("lateral_weight", self.lateral_weight, 0.0, 1e6)
        check_range("max_lag_m", self.max_lag_m, 0.0, 2.0)
        if self.max_lead_m is not None:
            check_range("max_lead_m", self.max_lead_m, 0.0, 2.0)
        if self.edge_lead_m is not None:
            if self.max_lead_m is None:
                raise ConfigError(
                    f"edge_lead_m={self.edge_lead_m!r} raises the lead bound max_lead_m at a "
                    "gap's edge, and there is none: set max_lead_m, or edge_lead_m=None"
                )
            check_range("edge_lead_m", self.edge_lead_m, self.max_lead_m, 2.0)
        check_range("edge_progress_m", self.edge_progress_m, 0.0, 0.2)
        if self.blocked_lead_m is not None:
            if self.max_lead_m is None:
                raise ConfigError(
                    f"blocked_lead_m={self.blocked_lead_m!r} raises the lead bound max_lead_m "
                    "for a blocked foot, and there is none: set max_lead_m, or "
                    "blocked_lead_m=None"
                )
            check_range("blocked_lead_m", self.blocked_lead_m, self.max_lead_m, 2.0)
        if self.blocked_lag_m is not None:
            check_range("blocked_lag_m", self.blocked_lag_m, self.max_lag_m, 2.0)
        if (hi - lo) / self.resolution_m > _MAX_CANDIDATES:
            raise ConfigError(
                f"resolution_m={self.resolution_m!r} gives more than {_MAX_CANDIDATES} step "
                f"lengths across step_range_m={self.step_range_m!r}: choose a coarser one"
            )

    @classmethod
    def from_grid(cls, grid: LibraryGrid, **overrides: Any) -> FootstepPlannerConfig:
        """A config whose step range is the grid's [min L, max L] (the library never
        extrapolates), other fields from ``overrides`` or the defaults."""
        if not isinstance(grid, LibraryGrid):
            raise ConfigError(f"grid must be a LibraryGrid, got {type(grid).__name__}")
        names = {f.name for f in fields(cls)} - {"step_range_m"}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ConfigError(f"unknown FootstepPlannerConfig fields {unknown}")
        v = grid.values
        return cls(step_range_m=(float(v[0]), float(v[-1])), **overrides)

    @classmethod
    def from_library(cls, library: Any, **overrides: Any) -> FootstepPlannerConfig:
        """:meth:`from_grid` of a :class:`~stepstone.library.GaitLibrary`'s grid."""
        return cls.from_grid(library.grid, **overrides)

    @property
    def n_steps(self) -> int:
        """Trot steps the plan covers (two per foot-swing of the look-ahead)."""
        return 2 * self.lookahead_steps_per_foot


@dataclass(frozen=True)
class FootstepPlan:
    """The planner's answer over ``n_steps`` trot steps k = 0 … n_steps − 1 (arrays
    read-only; lengths in m, positions world xy).

    Attributes:
        first_swing: the pair of step 0, "FL+RR" or "FR+RL" (pass it to
            :meth:`GaitLibrary.query` with ``l0``, ``l1``).
        swing_legs: (left leg, right leg) swinging in each step (FR=0, FL=1, RR=2, RL=3).
        step_lengths_m: (n_steps, 2) (left, right) x step length of each step, m.
        targets_world: (n_steps, 2, 2) touchdown xy of (left, right) in each step, m.
        lateral_offsets_m: (n_steps, 2) touchdown y minus the foot's line y, m.
        nominal_steps_m: (n_steps, 2) the nominal step lengths planned against, m.
        planned: (n_steps, 2) the touchdown is a chosen steppable foothold (False: the
            foot is blocked before it and held, step length 0).
        foot_feasible: (4,) per leg, a steppable sequence over its whole look-ahead exists
            (False also for a leg blocked by unmapped ground beyond its ``known_swings``,
            which does not make the plan infeasible).
        foot_blocked: per leg "" or why it is blocked: "gap", "unknown" or "range".
        foot_edge_relief: (4,) per leg, it stood at a gap's edge and had its lead bound
            raised to ``edge_lead_m`` (:class:`FootstepPlannerConfig`).
        foot_replanned: (4,) per leg, it would have stopped the plan and was searched again
            with the bounds ``blocked_lead_m``, ``blocked_lag_m``
            (:class:`FootstepPlannerConfig`).
        foot_frontier_x_m: (4,) per leg the farthest x it reaches on steppable footholds
            within its look-ahead (for a blocked leg: where the steppable terrain it can
            reach ends), m.
        feasible: no leg blocked by a gap, the step range, or unmapped ground within its
            first ``known_swings`` swings.
        reason: "" when feasible, else one sentence per blocked leg.
        cost: the objective Σ w_s (s − s_nominal)² + w_lat lateral² of the planned steps.
    """

    first_swing: str
    swing_legs: tuple[tuple[int, int], ...]
    step_lengths_m: FloatArray
    targets_world: FloatArray
    lateral_offsets_m: FloatArray
    nominal_steps_m: FloatArray
    planned: BoolArray
    foot_feasible: BoolArray
    foot_blocked: tuple[str, ...]
    foot_edge_relief: BoolArray
    foot_replanned: BoolArray
    foot_frontier_x_m: FloatArray
    feasible: bool
    reason: str
    cost: float

    @property
    def n_steps(self) -> int:
        """Number of trot steps planned."""
        return len(self.swing_legs)

    @property
    def l0(self) -> FloatArray:
        """(left, right) step lengths of the next step, m: the library's l0."""
        return self.step_lengths_m[0]

    @property
    def l1(self) -> FloatArray:
        """(left, right) step lengths of the step after, m: the library's l1."""
        return self.step_lengths_m[1]

    @property
    def next_legs(self) -> tuple[int, int]:
        """(left, right) legs of the next step."""
        return self.swing_legs[0]

    @property
    def next_targets_world(self) -> FloatArray:
        """(2, 2) touchdown xy of the next step's (left, right) foot, m."""
        return self.targets_world[0]

    @property
    def blocked(self) -> str:
        """ "" when feasible, else "unknown" if some leg is blocked by unseen terrain, else
        "gap" or "range"."""
        codes = set(self.foot_blocked) - {""}
        for code in ("unknown", "gap", "range"):
            if code in codes:
                return code
        return ""

    def footholds_by_leg(self) -> FloatArray:
        """(4, n_steps // 2, 2) each leg's touchdowns over the look-ahead, in order, m."""
        out = np.empty((4, self.n_steps // 2, 2))
        count = [0, 0, 0, 0]
        for k, legs in enumerate(self.swing_legs):
            for side, leg in enumerate(legs):
                out[leg, count[leg]] = self.targets_world[k, side]
                count[leg] += 1
        return out
