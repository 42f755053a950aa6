"""A trial's time series, recorded at the control rate and saved as ``.npz``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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


class TrialLog:
    """Appends one row per control step; ``arrays()`` stacks them."""

    def __init__(self) -> None:
        self._rows: dict[str, list[np.ndarray]] = {k: [] for k in LOG_FIELDS}

    def append(self, readings: SensorReadings, truth: GroundTruth, torques: np.ndarray) -> None:
        row = {
            "t_s": np.asarray(truth.t_s),
            "base_p_world": truth.base.p_world,
            "base_quat_wxyz": truth.base.quat_wxyz,
            "base_v_world": truth.base.v_world,
            "base_omega_body": truth.base.omega_body,
            "q_joints": readings.q_joints,
            "dq_joints": readings.dq_joints,
            "torques": np.asarray(torques, dtype=np.float64),
            "foot_contact_sensor": readings.foot_contact,
            "foot_contact_truth": truth.foot_contact,
            "p_feet_world": truth.p_feet_world,
        }
        for k, v in row.items():
            self._rows[k].append(np.array(v, copy=True))

    def __len__(self) -> int:
        return len(self._rows["t_s"])

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.stack(v) if v else np.zeros((0,)) for k, v in self._rows.items()}

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        np.savez_compressed(path, allow_pickle=False, **self.arrays())
        return path


def load_log(path: str | Path) -> dict[str, np.ndarray]:
    """Read a log written by :meth:`TrialLog.save`."""
    with np.load(Path(path)) as data:
        return {k: data[k] for k in data.files}
