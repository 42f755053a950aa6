"""End to end: ray-cast depth along a walk → elevation map → steppable mask vs truth.

The A1 glides 1.2 m along each course (true pose: the pose oracle), ray-casting a depth
frame at the default camera resolution (424 × 240) every 2 cm (30 Hz at 0.6 m/s), see
:mod:`tests.perception.scenes`.

Ground truth (:func:`~tests.perception.metrics.terrain_steppable`): the terrain's top
faces (``Terrain.is_steppable(xy, 0)``) shrunk by the 5 cm margin, i.e. the cell centres
whose 5 cm disc lies on the faces. (``Terrain.is_steppable(xy, 0.05)`` shrinks every box
on its own and so also takes 5 cm off both sides of a seam where two faces touch, which
is no edge: the staggered lanes meet along y = 0.)

Seen region: the cells whose centre, at the stones' level, was inside some frame's image
(the camera's footprint along the walk, :func:`~tests.perception.metrics.camera_footprint`),
less the cells within the margin of the footprint's edge (the truth there depends on what
the camera never saw), up to 0.8 m ahead of the base (the next two steps and everything
behind; farther cells have been seen only from afar). Cells of the region the map does not
know count: unknown is never steppable. "Tolerant" scores also ignore the cells whose
centre is within one cell of the true boundary, whose answer depends on where an edge
falls inside a cell.

Measured (seed 0, strict IoU aligned / staggered / random): noise-free 1.000 / 0.992 /
1.000, default noise 0.964 / 0.972 / 0.963, with 5 % outliers 0.919 / 0.920 / 0.974. What
is left are rows of cells whose centre lies within a fraction of a millimetre of the true
margin boundary (a stone edge that falls next to a cell centre: resolved only to the
noise, or, noise-free, to where the rays happened to land).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from stepstone.perception import segment_steppable
from tests.perception.metrics import camera_footprint, iou, terrain_steppable
from tests.perception.scenes import Walk, walk

KINDS = ("aligned", "staggered", "random")
AHEAD_M = 0.8
MARGIN_M = 0.05


@pytest.fixture(scope="module", params=KINDS)
def course(request: pytest.FixtureRequest) -> Walk:
    return walk(
        request.param,
        seed=0,
        width=424,
        height=240,
        step_m=0.02,
        variants=("clean", "noisy", "outliers"),
    )


def seen_region(w: Walk) -> np.ndarray:
    """The seen region of the module docstring (the same for every variant)."""
    g = w.maps["clean"].geometry
    h = g.resolution_m
    footprint = camera_footprint(g, w.cam_poses, w.fovy_deg, *w.image_size)
    r = MARGIN_M / h + 0.5
    i = np.arange(-int(np.ceil(r)), int(np.ceil(r)) + 1)
    disc = i[:, None] ** 2 + i[None, :] ** 2 <= r * r
    inner = ndimage.binary_erosion(footprint, structure=disc, border_value=0)
    region: np.ndarray = inner & (g.centers_xy()[..., 0] <= w.pose.p_world[0] + AHEAD_M)
    return region


def _scores(w: Walk, variant: str) -> tuple[float, float]:
    """(strict, tolerant) IoU of the steppable mask against the ground truth."""
    snap = w.maps[variant].snapshot()
    g = snap.geometry
    seg = segment_steppable(snap)
    region = seen_region(w)
    h = g.resolution_m
    truth = terrain_steppable(w.terrain, g, MARGIN_M)
    band = terrain_steppable(w.terrain, g, MARGIN_M - h) & ~terrain_steppable(
        w.terrain, g, MARGIN_M + h
    )
    return iou(seg.steppable, truth, region), iou(seg.steppable, truth, region & ~band)


def _rmse_on_tops(w: Walk, variant: str) -> float:
    snap = w.maps[variant].snapshot()
    g = snap.geometry
    tops = terrain_steppable(w.terrain, g, g.resolution_m) & seen_region(w) & snap.known
    err = snap.height[tops] - w.terrain.top_height(g.centers_xy()[tops])
    return float(np.sqrt(np.mean(err**2)))


def test_the_seen_region_covers_the_stones_ahead(course: Walk) -> None:
    g = course.maps["clean"].geometry
    region = seen_region(course)
    truth = terrain_steppable(course.terrain, g, MARGIN_M)
    x = g.centers_xy()[..., 0]
    ahead = (x > course.pose.p_world[0] + 0.35) & (x <= course.pose.p_world[0] + AHEAD_M)
    # Every steppable cell 0.35-0.8 m ahead (beyond the camera's near edge) is seen.
    assert (truth & ahead).any()
    assert region[truth & ahead].all()
    assert np.count_nonzero(truth & region) >= 500


def test_noise_free_mask_matches_the_ground_truth(course: Walk) -> None:
    strict, tolerant = _scores(course, "clean")
    assert strict >= 0.95
    assert tolerant >= 0.99
    assert _rmse_on_tops(course, "clean") < 1e-9


def test_noisy_mask_matches_the_ground_truth(course: Walk) -> None:
    strict, tolerant = _scores(course, "noisy")
    assert strict >= 0.90
    assert tolerant >= 0.97
    assert _rmse_on_tops(course, "noisy") < 0.001


def test_outliers_are_gated_out(course: Walk) -> None:
    rejected = {v: sum(s.n_rejected for s in course.stats[v]) for v in ("noisy", "outliers")}
    extra = rejected["outliers"] - rejected["noisy"]
    # Nearly all injected outliers are rejected; the rest fell within the gate of the
    # surface (about 2 %) or into cells seen for the first time.
    assert 0.95 * course.n_outliers <= extra <= 1.01 * course.n_outliers
    assert _rmse_on_tops(course, "outliers") <= 1.1 * _rmse_on_tops(course, "noisy")
    strict, tolerant = _scores(course, "outliers")
    assert strict >= 0.88
    assert tolerant >= 0.95
