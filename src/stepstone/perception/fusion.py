"""Per-cell 1-D Kalman fusion of point heights with Mahalanobis gating (vectorised).

A cell holds a height ``h`` (m), its variance ``σ²_p`` (m²; ``h = NaN``, ``σ²_p = inf``
without data), ``center_dist`` (m: how close to the cell centre the data it holds was
measured, see below) and a rejection ``streak``. A point of height ``z`` and variance
``σ²`` updates it as in Fankhauser et al. 2014/2018:

    h⁺ = (σ²_p z + σ² h) / (σ²_p + σ²),     σ⁺² = σ²_p σ² / (σ²_p + σ²).

*Several points per cell per frame* are fused at once in information form,
``1/σ⁺² = 1/σ²_p + Σ 1/σ²_i``, ``h⁺/σ⁺² = h/σ²_p + Σ z_i/σ²_i`` (``np.bincount``): exactly
the sequential Kalman update over the accepted points, in any order.

*Gating* (batch, against the cell's state at the start of the frame): a point is rejected
when ``(z - h)² / (σ² + σ²_p) > gate``.

*Seeding*: the frame's points are sorted by cell and by horizontal distance to the cell
centre; a cell's *seed* is the median height of its ``k`` points nearest the centre
(robust to isolated outliers; on a cell that straddles a stone edge it is the level at
the cell's centre, not the level most points lie on), and ``seed_dist`` the distance of
the second nearest point. A cell without data takes the seed as its gate reference.

*Re-initialisation*: an established cell is forgotten and re-seeded from the current
frame when (a) no point of a frame is accepted for ``reinit_after_frames`` frames in a
row (it keeps receiving consistent points that disagree), or (b) the frame's seed
disagrees with it (fails the gate) and was measured closer to the cell centre than any
data it holds (``seed_dist < center_dist``, from at least ``k`` points): a cell first seen from far, where a stone's
face dominated, takes the top's height once the top is seen near its centre.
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
    """What one frame did: points given, inside the map, accepted and rejected (gated
    out), cells that got their first data, cells re-initialised."""

    n_points: int
    n_in_map: int
    n_accepted: int
    n_rejected: int
    n_new_cells: int
    n_reinitialised_cells: int


@dataclass(frozen=True)
class CellLayers:
    """Flat (n_cells,) storage layers updated in place by :func:`fuse_points`."""

    height: FloatArray
    variance: FloatArray
    center_dist: FloatArray
    streak: NDArray[np.int32]


def group_sorted(cell: IntArray, dist: FloatArray, max_dist: float) -> tuple[IntArray, IntArray]:
    """Order sorting points by (cell, dist) and the start of each cell's run in it;
    ``0 <= dist <= max_dist``."""
    key = cell.astype(np.float64) + 0.5 * dist / max_dist
    order = np.argsort(key, kind="stable")
    c = cell[order]
    first = np.empty(c.size, dtype=np.bool_)
    first[0] = True
    np.not_equal(c[1:], c[:-1], out=first[1:])
    return order, np.flatnonzero(first)


def _seed(
    z: FloatArray, var: FloatArray, dist: FloatArray, starts: IntArray, counts: IntArray, k: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per group (sorted arrays): median height of the k nearest points, its variance, and
    the distance of the second nearest point (the nearest, for a single point)."""
    used = np.minimum(counts, k)
    slot = np.arange(k)[None, :]
    idx = starts[:, None] + np.minimum(slot, used[:, None] - 1)
    zk = np.where(slot < used[:, None], z[idx], np.inf)
    # Lower median of the `used` nearest points (the unused slots sort last as +inf).
    rank = np.argsort(zk, axis=1)[np.arange(starts.size), (used - 1) // 2]
    chosen = idx[np.arange(starts.size), rank]
    second = starts + np.minimum(1, counts - 1)
    return z[chosen], var[chosen], dist[second]


def fuse_points(
    layers: CellLayers,
    cell: IntArray,
    z: FloatArray,
    var: FloatArray,
    dist: FloatArray,
    cell_size_m: float,
    gate: float,
    reinit_after_frames: int,
    min_variance_m2: float,
    k_nearest: int = 3,
) -> tuple[int, int, int, int]:
    """Fuse points into ``layers`` in place (see the module docstring).

    ``cell`` (M,) flat cell of each point, ``z`` (M,) height m, ``var`` (M,) variance m²,
    ``dist`` (M,) horizontal distance to the cell centre m (≤ ``cell_size_m``).
    Returns (n_accepted, n_rejected, n_new_cells, n_reinitialised_cells).
    """
    if cell.size == 0:
        return 0, 0, 0, 0
    order, starts = group_sorted(cell, dist, cell_size_m)
    c, z, var, dist = cell[order], z[order], var[order], dist[order]
    counts = np.diff(np.append(starts, c.size))
    group = np.repeat(np.arange(starts.size), counts)
    gcell = c[starts]
    seed_z, seed_var, seed_dist = _seed(z, var, dist, starts, counts, k_nearest)

    h, v = layers.height[gcell], layers.variance[gcell]
    known = np.isfinite(v)
    h0, v0 = np.where(known, h, 0.0), np.where(known, v, 0.0)
    ok_state = known[group] & ((z - h0[group]) ** 2 <= gate * (var + v0[group]))
    n_ok = np.bincount(group, weights=ok_state, minlength=starts.size)
    streak = np.where(n_ok > 0, 0, layers.streak[gcell] + 1)
    seed_consistent = (seed_z - h0) ** 2 <= gate * (seed_var + v0)
    closer = ~seed_consistent & (counts >= k_nearest) & (seed_dist < layers.center_dist[gcell])
    reinit = known & ((streak >= reinit_after_frames) | closer)
    seeded = ~known | reinit
    ref_z = np.where(seeded, seed_z, h0)[group]
    ref_v = np.where(seeded, seed_var, v0)[group]
    accepted = (z - ref_z) ** 2 <= gate * (var + ref_v)

    info = np.where(accepted, 1.0 / var, 0.0)
    s_info = np.bincount(group, weights=info, minlength=starts.size)
    s_hz = np.bincount(group, weights=info * z, minlength=starts.size)
    info_old = np.where(known & ~reinit, 1.0 / np.where(known, v, 1.0), 0.0)
    info_new = info_old + s_info
    upd = info_new > 0.0
    new_h = (np.where(info_old > 0.0, h0 * info_old, 0.0) + s_hz) / np.where(upd, info_new, 1.0)
    layers.height[gcell] = np.where(upd, new_h, np.nan)
    layers.variance[gcell] = np.where(
        upd, np.maximum(1.0 / np.where(upd, info_new, 1.0), min_variance_m2), np.inf
    )
    cd = np.where(reinit, np.inf, layers.center_dist[gcell])
    cd = np.where(seeded | seed_consistent, np.minimum(cd, seed_dist), cd)
    layers.center_dist[gcell] = np.where(upd, cd, np.inf)
    layers.streak[gcell] = np.where(seeded, 0, streak).astype(np.int32)
    n_accepted = int(np.count_nonzero(accepted))
    n_reinit = int(np.count_nonzero(reinit))
    return n_accepted, int(c.size) - n_accepted, int(np.count_nonzero(~known)), n_reinit
