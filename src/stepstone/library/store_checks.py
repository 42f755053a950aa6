"""What a gait-library file must hold: entry size limits before reading, values after.

:func:`entry_byte_limits` bounds each ``.npy`` entry's uncompressed size from the grid and
the node counts alone (read first, from entries of at most 1 MiB), so an entry can be
refused before it is decompressed.  :func:`check_arrays` checks, after the checksum, the
dtype, shape and values of every array: a file that passes is one the library can use
without any further test (all converged gaits finite, durations positive, legs 0..3,
metadata valid JSON objects).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import LibraryFileError

MAX_GRID_VALUES = 16
MAX_NODES_PER_PHASE = 1000
MAX_BEZIER_COEFFS = 16
_HEADER_BYTES = 4096  # an .npy header, generously
_MAX_STATUS_CHARS = 64


def _fail(path: Path, what: str) -> LibraryFileError:
    return LibraryFileError(f"gait library {path}: {what}: corrupted or not a stepstone library")


def format_version(value: NDArray[Any], path: Path) -> int:
    """The file's format version: a scalar integer, or LibraryFileError."""
    if value.shape != () or value.dtype.kind not in "iu":
        raise _fail(path, f"format_version {value.tolist()!r} is not an integer")
    return int(value)


def _grid_and_nodes(arrays: dict[str, NDArray[Any]], path: Path) -> tuple[int, int]:
    """(M gaits, n nodes per gait), after checking grid_m and nodes_per_phase."""
    grid, npp = arrays["grid_m"], arrays["nodes_per_phase"]
    if grid.ndim != 1 or grid.dtype.kind != "f" or not 1 <= grid.size <= MAX_GRID_VALUES:
        raise _fail(path, f"grid_m must be 1 to {MAX_GRID_VALUES} floats, got {grid.shape}")
    if not (np.isfinite(grid).all() and (np.diff(grid) > 0.0).all()):
        raise _fail(path, f"grid_m must be finite and increasing, got {grid.tolist()}")
    if npp.shape != (8,) or npp.dtype.kind not in "iu":
        raise _fail(path, f"nodes_per_phase must be 8 integers, got {npp.dtype} {npp.shape}")
    if not ((npp >= 2) & (npp <= MAX_NODES_PER_PHASE)).all():
        raise _fail(path, f"nodes_per_phase {npp.tolist()} outside 2..{MAX_NODES_PER_PHASE}")
    return int(grid.size) ** 4, int(npp.sum())


def entry_byte_limits(arrays: dict[str, NDArray[Any]], path: Path) -> dict[str, int]:
    """The most bytes each per-gait entry may declare (entries not named: 1 MiB)."""
    m, n = _grid_and_nodes(arrays, path)
    per_gait_values = {  # float64-sized values per gait (float32 entries fit too)
        "converged": 1,
        "iterations": 1,
        "starts": 1,
        "wall_time_s": 1,
        "cpu_time_s": 1,
        "objective": 1,
        "max_violation": 1,
        "steps": 8,
        "durations_s": 8,
        "coeffs": 8 * MAX_BEZIER_COEFFS * 12,
        "footholds_m": 60,
        "node_t_s": n,
        "node_q": 18 * n,
        "node_dq": 18 * n,
        "node_tau": 12 * n,
    }
    limits = {name: 8 * m * k + _HEADER_BYTES for name, k in per_gait_values.items()}
    text = 4 * _MAX_STATUS_CHARS * m + _HEADER_BYTES
    limits.update(status=text, source=text)
    return limits


def _check(path: Path, name: str, a: NDArray[Any], kinds: str, shape: tuple[int, ...]) -> None:
    if a.dtype.kind not in kinds or a.shape != shape:
        raise _fail(
            path, f"{name} must be of kind {kinds!r} and shape {shape}, got {a.dtype} {a.shape}"
        )


def _json_object(path: Path, name: str, a: NDArray[Any]) -> None:
    if a.shape != () or a.dtype.kind != "U":
        raise _fail(path, f"{name} must be one JSON string, got {a.dtype} {a.shape}")
    try:
        value = json.loads(str(a))
    except ValueError as exc:
        raise _fail(path, f"{name} is not valid JSON ({exc})") from exc
    if not isinstance(value, dict):
        raise _fail(path, f"{name} must be a JSON object, got {type(value).__name__}")


def check_arrays(arrays: dict[str, NDArray[Any]], path: Path) -> None:
    """Dtype, shape and values of every entry (module docstring); LibraryFileError if not."""
    m, n = _grid_and_nodes(arrays, path)
    coeffs = arrays["coeffs"]
    if coeffs.ndim != 4 or not 2 <= coeffs.shape[2] <= MAX_BEZIER_COEFFS:
        raise _fail(path, f"coeffs must be (M, 8, d + 1, 12) with d ≥ 1, got {coeffs.shape}")
    for name in ("model_hash", "checksum"):
        _check(path, name, arrays[name], "U", ())
    for name in ("nlp_config", "build"):
        _json_object(path, name, arrays[name])
    _check(path, "converged", arrays["converged"], "b", (m,))
    for name in ("status", "source"):
        _check(path, name, arrays[name], "U", (m,))
    for name in ("iterations", "starts"):
        _check(path, name, arrays[name], "iu", (m,))
    shapes = {
        "wall_time_s": (m,),
        "cpu_time_s": (m,),
        "objective": (m,),
        "max_violation": (m,),
        "steps": (m, 4, 2),
        "durations_s": (m, 8),
        "coeffs": (m, 8, coeffs.shape[2], 12),
        "footholds_m": (m, 5, 4, 3),
        "node_t_s": (m, n),
        "node_q": (m, n, 18),
        "node_dq": (m, n, 18),
        "node_tau": (m, n, 12),
    }
    for name, shape in shapes.items():
        _check(path, name, arrays[name], "f", shape)
    ds = arrays["ds_stance"]
    _check(path, "ds_stance", ds, "iu", (4, 2))
    if not ((ds >= 0) & (ds <= 3)).all():
        raise _fail(path, f"ds_stance legs must be 0..3, got {ds.tolist()}")
    ok = arrays["converged"]
    for name in shapes:  # a gait that did not converge may hold anything; it is never used
        if not math.isfinite(float(np.sum(arrays[name][ok], dtype=np.float64))):
            raise _fail(path, f"{name} holds non-finite values in converged gaits")
    if not (arrays["durations_s"][ok] > 0.0).all():
        raise _fail(path, "durations_s must be positive in converged gaits")
