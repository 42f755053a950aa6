"""Field types of a configuration dataclass and values parsed or checked against them;
:func:`from_dict` builds a dataclass from a table of such values."""

from __future__ import annotations

import dataclasses
import enum
import json
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from stepstone.errors import ConfigError

T = TypeVar("T")

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")
_NONE = ("none", "null")


def _is_dataclass_type(tp: object) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def field_types(cls: type) -> dict[str, Any]:
    """The resolved type of each field of dataclass ``cls``, in declaration order."""
    try:
        hints = typing.get_type_hints(cls)
    except Exception as exc:  # an annotation that does not resolve
        raise ConfigError(f"cannot read the field types of {cls.__name__}: {exc}") from exc
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def type_name(tp: Any) -> str:
    """A short readable name of a field type: ``int``, ``tuple[float, ...]``, ``'a' | 'b'``."""
    if typing.get_origin(tp) is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(tp))
    if isinstance(tp, type) and not typing.get_args(tp):
        return tp.__name__
    return str(tp).replace("typing.", "").replace("NoneType", "None")


def unknown_field(path: str, name: str, cls: type) -> ConfigError:
    valid = ", ".join(f.name for f in dataclasses.fields(cls))
    where = f"{path}.{name}" if path else name
    return ConfigError(f"unknown field {where!r} of {cls.__name__}: valid fields are {valid}")


def _bad(path: str, value: object, tp: Any, why: str = "") -> ConfigError:
    tail = f" ({why})" if why else ""
    return ConfigError(f"{path}={value!r} is not a valid value: expected {type_name(tp)}{tail}")


def _split_sequence(text: str) -> list[str]:
    s = text.strip()
    if len(s) >= 2 and (s[0], s[-1]) in (("[", "]"), ("(", ")")):
        s = s[1:-1]
    items = [item.strip() for item in s.split(",")]
    if items and items[-1] == "":  # a trailing comma, or an empty sequence
        items.pop()
    return [item[1:-1] if item[:1] == item[-1:] and item[:1] in "'\"" else item for item in items]


def coerce(value: object, tp: Any, path: str) -> Any:
    """``value`` as a value of type ``tp`` (a string is parsed), or a ConfigError naming
    ``path``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None or (isinstance(value, str) and value.strip().lower() in _NONE):
            if type(None) in args:
                return None
            raise _bad(path, value, tp)
        for arg in (a for a in args if a is not type(None)):
            try:
                return coerce(value, arg, path)
            except ConfigError:
                pass
        raise _bad(path, value, tp)
    if origin is typing.Literal:
        for option in args:
            if type(value) is type(option) and value == option:
                return option
            if isinstance(value, str) and not isinstance(option, str) and value == str(option):
                return option
        raise _bad(path, value, tp)
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
            return value.strip().lower() in _TRUE
        raise _bad(path, value, tp, "true or false")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, str):
            try:
                return int(value.strip())
            except ValueError:
                pass
        raise _bad(path, value, tp)
    if tp is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value.strip())
            except ValueError:
                pass
        raise _bad(path, value, tp)
    if tp is str:
        if isinstance(value, str):
            return value
        raise _bad(path, value, tp)
    if origin is tuple:
        items: list[Any]
        if isinstance(value, str):
            items = _split_sequence(value)
        elif isinstance(value, list | tuple):
            items = list(value)
        else:
            raise _bad(path, value, tp)
        if len(args) == 2 and args[1] is Ellipsis:
            kinds = [args[0]] * len(items)
        elif len(args) != len(items):
            raise _bad(path, value, tp, f"{len(args)} entries, got {len(items)}")
        else:
            kinds = list(args)
        return tuple(
            coerce(v, k, f"{path}[{i}]") for i, (v, k) in enumerate(zip(items, kinds, strict=True))
        )
    if _is_dataclass_type(tp):
        if isinstance(value, str):
            try:
                value = json.loads(value)
            except json.JSONDecodeError:
                pass
        if isinstance(value, Mapping):
            return from_dict(tp, value, path)
        raise _bad(path, value, tp, "a table of its fields")
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            raise _bad(path, value, tp, "one of " + ", ".join(repr(m.value) for m in tp)) from None
    raise ConfigError(f"{path} has type {type_name(tp)}, which cannot be set from text or a file")


def from_dict(cls: type[T], data: Mapping[str, Any], path: str = "") -> T:
    """A ``cls`` from :func:`to_dict`'s output; a missing field takes its default."""
    if not _is_dataclass_type(cls):
        raise ConfigError(f"from_dict builds a dataclass, not {cls!r}")
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path or cls.__name__} must be a table of fields, got {data!r}")
    kinds = field_types(cls)
    kwargs = {}
    for name, value in data.items():
        if name not in kinds:
            raise unknown_field(path, name, cls)
        kwargs[name] = coerce(value, kinds[name], f"{path}.{name}" if path else name)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}" if path else str(exc)) from None
    except TypeError as exc:  # a required field is missing
        raise ConfigError(f"{path or cls.__name__}: {exc}") from None
