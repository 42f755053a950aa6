"""The on-disk cache of a library build: one file per finished gait, resumable.

``CACHE/gaits/<name>.npz`` holds a finished gait's :class:`GaitRecord` (solution, its
multipliers, the IPOPT attempts), written atomically; ``CACHE/manifest.json`` what the cache
is for (grid, NLP settings, model hash: :func:`manifest`), so a cache made for another one
is refused rather than mixed in; ``CACHE/runs.json`` the log of build runs (wall time,
workers).  Used by :func:`stepstone.trajopt.build.build_library`.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from stepstone.errors import ConfigError, StepstoneError
from stepstone.library.grid import Key, LibraryGrid
from stepstone.robot.model_hash import model_hash
from stepstone.trajopt.build_tasks import Attempt
from stepstone.trajopt.layout import TrotNlpConfig
from stepstone.trajopt.solver import GaitSolution

CACHE_FORMAT = 1


@dataclass(frozen=True)
class GaitRecord:
    """A finished grid point: ``source`` is ``"solved"`` or ``"shifted"`` (derived from
    gait ``derived_from`` by the half-cycle shift); ``attempts`` the IPOPT runs (none for a
    shifted gait); ``cpu_time_s`` the worker CPU time spent on it."""

    key: Key
    source: str
    solution: GaitSolution
    attempts: tuple[Attempt, ...]
    cpu_time_s: float
    derived_from: Key | None = None

    @property
    def converged(self) -> bool:
        """IPOPT reported Solve_Succeeded (for a shifted gait: its source did)."""
        return self.solution.success

    @property
    def iterations(self) -> int:
        """IPOPT iterations over all attempts."""
        return sum(a.iterations for a in self.attempts)

    @property
    def wall_time_s(self) -> float:
        """Solver wall time over all attempts, s."""
        return sum(a.wall_time_s for a in self.attempts)


def manifest(grid: LibraryGrid, config: TrotNlpConfig) -> dict[str, object]:
    """What a cache (and a library file) must agree on to be reused."""
    return {
        "cache_format": CACHE_FORMAT,
        "model_hash": model_hash(),
        "grid_m": list(grid.values_m),
        "nlp_config": json.loads(json.dumps(asdict(config))),
    }


class BuildCache:
    """The per-gait results of one build on disk (module docstring)."""

    def __init__(self, folder: Path, grid: LibraryGrid, config: TrotNlpConfig) -> None:
        self.folder, self.grid = Path(folder), grid
        (self.folder / "gaits").mkdir(parents=True, exist_ok=True)
        want = manifest(grid, config)
        path = self.folder / "manifest.json"
        if path.exists():
            try:
                have = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise StepstoneError(f"build cache manifest {path} is unreadable: {exc}") from exc
            if have != want:
                diff = sorted(k for k in want if have.get(k) != want[k])
                raise ConfigError(
                    f"build cache {self.folder} was made for another {', '.join(diff)}; "
                    "use another --cache folder (or delete this one to start afresh)"
                )
        else:
            _write_atomic(path, json.dumps(want, indent=1).encode())

    def runs(self) -> list[dict[str, object]]:
        """The log of build runs on this cache (``runs.json``), oldest first."""
        path = self.folder / "runs.json"
        if not path.exists():
            return []
        try:
            runs: list[dict[str, object]] = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise StepstoneError(f"build log {path} is unreadable: {exc}") from exc
        return runs

    def log_run(self, run: dict[str, object]) -> list[dict[str, object]]:
        """Append one run to ``runs.json``; returns the whole log."""
        runs = [*self.runs(), run]
        _write_atomic(self.folder / "runs.json", json.dumps(runs, indent=1).encode())
        return runs

    def path(self, key: Key) -> Path:
        """File of one gait."""
        return self.folder / "gaits" / f"{self.grid.name(key)}.npz"

    def save(self, record: GaitRecord) -> None:
        """Write one finished gait (atomically: a crash leaves the old file or none)."""
        s = record.solution
        meta = {
            "source": record.source,
            "derived_from": None if record.derived_from is None else list(record.derived_from),
            "status": s.status,
            "iterations": s.iterations,
            "wall_time_s": s.wall_time_s,
            "objective": s.objective,
            "max_violation": s.max_violation,
            "function_time_s": s.function_time_s,
            "cpu_time_s": record.cpu_time_s,
            "attempts": [asdict(a) for a in record.attempts],
        }
        tmp = self.path(record.key).with_suffix(".tmp.npz")
        np.savez(
            tmp,
            steps=s.steps,
            x=s.x,
            lam_x=s.lam_x,
            lam_g=s.lam_g,
            meta=np.array(json.dumps(meta)),
        )
        os.replace(tmp, self.path(record.key))

    def load(self, key: Key) -> GaitRecord | None:
        """The stored gait, or None if it has not been finished."""
        path = self.path(key)
        if not path.exists():
            return None
        try:
            with np.load(path) as z:
                meta = json.loads(str(z["meta"]))
                sol = GaitSolution(
                    steps=z["steps"],
                    x=z["x"],
                    lam_x=z["lam_x"],
                    lam_g=z["lam_g"],
                    status=meta["status"],
                    iterations=int(meta["iterations"]),
                    wall_time_s=float(meta["wall_time_s"]),
                    objective=float(meta["objective"]),
                    max_violation=float(meta["max_violation"]),
                    function_time_s=float(meta["function_time_s"]),
                )
        except (OSError, ValueError, KeyError) as exc:
            raise StepstoneError(
                f"build cache file {path} is corrupted ({exc}); delete it to re-solve that gait"
            ) from exc
        src = meta["derived_from"]
        return GaitRecord(
            key,
            meta["source"],
            sol,
            tuple(Attempt(**a) for a in meta["attempts"]),
            float(meta["cpu_time_s"]),
            None if src is None else (src[0], src[1], src[2], src[3]),
        )


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
