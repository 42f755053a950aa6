"""Each foot's footholds over the look-ahead: a dynamic programme along its line.

The search behind :class:`~stepstone.planning.footsteps.FootstepPlanner` (read its
module docstring first). One foot lifts off at x0 and takes J swings with nominal step
lengths n_0 … n_{J−1} (world x, m). Candidates lie on a lattice in *cumulative deviation
from the nominal*: after swing j the foot is at

    x_j(i) = x0 + (n_0 + … + n_j) + i·h,      i integer, h = ``resolution_m``,

so the nominal sequence itself is a candidate (i = 0 throughout) and a swing from index i'
to i has step length s_j = n_j + (i − i')·h. A swing is allowed when s_min ≤ s_j ≤ s_max
(the step range; a step range end that is not on the lattice is rounded inwards, so by
less than h) and the foot is not more than ``max_lag_m`` behind its nominal progression
(i·h ≥ −max_lag_m) nor, with a lead bound, more than ``max_lead_m`` ahead of it
(i·h ≤ max_lead_m). The lead bound is measured from each plan's lift-off, so a foot
standing at a gap's near edge, whose crossing is longer than its nominal step plus
max_lead_m, would be planned to mark time and cross one swing later — at every replan,
never crossing. So a foot whose first swing cannot progress within the lead bound (no
steppable touchdown in range more than ``edge_progress_m`` ahead of its lift-off) though
its nominal step is longer than that has the bound raised to ``edge_lead_m`` for this
plan and, where that admits a progressing first touchdown, must take one
(``edge_relief``). At each x_j(i) the lateral offsets o (from the foot's line y_line,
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

The feet are independent, but they are searched together (:func:`search_feet`): one
lattice per swing, padded to the widest of the feet's ranges, so that each numpy
operation serves all four (the planner's time is mostly per-call overhead).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from stepstone.perception.footholds import FootholdMap
from stepstone.planning.footstep_maps import MaskLookup, feet_by_map, unknown_fraction

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
_EPS = 1e-9
BLOCK_CODES: tuple[str, ...] = ("", "gap", "unknown", "range")
"""Values of :attr:`FeetSearch.blocked`: "" (not blocked) and the three reasons above."""


@dataclass(frozen=True)
class SearchSpec:
    """The search's parameters (from a planner config): step range (m), lattice spacing
        h (m), lateral offsets in preference order (m, one row per side: 0 left, 1 right),
        weights (1/m²), the lag bound and the lead bound (m; None: no lead bound), the first
    swing's lead bound at a gap's edge and the progress that counts as not standing there
    (m; ``edge_lead_m`` None: no relief)."""

    step_min_m: float
    step_max_m: float
    resolution_m: float
    lateral_offsets_m: FloatArray
    step_weight: float
    lateral_weight: float
    max_lag_m: float
    max_lead_m: float | None = None
    edge_lead_m: float | None = None
    edge_progress_m: float = 0.03


class FeetSearch(NamedTuple):
    """The answer for F feet, per foot f and look-ahead swing j (J of them):

    ``xy_world`` (F, J, 2) touchdowns, m; ``step_m`` (F, J) x step lengths (from the
    previous touchdown, the first from the lift-off), m; ``lateral_m`` (F, J) offsets of
    the touchdowns from the foot's line, m; ``planned`` (F, J) whether the swing lands on
    a chosen steppable foothold (False: held, step 0); ``cost`` (F,) of the planned
    swings; ``blocked`` per foot a :data:`BLOCK_CODES` value; ``frontier_x_m`` (F,) the
    farthest x each foot reaches on steppable footholds at its deepest planned swing (its
    lift-off x if none); ``window_x_m`` per foot the x-window it could not land in when
    blocked by a gap or unknown terrain (else None), m; ``unknown_fraction`` per foot the
    fraction of that window's points (x lattice × lateral band) the map has no height for
    (0 when not blocked by unknown terrain); ``edge_relief`` (F,) whether the foot's first
    swing had its lead bound raised at a gap's edge (module docstring)."""

    xy_world: FloatArray
    step_m: FloatArray
    lateral_m: FloatArray
    planned: BoolArray
    cost: FloatArray
    blocked: tuple[str, ...]
    frontier_x_m: FloatArray
    window_x_m: tuple[tuple[float, float] | None, ...]
    unknown_fraction: tuple[float, ...]
    edge_relief: BoolArray


def lateral_offsets(limit_m: float, resolution_m: float) -> FloatArray:
    """(2, K) offsets k·resolution_m with |offset| ≤ limit_m, m: row 0 for a left foot,
    row 1 for a right one, each sorted by |offset|, inward (towards y = 0 of the body)
    first on a tie."""
    n = math.floor(limit_m / resolution_m + _EPS)
    o = np.arange(-n, n + 1, dtype=np.float64) * resolution_m
    left = o[np.lexsort((o, np.abs(o)))]  # left foot: inward is −y
    right = o[np.lexsort((-o, np.abs(o)))]  # right foot: inward is +y
    return np.stack([left, right])


def search_feet(
    spec: SearchSpec,
    maps: Sequence[FootholdMap],
    xy0: FloatArray,
    y_line: FloatArray,
    sides: IntArray,
    nominal_m: FloatArray,
) -> FeetSearch:
    """The best footholds of F feet, each lifting off at ``xy0[f]`` (world, m) for
    swings with nominal step lengths ``nominal_m[f]`` (F, J), landing on ``maps[f]``
    within the lateral band around ``y_line[f]`` (world y, m); ``sides[f]`` 0 for a left
    foot, 1 for a right one (module docstring)."""
    n_feet, n_swings = nominal_m.shape
    h = spec.resolution_m
    rows_f = np.arange(n_feet)[:, None]
    offsets = spec.lateral_offsets_m[sides]  # (F, n_o), preferred first
    y_cand = y_line[:, None] + offsets
    lat_cost = spec.lateral_weight * offsets**2
    lag_cells = math.floor(spec.max_lag_m / h + _EPS)
    lead_cells = math.floor(spec.max_lead_m / h + _EPS) if spec.max_lead_m is not None else None
    edge_cells = None
    if lead_cells is not None and spec.edge_lead_m is not None:
        edge_cells = max(lead_cells, math.floor(spec.edge_lead_m / h + _EPS))
    d_lo = np.ceil((spec.step_min_m - nominal_m) / h - _EPS).astype(np.int64)
    d_hi = np.floor((spec.step_max_m - nominal_m) / h + _EPS).astype(np.int64)
    d_min, d_max = int(d_lo.min()), int(d_hi.max())  # one step axis for every swing
    n_d = d_max - d_min + 1
    d_col = d_max - np.arange(n_d)  # column c is the step d = d_max − c (cells)
    in_range = (d_col >= d_lo[:, :, None]) & (d_col <= d_hi[:, :, None])  # (F, J, n_d)
    kernels = np.where(in_range, spec.step_weight * (d_col * h) ** 2, np.inf)[..., None]
    x_nominal = xy0[:, :1] + np.cumsum(nominal_m, axis=1)  # (F, J)
    # The lattices do not depend on the costs: swing j spans i ∈ [lo_j, hi_j], with
    # lo_j = max(lo_{j−1} + d_min, −lag) and hi_j = hi_{j−1} + d_max. Look every candidate
    # of every swing up at once.
    spans: list[tuple[int, int]] = []  # (lo_j, n_i) per swing
    lo = hi = 0  # with an edge relief, every swing's lattice reaches the raised bound
    for _ in range(n_swings):
        lo, hi = max(lo + d_min, -lag_cells), hi + d_max
        if lead_cells is not None:
            hi = min(hi, lead_cells if edge_cells is None else edge_cells)
        if hi < lo:
            break
        spans.append((lo, hi - lo + 1))
    sizes = [n for _, n in spans]
    cuts = np.cumsum([0, *sizes]).tolist()
    swing_of = np.repeat(np.arange(len(spans)), sizes)
    i_all = np.arange(cuts[-1]) - np.repeat(np.array(cuts[:-1]) - [s for s, _ in spans], sizes)
    x_all = x_nominal[:, swing_of] + i_all * h  # (F, N)
    lookups = [MaskLookup(m, fs, y_cand[fs]) for m, fs in feet_by_map(maps)]
    if len(lookups) == 1:
        ok = lookups[0].steppable(x_all)
    else:
        ok = np.empty((*x_all.shape, offsets.shape[1]), dtype=np.bool_)
        for lk in lookups:
            ok[lk.feet] = lk.steppable(x_all[lk.feet])
    first_all = ok.argmax(axis=2)  # the preferred steppable offset of each candidate
    node_all = np.where(ok.any(axis=2), lat_cost[rows_f, first_all], np.inf)
    relief = np.zeros(n_feet, dtype=np.bool_)
    if edge_cells is not None and spans:
        assert lead_cells is not None
        relief = _edge_relief(
            node_all[:, : cuts[1]],
            i_all[: cuts[1]],
            x_all[:, : cuts[1]] - xy0[:, :1],
            d_lo[:, 0],
            d_hi[:, 0],
            lead_cells,
            h,
            spec.edge_progress_m,
        )
        # The others keep the bound over the whole look-ahead; a relieved foot has the
        # raised one throughout (else, having crossed far ahead, it could not stand there).
        node_all[~relief[:, None] & (i_all > lead_cells)[None, :]] = np.inf

    prev, prev_lo = np.zeros((n_feet, 1)), 0
    back: list[_Swing] = []
    depth = [n_swings] * n_feet
    last: dict[int, tuple[FloatArray, int]] = {}  # blocked feet: costs before, their lo
    blocked = [""] * n_feet
    window: list[tuple[float, float] | None] = [None] * n_feet
    unknown = [0.0] * n_feet
    for j in range(n_swings):
        if j == len(spans):  # even the largest steps fall behind the lag bound
            for f in range(n_feet):
                if depth[f] == n_swings:
                    last[f], blocked[f], depth[f] = (prev[f], prev_lo), "range", j
            break
        lo, n_i = spans[j]
        n_prev = prev.shape[1]
        # State i = lo + r sees prev states i − d_max … i − d_min: windows[f, c, r] is
        # ``padded`` (prev with n_d infs either side) at the step of column c. The step
        # axis is the middle one, so that numpy reduces it row by row (fast).
        padded = np.full((n_feet, n_prev + 2 * n_d), np.inf)
        padded[:, n_d : n_d + n_prev] = prev
        s0, s1 = padded.strides
        start = lo - d_max - prev_lo + n_d
        windows = np.ndarray((n_feet, n_d, n_i), np.float64, padded, start * s1, (s0, s1, s1))
        trans = (windows + kernels[:, j]).min(axis=1)  # (F, n_i)
        cost = trans + node_all[:, cuts[j] : cuts[j + 1]]
        alive = np.isfinite(cost).any(axis=1)
        if not alive.all():
            x = x_all[:, cuts[j] : cuts[j + 1]]
            for f in range(n_feet):
                if depth[f] == n_swings and not alive[f]:
                    last[f], depth[f] = (prev[f], prev_lo), j
                    blocked[f], window[f], unknown[f] = _diagnose(
                        maps[f], trans[f], x[f], y_cand[f]
                    )
            if n_swings not in depth:
                break
        back.append(_Swing(lo, padded, start, kernels[:, j, :, 0], first_all[:, cuts[j] :]))
        prev, prev_lo = cost, lo
    for f in range(n_feet):
        if depth[f] == n_swings:
            last[f] = (prev[f], prev_lo)
    xy, planned, cost_f, frontier = _backtrack(
        h, d_max, xy0, y_line, offsets, x_nominal, back, depth, last
    )
    step = xy[:, :, 0] - np.concatenate([xy0[:, :1], xy[:, :-1, 0]], axis=1)
    lateral = xy[:, :, 1] - y_line[:, None]
    return FeetSearch(
        xy,
        step,
        lateral,
        planned,
        cost_f,
        tuple(blocked),
        frontier,
        tuple(window),
        tuple(unknown),
        relief,
    )


def _edge_relief(
    node: FloatArray,
    i0: IntArray,
    ahead_m: FloatArray,
    d_lo: IntArray,
    d_hi: IntArray,
    lead_cells: int,
    h: float,
    progress_m: float,
) -> BoolArray:
    """Which feet are relieved of the lead bound, from the first swing's node costs
    ``node`` (F, n) (lattice indices ``i0`` (n,), each candidate's x minus the lift-off
    ``ahead_m`` (F, n), the step range per foot [``d_lo``, ``d_hi``] in cells from the
    nominal step, h the lattice spacing): a foot that can progress (a steppable touchdown
    in range, within the bound, more than ``progress_m`` ahead) is not, nor one whose
    nominal step is no more than ``progress_m``; the others are, and where one of them
    can progress beyond the bound, its first swing must (its non-progressing candidates
    are made inf in ``node``, in place). Returns (F,) relieved."""
    usable = np.isfinite(node) & (i0 >= d_lo[:, None]) & (i0 <= d_hi[:, None])
    within = i0[None, :] <= lead_cells
    progress = ahead_m > progress_m + _EPS
    # A foot ahead of its nominal progression (nominal step ≤ progress) is waiting for
    # the trunk, not stuck: it keeps the bound.
    wanted = ahead_m[:, 0] - i0[0] * h > progress_m + _EPS
    relieved = wanted & ~(usable & within & progress).any(axis=1)
    must = relieved & (usable & progress).any(axis=1)
    node[must[:, None] & ~progress] = np.inf
    return relieved


def _diagnose(
    fmap: FootholdMap, trans: FloatArray, x: FloatArray, y: FloatArray
) -> tuple[str, tuple[float, float] | None, float]:
    """Why a foot found no candidate at a swing: (block code, x-window it could reach,
    fraction of that window unmapped)."""
    reach = np.isfinite(trans)
    if not reach.any():
        return "range", None, 0.0
    xw = x[reach]
    frac = unknown_fraction(fmap, xw, y)
    return "unknown" if frac > 0.0 else "gap", (float(xw.min()), float(xw.max())), frac


class _Swing(NamedTuple):
    """What the backtrack needs of one swing: its lattice start ``lo``, the padded costs
    before it and the window ``start`` (as in :func:`search_feet`), its step costs
    ``kernel`` (F, n_d) and the chosen offset index per state ``first`` (F, n_i)."""

    lo: int
    padded: FloatArray
    start: int
    kernel: FloatArray
    first: IntArray


def _backtrack(
    h: float,
    d_max: int,
    xy0: FloatArray,
    y_line: FloatArray,
    offsets: FloatArray,
    x_nominal: FloatArray,
    back: list[_Swing],
    depth: list[int],
    last: dict[int, tuple[FloatArray, int]],
) -> tuple[FloatArray, BoolArray, FloatArray, FloatArray]:
    """Each foot's best sequence, from its best state after its ``depth`` planned swings
    (``last``: the costs and their first lattice index there), back through the swings
    (each state's best predecessor is found again from the stored costs: cheaper than
    keeping an argmin of every state), then held on its last foothold: (touchdowns
    (F, J, 2), planned (F, J), cost (F,), frontier x (F,))."""
    n_feet, n_swings = x_nominal.shape
    feet = np.arange(n_feet)
    idx = np.zeros(n_feet, dtype=np.int64)
    cost, frontier = np.zeros(n_feet), xy0[:, 0].copy()
    for f in range(n_feet):
        c, lo_f = last[f]
        if depth[f]:
            k = int(c.argmin())
            idx[f], cost[f] = lo_f + k, float(c[k])
            far = lo_f + int(np.isfinite(c).nonzero()[0][-1])
            frontier[f] = float(x_nominal[f, depth[f] - 1]) + far * h
    planned = np.arange(n_swings)[None, :] < np.array(depth)[:, None]
    xy = np.empty((n_feet, n_swings, 2))
    for j in range(len(back) - 1, -1, -1):
        sw = back[j]
        m = planned[:, j]
        r = np.where(m, idx - sw.lo, 0)
        xy[:, j, 0] = x_nominal[:, j] + idx * h
        xy[:, j, 1] = y_line + offsets[feet, sw.first[feet, r]]
        window = sw.padded[feet[:, None], sw.start + r[:, None] + np.arange(sw.kernel.shape[1])]
        col = (window + sw.kernel).argmin(axis=1)
        idx = np.where(m, idx - (d_max - col), idx)
    for f in range(n_feet):  # held after the deepest planned swing
        d = depth[f]
        if d < n_swings:
            xy[f, d:] = xy[f, d - 1] if d else xy0[f, :2]
    return xy, planned, cost, frontier
