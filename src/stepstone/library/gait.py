"""Gait parameters γ(l0, l1): the MPC's reference trajectories of one two-step-periodic gait.

Extracted from a solved NLP (:mod:`stepstone.trajopt.nlp`) and stored compactly: for
each of the 8 phases (QS0 DS0 … DS3, durations ``durations_s``) one Bézier curve of degree
``degree`` (default 5) per channel, over the phase's normalised time s ∈ [0, 1].  Channels
(12): base position p_world (m; the trunk-frame origin, z = body height above the flat
ground z = 0), linear velocity v_world (m/s), ZYX Euler angles Θ = (roll, pitch, yaw)
(rad; R_world_body = Rz Ry Rx) and angular velocity ω_body (rad/s, trunk axes).

Fit: per phase and channel, least squares to the collocation-node values with the two end
coefficients pinned to the phase's boundary values, so every channel is continuous across
phase boundaries. The boundary value of v and ω at a touchdown (DS → QS) is the *post-
impact* one: the rigid impact makes the true base velocity jump there, and the reference
deliberately does not; the fit error at the DS's last node is that jump (in the solved gaits
≈ 0.03–0.06 m/s in v_z and ≈ 0.1 rad/s in ω). A phase with fewer nodes than degree + 1 gets
the highest degree its nodes determine, elevated exactly to ``degree``.

Footholds (5, 4, 3): contact point on the ground (z = 0) of each foot (FR, FL, RR, RL)
after k = 0..4 steps, x and y relative to the base position at the cycle start (k = 4 is
k = 0 shifted by the cycle displacement Δ).  Step lengths: :mod:`step_lengths`.
``ds_stance`` records which diagonal pair stands in each DS phase (the library's gaits
have FR + RL in DS0; :func:`mirror_gait` swaps it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from math import comb
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.geometry import matrix_from_euler_zyx
from stepstone.library.mirror import MIRROR_LEG, S_MIRROR

FloatArray = NDArray[np.float64]
N_CHANNELS = 12
CHANNELS: tuple[str, ...] = tuple(
    f"{g}_{a}" for g in ("p", "v", "theta", "omega") for a in ("x", "y", "z")
)
# Mirror y → −y on the channels: p_y, v_y, roll, yaw, ω_x, ω_z flip sign.
_MIRROR_SIGN = np.array([1, -1, 1, 1, -1, 1, -1, 1, -1, -1, 1, -1], dtype=np.float64)


class GaitReference(NamedTuple):
    """Reference state at one instant (frames and units: module docstring)."""

    p_world: FloatArray
    v_world: FloatArray
    theta: FloatArray
    R_world_body: FloatArray
    omega_body: FloatArray
    height_m: float
    phase_index: int
    phase_fraction: float


def bernstein(degree: int, s: FloatArray) -> FloatArray:
    """(len(s), degree + 1) Bernstein basis at s ∈ [0, 1]."""
    s = np.atleast_1d(np.asarray(s, dtype=np.float64))[:, None]
    binom, k, k_rev = _bernstein_terms(degree)
    return binom * s**k * (1.0 - s) ** k_rev


@lru_cache(maxsize=16)
def _bernstein_terms(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(binomials, exponents of s, exponents of 1 − s) as (1, degree + 1) rows."""
    k = np.arange(degree + 1)[None, :]
    binom = np.array([comb(degree, int(i)) for i in range(degree + 1)])[None, :]
    for arr in (k, binom):
        arr.setflags(write=False)
    k_rev = degree - k
    k_rev.setflags(write=False)
    return binom, k, k_rev


def elevate(coeffs: FloatArray, degree: int) -> FloatArray:
    """Exact degree elevation of Bézier coefficients (d + 1, m) to ``degree``."""
    c = np.asarray(coeffs, dtype=np.float64)
    while c.shape[0] - 1 < degree:
        d = c.shape[0] - 1
        i = np.arange(1, d + 1)[:, None] / (d + 1)
        c = np.vstack([c[:1], i * c[:-1] + (1 - i) * c[1:], c[-1:]])
    return c


@dataclass(frozen=True)
class GaitParameters:
    """γ(l0, l1), stored as Bézier coefficients (module docstring).

    steps (4, 2) m; durations_s (8,); coeffs (8, degree + 1, 12); footholds_m (5, 4, 3);
    ds_stance: the stance pair of DS0..DS3; objective: Σ∫‖τ‖² dt of the solution, N² m² s.
    """

    steps: FloatArray
    durations_s: FloatArray
    coeffs: FloatArray
    footholds_m: FloatArray
    ds_stance: tuple[tuple[int, int], ...]
    objective: float

    @property
    def l0(self) -> FloatArray:
        """Step lengths (left, right) of the first step, m."""
        return self.steps[0]

    @property
    def l1(self) -> FloatArray:
        """Step lengths (left, right) of the second step, m."""
        return self.steps[1]

    @property
    def degree(self) -> int:
        """Bézier degree."""
        return int(self.coeffs.shape[1] - 1)

    @property
    def period_s(self) -> float:
        """Cycle duration, s."""
        return float(np.sum(self.durations_s))

    @property
    def delta_m(self) -> float:
        """Distance travelled per cycle, m."""
        return float(self.footholds_m[4, 0, 0] - self.footholds_m[0, 0, 0])

    def locate(self, phase: float) -> tuple[int, float]:
        """(phase index, fraction within it) of a cycle phase in [0, 1)."""
        u = float(phase)
        if not np.isfinite(u) or not 0.0 <= u < 1.0:
            raise ConfigError(f"phase={phase!r}: need a cycle phase in [0, 1)")
        t = u * self.period_s
        ends = np.cumsum(self.durations_s)
        i = min(int(np.searchsorted(ends, t, side="right")), 7)
        start = ends[i] - self.durations_s[i]
        return i, float(np.clip((t - start) / self.durations_s[i], 0.0, 1.0))

    def evaluate(self, phase: float) -> GaitReference:
        """Reference state at cycle phase ∈ [0, 1) (t = phase · period)."""
        i, s = self.locate(phase)
        return self.evaluate_in_phase(i, s)

    def evaluate_in_phase(self, index: int, s: float) -> GaitReference:
        """Reference state at fraction ``s`` ∈ [0, 1] of phase ``index`` (0..7)."""
        c = bernstein(self.degree, np.array([s]))[0] @ self.coeffs[index]
        theta = c[6:9]
        return GaitReference(
            c[0:3],
            c[3:6],
            theta,
            matrix_from_euler_zyx(theta),
            c[9:12],
            float(c[2]),
            index,
            float(s),
        )


def mirror_gait(gait: GaitParameters) -> GaitParameters:
    """The left–right mirror (y → −y, FR ↔ FL, RR ↔ RL) of a gait.

    Its DS phases stand on the mirrored pairs (FL + RR in DS0 for a library gait), and its
    step lengths are :func:`stepstone.library.step_lengths.mirror_step_lengths` of the
    original's: (left, right) swapped in every step.
    """
    feet = gait.footholds_m[:, list(MIRROR_LEG), :] * S_MIRROR
    stance = tuple(tuple(sorted(MIRROR_LEG[leg] for leg in pair)) for pair in gait.ds_stance)
    return replace(
        gait,
        steps=gait.steps[:, ::-1].copy(),
        coeffs=gait.coeffs * _MIRROR_SIGN,
        footholds_m=feet,
        ds_stance=tuple((int(a), int(b)) for a, b in stance),
    )
