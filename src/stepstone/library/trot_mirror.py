"""Mirror a solved gait into a solution of the same NLP (left–right symmetry check).

The mirror (:mod:`stepstone.library.symmetry`) swaps the diagonal pairs, so a mirrored
gait stands on FL + RR in its first DS phase.  Re-started one step later — at the mirror
of QS1 — it again stands on FR + RL in DS0 and is a candidate solution of the *same*
NLP with the step lengths :func:`stepstone.library.step_lengths.mirror_steps_shifted`:
phase i of the result is the mirror of phase i + 2 of the original (phases QS0, DS0 taken
from the next cycle, i.e. shifted forward by Δ), and the world is shifted in x so the
base starts at x = 0.  On the mirror-symmetric model it satisfies every constraint the
original does.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stepstone.library.step_lengths import cycle_displacement, mirror_steps_shifted
from stepstone.library.symmetry import (
    MIRROR_LEG,
    S_MIRROR,
    mirror_generalized,
    mirror_torques,
)
from stepstone.library.trot_guess import foothold_offsets
from stepstone.library.trot_layout import TrotLayout

FloatArray = NDArray[np.float64]


def _per_leg(v: FloatArray, src_legs: tuple[int, ...], dst_legs: tuple[int, ...]) -> FloatArray:
    """Rows of stacked per-leg 3-vectors of ``src_legs`` → mirrored, ordered as ``dst_legs``."""
    out = np.empty_like(v)
    for i, leg in enumerate(dst_legs):
        j = src_legs.index(MIRROR_LEG[leg])
        out[3 * i : 3 * i + 3] = (S_MIRROR * v[3 * j : 3 * j + 3].T).T
    return out


def mirror_solution(
    layout: TrotLayout, x: FloatArray, steps: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(x', steps'): the mirrored, one-step-shifted decision vector and its step lengths."""
    xa = np.asarray(x, dtype=np.float64)
    delta = cycle_displacement(steps)
    out = xa.copy()
    x_start = xa[layout.phases[2].q[0, 0]]  # base x at QS1 start becomes the new origin
    for i, dst in enumerate(layout.phases):
        j = (i + 2) % 8
        src = layout.phases[j]
        shift = (delta if j < 2 else 0.0) - x_start
        out[dst.T] = xa[src.T]
        q = mirror_generalized(xa[src.q])
        q[0] += shift
        out[dst.q] = q
        out[dst.dq] = mirror_generalized(xa[src.dq])
        out[dst.ddq] = mirror_generalized(xa[src.ddq])
        out[dst.tau] = mirror_torques(xa[src.tau])
        for block in ("lam", "gam", "eta"):
            s_idx, d_idx = getattr(src, block), getattr(dst, block)
            out[d_idx] = _per_leg(xa[s_idx], src.contacts, dst.contacts)
        if dst.imp is not None and src.imp is not None:
            legs = (0, 1, 2, 3)
            out[dst.imp] = _per_leg(xa[src.imp], legs, legs)
    f0x = xa[layout.f0x] + foothold_offsets(np.asarray(steps))[:, 1]  # footholds at QS1
    out[layout.f0x] = f0x[list(MIRROR_LEG)] - x_start
    return out, mirror_steps_shifted(steps)
