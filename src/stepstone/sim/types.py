"""The small typed values that flow out of the simulator.

``SensorReadings`` is all a controller sees: what a real A1 provides.  Ground truth
(``GroundTruth``) is kept apart, for scoring and for runs that ask for an oracle
explicitly (then it rides along in ``SensorReadings.oracle``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from stepstone.errors import SensorError
from stepstone.geometry import euler_zyx_from_matrix
from stepstone.sim.depth_image import DepthImage

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def _checked(name: str, value: object, shape: tuple[int, ...]) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise SensorError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def _check_finite(named: tuple[tuple[str, FloatArray], ...]) -> None:
    """Raise SensorError naming the first array with a NaN or inf entry.

    One sum over everything first: it is finite whenever every entry is (barring an
    overflow of absurdly large readings, which the exact per-array test then clears),
    so a good sample costs one reduction instead of one per array.
    """
    if math.isfinite(sum(float(a.sum()) for _, a in named)):
        return
    for name, arr in named:
        if not np.isfinite(arr).all():
            raise SensorError(f"{name} contains NaN or inf: {arr}")


@dataclass(frozen=True)
class BaseState:
    """Ground-truth trunk state.  ``omega_body`` is the angular velocity in the trunk frame."""

    p_world: FloatArray
    quat_wxyz: FloatArray
    R_world_body: FloatArray
    v_world: FloatArray
    omega_body: FloatArray

    def roll_pitch_yaw(self) -> tuple[float, float, float]:
        """ZYX Euler angles (roll, pitch, yaw) of ``R_world_body``, rad (for scoring, plots)."""
        return euler_zyx_from_matrix(self.R_world_body)


@dataclass(frozen=True)
class GroundTruth:
    """What the simulator knows and a real robot does not."""

    t_s: float
    base: BaseState
    q_joints: FloatArray  # (12,) rad
    dq_joints: FloatArray  # (12,) rad/s
    p_feet_world: FloatArray  # (4, 3) foot-sphere centres
    foot_contact: BoolArray  # (4,) foot geom touches the terrain
    # Robot geoms touching the environment now (MuJoCo geom ids), for scoring.
    robot_geoms_in_contact: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64)
    )


@dataclass(frozen=True)
class SensorReadings:
    """One sample of the A1's own sensors (leg order FR, FL, RR, RL; joints hip, thigh, calf).

    ``accel_body`` is the IMU's specific force (reads about +9.81 m/s^2 along body z
    when standing level).  ``foot_contact`` is the thresholded foot force sensor.
    ``oracle`` is ``None`` unless the run asked for ground truth.

    ``depth`` is the depth camera's newest image, in the readings of the control step at
    which it is delivered, and ``None`` at every other step and in a world without a
    camera (``WorldConfig.camera``).  ``depth.t_s`` is its capture time: ``t_s`` less the
    camera's latency (rounded up to the control step).  Without the oracle the image
    carries no ground truth (``T_world_camera`` and ``robot_mask`` are None).
    """

    t_s: float
    gyro_body: FloatArray  # (3,) rad/s
    accel_body: FloatArray  # (3,) m/s^2
    q_joints: FloatArray  # (12,) rad
    dq_joints: FloatArray  # (12,) rad/s
    foot_contact: BoolArray  # (4,)
    oracle: GroundTruth | None = None
    depth: DepthImage | None = None

    def __post_init__(self) -> None:
        gyro = _checked("gyro_body", self.gyro_body, (3,))
        accel = _checked("accel_body", self.accel_body, (3,))
        q = _checked("q_joints", self.q_joints, (12,))
        dq = _checked("dq_joints", self.dq_joints, (12,))
        _check_finite(
            (("gyro_body", gyro), ("accel_body", accel), ("q_joints", q), ("dq_joints", dq))
        )
        object.__setattr__(self, "gyro_body", gyro)
        object.__setattr__(self, "accel_body", accel)
        object.__setattr__(self, "q_joints", q)
        object.__setattr__(self, "dq_joints", dq)
        contact = np.asarray(self.foot_contact, dtype=bool)
        if contact.shape != (4,):
            raise SensorError(f"foot_contact must have shape (4,), got {contact.shape}")
        object.__setattr__(self, "foot_contact", contact)
        if self.depth is not None and not isinstance(self.depth, DepthImage):
            raise SensorError(f"depth must be a DepthImage or None, got {type(self.depth)}")


class OutcomeKind(StrEnum):
    """How a trial ended.

    ``sim_diverged``: MuJoCo's state blew up (NaN, inf or huge acceleration, position or
    velocity; MuJoCo then resets the state) and the trial was stopped there, unscored.
    ``interrupted``: the run was stopped from outside (Ctrl-C, SIGTERM) before it ended.
    ``stopped``: the controller made a controlled stop (no reachable foothold ahead, an
    estimate it cannot trust) and stood; its ``stop_reason`` is the outcome's reason.
    """

    SUCCESS = "success"
    FALL = "fall"
    FOOT_IN_GAP = "foot_in_gap"
    TIMEOUT = "timeout"
    SIM_DIVERGED = "sim_diverged"
    STOPPED = "stopped"
    INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Footstep:
    """A touchdown: which leg, when, where, and what it landed on."""

    leg: int
    t_s: float
    p_world: tuple[float, float, float]
    surface: str  # the terrain box name, or "gap"


@dataclass(frozen=True)
class Outcome:
    """The result of one trial.  ``reason`` details a fall (e.g. "trunk too low")."""

    kind: OutcomeKind
    reason: str
    duration_s: float
    distance_m: float  # forward (x) distance the trunk travelled
    footsteps: tuple[Footstep, ...] = field(default=())

    @property
    def success(self) -> bool:
        return self.kind is OutcomeKind.SUCCESS

    def to_dict(self) -> dict[str, object]:
        return {
            "kind": self.kind.value,
            "reason": self.reason,
            "success": self.success,
            "duration_s": self.duration_s,
            "distance_m": self.distance_m,
            "n_footsteps": len(self.footsteps),
            "footsteps": [
                {"leg": f.leg, "t_s": f.t_s, "p_world": list(f.p_world), "surface": f.surface}
                for f in self.footsteps
            ],
        }
