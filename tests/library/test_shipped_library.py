"""The gait library shipped in the package: complete, feasible, and reproducible.

The check suite rebuilds the 2⁴-gait sub-grid L = {0, 0.1} m (9 IPOPT solves, 7 gaits
derived by the half-cycle shift) with the library's own NLP settings and compares it with
the shipped gaits: the sub-grid takes the same continuation path as the full build
(tests/library/test_grid_plan.py), so the gaits must agree to solver round-off.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stepstone.library import GaitLibrary, LibraryGrid, default_library_path
from stepstone.library.grid import EXTENDED_VALUES_M, SHIPPED_VALUES_M
from stepstone.library.step_lengths import cycle_displacement
from stepstone.trajopt import BuildReport, TrotNlp, TrotNlpConfig, build_library

#: Gaits of the shipped library that did not converge (name → IPOPT status); see README.
KNOWN_FAILURES: dict[str, str] = {}


@pytest.fixture(scope="module")
def shipped() -> GaitLibrary:
    return GaitLibrary.load()


def _config(lib: GaitLibrary) -> TrotNlpConfig:
    return TrotNlpConfig.from_stored(lib.nlp_config)


def test_shipped_library_is_the_extended_grid_and_converged(shipped: GaitLibrary) -> None:
    """Issue 10's grid: swings up to 0.3 m, for the paper's 18 cm gaps with the margin."""
    assert default_library_path().is_file()
    assert len(shipped) == 6**4 == 1296
    np.testing.assert_allclose(shipped.grid.values_m, EXTENDED_VALUES_M)
    np.testing.assert_allclose(shipped.grid.values_m, SHIPPED_VALUES_M)
    assert dict(shipped.failures) == KNOWN_FAILURES
    ok = np.array([shipped.converged(k) for k in shipped.keys])
    viol = shipped.stat("max_violation")[ok]
    print(f"{ok.sum()} converged; max violation {viol.max():.1e}")
    assert viol.max() <= 1e-6
    assert _config(shipped) == TrotNlpConfig()  # built with the default NLP


def test_shipped_gaits_are_periodic_and_travel_their_steps(shipped: GaitLibrary) -> None:
    for key in shipped.keys[::37]:
        g = shipped.gait(key)
        l0, l1 = shipped.grid.step_lengths(key)
        np.testing.assert_allclose(g.steps[:2], np.stack([l0, l1]))
        delta = cycle_displacement(g.steps)
        assert g.delta_m == pytest.approx(delta, abs=1e-9)
        start, end = g.evaluate_in_phase(0, 0.0), g.evaluate_in_phase(7, 1.0)
        # Two-step periodicity: the base returns to its start shifted by Δ in x.
        np.testing.assert_allclose(end.p_world - start.p_world, (delta, 0.0, 0.0), atol=1e-9)
        np.testing.assert_allclose(end.theta, start.theta, atol=1e-9)


@pytest.fixture(scope="module")
def rebuilt(shipped: GaitLibrary, tmp_path_factory: pytest.TempPathFactory) -> BuildReport:
    cache: Path = tmp_path_factory.mktemp("rebuild")
    return build_library(LibraryGrid((0.0, 0.1)), _config(shipped), cache, workers=1)


def test_rebuilt_sub_grid_matches_the_shipped_gaits(
    shipped: GaitLibrary, rebuilt: BuildReport
) -> None:
    nlp = TrotNlp(_config(shipped))
    worst = 0.0
    for key, rec in rebuilt.records.items():
        l0, l1 = rebuilt.grid.step_lengths(key)
        full_key = shipped.grid.key_of(l0, l1)
        assert full_key is not None and rec.converged
        mine = nlp.gait_from_x(rec.solution.x, rec.solution.steps)
        theirs = shipped.gait(full_key)
        assert mine.objective == pytest.approx(theirs.objective, rel=1e-6)
        np.testing.assert_allclose(mine.durations_s, theirs.durations_s, atol=1e-6)
        np.testing.assert_allclose(mine.coeffs, theirs.coeffs, atol=1e-5)
        worst = max(worst, float(np.abs(mine.coeffs - theirs.coeffs).max()))
    print(f"largest coefficient difference rebuilt vs shipped: {worst:.1e}")


def test_shipped_gaits_replay_in_mujoco(shipped: GaitLibrary) -> None:
    """A sample of shipped gaits (the stored float32 node trajectories) replayed with their
    torques: within :class:`ReplayTolerance` (all 625: ``benchmarks/library_replay.py``)."""
    from stepstone.trajopt import ReplayTolerance, replay_gait

    sample = [((0.0, 0.0), (0.0, 0.0)), ((0.2, 0.2), (0.2, 0.2)), ((-0.2, -0.2), (-0.2, -0.2))]
    sample += [((0.1, -0.1), (0.0, 0.2)), ((0.2, 0.0), (-0.1, 0.1))]
    for l0, l1 in sample:
        key = shipped.grid.key_of(l0, l1)
        assert key is not None
        result = replay_gait(shipped.nodes(key))
        print(shipped.grid.name(key), result.failures(ReplayTolerance()) or "pass")
        assert result.passed(), result.failures()
        assert result.displacement_m == pytest.approx(shipped.gait(key).delta_m, abs=1e-6)


def test_query_nodes_at_a_grid_point_are_the_stored_nodes(shipped: GaitLibrary) -> None:
    key = shipped.grid.key_of((0.1, 0.0), (0.2, 0.1))
    assert key is not None
    blended, stored_nodes = shipped.query_nodes((0.1, 0.0), (0.2, 0.1)), shipped.nodes(key)
    for got, stored in zip(blended, stored_nodes, strict=True):
        assert (got.name, got.contacts) == (stored.name, stored.contacts)
        for field in ("t_s", "q", "dq", "tau"):
            np.testing.assert_array_equal(getattr(got, field), getattr(stored, field))


@pytest.mark.parametrize("first_swing", ["FL+RR", "FR+RL"])
def test_query_nodes_agree_with_the_queried_gait(shipped: GaitLibrary, first_swing: str) -> None:
    """Off the grid, the blended nodes and the blended gait are one gait: the nodes' times
    end where its phases end, their base pose at each phase boundary is its reference
    there (the Bézier fit pins the boundary nodes; the float32 nodes round at ~1e-7), and
    a DS phase stands on the pair the gait's ``ds_stance`` names (mirrored for FR + RL)."""
    l0, l1 = (0.137, 0.052), (0.231, -0.064)
    gait = shipped.query(l0, l1, first_swing=first_swing).gait
    nodes = shipped.query_nodes(l0, l1, first_swing=first_swing)
    ends = np.cumsum(gait.durations_s)
    for i, ph in enumerate(nodes):
        assert ph.t_s[-1] == pytest.approx(ends[i], abs=1e-6)
        for s, node in ((0.0, 0), (1.0, -1)):
            ref = gait.evaluate_in_phase(i, s)
            np.testing.assert_allclose(ph.q[node, :3], ref.p_world, atol=2e-6)
            np.testing.assert_allclose(ph.q[node, 3:6], ref.theta, atol=2e-6)
        if ph.kind == "DS":
            assert ph.contacts == gait.ds_stance[i // 2]
    sign = 1.0 if first_swing == "FL+RR" else -1.0  # the mirror negates y, roll and yaw
    plain = shipped.query_nodes(l0 if sign > 0 else l0[::-1], l1 if sign > 0 else l1[::-1])
    np.testing.assert_allclose(nodes[3].q[:, 1], sign * plain[3].q[:, 1])


@pytest.mark.parametrize("first_swing", ["FL+RR", "FR+RL"])
def test_an_interpolated_gait_replays_in_mujoco(shipped: GaitLibrary, first_swing: str) -> None:
    """Issue 10: a query between grid points, in both mirror senses, replayed on the real
    (not quite symmetric) A1 with its blended torques, within :class:`ReplayTolerance`
    (200 random queries: ``benchmarks/library_replay.py --queries 200``)."""
    from stepstone.trajopt import ReplayTolerance, replay_gait

    l0, l1 = (0.137, 0.052), (0.231, 0.164)
    result = replay_gait(shipped.query_nodes(l0, l1, first_swing=first_swing))
    print(first_swing, result.failures(ReplayTolerance()) or "pass")
    assert result.passed(), result.failures()
    gait = shipped.query(l0, l1, first_swing=first_swing).gait
    assert result.displacement_m == pytest.approx(gait.delta_m, abs=1e-6)


def test_queries_keep_their_step_lengths_and_delta(shipped: GaitLibrary) -> None:
    """Issue 10: between grid points the plain blend's Δ is off (Δ = min + max is not
    multilinear), the corrected query's is exact: its steps are the query's completed
    steps, every foot travels its step lengths, the base ends the cycle Δ ahead, and
    position and velocity stay continuous across phases and cycles."""
    from stepstone.library import complete_steps, cycle_displacement
    from stepstone.library.step_lengths import SWING_LEGS

    rng = np.random.default_rng(3)
    worst_plain = 0.0
    for s in rng.uniform(-0.2, 0.3, (40, 4)):
        l0, l1 = s[:2], s[2:]
        steps = complete_steps(l0, l1)
        delta = cycle_displacement(steps)
        plain = shipped.query(l0, l1, keep_steps=False).gait
        worst_plain = max(worst_plain, abs(plain.delta_m - delta))
        for first in ("FL+RR", "FR+RL"):
            g = shipped.query(l0, l1, first_swing=first).gait
            np.testing.assert_allclose(g.steps, steps, atol=1e-12)
            assert g.delta_m == pytest.approx(delta, abs=1e-12)
            feet = g.footholds_m[:, :, 0]
            # (left, right) swing legs of steps 0, 1: FL + RR first, or its mirror RL + FR
            legs = SWING_LEGS if first == "FL+RR" else (SWING_LEGS[1], SWING_LEGS[0])
            for j in range(4):
                moved = feet[j + 1] - feet[j]
                expect = np.zeros(4)
                for side, leg in enumerate(legs[j % 2]):
                    expect[leg] = g.steps[j, side]
                np.testing.assert_allclose(moved, expect, atol=1e-12)
            start, end = g.evaluate_in_phase(0, 0.0), g.evaluate_in_phase(7, 1.0)
            assert end.p_world[0] - start.p_world[0] == pytest.approx(delta, abs=1e-12)
            np.testing.assert_allclose(end.v_world, start.v_world, atol=1e-9)
            for i in range(7):  # continuous in p and v across phase boundaries
                np.testing.assert_allclose(g.coeffs[i, -1, :6], g.coeffs[i + 1, 0, :6], atol=1e-12)
    print(f"plain blend: worst Δ error {1e3 * worst_plain:.1f} mm")
    assert worst_plain > 0.01  # the correction has something to correct


def test_the_step_correction_leaves_grid_points_alone(shipped: GaitLibrary) -> None:
    key = shipped.grid.key_of((0.1, 0.3), (0.0, 0.2))
    assert key is not None
    stored = shipped.gait(key)
    for keep in (True, False):
        g = shipped.query((0.1, 0.3), (0.0, 0.2), keep_steps=keep).gait
        np.testing.assert_array_equal(g.coeffs, stored.coeffs)
        np.testing.assert_array_equal(g.footholds_m, stored.footholds_m)
