"""One foot's footholds over the look-ahead: a dynamic programme along its line.

The search behind :class:`~stepstone.planning.footsteps.FootstepPlanner` (read its
module docstring first). One foot lifts off at x0 and takes J swings with nominal step
lengths n_0 … n_{J−1} (world x, m). Candidates lie on a lattice in *cumulative deviation
from the nominal*: after swing j the foot is at

    x_j(i) = x0 + (n_0 + … + n_j) + i·h,      i integer, h = ``resolution_m``,

so the nominal sequence itself is a candidate (i = 0 throughout) and a swing from index i'
to i has step length s_j = n_j + (i − i')·h. A swing is allowed when s_min ≤ s_j ≤ s_max
(the step range; a step range end that is not on the lattice is rounded inwards, so by
less than h) and the foot is not more than ``max_lag_m`` behind its nominal progression
(i·h ≥ −max_lag_m). At each x_j(i) the lateral offsets o (from the foot's line y_line,
|o| ≤ the lateral limit, in preference order: smallest |o| first, inward first on a tie)
are looked up in the steppable mask; the first steppable one is the candidate's foothold
and costs w_lat·o²; a candidate with none is forbidden. The transition costs w_s·(s_j − n_j)²
= w_s·((i − i')·h)². The objective is

    Σ_j  w_s (s_j − n_j)² + w_lat o_j²

minimised exactly over the lattice by the forward recursion
C_j(i) = node_j(i) + min_{i'} [C_{j−1}(i') + w_s ((i − i')h)²], C_{−1} = 0 at i = 0, and a
backtrack from the best final state. Transitions do not depend on o, so the best offset
per candidate is chosen locally, and the recursion is over x alone.

When no candidate survives at some swing d the foot is *blocked* there: the best
sequence of the swings before d is returned (``planned`` False from d on, the foot held
on its last foothold with step length 0), with the reason: ``"unknown"`` when the window
of x the foot could reach at swing d (within the step range and the lag bound) holds
unknown cells (height NaN, or off the map's grid) in the lateral band, ``"gap"`` when
all of it is known and not steppable, ``"range"`` when even the largest steps fall more
than ``max_lag_m`` behind the nominal (the nominal outruns the step range).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from stepstone.perception.footholds import FootholdMap

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
_EPS = 1e-9
BLOCK_CODES: tuple[str, ...] = ("", "gap", "unknown", "range")
"""Values of :attr:`FootSearch.blocked`: "" (not blocked) and the three reasons above."""


@dataclass(frozen=True)
class SearchSpec:
    """The search's parameters (from a planner config): step range (m), lattice spacing
    h (m), lateral offsets in preference order (m, one row per side: 0 left, 1 right),
    weights (1/m²) and the lag bound (m)."""

    step_min_m: float
    step_max_m: float
    resolution_m: float
    lateral_offsets_m: FloatArray
    step_weight: float
    lateral_weight: float
    max_lag_m: float


class FootSearch(NamedTuple):
    """One foot's answer, per look-ahead swing j (J of them):

    ``xy_world`` (J, 2) touchdowns, m; ``step_m`` (J,) x step lengths (from the previous
    touchdown, the first from the lift-off), m; ``lateral_m`` (J,) offsets of the
    touchdowns from the foot's line, m; ``planned`` (J,) whether the swing lands on a
    chosen steppable foothold (False: held, step 0); ``cost`` of the planned swings;
    ``blocked`` a :data:`BLOCK_CODES` value; ``frontier_x_m`` the farthest x the foot
    reaches on steppable footholds at its deepest planned swing (x0 if none); ``window_x_m``
    the x-window it could not land in when blocked (else None), m."""

    xy_world: FloatArray
    step_m: FloatArray
    lateral_m: FloatArray
    planned: BoolArray
    cost: float
    blocked: str
    frontier_x_m: float
    window_x_m: tuple[float, float] | None


def lateral_offsets(limit_m: float, resolution_m: float) -> FloatArray:
    """(2, K) offsets k·resolution_m with |offset| ≤ limit_m, m: row 0 for a left foot,
    row 1 for a right one, each sorted by |offset|, inward (towards y = 0 of the body)
    first on a tie."""
    n = math.floor(limit_m / resolution_m + _EPS)
    o = np.arange(-n, n + 1, dtype=np.float64) * resolution_m
    left = o[np.lexsort((o, np.abs(o)))]  # left foot: inward is −y
    right = o[np.lexsort((-o, np.abs(o)))]  # right foot: inward is +y
    return np.stack([left, right])


def _cells(fmap: FootholdMap, x: FloatArray, y: FloatArray) -> tuple[IntArray, IntArray, BoolArray]:
    """Cell indices (clipped) of the points (x[..., a], y[..., b]) of the per-row outer
    products of x (..., A) and y (..., B), and whether each is on the grid, (..., A, B) —
    the lookup of :meth:`GridGeometry.cell_index`."""
    g = fmap.geometry
    h, (ox, oy), (nx, ny) = g.resolution_m, g.origin_xy, g.shape
    ix = np.floor((x - ox) / h).astype(np.int64)
    iy = np.floor((y - oy) / h).astype(np.int64)
    inside = ((ix >= 0) & (ix < nx))[..., :, None] & ((iy >= 0) & (iy < ny))[..., None, :]
    return np.clip(ix, 0, nx - 1)[..., :, None], np.clip(iy, 0, ny - 1)[..., None, :], inside


def _steppable(fmap: FootholdMap, x: FloatArray, y: FloatArray) -> BoolArray:
    """Whether (x[..., a], y[..., b]) is steppable, (..., A, B) (False off the grid)."""
    ix, iy, inside = _cells(fmap, x, y)
    out: BoolArray = fmap.steppable[ix, iy] & inside
    return out


def _any_unknown(fmap: FootholdMap, x: FloatArray, y: FloatArray) -> bool:
    """Whether any (x[a], y[b]) is off the map's grid or on a cell of unknown height."""
    ix, iy, inside = _cells(fmap, x, y)
    return bool((~inside).any() or np.isnan(fmap.height[ix, iy]).any())


def search_feet(
    spec: SearchSpec,
    maps: Sequence[FootholdMap],
    xy0: FloatArray,
    y_line: FloatArray,
    sides: IntArray,
    nominal_m: FloatArray,
) -> list[FootSearch]:
    """The best footholds of F feet, each lifting off at ``xy0[f]`` (world, m) for
    swings with nominal step lengths ``nominal_m[f]`` (F, J), landing on ``maps[f]``
    within the lateral band around ``y_line[f]`` (world y, m); ``sides[f]`` 0 for a left
    foot, 1 for a right one (module docstring). The feet are independent; they are
    searched together, on one lattice padded to the widest of their ranges, so that the
    numpy work per swing is done once."""
    n_feet, n_swings = nominal_m.shape
    h = spec.resolution_m
    offsets = spec.lateral_offsets_m[sides]  # (F, n_o)
    y_cand = y_line[:, None] + offsets
    lag_cells = math.floor(spec.max_lag_m / h + _EPS)
    d_lo = np.ceil((spec.step_min_m - nominal_m) / h - _EPS).astype(np.int64)
    d_hi = np.floor((spec.step_max_m - nominal_m) / h + _EPS).astype(np.int64)
    progress = np.cumsum(nominal_m, axis=1)
    groups: dict[int, list[int]] = {}
    for f, m in enumerate(maps):
        groups.setdefault(id(m), []).append(f)
    by_map = [(maps[fs[0]], np.array(fs)) for fs in groups.values()]

    prev, prev_lo = np.zeros((n_feet, 1)), 0
    back: list[tuple[int, IntArray, FloatArray]] = []  # per swing: (lo, step d, offset)
    alive = np.ones(n_feet, dtype=np.bool_)
    # per foot: its deepest finite costs, their first lattice index, and that depth
    last: list[tuple[FloatArray, int, int]] = [(prev[0], 0, 0)] * n_feet
    blocked = [""] * n_feet
    win: list[tuple[float, float] | None] = [None] * n_feet
    for j in range(n_swings):
        dl, dh = d_lo[:, j], d_hi[:, j]
        d_min, d_max = int(dl.min()), int(dh.max())
        lo = max(prev_lo + d_min, -lag_cells)
        hi = prev_lo + prev.shape[1] - 1 + d_max
        n_i, n_d = hi - lo + 1, d_max - d_min + 1
        if n_i <= 0:
            for f in np.flatnonzero(alive).tolist():
                last[f], blocked[f], alive[f] = (prev[f], prev_lo, j), "range", False
            break
        # Row r (state i = lo + r) sees prev states i − d_max … i − d_min: a window of
        # ``padded`` (prev with n_d infs either side); column c is the step d = d_max − c.
        padded = np.full((n_feet, prev.shape[1] + 2 * n_d), np.inf)
        padded[:, n_d : n_d + prev.shape[1]] = prev
        start = lo - d_max - prev_lo + n_d
        windows = sliding_window_view(padded, n_d, axis=1)[:, start : start + n_i]
        d_col = d_max - np.arange(n_d)
        in_range = (d_col >= dl[:, None]) & (d_col <= dh[:, None])
        kernel = np.where(in_range, spec.step_weight * (d_col * h) ** 2, np.inf)
        total = windows + kernel[:, None, :]
        col = np.argmin(total, axis=2)
        trans = np.take_along_axis(total, col[..., None], axis=2)[..., 0]
        x = xy0[:, :1] + progress[:, j : j + 1] + (lo + np.arange(n_i)) * h  # (F, n_i)
        ok = np.empty((n_feet, n_i, offsets.shape[1]), dtype=np.bool_)
        for fmap, fs in by_map:
            ok[fs] = _steppable(fmap, x[fs], y_cand[fs])
        lat = np.take_along_axis(offsets, np.argmax(ok, axis=2), axis=1)
        cost = trans + np.where(ok.any(axis=2), spec.lateral_weight * lat**2, np.inf)
        finite = np.isfinite(cost)
        for f in np.flatnonzero(alive & ~finite.any(axis=1)).tolist():
            reach = np.isfinite(trans[f])
            last[f], alive[f] = (prev[f], prev_lo, j), False
            if not reach.any():
                blocked[f] = "range"
                continue
            xw = x[f, reach]
            win[f] = (float(xw.min()), float(xw.max()))
            blocked[f] = "unknown" if _any_unknown(maps[f], xw, y_cand[f]) else "gap"
        if not alive.any():
            break
        keep = np.flatnonzero(finite.any(axis=0))  # trim to the finite span
        a, b = int(keep[0]), int(keep[-1]) + 1
        back.append((lo + a, (d_max - col)[:, a:b], lat[:, a:b]))
        prev, prev_lo = cost[:, a:b], lo + a
    for f in np.flatnonzero(alive).tolist():
        last[f] = (prev[f], prev_lo, n_swings)
    return [
        _backtrack(f, xy0[f], float(y_line[f]), progress[f], h, *last[f], back, blocked[f], win[f])
        for f in range(n_feet)
    ]


def _backtrack(
    f: int,
    xy0: FloatArray,
    y_line: float,
    progress: FloatArray,
    h: float,
    last_cost: FloatArray,
    last_lo: int,
    depth: int,
    back: list[tuple[int, IntArray, FloatArray]],
    blocked: str,
    window: tuple[float, float] | None,
) -> FootSearch:
    """Foot ``f``'s best sequence through the stored choices, from its costs
    ``last_cost`` (lattice indices from ``last_lo``) after its ``depth`` planned swings,
    then held."""
    n_swings = progress.size
    xy = np.empty((n_swings, 2))
    planned = np.zeros(n_swings, dtype=np.bool_)
    cost, frontier = 0.0, float(xy0[0])
    if depth:
        k = int(np.argmin(last_cost))
        cost = float(last_cost[k])
        idx = last_lo + k
        reach = last_lo + np.flatnonzero(np.isfinite(last_cost))
        frontier = float(xy0[0] + progress[depth - 1] + reach.max() * h)
        for j in range(depth - 1, -1, -1):
            lo, steps, lat = back[j]
            xy[j] = (xy0[0] + progress[j] + idx * h, y_line + lat[f, idx - lo])
            idx -= int(steps[f, idx - lo])
        planned[:depth] = True
    held = xy[depth - 1] if depth else xy0[:2]
    xy[depth:] = held
    prev_x = np.concatenate([[xy0[0]], xy[:-1, 0]])
    step = xy[:, 0] - prev_x
    step[~planned] = 0.0
    return FootSearch(xy, step, xy[:, 1] - y_line, planned, cost, blocked, frontier, window)
