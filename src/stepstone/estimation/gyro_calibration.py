"""Standstill gyro calibration: the gyro's bias from readings taken while the robot stands.

The gyro reads the trunk's rate plus its bias. Standing on four feet, the trunk's true
rotation over the calibration is known without the gyro: the feet do not move, so their
positions in the trunk frame (leg kinematics) turn by the inverse of the trunk's rotation.
The bias is the mean reading less that mean rate. (The mean reading alone is not enough:
a standing controller holds the *estimated* attitude still, so with a biased gyro it turns
the real trunk at minus the bias and the readings average to about zero.)

Why stand for it: the contact-aided filter observes the gyro's z bias only weakly while it
walks (its stance feet may slip), so an uncalibrated 0.01 rad/s turns the estimated
heading by 0.6 °/s; the A1 sensor model's 5e-4 rad/s turn-on bias is the residual after
such a calibration (``SensorNoiseConfig``). The stone trot stands for
``StoneTrotConfig.gyro_calibration_s`` first when asked, then restarts its filter with
this bias (:meth:`~stepstone.estimation.base_estimator.BaseStateEstimator.reset`).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from stepstone.errors import SensorError
from stepstone.estimation.types import FloatArray
from stepstone.geometry import so3

MIN_BIAS_STD_RPS = 1e-4
"""Floor of the calibrated bias's standard deviation, rad/s: the bias's own drift (its
random walk) does not average away."""

WINDOW = 50
"""Foot-position samples averaged at the start and at the end of the stand (0.1 s at the
500 Hz control rate): their mean orientations give the trunk's rotation."""


def rotation_between(feet_a: FloatArray, feet_b: FloatArray) -> tuple[FloatArray, float]:
    """The rotation Q (3, 3) that best maps the point set ``feet_a`` (n, 3) onto
    ``feet_b`` (least squares after removing the centroids; Kabsch), and the rms residual
    of that fit, m."""
    a = feet_a - feet_a.mean(axis=0)
    b = feet_b - feet_b.mean(axis=0)
    u, _, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    q = u @ np.diag([1.0, 1.0, d]) @ vt
    residual = math.sqrt(float(np.mean(np.sum((b - a @ q.T) ** 2, axis=1))))
    return q, residual


class GyroCalibration:
    """Gyro readings (rad/s) and foot positions (trunk frame, m) taken at standstill on
    four feet; :meth:`bias` is the gyro's bias, :meth:`bias_std` its uncertainty."""

    def __init__(self) -> None:
        self._n = 0
        self._sum = np.zeros(3)
        self._sum_sq = np.zeros(3)
        self._t: list[float] = []
        self._first: list[FloatArray] = []
        self._last: deque[FloatArray] = deque(maxlen=WINDOW)
        self._t_last: deque[float] = deque(maxlen=WINDOW)

    @property
    def samples(self) -> int:
        return self._n

    def add(self, t_s: float, gyro_body: FloatArray, feet_body: FloatArray) -> None:
        """One reading at time ``t_s``: the gyro (3,) and the four feet (4, 3), all down."""
        g = np.asarray(gyro_body, dtype=np.float64)
        feet = np.asarray(feet_body, dtype=np.float64)
        if g.shape != (3,) or feet.shape != (4, 3):
            raise SensorError(f"need a (3,) gyro and (4, 3) feet, got {g.shape}, {feet.shape}")
        if not (np.isfinite(g).all() and np.isfinite(feet).all() and math.isfinite(t_s)):
            raise SensorError("a standstill calibration sample holds NaN or inf")
        self._n += 1
        self._sum += g
        self._sum_sq += g * g
        if len(self._first) < WINDOW:
            self._first.append(feet.copy())
            self._t.append(float(t_s))
        self._last.append(feet.copy())
        self._t_last.append(float(t_s))

    def mean_reading(self) -> FloatArray:
        """(3,) the mean gyro reading, rad/s (not the bias: the trunk may have turned)."""
        if self._n == 0:
            raise SensorError("no standstill sample was taken")
        return self._sum / self._n

    def feet_body(self) -> tuple[FloatArray, FloatArray]:
        """The mean foot positions (4, 3), trunk frame, m, of the first and of the last
        :data:`WINDOW` samples: with the feet fixed on the ground, the trunk's pose now
        follows from where they stood (the stone trot restarts its filter there)."""
        if not self._first:
            raise SensorError("no standstill sample was taken")
        return np.mean(self._first, axis=0), np.mean(self._last, axis=0)

    def _trunk_rate(self) -> tuple[FloatArray, float]:
        """The trunk's mean rate over the stand (3,) rad/s, body frame, from the feet, and
        its uncertainty (rad/s)."""
        if self._n < 2 * WINDOW:
            raise SensorError(
                f"{self._n} standstill samples: at least {2 * WINDOW} are needed (the feet "
                "are averaged over the first and the last WINDOW of them)"
            )
        start, end = np.mean(self._first, axis=0), np.mean(self._last, axis=0)
        dt = float(np.mean(self._t_last) - np.mean(self._t))
        # Feet fixed in the world: feet_end = ΔRᵀ feet_start (+ a shift), ΔR the trunk's turn.
        q, residual = rotation_between(start, end)
        spread = math.sqrt(float(np.mean(np.sum((start - start.mean(axis=0)) ** 2, axis=1))))
        return so3.log(q.T) / dt, residual / spread / dt

    def bias(self) -> FloatArray:
        """(3,) rad/s: the mean reading less the trunk's mean rate (module docstring)."""
        rate, _ = self._trunk_rate()
        return self.mean_reading() - rate

    def bias_std(self) -> float:
        """Standard deviation of :meth:`bias` (largest axis), rad/s: the readings' spread
        over √n and the feet fit's residual over their spread and the stand's duration,
        at least :data:`MIN_BIAS_STD_RPS`."""
        _, rate_std = self._trunk_rate()
        n = self._n
        mean = self._sum / n
        var = np.maximum(self._sum_sq / n - mean * mean, 0.0) * n / (n - 1)
        gyro_std = math.sqrt(float(var.max()) / n)
        return max(math.hypot(gyro_std, rate_std), MIN_BIAS_STD_RPS)
