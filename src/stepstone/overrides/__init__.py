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

Modules: ``values`` (field types, parsing and checking a value, ``from_dict``), ``apply``
(overrides by path, ``--set`` items, files), ``dump`` (``to_dict``, TOML).  Standard
library and :mod:`stepstone.errors` only.
"""

from stepstone.overrides.apply import apply_overrides, load_overrides_file, parse_assignments
from stepstone.overrides.dump import leaf_fields, to_dict, to_toml
from stepstone.overrides.values import coerce, field_types, from_dict, type_name

__all__ = [
    "apply_overrides",
    "coerce",
    "field_types",
    "from_dict",
    "leaf_fields",
    "load_overrides_file",
    "parse_assignments",
    "to_dict",
    "to_toml",
    "type_name",
]
