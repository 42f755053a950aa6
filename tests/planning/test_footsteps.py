"""Footstep planner on hand-made maps: steppable footholds nearest the nominal (against a
brute-force search), look-ahead before a gap, lateral adjustment, infeasibility with its
reasons, the library interface, bad inputs. Walks over seeded courses:
``test_footstep_walks.py``."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from stepstone.errors import ConfigError, SensorError, StepstoneError
from stepstone.library import GaitLibrary, LibraryGrid
from stepstone.library.step_lengths import SWING_LEGS
from stepstone.perception.footholds import FootholdMap
from stepstone.planning.footsteps import FootstepPlanner, FootstepPlannerConfig
from tests.planning.footstep_cases import (
    FEET0,
    LINES,
    RES,
    Y,
    assert_planned_steppable,
    brute_force,
    random_map,
    rect_map,
    strips,
)

PAPER = FootstepPlannerConfig(step_range_m=(-0.2, 0.2))  # the paper's grid: steps ≤ 0.2 m


# ----------------------------------------------------------------------- nominal
def test_on_flat_ground_the_plan_is_the_nominal_exactly() -> None:
    planner = FootstepPlanner()
    rng = np.random.default_rng(0)
    nominal = rng.uniform(-0.15, 0.18, size=(planner.config.n_steps, 2))
    feet = np.array([[0.18, -Y], [0.18, Y], [-0.18, -Y], [-0.18, Y]])
    plan = planner.plan(feet, "FR+RL", nominal, strips((-1.0, 3.0)))
    assert plan.feasible and plan.reason == "" and plan.blocked == ""
    np.testing.assert_allclose(plan.step_lengths_m, nominal, atol=1e-12)
    np.testing.assert_array_equal(plan.lateral_offsets_m, 0.0)
    assert plan.cost == pytest.approx(0.0, abs=1e-20)
    assert plan.swing_legs[0] == SWING_LEGS[1] and plan.next_legs == (3, 0)
    by_leg = plan.footholds_by_leg()
    for leg in range(4):  # each leg's touchdowns are its lift-off plus its steps
        ks = [k for k, legs in enumerate(plan.swing_legs) if leg in legs]
        s = [nominal[k, plan.swing_legs[k].index(leg)] for k in ks]
        np.testing.assert_allclose(by_leg[leg, :, 0], feet[leg, 0] + np.cumsum(s), atol=1e-12)
        np.testing.assert_allclose(by_leg[leg, :, 1], feet[leg, 1])


@pytest.mark.parametrize(
    ("nominal", "gap"), [(0.15, (0.12, 0.21)), (0.19, (0.12, 0.21)), (0.10, (0.07, 0.145))]
)
def test_the_first_foothold_is_the_steppable_one_nearest_the_nominal(
    nominal: float, gap: tuple[float, float]
) -> None:
    """A gap around the nominal foothold, flat beyond it (every later nominal step lands
    on the flat): only the first step deviates, and it lands on the steppable point
    nearest the nominal (a 1 mm scan of the mask)."""
    fmap = strips((-1.0, gap[0]), (gap[1], 3.0))
    planner = FootstepPlanner(PAPER)
    plan = planner.plan(FEET0, "FL+RR", nominal, fmap)
    assert plan.feasible
    scan = np.arange(-0.2, 0.2, 0.001)
    ok = fmap.is_steppable(np.stack([scan, np.full_like(scan, Y)], axis=-1))
    nearest = scan[ok][np.argmin(np.abs(scan[ok] - nominal))]
    for side in (0, 1):
        x = plan.targets_world[0, side, 0]
        assert fmap.is_steppable(plan.targets_world[0, side])
        assert abs(x - nearest) <= planner.config.resolution_m + 1e-9
        assert plan.lateral_offsets_m[0, side] == 0.0
    np.testing.assert_allclose(plan.step_lengths_m[2:], nominal, atol=1e-12)


# ------------------------------------------------------------------ brute force
@pytest.mark.parametrize(
    ("lookahead", "max_lead_m", "edge_lead_m"),
    [(2, None, None), (3, None, None), (2, 0.04, None), (2, 0.04, 0.12)],
)
def test_the_plan_is_the_brute_force_optimum_on_random_maps(
    lookahead: int, max_lead_m: float | None, edge_lead_m: float | None
) -> None:
    cfg = FootstepPlannerConfig(
        max_lead_m=max_lead_m,
        edge_lead_m=edge_lead_m,
        step_range_m=(-0.06, 0.2),
        resolution_m=0.02,
        lateral_limit_m=0.02,
        lateral_resolution_m=0.01 if lookahead == 2 else 0.02,
        lookahead_steps_per_foot=lookahead,
        lateral_weight=3.0,
        max_lag_m=0.15,
    )
    planner = FootstepPlanner(cfg)
    rng = np.random.default_rng(12)
    n_feasible = n_blocked = n_relieved = 0
    for _ in range(8 if lookahead == 2 else 3):
        front, hind = random_map(rng), random_map(rng)
        feet = np.column_stack([rng.uniform(-0.3, 0.0, 4), LINES])
        nominal = rng.uniform(0.06, 0.16, size=(cfg.n_steps, 2))
        plan = planner.plan(feet, "FL+RR", nominal, front, hind, foot_line_y_m=LINES)
        assert_planned_steppable(plan, front, hind)
        costs = []
        for leg in range(4):
            ks = [k for k, legs in enumerate(plan.swing_legs) if leg in legs]
            side = plan.swing_legs[ks[0]].index(leg)
            fmap = front if leg < 2 else hind
            best = brute_force(cfg, fmap, feet[leg], LINES[leg], nominal[ks, side])
            assert plan.foot_feasible[leg] == math.isfinite(best), leg
            if math.isfinite(best):
                costs.append(best)
                got = cfg.step_weight * np.sum(
                    (plan.step_lengths_m[ks, side] - nominal[ks, side]) ** 2
                ) + cfg.lateral_weight * np.sum(plan.lateral_offsets_m[ks, side] ** 2)
                assert got == pytest.approx(best, rel=1e-9, abs=1e-15), leg
                assert plan.planned[ks, side].all()
            else:
                assert plan.foot_blocked[leg] in ("gap", "range")
        n_feasible += int(plan.feasible)
        n_blocked += int(not plan.feasible)
        n_relieved += int(plan.foot_edge_relief.sum())
        if plan.feasible:
            assert plan.cost == pytest.approx(sum(costs), rel=1e-9, abs=1e-15)
    assert n_feasible and n_blocked  # both kinds of answer occurred
    assert (n_relieved > 0) == (edge_lead_m is not None), n_relieved


# ------------------------------------------------------------------ look-ahead
def test_look_ahead_prepares_for_a_gap_the_greedy_step_could_not_cross() -> None:
    """x ≤ 0 | stone 0.10–0.20 | gap | x ≥ 0.37. The greedy foothold (nearest the nominal
    0.15) leaves 0.22 m to cross, more than the largest step: the planner lands near the
    stone's front edge instead and crosses with the next step."""
    fmap = strips((-1.0, 0.0), (0.10, 0.20), (0.37, 3.0))
    greedy = fmap.nearest_steppable(np.array([0.15, Y]), 0.2)
    assert greedy.found and greedy.xy_world[0] == pytest.approx(0.155, abs=0.006)
    ahead = np.arange(0.21, greedy.xy_world[0] + 0.2 + 1e-9, 0.001)
    assert not fmap.is_steppable(np.stack([ahead, np.full_like(ahead, Y)], -1)).any()
    plan = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, fmap)
    assert plan.feasible
    first, second = plan.footholds_by_leg()[:, 0, 0], plan.footholds_by_leg()[:, 1, 0]
    assert np.all((first >= 0.17 - 1e-9) & (first <= 0.20))
    assert np.all(second >= 0.37)
    assert_planned_steppable(plan, fmap, fmap)


def test_the_lead_bound_keeps_a_foot_from_running_ahead_of_its_progression() -> None:
    """x ≤ 0.02 | gap | x ≥ 0.28, nominal steps 0.125 (progression 0.125, 0.25, 0.375).
    The cheapest plan crosses at once and then takes nominal steps: every touchdown 0.16 m
    ahead of the progression (a hind foot under the belly, out of its reach). With
    ``max_lead_m`` 0.1 it waits on the near stone and crosses one swing later."""
    fmap = strips((-1.0, 0.02), (0.28, 3.0))
    progression = 0.125 * np.arange(1, 4)
    plans = {
        lead: FootstepPlanner(FootstepPlannerConfig(max_lead_m=lead)).plan(
            FEET0, "FL+RR", 0.125, fmap
        )
        for lead in (None, 0.1)
    }
    for plan in plans.values():
        assert plan.feasible
        assert_planned_steppable(plan, fmap, fmap)
    eager = plans[None].footholds_by_leg()[:, :, 0]
    assert np.all(eager[:, 0] >= 0.28)
    np.testing.assert_allclose(eager - progression, 0.16, atol=0.011)
    patient = plans[0.1].footholds_by_leg()[:, :, 0]
    assert np.all(patient[:, 0] <= 0.02) and np.all(patient[:, 1] >= 0.28)
    assert np.all(patient - progression <= 0.1 + 1e-9)
    # No room at all: a lead bound of 0 over a gap the progression ends in is a stop.
    stuck = FootstepPlanner(FootstepPlannerConfig(max_lead_m=0.0, max_lag_m=0.05))
    assert not stuck.plan(FEET0, "FL+RR", 0.125, fmap).feasible


def _replan_step_by_step(
    planner: FootstepPlanner, fmap: FootholdMap, n: int
) -> NDArray[np.float64]:
    """The closed loop's use of the planner: execute the first step of each plan, replan
    from where the feet now stand (nominal steps 0.07 m); the feet after ``n`` steps."""
    feet, swing = FEET0.copy(), "FL+RR"
    for _ in range(n):
        plan = planner.plan(feet, swing, 0.07, fmap)
        assert plan.feasible
        for side, leg in enumerate(plan.swing_legs[0]):
            feet[leg] = plan.targets_world[0, side]
        swing = "FR+RL" if swing == "FL+RR" else "FL+RR"
    return feet


def test_a_foot_at_a_gap_edge_crosses_when_replanned_step_by_step() -> None:
    """Feet at the near stone's edge (x = 0), far stone from 0.27 m, nominal steps 0.07 m,
    lead bound 0.15 m: the crossing cannot be a first swing (0.2 ahead of the nominal), so
    with the bound alone every plan crosses at the second swing — from where it stands
    again, for ever (on aligned course 7307 with both oracles the robot marked time like
    this for 30 s). With the edge relief each foot crosses on its next swing."""
    fmap = strips((-1.0, 0.0), (0.27, 3.0))
    stuck = _replan_step_by_step(FootstepPlanner(FootstepPlannerConfig(max_lead_m=0.15)), fmap, 8)
    assert np.all(stuck[:, 0] < 0.05), stuck[:, 0]  # the deadlock the relief is for
    planner = FootstepPlanner(FootstepPlannerConfig(max_lead_m=0.15, edge_lead_m=0.25))
    plan = planner.plan(FEET0, "FL+RR", 0.07, fmap)
    np.testing.assert_array_equal(plan.foot_edge_relief, [True] * 4)
    np.testing.assert_allclose(plan.step_lengths_m[0], 0.27, atol=RES)  # FL and RR cross
    assert_planned_steppable(plan, fmap, fmap)
    feet = _replan_step_by_step(planner, fmap, 2)
    assert np.all(feet[:, 0] >= 0.27), feet[:, 0]


def test_the_edge_relief_leaves_a_foot_that_can_progress_alone() -> None:
    """A foot with room on its stone keeps the lead bound (no early crossing): the stone
    reaches 0.10 m, so the first swing steps on it and crosses one swing later; and the
    plan is the one without any relief."""
    fmap = strips((-1.0, 0.10), (0.27, 3.0))
    bound = FootstepPlannerConfig(max_lead_m=0.15)
    relief = FootstepPlanner(replace(bound, edge_lead_m=0.25)).plan(FEET0, "FL+RR", 0.07, fmap)
    plain = FootstepPlanner(bound).plan(FEET0, "FL+RR", 0.07, fmap)
    assert not relief.foot_edge_relief.any()
    np.testing.assert_array_equal(relief.targets_world, plain.targets_world)
    assert np.all(relief.step_lengths_m[0] <= 0.10 + RES)


def test_a_foot_ahead_of_its_nominal_waits_at_the_edge() -> None:
    """Nominal steps of 0.02 m (≤ edge_progress_m: the foot is ahead of where the trunk
    wants it): standing at the edge is waiting, not a deadlock; no relief, no crossing."""
    fmap = strips((-1.0, 0.0), (0.27, 3.0))
    cfg = FootstepPlannerConfig(max_lead_m=0.15, edge_lead_m=0.25)
    plan = FootstepPlanner(cfg).plan(FEET0, "FL+RR", 0.02, fmap)
    assert plan.feasible and not plan.foot_edge_relief.any()
    assert np.all(plan.step_lengths_m[0] <= 0.0 + RES)


def test_the_edge_relief_is_bounded_by_edge_lead() -> None:
    """A crossing beyond the raised bound stays inadmissible: far stone from 0.40 m needs
    0.33 m beyond the 0.07 m nominal, more than 0.25; the foot stands (or the plan
    crosses later), it never lands beyond nominal + edge_lead_m on its first swing."""
    fmap = strips((-1.0, 0.0), (0.40, 3.0))
    cfg = FootstepPlannerConfig(step_range_m=(-0.2, 0.4), max_lead_m=0.15, edge_lead_m=0.25)
    plan = FootstepPlanner(cfg).plan(FEET0, "FL+RR", 0.07, fmap)
    assert plan.foot_edge_relief.all()
    assert np.all(plan.step_lengths_m[0] <= 0.07 + 0.25 + 1e-9)
    assert np.all(plan.step_lengths_m[0] < 0.40)


def test_edge_lead_needs_a_lead_bound_and_is_at_least_it() -> None:
    with pytest.raises(ConfigError, match="edge_lead_m"):
        FootstepPlannerConfig(edge_lead_m=0.25)
    with pytest.raises(ConfigError, match="edge_lead_m"):
        FootstepPlannerConfig(max_lead_m=0.15, edge_lead_m=0.1)
    with pytest.raises(ConfigError, match="edge_progress_m"):
        FootstepPlannerConfig(edge_progress_m=-0.01)


RELAXED: dict[str, Any] = {"blocked_lead_m": 0.3, "blocked_lag_m": 0.4}


def test_a_foot_the_lag_bound_sends_across_too_long_a_gap_is_searched_again() -> None:
    """Feet at x = 0, their stone steppable to 0.02 m, the next from 0.31 m (0.29 m from
    the edge: crossable; 0.31 from the feet: not), nominal steps 0.23 m (the trunk's pace
    ahead, as at a gap after marking time): the lag bound (0.2 m) makes the first swing
    progress ≥ 0.03 m, so it must cross from where the feet stand — a stop, reported as
    the lag bound's. Searched again with a 0.4 m lag bound the feet step to the edge
    first and cross from there (both oracles, aligned 7433)."""
    fmap = strips((-1.0, 0.02), (0.31, 3.0))
    bound = FootstepPlannerConfig(max_lead_m=0.15)
    plain = FootstepPlanner(bound).plan(FEET0, "FL+RR", 0.23, fmap)
    assert not plain.feasible and plain.foot_blocked == ("gap",) * 4
    assert "gap wider than the largest step 0.3 m" in plain.reason
    assert "the lag bound, max_lag_m=0.2 m behind its nominal progression" in plain.reason
    assert not plain.foot_replanned.any()
    again = FootstepPlanner(replace(bound, **RELAXED)).plan(FEET0, "FL+RR", 0.23, fmap)
    assert again.feasible and again.foot_replanned.all()
    assert_planned_steppable(again, fmap, fmap)
    x = again.footholds_by_leg()[:, :, 0]
    assert np.all(x[:, 0] <= 0.02) and np.all(x[:, 1] >= 0.31), x


def test_a_foot_whose_next_stone_lies_beyond_the_lead_bound_is_searched_again() -> None:
    """Next stone from 0.28 m, nominal steps 0.1 m, lag bound 0.05 m (the first swing must
    progress), lead bound 0.15 m (it may not land beyond 0.25 m): a stop, reported as the
    lead bound's, not as a gap wider than the largest step; with a 0.3 m lead bound for
    the second search the feet cross."""
    fmap = strips((-1.0, 0.0), (0.28, 3.0))
    bound = FootstepPlannerConfig(max_lead_m=0.15, max_lag_m=0.05)
    plain = FootstepPlanner(bound).plan(FEET0, "FL+RR", 0.1, fmap)
    assert not plain.feasible
    assert "its reach ends at the lead bound, max_lead_m=0.15 m" in plain.reason
    assert "wider than the largest step" not in plain.reason
    again = FootstepPlanner(replace(bound, blocked_lead_m=0.3)).plan(FEET0, "FL+RR", 0.1, fmap)
    assert again.feasible and again.foot_replanned.all()
    np.testing.assert_allclose(again.step_lengths_m[0], 0.28, atol=RES)


def test_only_the_feet_that_stopped_are_searched_again() -> None:
    """Front feet on one long stone, hind feet before the lead-bound gap of the test above:
    the fronts keep their plan to the bit, the hinds cross."""
    front = strips((-1.0, 3.0))
    hind = strips((-1.0, 0.0), (0.28, 3.0))
    bound = FootstepPlannerConfig(max_lead_m=0.15, max_lag_m=0.05)
    plain = FootstepPlanner(bound).plan(FEET0, "FL+RR", 0.1, front, hind)
    again = FootstepPlanner(replace(bound, blocked_lead_m=0.3)).plan(
        FEET0, "FL+RR", 0.1, front, hind
    )
    assert not plain.feasible and again.feasible
    np.testing.assert_array_equal(again.foot_replanned, [False, False, True, True])
    by_leg = again.footholds_by_leg(), plain.footholds_by_leg()
    np.testing.assert_array_equal(by_leg[0][:2], by_leg[1][:2])
    assert np.all(by_leg[0][2:, 0, 0] >= 0.28)


def test_a_plan_that_goes_ahead_is_the_same_with_the_second_search() -> None:
    """Random maps: wherever the plan with the bounds is feasible, the planner with the
    relaxed second search returns it unchanged (the second search runs only for stops)."""
    rng = np.random.default_rng(11)
    bound = FootstepPlannerConfig(max_lead_m=0.1, max_lag_m=0.05)  # tight: some stop
    plain, relaxed = FootstepPlanner(bound), FootstepPlanner(replace(bound, **RELAXED))
    feasible = rescued = 0
    for _ in range(40):
        fmap = random_map(rng)
        nominal = rng.uniform(0.0, 0.25, size=(bound.n_steps, 2))
        a = plain.plan(FEET0, "FR+RL", nominal, fmap)
        b = relaxed.plan(FEET0, "FR+RL", nominal, fmap)
        if a.feasible:
            feasible += 1
            np.testing.assert_array_equal(a.targets_world, b.targets_world)
            np.testing.assert_array_equal(a.step_lengths_m, b.step_lengths_m)
            assert a.cost == b.cost and not b.foot_replanned.any()
        else:
            assert b.foot_replanned.any()
            rescued += b.feasible
    assert 5 <= feasible < 40 and rescued > 0, (feasible, rescued)


def test_a_gap_wider_than_the_largest_step_still_stops_after_the_second_search() -> None:
    """The relaxed lag bound lets a foot wait longer before it counts as blocked: nominal
    steps of 0.15 m (0.45 m over the look-ahead, less the 0.4 m bound) are then met by a
    step to the edge; at 0.2 m they are not, and the gap is a stop."""
    fmap = strips((-1.0, 0.05), (0.40, 3.0))
    cfg = FootstepPlannerConfig(step_range_m=(-0.2, 0.2), max_lead_m=0.15, **RELAXED)
    assert FootstepPlanner(cfg).plan(FEET0, "FL+RR", 0.15, fmap).feasible
    plan = FootstepPlanner(cfg).plan(FEET0, "FL+RR", 0.2, fmap)
    assert not plan.feasible and plan.foot_replanned.all()
    assert "gap wider than the largest step 0.2 m" in plan.reason
    assert_planned_steppable(plan, fmap, fmap)


def test_the_second_search_bounds_are_checked() -> None:
    with pytest.raises(ConfigError, match="blocked_lead_m"):
        FootstepPlannerConfig(blocked_lead_m=0.3)  # no lead bound to relax
    with pytest.raises(ConfigError, match="blocked_lead_m"):
        FootstepPlannerConfig(max_lead_m=0.15, blocked_lead_m=0.1)
    with pytest.raises(ConfigError, match="blocked_lag_m"):
        FootstepPlannerConfig(blocked_lag_m=0.1)  # below max_lag_m = 0.2


# ---------------------------------------------------------------- infeasibility
def test_a_gap_wider_than_the_largest_step_is_infeasible_with_a_reason() -> None:
    fmap = strips((-1.0, 0.05), (0.40, 3.0))
    plan = FootstepPlanner(PAPER).plan(FEET0, "FL+RR", 0.15, fmap)
    assert not plan.feasible and plan.blocked == "gap"
    assert plan.foot_blocked == ("gap",) * 4 and not plan.foot_feasible.any()
    assert "gap wider than the largest step 0.2 m" in plan.reason
    assert all(name in plan.reason for name in ("FR", "FL", "RR", "RL"))
    np.testing.assert_allclose(plan.foot_frontier_x_m, 0.05, atol=RES)
    assert_planned_steppable(plan, fmap, fmap)  # what it did plan lands on the mask
    held = ~plan.planned
    assert held.any() and np.all(plan.step_lengths_m[held] == 0.0)
    # the same gap is crossable with a longer largest step
    wide = FootstepPlanner(FootstepPlannerConfig(step_range_m=(-0.2, 0.4)))
    assert wide.plan(FEET0, "FL+RR", 0.15, fmap).feasible


def test_unseen_footholds_are_reported_unknown_not_gap() -> None:
    unseen = rect_map([(-1.0, 0.05, -0.5, 0.5), (0.4, 3.0, -0.5, 0.5)], ((0.05, 0.4, -0.5, 0.5),))
    plan = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, unseen)
    assert not plan.feasible and plan.blocked == "unknown"
    assert "100 % of them are not known to the map" in plan.reason
    short = rect_map([(-1.0, 0.05, -0.5, 0.5)], x_range=(-1.0, 0.2))  # the map ends
    assert FootstepPlanner().plan(FEET0, "FL+RR", 0.15, short).foot_blocked == ("unknown",) * 4


def test_a_partly_unmapped_window_reports_the_unmapped_fraction() -> None:
    # Feet mid-cell at x = 0.005: swing 2 can reach the lattice x = 0.105 … 0.345 (25
    # points, one per 1 cm cell); cells with centres up to 0.215 are unmapped (12 of them,
    # 48 %), the rest is the known pit before the stone at 0.4.
    fmap = rect_map([(-1.0, 0.05, -0.5, 0.5), (0.4, 3.0, -0.5, 0.5)], ((0.05, 0.22, -0.5, 0.5),))
    feet = FEET0 + np.array([0.005, 0.0])
    plan = FootstepPlanner().plan(feet, "FL+RR", 0.15, fmap)
    assert plan.foot_blocked == ("unknown",) * 4
    assert "x 0.105–0.345 m" in plan.reason
    assert plan.reason.count("48 % of them are not known to the map") == 4


def test_unseen_ground_beyond_the_known_swings_does_not_stop_the_plan() -> None:
    # Mapped and steppable to x = 0.2, unseen beyond: of the nominal 0.15 m swings the
    # first two can land on mapped ground (the second short), the third cannot.
    fmap = rect_map([(-1.0, 0.2, -0.5, 0.5)], x_range=(-1.0, 0.21))
    plan = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, fmap)
    assert plan.feasible and plan.reason == ""
    assert "unknown" in plan.foot_blocked and not plan.foot_feasible.all()
    assert plan.planned[:4].all()  # every foot's first two swings (steps 0–3)
    assert_planned_steppable(plan, fmap, fmap)
    # Demanding the whole look-ahead known, it stops as before.
    strict = FootstepPlanner(FootstepPlannerConfig(known_swings=3))
    assert not strict.plan(FEET0, "FL+RR", 0.15, fmap).feasible
    with pytest.raises(ConfigError, match="known_swings"):
        FootstepPlannerConfig(known_swings=4)


def test_nominal_steps_beyond_the_range_are_reported() -> None:
    plan = FootstepPlanner().plan(FEET0, "FL+RR", 0.4, strips((-1.0, 3.0)))
    assert not plan.feasible and plan.blocked == "range"
    assert "nominal outruns the step range" in plan.reason
    # With a lead bound, nominal steps shorter than the range allows block it too, and
    # the reason names the lead bound, not the lag bound.
    cfg = FootstepPlannerConfig(step_range_m=(0.05, 0.3), max_lead_m=0.02)
    short = FootstepPlanner(cfg).plan(FEET0, "FL+RR", 0.0, strips((-1.0, 3.0)))
    assert not short.feasible and short.blocked == "range"
    assert "max_lead_m=0.02" in short.reason and "max_lag_m" not in short.reason


def test_hind_legs_use_the_hind_map() -> None:
    open_map = strips((-1.0, 3.0))
    walled = strips((-1.0, 0.05), (0.5, 3.0))
    plan = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, open_map, walled)
    np.testing.assert_array_equal(plan.foot_feasible, [True, True, False, False])
    assert plan.reason.startswith("RR") and "RL" in plan.reason and "FR" not in plan.reason
    same = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, walled)  # hind_map defaults
    assert not same.foot_feasible.any()


# -------------------------------------------------------------------- lateral
def test_lateral_adjustment_onto_a_stone_off_the_foot_line() -> None:
    """The stone at 0.1–0.3 is steppable only 2 cm (or more) outside each foot line: each
    foot lands on it with the smallest lateral offset that reaches it (cells are
    half-open, so that is 2 cm on the left and 3 cm on the right)."""
    stone = [(0.1, 0.3, Y + 0.02, 0.5), (0.1, 0.3, -0.5, -Y - 0.02)]
    fmap = rect_map([(-1.0, 0.02, -0.5, 0.5), *stone, (0.45, 3.0, -0.5, 0.5)])
    planner = FootstepPlanner()
    plan = planner.plan(FEET0, "FL+RR", 0.15, fmap, foot_line_y_m=LINES)
    assert plan.feasible
    by_leg = plan.footholds_by_leg()
    delta = planner.config.lateral_resolution_m
    for leg, sign in ((0, -1.0), (1, 1.0), (2, -1.0), (3, 1.0)):
        x, y = by_leg[leg, 0]
        assert 0.1 <= x <= 0.3
        offset = sign * (y - LINES[leg])  # outward positive
        assert 0.02 - 1e-9 <= offset <= 0.03 + 1e-9
        assert fmap.is_steppable([x, y]) and not fmap.is_steppable([x, y - sign * delta])
    assert_planned_steppable(plan, fmap, fmap)
    narrow = planner.with_config(lateral_limit_m=0.01)
    assert narrow.plan(FEET0, "FL+RR", 0.15, fmap, foot_line_y_m=LINES).blocked == "gap"


# ---------------------------------------------------------------- interfaces
def test_the_plan_queries_the_library_without_clamping() -> None:
    library = GaitLibrary.load()
    planner = FootstepPlanner(FootstepPlannerConfig.from_library(library))
    assert planner.config.step_range_m == (library.grid.values_m[0], library.grid.values_m[-1])
    fmap = strips((-1.0, 0.12), (0.21, 3.0))
    for swing in ("FL+RR", "FR+RL"):
        plan = planner.plan(FEET0, swing, 0.15, fmap)
        q = library.query(plan.l0, plan.l1, first_swing=plan.first_swing)
        assert not q.clamped
        np.testing.assert_allclose(q.gait.steps[:2], [plan.l0, plan.l1], atol=1e-12)


def test_the_config_takes_its_range_from_the_grid() -> None:
    grid = LibraryGrid((-0.2, -0.1, 0.0, 0.1, 0.2, 0.3))
    cfg = FootstepPlannerConfig.from_grid(grid, lateral_limit_m=0.05)
    assert cfg.step_range_m == (-0.2, 0.3) and cfg.lateral_limit_m == 0.05
    assert FootstepPlannerConfig().step_range_m == (-0.2, 0.3)  # the shipped grid's
    with pytest.raises(ConfigError, match="unknown"):
        FootstepPlannerConfig.from_grid(grid, lateral=0.05)
    with pytest.raises(ConfigError):
        FootstepPlannerConfig.from_grid((-0.2, 0.2))  # type: ignore[arg-type]


def test_the_plan_is_frozen_and_deterministic() -> None:
    fmap = strips((-1.0, 0.12), (0.21, 3.0))
    a = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, fmap)
    b = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, fmap)
    np.testing.assert_array_equal(a.targets_world, b.targets_world)
    assert a.cost == b.cost
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.feasible = False  # type: ignore[misc]
    with pytest.raises(ValueError):
        a.targets_world[0, 0, 0] = 1.0


@pytest.mark.parametrize(
    "change",
    [
        {"step_range_m": (0.2, -0.2)},
        {"step_range_m": (-0.2, 0.5)},
        {"step_range_m": (-0.2, 0.0)},
        {"step_range_m": (math.nan, 0.2)},
        {"step_range_m": 0.2},
        {"lateral_limit_m": -0.01},
        {"resolution_m": 0.0},
        {"resolution_m": 0.0002},
        {"lateral_resolution_m": math.nan},
        {"lookahead_steps_per_foot": 1},
        {"lookahead_steps_per_foot": 2.0},
        {"step_weight": 0.0},
        {"lateral_weight": -1.0},
        {"max_lag_m": -0.1},
    ],
)
def test_bad_config_is_refused(change: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        FootstepPlannerConfig(**change)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("feet", "kwargs", "error"),
    [
        (np.where(np.eye(4, 2) > 0, np.nan, FEET0), {}, SensorError),
        (np.full((4, 2), np.inf), {}, SensorError),
        (FEET0[:3], {}, SensorError),
        (FEET0.ravel(), {}, SensorError),
        ("feet", {}, SensorError),
        (FEET0, {"first_swing": "FL+FR"}, ConfigError),
        (FEET0, {"nominal_steps_m": np.full((5, 2), 0.1)}, ConfigError),
        (FEET0, {"nominal_steps_m": math.nan}, ConfigError),
        (FEET0, {"nominal_steps_m": 0.6}, ConfigError),
        (FEET0, {"front_map": np.zeros((10, 10))}, ConfigError),
        (FEET0, {"foot_line_y_m": [0.1, 0.2]}, SensorError),
        (FEET0, {"foot_line_y_m": [0.1, math.nan, 0.1, 0.1]}, SensorError),
    ],
)
def test_bad_inputs_raise_clear_errors(
    feet: object, kwargs: dict[str, object], error: type[StepstoneError]
) -> None:
    args: dict[str, object] = {
        "first_swing": "FL+RR",
        "nominal_steps_m": 0.15,
        "front_map": strips((-1.0, 3.0)),
    }
    args.update(kwargs)
    with pytest.raises(error):
        FootstepPlanner().plan(feet, **args)  # type: ignore[arg-type]
    assert issubclass(error, StepstoneError)


def test_feet_given_in_3d_use_their_xy() -> None:
    feet3 = np.column_stack([FEET0, np.full(4, 0.02)])
    fmap = strips((-1.0, 0.12), (0.21, 3.0))
    a = FootstepPlanner().plan(feet3, "FL+RR", 0.15, fmap)
    b = FootstepPlanner().plan(FEET0, "FL+RR", 0.15, fmap)
    np.testing.assert_array_equal(a.targets_world, b.targets_world)
