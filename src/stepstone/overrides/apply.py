"""Overrides by dotted path applied to a configuration; ``--set`` items and JSON/TOML
files as overrides."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from stepstone.errors import ConfigError
from stepstone.overrides.values import coerce, field_types, unknown_field

T = TypeVar("T")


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
            raise unknown_field(path, name, cls)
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
