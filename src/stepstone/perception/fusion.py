"""Per-cell 1-D Kalman fusion of point heights with Mahalanobis gating (vectorised).

The state of a cell is a height ``h`` (m) and its variance ``σ²_p`` (m²); a cell without
data has ``h = NaN``, ``σ²_p = inf``. A point of height ``z`` and variance ``σ²`` updates
it as in Fankhauser et al. 2014/2018:

    h⁺ = (σ²_p z + σ² h) / (σ²_p + σ²),     σ⁺² = σ²_p σ² / (σ²_p + σ²).

Several points per cell per frame: the updates are fused at once in information form,
``1/σ⁺² = 1/σ²_p + Σ 1/σ²_i``, ``h⁺/σ⁺² = h/σ²_p + Σ z_i/σ²_i`` (``np.bincount``), which is
*exactly* the sequential Kalman update over the accepted points, in any order.

Gating (batch, against the cell's state at the start of the frame): a point is rejected
when ``(z - h)² / (σ² + σ²_p) > gate``. Cells without data are seeded by the *median*
point of the frame (robust to outliers; on a cell that straddles an edge it picks the
level most of the cell's points lie on), and the frame's points are gated against that
seed the same way. Re-initialisation: an established cell for which most of a frame's
points are rejected increments a counter (reset by any frame where most are accepted);
after ``reinit_after_frames`` such frames in a row the cell is forgotten and re-seeded
from the current frame, so a changed or badly initialised cell recovers while isolated
outliers are simply dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class FusionStats:
    """What one frame did: points given, points inside the map, accepted and rejected
    (gated out) points, cells that received their first data, cells re-initialised."""

    n_points: int
    n_in_map: int
    n_accepted: int
    n_rejected: int
    n_new_cells: int
    n_reinitialised_cells: int


def median_seed(cell: IntArray, z: FloatArray) -> tuple[IntArray, IntArray]:
    """For points ``(cell, z)`` (M,), return (index of each point's group's lower-median
    point, group id per point); groups are the points sharing a cell."""
    z_span = float(z.max() - z.min()) + 1.0
    key = cell.astype(np.float64) + 0.5 * (z - z.min()) / z_span
    order = np.argsort(key, kind="stable")
    c_sorted = cell[order]
    new_group = np.empty(c_sorted.size, dtype=np.bool_)
    new_group[0] = True
    np.not_equal(c_sorted[1:], c_sorted[:-1], out=new_group[1:])
    starts = np.flatnonzero(new_group)
    counts = np.diff(np.append(starts, c_sorted.size))
    median_sorted = starts + (counts - 1) // 2
    group_sorted = np.repeat(np.arange(starts.size), counts)
    group = np.empty_like(group_sorted)
    group[order] = group_sorted
    return order[median_sorted], group


def fuse_points(
    height: FloatArray,
    variance: FloatArray,
    streak: NDArray[np.int32],
    cell: IntArray,
    z: FloatArray,
    var: FloatArray,
    gate: float,
    reinit_after_frames: int,
    min_variance_m2: float,
) -> tuple[int, int, int, int]:
    """Fuse points into flat cell layers in place (see the module docstring).

    ``height``, ``variance``, ``streak`` are flat (n_cells,) storage layers; ``cell`` (M,)
    the flat cell of each point, ``z`` (M,) its height, m, ``var`` (M,) its variance, m².
    Returns (n_accepted, n_rejected, n_new_cells, n_reinitialised_cells).
    """
    n_cells = height.size
    if cell.size == 0:
        return 0, 0, 0, 0
    prior_var = variance[cell]
    known = np.isfinite(prior_var)
    innovation = np.where(known, z - np.where(known, height[cell], 0.0), 0.0)
    accepted = known & (innovation**2 <= gate * (var + np.where(known, prior_var, 0.0)))
    rejected_known = known & ~accepted
    n_acc = np.bincount(cell[accepted], minlength=n_cells)
    n_rej = np.bincount(cell[rejected_known], minlength=n_cells)
    touched = (n_acc + n_rej) > 0
    streak[touched] = np.where(n_rej[touched] > n_acc[touched], streak[touched] + 1, 0)
    reinit = touched & (streak >= reinit_after_frames)
    n_reinit = int(np.count_nonzero(reinit))
    if n_reinit:
        height[reinit] = np.nan
        variance[reinit] = np.inf
        streak[reinit] = 0
    seeded = ~known | reinit[cell]
    accepted &= ~seeded
    n_new = 0
    if seeded.any():
        idx = np.flatnonzero(seeded)
        median, group = median_seed(cell[idx], z[idx])
        n_new = int(median.size) - n_reinit
        z_med = z[idx][median][group]
        v_med = var[idx][median][group]
        ok = (z[idx] - z_med) ** 2 <= gate * (var[idx] + v_med)
        accepted[idx[ok]] = True
    c_acc = cell[accepted]
    info_pts = 1.0 / var[accepted]
    s_info = np.bincount(c_acc, weights=info_pts, minlength=n_cells)
    s_hz = np.bincount(c_acc, weights=info_pts * z[accepted], minlength=n_cells)
    upd = np.flatnonzero(s_info > 0.0)
    v_old = variance[upd]
    info_old = np.where(np.isfinite(v_old), 1.0 / v_old, 0.0)
    hz_old = np.where(info_old > 0.0, height[upd] * info_old, 0.0)
    info_new = info_old + s_info[upd]
    height[upd] = (hz_old + s_hz[upd]) / info_new
    variance[upd] = np.maximum(1.0 / info_new, min_variance_m2)
    n_accepted = int(np.count_nonzero(accepted))
    return n_accepted, int(cell.size) - n_accepted, n_new, n_reinit
