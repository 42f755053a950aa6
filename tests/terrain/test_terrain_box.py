"""Box: containment with margin and yaw, corners and extents."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stepstone.errors import ConfigError
from stepstone.terrain import Box


def _box(yaw: float = 0.3, size: tuple[float, float] = (0.4, 0.2)) -> Box:
    return Box("b", "stone", (1.0, 2.0), size, yaw, 0.0, 0.2)


def _to_world(box: Box, local: np.ndarray) -> np.ndarray:
    c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(local) @ rot.T + np.asarray(box.center_xy)


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, 0.5 * math.pi, 2.9])
@pytest.mark.parametrize("margin", [0.0, 0.03, 0.05, -0.02])
def test_points_just_inside_and_outside_the_shrunk_face(yaw: float, margin: float) -> None:
    box = _box(yaw)
    hx, hy = 0.2 - margin, 0.1 - margin
    eps = 1e-6
    inside_local = np.array(
        [[hx - eps, 0], [-hx + eps, 0], [0, hy - eps], [0, -hy + eps], [hx - eps, hy - eps]]
    )
    outside_local = np.array(
        [[hx + eps, 0], [-hx - eps, 0], [0, hy + eps], [0, -hy - eps], [hx + eps, hy - eps]]
    )
    assert box.contains(_to_world(box, inside_local), margin).all()
    assert not box.contains(_to_world(box, outside_local), margin).any()


def test_margin_of_half_the_short_side_leaves_nothing_off_centre() -> None:
    box = _box()
    pts = _to_world(box, np.array([[0.0, 0.0], [0.0, 0.001], [0.05, 0.0]]))
    assert box.contains(pts, 0.0999).tolist() == [True, False, True]
    assert not box.contains(pts, 0.1001).any()


def _in_convex_ccw(corners: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Reference: a point is inside a ccw convex polygon iff it is left of every edge."""
    ok = np.ones(len(pts), dtype=bool)
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        cross = (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0])
        ok &= cross >= 0.0
    return ok


@settings(max_examples=60, deadline=None)
@given(
    yaw=st.floats(-4.0, 4.0),
    sx=st.floats(0.1, 1.0),
    sy=st.floats(0.1, 1.0),
    margin=st.floats(0.0, 0.04),
    seed=st.integers(0, 2**32 - 1),
)
def test_contains_agrees_with_an_independent_polygon_test(
    yaw: float, sx: float, sy: float, margin: float, seed: int
) -> None:
    box = Box("b", "stone", (0.3, -0.7), (sx, sy), yaw, 0.0, 0.2)
    reach = 0.6 * math.hypot(sx, sy)
    pts = np.random.default_rng(seed).uniform(-reach, reach, size=(2000, 2)) + np.array([0.3, -0.7])
    ref = _in_convex_ccw(box.corners_xy(margin), pts)
    got = box.contains(pts, margin)
    # Ignore points within 1e-9 of an edge, where rounding may go either way.
    local = box.to_local(pts)
    near = (np.abs(np.abs(local[:, 0]) - (0.5 * sx - margin)) < 1e-9) | (
        np.abs(np.abs(local[:, 1]) - (0.5 * sy - margin)) < 1e-9
    )
    assert np.array_equal(got[~near], ref[~near])
    assert ref.any() and not ref.all()


def test_quarter_turn_swaps_the_sides() -> None:
    a = Box("a", "stone", (0.0, 0.0), (0.15, 0.4), 0.5 * math.pi, 0.0, 0.2)
    b = Box("b", "stone", (0.0, 0.0), (0.4, 0.15), 0.0, 0.0, 0.2)
    pts = np.random.default_rng(0).uniform(-0.3, 0.3, size=(2000, 2))
    assert np.array_equal(a.contains(pts, 0.02), b.contains(pts, 0.02))
    assert a.extent_x() == pytest.approx((-0.2, 0.2)) and a.extent_y() == pytest.approx(
        (-0.075, 0.075)
    )


def test_corners_are_ccw_and_at_the_face_corners() -> None:
    box = _box(yaw=0.0)
    corners = box.corners_xy()
    expected = np.array([[1.2, 2.1], [0.8, 2.1], [0.8, 1.9], [1.2, 1.9]])
    assert np.allclose(corners, expected)
    assert np.allclose(
        box.corners_xy(0.05), [[1.15, 2.05], [0.85, 2.05], [0.85, 1.95], [1.15, 1.95]]
    )


def test_shapes() -> None:
    box = _box()
    assert box.contains(np.array([1.0, 2.0])).shape == ()
    assert bool(box.contains(np.array([1.0, 2.0])))
    assert box.contains(np.zeros((3, 5, 2))).shape == (3, 5)
    with pytest.raises(ConfigError, match="xy_world"):
        box.contains(np.zeros((4, 3)))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"name": ""},
        {"kind": "lava"},
        {"size_xy": (0.0, 0.4)},
        {"height_m": -0.1},
        {"center_xy": (math.nan, 0.0)},
    ],
)
def test_bad_box_raises(kwargs: dict[str, object]) -> None:
    base: dict[str, object] = {
        "name": "b",
        "kind": "stone",
        "center_xy": (0.0, 0.0),
        "size_xy": (0.15, 0.4),
        "yaw_rad": 0.0,
        "top_z": 0.0,
        "height_m": 0.2,
    }
    base.update(kwargs)
    with pytest.raises(ConfigError):
        Box(**base)  # type: ignore[arg-type]
