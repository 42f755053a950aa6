"""Re-label a solved gait into another solution of the same NLP: mirror and half-cycle shift.

Two exact symmetries of the gait NLP map a solution onto a solution of the *same* NLP with
other step lengths:

* **Half-cycle shift** (:func:`shift_solution`): the gait re-started two steps later —
  at QS2 — again stands on FR + RL in its first DS phase, and its steps are
  (s_2, s_3, s_0, s_1) = (Δ − l0, Δ − l1, l0, l1), which is exactly
  ``complete_steps(Δ − l0, Δ − l1)``: γ(Δ − l0, Δ − l1) is γ(l0, l1) shifted by half a
  cycle.  This holds for any model (it only renames phases), so the library build solves
  one gait of each such pair and derives the other (:mod:`stepstone.trajopt.build`).
* **Mirror** (:func:`mirror_solution`, y → −y, FR ↔ FL, RR ↔ RL; :mod:`.symmetry`): the
  mirrored gait stands on FL + RR in DS0; re-started one step later it stands on FR + RL
  again and solves the NLP with the steps :func:`mirror_steps_shifted`.  Exact on the
  mirror-symmetrised model (``TrotNlpConfig.symmetric_model``).

In both, phase i of the result is phase i + k of the original (k = 4 or 2; phases taken
from the next cycle are shifted forward by Δ), and the world is shifted in x so the base
starts at x = 0 (the NLP's gauge).  Multipliers map the same way, so a re-labelled
solution is a KKT point of its NLP and can warm-start IPOPT like a solved one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.library.mirror import MIRROR_LEG, S_MIRROR, mirror_generalized, mirror_torques
from stepstone.library.phases import PHASES
from stepstone.library.step_lengths import (
    check_steps,
    cycle_displacement,
    foothold_offsets,
    mirror_steps_shifted,
)
from stepstone.trajopt.layout import TrotLayout

FloatArray = NDArray[np.float64]


def _per_leg(
    v: FloatArray, src_legs: tuple[int, ...], dst_legs: tuple[int, ...], mirror: bool
) -> FloatArray:
    """Rows of stacked per-leg 3-vectors of ``src_legs`` → (mirrored,) ordered as ``dst_legs``."""
    out = np.empty_like(v)
    for i, leg in enumerate(dst_legs):
        j = src_legs.index(MIRROR_LEG[leg] if mirror else leg)
        block = v[3 * j : 3 * j + 3]
        out[3 * i : 3 * i + 3] = (S_MIRROR * block.T).T if mirror else block
    return out


def _relabel(
    layout: TrotLayout, x: FloatArray, steps: FloatArray, k: int, mirror: bool, offsets: bool
) -> FloatArray:
    """Phase i of the result ← phase i + k (k even) of ``x``, optionally mirrored; with
    ``offsets`` the base x and footholds are moved to the new origin (for a primal point;
    not for bound multipliers)."""
    xa = np.asarray(x, dtype=np.float64)
    delta = cycle_displacement(steps)
    out = xa.copy()
    x_start = xa[layout.phases[k].q[0, 0]] if offsets else 0.0
    same = mirror_generalized if mirror else (lambda v: v.copy())
    for i, dst in enumerate(layout.phases):
        j = (i + k) % 8
        src = layout.phases[j]
        out[dst.T] = xa[src.T]
        q = same(xa[src.q])
        if offsets:
            q[0] += (delta if j < k else 0.0) - x_start
        out[dst.q] = q
        out[dst.dq] = same(xa[src.dq])
        out[dst.ddq] = same(xa[src.ddq])
        out[dst.tau] = mirror_torques(xa[src.tau]) if mirror else xa[src.tau]
        for block in ("lam", "gam", "eta"):
            s_idx, d_idx = getattr(src, block), getattr(dst, block)
            out[d_idx] = _per_leg(xa[s_idx], src.contacts, dst.contacts, mirror)
        if dst.imp is not None and src.imp is not None:
            legs = (0, 1, 2, 3)
            out[dst.imp] = _per_leg(xa[src.imp], legs, legs, mirror)
    f0x = xa[layout.f0x].copy()
    if offsets:  # footholds at the new start
        f0x = f0x + foothold_offsets(np.asarray(steps))[:, k // 2] - x_start
    out[layout.f0x] = f0x[list(MIRROR_LEG)] if mirror else f0x
    return out


def mirror_solution(
    layout: TrotLayout, x: FloatArray, steps: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(x', steps'): the mirrored, one-step-shifted decision vector and its step lengths."""
    return _relabel(layout, x, steps, 2, mirror=True, offsets=True), mirror_steps_shifted(steps)


def shifted_steps(steps: FloatArray) -> FloatArray:
    """Steps of the gait re-started two steps later: (s_2, s_3, s_0, s_1)."""
    return check_steps(steps)[[2, 3, 0, 1]].copy()


def shift_solution(
    layout: TrotLayout, x: FloatArray, steps: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(x', steps'): the decision vector re-started half a cycle later and its steps."""
    return _relabel(layout, x, steps, 4, mirror=False, offsets=True), shifted_steps(steps)


def shift_bound_multipliers(layout: TrotLayout, lam_x: FloatArray) -> FloatArray:
    """Multipliers of x's bounds re-labelled like :func:`shift_solution`."""
    dummy = np.zeros((4, 2))
    return _relabel(layout, lam_x, dummy, 4, mirror=False, offsets=False)


def shift_constraint_rows(names: list[tuple[str, int, int]]) -> NDArray[np.intp]:
    """Row permutation π of g for the half-cycle shift: g'(x') = g(x)[π].

    ``names`` are the NLP's constraint blocks (``"phase:kind"``, first row, end row).
    Phases i and i + 4 have the same blocks in the same order and sizes (DS3's
    ``periodic_q`` pairs with DS1's ``impact_q``), so block n of phase i in the result is
    block n of phase i + 4 in the original.
    """
    phase_names = [ph.name for ph in PHASES]
    blocks: dict[str, list[tuple[int, int]]] = {n: [] for n in phase_names}
    for name, a, b in names:
        blocks[name.split(":")[0]].append((a, b))
    perm = np.empty(max(b for _, _, b in names), dtype=np.intp)
    for i, ph in enumerate(phase_names):
        src = blocks[phase_names[(i + 4) % 8]]
        if len(src) != len(blocks[ph]):
            raise ConfigError(f"phases {ph} and {phase_names[(i + 4) % 8]} differ in structure")
        for (a, b), (sa, sb) in zip(blocks[ph], src, strict=True):
            if b - a != sb - sa:
                raise ConfigError(f"constraint blocks of {ph} and its shift differ in size")
            perm[a:b] = np.arange(sa, sb)
    return perm
