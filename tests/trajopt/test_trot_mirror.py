"""Left–right mirror: a mirrored solution solves the mirrored NLP; the gait mirror agrees."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.library import mirror_gait
from stepstone.library.step_lengths import cycle_displacement, mirror_steps_shifted
from stepstone.trajopt import mirror_solution
from tests.trajopt.conftest import SolvedGaits


def test_mirrored_solution_satisfies_the_mirrored_problem(solved: SolvedGaits) -> None:
    nlp, sol = solved.nlp, solved["neighbour"]  # l0 = (0.1, 0.0): left and right differ
    assert not np.allclose(sol.steps, sol.steps[:, ::-1])
    x_m, steps_m = mirror_solution(nlp.layout, sol.x, sol.steps)
    np.testing.assert_allclose(steps_m, mirror_steps_shifted(sol.steps))
    viol = nlp.violations(x_m, steps_m)
    print(
        "largest violations of the mirrored solution:",
        sorted(viol.items(), key=lambda kv: -kv[1])[:3],
    )
    assert max(viol.values()) <= 1e-6
    assert nlp.objective_value(x_m, steps_m) == pytest.approx(sol.objective, rel=1e-9)
    # The test can fail: the unmirrored solution does not solve the mirrored problem.
    assert nlp.max_violation(sol.x, steps_m) > 1e-3


def test_mirror_gait_matches_the_gait_of_the_mirrored_solution(solved: SolvedGaits) -> None:
    nlp, sol = solved.nlp, solved["neighbour"]
    gait_m = mirror_gait(nlp.gait(sol))
    x_m, steps_m = mirror_solution(nlp.layout, sol.x, sol.steps)
    shifted = nlp.gait_from_x(x_m, steps_m)
    np.testing.assert_allclose(gait_m.steps[[1, 2, 3, 0]], shifted.steps)
    assert gait_m.ds_stance == ((1, 2), (0, 3), (1, 2), (0, 3))
    assert shifted.ds_stance == ((0, 3), (1, 2), (0, 3), (1, 2))
    x_start = sol.x[nlp.layout.phases[2].q[0, 0]]
    delta = cycle_displacement(sol.steps)
    for i in range(8):
        j = (i + 2) % 8
        expect = gait_m.coeffs[j].copy()
        expect[:, 0] += (delta if j < 2 else 0.0) - x_start
        np.testing.assert_allclose(shifted.coeffs[i], expect, atol=1e-9)
    np.testing.assert_allclose(shifted.durations_s, np.roll(gait_m.durations_s, -2))
