"""Segmentation against closed forms, brute force and the terrain's ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.perception import (
    ElevationSnapshot,
    GridGeometry,
    SegmentationConfig,
    erode_by_margin,
    oracle_foothold_map,
    oracle_snapshot,
    segment_steppable,
)
from stepstone.perception.planefit import plane_fit
from stepstone.terrain import TerrainConfig, make_terrain
from tests.perception.metrics import iou, terrain_steppable

H = 0.0125


def _snapshot(height: np.ndarray, known: np.ndarray | None = None) -> ElevationSnapshot:
    known = np.isfinite(height) if known is None else known
    g = GridGeometry((0.0, 0.0), H, height.shape)
    var = np.where(known, 1e-6, np.inf)
    z = np.where(known, height, np.nan)
    return ElevationSnapshot(
        g, z, var, known, known, np.zeros(height.shape), np.zeros(height.shape, np.int32)
    )


@pytest.mark.parametrize("kind", ["aligned", "staggered", "random"])
def test_true_heights_segment_like_the_ground_truth(kind: str) -> None:
    terrain = make_terrain(TerrainConfig(kind=kind, seed=1))
    g = GridGeometry.around((1.2, 0.0), (2.4, 1.2), H)
    seg = segment_steppable(oracle_snapshot(terrain, g))
    gt = terrain_steppable(terrain, g, 0.05)
    region = np.zeros(g.shape, dtype=bool)
    region[6:-6, 6:-6] = True  # the window's border is unknown beyond: 5 cm lost there
    assert iou(seg.steppable, gt, region) >= 0.98
    assert not (seg.steppable & ~seg.surface).any()
    # The oracle map is the per-box ground truth itself.
    orc = oracle_foothold_map(terrain, g, 0.05)
    np.testing.assert_array_equal(orc.steppable, terrain.is_steppable(g.centers_xy(), 0.05))
    np.testing.assert_array_equal(orc.height, terrain.top_height(g.centers_xy()))


@pytest.mark.parametrize("kind", ["staggered", "random"])
def test_ground_truth_is_the_faces_shrunk_by_a_disc(kind: str) -> None:
    """terrain_steppable against brute force: 720 points on the 5 cm circle around each
    sampled cell centre (and the centre) all on a face, by ``Terrain.is_steppable``."""
    terrain = make_terrain(TerrainConfig(kind=kind, seed=1))
    g = GridGeometry.around((1.0, 0.0), (1.2, 0.9), H)
    truth = terrain_steppable(terrain, g, 0.05)
    centers = g.centers_xy()
    rng = np.random.default_rng(0)
    near = terrain_steppable(terrain, g, 0.045) & ~terrain_steppable(terrain, g, 0.055)
    picks = np.concatenate([np.argwhere(near), rng.integers(0, g.shape, size=(300, 2))])
    angles = np.linspace(0.0, 2.0 * math.pi, 720, endpoint=False)
    ring = 0.05 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    n_checked = 0
    for i, j in picks:
        c = centers[i, j]
        # Skip the ties: a face edge within 0.1 mm of the circle.
        outer, inner = (terrain.is_steppable(c + s * ring).all() for s in (1.002, 0.998))
        if outer != inner:
            continue
        on_face = terrain.is_steppable(c[None], 0.0)[0]
        expected = bool(on_face and terrain.is_steppable(c + ring).all())
        assert truth[i, j] == expected, (c, truth[i, j])
        n_checked += 1
    assert n_checked > 400
    assert near.any() and truth.any()
    # Where faces do not touch it is the per-box ground truth (random: L/R pairs are apart).
    if kind == "random":
        box = terrain.is_steppable(centers, 0.05)
        assert np.count_nonzero(truth != box) < 0.01 * np.count_nonzero(box)


def test_plane_fit_matches_least_squares() -> None:
    rng = np.random.default_rng(0)
    n, r = 12, 2
    height = rng.normal(size=(n, n)) * 0.01 + 0.2 * np.arange(n)[:, None] * H
    weight = (rng.random((n, n)) > 0.3).astype(float)
    support, slope, rms = plane_fit(height, weight, r, H)
    for i, j in [(0, 0), (5, 6), (11, 3), (7, 11)]:
        rows = []
        for di in range(-r, r + 1):
            for dj in range(-r, r + 1):
                a, b = i + di, j + dj
                if 0 <= a < n and 0 <= b < n and weight[a, b] > 0:
                    rows.append((di * H, dj * H, 1.0, height[a, b]))
        m = np.array(rows)
        coef, *_ = np.linalg.lstsq(m[:, :3], m[:, 3], rcond=None)
        resid = m[:, 3] - m[:, :3] @ coef
        assert support[i, j] == pytest.approx(len(rows) / (2 * r + 1) ** 2)
        assert slope[i, j] == pytest.approx(math.hypot(coef[0], coef[1]), rel=1e-6)
        assert rms[i, j] == pytest.approx(math.sqrt(np.mean(resid**2)), rel=1e-5, abs=1e-12)


@pytest.mark.parametrize("margin", [0.0, 0.03, 0.05, 0.0625])
def test_erosion_matches_brute_force(margin: float) -> None:
    rng = np.random.default_rng(int(margin * 1e4))
    mask = rng.random((30, 25)) > 0.08
    out = erode_by_margin(mask, H, margin)
    limit = margin + H / 2
    for i in range(30):
        for j in range(25):
            ok = bool(mask[i, j])
            for a in range(-8, 9):
                for b in range(-8, 9):
                    if math.hypot(a, b) * H < limit - 1e-12 and (a, b) != (0, 0):
                        inside = 0 <= i + a < 30 and 0 <= j + b < 25
                        ok &= inside and bool(mask[i + a, j + b])
            assert out[i, j] == ok


def test_slope_and_roughness_limits() -> None:
    x = np.arange(40)[:, None] * H * np.ones((1, 40))
    tilted = _snapshot(x * math.tan(math.radians(15.0)) - 0.1)
    cfg = SegmentationConfig(max_step_down_m=None, max_step_up_m=None)
    assert segment_steppable(tilted, cfg).surface[2:-2, 2:-2].all()
    steep = SegmentationConfig(max_step_down_m=None, max_step_up_m=None, max_tilt_deg=10.0)
    assert not segment_steppable(tilted, steep).surface.any()
    seg = segment_steppable(tilted, cfg)
    assert np.nanmedian(seg.tilt_rad) == pytest.approx(math.radians(15.0), abs=1e-6)
    rough = _snapshot(np.random.default_rng(1).normal(size=(40, 40)) * 0.03)
    assert segment_steppable(rough).surface.mean() < 0.1


def test_steps_pits_and_holes() -> None:
    z = np.zeros((40, 40))
    z[20:, :] = -0.05  # a 5 cm step down at x = 0.25 m
    z[5:8, 30:33] = np.nan  # a 9-cell hole: too big to fill
    z[12, 12] = np.nan  # a 1-cell hole: filled
    seg = segment_steppable(_snapshot(z))
    assert seg.surface[19, 5] and not seg.surface[20, 5]  # the foot of the step is an edge
    assert seg.surface[21, 5]
    assert seg.surface[12, 12] and seg.height[12, 12] == pytest.approx(0.0)
    assert not seg.surface[6, 31]
    assert not seg.steppable[12 + 4, 5] and seg.steppable[12, 12]  # 4 cells = 5 cm to the step
    pit = segment_steppable(_snapshot(np.full((20, 20), -0.2)))
    assert not pit.surface.any()  # outside the height band around the reference (0 m)
    assert segment_steppable(
        _snapshot(np.full((20, 20), -0.2)), reference_height_m=-0.2
    ).surface.all()


@pytest.mark.parametrize(
    ("bits", "kept_below", "kept_above"),
    [
        (3, 15, 24),  # drop in the y- half: the +y side's edge is at most at the centre
        (12, 16, 25),  # drop in the y+ half
        (15, 16, 24),  # both halves: from the centre
        (0, 16, 24),  # not known: from the centre
    ],
)
def test_the_margin_is_measured_from_the_drop_inside_a_slot_cell(
    bits: int, kept_below: int, kept_above: int
) -> None:
    """A slot narrower than a cell along row y = 20 of a flat 40 x 40 map; with the 4-cell
    (5 cm) margin, rows within 4 cells of the drop's part of the slot cells are removed."""
    n = 40
    z = np.zeros((n, n))
    known = np.ones((n, n), dtype=bool)
    drop = np.zeros((n, n))
    n_below = np.zeros((n, n), np.int32)
    below_q = np.zeros((n, n), np.uint8)
    drop[:, 20], n_below[:, 20], below_q[:, 20] = 0.5, 10, bits
    g = GridGeometry((0.0, 0.0), H, (n, n))
    var = np.full((n, n), 1e-6)
    snap = ElevationSnapshot(g, z, var, known, known, drop, n_below, below_q)
    step = segment_steppable(snap).steppable[20]  # a column across the slot
    rows = np.flatnonzero(step)
    assert not step[kept_below + 1 : kept_above].any()
    assert step[kept_below] and step[kept_above]
    assert rows.min() >= 4 and rows.max() <= n - 5  # the window's own edge


@pytest.mark.parametrize(
    "kwargs",
    [
        {"margin_m": -0.01},
        {"max_tilt_deg": 95.0},
        {"window_radius_cells": 0},
        {"window_radius_cells": 1.5},
        {"max_hole_cells": -1},
        {"max_drop_fraction": 2.0},
        {"step_tolerance_m": 0.0},
    ],
)
def test_bad_config_raises(kwargs: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        SegmentationConfig(**kwargs)  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        segment_steppable(_snapshot(np.zeros((5, 5))), reference_height_m=float("nan"))
