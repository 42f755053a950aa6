"""Debounced foot switches: single misreads removed, real changes passed n - 1 samples late."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import StepstoneError
from stepstone.stack.contact_filter import ContactDebounce


def _run(debounce: ContactDebounce, raw: list[list[int]]) -> list[list[int]]:
    return [debounce.filter(np.array(r, dtype=bool)).astype(int).tolist() for r in raw]


def test_a_single_misread_is_removed_and_a_real_change_is_late_by_n_minus_1() -> None:
    d = ContactDebounce(3)
    d.reset(np.array([1, 1, 0, 0], dtype=bool))
    raw = [
        [1, 0, 0, 1],  # FL lifts for one sample, RL lands for one: both misreads
        [1, 1, 0, 0],
        [0, 1, 1, 0],  # FR lifts and RR lands for good
        [0, 1, 1, 0],
        [0, 1, 1, 0],  # the third agreeing sample: taken
        [0, 1, 1, 0],
    ]
    out = _run(d, raw)
    assert out[:4] == [[1, 1, 0, 0]] * 4
    assert out[4:] == [[0, 1, 1, 0]] * 2
    # Misreads that alternate never reach n in a row.
    d.reset(np.zeros(4, dtype=bool))
    assert _run(d, [[1, 0, 0, 0], [0, 0, 0, 0]] * 5) == [[0, 0, 0, 0]] * 10


def test_one_sample_passes_everything_through() -> None:
    d = ContactDebounce(1)
    rng = np.random.default_rng(0)
    raw = rng.random((20, 4)) < 0.5
    d.reset(raw[0])
    for r in raw:
        np.testing.assert_array_equal(d.filter(r), r)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_sample_counts_are_refused(bad: object) -> None:
    with pytest.raises(StepstoneError, match="samples"):
        ContactDebounce(bad)  # type: ignore[arg-type]
