"""Build the gait library: continuation over the grid, resumable, on any executor.

:func:`build_library` solves the gaits of a :class:`~stepstone.library.grid.LibraryGrid`
in its continuation plan: the seed from the kinematic guess, every other solved gait
warm-started (primal point *and* multipliers) from its parent — and, if that fails, from
up to two other solved neighbours, then from the guess; a gait that still fails is
recorded with its IPOPT status, never replaced.  Half the grid is derived, not solved: the
half-cycle shift of a solved gait (:mod:`stepstone.library.trot_mirror`).

Every finished gait is written at once to ``cache_dir/gaits/<name>.npz`` (atomically), so
an interrupted build started again with the same ``cache_dir`` resumes where it stopped;
``cache_dir/manifest.json`` records the grid, the NLP settings and the model hash, and a
cache made for other ones is refused rather than mixed in.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError, StepstoneError, check_choice
from stepstone.library.build_tasks import Attempt, GaitTask, TaskResult
from stepstone.library.executors import EXECUTORS, make_executor
from stepstone.library.grid import Key, LibraryGrid
from stepstone.library.model_hash import model_hash
from stepstone.library.trot_layout import TrotNlpConfig
from stepstone.library.trot_solver import GaitSolution

FloatArray = NDArray[np.float64]
CACHE_FORMAT = 1
#: Warm starts tried per gait: its parent, then this many other solved neighbours.
EXTRA_NEIGHBOURS = 2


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


@dataclass
class BuildReport:
    """Every grid point's record, and this run's figures (wall time, gaits resumed)."""

    grid: LibraryGrid
    config: TrotNlpConfig
    records: dict[Key, GaitRecord]
    wall_time_s: float
    workers: int
    resumed: int
    unsolved: list[Key] = field(default_factory=list)
    runs: list[dict[str, object]] = field(default_factory=list)

    @property
    def failed(self) -> list[GaitRecord]:
        """Records whose solve did not converge."""
        return [r for r in self.records.values() if not r.converged]

    def summary(self) -> list[str]:
        """Human-readable report lines."""
        recs = list(self.records.values())
        solved = [r for r in recs if r.source == "solved" and r.converged]
        ok = [r for r in recs if r.converged]
        lines = [
            f"{len(ok)}/{self.grid.size} gaits converged "
            f"({len(solved)} solved, {len(ok) - len(solved)} derived by the half-cycle shift); "
            f"{len(self.failed)} failed, {len(self.unsolved)} not reached",
            f"this run: {self.wall_time_s / 60:.1f} min wall on {self.workers} worker(s), "
            f"{self.resumed} gaits resumed from the cache",
        ]
        for i, run in enumerate(self.runs):
            lines.append(
                f"build run {i + 1}: {run.get('started', '?')}, {run.get('gaits_finished')} gaits "
                f"in {float(run.get('wall_time_s', 0.0)) / 60:.1f} min on "  # type: ignore[arg-type]
                f"{run.get('workers')} {run.get('executor')} worker(s)"
                + (f" ({run['note']})" if "note" in run else "")
            )
        if solved:
            it = np.array([r.iterations for r in solved])
            wall = np.array([r.wall_time_s for r in solved])
            cpu = np.array([r.cpu_time_s for r in solved])
            lines.append(
                f"per solved gait: iterations median {np.median(it):.0f} (max {it.max()}), "
                f"solver wall median {np.median(wall):.2f} s (max {wall.max():.2f}), "
                f"worker CPU median {np.median(cpu):.2f} s, total CPU {cpu.sum() / 60:.1f} min"
            )
            retried = [r for r in solved if len(r.attempts) > 1]
            lines.append(f"gaits that needed a second start: {len(retried)}")
        if ok:
            viol = max(r.solution.max_violation for r in ok)
            obj = np.array([r.solution.objective for r in ok])
            lines.append(
                f"max constraint violation {viol:.1e}; objective {obj.min():.1f}–{obj.max():.1f}"
                " N² m² s"
            )
        for r in self.failed:
            lines.append(
                f"FAILED {self.grid.name(r.key)}: "
                + ", ".join(f"{a.start} → {a.status}" for a in r.attempts)
            )
        return lines


ProgressFn = Callable[[int, int, GaitRecord], None]


def build_library(
    grid: LibraryGrid,
    config: TrotNlpConfig,
    cache_dir: Path,
    executor: str = "local",
    workers: int = 2,
    address: str | None = None,
    progress: ProgressFn | None = None,
) -> BuildReport:
    """Solve (or resume) every gait of ``grid``; ``progress(done, total, record)`` is
    called as each gait finishes."""
    check_choice("executor", executor, EXECUTORS)
    if workers < 1:
        raise ConfigError(f"workers={workers}: need at least 1")
    t0 = time.perf_counter()
    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    cache = BuildCache(cache_dir, grid, config)
    to_solve, derived = grid.plan()
    records = {k: r for k in grid.keys() if (r := cache.load(k)) is not None}
    resumed = len(records)
    # A gait whose partner was to be derived from it, but was not (the solve failed),
    # is solved on its own.
    pending = [k for k in to_solve if k not in records]
    pending += [p for k, p in derived.items() if k in records and p not in records]
    pending.sort(key=grid.order)
    running: set[Key] = set()

    def starts(key: Key) -> tuple[tuple[str, GaitSolution], ...] | None:
        """Warm starts for ``key`` now; None to wait (its parent is still to come: it is
        nearer the seed, so it always comes before the build could stall)."""
        parent = grid.parent(key)
        if parent is None:
            return ()
        if parent not in records:
            return None
        ok = [n for n in grid.neighbours(key) if n in records and records[n].converged]
        first = [parent] if parent in ok else []
        chosen = first + [n for n in ok if n != parent][: EXTRA_NEIGHBOURS + 1 - len(first)]
        if not chosen and running:
            return None  # a running gait may yet become a neighbour to start from
        return tuple((f"warm:{grid.name(n)}", records[n].solution) for n in chosen)

    pool = make_executor(executor, config, workers, address) if pending else None
    try:
        while pending or running:
            while pool is not None and pool.free_slots() > 0:
                pick = next(((k, s) for k in pending if (s := starts(k)) is not None), None)
                if pick is None:
                    break
                key, warm = pick
                pending.remove(key)
                partner = derived.get(key)
                partner = None if partner is None or partner in records else partner
                pool.submit(GaitTask(key, grid.name(key), grid.steps(key), warm, partner))
                running.add(key)
            if pool is None or not running:
                raise StepstoneError(f"library build stalled with {len(pending)} gaits pending")
            result = pool.next_result()
            running.discard(result.key)
            for rec in _records(result):  # partner first: a crash in between re-solves both
                cache.save(rec)
                records[rec.key] = rec
                if progress is not None:
                    progress(len(records), grid.size, rec)
            if result.partner is not None and result.partner not in records:
                pending.append(result.partner)
                pending.sort(key=grid.order)
    finally:
        if pool is not None:
            pool.close()
    unsolved = [k for k in grid.keys() if k not in records]
    wall = time.perf_counter() - t0
    finished_now = len(records) - resumed
    runs = (
        cache.runs()
        if not finished_now
        else cache.log_run(
            {
                "started": started,
                "wall_time_s": wall,
                "executor": executor,
                "workers": workers,
                "gaits_finished": finished_now,
                "load_average_end": os.getloadavg()[0],
            }
        )
    )
    return BuildReport(grid, config, records, wall, workers, resumed, unsolved, runs)


def _records(result: TaskResult) -> list[GaitRecord]:
    out = []
    if result.partner is not None and result.partner_solution is not None:
        out.append(
            GaitRecord(result.partner, "shifted", result.partner_solution, (), 0.0, result.key)
        )
    out.append(
        GaitRecord(result.key, "solved", result.solution, result.attempts, result.cpu_time_s)
    )
    return out
