"""End to end: ray-cast depth along a walk → elevation map → steppable mask vs truth.

The A1 glides 1.2 m along each course (true pose, a 212×120 depth image every 2 cm, see
:mod:`tests.perception.scenes`). Scores are over the cells the map knows up to 0.8 m
ahead of the base (the next two steps and everything behind; not the 5 cm the margin
takes off the window's own edge, beyond which the map knows nothing), against the union ground
truth of :mod:`tests.perception.metrics` (the terrain's top faces shrunk by 5 cm; it
differs from ``Terrain.is_steppable(xy, 0.05)`` only on the seam where two faces touch).
"Strict" counts every cell; "tolerant" ignores cells within one cell of the true
boundary, whose answer depends on where an edge falls inside a cell.
"""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.perception import segment_steppable
from tests.perception.metrics import mask_scores, union_steppable
from tests.perception.scenes import Walk, walk

KINDS = ("aligned", "staggered", "random")
AHEAD_M = 0.8


@pytest.fixture(scope="module", params=KINDS)
def course(request: pytest.FixtureRequest) -> Walk:
    return walk(request.param, seed=0, variants=("clean", "noisy", "outliers"))


def _region(w: Walk, variant: str) -> np.ndarray:
    snap = w.maps[variant].snapshot()
    x = snap.geometry.centers_xy()[..., 0]
    region: np.ndarray = snap.known & (x <= w.pose.p_world[0] + AHEAD_M)
    border = round(0.05 / snap.geometry.resolution_m) + 1  # the margin off the window's edge
    region[:border] = region[-border:] = False
    region[:, :border] = region[:, -border:] = False
    return region


def _scores(w: Walk, variant: str) -> tuple[float, float]:
    snap = w.maps[variant].snapshot()
    seg = segment_steppable(snap)
    return mask_scores(seg.steppable, w.terrain, snap.geometry, 0.05, _region(w, variant))


def _rmse_on_tops(w: Walk, variant: str) -> float:
    snap = w.maps[variant].snapshot()
    g = snap.geometry
    tops = union_steppable(w.terrain, g, (g.resolution_m,))[0] & _region(w, variant)
    err = snap.height[tops] - w.terrain.top_height(g.centers_xy()[tops])
    return float(np.sqrt(np.mean(err**2)))


def test_noise_free_mask_matches_the_ground_truth(course: Walk) -> None:
    strict, tolerant = _scores(course, "clean")
    assert strict >= 0.90
    assert tolerant >= 0.98
    assert _rmse_on_tops(course, "clean") < 1e-9


def test_noisy_mask_matches_the_ground_truth(course: Walk) -> None:
    strict, tolerant = _scores(course, "noisy")
    assert strict >= 0.88
    assert tolerant >= 0.95
    assert _rmse_on_tops(course, "noisy") < 0.001


def test_outliers_are_gated_out(course: Walk) -> None:
    rejected = {v: sum(s.n_rejected for s in course.stats[v]) for v in ("noisy", "outliers")}
    extra = rejected["outliers"] - rejected["noisy"]
    # Nearly all injected outliers are rejected; the rest fell within the gate of the
    # surface (about 2 %) or into cells seen for the first time.
    assert 0.95 * course.n_outliers <= extra <= 1.01 * course.n_outliers
    assert _rmse_on_tops(course, "outliers") <= 1.1 * _rmse_on_tops(course, "noisy")
    strict, tolerant = _scores(course, "outliers")
    assert strict >= 0.85
    assert tolerant >= 0.93
