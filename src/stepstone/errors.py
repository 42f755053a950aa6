"""One exception hierarchy for the whole stack.

Every error the project raises on purpose is a :class:`StepstoneError`, so a user
can catch one type; the subclasses say which stage complained.
"""

from __future__ import annotations


class StepstoneError(Exception):
    """Root of every error stepstone raises on purpose."""


class ConfigError(StepstoneError, ValueError):
    """A configuration value is missing, malformed or out of its allowed range."""


class SensorError(StepstoneError):
    """A sensor reading is malformed (wrong shape, NaN, out of range)."""


class SimulationError(StepstoneError):
    """The simulation diverged or was used out of order."""


class LibraryFileError(StepstoneError):
    """A gait-library file is missing, corrupted, of another format version or model."""


def check_range(name: str, value: float, low: float, high: float) -> float:
    """Return ``value`` if ``low <= value <= high`` (and finite), else raise ConfigError.

    The message names the parameter, the value and the allowed range, so a user
    knows what to change without reading the source.
    """
    v = float(value)
    if not (low <= v <= high):  # also false for NaN
        raise ConfigError(f"{name}={value!r} is out of range: allowed [{low}, {high}]")
    return v


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise ConfigError."""
    if value not in allowed:
        raise ConfigError(f"{name}={value!r} is not allowed: choose one of {', '.join(allowed)}")
    return value
