"""Generated courses: determinism, gap ranges, platforms, lanes and crossability."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stepstone.terrain import NOMINAL_FOOT_Y_M, TERRAIN_KINDS, Terrain, TerrainConfig, make_terrain
from stepstone.terrain.generators import gaps_with_sum

STONE_KINDS = ("aligned", "staggered", "random")
RANGES = [(0.07, 0.18), (0.02, 0.05), (0.25, 0.4), (0.1, 0.1)]
TOL = 1e-9


def _make(kind: str, seed: int = 0, **kw: float) -> Terrain:
    return make_terrain(TerrainConfig(kind=kind, seed=seed, **kw))  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_same_seed_gives_identical_terrain(kind: str) -> None:
    a, b = _make(kind, 7), _make(kind, 7)
    assert a == b
    assert a.boxes == b.boxes
    assert a.mjcf() == b.mjcf()


@pytest.mark.parametrize("kind", STONE_KINDS)
def test_different_seeds_give_different_courses(kind: str) -> None:
    courses = {_make(kind, s).boxes for s in range(10)}
    assert len(courses) == 10


def test_flat_is_the_ground_alone() -> None:
    t = _make("flat", 3, flat_length_m=5.0)
    assert len(t.boxes) == 1 and t.boxes[0].kind == "floor" and t.boxes[0].name == "floor"
    assert t.floor_z == 0.0 and t.goal_x == 5.0 and t.length_x == pytest.approx(5.0 + 1.5)
    assert t.gaps_x() == []
    xy = np.column_stack([np.linspace(-0.6, t.length_x, 50), np.zeros(50)])
    assert t.is_steppable(xy).all() and np.all(t.top_height(xy) == 0.0)
    assert _make("flat", 3).boxes == _make("flat", 4).boxes  # nothing random in flat


def _lanes(kind: str) -> tuple[str, ...]:
    return ("left", "right") if kind == "staggered" else ("both",)


@pytest.mark.parametrize("kind", STONE_KINDS)
@pytest.mark.parametrize(("gmin", "gmax"), RANGES)
def test_gaps_are_in_the_requested_range(kind: str, gmin: float, gmax: float) -> None:
    for seed in range(15):
        t = _make(kind, seed, gap_min_m=gmin, gap_max_m=gmax, n_stones=10)
        gaps = t.gaps_x()
        for lane in _lanes(kind):
            lane_gaps = sorted(g for g in gaps if g[2] == lane)
            assert len(lane_gaps) == 11, (lane, lane_gaps)
            widths = np.array([g1 - g0 for g0, g1, _ in lane_gaps])
            assert np.all(widths >= gmin - TOL) and np.all(widths <= gmax + TOL), widths
            assert lane_gaps[0][0] == pytest.approx(t.config.start_front_x_m, abs=TOL)
            assert lane_gaps[-1][1] == pytest.approx(t.goal_x, abs=TOL)
        assert {g[2] for g in gaps} == set(_lanes(kind))


@pytest.mark.parametrize("kind", STONE_KINDS)
def test_gaps_are_really_gaps(kind: str) -> None:
    """The middle of each reported gap is pit on the lane it belongs to."""
    lane_ys = {
        "both": np.linspace(-0.5, 0.5, 41),
        "left": [0.05, 0.13, 0.3],
        "right": [-0.3, -0.13],
    }
    for seed in range(10):
        t = _make(kind, seed)
        for g0, g1, lane in t.gaps_x():
            ys = np.asarray(lane_ys[lane])
            xy = np.column_stack([np.full(len(ys), 0.5 * (g0 + g1)), ys])
            assert not t.is_steppable(xy).any()
            assert np.all(t.top_height(xy) == t.floor_z)


@pytest.mark.parametrize("kind", STONE_KINDS)
def test_gaps_are_spread_over_the_range(kind: str) -> None:
    widths = [g1 - g0 for s in range(30) for g0, g1, _ in _make(kind, s).gaps_x()]
    assert min(widths) < 0.08 and max(widths) > 0.17
    assert 0.11 < float(np.mean(widths)) < 0.14


@pytest.mark.parametrize("kind", STONE_KINDS)
def test_platforms_and_heights(kind: str) -> None:
    t = _make(kind, 2, start_length_m=1.2, goal_length_m=1.0)
    start, goal = t.box("start"), t.box("goal")
    assert start.extent_x() == pytest.approx((0.35 - 1.2, 0.35))
    assert start.extent_y() == pytest.approx((-0.5, 0.5))
    assert goal.extent_x() == pytest.approx((t.goal_x, t.goal_x + 1.0))
    assert t.length_x == pytest.approx(t.goal_x + 1.0)
    grid = np.stack(np.meshgrid(np.linspace(-0.6, 0.35, 20), np.linspace(-0.5, 0.5, 11)), -1)
    assert t.is_steppable(grid).all()
    assert t.floor_z == -0.2
    assert all(b.top_z == 0.0 and b.height_m == 0.2 for b in t.boxes)
    assert t.boxes[0] is start and t.boxes[-1] is goal
    expected = {"aligned": (8, 8), "staggered": (16, 16), "random": (8, 16)}[kind]
    assert expected[0] <= len(t.stones) <= expected[1]
    assert _make(kind, 2, pit_depth_m=0.5).floor_z == -0.5


@pytest.mark.parametrize("kind", STONE_KINDS)
def test_stones_are_the_paper_blocks_and_do_not_overlap(kind: str) -> None:
    for seed in range(10):
        t = _make(kind, seed)
        for s in t.stones:
            assert s.size_xy == (0.1524, 0.4064)
            assert s.name.startswith("stone_")
        centers_x = [s.center_xy[0] for s in t.stones]
        assert centers_x == sorted(centers_x)
        for a, b in itertools.combinations(t.boxes, 2):
            ax0, ax1 = a.extent_x()
            bx0, bx1 = b.extent_x()
            ay0, ay1 = a.extent_y()
            by0, by1 = b.extent_y()
            overlap_x = min(ax1, bx1) - max(ax0, bx0)
            overlap_y = min(ay1, by1) - max(ay0, by0)
            assert overlap_x <= TOL or overlap_y <= TOL, (a.name, b.name)


def test_aligned_rows_span_the_width_so_both_sides_see_the_same_gaps() -> None:
    t = _make("aligned", 4)
    for s in t.stones:
        assert s.yaw_rad == 0.0 and s.center_xy[1] == 0.0
    for g0, g1, _ in t.gaps_x():
        x = 0.5 * (g0 + g1)
        assert not t.is_steppable(np.array([[x, 0.13], [x, -0.13]])).any()


def test_staggered_lanes_carry_the_left_and_right_feet() -> None:
    differ = 0
    for seed in range(10):
        t = _make("staggered", seed)
        left = [s for s in t.stones if s.name.endswith("_L")]
        right = [s for s in t.stones if s.name.endswith("_R")]
        assert len(left) == len(right) == 8
        for s in left:
            assert s.extent_y() == pytest.approx((0.0, 0.4064))
        for s in right:
            assert s.extent_y() == pytest.approx((-0.4064, 0.0))
        gl = [g1 - g0 for g0, g1, lane in t.gaps_x() if lane == "left"]
        gr = [g1 - g0 for g0, g1, lane in t.gaps_x() if lane == "right"]
        assert sum(gl) == pytest.approx(sum(gr), abs=1e-9)
        differ += not np.allclose(gl, gr, atol=1e-3)
    assert differ == 10


def _rows(t: Terrain) -> list[list[str]]:
    rows: dict[str, list[str]] = {}
    for s in t.stones:
        rows.setdefault(s.name[:9], []).append(s.name)
    return list(rows.values())


@pytest.mark.parametrize("omax", [0.0, 0.05, 0.08, 0.1])
def test_random_rows_stay_crossable(omax: float) -> None:
    """Every row offers each foot a 5 cm-margin foothold within omax - 2.3 cm of y = ±0.13."""
    orientations: set[float] = set()
    offsets: list[float] = []
    for seed in range(20):
        t = _make("random", seed, lateral_offset_max_m=omax)
        assert len(_rows(t)) == 8
        for row in _rows(t):
            stones = [t.box(n) for n in row]
            orientations |= {round(s.yaw_rad, 6) for s in stones}
            offsets += [s.center_xy[1] for s in stones if len(stones) == 1]
            x0, x1 = stones[0].extent_x()
            xs = np.linspace(x0 + 0.051, x1 - 0.051, 5)
            ys = np.linspace(-0.4, 0.4, 1601)
            for x, side in itertools.product(xs, (1.0, -1.0)):
                ok = t.is_steppable(np.column_stack([np.full_like(ys, x), ys]), 0.05)
                dist = np.min(np.abs(ys[ok] - side * NOMINAL_FOOT_Y_M)) if ok.any() else math.inf
                assert dist <= max(omax - 0.023, 0.0) + 1e-3, (seed, row, x, side, dist)
    assert orientations == {0.0, round(0.5 * math.pi, 6)}
    if omax > 0:
        assert max(np.abs(offsets)) > 0.5 * omax


def test_random_along_probability_extremes() -> None:
    across = _make("random", 1, random_along_prob=0.0)
    along = _make("random", 1, random_along_prob=1.0)
    assert all(s.yaw_rad == 0.0 for s in across.stones) and len(across.stones) == 8
    assert all(s.yaw_rad == 0.5 * math.pi for s in along.stones) and len(along.stones) == 16


@settings(max_examples=80, deadline=None)
@given(
    n=st.integers(1, 40),
    low=st.floats(0.0, 0.5),
    width=st.floats(0.0, 0.5),
    frac=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**31),
)
def test_gaps_with_sum_hits_the_total_inside_the_range(
    n: int, low: float, width: float, frac: float, seed: int
) -> None:
    high = min(low + width, 0.5)
    total = n * low + frac * n * (high - low)
    gaps = gaps_with_sum(np.random.default_rng(seed), n, total, low, high)
    assert gaps.shape == (n,)
    assert np.all(gaps >= low) and np.all(gaps <= high)
    assert float(gaps.sum()) == pytest.approx(total, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    kind=st.sampled_from(STONE_KINDS),
    seed=st.integers(0, 2**40),
    n=st.integers(1, 30),
    gmin=st.floats(0.0, 0.5),
    width=st.floats(0.0, 0.5),
)
def test_any_valid_config_gives_gaps_in_range(
    kind: str, seed: int, n: int, gmin: float, width: float
) -> None:
    gmax = min(gmin + width, 0.5)
    t = _make(kind, seed, n_stones=n, gap_min_m=gmin, gap_max_m=gmax)
    gaps = t.gaps_x()
    if gmin > 1e-6:
        assert len(gaps) == (n + 1) * len(_lanes(kind))
    widths = np.array([g1 - g0 for g0, g1, _ in gaps])
    assert np.all(widths >= gmin - TOL) and np.all(widths <= gmax + TOL)
    assert t.length_x == pytest.approx(t.goal_x + t.config.goal_length_m)
