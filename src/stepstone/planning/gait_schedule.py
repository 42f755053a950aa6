"""The trot's phase schedule: alternating quadruple-support (QS) and double-support (DS).

Agrawal et al. (ICRA 2022, "Hybrid Model of Trotting") model each trotting step as a
QS phase (all four feet down) followed by a DS phase (one diagonal pair down, the other
pair swinging).  One trot cycle here is four phases, in this order::

    index  name   in contact        swinging     duration
    0      QS     FR FL RR RL       -            qs_duration_s
    1      DS_a   FR RL             FL RR        ds_duration_s
    2      QS     FR FL RR RL       -            qs_duration_s
    3      DS_b   FL RR             FR RL        ds_duration_s

Leg order FR, FL, RR, RL (index 0..3).  Time ``t_s`` is measured from the schedule's
start: t = 0 is the beginning of a QS phase (index 0); the schedule repeats with period
``2 (qs + ds)`` and is extended periodically to negative times.  Phases are half-open
intervals ``[start, end)``: at a touchdown instant the leg is already in contact, at a
lift-off instant it is already swinging.  Times within ``TIME_EPS_S`` below a phase
boundary count as on the boundary, so sums like ``t + k dt`` do not flip phase on
rounding.  A QS duration of 0 gives a pure trot (zero-length phases are skipped).

Each leg swings for ``ds`` once per cycle and stands for ``ds + 2 qs``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError, check_fields, check_range

BoolArray = NDArray[np.bool_]

TIME_EPS_S = 1e-9
PHASE_NAMES: tuple[str, str, str, str] = ("QS", "DS_a", "QS", "DS_b")
# PHASE_CONTACTS[phase, leg]: leg in contact during the phase (FR, FL, RR, RL).
PHASE_CONTACTS: BoolArray = np.array(
    [
        [True, True, True, True],  # QS
        [True, False, False, True],  # DS_a: FR + RL down
        [True, True, True, True],  # QS
        [False, True, True, False],  # DS_b: FL + RR down
    ],
    dtype=bool,
)
PHASE_CONTACTS.setflags(write=False)
# The phase in which each leg swings: FR, RL in DS_b (3); FL, RR in DS_a (1).
SWING_PHASE_OF_LEG: tuple[int, int, int, int] = (3, 1, 1, 3)


@dataclass(frozen=True)
class TrotConfig:
    """Phase durations of the trot, s.

    ds_duration_s: each double-support phase (= one leg pair's swing), allowed [0.05, 1.0].
    qs_duration_s: each quadruple-support phase, allowed [0, 0.5] (0: no QS phase).
    """

    ds_duration_s: float = 0.25
    qs_duration_s: float = 0.05

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("ds_duration_s", self.ds_duration_s, 0.05, 1.0)
        check_range("qs_duration_s", self.qs_duration_s, 0.0, 0.5)


class GaitPhase(NamedTuple):
    """Where in the cycle a time falls: phase_index 0..3, its name, fraction in [0, 1)."""

    phase_index: int
    name: str
    fraction: float


def _check_leg(leg: int) -> int:
    if not (isinstance(leg, int | np.integer) and 0 <= int(leg) < 4):
        raise ConfigError(f"leg={leg!r} is out of range: allowed 0..3 (FR, FL, RR, RL)")
    return int(leg)


def _check_time(t_s: float) -> float:
    t = float(t_s)
    if not math.isfinite(t):
        raise ConfigError(f"t_s={t_s!r} must be finite")
    return t


class TrotSchedule:
    """The periodic QS → DS_a → QS → DS_b contact schedule (module docstring)."""

    def __init__(self, config: TrotConfig | None = None) -> None:
        self.config = config or TrotConfig()
        qs, ds = self.config.qs_duration_s, self.config.ds_duration_s
        self._durations = np.array([qs, ds, qs, ds])
        # Phase boundaries within one cycle: starts[i] .. starts[i + 1].
        self._starts = np.concatenate([[0.0], np.cumsum(self._durations)])
        # The same numbers as Python floats: _locate runs several times per control step,
        # where numpy's per-call cost on a 4-element array dominates.
        self._ends_list: list[float] = self._starts[1:].tolist()
        self._starts_list: list[float] = self._starts.tolist()
        self._durations_list: list[float] = self._durations.tolist()

    @property
    def period_s(self) -> float:
        """One full cycle (two trotting steps), s."""
        return float(self._starts[-1])

    @property
    def stance_duration_s(self) -> float:
        """How long each foot stays down per cycle: ds + 2 qs, s."""
        return self.config.ds_duration_s + 2.0 * self.config.qs_duration_s

    @property
    def swing_duration_s(self) -> float:
        """How long each foot swings per cycle: ds, s."""
        return self.config.ds_duration_s

    def _locate(self, t_s: float) -> tuple[int, float]:
        """(phase index, time since the phase began)."""
        t = _check_time(t_s)
        period = self.period_s
        cycle = math.floor((t + TIME_EPS_S) / period)
        tau = t - cycle * period
        # First phase whose end lies beyond tau (zero-length phases are skipped).
        probe = tau + TIME_EPS_S
        idx = sum(1 for end in self._ends_list if end <= probe)  # searchsorted, side="right"
        idx = min(idx, 3)
        return idx, max(0.0, tau - self._starts_list[idx])

    def phase_at(self, t_s: float) -> GaitPhase:
        """Phase index, name and the fraction of it elapsed at ``t_s``."""
        idx, elapsed = self._locate(t_s)
        frac = min(max(elapsed / self._durations_list[idx], 0.0), 1.0)
        return GaitPhase(idx, PHASE_NAMES[idx], frac)

    def contact_at(self, t_s: float) -> BoolArray:
        """(4,) bool: which feet the schedule has in contact at ``t_s``."""
        return PHASE_CONTACTS[self._locate(t_s)[0]].copy()

    def horizon_contacts(
        self, t_s: float, n_steps: int, dt_s: float, sample_fraction: float = 0.0
    ) -> BoolArray:
        """(n_steps, 4) bool: contact during each MPC step k.

        Step k covers ``[t + k dt, t + (k + 1) dt)`` and is sampled at
        ``t + (k + sample_fraction) dt``.  The default 0 samples each step at its start,
        so row 0 is the contact state now (the forces the MPC returns are applied now);
        pass 0.5 to sample at mid-step instead.
        """
        if int(n_steps) != n_steps or n_steps < 1:
            raise ConfigError(f"n_steps={n_steps!r} is out of range: allowed integers >= 1")
        dt = check_range("dt_s", dt_s, 1e-6, 10.0)
        f = check_range("sample_fraction", sample_fraction, 0.0, 1.0)
        t = _check_time(t_s)
        out = np.empty((int(n_steps), 4), dtype=bool)
        for k in range(int(n_steps)):
            out[k] = self.contact_at(t + (k + f) * dt)
        return out

    def swing_phase(self, t_s: float, leg: int) -> float | None:
        """Swing progress of ``leg`` at ``t_s``: 0 at lift-off rising to 1 at touchdown;
        ``None`` while the leg is in stance."""
        leg = _check_leg(leg)
        phase = self.phase_at(t_s)
        if PHASE_CONTACTS[phase.phase_index, leg]:
            return None
        return phase.fraction

    def _next_event(self, t_s: float, offset_s: float) -> float:
        """Smallest ``offset + k period`` strictly after ``t_s`` (beyond the time tolerance)."""
        t = _check_time(t_s)
        period = self.period_s
        k = math.floor((t + TIME_EPS_S - offset_s) / period) + 1
        return offset_s + k * period

    def next_touchdown_s(self, t_s: float, leg: int) -> float:
        """The first time after ``t_s`` at which ``leg`` lands (end of its swing), s."""
        leg = _check_leg(leg)
        return self._next_event(t_s, float(self._starts[SWING_PHASE_OF_LEG[leg] + 1]))

    def next_liftoff_s(self, t_s: float, leg: int) -> float:
        """The first time after ``t_s`` at which ``leg`` lifts off (start of its swing), s."""
        leg = _check_leg(leg)
        return self._next_event(t_s, float(self._starts[SWING_PHASE_OF_LEG[leg]]))
