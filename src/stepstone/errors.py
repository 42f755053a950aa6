"""One exception hierarchy for the whole stack.

Every error the project raises on purpose is a :class:`StepstoneError`, so a user
can catch one type; the subclasses say which stage complained.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import types
import typing
from typing import Any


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
    v = _real(name, value, finite=False)
    if not (low <= v <= high):  # also false for NaN
        raise ConfigError(f"{name}={_short(value)} is out of range: allowed [{low}, {high}]")
    return v


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise ConfigError."""
    if value not in allowed:
        raise ConfigError(f"{name}={value!r} is not allowed: choose one of {', '.join(allowed)}")
    return value


class OutputError(StepstoneError):
    """A file or folder cannot be written (or read back): the message names the path."""


class SimulationDivergedError(SimulationError):
    """MuJoCo's state blew up (bad acceleration, position or velocity): MuJoCo resets the
    state silently, so the trial cannot go on.  ``t_s`` is the simulated time at which it
    was detected (before MuJoCo's reset)."""

    def __init__(self, message: str, t_s: float) -> None:
        super().__init__(message)
        self.t_s = t_s


# --- value checks shared by every configuration -------------------------------------------


def _short(value: object, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a message stays one readable line)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_real(value: object) -> bool:
    """A real number: int, float or a numpy number, not a bool (nor a string)."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return False
    if isinstance(value, numbers.Real):
        return True
    # a 0-d numeric numpy array (duck-typed: this module does not import numpy)
    return (
        getattr(value, "shape", None) == ()
        and getattr(value, "dtype", None) is not None
        and (
            getattr(value.dtype, "kind", "") in "iuf"  # type: ignore[attr-defined]
        )
    )


def _real(name: str, value: object, finite: bool = True) -> float:
    if not _is_real(value):
        raise ConfigError(f"{name}={_short(value)} is not a number: a real number is required")
    v = float(value)  # type: ignore[arg-type]  # checked to be real just above
    if finite and not math.isfinite(v):
        raise ConfigError(f"{name}={_short(value)} is not allowed: a finite number is required")
    return v


def check_real(name: str, value: object, low: float = -math.inf, high: float = math.inf) -> float:
    """``float(value)`` if ``value`` is a real, finite number (not a bool or a string) in
    ``[low, high]``, else a ConfigError naming ``name``, the value and what is allowed."""
    v = _real(name, value)
    if not (low <= v <= high):
        raise ConfigError(f"{name}={_short(value)} is out of range: allowed [{low}, {high}]")
    return v


def check_int(name: str, value: object, low: int, high: int) -> int:
    """``int(value)`` if ``value`` is an integer (not a bool, not 1.5) in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(
            f"{name}={_short(value)} is not an integer: allowed integers in [{low}, {high}]"
        )
    v = int(value)
    if not (low <= v <= high):
        raise ConfigError(f"{name}={_short(value)} is out of range: allowed [{low}, {high}]")
    return v


def check_vector(
    name: str, value: object, n: int, low: float = -math.inf, high: float = math.inf
) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` real, finite numbers, each in ``[low, high]``."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise ConfigError(f"{name}={_short(value)} is not allowed: {n} numbers are required")
    items = list(typing.cast(typing.Iterable[object], value))
    if len(items) != n:
        raise ConfigError(
            f"{name}={_short(value)} is not allowed: {n} numbers are required, got {len(items)}"
        )
    return tuple(check_real(f"{name}[{i}]", v, low, high) for i, v in enumerate(items))


_HINTS: dict[type, dict[str, Any] | None] = {}


def _field_hints(cls: type) -> dict[str, Any] | None:
    if cls not in _HINTS:
        try:
            hints = typing.get_type_hints(cls)
            _HINTS[cls] = {f.name: hints[f.name] for f in dataclasses.fields(cls)}
        except Exception:  # an annotation that does not resolve: leave it to the class
            _HINTS[cls] = None
    return _HINTS[cls]


def _type_name(tp: Any) -> str:
    """``float``, ``tuple[float, float]``, ``DepthCameraConfig | None``, ``'a' | 'b'``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is type(None):
        return "None"
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in args)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin is tuple:
        return "tuple[" + ", ".join("..." if a is Ellipsis else _type_name(a) for a in args) + "]"
    if isinstance(tp, type):
        return tp.__name__
    return str(tp).replace("typing.", "")


def _matches(value: object, tp: Any) -> tuple[bool, object]:
    """(value is of type ``tp``, the value normalised: a list for a tuple type becomes a
    tuple).  Types it cannot check (Any, arrays, callables, type variables) match."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any or isinstance(tp, typing.TypeVar):
        return True, value
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            ok, matched = _matches(value, arg)
            if ok:
                return True, matched
        return False, value
    if tp is type(None):
        return value is None, value
    if origin is typing.Literal:
        return any(type(value) is type(a) and value == a for a in args), value
    if tp is float:  # a numpy number is stored as a Python one (JSON-safe)
        if not (_is_real(value) and math.isfinite(float(value))):  # type: ignore[arg-type]
            return False, value
        return True, value if type(value) in (int, float) else float(value)  # type: ignore[arg-type]
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            return False, value
        return True, value if type(value) is int else int(value)
    if tp is bool:
        if isinstance(value, bool):
            return True, value
        if type(value).__name__ == "bool_":  # numpy's
            return True, value.__bool__()  # type: ignore[attr-defined]
        return False, value
    if tp is str:
        return isinstance(value, str), value
    if origin is tuple:
        if not isinstance(value, tuple | list):
            return False, value
        if len(args) == 2 and args[1] is Ellipsis:
            kinds = [args[0]] * len(value)
        elif len(args) != len(value):
            return False, value
        else:
            kinds = list(args)
        normal: list[object] = []
        for item, kind in zip(value, kinds, strict=True):
            ok, item = _matches(item, kind)
            if not ok:
                return False, value
            normal.append(item)
        return True, tuple(normal)
    if isinstance(tp, type) and (dataclasses.is_dataclass(tp) or issubclass(tp, enum.Enum)):
        return isinstance(value, tp), value
    return True, value  # arrays, mappings, callables …: the class checks them itself


_FRIENDLY: dict[Any, str] = {
    float: "a real number",
    int: "an integer",
    bool: "True or False",
    str: "a string",
}


def check_fields(obj: object) -> None:
    """Type-check every field of the dataclass instance ``obj`` against its annotation: a
    ``float`` must be a real, finite number (an int will do; not a bool or a string), an
    ``int`` an integer, a ``bool`` a bool, a ``str`` a string, ``tuple[float, float]`` a
    tuple (or list, stored as a tuple) of two such numbers, a nested configuration an
    instance of its class, ``X | None`` either (numpy numbers are stored as Python
    ones).  The first mismatch is a ConfigError naming the field, the value and the
    expected type.  Call it first in ``__post_init__``; the ranges are the class's to
    check."""
    hints = _field_hints(type(obj))
    if hints is None:
        return
    for name, tp in hints.items():
        value = getattr(obj, name)
        ok, normal = _matches(value, tp)
        if not ok:
            what = _FRIENDLY.get(tp) or _type_name(tp)
            if tp is float and _is_real(value):
                what = "a finite number"
            elif "float" in what:
                what += " (float: a finite number)"
            raise ConfigError(f"{name}={_short(value)} is not allowed: expected {what}")
        if normal is not value:
            object.__setattr__(obj, name, normal)
