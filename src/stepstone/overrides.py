"""Field overrides of nested frozen dataclasses by dotted path, and their dict round trip.

A configuration is a frozen dataclass whose fields are ``int``, ``float``, ``bool``,
``str``, ``tuple[T, ...]`` / ``tuple[T1, T2]``, ``Literal[...]``, ``X | None`` or another
such dataclass.  :func:`apply_overrides` sets fields by path (``mpc_config.horizon``):
a ``str`` value (``--set KEY=VALUE``) is parsed by the field's type, any other value (from
a JSON or TOML file, :func:`load_overrides_file`) is checked against it, and a mapping sets
the fields of a nested dataclass.  Each dataclass is rebuilt once with all its changes, so
its own ``__post_init__`` validation runs on the result.  Every mistake is a
:class:`~stepstone.errors.ConfigError` naming the field: an unknown field lists the valid
ones at its level; a bad value says the value and the type expected.

:func:`to_dict` / :func:`from_dict` turn a configuration into JSON-ready data and back
(``from_dict(type(c), to_dict(c)) == c``); :func:`to_toml` writes it as dotted-key TOML
that :func:`load_overrides_file` reads back.

String syntax: booleans ``true``/``false`` (also ``yes``/``no``, ``on``/``off``,
``1``/``0``); tuples ``1,2,3`` or ``[1, 2, 3]``; ``none`` (or ``null``) for a field that
may be ``None``; a nested dataclass as a JSON object (``{"vx_mps": 0.3}``).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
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


def _unknown(path: str, name: str, cls: type) -> ConfigError:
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


def _rebuild(obj: Any, changes: dict[str, Any], path: str) -> Any:
    """``dataclasses.replace(obj, **changes)``, its validation error prefixed by ``path``."""
    if not changes:
        return obj
    try:
        return dataclasses.replace(obj, **changes)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}" if path else str(exc)) from None


def _tree(overrides: Mapping[str, object]) -> dict[str, Any]:
    """Dotted keys (and nested mappings) as one nested dict; a clash is a ConfigError."""
    tree: dict[str, Any] = {}
    for key, value in overrides.items():
        parts = str(key).strip().split(".")
        if not all(parts):
            raise ConfigError(f"override key {key!r} is malformed: expected a dotted field path")
        node = tree
        for i, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"{'.'.join(parts[: i + 1])} is set both whole and by field")
            node = child
        leaf = parts[-1]
        if isinstance(value, Mapping):
            sub = _tree(value)
            old = node.setdefault(leaf, {})
            if not isinstance(old, dict):
                raise ConfigError(f"{'.'.join(parts)} is set both whole and by field")
            old.update(sub)
        else:
            if isinstance(node.get(leaf), dict):
                raise ConfigError(f"{'.'.join(parts)} is set both whole and by field")
            node[leaf] = value
    return tree


def _apply(obj: Any, tree: Mapping[str, Any], path: str) -> Any:
    cls = type(obj)
    kinds = field_types(cls)
    changes: dict[str, Any] = {}
    for name, value in tree.items():
        where = f"{path}.{name}" if path else name
        if name not in kinds:
            raise _unknown(path, name, cls)
        current = getattr(obj, name)
        if isinstance(value, str) and dataclasses.is_dataclass(current):
            try:  # a nested dataclass given as a JSON object sets those of its fields
                parsed = json.loads(value)
            except json.JSONDecodeError:
                parsed = None
            value = _tree(parsed) if isinstance(parsed, Mapping) else value
        if isinstance(value, dict) and dataclasses.is_dataclass(current):
            changes[name] = _apply(current, value, where)
        else:
            changes[name] = coerce(value, kinds[name], where)
    return _rebuild(obj, changes, path)


def apply_overrides(config: T, overrides: Mapping[str, object]) -> T:
    """A copy of dataclass ``config`` with the fields at the (dotted) keys set to the values."""
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise ConfigError(f"overrides apply to a dataclass instance, not {config!r}")
    result: T = _apply(config, _tree(overrides), "")
    return result


def parse_assignments(items: Iterable[str]) -> dict[str, str]:
    """``["a.b=1", "c=x"]`` -> ``{"a.b": "1", "c": "x"}`` (a later key wins)."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set expects KEY=VALUE (e.g. mpc_config.horizon=12), got {item!r}")
        out[key.strip()] = value.strip()
    return out


def load_overrides_file(path: str | Path) -> dict[str, Any]:
    """The table of a ``.json`` or ``.toml`` file (nested tables or dotted keys)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".json", ".toml"):
        raise ConfigError(f"config file {str(p)!r}: expected a .json or .toml file")
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"config file {str(p)!r} cannot be read: {exc.strerror}") from None
    try:
        data = json.loads(text) if suffix == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"config file {str(p)!r} is not valid {suffix[1:]}: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(p)!r} must hold a table of fields")
    return data


def to_dict(config: object) -> dict[str, Any]:
    """Every field of dataclass ``config``, nested dataclasses as dicts, tuples as lists."""
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise ConfigError(f"to_dict takes a dataclass instance, not {config!r}")
    return {f.name: _plain(getattr(config, f.name)) for f in dataclasses.fields(config)}


def _plain(value: object) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_dict(value)
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, Path):
        return str(value)
    return value


def from_dict(cls: type[T], data: Mapping[str, Any], path: str = "") -> T:
    """A ``cls`` from :func:`to_dict`'s output; a missing field takes its default."""
    if not _is_dataclass_type(cls):
        raise ConfigError(f"from_dict builds a dataclass, not {cls!r}")
    kinds = field_types(cls)
    kwargs = {}
    for name, value in data.items():
        if name not in kinds:
            raise _unknown(path, name, cls)
        kwargs[name] = coerce(value, kinds[name], f"{path}.{name}" if path else name)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}" if path else str(exc)) from None
    except TypeError as exc:  # a required field is missing
        raise ConfigError(f"{path or cls.__name__}: {exc}") from None


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def leaf_fields(config: object, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """(dotted path, type, value) of every non-dataclass field of ``config``, depth first."""
    out: list[tuple[str, Any, Any]] = []
    for name, tp in field_types(type(config)).items():
        value, path = getattr(config, name), f"{prefix}{name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out += leaf_fields(value, f"{path}.")
        else:
            out.append((path, tp, value))
    return out


def to_toml(config: object) -> str:
    """``config`` as dotted-key TOML, one field a line with its type as a comment; a ``None``
    field (TOML has no null) is a commented line."""
    rows = []
    for path, tp, value in leaf_fields(config):
        line = f"# {path} = none" if value is None else f"{path} = {_toml_value(_plain(value))}"
        rows.append((line, type_name(tp)))
    width = max((len(line) for line, _ in rows if len(line) <= 48), default=0)
    return "".join(f"{line:<{width}}  # {kind}\n" for line, kind in rows)
