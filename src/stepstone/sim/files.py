"""Writing result files atomically, with file-system errors that name the path.

Every result file is written under a temporary name beside its final one (a dot, the
stem, ``.partial`` and the same suffix, so that matplotlib and ffmpeg still see the
format) and renamed over the final name (``os.replace``) only once it is complete: an
interrupted or failed write leaves the old file or no file, never half of one.
An :class:`OSError` becomes an :class:`~stepstone.errors.OutputError` that names the path
and what is wrong ("Permission denied", "Not a directory", "No space left on device").
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from stepstone.errors import OutputError

PARTIAL_TAG = ".partial"


def partial_path(path: Path) -> Path:
    """The temporary name a file is written under: ``dir/.stem.partial.suffix``."""
    return path.with_name(f".{path.stem}{PARTIAL_TAG}{path.suffix}")


def is_partial(path: Path) -> bool:
    """Whether ``path`` is a temporary name of :func:`partial_path` (a write cut short)."""
    return path.name.startswith(".") and PARTIAL_TAG in path.name


def os_error(path: Path, exc: OSError, doing: str = "write") -> OutputError:
    """``cannot write PATH: Permission denied`` (the path, the verb, the system's reason)."""
    reason = exc.strerror or type(exc).__name__
    return OutputError(f"cannot {doing} {str(path)!r}: {reason}")


def remove_quietly(path: Path) -> None:
    """Delete ``path`` if it exists (cleanup after a failed write: errors ignored)."""
    with contextlib.suppress(OSError):
        path.unlink()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield the temporary path to write ``path`` under; on leaving the block normally it
    is renamed to ``path`` (replacing an older file), on an exception it is deleted.
    An OSError inside or in the rename is an OutputError naming ``path``."""
    final = Path(path)
    tmp = partial_path(final)
    try:
        yield tmp
        os.replace(tmp, final)
    except OSError as exc:
        remove_quietly(tmp)
        raise os_error(final, exc) from exc
    except BaseException:
        remove_quietly(tmp)
        raise


def write_atomic(path: str | Path, write: Callable[[Path], object]) -> Path:
    """``write(tmp)`` then rename ``tmp`` to ``path`` (:func:`atomic_path`); returns ``path``."""
    with atomic_path(path) as tmp:
        write(tmp)
    return Path(path)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
