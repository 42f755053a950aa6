"""stepstone.geometry is the bottom layer: its modules import numpy, stepstone.errors and
a few standard-library modules only (read from the source, nothing is imported)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import stepstone.geometry

ALLOWED = {"__future__", "collections.abc", "math", "typing", "numpy", "numpy.typing"}
ALLOWED |= {"stepstone.errors"}
MODULES = sorted(Path(stepstone.geometry.__file__).parent.glob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_geometry_imports_only_numpy_errors_and_stdlib(path: Path) -> None:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            found.add(node.module or "")
    bad = {m for m in found if m not in ALLOWED and not m.startswith("stepstone.geometry")}
    assert not bad, f"{path.name} imports {sorted(bad)}"
    assert len(MODULES) >= 6
