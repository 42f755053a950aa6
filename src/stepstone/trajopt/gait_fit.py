"""Fit the gait parameters γ(l0, l1) to a solved NLP's phases (see :mod:`stepstone.library.gait`).

Per phase and channel, least squares to the collocation-node values with the two end
coefficients pinned to the phase's boundary values; the boundary value of v and ω at a
touchdown is the post-impact one (the module docstring of :mod:`stepstone.library.gait`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.geometry import omega_body_from_euler_zyx_rates
from stepstone.library.gait import N_CHANNELS, GaitParameters, bernstein, elevate
from stepstone.library.phases import PHASES
from stepstone.library.step_lengths import foothold_offsets
from stepstone.robot import a1
from stepstone.trajopt.layout import PhaseTrajectory

FloatArray = NDArray[np.float64]


def fit_bezier(values: FloatArray, start: FloatArray, end: FloatArray, degree: int) -> FloatArray:
    """Least-squares Bézier (degree + 1, m) through equispaced samples ``values`` (N, m),
    with the end coefficients pinned to ``start`` and ``end``."""
    y = np.asarray(values, dtype=np.float64)
    d = min(degree, y.shape[0] - 1)
    B = bernstein(d, np.linspace(0.0, 1.0, y.shape[0]))
    c = np.zeros((d + 1, y.shape[1]))
    c[0], c[-1] = start, end
    if d > 1:
        rhs = y - B[:, :1] * c[0] - B[:, -1:] * c[-1]
        c[1:-1] = np.linalg.lstsq(B[:, 1:-1], rhs, rcond=None)[0]
    return elevate(c, degree)


def node_channels(ph: PhaseTrajectory) -> FloatArray:
    """(N, 12) channel values (p, v, Θ, ω_body) at a phase's nodes."""
    th = ph.q[:, 3:6]
    omega = omega_body_from_euler_zyx_rates(th, ph.dq[:, 3:6])
    return np.hstack([ph.q[:, 0:3], ph.dq[:, 0:3], th, omega])


def gait_from_trajectory(
    phases: tuple[PhaseTrajectory, ...],
    f0x: FloatArray,
    steps: FloatArray,
    objective: float,
    foot_y_m: float,
    degree: int = 5,
) -> GaitParameters:
    """Fit :class:`GaitParameters` to a solution's phases (see :meth:`TrotNlp.trajectory`)."""
    if degree < 1 or len(phases) != len(PHASES):
        raise ConfigError(f"degree={degree} must be ≥ 1 and the trajectory have 8 phases")
    vals = [node_channels(ph) for ph in phases]
    coeffs = np.empty((8, degree + 1, N_CHANNELS))
    for i in range(8):
        nxt = vals[(i + 1) % 8][0]  # the next phase's first node (QS0 for DS3: periodic)
        start = vals[i][0]
        end = vals[i][-1].copy()
        end[3:6], end[9:12] = nxt[3:6], nxt[9:12]  # post-impact velocities at touchdown
        coeffs[i] = fit_bezier(vals[i], start, end, degree)
    base0 = phases[0].q[0, 0:3]
    cum = foothold_offsets(steps)
    feet = np.zeros((5, 4, 3))
    for k in range(5):
        feet[k, :, 0] = f0x + cum[:, k] - base0[0]
        feet[k, :, 1] = a1.LEG_SIDE_SIGN * foot_y_m - base0[1]
    stance = tuple(PHASES[2 * j + 1].contacts for j in range(4))
    return GaitParameters(
        steps=np.asarray(steps, dtype=np.float64).copy(),
        durations_s=np.array([ph.duration_s for ph in phases]),
        coeffs=coeffs,
        footholds_m=feet,
        ds_stance=tuple((int(c[0]), int(c[1])) for c in stance),
        objective=float(objective),
    )
