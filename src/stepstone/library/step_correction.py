"""Make a blended gait keep its step lengths: the queried steps, its own Δ, footholds that
travel them, and a base that travels Δ per cycle.

The multilinear blend of 16 corner gaits (:meth:`GaitLibrary.query`) mixes their steps,
footholds and base curves linearly, but Δ = min + max of (l0, l1) is not linear inside a
grid cell: where the smallest or largest of the four numbers changes within the cell the
blend's Δ — and with it the completing steps Δ − l0, Δ − l1, the footholds after them and
the distance the base covers per cycle — is off (up to 3.6 cm over random queries in the
shipped grid; median 1 cm for near-equal left and right steps, the closed loop's usual
query). :func:`keep_step_lengths` corrects the blend with the smallest change that makes
each statement exact:

* steps: :func:`~stepstone.library.step_lengths.complete_steps` of the query;
* footholds: the blend's initial footholds, then each step moves its two swing feet in x
  by exactly their step length (y and z stay the blend's: a step does not move a foot
  sideways);
* base: a drift c·t/T added to p_x over the cycle (t from the cycle start, T the period)
  and c/T to v_x, with c = Δ − the blend's own base displacement, so the base ends the
  cycle Δ ahead of its start, and position and velocity stay continuous (the drift is
  linear in t, so each phase's Bézier curve takes it exactly).

It changes nothing at a grid point (there the stored gait keeps its steps already).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stepstone.library.gait import GaitParameters
from stepstone.library.step_lengths import SWING_LEGS, complete_steps, cycle_displacement

FloatArray = NDArray[np.float64]
_P_X, _V_X = 0, 3  # channels of p_world x and v_world x (library.gait.CHANNELS)


def keep_step_lengths(gait: GaitParameters, l0: ArrayLike, l1: ArrayLike) -> GaitParameters:
    """``gait`` (a blend for the query (l0, l1), m) corrected as the module docstring says."""
    steps = complete_steps(l0, l1)
    delta = cycle_displacement(steps)
    feet = gait.footholds_m.copy()
    for j in range(4):
        feet[j + 1, :, 0] = feet[j, :, 0]
        for side, leg in enumerate(SWING_LEGS[j % 2]):
            feet[j + 1, leg, 0] = feet[j, leg, 0] + steps[j, side]
    coeffs = gait.coeffs.copy()
    base_delta = float(coeffs[-1, -1, _P_X] - coeffs[0, 0, _P_X])
    drift = delta - base_delta
    if drift != 0.0:
        period = gait.period_s
        starts = np.cumsum(gait.durations_s) - gait.durations_s
        frac = np.linspace(0.0, 1.0, gait.degree + 1)  # Bézier coefficients of s itself
        for i, (t0, d) in enumerate(zip(starts, gait.durations_s, strict=True)):
            coeffs[i, :, _P_X] += drift * (t0 + d * frac) / period
        coeffs[:, :, _V_X] += drift / period
    return replace(gait, steps=steps, footholds_m=feet, coeffs=coeffs)
