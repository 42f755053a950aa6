"""The gait-library file: one versioned, checksummed ``.npz`` (no pickles).

Written by :func:`write_library` from a build (:mod:`stepstone.trajopt.build`) and read by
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
"""

from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import StepstoneError
from stepstone.robot.model_hash import model_hash

FORMAT_VERSION = 1
_REQUIRED = (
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


class LibraryFileError(StepstoneError):
    """A library file is missing, corrupted, of another format version or another model."""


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


def read_library(path: Path, check_model: bool = True) -> dict[str, NDArray[Any]]:
    """The arrays of a library file, verified (format version, checksum, model hash)."""
    path = Path(path)
    if not path.is_file():
        raise LibraryFileError(f"gait library {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise LibraryFileError(f"gait library {path} is not a readable .npz file: {exc}") from exc
    missing = [n for n in (*_REQUIRED, "checksum") if n not in arrays]
    if missing:
        raise LibraryFileError(f"gait library {path} lacks {', '.join(missing)}: corrupted?")
    version = int(arrays["format_version"])
    if version != FORMAT_VERSION:
        raise LibraryFileError(
            f"gait library {path} has format version {version}; this stepstone reads "
            f"version {FORMAT_VERSION} (rebuild it with `stepstone library build`)"
        )
    if checksum(arrays) != str(arrays["checksum"]):
        raise LibraryFileError(f"gait library {path} fails its checksum: the file is corrupted")
    if check_model and str(arrays["model_hash"]) != model_hash():
        raise LibraryFileError(
            f"gait library {path} was built for robot model {arrays['model_hash']}, but the "
            f"model is now {model_hash()}: rebuild it with `stepstone library build`"
        )
    return arrays
