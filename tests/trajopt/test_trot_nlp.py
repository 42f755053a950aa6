"""Two-step-periodic gait NLP: solves, physical constraints checked independently, warm start."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.library import complete_steps, mirror_step_lengths
from stepstone.library.step_lengths import (
    SWING_LEGS,
    check_steps,
    cycle_displacement,
    foot_displacements,
    mirror_steps_shifted,
)
from stepstone.robot import a1
from stepstone.trajopt import GaitSolution, TrotNlp
from tests.trajopt.conftest import SolvedGaits

TOL = 1e-6
R = a1.FOOT_RADIUS_M


def test_step_length_convention() -> None:
    steps = complete_steps((0.1, 0.0), (0.2, 0.1))
    # Δ = min + max = 0.2; completing steps mirror the given ones inside [min, max].
    np.testing.assert_allclose(steps, [[0.1, 0.0], [0.2, 0.1], [0.1, 0.2], [0.0, 0.1]])
    np.testing.assert_allclose(foot_displacements(steps), [0.2] * 4)
    assert cycle_displacement(steps) == pytest.approx(0.2)
    assert SWING_LEGS == ((1, 2), (3, 0))  # step 0: FL (left), RR (right); step 1: RL, FR
    np.testing.assert_allclose(complete_steps((0.1, 0.1), (0.1, 0.1)), np.full((4, 2), 0.1))
    l0m, l1m = mirror_step_lengths((0.1, 0.0), (0.2, 0.1))
    np.testing.assert_allclose(np.stack([l0m, l1m]), [[0.0, 0.1], [0.1, 0.2]])
    np.testing.assert_allclose(mirror_steps_shifted(steps)[0], [0.1, 0.2])
    with pytest.raises(ConfigError):
        check_steps([[0.1, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])  # feet drift apart
    with pytest.raises(ConfigError):
        complete_steps((0.1,), (0.0, 0.0))


def check_gait(nlp: TrotNlp, sol: GaitSolution) -> None:
    """Every physical requirement, recomputed from the solution's node values."""
    assert sol.status == "Solve_Succeeded", sol.status
    assert sol.max_violation <= TOL
    phases, _ = nlp.trajectory(sol.x)
    cfg, model = nlp.config, nlp.model
    assert max(np.abs(ph.tau).max() for ph in phases) <= cfg.torque_limit_nm + TOL
    for ph in phases:
        lam = ph.lam[:, list(ph.contacts), :]
        assert lam[..., 2].min() >= -TOL
        assert (np.hypot(lam[..., 0], lam[..., 1]) <= cfg.mu * lam[..., 2] + TOL).all()
        lo, hi = a1.JOINT_RANGES_RAD[:, 0], a1.JOINT_RANGES_RAD[:, 1]
        assert ((ph.q[:, 6:] >= lo - TOL) & (ph.q[:, 6:] <= hi + TOL)).all()
    delta = cycle_displacement(sol.steps)
    # Two-step periodicity: QS0 starts where DS3 ends, shifted by Δ, with the impact's q̇⁺.
    q_end, dq_end = phases[7].q[-1], phases[7].dq[-1]
    np.testing.assert_allclose(phases[0].q[0], q_end - delta * np.eye(18)[0], atol=TOL)
    dq_plus, _ = model.impact_map(q_end, dq_end)
    np.testing.assert_allclose(phases[0].dq[0], dq_plus, atol=1e-5)
    for j, ph in enumerate(phases[1::2]):
        feet = np.array([np.array(model.dynamics.foot_positions(q)) for q in ph.q])  # N, 3, 4
        for leg in ph.contacts:  # stance feet stay on their footholds
            assert np.abs(feet[:, :, leg] - feet[0, :, leg]).max() <= TOL
        for side, leg in enumerate(SWING_LEGS[j % 2]):
            z = feet[:, 2, leg] - R
            assert z[len(z) // 2] >= cfg.clearance_m - TOL
            assert z[1:-1].min() >= -TOL and abs(z[-1]) <= TOL
            step = feet[-1, 0, leg] - feet[0, 0, leg]
            assert step == pytest.approx(sol.steps[j, side], abs=TOL)
            assert abs(feet[-1, 1, leg] - feet[0, 1, leg]) <= TOL
            v_z = (np.array(model.jacobians(ph.q[-1])) @ ph.dq[-1])[3 * leg + 2]
            assert -cfg.touchdown_speed_mps[1] - TOL <= v_z <= -cfg.touchdown_speed_mps[0] + TOL


@pytest.mark.parametrize("name", ["in_place", "stepping"])
def test_gait_solves_and_satisfies_constraints(solved: SolvedGaits, name: str) -> None:
    sol = solved[name]
    print(f"{name}: {sol.iterations} iterations, {sol.wall_time_s:.2f} s, J = {sol.objective:.3f}")
    assert sol.success, sol.status
    check_gait(solved.nlp, sol)  # asserts every constraint independently of the NLP


def test_step_lengths_move_the_named_feet(solved: SolvedGaits) -> None:
    """l0 = (0.1, 0): FL moves 0.1 and RR stays in step 0; l1 = (0.1, 0.1): RL, FR move 0.1."""
    sol = solved["neighbour"]
    check_gait(solved.nlp, sol)
    phases, _ = solved.nlp.trajectory(sol.x)
    fp = solved.nlp.model.dynamics.foot_positions
    for j, moved in ((0, {1: 0.1, 2: 0.0}), (1, {3: 0.1, 0: 0.1})):
        ds = phases[2 * j + 1]
        start, end = np.array(fp(ds.q[0])), np.array(fp(ds.q[-1]))
        for leg, dx in moved.items():
            assert end[0, leg] - start[0, leg] == pytest.approx(dx, abs=TOL)


def test_warm_start_with_multipliers_needs_fewer_iterations(solved: SolvedGaits) -> None:
    cold = solved["neighbour"]
    warm = solved.nlp.solve((0.1, 0.0), (0.1, 0.1), warm_start=solved["stepping"])
    print(
        f"neighbour gait: cold {cold.iterations} iterations ({cold.wall_time_s:.2f} s), "
        f"warm from the stepping gait {warm.iterations} iterations ({warm.wall_time_s:.2f} s)"
    )
    assert warm.success and warm.max_violation <= TOL
    assert warm.iterations < cold.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-2)


def test_warm_start_from_another_nlp_is_rejected(solved: SolvedGaits) -> None:
    bad = GaitSolution(np.zeros((4, 2)), np.zeros(3), np.zeros(3), np.zeros(3), "", 0, 0, 0, 0)
    with pytest.raises(ConfigError):
        solved.nlp.solve((0.0, 0.0), (0.0, 0.0), warm_start=bad)
