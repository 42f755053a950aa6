"""Steppable segmentation of an elevation snapshot (the paper, Sec. III-D).

A cell is *surface* when all of:

* known, with variance ≤ ``max_variance_m2``;
* its height within ``[reference - max_step_down_m, reference + max_step_up_m]`` of the
  caller's reference height (e.g. the ground under the robot), which removes the pits;
* not the foot of a step: no known 8-neighbour is higher by more than
  ``step_tolerance_m`` (the edge then lies between them and the higher cell keeps it);
* a weighted least-squares plane fit ``z = a x + b y + c`` over the
  ``(2r+1)²`` window of surface candidates around it (normalised convolution: cells that
  failed the tests above do not take part, so a stone top next to a pit is fitted on the
  stone alone) has at least ``min_support`` of the window, a normal within
  ``max_tilt_deg`` of vertical, and an RMS residual ≤ ``max_roughness_m``.

Steppable = surface shrunk by the edge margin: a binary erosion with a disc, computed as
an exact Euclidean distance transform — a cell is kept when the nearest non-surface cell
(unknown cells and cells off the grid count) is at least ``margin_m + h/2`` away, centre
to centre, i.e. when the edge, taken half a cell beyond the last surface cell, is at
least ``margin_m`` away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from stepstone.errors import ConfigError, check_range
from stepstone.perception.elevation_map import ElevationSnapshot
from stepstone.perception.grid import GridGeometry

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class SegmentationConfig:
    """Thresholds of :func:`segment_steppable` (m, m², degrees as named).

    Attributes:
        margin_m: edge margin (the paper: 5 cm). Allowed [0, 0.5].
        max_variance_m2: largest height variance of a usable cell. Allowed (0, 1].
        max_step_down_m, max_step_up_m: height band around the reference; ``None``
            disables that side (e.g. on a long slope). Allowed [0, 5].
        step_tolerance_m: larger height differences to a neighbour are steps.
            Allowed [0.001, 1].
        window_radius_cells: half-width r of the plane-fit window. Allowed [1, 10].
        min_support: fraction of the window that must be surface candidates.
            Allowed [0, 1].
        max_tilt_deg: largest angle of the fitted normal from vertical. Allowed [0, 90].
        max_roughness_m: largest RMS residual of the plane fit. Allowed [0, 1].
        max_center_dist_cells: a candidate on the boundary of the candidate region must
            have been measured within this many cells of its centre (the snapshot's
            ``center_dist``); ``None`` disables the test. Allowed [0, 1].
    """

    margin_m: float = 0.05
    max_variance_m2: float = 0.02**2
    max_step_down_m: float | None = 0.1
    max_step_up_m: float | None = 0.1
    step_tolerance_m: float = 0.03
    window_radius_cells: int = 2
    min_support: float = 0.3
    max_tilt_deg: float = 20.0
    max_roughness_m: float = 0.01
    max_center_dist_cells: float | None = 0.25

    def __post_init__(self) -> None:
        check_range("margin_m", self.margin_m, 0.0, 0.5)
        check_range("max_variance_m2", self.max_variance_m2, 1e-12, 1.0)
        for name in ("max_step_down_m", "max_step_up_m"):
            value = getattr(self, name)
            if value is not None:
                check_range(name, value, 0.0, 5.0)
        check_range("step_tolerance_m", self.step_tolerance_m, 0.001, 1.0)
        r = self.window_radius_cells
        if isinstance(r, bool) or not isinstance(r, int):
            raise ConfigError(f"window_radius_cells={r!r} must be an int in [1, 10]")
        check_range("window_radius_cells", r, 1, 10)
        check_range("min_support", self.min_support, 0.0, 1.0)
        check_range("max_tilt_deg", self.max_tilt_deg, 0.0, 90.0)
        check_range("max_roughness_m", self.max_roughness_m, 0.0, 1.0)
        if self.max_center_dist_cells is not None:
            check_range("max_center_dist_cells", self.max_center_dist_cells, 0.0, 1.0)


@dataclass(frozen=True)
class Segmentation:
    """Result of :func:`segment_steppable`, arrays (n_x, n_y) indexed as ``geometry``:
    ``surface`` (before the margin), ``steppable`` (after), the fitted normal's
    ``tilt_rad`` and RMS ``roughness_m`` (NaN where no fit), the input ``height`` (m)."""

    geometry: GridGeometry
    surface: BoolArray
    steppable: BoolArray
    tilt_rad: FloatArray
    roughness_m: FloatArray
    height: FloatArray
    margin_m: float


def erode_by_margin(surface: BoolArray, resolution_m: float, margin_m: float) -> BoolArray:
    """Cells of ``surface`` whose nearest non-surface cell centre (or the grid's border) is
    at least ``margin_m + resolution_m / 2`` away (an erosion with a disc)."""
    padded = np.pad(surface, 1, constant_values=False)
    dist = ndimage.distance_transform_edt(padded, sampling=resolution_m)[1:-1, 1:-1]
    keep: BoolArray = surface & (dist >= margin_m + 0.5 * resolution_m - 1e-9 * resolution_m)
    return keep


def _plane_fit(
    height: FloatArray, weight: FloatArray, r: int, h: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Weighted plane fit over (2r+1)² windows: (support fraction, tilt rad, RMS m)."""
    offsets = np.arange(-r, r + 1, dtype=np.float64) * h
    ones = np.ones(2 * r + 1)

    def box(f: FloatArray, kx: FloatArray, ky: FloatArray) -> FloatArray:
        # Correlation: sum over the window of f(c + d) kx(dx) ky(dy).
        out = ndimage.correlate1d(f, kx, axis=0, mode="constant")
        return np.asarray(ndimage.correlate1d(out, ky, axis=1, mode="constant"))

    rel = np.where(weight > 0.0, height, 0.0)
    s = {
        "w": box(weight, ones, ones),
        "x": box(weight, offsets, ones),
        "y": box(weight, ones, offsets),
        "xx": box(weight, offsets**2, ones),
        "yy": box(weight, ones, offsets**2),
        "xy": box(weight, offsets, offsets),
        "z": box(weight * rel, ones, ones),
        "xz": box(weight * rel, offsets, ones),
        "yz": box(weight * rel, ones, offsets),
        "zz": box(weight * rel**2, ones, ones),
    }
    n = float((2 * r + 1) ** 2)
    a11, a12, a13 = s["xx"], s["xy"], s["x"]
    a22, a23, a33 = s["yy"], s["y"], s["w"]
    b1, b2, b3 = s["xz"], s["yz"], s["z"]
    det = a11 * (a22 * a33 - a23**2) - a12 * (a12 * a33 - a23 * a13) + a13 * (a12 * a23 - a22 * a13)
    ok = (s["w"] >= 3.0) & (np.abs(det) > 1e-9 * np.abs(a11 * a22 * a33))
    det = np.where(ok, det, 1.0)
    # Cramer's rule for [a11 a12 a13; a12 a22 a23; a13 a23 a33] (ga, gb, c) = (b1, b2, b3).
    ga = (
        b1 * (a22 * a33 - a23**2) - a12 * (b2 * a33 - a23 * b3) + a13 * (b2 * a23 - a22 * b3)
    ) / det
    gb = (
        a11 * (b2 * a33 - b3 * a23) - b1 * (a12 * a33 - a23 * a13) + a13 * (a12 * b3 - b2 * a13)
    ) / det
    c = (
        a11 * (a22 * b3 - a23 * b2) - a12 * (a12 * b3 - b2 * a13) + b1 * (a12 * a23 - a22 * a13)
    ) / det
    sse = (
        s["zz"]
        + ga**2 * a11
        + gb**2 * a22
        + c**2 * a33
        + 2.0 * (ga * gb * a12 + ga * c * a13 + gb * c * a23)
        - 2.0 * (ga * b1 + gb * b2 + c * b3)
    )
    rms = np.where(ok, np.sqrt(np.maximum(sse, 0.0) / np.maximum(s["w"], 1.0)), np.nan)
    tilt = np.where(ok, np.arctan(np.hypot(ga, gb)), np.nan)
    return s["w"] / n, tilt, rms


def segment_steppable(
    snapshot: ElevationSnapshot,
    config: SegmentationConfig | None = None,
    reference_height_m: float = 0.0,
) -> Segmentation:
    """Segment ``snapshot`` into steppable cells (see the module docstring).

    ``reference_height_m`` (world z, m) centres the height band: pass the ground height
    under the robot (e.g. the mean stance-foot height); the stones' tops are at 0.
    """
    cfg = config or SegmentationConfig()
    ref = float(reference_height_m)
    if not math.isfinite(ref):
        raise ConfigError(f"reference_height_m={reference_height_m!r} must be finite")
    h = snapshot.geometry.resolution_m
    height = snapshot.height
    known = snapshot.known & np.isfinite(height)
    z = np.where(known, height, -np.inf)
    cand = known & (snapshot.variance <= cfg.max_variance_m2)
    if cfg.max_step_down_m is not None:
        cand &= z >= ref - cfg.max_step_down_m
    if cfg.max_step_up_m is not None:
        cand &= z <= ref + cfg.max_step_up_m
    neighbour_max = ndimage.maximum_filter(z, size=3, mode="constant", cval=-np.inf)
    cand &= neighbour_max <= z + cfg.step_tolerance_m
    if cfg.max_center_dist_cells is not None:
        # A candidate on the boundary of the candidates must have been measured near its
        # centre: else (e.g. the top of a stone seen only up to its far edge, the pit
        # beyond in shadow) the cell may hold a level its centre is not on.
        interior = ndimage.minimum_filter(cand, size=3, mode="constant", cval=False)
        near = snapshot.center_dist <= cfg.max_center_dist_cells * h
        cand &= interior | near
    weight = cand.astype(np.float64)
    # Fit heights relative to the reference to keep the moments well conditioned.
    rel = np.where(cand, height - ref, 0.0)
    support, tilt, rms = _plane_fit(rel, weight, cfg.window_radius_cells, h)
    surface = (
        cand
        & (support >= cfg.min_support)
        & (np.nan_to_num(tilt, nan=np.inf) <= math.radians(cfg.max_tilt_deg))
        & (np.nan_to_num(rms, nan=np.inf) <= cfg.max_roughness_m)
    )
    steppable = erode_by_margin(surface, h, cfg.margin_m)
    return Segmentation(snapshot.geometry, surface, steppable, tilt, rms, height, cfg.margin_m)
