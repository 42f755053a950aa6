"""Shared cases of the footstep-planner tests: hand-made foothold maps, an independent
brute-force search, and walks over seeded courses fed the planner's own footholds."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from stepstone.perception.footholds import FootholdMap
from stepstone.perception.grid import GridGeometry
from stepstone.perception.oracle import oracle_foothold_map
from stepstone.planning.footsteps import FootstepPlan, FootstepPlanner, FootstepPlannerConfig
from stepstone.terrain import NOMINAL_FOOT_Y_M, Terrain

Y = NOMINAL_FOOT_Y_M
LINES = np.array([-Y, Y, -Y, Y])  # FR, FL, RR, RL foot lines
RES = 0.01  # hand-made maps' cell, m
Rect = tuple[float, float, float, float]  # x0, x1, y0, y1 (cell centres inside count)
FEET0 = np.array([[0.0, -Y], [0.0, Y], [0.0, -Y], [0.0, Y]])  # every foot at x = 0


def rect_map(
    steppable: list[Rect],
    unknown: tuple[Rect, ...] = (),
    x_range: tuple[float, float] = (-1.0, 3.0),
) -> FootholdMap:
    """A map of RES cells over x_range × [-0.5, 0.5]: steppable where a cell centre lies in
    a ``steppable`` rectangle, height 0 there and -0.2 (the pit) elsewhere, NaN (unknown,
    not steppable) in ``unknown`` rectangles."""
    nx = round((x_range[1] - x_range[0]) / RES)
    g = GridGeometry((x_range[0], -0.5), RES, (nx, round(1.0 / RES)))
    c = g.centers_xy()

    def inside(rects: list[Rect]) -> np.ndarray:
        out = np.zeros(g.shape, dtype=bool)
        for x0, x1, y0, y1 in rects:
            out |= (c[..., 0] >= x0) & (c[..., 0] <= x1) & (c[..., 1] >= y0) & (c[..., 1] <= y1)
        return out

    ok, unk = inside(steppable), inside(list(unknown))
    height = np.where(ok, 0.0, -0.2)
    height[unk] = np.nan
    return FootholdMap(g, ok & ~unk, height)


def strips(*intervals: tuple[float, float]) -> FootholdMap:
    """Steppable x-intervals across the whole width."""
    return rect_map([(a, b, -0.5, 0.5) for a, b in intervals])


def assert_planned_steppable(plan: FootstepPlan, front: FootholdMap, hind: FootholdMap) -> None:
    for k, legs in enumerate(plan.swing_legs):
        for side, leg in enumerate(legs):
            if plan.planned[k, side]:
                fmap = front if leg < 2 else hind
                assert fmap.is_steppable(plan.targets_world[k, side]), (k, leg)


def brute_force(
    cfg: FootstepPlannerConfig,
    fmap: FootholdMap,
    xy0: np.ndarray,
    y_line: float,
    nominal: np.ndarray,
) -> float:
    """Least cost over every sequence of candidate swings (steps n + d·h within the
    range, offsets k·δ within the limit) that lands on steppable cells and never falls
    more than max_lag_m behind the nominal progression (nor, with a lead bound, more than
    max_lead_m ahead of it — edge_lead_m for a foot whose first swing cannot progress more
    than edge_progress_m within max_lead_m while its nominal step is longer than that,
    which must then progress if it can); inf if there is none."""
    h, (lo, hi) = cfg.resolution_m, cfg.step_range_m
    n_o = math.floor(cfg.lateral_limit_m / cfg.lateral_resolution_m + 1e-9)
    offsets = np.arange(-n_o, n_o + 1) * cfg.lateral_resolution_m
    per_swing = []
    for n in nominal:
        d = np.arange(math.ceil((lo - n) / h - 1e-9), math.floor((hi - n) / h + 1e-9) + 1)
        per_swing.append([(n + di * h, o) for di in d for o in offsets])
    grids = np.meshgrid(*[np.arange(len(c)) for c in per_swing], indexing="ij")
    combos = np.stack(
        [np.asarray(c)[g.ravel()] for c, g in zip(per_swing, grids, strict=True)], axis=1
    )  # (C, J, 2): step, offset
    x = xy0[0] + np.cumsum(combos[:, :, 0], axis=1)
    pts = np.stack([x, y_line + combos[:, :, 1]], axis=-1)
    ok = fmap.is_steppable(pts).all(axis=1)
    x_nominal = xy0[0] + np.cumsum(nominal)
    ok &= (x >= x_nominal - cfg.max_lag_m - 1e-9).all(axis=1)
    if cfg.max_lead_m is not None:
        lead = np.full(len(nominal), cfg.max_lead_m)
        if cfg.edge_lead_m is not None:  # a first swing that cannot progress: relieved
            step, offset = np.asarray(per_swing[0]).T
            first = fmap.is_steppable(np.stack([xy0[0] + step, y_line + offset], axis=-1))
            first &= step >= nominal[0] - cfg.max_lag_m - 1e-9
            ahead = step > cfg.edge_progress_m + 1e-9
            stuck = not (first & ahead & (step <= nominal[0] + cfg.max_lead_m + 1e-9)).any()
            if stuck and nominal[0] > cfg.edge_progress_m + 1e-9:
                lead[:] = cfg.edge_lead_m
                if (first & ahead & (step <= nominal[0] + cfg.edge_lead_m + 1e-9)).any():
                    ok &= combos[:, 0, 0] > cfg.edge_progress_m + 1e-9
        ok &= (x <= x_nominal + lead + 1e-9).all(axis=1)
    cost = cfg.step_weight * ((combos[:, :, 0] - nominal) ** 2).sum(axis=1)
    cost += cfg.lateral_weight * (combos[:, :, 1] ** 2).sum(axis=1)
    return float(cost[ok].min()) if ok.any() else math.inf


def random_map(rng: np.random.Generator) -> FootholdMap:
    """Random stones: x-intervals across the width, some narrowed laterally."""
    rects: list[Rect] = [(-1.0, 0.02, -0.5, 0.5)]
    x = 0.02
    while x < 1.5:
        x0 = x + rng.uniform(0.02, 0.24)
        x1 = x0 + rng.uniform(0.0, 0.1)
        if rng.random() < 0.5:
            rects.append((x0, x1, -0.5, 0.5))
        else:  # only a lateral strip near each line
            for sign in (-1.0, 1.0):
                c = sign * Y + rng.uniform(-0.04, 0.04)
                rects.append((x0, x1, c - 0.01, c + 0.01))
        x = x1
    return rect_map(rects)


class Walk(NamedTuple):
    reached: bool
    touchdowns: list[np.ndarray]  # (2,) world xy of each executed touchdown
    steps: list[np.ndarray]  # (2,) (left, right) step lengths executed
    last: FootstepPlan


def walk(terrain: Terrain, planner: FootstepPlanner, nominal: float = 0.15) -> Walk:
    """Feet from the nominal stance, the planner fed its own footholds step after step
    with one oracle map (front and hind), until every foot is on the goal platform or
    the plan is infeasible."""
    x0, x1, _, _ = terrain.bounds_xy()
    g = GridGeometry.around((0.5 * (x0 + x1), 0.0), (x1 - x0 + 0.4, 1.2), 0.0125)
    fmap = oracle_foothold_map(terrain, g, margin_m=0.05)
    feet = np.array([[0.183, -Y], [0.183, Y], [-0.183, -Y], [-0.183, Y]])
    swing = "FL+RR"
    touchdowns: list[np.ndarray] = []
    steps: list[np.ndarray] = []
    plan = None
    for _ in range(200):
        if np.all(feet[:, 0] >= terrain.goal_x + 0.05):
            assert plan is not None
            return Walk(True, touchdowns, steps, plan)
        plan = planner.plan(feet, swing, nominal, fmap, fmap, foot_line_y_m=LINES)
        if not plan.feasible:
            return Walk(False, touchdowns, steps, plan)
        for side, leg in enumerate(plan.next_legs):
            feet[leg] = plan.next_targets_world[side]
            touchdowns.append(feet[leg].copy())
        steps.append(plan.l0.copy())
        swing = "FR+RL" if swing == "FL+RR" else "FL+RR"
    raise AssertionError("the walk neither reached the goal nor stopped")


def assert_touchdowns_keep_the_margin(
    terrain: Terrain, w: Walk, cfg: FootstepPlannerConfig
) -> None:
    if not w.touchdowns:
        return
    pts = np.array(w.touchdowns)
    # a cell is steppable when its centre keeps 5 cm: any point of it keeps 5 cm − h/√2
    assert terrain.is_steppable(pts, margin_m=0.05 - 0.0125 / math.sqrt(2) - 1e-9).all()
    s = np.array(w.steps)
    assert s.min() >= cfg.step_range_m[0] - 1e-9 and s.max() <= cfg.step_range_m[1] + 1e-9
