"""A trial's time series, recorded at the control rate and saved as ``.npz``."""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np

from stepstone.errors import OutputError
from stepstone.sim.files import os_error, write_atomic
from stepstone.sim.types import GroundTruth, SensorReadings

LOG_FIELDS = (
    "t_s",
    "base_p_world",
    "base_quat_wxyz",
    "base_v_world",
    "base_omega_body",
    "q_joints",
    "dq_joints",
    "torques",
    "foot_contact_sensor",
    "foot_contact_truth",
    "p_feet_world",
)


# Shape of each field's row (the order of LOG_FIELDS); the boolean fields are stored as 0/1.
_SHAPES: dict[str, tuple[int, ...]] = {
    "t_s": (),
    "base_p_world": (3,),
    "base_quat_wxyz": (4,),
    "base_v_world": (3,),
    "base_omega_body": (3,),
    "q_joints": (12,),
    "dq_joints": (12,),
    "torques": (12,),
    "foot_contact_sensor": (4,),
    "foot_contact_truth": (4,),
    "p_feet_world": (4, 3),
}
_BOOL_FIELDS = ("foot_contact_sensor", "foot_contact_truth")


def _columns() -> dict[str, slice]:
    out, start = {}, 0
    for k in LOG_FIELDS:
        width = int(np.prod(_SHAPES[k], dtype=np.int64))
        out[k] = slice(start, start + width)
        start += width
    return out


_COLUMNS = _columns()
_WIDTH = max(s.stop for s in _COLUMNS.values())


class TrialLog:
    """Appends one row per control step; ``arrays()`` stacks them.

    Rows go into one preallocated float table (grown by doubling), one write per field
    and step instead of a list of small arrays per field.
    """

    def __init__(self, capacity: int = 4096) -> None:
        self._table = np.empty((max(int(capacity), 1), _WIDTH))
        self._n = 0

    def append(self, readings: SensorReadings, truth: GroundTruth, torques: np.ndarray) -> None:
        if self._n == self._table.shape[0]:
            self._table = np.concatenate([self._table, np.empty_like(self._table)])
        row, c, base = self._table[self._n], _COLUMNS, truth.base
        row[0] = truth.t_s
        row[c["base_p_world"]] = base.p_world
        row[c["base_quat_wxyz"]] = base.quat_wxyz
        row[c["base_v_world"]] = base.v_world
        row[c["base_omega_body"]] = base.omega_body
        row[c["q_joints"]] = readings.q_joints
        row[c["dq_joints"]] = readings.dq_joints
        row[c["torques"]] = torques
        row[c["foot_contact_sensor"]] = readings.foot_contact
        row[c["foot_contact_truth"]] = truth.foot_contact
        row[c["p_feet_world"]] = np.ravel(truth.p_feet_world)
        self._n += 1

    def __len__(self) -> int:
        return self._n

    def arrays(self) -> dict[str, np.ndarray]:
        if self._n == 0:
            return {k: np.zeros((0,)) for k in LOG_FIELDS}
        table = self._table[: self._n]
        out: dict[str, np.ndarray] = {}
        for k in LOG_FIELDS:
            col = table[:, _COLUMNS[k]].reshape(self._n, *_SHAPES[k])
            out[k] = col.astype(bool) if k in _BOOL_FIELDS else col.copy()
        return out

    def save(self, path: str | Path) -> Path:
        """Write the log as ``.npz`` atomically (a temporary name, then renamed: an
        interrupted save leaves no truncated file); an OSError is an OutputError."""
        arrays = self.arrays()
        # allow_pickle (numpy >= 2.2; older releases stored it as an array): never pickle.
        return write_atomic(
            Path(path), lambda tmp: np.savez_compressed(tmp, allow_pickle=False, **arrays)
        )


def load_log(path: str | Path) -> dict[str, np.ndarray]:
    """Read a log written by :meth:`TrialLog.save` (an unreadable, empty or truncated file
    is an OutputError naming it)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except OSError as exc:
        raise os_error(path, exc, "read") from exc
    except (ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise OutputError(f"cannot read {str(path)!r}: not a complete .npz log ({exc})") from exc
