"""Build runner, library file and queries, on a coarse 2⁴-gait sub-grid built in-process.

One build per test session (about 15 s): the interrupted-and-resumed build below is it.
Its last solve is repeated on a 2-process pool, which must give the same gait bit for bit.
"""

from __future__ import annotations

import json
import re
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stepstone.errors import ConfigError, StepstoneError
from stepstone.library import (
    GaitLibrary,
    LibraryFileError,
    LibraryGrid,
    mirror_gait,
    read_library,
)
from stepstone.library.store import checksum
from stepstone.parallel import CorruptResultError, one_blas_thread
from stepstone.trajopt import BuildReport, TrotNlp, build_library, write_library
from stepstone.trajopt.build import GaitRecord
from tests.trajopt.conftest import COARSE, SolvedGaits

# Before any IPOPT solve of the session (at collection): the in-process build below then
# sums in the order of a pool worker or a Ray actor, which have one BLAS thread each.
one_blas_thread()

GRID = LibraryGrid((0.0, 0.1))


class Interrupt(Exception):
    pass


@pytest.fixture(scope="module")
def build_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("library") / "cache"


@pytest.fixture(scope="module")
def built(build_cache: Path, solved: SolvedGaits) -> tuple[BuildReport, int]:
    """(report of the resumed build, gaits finished before the interruption)."""
    cache = build_cache
    seen: list[GaitRecord] = []

    def stop_after_five(done: int, total: int, rec: GaitRecord) -> None:
        seen.append(rec)
        if len(seen) == 5:
            raise Interrupt

    with pytest.raises(Interrupt):
        build_library(GRID, COARSE, cache, workers=1, progress=stop_after_five)
    return build_library(GRID, COARSE, cache, workers=1), len(seen)


@pytest.fixture(scope="module")
def library(
    tmp_path_factory: pytest.TempPathFactory, built: tuple[BuildReport, int], solved: SolvedGaits
) -> tuple[GaitLibrary, Path]:
    path = tmp_path_factory.mktemp("lib") / "lib.npz"
    write_library(path, built[0], solved.nlp, {"note": "test"})
    return GaitLibrary.load(path), path


def test_interrupted_build_resumes_and_converges_everywhere(built: tuple[BuildReport, int]) -> None:
    report, before = built
    print("\n".join(report.summary()))
    assert before == 5 and report.resumed == 5
    assert len(report.records) == 16 and not report.failed and not report.unsolved
    sources = [r.source for r in report.records.values()]
    assert sources.count("solved") == 9 and sources.count("shifted") == 7
    for rec in report.records.values():
        assert rec.solution.max_violation <= 1e-6
        if rec.source == "solved" and rec.key != GRID.seed:
            assert rec.attempts[0].start.startswith("warm:")  # continuation, not cold starts


def test_warm_started_gait_matches_a_cold_solve(
    built: tuple[BuildReport, int], solved: SolvedGaits
) -> None:
    report, _ = built
    key = GRID.key_of((0.1, 0.0), (0.1, 0.1))
    assert key is not None
    rec = report.records[key]
    cold = solved["neighbour"]
    assert cold.success
    assert rec.solution.objective == pytest.approx(cold.objective, rel=1e-6)
    assert np.abs(rec.solution.x - cold.x).max() < 1e-3


def test_a_cache_for_another_problem_is_refused(tmp_path: Path) -> None:
    build_library(LibraryGrid((0.0,)), COARSE, tmp_path, workers=1)
    with pytest.raises(ConfigError, match="grid_m"):
        build_library(GRID, COARSE, tmp_path, workers=1)


def test_a_build_resumed_on_a_process_pool_solves_the_same_gaits(
    built: tuple[BuildReport, int], build_cache: Path, tmp_path: Path
) -> None:
    """The continuation's warm starts do not depend on the executor or the worker count."""
    report, _ = built
    cache = tmp_path / "cache"
    shutil.copytree(build_cache, cache)
    last = [r.key for r in report.records.values() if r.source == "solved"][-1]
    gone = [last] + [k for k, r in report.records.items() if r.derived_from == last]
    for key in gone:  # as if the build had been stopped before its last solve
        (cache / "gaits" / f"{GRID.name(key)}.npz").unlink()
    again = build_library(GRID, COARSE, cache, workers=2)
    assert again.resumed == 16 - len(gone) and len(again.records) == 16
    for key in gone:
        a, b = again.records[key], report.records[key]
        assert (a.source, a.derived_from) == (b.source, b.derived_from) and a.converged
        assert [(t.start, t.status, t.iterations) for t in a.attempts] == [
            (t.start, t.status, t.iterations) for t in b.attempts
        ]
        for name in ("x", "lam_x", "lam_g"):
            np.testing.assert_array_equal(getattr(a.solution, name), getattr(b.solution, name))
    assert again.runs[-1]["workers"] == 2 and again.runs[-1]["gaits_finished"] == len(gone)


def test_a_corrupt_gait_file_is_named(
    built: tuple[BuildReport, int], build_cache: Path, tmp_path: Path
) -> None:
    cache = tmp_path / "cache"
    shutil.copytree(build_cache, cache)
    bad = cache / "gaits" / f"{GRID.name(GRID.seed)}.npz"
    bad.write_bytes(bad.read_bytes()[:200])  # truncated outside the build
    with pytest.raises(CorruptResultError, match=rf"{re.escape(bad.name)}.*delete it"):
        build_library(GRID, COARSE, cache, workers=1)


def test_grid_points_return_the_stored_gait_exactly(
    library: tuple[GaitLibrary, Path], built: tuple[BuildReport, int], solved: SolvedGaits
) -> None:
    lib, _ = library
    report, _ = built
    for key, rec in report.records.items():
        l0, l1 = GRID.step_lengths(key)
        q = lib.query(l0, l1)
        expect = solved.nlp.gait_from_x(rec.solution.x, rec.solution.steps)
        assert not q.clamped
        np.testing.assert_array_equal(q.gait.coeffs, expect.coeffs)
        np.testing.assert_array_equal(q.gait.durations_s, expect.durations_s)
        np.testing.assert_array_equal(q.gait.footholds_m, expect.footholds_m)


def test_interpolation_is_continuous_and_inside_the_corner_hull(
    library: tuple[GaitLibrary, Path],
) -> None:
    lib, _ = library
    rng = np.random.default_rng(0)
    corners = np.stack([lib.gait(k).coeffs for k in lib.keys])  # (16, 8, d + 1, 12)
    lo, hi = corners.min(axis=(0, 2)), corners.max(axis=(0, 2))  # (8, 12) per phase
    for _ in range(20):
        l0, l1 = rng.uniform(0.0, 0.1, 2), rng.uniform(0.0, 0.1, 2)
        q = lib.query(l0, l1)
        assert not q.clamped
        for phase in np.linspace(0.0, 0.999, 25):
            ref = q.gait.evaluate(phase)
            v = np.concatenate([ref.p_world, ref.v_world, ref.theta, ref.omega_body])
            i = ref.phase_index
            assert np.all(v >= lo[i] - 1e-12) and np.all(v <= hi[i] + 1e-12)
        # Continuity: a 1e-6 m change in the query moves the coefficients by O(1e-6) · slope.
        q2 = lib.query(l0 + 1e-6, l1)
        slope = np.abs(corners).max() / 0.1
        assert np.abs(q2.gait.coeffs - q.gait.coeffs).max() <= 4 * 1e-6 * slope
    # Multilinear: halfway along one entry is the mean of the two grid gaits.
    mid = lib.query((0.05, 0.0), (0.0, 0.0)).gait
    a, b = lib.gait((0, 0, 0, 0)), lib.gait((1, 0, 0, 0))
    np.testing.assert_allclose(mid.coeffs, 0.5 * (a.coeffs + b.coeffs), atol=1e-14)
    np.testing.assert_allclose(mid.durations_s, 0.5 * (a.durations_s + b.durations_s))


def test_queries_outside_the_grid_are_clamped_and_flagged(
    library: tuple[GaitLibrary, Path],
) -> None:
    lib, _ = library
    q = lib.query((0.3, 0.05), (-0.1, 0.1))
    assert q.clamped
    np.testing.assert_allclose(q.l0_used, (0.1, 0.05))
    np.testing.assert_allclose(q.l1_used, (0.0, 0.1))
    np.testing.assert_array_equal(q.gait.coeffs, lib.query((0.1, 0.05), (0.0, 0.1)).gait.coeffs)
    with pytest.raises(ConfigError):
        lib.query((0.5, 0.0), (0.0, 0.0))  # beyond any step the A1 can take
    with pytest.raises(ConfigError):
        lib.query((np.nan, 0.0), (0.0, 0.0))
    with pytest.raises(ConfigError):
        lib.query((0.0, 0.0), (0.0, 0.0), first_swing="FR")


def test_mirrored_query_is_the_mirror_image(library: tuple[GaitLibrary, Path]) -> None:
    lib, _ = library
    l0, l1 = np.array([0.08, 0.02]), np.array([0.03, 0.06])
    m = lib.query(l0, l1, first_swing="FR+RL")
    expect = mirror_gait(lib.query(l0[::-1], l1[::-1]).gait)
    np.testing.assert_array_equal(m.gait.coeffs, expect.coeffs)
    assert m.gait.ds_stance == ((1, 2), (0, 3), (1, 2), (0, 3))
    np.testing.assert_allclose(m.gait.steps[:2], np.stack([l0, l1]), atol=1e-12)
    # Mirror symmetry: FL's footholds of the mirrored gait are FR's of the original, y flipped.
    orig = lib.query(l0[::-1], l1[::-1]).gait
    np.testing.assert_allclose(m.gait.footholds_m[:, 1, 0], orig.footholds_m[:, 0, 0])
    np.testing.assert_allclose(m.gait.footholds_m[:, 1, 1], -orig.footholds_m[:, 0, 1])


def _rewrite(path: Path, out: Path, change: dict[str, Any], fix_checksum: bool) -> None:
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(change)
    if fix_checksum:
        arrays["checksum"] = np.array(checksum(arrays))
    np.savez(out, **arrays)


def test_bad_library_files_give_clear_errors(
    library: tuple[GaitLibrary, Path], tmp_path: Path
) -> None:
    _, path = library
    with pytest.raises(LibraryFileError, match="does not exist"):
        GaitLibrary.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(LibraryFileError, match="not a readable"):
        GaitLibrary.load(junk)
    tampered = tmp_path / "tampered.npz"
    with np.load(path) as z:
        coeffs = z["coeffs"].copy()
    coeffs[3, 2, 1, 0] += 1e-9
    _rewrite(path, tampered, {"coeffs": coeffs}, fix_checksum=False)
    with pytest.raises(LibraryFileError, match="checksum"):
        GaitLibrary.load(tampered)
    old = tmp_path / "old.npz"
    _rewrite(path, old, {"format_version": np.array(0)}, fix_checksum=True)
    with pytest.raises(LibraryFileError, match="format version 0"):
        GaitLibrary.load(old)
    other = tmp_path / "other.npz"
    _rewrite(path, other, {"model_hash": np.array("0123456789abcdef")}, fix_checksum=True)
    with pytest.raises(LibraryFileError, match="robot model"):
        GaitLibrary.load(other)
    assert len(read_library(other, check_model=False)["coeffs"]) == 16
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    assert "checksum.npy" in names and "model_hash.npy" in names
    info = json.loads(str(read_library(path)["build"]))
    assert info["note"] == "test" and info["workers"] == 1


def test_library_refuses_to_write_an_incomplete_build(
    built: tuple[BuildReport, int], tmp_path: Path
) -> None:
    report, _ = built
    partial = BuildReport(
        report.grid, report.config, dict(list(report.records.items())[:3]), 0.0, 1, 0
    )
    with pytest.raises(StepstoneError, match="missing"):
        write_library(tmp_path / "x.npz", partial, TrotNlp.__new__(TrotNlp), {})


def test_ray_executor_without_ray_says_how_to_install(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(ConfigError, match=r"stepstone\[cluster\]"):
        build_library(GRID, COARSE, tmp_path, executor="ray", workers=2)
    with pytest.raises(ConfigError, match="executor"):
        build_library(GRID, COARSE, tmp_path / "x", executor="slurm", workers=2)


def test_ray_executor_gives_the_same_gaits_as_the_local_build(
    built: tuple[BuildReport, int], tmp_path: Path
) -> None:
    ray = pytest.importorskip("ray")  # the optional `cluster` extra
    sub = LibraryGrid((0.0,))
    try:
        report = build_library(sub, COARSE, tmp_path, executor="ray", workers=1)
    finally:
        ray.shutdown()
    key = GRID.key_of((0.0, 0.0), (0.0, 0.0))
    assert key is not None
    x_ray = report.records[sub.seed].solution.x
    np.testing.assert_array_equal(x_ray, built[0].records[key].solution.x)
