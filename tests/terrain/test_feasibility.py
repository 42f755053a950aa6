"""Course-feasibility oracle: known answers on hand-made courses, an independent graph
search, the shrink-and-clip geometry against Box.contains, and the seeded default courses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stepstone.errors import ConfigError, StepstoneError
from stepstone.terrain import (
    NOMINAL_FOOT_Y_M,
    Box,
    CourseFeasibility,
    Terrain,
    TerrainConfig,
    course_feasibility,
    make_terrain,
    shrunk_face_x_interval,
)

M = 0.05  # the default edge margin
EPS = 1e-12


def _box(name: str, kind: str, x0: float, x1: float, y0: float = -0.2, y1: float = 0.2) -> Box:
    """An axis-aligned box whose top face spans [x0, x1] × [y0, y1]."""
    return Box(name, kind, (0.5 * (x0 + x1), 0.5 * (y0 + y1)), (x1 - x0, y1 - y0), 0.0, 0.0, 0.2)


def _course(
    stones: list[Box], goal_x0: float, goal_y: tuple[float, float] = (-0.5, 0.5)
) -> Terrain:
    """Start platform [-0.65, 0.35] × ±0.5, the given stones, goal from ``goal_x0`` (1.5 m)."""
    start = _box("start", "start", -0.65, 0.35, -0.5, 0.5)
    goal = _box("goal", "goal", goal_x0, goal_x0 + 1.5, *goal_y)
    return Terrain(
        config=TerrainConfig(kind="aligned"),
        boxes=(start, *stones, goal),
        floor_z=-0.2,
        goal_x=goal_x0,
        length_x=goal_x0 + 1.5,
    )


def _two_stones() -> Terrain:
    """Gaps 0.10, 0.15, 0.12 between start, two 0.30 m stones and the goal."""
    a = _box("stone_000", "stone", 0.45, 0.75)
    b = _box("stone_001", "stone", 0.90, 1.20)
    return _course([a, b], 1.32)


def test_three_gaps_need_the_largest_gap_plus_two_margins() -> None:
    r = course_feasibility(_two_stones(), margin_m=M, max_swing_m=0.3)
    assert isinstance(r, CourseFeasibility)
    assert r.required_swing_m == pytest.approx(0.15 + 2 * M, abs=EPS)
    assert r.largest_gap_m == pytest.approx(0.15, abs=EPS)
    assert r.crossable and r.margin_m == M and r.max_swing_m == 0.3
    for ln in r.lines:
        assert ln.required_swing_m == pytest.approx(0.25, abs=EPS) and ln.crossable
        assert ln.critical_swing_x_m == pytest.approx((0.70, 0.95), abs=EPS)
        assert ln.blocking_swing_x_m is None
        expected = [(-0.6, 0.3), (0.5, 0.7), (0.95, 1.15), (1.37, 2.77)]
        assert np.allclose(ln.footholds_x_m, expected, atol=EPS)
    assert r.swing_slack_m == pytest.approx(0.05, abs=EPS)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.crossable = False  # type: ignore[misc]


def test_the_largest_swing_allowed_flips_crossable_at_the_requirement() -> None:
    t = _two_stones()
    need = course_feasibility(t, margin_m=M).required_swing_m
    above = course_feasibility(t, margin_m=M, max_swing_m=need + 1e-9)
    below = course_feasibility(t, margin_m=M, max_swing_m=need - 1e-9)
    assert above.crossable and not below.crossable
    assert below.required_swing_m == above.required_swing_m == need
    for ln in below.lines:
        assert not ln.crossable
        assert ln.blocking_swing_x_m == pytest.approx((0.70, 0.95), abs=EPS)
    # Below the 0.20 swing of the first gap, that gap blocks first along the path.
    low = course_feasibility(t, margin_m=M, max_swing_m=0.19)
    assert low.lines[0].blocking_swing_x_m == pytest.approx((0.30, 0.50), abs=EPS)
    assert course_feasibility(t, margin_m=M, max_swing_m=math.inf).crossable


def test_the_margin_sets_the_requirement() -> None:
    t = _two_stones()
    for m in (0.0, 0.02, 0.05, 0.1):
        assert course_feasibility(t, margin_m=m).required_swing_m == pytest.approx(0.15 + 2 * m)


def test_a_stone_narrower_than_two_margins_vanishes() -> None:
    narrow = _box("stone_000", "stone", 0.45, 0.53)  # 8 cm < 2 × 5 cm
    t = _course([narrow], 0.63)  # gaps 0.10 and 0.10
    r = course_feasibility(t, margin_m=M)
    assert r.required_swing_m == pytest.approx(0.10 + 0.08 + 0.10 + 2 * M, abs=EPS)
    assert len(r.lines[0].footholds_x_m) == 2  # start and goal only
    # Without the margin it is a foothold; with a 4 cm margin it is still a line of them.
    assert course_feasibility(t, margin_m=0.0).required_swing_m == pytest.approx(0.10)
    assert course_feasibility(t, margin_m=0.04).required_swing_m == pytest.approx(0.18)
    # A stone long in x but narrower than 2 m across vanishes too.
    thin = _box("stone_000", "stone", 0.45, 0.95, -0.2, -0.12)
    t2 = _course([thin], 1.05)
    r2 = course_feasibility(t2, margin_m=M, lateral_tolerance_m=0.1)
    assert r2.required_swing_m == pytest.approx(0.10 + 0.50 + 0.10 + 2 * M, abs=EPS)


def test_steps_within_a_long_stone_and_between_touching_stones_are_free() -> None:
    long_ = _box("stone_000", "stone", 0.45, 1.25)  # 0.8 m long: several landings
    t = _course([long_], 1.37)  # gaps 0.10, 0.12
    assert course_feasibility(t, margin_m=M).required_swing_m == pytest.approx(0.22, abs=EPS)
    # Faces whose shrunk faces overlap in x merge into one run of footholds.
    a = _box("stone_000", "stone", 0.45, 0.65)
    b = _box("stone_001", "stone", 0.55, 0.75, 0.0, 0.2)
    t2 = _course([a, b], 0.85)  # left line: gaps 0.10, 0.10; right line: b is not there
    r2 = course_feasibility(t2, margin_m=M)
    assert r2.line("left").required_swing_m == pytest.approx(0.20, abs=EPS)
    assert r2.line("right").required_swing_m == pytest.approx(0.20 + 2 * M, abs=EPS)
    assert r2.line("left").footholds_x_m[1] == pytest.approx((0.50, 0.70), abs=EPS)
    assert r2.line("right").footholds_x_m[1] == pytest.approx((0.50, 0.60), abs=EPS)
    # Touching boxes keep their own margins at the seam, as Terrain.is_steppable does:
    # crossing the seam is a 2m swing.
    c = _box("stone_000", "stone", 0.45, 0.75)
    d = _box("stone_001", "stone", 0.75, 1.25)
    t3 = _course([c, d], 1.30)  # gaps 0.10, 0 (seam), 0.05
    assert course_feasibility(t3, margin_m=M).required_swing_m == pytest.approx(0.20, abs=EPS)
    assert course_feasibility(t3, margin_m=0.08).required_swing_m == pytest.approx(0.26)


def _staggered_offset() -> Terrain:
    """Left stone shifted out: its 5 cm-shrunk face spans y ∈ [0.17, 0.2224], 4 cm beyond
    the left foot line y = 0.13; the right stone sits on the right line."""
    left = _box("stone_000_L", "stone", 0.45, 0.75, 0.12, 0.2724)
    right = _box("stone_000_R", "stone", 0.45, 0.75, -0.2, -0.05)
    return _course([left, right], 0.87)  # gaps 0.10, 0.12


def test_the_lateral_tolerance_decides_whether_an_offset_stone_is_usable() -> None:
    t = _staggered_offset()
    assert NOMINAL_FOOT_Y_M == 0.13
    tight = course_feasibility(t, margin_m=M, lateral_tolerance_m=0.03, max_swing_m=0.25)
    wide = course_feasibility(t, margin_m=M, lateral_tolerance_m=0.05, max_swing_m=0.25)
    # Right line: the stone is on the line either way.
    for r in (tight, wide):
        assert r.line("right").required_swing_m == pytest.approx(0.22, abs=EPS)
        assert r.line("FR") is r.line("RR") is r.line("right")
    # Left line: 3 cm cannot reach the stone (span start to goal), 5 cm can.
    assert tight.line("left").required_swing_m == pytest.approx(0.10 + 0.30 + 0.12 + 2 * M)
    assert wide.line("left").required_swing_m == pytest.approx(0.22, abs=EPS)
    assert not tight.crossable and wide.crossable
    assert tight.required_swing_m == tight.line("left").required_swing_m
    fr, fl, rr, rl = tight.leg_required_swing_m
    assert fr == rr == pytest.approx(0.22) and fl == rl == pytest.approx(0.62)
    assert tight.line("FL").legs == ("FL", "RL") and tight.line("RR").legs == ("FR", "RR")
    with pytest.raises(ConfigError):
        tight.line("middle")


def test_no_foothold_on_the_goal_means_no_path() -> None:
    t = _course([], 0.45, goal_y=(0.3, 0.5))  # the goal's shrunk face misses both lines
    r = course_feasibility(t, margin_m=M)
    assert r.required_swing_m == math.inf and not r.crossable
    for ln in r.lines:
        assert ln.footholds_x_m == () and ln.blocking_swing_x_m is None


@pytest.mark.parametrize("kind", ["flat", "slope"])
def test_flat_and_slope_are_trivially_crossable(kind: str) -> None:
    r = course_feasibility(make_terrain(TerrainConfig(kind=kind)), max_swing_m=0.01)
    assert r.crossable and r.required_swing_m == 0.0 and r.largest_gap_m == 0.0
    assert all(ln.critical_swing_x_m is None for ln in r.lines)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"margin_m": -0.01},
        {"margin_m": math.nan},
        {"margin_m": math.inf},
        {"max_swing_m": 0.0},
        {"max_swing_m": -0.2},
        {"max_swing_m": math.nan},
        {"lateral_tolerance_m": -0.01},
        {"lateral_tolerance_m": math.nan},
        {"foot_y_m": -0.13},
    ],
)
def test_invalid_inputs_raise_config_error(kwargs: dict[str, float]) -> None:
    with pytest.raises(ConfigError) as info:
        course_feasibility(_two_stones(), **kwargs)
    assert isinstance(info.value, StepstoneError)
    assert next(iter(kwargs)) in str(info.value)


def test_a_non_terrain_raises_config_error() -> None:
    with pytest.raises(ConfigError):
        course_feasibility("aligned")  # type: ignore[arg-type]


def test_shrunk_face_interval_matches_box_contains_on_a_grid() -> None:
    """The clipped x-interval of rotated boxes against a dense sampling of Box.contains."""
    rng = np.random.default_rng(1)
    xs = np.linspace(-0.6, 0.6, 1201)  # 1 mm grid
    for _ in range(40):
        box = Box("b", "stone", tuple(rng.uniform(-0.1, 0.1, 2)), tuple(rng.uniform(0.05, 0.5, 2)),
                  float(rng.uniform(-math.pi, math.pi)), 0.0, 0.2)  # fmt: skip
        m = float(rng.uniform(0.0, 0.08))
        y_lo = float(rng.uniform(-0.2, 0.15))
        y_hi = y_lo + float(rng.uniform(0.0, 0.1))
        ys = np.linspace(y_lo, y_hi, 101)
        grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
        hit = box.contains(grid, m).any(axis=1)
        iv = shrunk_face_x_interval(box, m, y_lo, y_hi)
        if iv is None:
            assert not hit.any()
        elif hit.any():
            assert xs[hit].min() >= iv[0] - 1e-9 and xs[hit].max() <= iv[1] + 1e-9
            assert xs[hit].min() <= iv[0] + 2e-3 and xs[hit].max() >= iv[1] - 2e-3
        else:  # a sliver thinner than the grid
            assert iv[1] - iv[0] < 2e-3 or y_hi - y_lo < 2e-3


def _minimax_by_graph(terrain: Terrain, m: float, y_lo: float, y_hi: float) -> float:
    """Independent reference: Dijkstra's bottleneck variant over faces as graph nodes, the
    edge A–B weighted by the x-distance between their shrunk, clipped intervals."""
    faces = [(b.kind, shrunk_face_x_interval(b, m, y_lo, y_hi)) for b in terrain.boxes]
    nodes = [(k, iv) for k, iv in faces if iv is not None]
    best = [math.inf] * len(nodes)
    done = [False] * len(nodes)
    for i, (k, _) in enumerate(nodes):
        if k == "start":
            best[i] = 0.0
    while not all(done):
        i = min((j for j in range(len(nodes)) if not done[j]), key=lambda j: best[j])
        done[i] = True
        if nodes[i][0] == "goal" or best[i] == math.inf:
            return best[i]
        a = nodes[i][1]
        for j, (_, b) in enumerate(nodes):
            w = max(0.0, b[0] - a[1], a[0] - b[1])
            best[j] = min(best[j], max(best[i], w))
    return math.inf


def test_the_sweep_agrees_with_a_graph_search_on_random_layouts() -> None:
    rng = np.random.default_rng(7)
    for trial in range(60):
        stones = []
        for i in range(int(rng.integers(0, 12))):
            x, y = rng.uniform(0.3, 2.0), rng.uniform(-0.3, 0.3)
            size = (float(rng.uniform(0.05, 0.4)), float(rng.uniform(0.05, 0.4)))
            yaw = float(rng.choice([0.0, 0.5 * math.pi, rng.uniform(0, math.pi)]))
            stones.append(Box(f"s{i}", "stone", (x, y), size, yaw, 0.0, 0.2))
        t = _course(stones, 2.2)
        m, tol = float(rng.uniform(0, 0.08)), float(rng.uniform(0, 0.08))
        r = course_feasibility(t, margin_m=m, lateral_tolerance_m=tol)
        for ln in r.lines:
            ref = _minimax_by_graph(t, m, ln.foot_y_m - tol, ln.foot_y_m + tol)
            assert ln.required_swing_m == pytest.approx(ref, abs=1e-12), trial


@pytest.mark.parametrize("kind", ["aligned", "staggered", "random"])
def test_seeded_default_courses(kind: str) -> None:
    """Required swing ≥ largest gap + 2m, with equality per lane where rows span the lane."""
    for seed in range(5):
        t = make_terrain(TerrainConfig(kind=kind, seed=seed))
        r = course_feasibility(t, margin_m=M, max_swing_m=0.3)
        assert math.isfinite(r.required_swing_m)
        assert r.required_swing_m >= r.largest_gap_m + 2 * M - 1e-12
        assert 0.07 + 2 * M <= r.required_swing_m <= 0.18 + 2 * M + 1e-12 and r.crossable
        for ln in r.lines:
            lane = {"aligned": "both", "staggered": ln.side, "random": "both"}[kind]
            widest = max(g1 - g0 for g0, g1, g in t.gaps_x() if g == lane)
            if kind == "random":
                assert ln.required_swing_m >= widest + 2 * M - 1e-12
            else:
                assert ln.required_swing_m == pytest.approx(widest + 2 * M, abs=1e-12)
        if kind == "aligned":
            assert r.required_swing_m == pytest.approx(r.largest_gap_m + 2 * M, abs=1e-12)
        # More margin never helps, more lateral freedom never hurts.
        assert course_feasibility(t, margin_m=0.06).required_swing_m >= r.required_swing_m
        tight = course_feasibility(t, margin_m=M, lateral_tolerance_m=0.0)
        assert tight.required_swing_m >= r.required_swing_m
