"""FootholdMap queries against brute force, and its answers when nothing is steppable."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stepstone.errors import ConfigError, SensorError
from stepstone.perception import FootholdMap, GridGeometry, oracle_foothold_map
from stepstone.terrain import TerrainConfig, make_terrain


def _brute_force(fm: FootholdMap, q: np.ndarray, radius: float) -> float:
    """Distance from ``q`` to the nearest steppable cell centre, 0 on a steppable cell."""
    if fm.is_steppable(q):
        return 0.0
    centers = fm.geometry.centers_xy()[fm.steppable]
    if centers.size == 0:
        return np.inf
    d = float(np.min(np.linalg.norm(centers - q, axis=1)))
    return d if d <= radius else np.inf


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    density=st.floats(0.0, 0.3),
    radius=st.floats(0.0, 0.5),
)
def test_nearest_steppable_equals_brute_force(seed: int, density: float, radius: float) -> None:
    rng = np.random.default_rng(seed)
    g = GridGeometry((-0.3, 0.2), 0.02, (25, 18))
    fm = FootholdMap(g, rng.random(g.shape) < density, np.zeros(g.shape))
    queries = rng.uniform([-0.6, -0.1], [0.5, 0.9], size=(12, 2))  # some off the grid
    ans = fm.nearest_steppable(queries, radius)
    for q, xy, found, dist in zip(queries, ans.xy_world, ans.found, ans.distance_m, strict=True):
        expected = _brute_force(fm, q, radius)
        assert dist == pytest.approx(expected, abs=1e-12)
        assert found == np.isfinite(expected)
        if found:
            assert fm.is_steppable(xy)
            assert np.linalg.norm(xy - q) == pytest.approx(expected, abs=1e-12)
        else:
            np.testing.assert_array_equal(xy, q)  # the nominal is handed back unchanged


def test_is_steppable_on_known_points_of_the_oracle_map() -> None:
    terrain = make_terrain(TerrainConfig(kind="aligned", seed=0))
    g = GridGeometry.around((0.8, 0.0), (2.0, 1.0), 0.0125)
    fm = oracle_foothold_map(terrain, g, margin_m=0.05)
    stone = terrain.stones[1]
    inside = np.array(stone.center_xy)
    near_edge = inside + np.array([0.5 * stone.size_xy[0] - 0.02, 0.0])  # 2 cm from the edge
    pit = inside + np.array([0.5 * stone.size_xy[0] + 0.03, 0.0])
    np.testing.assert_array_equal(fm.is_steppable(np.stack([inside, near_edge, pit])), [1, 0, 0])
    assert not fm.is_steppable(np.array([10.0, 0.0]))  # off the grid
    assert fm.height_at(inside) == pytest.approx(0.0)
    assert fm.height_at(pit) == pytest.approx(terrain.floor_z)
    ans = fm.nearest_steppable(np.stack([pit, inside]), 0.2)
    assert ans.found.all() and ans.distance_m[1] == 0.0
    assert stone.contains(ans.xy_world[0], margin_m=0.05 - 0.0125)


def test_nothing_steppable_is_reported_not_raised() -> None:
    g = GridGeometry((0.0, 0.0), 0.05, (10, 10))
    empty = FootholdMap(g, np.zeros(g.shape, bool), np.full(g.shape, np.nan))
    assert not empty.any_steppable
    ans = empty.nearest_steppable(np.array([[0.2, 0.2], [0.4, 0.1]]), 1.0)
    assert not ans.found.any() and np.isinf(ans.distance_m).all()
    mask = np.zeros(g.shape, bool)
    mask[9, 9] = True
    far = FootholdMap(g, mask, np.zeros(g.shape))
    ans = far.nearest_steppable(np.array([0.02, 0.02]), 0.1)  # the only cell is 0.6 m away
    assert ans.found.shape == () and not ans.found
    assert far.nearest_steppable(np.array([0.02, 0.02]), 1.0).found


def test_bad_queries_raise() -> None:
    g = GridGeometry((0.0, 0.0), 0.05, (4, 4))
    fm = FootholdMap(g, np.ones(g.shape, bool), np.zeros(g.shape))
    with pytest.raises(SensorError):
        fm.nearest_steppable(np.array([np.nan, 0.0]), 0.1)
    with pytest.raises(SensorError):
        fm.is_steppable(np.array([[0.0, np.inf]]))
    with pytest.raises(ConfigError):
        fm.nearest_steppable(np.array([0.0, 0.0]), -0.1)
    with pytest.raises(ConfigError):
        FootholdMap(g, np.ones((3, 4), bool), np.zeros(g.shape))
    with pytest.raises(ValueError):
        fm.steppable[0, 0] = False  # a frozen snapshot
