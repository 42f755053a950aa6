"""Gait parameters γ: Bézier fit to the collocation nodes, continuity, mirror map."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.geometry import matrix_from_euler_zyx
from stepstone.library import GaitReference, mirror_gait
from stepstone.library.gait import bernstein, elevate
from stepstone.trajopt.gait_fit import fit_bezier, node_channels
from tests.trajopt.conftest import SolvedGaits

# Fit tolerances of a degree-3 fit on the coarse grid (5 nodes per DS phase): position m,
# velocity m/s, angle rad, angular velocity rad/s (channels p, v, Θ, ω_body).
FIT_TOL = np.array([1e-3] * 3 + [2e-2] * 3 + [2e-3] * 3 + [0.1] * 3)


def test_bezier_basis_elevation_and_exact_fit() -> None:
    s = np.linspace(0.0, 1.0, 7)
    np.testing.assert_allclose(bernstein(4, s).sum(axis=1), 1.0)
    c = np.random.default_rng(0).normal(size=(3, 2))
    np.testing.assert_allclose(bernstein(5, s) @ elevate(c, 5), bernstein(2, s) @ c, atol=1e-12)
    y = np.stack([s**3 - s, 2 * s**2], axis=1)  # cubic data: a cubic fit is exact
    fit = fit_bezier(y, y[0], y[-1], 3)
    np.testing.assert_allclose(bernstein(3, s) @ fit, y, atol=1e-12)


def test_fit_reproduces_the_nodes(solved: SolvedGaits) -> None:
    nlp, sol = solved.nlp, solved["stepping"]
    gait = nlp.gait(sol, degree=3)
    phases, _ = nlp.trajectory(sol.x)
    for i, ph in enumerate(phases):
        vals = node_channels(ph)
        s = np.linspace(0.0, 1.0, len(vals))
        refs = [gait.evaluate_in_phase(i, si) for si in s]
        fit = np.array(
            [np.concatenate([r.p_world, r.v_world, r.theta, r.omega_body]) for r in refs]
        )
        err = np.abs(fit - vals)
        if ph.kind == "DS":  # the last DS node carries the impact jump instead (module doc)
            nxt = node_channels(phases[(i + 1) % 8])[0]
            np.testing.assert_allclose(fit[-1, 3:6], nxt[3:6], atol=1e-12)
            err = err[:-1]
        assert (err.max(axis=0) <= FIT_TOL).all(), err.max(axis=0)


def _channels(ref: GaitReference) -> np.ndarray:
    return np.concatenate([ref.p_world, ref.v_world, ref.theta, ref.omega_body])


def test_evaluate_is_continuous_and_periodic(solved: SolvedGaits) -> None:
    nlp, sol = solved.nlp, solved["stepping"]
    gait = nlp.gait(sol)
    flat = [_channels(g) for g in (gait.evaluate_in_phase(i, 0.0) for i in range(8))]
    ends = [_channels(g) for g in (gait.evaluate_in_phase(i, 1.0) for i in range(8))]
    for i in range(7):
        np.testing.assert_allclose(ends[i], flat[i + 1], atol=1e-12)
    wrap = ends[7].copy()
    wrap[0] -= gait.delta_m  # one cycle later the base is Δ further ahead
    np.testing.assert_allclose(wrap, flat[0], atol=1e-9)
    bounds = np.cumsum(gait.durations_s)[:-1] / gait.period_s
    for u in bounds:
        a, b = gait.evaluate(u - 1e-9), gait.evaluate(u + 1e-9)
        assert np.abs(a.p_world - b.p_world).max() < 1e-6
        assert np.abs(a.v_world - b.v_world).max() < 1e-5
        assert np.abs(a.omega_body - b.omega_body).max() < 1e-5
    ref = gait.evaluate(0.3)
    np.testing.assert_allclose(ref.R_world_body @ ref.R_world_body.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(ref.R_world_body, matrix_from_euler_zyx(ref.theta))
    assert ref.height_m == ref.p_world[2]
    assert 0.2 < ref.height_m < 0.35
    assert gait.delta_m == pytest.approx(0.2)  # four 0.1 m steps, two per foot
    with pytest.raises(ConfigError):
        gait.evaluate(1.0)


def test_mirror_gait_is_an_involution_that_swaps_sides(solved: SolvedGaits) -> None:
    gait = solved.nlp.gait(solved["neighbour"])
    m = mirror_gait(gait)
    np.testing.assert_allclose(m.steps, gait.steps[:, ::-1])
    np.testing.assert_allclose(m.footholds_m[:, 1], gait.footholds_m[:, 0] * [1, -1, 1])
    ref, ref_m = gait.evaluate(0.4), m.evaluate(0.4)
    np.testing.assert_allclose(ref_m.p_world, ref.p_world * [1, -1, 1])
    np.testing.assert_allclose(ref_m.theta, ref.theta * [-1, 1, -1])
    np.testing.assert_allclose(ref_m.omega_body, ref.omega_body * [-1, 1, -1])
    back = mirror_gait(m)
    np.testing.assert_allclose(back.coeffs, gait.coeffs)
    np.testing.assert_allclose(back.footholds_m, gait.footholds_m)
    assert back.ds_stance == gait.ds_stance != m.ds_stance
