"""Half-cycle shift: γ(Δ − l0, Δ − l1) derived from γ(l0, l1) is a KKT point of its NLP."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.library import complete_steps
from tests.trajopt.conftest import SolvedGaits


def test_shifted_solution_solves_its_own_problem(solved: SolvedGaits) -> None:
    nlp, sol = solved.nlp, solved["neighbour"]  # l0 = (0.1, 0.0), l1 = (0.1, 0.1)
    sh = nlp.shifted(sol)
    s = sol.steps
    np.testing.assert_allclose(sh.steps, complete_steps(s[2], s[3]), atol=1e-12)
    assert not np.allclose(sh.steps, s)
    assert sh.max_violation <= 1e-6
    assert sh.objective == pytest.approx(sol.objective, rel=1e-9)
    # The test can fail: the unshifted solution violates the shifted problem.
    assert nlp.max_violation(sol.x, sh.steps) > 1e-3
    # Primal point and multipliers are a KKT point: IPOPT warm-started there stops at once
    # and moves nowhere.
    again = nlp.solve_steps(sh.steps, warm_start=sh)
    print(f"warm start from the shifted solution: {again.iterations} iterations")
    assert again.success and again.iterations <= 3
    assert np.abs(again.x - sh.x).max() < 1e-3
    assert again.objective == pytest.approx(sol.objective, rel=1e-6)


def test_shifting_twice_is_the_identity(solved: SolvedGaits) -> None:
    nlp, sol = solved.nlp, solved["neighbour"]
    back = nlp.shifted(nlp.shifted(sol))
    np.testing.assert_allclose(back.steps, sol.steps, atol=1e-12)
    np.testing.assert_allclose(back.x, sol.x, atol=1e-12)
    np.testing.assert_allclose(back.lam_g, sol.lam_g)
    np.testing.assert_allclose(back.lam_x, sol.lam_x)
