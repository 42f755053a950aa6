"""Which code produced a figure: a short hash of the installed stepstone sources."""

from __future__ import annotations

import hashlib
from pathlib import Path


def source_fingerprint() -> str:
    """A 12-hex-digit hash of every ``*.py`` under the stepstone package (path + bytes).

    Benchmarks print it beside their figures and warn if it changes during a run.
    """
    root = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]
