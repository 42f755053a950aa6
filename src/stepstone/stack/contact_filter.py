"""Debounced foot switches: a contact reading changes only after it has held for n samples.

A foot switch that misreads single samples (a bouncing contact, electrical noise: the
fault matrix's ``contact_flip``) makes a swinging foot look landed for one control step
— the trot then loads it as a stance foot — and a stance foot look lifted, which drops it
from the filter's state and adds it back a step later at a new position. Requiring
``n`` consecutive agreeing samples before a change removes single misreads at the cost of
``n - 1`` samples of delay on every real touchdown and lift-off (2 ms per sample at the
stack's 500 Hz). ``n = 1`` passes the readings through.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stepstone.errors import ConfigError
from stepstone.sim.types import BoolArray, SensorReadings


class ContactDebounce:
    """Per-foot debouncing of :attr:`SensorReadings.foot_contact` (module docstring)."""

    def __init__(self, samples: int) -> None:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise ConfigError(f"samples={samples!r}: need an integer >= 1")
        self.samples = samples
        self._state: BoolArray | None = None
        self._run = np.zeros(4, dtype=np.int64)  # consecutive samples disagreeing with it

    def reset(self, contact: BoolArray) -> None:
        self._state = np.array(contact, dtype=bool)
        self._run[:] = 0

    def filter(self, contact: BoolArray) -> BoolArray:
        """The debounced (4,) contact for this sample's raw ``contact``."""
        raw = np.asarray(contact, dtype=bool)
        if self._state is None:
            self.reset(raw)
        assert self._state is not None
        differs = raw != self._state
        self._run = np.where(differs, self._run + 1, 0)
        flip = self._run >= self.samples
        self._state = np.where(flip, raw, self._state)
        self._run[flip] = 0
        return self._state.copy()

    def apply(self, readings: SensorReadings) -> SensorReadings:
        """``readings`` with its contacts debounced (the other fields as they are)."""
        if self.samples == 1:
            return readings
        return dataclasses.replace(readings, foot_contact=self.filter(readings.foot_contact))
