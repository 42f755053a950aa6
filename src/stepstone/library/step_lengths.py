"""Step lengths of two-step-periodic trotting gaits: the convention, completion and mirror.

Convention (used by :mod:`stepstone.trajopt.nlp` and :mod:`stepstone.library.gait`):

* A *trotting step* is one DS phase: one diagonal pair swings, the other stands.  The gait
  QS0 DS0 QS1 DS1 QS2 DS2 QS3 DS3 has four steps, step j being DS_j.  In steps 0 and 2 the
  pair FL + RR swings (FR + RL stand; the controller's ``DS_a``), in steps 1 and 3 the pair
  RL + FR swings (FL + RR stand; ``DS_b``).
* Every swinging pair has one left foot (FL or RL) and one right foot (FR or RR).  The step
  length of step j is s_j = (s_j(0), s_j(1)) ∈ ℝ² with
  s_j(0) = world-x displacement [m] of the *left* foot that swings in step j, and
  s_j(1) = world-x displacement [m] of the *right* foot that swings in step j
  (touchdown foothold minus lift-off foothold; positive forward).  The lateral (y)
  coordinate of every foothold is unchanged by a step.  So step 0 moves FL by s_0(0) and
  RR by s_0(1); step 1 moves RL by s_1(0) and FR by s_1(1); step 2 moves FL, RR again by
  s_2; step 3 moves RL, FR again by s_3.
* The gait parameters are l0 = s_0 and l1 = s_1, the paper's (l₀, l₁).  The two further
  steps complete the cycle (:func:`complete_steps`): s_2 = Δ − l0, s_3 = Δ − l1 with
  Δ = min + max of the four numbers (l0(0), l0(1), l1(0), l1(1)).  Then every foot moves
  by the same net distance Δ over the cycle — the periodicity condition of the paper's
  Remark, which a one-step-periodic gait could meet only if l0 and l1 were constrained —
  the base moves Δ per cycle, and the completing steps stay inside [min, max] of the given
  ones (for l0, l1 ∈ [−0.2, 0.2]² they are in [−0.2, 0.2] too).  l0 = l1 = (s, s) gives
  four equal steps s and Δ = 2 s.
* Mirror (y → −y, FR ↔ FL, RR ↔ RL): the mirrored pair FL + RR is RL + FR, whose left foot
  is the mirror of the right one, so a step (a, b) becomes (b, a) with the other diagonal
  pair swinging.  :func:`mirror_step_lengths` swaps (left, right) in l0 and l1; Δ and the
  completion commute with it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.errors import ConfigError

FloatArray = NDArray[np.float64]

#: SWING_LEGS[j % 2] = (left leg, right leg) that swing in step j (FR=0, FL=1, RR=2, RL=3).
SWING_LEGS: tuple[tuple[int, int], tuple[int, int]] = ((1, 2), (3, 0))
#: Largest |step length| accepted, m (the A1's legs reach about ±0.25 m from the hip).
MAX_STEP_M = 0.4


def as_step(step: ArrayLike, name: str = "step") -> FloatArray:
    """A (left, right) step length as a finite (2,) array, |value| ≤ MAX_STEP_M."""
    a = np.asarray(step, dtype=np.float64)
    if a.shape != (2,) or not np.isfinite(a).all() or np.abs(a).max() > MAX_STEP_M:
        raise ConfigError(
            f"{name}={step!r}: need (left, right) step lengths in m, |l| ≤ {MAX_STEP_M}"
        )
    return a


def complete_steps(l0: ArrayLike, l1: ArrayLike) -> FloatArray:
    """(4, 2) step lengths s_0..s_3 of the two-step-periodic gait γ(l0, l1) (module doc)."""
    a, b = as_step(l0, "l0"), as_step(l1, "l1")
    delta = float(min(a.min(), b.min()) + max(a.max(), b.max()))
    return np.stack([a, b, delta - a, delta - b])


def check_steps(steps: ArrayLike) -> FloatArray:
    """Validate (4, 2) step lengths: every foot must move the same net distance per cycle."""
    s = np.asarray(steps, dtype=np.float64)
    if s.shape != (4, 2) or not np.isfinite(s).all() or np.abs(s).max() > MAX_STEP_M:
        raise ConfigError(
            f"steps={steps!r}: need a (4, 2) array of step lengths, |s| ≤ {MAX_STEP_M}"
        )
    totals = foot_displacements(s)
    if np.ptp(totals) > 1e-9:
        raise ConfigError(
            f"steps={s.tolist()}: feet FR, FL, RR, RL move {totals.tolist()} m per cycle; "
            "two-step periodicity needs equal displacements (s_0 + s_2 = s_1 + s_3 = (Δ, Δ))"
        )
    return s


def foot_displacements(steps: ArrayLike) -> FloatArray:
    """Net x displacement (4,) of each foot (FR, FL, RR, RL) over the cycle, m."""
    s = np.asarray(steps, dtype=np.float64)
    out = np.zeros(4)
    for j in range(4):
        left, right = SWING_LEGS[j % 2]
        out[left] += s[j, 0]
        out[right] += s[j, 1]
    return out


def cycle_displacement(steps: ArrayLike) -> float:
    """Δ: the distance every foot and the base travel per cycle, m."""
    return float(np.mean(foot_displacements(steps)))


def mirror_step_lengths(l0: ArrayLike, l1: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Step lengths of the mirrored gait: (left, right) swapped in both steps."""
    return as_step(l0, "l0")[::-1].copy(), as_step(l1, "l1")[::-1].copy()


def mirror_steps_shifted(steps: ArrayLike) -> FloatArray:
    """Steps of the mirrored gait re-started one step later (so DS0 again has FR + RL in
    stance): s'_j = swap(s_{j+1 mod 4}).  Used to compare a mirrored solution with the
    same NLP (:func:`stepstone.trajopt.solution_symmetry.mirror_solution`)."""
    s = check_steps(steps)
    return np.stack([s[(j + 1) % 4, ::-1] for j in range(4)])


def foothold_offsets(steps: FloatArray) -> FloatArray:
    """cum[f, k]: x displacement of foot f after the first k steps (k = 0..4), m."""
    cum = np.zeros((4, 5))
    for j in range(4):
        cum[:, j + 1] = cum[:, j]
        left, right = SWING_LEGS[j % 2]
        cum[left, j + 1] += steps[j, 0]
        cum[right, j + 1] += steps[j, 1]
    return cum
