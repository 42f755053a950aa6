"""The continuation plan over the library grid: complete, acyclic, symmetric pairs."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.library import LibraryGrid, complete_steps


def test_paper_grid_plan_solves_or_derives_every_gait_once() -> None:
    grid = LibraryGrid()
    solve, derived = grid.plan()
    assert grid.size == 625
    covered = solve + list(derived.values())
    assert sorted(covered) == sorted(grid.keys())  # each grid point exactly once
    assert len(solve) == 315 and len(derived) == 310
    assert solve[0] == grid.seed == (2, 2, 2, 2)
    # Parents come before their children in the plan (derived gaits arrive with their source).
    available: set[tuple[int, int, int, int]] = set()
    for key in solve:
        parent = grid.parent(key)
        assert parent is None or parent in available, key
        assert parent is None or grid.distance(parent) == grid.distance(key) - 1
        available.add(key)
        if key in derived:
            available.add(derived[key])


def test_partner_is_the_half_cycle_shift_and_an_involution() -> None:
    grid = LibraryGrid()
    for key in grid.keys():
        p = grid.partner(key)
        if p is None:
            continue
        s = grid.steps(key)
        np.testing.assert_allclose(grid.steps(p), s[[2, 3, 0, 1]], atol=1e-12)
        np.testing.assert_allclose(complete_steps(s[2], s[3]), s[[2, 3, 0, 1]], atol=1e-12)
        assert grid.partner(p) == key


def test_uneven_grid_has_no_partners_off_the_grid() -> None:
    grid = LibraryGrid((0.0, 0.05, 0.2))
    solve, derived = grid.plan()
    assert len(solve) + len(derived) == 81
    # (0, 0.05), (0, 0) has Δ = 0.05 and Δ − l0 = (0.05, 0): on the grid;
    # (0.2, 0.05), (0, 0) has Δ = 0.2, Δ − l1 = (0.2, 0.2) on, but Δ − l0 = (0, 0.15) off it.
    assert grid.partner(grid.key_of((0.2, 0.05), (0.0, 0.0))) is None  # type: ignore[arg-type]
    assert grid.partner(grid.key_of((0.0, 0.05), (0.0, 0.0))) is not None  # type: ignore[arg-type]


@pytest.mark.parametrize("text", ["", "0.1,0.0", "a,b", "0,0.5", "nan"])
def test_bad_grids_are_refused(text: str) -> None:
    with pytest.raises(ConfigError):
        LibraryGrid.parse(text)


def test_sub_grid_plan_matches_the_paper_grid_plan() -> None:
    """A sub-grid build takes the same continuation path as the full build, so the check
    suite can rebuild it and compare with the shipped gaits."""
    full, sub = LibraryGrid(), LibraryGrid((0.0, 0.1))
    sub_solve, sub_derived = sub.plan()
    full_solve, full_derived = full.plan()

    def to_full(k: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
        found = full.key_of(*sub.step_lengths(k))
        assert found is not None
        return found

    assert [to_full(k) for k in sub_solve] == [
        k for k in full_solve if k in set(map(to_full, sub.keys()))
    ]
    for k in sub_solve:
        parent = sub.parent(k)
        if parent is None:
            assert to_full(k) == full.seed
        else:
            assert to_full(parent) == full.parent(to_full(k))
    assert {to_full(k): to_full(v) for k, v in sub_derived.items()} == {
        k: v for k, v in full_derived.items() if k in set(map(to_full, sub.keys()))
    }
