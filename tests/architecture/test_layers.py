"""The package layering of ``stepstone/__init__.py``: no module imports a package above its own.

Imports are read from the source with :mod:`ast` (nothing is imported), so a lazy import
inside a function counts as much as one at the top of a module.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import stepstone
from stepstone import LAYERS

SRC = Path(stepstone.__file__).parent
LAYER = {name: i for i, layer in enumerate(LAYERS) for name in layer}
# The exception hierarchy: every module may raise it, its bottom-layer peers (geometry,
# overrides, …) included; ``errors`` itself imports nothing of stepstone.
EVERYWHERE = ("errors",)


def module_name(path: Path) -> tuple[str, bool]:
    """('stepstone.control.gvmpc', False) for src/stepstone/control/gvmpc.py; packages True."""
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def package_of(module: str) -> str:
    """'stepstone.control.gvmpc' -> 'control'; 'stepstone.cli' -> 'cli'; 'stepstone' -> ''."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def imported_modules(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, absolute module) of every stepstone import in ``source`` of ``module``."""
    here = module.split(".") if is_package else module.split(".")[:-1]
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("stepstone")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            if target == "stepstone":  # `from stepstone import control` names a package
                out += [(node.lineno, f"stepstone.{a.name}") for a in node.names]
            elif target.startswith("stepstone."):
                out.append((node.lineno, target))
    return out


def upward_imports(path: Path) -> list[str]:
    module, is_package = module_name(path)
    mine = package_of(module)
    if not mine:
        return []  # stepstone/__init__.py: the root re-exports errors only
    bad = []
    for line, target in imported_modules(path.read_text(), module, is_package):
        theirs = package_of(target)
        if theirs not in ("", mine, *EVERYWHERE) and LAYER[theirs] >= LAYER[mine]:
            bad.append(f"line {line}: {target} (layer {LAYER[theirs]} ≥ {mine}'s {LAYER[mine]})")
    return bad


MODULES = sorted(SRC.rglob("*.py"))


def test_every_package_has_a_layer() -> None:
    packages = {package_of(module_name(p)[0]) for p in MODULES} - {""}
    assert not sorted(packages - set(LAYER)), "packages missing from stepstone.LAYERS"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_module_imports_upward_or_sideways(path: Path) -> None:
    bad = upward_imports(path)
    assert not bad, f"{path.relative_to(SRC)} imports at or above its own layer: {bad}"


def test_the_parser_resolves_absolute_relative_and_package_imports() -> None:
    """A checker that saw no imports would pass every module."""
    source = (
        "import stepstone.sim.world\n"
        "from stepstone.stack import trot\n"
        "from ..planning import gait_schedule\n"
        "from . import so3\n"
        "from stepstone import errors\n"
        "def lazy():\n    from stepstone.experiments.single_run import run_to_folder\n"
    )
    found = [t for _, t in imported_modules(source, "stepstone.control.gvmpc", False)]
    assert found == [
        "stepstone.sim.world",
        "stepstone.stack",
        "stepstone.planning",
        "stepstone.control",
        "stepstone.errors",
        "stepstone.experiments.single_run",
    ]
    # ... and an upward one is caught: control (layer 4) importing stack (layer 5).
    assert LAYER["stack"] > LAYER["control"]


def test_the_runtime_library_imports_without_casadi() -> None:
    """``stepstone.library`` loads and queries the shipped library with CasADi unimportable
    (run in a fresh interpreter, so no earlier test's import of CasADi hides a leak)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('casadi', 'stepstone.trajopt'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "from stepstone.library import GaitLibrary\n"
        "lib = GaitLibrary.load()\n"
        "q = lib.query([0.1, 0.1], [0.05, 0.05])\n"
        "assert q.gait.durations_s.shape == (8,)\n"
        "assert 'casadi' not in sys.modules\n"
        "assert not [m for m in sys.modules if m.startswith('stepstone.trajopt')]\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"
