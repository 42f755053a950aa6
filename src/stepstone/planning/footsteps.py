"""Footstep planner: the touchdowns of the next steps, on steppable terrain, looking ahead.

The paper's footstep planning (Agrawal et al. 2022, Sec. IV-B): for each upcoming
touchdown, the library's nominal foothold; then the step length closest to it whose
foothold lies on steppable terrain, with a lateral adjustment where the stones demand it.
Here every foot looks ``lookahead_steps_per_foot`` swings ahead (≥ 2), so a large gap is
prepared for (the foot lands where the next swing can cross) rather than discovered.

Convention (:mod:`stepstone.library.step_lengths`): a trot step moves one diagonal pair;
the step's (left, right) step lengths are the world-x displacements of its left and right
swinging foot (FL + RR, or RL + FR); the look-ahead's steps alternate the pairs, starting
with ``first_swing`` ("FL+RR" or "FR+RL", as in :meth:`GaitLibrary.query`). Step 0 gives
the library's l0, step 1 its l1: ``library.query(plan.l0, plan.l1,
first_swing=plan.first_swing)``. The robot walks along world +x (the courses' direction);
lateral offsets are in world y, from each foot's *line* (its nominal y; default the
foot's current y). They go to the swing targets only: the library's gaits keep y.

Algorithm (:mod:`stepstone.planning.footstep_search`): each foot by an exact dynamic
programme over a lattice of candidate touchdowns along its line (spacing
``resolution_m``, anchored so that the nominal steps are on it; lateral offsets every
``lateral_resolution_m`` up to ``lateral_limit_m``) minimising
Σ_k w_s (s_k − s_nominal,k)² + w_lat lateral_k² over its look-ahead, subject to every s_k
in ``step_range_m``, every touchdown on a steppable cell of its map (front legs
``front_map``, hind legs ``hind_map``: the map's memory), and the foot never more than
``max_lag_m`` behind where the nominal steps would have put it. The masks already keep
the edge margin, so a plan never lands outside the mask. The feet are independent (the
library's gaits take any (l0, l1) in range; the four are searched together, batched):
the plan's cost is the sum. Not modelled: collisions between feet, and reach limits of
the legs beyond the step range and the lag and lead bounds.

A foot that cannot keep within ``max_lag_m`` of its nominal progression over the look-ahead
is *blocked* — a gap wider than the largest step (``"gap"``), footholds the map has not
seen (``"unknown"``: cells of unknown height or off the map), or nominal steps longer than
the range allows (``"range"``; with a lead bound also nominal steps shorter than it
allows, so that even the shortest steps run more than ``max_lead_m`` ahead; a foot
standing at a gap's near edge has its first swing's lead bound raised to
``edge_lead_m``, or it would mark time there at every replan). A plan that would stop
is searched once more with the lag and lead bounds relaxed (``blocked_lag_m``,
``blocked_lead_m``; off by default), and the feet that stopped take that answer. Then
``feasible`` is False and ``reason`` says which foot, where and why: the closed loop
should make a controlled stop, never a blind step — except for unseen ground beyond a
foot's first ``known_swings`` swings: those land on mapped stones, and what lies beyond
is mapped as the robot walks on (standing, it would never be; a gap found there later is
still a controlled stop, from stones). Its targets are still steppable: the best
footholds up to where it is blocked, then held (step length 0, ``planned`` False). Note
the criterion is progress: when the nominal progression over the look-ahead is shorter
than ``max_lag_m`` (a very slow command), marking time in front of a gap still counts as
feasible (the plan's step lengths are 0).

Use in the closed loop (the stack wires it; a sketch)::

    planner = FootstepPlanner(FootstepPlannerConfig.from_library(library))
    plan = planner.plan(p_feet_world, first_swing, nominal_steps_m, front_map, hind_map,
                        foot_line_y_m=hip_lines_y)
    if not plan.feasible:        # plan.blocked, plan.reason: stop on the current stones
        ...
    gait = library.query(plan.l0, plan.l1, first_swing=plan.first_swing).gait
    targets = plan.next_targets_world   # swing targets (left, right); z: map.height_at

Re-plan at every touchdown (``first_swing`` alternates) or every MPC cycle (a swinging
foot passed at its lift-off foothold: on an unchanged map the targets stay put).

Performance (``benchmarks/footstep_planner.py``): a plan is about two hundred numpy
operations on arrays of at most a few ten thousand elements; at the defaults about 1 ms on
this project's 2-core machine when it is quiet, 1.5–2.5 ms of CPU under its usual load.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError, SensorError, check_choice
from stepstone.library.step_lengths import MAX_STEP_M, SWING_LEGS
from stepstone.perception.footholds import FootholdMap
from stepstone.planning.footstep_search import (
    BLOCK_CODES,
    FeetSearch,
    SearchSpec,
    lateral_offsets,
    search_feet,
)
from stepstone.planning.footstep_types import (
    DEFAULT_STEP_RANGE_M,
    FIRST_SWINGS,
    LEG_NAMES,
    FootstepPlan,
    FootstepPlannerConfig,
)

__all__ = [
    "DEFAULT_STEP_RANGE_M",
    "FIRST_SWINGS",
    "LEG_NAMES",
    "FootstepPlan",
    "FootstepPlanner",
    "FootstepPlannerConfig",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    """``a`` (a fresh array, owned by the plan) made read-only."""
    a.setflags(write=False)
    return a


def _as_feet(p: ArrayLike) -> FloatArray:
    try:
        a = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SensorError(f"p_feet_world must be a real (4, 2) or (4, 3) array: {exc}") from None
    if a.ndim != 2 or a.shape[0] != 4 or a.shape[1] not in (2, 3):
        raise SensorError(
            f"p_feet_world has shape {a.shape}: need (4, 2) or (4, 3) world positions of "
            "FR, FL, RR, RL, m"
        )
    if not np.isfinite(a).all():
        raise SensorError("p_feet_world contains NaN or inf: every coordinate must be finite")
    return a[:, :2]


def _as_nominal(nominal: ArrayLike, n_steps: int) -> FloatArray:
    try:
        a = np.asarray(nominal, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"nominal_steps_m must be real numbers: {exc}") from None
    if a.shape in ((), (2,), (n_steps, 2)):
        a = np.broadcast_to(a, (n_steps, 2))
    else:
        raise ConfigError(
            f"nominal_steps_m has shape {a.shape}: need a number, (left, right) or "
            f"({n_steps}, 2) step lengths in m"
        )
    if not np.isfinite(a).all() or np.abs(a).max() > MAX_STEP_M:
        raise ConfigError(f"nominal_steps_m must be finite with |s| ≤ {MAX_STEP_M} m")
    return np.array(a)


def _take(r: FeetSearch, other: FeetSearch, feet: BoolArray) -> FeetSearch:
    """``r`` with the answers of ``feet`` (F,) taken from ``other``."""

    def arr(a: NDArray[Any], b: NDArray[Any]) -> NDArray[Any]:
        out = np.array(a)
        out[feet] = b[feet]
        return out

    def tup(a: tuple[Any, ...], b: tuple[Any, ...]) -> tuple[Any, ...]:
        return tuple(bi if f else ai for ai, bi, f in zip(a, b, feet, strict=True))

    return FeetSearch(
        xy_world=arr(r.xy_world, other.xy_world),
        step_m=arr(r.step_m, other.step_m),
        lateral_m=arr(r.lateral_m, other.lateral_m),
        planned=arr(r.planned, other.planned),
        cost=arr(r.cost, other.cost),
        blocked=tup(r.blocked, other.blocked),
        frontier_x_m=arr(r.frontier_x_m, other.frontier_x_m),
        window_x_m=tup(r.window_x_m, other.window_x_m),
        unknown_fraction=tup(r.unknown_fraction, other.unknown_fraction),
        edge_relief=arr(r.edge_relief, other.edge_relief),
    )


def _pattern(
    first_swing: str, n_steps: int
) -> tuple[tuple[tuple[int, int], ...], IntArray, IntArray]:
    """For a first swing: the (left, right) legs of each step, and for each leg (FR, FL,
    RR, RL) the steps it swings in (4, n_steps // 2) and its side in them (4,)."""
    p0 = FIRST_SWINGS.index(first_swing)
    legs = tuple(SWING_LEGS[(p0 + k) % 2] for k in range(n_steps))
    ks = np.array([[k for k in range(n_steps) if leg in legs[k]] for leg in range(4)])
    sides = np.array([legs[int(ks[leg, 0])].index(leg) for leg in range(4)])
    return legs, ks, sides


class FootstepPlanner:
    """Plans footholds on steppable terrain (module docstring); stateless between calls."""

    def __init__(self, config: FootstepPlannerConfig | None = None) -> None:
        cfg = FootstepPlannerConfig() if config is None else config
        if not isinstance(cfg, FootstepPlannerConfig):
            raise ConfigError(f"config must be a FootstepPlannerConfig, got {type(cfg)}")
        self.config = cfg
        self._spec = SearchSpec(
            step_min_m=cfg.step_range_m[0],
            step_max_m=cfg.step_range_m[1],
            resolution_m=cfg.resolution_m,
            lateral_offsets_m=lateral_offsets(cfg.lateral_limit_m, cfg.lateral_resolution_m),
            step_weight=cfg.step_weight,
            lateral_weight=cfg.lateral_weight,
            max_lag_m=cfg.max_lag_m,
            max_lead_m=cfg.max_lead_m,
            edge_lead_m=cfg.edge_lead_m,
            edge_progress_m=cfg.edge_progress_m,
        )
        # The search a plan that would stop is tried again with (no edge relief there:
        # the raised bounds already cover a foot at a gap's edge).
        self._blocked_spec = None
        if cfg.blocked_lead_m is not None or cfg.blocked_lag_m is not None:
            self._blocked_spec = replace(
                self._spec,
                max_lead_m=cfg.max_lead_m if cfg.blocked_lead_m is None else cfg.blocked_lead_m,
                max_lag_m=cfg.max_lag_m if cfg.blocked_lag_m is None else cfg.blocked_lag_m,
                edge_lead_m=None,
            )
        self._pattern = {swing: _pattern(swing, cfg.n_steps) for swing in FIRST_SWINGS}

    def with_config(self, **changes: Any) -> FootstepPlanner:
        """A planner with some config fields changed."""
        return FootstepPlanner(replace(self.config, **changes))

    def plan(
        self,
        p_feet_world: ArrayLike,
        first_swing: str,
        nominal_steps_m: ArrayLike,
        front_map: FootholdMap,
        hind_map: FootholdMap | None = None,
        foot_line_y_m: ArrayLike | None = None,
    ) -> FootstepPlan:
        """Footholds for the next ``config.n_steps`` trot steps.

        Args:
            p_feet_world: (4, 2) or (4, 3) world positions of FR, FL, RR, RL, m: the stance
                feet where they stand, a swinging foot at its lift-off foothold (the step
                lengths are measured from it).
            first_swing: the pair that swings next, "FL+RR" or "FR+RL".
            nominal_steps_m: the nominal (left, right) step lengths, m: a number (every
                foot, every step), a (2,) pair (every step) or (n_steps, 2) per step —
                e.g. commanded speed × the gait's step period, or the library's nominal
                foothold minus the lift-off foothold for step 0.
            front_map: where FR and FL may land.
            hind_map: where RR and RL may land (the map's memory); default ``front_map``.
            foot_line_y_m: (4,) world y of each foot's line (its nominal lateral
                position, e.g. the hips' lines), m; the lateral limit is measured from it.
                Default: each foot's current y.

        Raises:
            SensorError: foot positions or lines of the wrong shape, NaN or inf.
            ConfigError: a bad ``first_swing``, nominal steps, or a map that is not a
                :class:`FootholdMap`.
        """
        feet = _as_feet(p_feet_world)
        check_choice("first_swing", first_swing, FIRST_SWINGS)
        n_steps = self.config.n_steps
        nominal = _as_nominal(nominal_steps_m, n_steps)
        hind = front_map if hind_map is None else hind_map
        for name, m in (("front_map", front_map), ("hind_map", hind)):
            if not isinstance(m, FootholdMap):
                raise ConfigError(f"{name} must be a FootholdMap, got {type(m).__name__}")
        if foot_line_y_m is None:
            lines = feet[:, 1].copy()
        else:
            lines = np.asarray(foot_line_y_m, dtype=np.float64)
            if lines.shape != (4,) or not np.isfinite(lines).all():
                raise SensorError(
                    f"foot_line_y_m={foot_line_y_m!r}: need 4 finite world y values, m"
                )
        swing_legs, ks_leg, sides = self._pattern[first_swing]
        leg_nominal = nominal[ks_leg, sides[:, None]]  # (4, swings): each leg's nominal steps
        maps = (front_map, front_map, hind, hind)
        r = search_feet(self._spec, maps, feet, lines, sides, leg_nominal)
        stops = self._stops(r)
        raised = np.zeros(4, dtype=np.bool_)
        if any(stops) and self._blocked_spec is not None:
            # Searched again with the relaxed bounds: the feet that stopped take that
            # search's answer (the feet are independent), the others keep theirs.
            raised = np.array(stops)
            again = search_feet(self._blocked_spec, maps, feet, lines, sides, leg_nominal)
            r = _take(r, again, raised)
            stops = self._stops(r)
        targets = np.empty((n_steps, 2, 2))
        steps = np.empty((n_steps, 2))
        lateral = np.empty((n_steps, 2))
        planned = np.empty((n_steps, 2), dtype=np.bool_)
        rows, cols = ks_leg, sides[:, None]  # leg f's swing j is step rows[f, j], side f
        targets[rows, cols] = r.xy_world
        steps[rows, cols] = r.step_m
        lateral[rows, cols] = r.lateral_m
        planned[rows, cols] = r.planned
        reasons = [
            self._reason(leg, r, feet[leg], rows[leg], leg_nominal[leg], bool(raised[leg]))
            for leg in range(4)
            if stops[leg]
        ]
        return FootstepPlan(
            first_swing=first_swing,
            swing_legs=swing_legs,
            step_lengths_m=_frozen(steps),
            targets_world=_frozen(targets),
            lateral_offsets_m=_frozen(lateral),
            nominal_steps_m=_frozen(nominal),
            planned=_frozen(planned),
            foot_feasible=_frozen(np.array([not code for code in r.blocked])),
            foot_blocked=r.blocked,
            foot_edge_relief=_frozen(r.edge_relief.copy()),
            foot_replanned=_frozen(raised),
            foot_frontier_x_m=_frozen(r.frontier_x_m),
            feasible=not reasons,
            reason=" ".join(reasons),
            cost=float(r.cost.sum()),
        )

    def _stops(self, r: FeetSearch) -> list[bool]:
        """Per leg, whether its block stops the plan: a gap or the step range anywhere,
        unmapped ground within its first ``known_swings`` swings."""
        assert all(code in BLOCK_CODES for code in r.blocked)
        known = self.config.known_swings
        return [
            bool(code) and (code != "unknown" or int(r.planned[leg].sum()) < known)
            for leg, code in enumerate(r.blocked)
        ]

    def _reason(
        self,
        leg: int,
        r: FeetSearch,
        xy0: FloatArray,
        ks: IntArray,
        nominal_m: FloatArray,
        raised: bool,
    ) -> str:
        """One sentence on why a leg is blocked (``nominal_m``: its nominal steps, m;
        ``raised``: it was searched again with the bounds ``blocked_lead_m``,
        ``blocked_lag_m``)."""
        cfg = self.config
        j = int(r.planned[leg].sum())
        where = f"at its swing {j + 1} of {len(ks)} (trot step {ks[j]})"
        head = f"{LEG_NAMES[leg]} (lift-off x={xy0[0]:.3f} m) is blocked {where}:"
        lo, hi = cfg.step_range_m
        lead_name, lead = "max_lead_m", cfg.max_lead_m
        lag_name, lag = "max_lag_m", cfg.max_lag_m
        if raised:
            if cfg.blocked_lead_m is not None:
                lead_name, lead = "blocked_lead_m", cfg.blocked_lead_m
            if cfg.blocked_lag_m is not None:
                lag_name, lag = "blocked_lag_m", cfg.blocked_lag_m
        elif bool(r.edge_relief[leg]):
            lead_name, lead = "edge_lead_m", cfg.edge_lead_m
        if r.blocked[leg] == "range":
            if lead is not None and float(nominal_m.min()) < lo:
                return (
                    f"{head} even steps of {lo:g} m run more than {lead_name}="
                    f"{lead:g} m ahead of the nominal steps (nominal steps down to "
                    f"{float(nominal_m.min()):.3f} m, shorter than the step range allows)."
                )
            return (
                f"{head} even steps of {hi:g} m fall more than {lag_name}={lag:g} m "
                "behind the nominal steps (the nominal outruns the step range)."
            )
        window = r.window_x_m[leg]
        assert window is not None
        w0, w1 = window
        band = f"|lateral| ≤ {cfg.lateral_limit_m:g} m"
        if r.blocked[leg] == "unknown":
            return (
                f"{head} no steppable foothold among those it could reach (x {w0:.3f}–"
                f"{w1:.3f} m, {band}), and {100.0 * r.unknown_fraction[leg]:.0f} % of them "
                "are not known to the map (unseen, occluded or off the map): stop, do not "
                "step blind."
            )
        head = (
            f"{head} no steppable foothold at x {w0:.3f}–{w1:.3f} m ({band}) and the "
            f"steppable terrain it reaches ends at x={r.frontier_x_m[leg]:.3f} m:"
        )
        # The lattice's last points within the bounds, as searched (cells of h from the
        # nominal progression): which bound ended the window, if any.
        h = cfg.resolution_m
        progression = float(xy0[0] + nominal_m[: j + 1].sum())
        lag_start = progression - math.floor(lag / h + 1e-9) * h
        tail = (
            f"; the lag bound, {lag_name}={lag:g} m behind its nominal progression, keeps it "
            f"from a shorter step (x ≥ {lag_start:.3f} m)."
            if w0 <= lag_start + 1e-6 and lag_start > float(xy0[0]) + lo + 1e-6
            else "."
        )
        if lead is not None:
            lead_end = progression + math.floor(lead / h + 1e-9) * h
            if w1 >= lead_end - 1e-6:  # its reach ended at the lead bound
                return (
                    f"{head} its reach ends at the lead bound, {lead_name}={lead:g} m ahead of "
                    f"its nominal progression (x={lead_end:.3f} m), before a step of {hi:g} m "
                    f"would{tail}"
                )
        return (
            f"{head} a gap wider than the largest step {hi:g} m (step range [{lo:g}, {hi:g}] "
            f"m){tail}"
        )
