"""The gait-library file: one versioned, checksummed ``.npz`` (no pickles).

Written by :func:`stepstone.trajopt.write_library` from a build and read by
:func:`read_library`.  Contents (M = |L|⁴ gaits, in the grid's lexicographic key order):

=================  ===================  ============================================
name               shape / type         meaning
=================  ===================  ============================================
format_version     int                  :data:`FORMAT_VERSION`
model_hash         str                  :func:`stepstone.robot.model_hash.model_hash`
grid_m             (|L|,)               the step-length values L, m
nlp_config         JSON str             the :class:`TrotNlpConfig` the gaits solve
build              JSON str             build figures (wall time, workers, report lines)
converged          (M,) bool            IPOPT Solve_Succeeded
status, source     (M,) str             IPOPT status; "solved" or "shifted"
iterations         (M,) int             IPOPT iterations over all attempts
starts             (M,) int             IPOPT runs needed (1 = first warm start)
wall_time_s        (M,)                 solver wall time, s
cpu_time_s         (M,)                 worker CPU time, s
objective          (M,)                 NLP objective, N² m² s
max_violation      (M,)                 largest constraint / bound violation
steps              (M, 4, 2)            completed step lengths s_0..s_3, m
durations_s        (M, 8)               phase durations, s
coeffs             (M, 8, d + 1, 12)    γ's Bézier coefficients (:mod:`.gait`)
footholds_m        (M, 5, 4, 3)         footholds (:mod:`.gait`)
ds_stance          (4, 2) int           stance pair of DS0..DS3 (all gaits)
nodes_per_phase    (8,) int             collocation nodes per phase
node_t_s           (M, n)               node times from the cycle start, s
node_q, node_dq    (M, n, 18) float32   configuration and its rate at the nodes
node_tau           (M, n, 12) float32   joint torques at the nodes, N m
checksum           str                  SHA-256 over every other entry
=================  ===================  ============================================

Node trajectories are float32 (they are for replays and plots; γ is float64).

:func:`read_library` trusts nothing in the file: it checks the zip's entry list and each
entry's declared size *before* decompressing anything (an entry too large for the shapes
the grid implies is refused, so a crafted file cannot make it allocate gigabytes), then the
format version, the checksum, the model hash, and finally every array's dtype, shape and
values (:mod:`.store_checks`).  Every failure is a :class:`LibraryFileError` saying what is
wrong; no other exception escapes.
"""

from __future__ import annotations

import hashlib
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import LibraryFileError
from stepstone.library.store_checks import check_arrays, entry_byte_limits, format_version
from stepstone.robot.model_hash import model_hash

__all__ = ["FORMAT_VERSION", "LibraryFileError", "checksum", "read_library"]

FORMAT_VERSION = 1
REQUIRED: tuple[str, ...] = (
    "format_version",
    "model_hash",
    "grid_m",
    "nlp_config",
    "build",
    "converged",
    "status",
    "source",
    "iterations",
    "starts",
    "wall_time_s",
    "cpu_time_s",
    "objective",
    "max_violation",
    "steps",
    "durations_s",
    "coeffs",
    "footholds_m",
    "ds_stance",
    "nodes_per_phase",
    "node_t_s",
    "node_q",
    "node_dq",
    "node_tau",
)
ENTRIES: frozenset[str] = frozenset((*REQUIRED, "checksum"))
#: Entries read before the sizes of the others are known; each at most this many bytes.
SMALL_ENTRY_BYTES = 1 << 20
#: The decoders' failures on corrupted bytes (a flipped bit can surface as any of these).
_DECODE_ERRORS = (
    OSError,
    ValueError,
    EOFError,
    zipfile.BadZipFile,
    zlib.error,
    NotImplementedError,
    KeyError,
    TypeError,
    IndexError,
    RuntimeError,
    UnicodeDecodeError,
    MemoryError,
)


def checksum(arrays: dict[str, NDArray[Any]]) -> str:
    """SHA-256 over name, dtype, shape and bytes of every entry except ``checksum``."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        if name == "checksum":
            continue
        a = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def _entry(zf: zipfile.ZipFile, name: str, limit: int, path: Path) -> NDArray[Any]:
    """One ``.npy`` entry, refused unread when it declares more than ``limit`` bytes."""
    info = zf.getinfo(f"{name}.npy")
    if info.file_size > limit:
        raise LibraryFileError(
            f"gait library {path}: entry {name!r} declares {info.file_size} bytes, more "
            f"than the {limit} its grid allows: corrupted or not a stepstone library"
        )
    with zf.open(info) as f:
        return np.lib.format.read_array(f, allow_pickle=False)


def _load(path: Path) -> dict[str, NDArray[Any]]:
    with zipfile.ZipFile(path) as zf:
        names = {n.removesuffix(".npy") for n in zf.namelist()}
        if names != ENTRIES:
            missing, extra = sorted(ENTRIES - names), sorted(names - ENTRIES)
            raise LibraryFileError(
                f"gait library {path} has the wrong entries (missing: {missing or 'none'}, "
                f"unexpected: {extra or 'none'}): corrupted or not a stepstone library"
            )
        small = ("format_version", "grid_m", "nodes_per_phase")
        arrays = {n: _entry(zf, n, SMALL_ENTRY_BYTES, path) for n in small}
        limits = entry_byte_limits(arrays, path)
        for name in sorted(ENTRIES - set(small)):
            arrays[name] = _entry(zf, name, limits.get(name, SMALL_ENTRY_BYTES), path)
    return arrays


def read_library(path: Path, check_model: bool = True) -> dict[str, NDArray[Any]]:
    """The arrays of a library file, verified (format version, checksum, model hash, then
    every array's dtype, shape and values); :class:`LibraryFileError` on any fault."""
    path = Path(path)
    if not path.is_file():
        raise LibraryFileError(f"gait library {path} does not exist (or is not a file)")
    try:
        arrays = _load(path)
    except LibraryFileError:
        raise
    except _DECODE_ERRORS as exc:
        raise LibraryFileError(
            f"gait library {path} is not a readable .npz file: {type(exc).__name__}: {exc}"
        ) from exc
    version = format_version(arrays["format_version"], path)
    if version != FORMAT_VERSION:
        raise LibraryFileError(
            f"gait library {path} has format version {version}; this stepstone reads "
            f"version {FORMAT_VERSION} (rebuild it with `stepstone library build`)"
        )
    try:
        ok = checksum(arrays) == str(arrays["checksum"])
    except _DECODE_ERRORS:
        ok = False
    if not ok:
        raise LibraryFileError(f"gait library {path} fails its checksum: the file is corrupted")
    if check_model and str(arrays["model_hash"]) != model_hash():
        raise LibraryFileError(
            f"gait library {path} was built for robot model {arrays['model_hash']}, but the "
            f"model is now {model_hash()}: rebuild it with `stepstone library build`"
        )
    check_arrays(arrays, path)
    return arrays
