"""A configuration as JSON-ready data (:func:`to_dict`) and as dotted-key TOML."""

from __future__ import annotations

import dataclasses
import enum
import json
from pathlib import Path
from typing import Any

from stepstone.errors import ConfigError
from stepstone.overrides.values import field_types, type_name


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
