"""GridGeometry indexing and the circular buffer against a naive re-gridding."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stepstone.errors import ConfigError, SensorError
from stepstone.perception import GridGeometry, RollingGrid


def test_cell_index_and_centers_agree() -> None:
    g = GridGeometry((-1.0, 0.5), 0.02, (30, 20))
    centers = g.centers_xy()
    ix, iy, inside = g.cell_index(centers)
    assert inside.all()
    np.testing.assert_array_equal(ix, np.arange(30)[:, None] * np.ones((1, 20), int))
    np.testing.assert_array_equal(iy, np.ones((30, 1), int) * np.arange(20)[None, :])
    assert g.extent == pytest.approx((-1.0, -0.4, 0.5, 0.9))
    _, _, out = g.cell_index(np.array([[-1.0001, 0.6], [-0.5, 0.9], [-0.41, 0.89]]))
    np.testing.assert_array_equal(out, [False, False, True])


def test_around_is_on_the_world_lattice() -> None:
    g = GridGeometry.around((0.333, -0.127), (2.4, 2.4), 0.0125)
    assert g.shape == (192, 192)
    for o in g.origin_xy:
        assert o / 0.0125 == pytest.approx(round(o / 0.0125))
    assert abs(g.extent[0] + g.extent[1] - 2 * 0.333) <= 0.0125


@pytest.mark.parametrize(
    "kwargs",
    [
        {"origin_xy": (0.0, np.nan), "resolution_m": 0.1, "shape": (2, 2)},
        {"origin_xy": (0.0, 0.0), "resolution_m": 0.0, "shape": (2, 2)},
        {"origin_xy": (0.0, 0.0), "resolution_m": 0.1, "shape": (0, 2)},
        {"origin_xy": (0.0, 0.0), "resolution_m": 0.1, "shape": (2.5, 2)},
    ],
)
def test_bad_geometry_raises(kwargs: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        GridGeometry(**kwargs)  # type: ignore[arg-type]


def test_nan_query_raises() -> None:
    g = GridGeometry((0.0, 0.0), 0.1, (3, 3))
    with pytest.raises(SensorError):
        g.cell_index(np.array([[0.1, np.nan]]))
    with pytest.raises(SensorError):
        g.cell_index(np.zeros((4, 3)))


def _naive_shift(
    dense: np.ndarray, old: tuple[int, int], new: tuple[int, int], fill: float
) -> np.ndarray:
    """Re-grid by world cell index: copy what the two windows share, fill the rest."""
    nx, ny = dense.shape
    out = np.full_like(dense, fill)
    for i in range(nx):
        for j in range(ny):
            a, b = new[0] + i, new[1] + j  # world cell of the new window's [i, j]
            oi, oj = a - old[0], b - old[1]
            if 0 <= oi < nx and 0 <= oj < ny:
                out[i, j] = dense[oi, oj]
    return out


@settings(max_examples=60, deadline=None)
@given(
    nx=st.integers(1, 9),
    ny=st.integers(1, 9),
    start=st.tuples(st.integers(-50, 50), st.integers(-50, 50)),
    moves=st.lists(st.tuples(st.integers(-12, 12), st.integers(-12, 12)), max_size=4),
    seed=st.integers(0, 2**16),
)
def test_circular_shift_equals_naive_regridding(
    nx: int, ny: int, start: tuple[int, int], moves: list[tuple[int, int]], seed: int
) -> None:
    rng = np.random.default_rng(seed)
    grid = RollingGrid(0.05, (nx, ny), {"h": (np.float64, np.nan)})
    grid.move_to(start)
    # Fill every cell through world coordinates (cell centres).
    centers = grid.geometry.centers_xy().reshape(-1, 2)
    flat, inside = grid.storage_index(centers)
    assert inside.all()
    values = rng.normal(size=flat.size)
    grid.layers["h"].reshape(-1)[flat] = values
    reference = values.reshape(nx, ny)
    np.testing.assert_array_equal(grid.dense("h"), reference)
    pos = start
    for dx, dy in moves:
        new = (pos[0] + dx, pos[1] + dy)
        cleared = grid.move_to(new)
        reference = _naive_shift(reference, pos, new, np.nan)
        np.testing.assert_array_equal(grid.dense("h"), reference)
        overlap = max(0, nx - abs(dx)) * max(0, ny - abs(dy))
        assert cleared == nx * ny - overlap  # exactly the cells that entered the window
        pos = new
    assert grid.geometry.origin_xy == pytest.approx((pos[0] * 0.05, pos[1] * 0.05))


def test_shift_clears_only_the_wrapped_cells() -> None:
    grid = RollingGrid(0.1, (10, 8), {"h": (np.float64, -1.0)})
    grid.layers["h"][:] = 7.0
    assert grid.move_to((3, -2)) == 3 * 8 + 2 * 10 - 3 * 2
    dense = grid.dense("h")
    assert (dense == 7.0).sum() == 7 * 6
    assert (dense[:7, 2:] == 7.0).all()  # the cells both windows share kept their data


def test_locate_agrees_with_storage_index_and_finds_the_quadrant() -> None:
    rng = np.random.default_rng(5)
    h = 0.0125
    grid = RollingGrid(h, (40, 30), {"h": (np.float64, 0.0)})
    grid.move_to((-17, 5))
    x0, x1, y0, y1 = grid.geometry.extent
    xy = rng.uniform([x0 - 0.1, y0 - 0.1], [x1 + 0.1, y1 + 0.1], size=(5000, 2))
    inside, flat, quadrant = grid.locate(xy)
    flat_ref, inside_ref = grid.storage_index(xy)
    np.testing.assert_array_equal(inside, np.flatnonzero(inside_ref))
    np.testing.assert_array_equal(flat, flat_ref[inside_ref])
    frac = xy[inside] / h - np.floor(xy[inside] / h)
    np.testing.assert_array_equal(quadrant, (frac[:, 0] >= 0.5) + 2 * (frac[:, 1] >= 0.5))
