"""A resumable result store: one file per finished item, and a manifest of what it is for.

Layout of a store in ``folder``::

    folder/manifest.json       the configuration the results were made for (JSON)
    folder/<items>/<key><ext>  one finished item each, written by a :class:`Codec`
    folder/runs.json           a log of the runs that added items (optional, by the caller)

Every file is written atomically — to a temporary name in the same folder, flushed to
disk, then renamed over the final name with :func:`os.replace` — so a run killed at any
moment (SIGTERM, a crash, a power cut) leaves each item either complete or absent, and a
run started again with the same folder recomputes exactly the missing items.

Opening a store whose ``manifest.json`` differs from the configuration asked for raises
:class:`ManifestMismatchError`, naming each differing field with both values: results
made for another configuration are never mixed in.

**An unreadable item file is an error, not a silent recompute.**  Since writes are
atomic, no interrupted run leaves a truncated file; one that does not load was changed
from outside (a disk fault, a partial copy, an edit), and recomputing it quietly would
hide that.  :meth:`ResultStore.load` raises :class:`CorruptResultError` naming the file
and saying to delete it; the next run then recomputes that item (and only that one).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any, Generic, Protocol, TypeVar

from stepstone.errors import ConfigError, StepstoneError

R = TypeVar("R")
MANIFEST = "manifest.json"
RUNS = "runs.json"
_KEY = re.compile(r"[A-Za-z0-9_+=,-][A-Za-z0-9_.+=,-]*")
_TMP = ".tmp"


class ResultStoreError(StepstoneError):
    """A result store cannot be used as asked."""


class ManifestMismatchError(ResultStoreError, ConfigError):
    """The store was made for another configuration (the message names what differs)."""


class CorruptResultError(ResultStoreError):
    """A file of the store does not load (the message names it and what to do)."""


class Codec(Protocol[R]):
    """How one item is written to and read from a file (``suffix`` its extension)."""

    suffix: str

    def dump(self, value: R, f: IO[bytes]) -> None:
        """Write ``value`` to the open binary file ``f``."""

    def load(self, f: IO[bytes], key: str) -> R:
        """Read the item stored under ``key`` from ``f`` (raise anything if it is bad)."""


class JsonCodec:
    """Items as JSON documents (dicts, lists, numbers, strings), ``.json``."""

    suffix = ".json"

    def dump(self, value: Any, f: IO[bytes]) -> None:
        f.write(json.dumps(value, indent=1, allow_nan=True).encode())

    def load(self, f: IO[bytes], key: str) -> Any:
        return json.loads(f.read())


def write_atomic(path: Path, write: Any) -> None:
    """Call ``write(f)`` on a temporary file beside ``path``, then rename it to ``path``."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}{_TMP}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _normal(value: object) -> Any:
    """``value`` as it reads back from JSON (tuples become lists, keys strings)."""
    return json.loads(json.dumps(value))


def _short(value: object, n: int = 60) -> str:
    text = "missing" if value is _MISSING else json.dumps(value)
    return text if len(text) <= n else text[: n - 1] + "…"


_MISSING = object()


def manifest_diff(have: object, want: object, prefix: str = "") -> list[str]:
    """``"a.b (there X, here Y)"`` for each field where the two JSON values differ."""
    if isinstance(have, dict) and isinstance(want, dict):
        out = []
        for k in sorted(set(have) | set(want)):
            sub = f"{prefix}.{k}" if prefix else str(k)
            out += manifest_diff(have.get(k, _MISSING), want.get(k, _MISSING), sub)
        return out
    if have == want:
        return []
    return [f"{prefix or 'manifest'} (there {_short(have)}, here {_short(want)})"]


class ResultStore(Generic[R]):
    """One file per finished item under ``folder/items``, for the configuration
    ``manifest`` (module docstring).  ``what`` names the store in messages (e.g. "build
    cache"), ``hint`` tells the user what to do about a mismatch."""

    def __init__(
        self,
        folder: Path,
        manifest: Mapping[str, object],
        codec: Codec[R],
        items: str = "items",
        what: str = "result store",
        hint: str = "use another folder, or delete this one to start afresh",
    ) -> None:
        self.folder, self.codec, self.what = Path(folder), codec, what
        self.items = self.folder / items
        self.manifest: dict[str, Any] = _normal(dict(manifest))
        path = self.folder / MANIFEST
        if path.exists():
            try:
                have = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise CorruptResultError(f"{what} manifest {path} is unreadable: {exc}") from exc
            diff = manifest_diff(have, self.manifest)
            if diff:
                raise ManifestMismatchError(
                    f"{what} {self.folder} was made for another {'; '.join(diff)}; {hint}"
                )
            self.items.mkdir(parents=True, exist_ok=True)
            return
        if self.items.is_dir() and self.keys():
            raise CorruptResultError(
                f"{what} {self.folder} holds results but no {MANIFEST}, so what they were "
                f"made for is unknown; {hint}"
            )
        self.items.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.manifest, indent=1).encode()
        write_atomic(path, lambda f: f.write(text))

    def path(self, key: str) -> Path:
        """The file of item ``key`` (letters, digits, ``_ . + - = ,``; not starting with ``.``)."""
        if not isinstance(key, str) or not _KEY.fullmatch(key):
            raise ConfigError(
                f"item key {key!r}: need letters, digits and _ . + - = , (not first: .)"
            )
        return self.items / f"{key}{self.codec.suffix}"

    def __contains__(self, key: str) -> bool:
        return self.path(key).exists()

    def keys(self) -> list[str]:
        """Keys of the finished items, sorted."""
        n = len(self.codec.suffix)
        return sorted(
            p.name[:-n] for p in self.items.glob(f"*{self.codec.suffix}") if _KEY.fullmatch(p.name)
        )

    def load(self, key: str) -> R | None:
        """The stored item, or None if it has not been finished."""
        path = self.path(key)
        try:
            with open(path, "rb") as f:
                return self.codec.load(f, key)
        except FileNotFoundError:
            return None
        except Exception as exc:  # a codec may raise anything on a bad file
            raise CorruptResultError(
                f"{self.what} file {path} is unreadable ({type(exc).__name__}: {exc}); "
                "delete it and run again to recompute that item"
            ) from exc

    def save(self, key: str, value: R) -> None:
        """Store a finished item (atomically: a crash leaves the old file or none)."""
        write_atomic(self.path(key), lambda f: self.codec.dump(value, f))

    def runs(self) -> list[dict[str, Any]]:
        """The log of runs on this store (``runs.json``), oldest first."""
        path = self.folder / RUNS
        if not path.exists():
            return []
        try:
            runs: list[dict[str, Any]] = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise CorruptResultError(f"{self.what} log {path} is unreadable: {exc}") from exc
        return runs

    def log_run(self, run: Mapping[str, object]) -> list[dict[str, Any]]:
        """Append one run to ``runs.json``; returns the whole log."""
        runs = [*self.runs(), _normal(dict(run))]
        text = json.dumps(runs, indent=1).encode()
        write_atomic(self.folder / RUNS, lambda f: f.write(text))
        return runs
