"""Trot schedule: the contact table over a cycle, periodicity, swing phase, horizon."""

from __future__ import annotations

import numpy as np
import pytest

from stepstone.errors import ConfigError
from stepstone.planning.gait_schedule import TrotConfig, TrotSchedule

# The default cycle written out by hand: (start, end, name, contact FR FL RR RL).
HAND_TABLE = [
    (0.00, 0.05, "QS", (1, 1, 1, 1)),
    (0.05, 0.30, "DS_a", (1, 0, 0, 1)),
    (0.30, 0.35, "QS", (1, 1, 1, 1)),
    (0.35, 0.60, "DS_b", (0, 1, 1, 0)),
]


@pytest.fixture
def sched() -> TrotSchedule:
    return TrotSchedule(TrotConfig(ds_duration_s=0.25, qs_duration_s=0.05))


def test_durations(sched: TrotSchedule) -> None:
    assert sched.period_s == pytest.approx(0.6)
    assert sched.stance_duration_s == pytest.approx(0.35)
    assert sched.swing_duration_s == pytest.approx(0.25)


@pytest.mark.parametrize("cycle", [-1, 0, 1, 7])
def test_contact_pattern_over_a_cycle(sched: TrotSchedule, cycle: int) -> None:
    for start, end, name, contact in HAND_TABLE:
        for frac in (0.0, 0.3, 0.99):
            t = cycle * 0.6 + start + frac * (end - start)
            phase = sched.phase_at(t)
            assert phase.name == name
            assert phase.fraction == pytest.approx(frac, abs=1e-6)
            np.testing.assert_array_equal(sched.contact_at(t), np.array(contact, dtype=bool))


def test_periodic(sched: TrotSchedule) -> None:
    rng = np.random.default_rng(0)
    for t in rng.uniform(-1.0, 3.0, size=200):
        for k in (-2, 1, 3):
            np.testing.assert_array_equal(sched.contact_at(t), sched.contact_at(t + k * 0.6))


def test_time_in_contact_matches_the_stance_duration(sched: TrotSchedule) -> None:
    ts = (np.arange(60000) + 0.5) * 1e-5  # one cycle, midpoints of 10 us bins
    contact = np.array([sched.contact_at(t) for t in ts])
    np.testing.assert_allclose(contact.mean(axis=0) * 0.6, 0.35, atol=1e-4)


@pytest.mark.parametrize("leg", range(4))
def test_swing_phase_runs_0_to_1_across_a_swing(sched: TrotSchedule, leg: int) -> None:
    t_lo = sched.next_liftoff_s(0.0, leg)
    t_td = sched.next_touchdown_s(0.0, leg)
    assert t_td - t_lo == pytest.approx(0.25)
    assert t_lo == pytest.approx(0.05 if leg in (1, 2) else 0.35)
    assert sched.swing_phase(t_lo - 1e-4, leg) is None
    assert sched.swing_phase(t_lo, leg) == pytest.approx(0.0)
    ts = np.linspace(t_lo, t_td - 1e-6, 101)
    s = np.array([sched.swing_phase(t, leg) for t in ts], dtype=float)
    assert np.all(np.diff(s) > 0)
    np.testing.assert_allclose(s, (ts - t_lo) / 0.25, atol=1e-9)
    assert s[-1] == pytest.approx(1.0, abs=1e-4)
    assert sched.swing_phase(t_td, leg) is None  # landed
    assert not sched.contact_at(t_lo)[leg]
    assert sched.contact_at(t_td)[leg]


def test_next_events_are_strictly_later(sched: TrotSchedule) -> None:
    rng = np.random.default_rng(1)
    for t in rng.uniform(0.0, 2.0, size=100):
        for leg in range(4):
            td, lo = sched.next_touchdown_s(t, leg), sched.next_liftoff_s(t, leg)
            assert t < td <= t + 0.6 + 1e-9
            assert t < lo <= t + 0.6 + 1e-9
            s = sched.swing_phase(t, leg)
            if s is None:  # stance: lift off first, then land one swing later
                assert td - lo == pytest.approx(0.25)
            else:
                assert td - t == pytest.approx((1.0 - s) * 0.25, abs=1e-9)
    # At a touchdown instant the next touchdown is a period later.
    assert sched.next_touchdown_s(0.30, 1) == pytest.approx(0.90)
    assert sched.next_liftoff_s(0.35, 0) == pytest.approx(0.95)


@pytest.mark.parametrize("frac", [0.0, 0.5])
def test_horizon_contacts_equal_contact_at_sampled_by_hand(
    sched: TrotSchedule, frac: float
) -> None:
    rng = np.random.default_rng(2)
    for t in rng.uniform(0.0, 1.2, size=20):
        rows = sched.horizon_contacts(t, 10, 0.05, sample_fraction=frac)
        assert rows.shape == (10, 4)
        for k in range(10):
            np.testing.assert_array_equal(rows[k], sched.contact_at(t + (k + frac) * 0.05))
    # On phase boundaries the sum t + k dt must not be misread by rounding.
    rows = sched.horizon_contacts(0.0, 12, 0.05)
    expected = [HAND_TABLE[i][3] for i in (0, 1, 1, 1, 1, 1, 2, 3, 3, 3, 3, 3)]
    np.testing.assert_array_equal(rows, np.array(expected, dtype=bool))


def test_zero_qs_is_a_pure_trot() -> None:
    sched = TrotSchedule(TrotConfig(ds_duration_s=0.2, qs_duration_s=0.0))
    assert sched.period_s == pytest.approx(0.4)
    for t in np.linspace(0.0, 0.8, 161):
        assert sched.contact_at(t).sum() == 2
        assert sched.phase_at(t).name in ("DS_a", "DS_b")
    np.testing.assert_array_equal(sched.contact_at(0.0), [True, False, False, True])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"ds_duration_s": 0.01}, "ds_duration_s"),
        ({"ds_duration_s": 1.5}, "ds_duration_s"),
        ({"ds_duration_s": float("nan")}, "ds_duration_s"),
        ({"qs_duration_s": -0.01}, "qs_duration_s"),
        ({"qs_duration_s": 0.6}, "qs_duration_s"),
    ],
)
def test_bad_durations_raise(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        TrotConfig(**kwargs)


def test_bad_arguments_raise(sched: TrotSchedule) -> None:
    with pytest.raises(ConfigError, match="leg"):
        sched.swing_phase(0.1, 4)
    with pytest.raises(ConfigError, match="n_steps"):
        sched.horizon_contacts(0.0, 0, 0.05)
    with pytest.raises(ConfigError, match="dt_s"):
        sched.horizon_contacts(0.0, 5, 0.0)
    with pytest.raises(ConfigError, match="t_s"):
        sched.contact_at(float("inf"))
