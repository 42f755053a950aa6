"""Recorded trots for the estimator benchmarks: drive on ground truth, keep the readings.

:func:`record` runs a trot whose controller reads the ground truth (flat: the library
trot; stones: the stone stack with the state and map oracles), so the walk does not
depend on the estimator, in a world with the given sensor model, and keeps every noisy
reading with its ground truth. :func:`replay` runs a :class:`BaseStateEstimator` over
them (seconds, not minutes: tune on one recording, many configurations) and
:func:`metrics` scores it (see ``benchmarks/estimator_drift.py``).
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from dataclasses import dataclass, replace

import numpy as np
from scipy.stats import chi2

from stepstone.estimation.base_estimator import BaseEstimatorConfig, BaseStateEstimator
from stepstone.estimation.config import InEKFConfig
from stepstone.geometry import so3, yaw_of
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.sensor_noise_config import SensorNoiseConfig
from stepstone.sim.types import FloatArray, SensorReadings
from stepstone.sim.world import World, WorldConfig

#: The estimator's defaults before the A1 sensor model (issue 11), for before/after tables.
PREVIOUS_DEFAULTS = BaseEstimatorConfig(
    inekf=InEKFConfig(
        gyro_noise_density=0.01,
        accel_noise_density=0.1,
        accel_bias_random_walk=1e-3,
        foot_slip_noise_density=0.05,
        initial_gyro_bias_std=0.01,
        initial_accel_bias_std=0.1,
    ),
    encoder_std_rad=2e-3,
    min_foot_std_m=2e-3,
    settle_s=0.0,
    settle_vertical_only=False,
)
_STONE_PITCH_M = 0.2  # a block (0.1524 m) and a 5-8 cm gap: about 0.2-0.23 m per row
RELATIVE_WINDOW_M = 1.0  # the hind legs step where the camera saw about 1 m earlier


@dataclass
class Recording:
    """Noisy readings (each with its ground truth) and the true IMU biases at each."""

    name: str
    readings: list[SensorReadings]
    gyro_bias_rps: FloatArray  # (n, 3) body frame
    accel_bias_mps2: FloatArray  # (n, 3)
    fell: bool
    #: (n, 12) N m: the torques applied over the interval ending at each reading (the
    #: controller's command at the one before; zeros at the first), for the creep model.
    torques_nm: FloatArray | None = None


class _Recorder:
    def __init__(self, inner: object, world: World) -> None:
        self.inner, self.world = inner, world
        self.readings: list[SensorReadings] = []
        self.bias: list[FloatArray] = []
        self.torques: list[FloatArray] = []
        self._tau = np.zeros(12)  # the command in force since the last reading

    def _keep(self, readings: SensorReadings) -> None:
        if self.readings and readings.t_s <= self.readings[-1].t_s:
            return
        self.readings.append(readings)
        self.torques.append(self._tau)
        noise = self.world.sensor_noise
        zero = np.zeros(3)
        self.bias.append(
            np.concatenate(
                [zero, zero] if noise is None else [noise.gyro_bias_rps, noise.accel_bias_mps2]
            )
        )

    def reset(self, readings: SensorReadings) -> None:
        self._keep(readings)
        self.inner.reset(readings)  # type: ignore[attr-defined]

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        self._keep(readings)
        self._tau = np.array(self.inner.step(t_s, readings), dtype=np.float64)  # type: ignore[attr-defined]
        return self._tau


def record(
    terrain: str, speed_mps: float, seed: int, noisy: bool, seconds: float = 20.0
) -> Recording:
    """One trot (``terrain`` "flat" or a stone kind, course ``seed``) with the A1 sensor
    model seeded ``seed`` (``noisy``) or perfect sensors."""
    from stepstone.stack.trot import TrotController, TrotControllerConfig
    from stepstone.terrain import TerrainConfig, make_terrain

    noise = SensorNoiseConfig.a1(seed) if noisy else SensorNoiseConfig.noise_free(seed)
    command = VelocityCommand(vx_mps=speed_mps)
    ctrl: object
    if terrain == "flat":
        tc = TerrainConfig(kind="flat", seed=seed, flat_length_m=30.0)
        world_terrain = make_terrain(tc)
        ctrl = TrotController(TrotControllerConfig(reference="library", command=command))
    else:
        world_terrain, ctrl = _stones(terrain, speed_mps, seed, seconds, "oracle")
    world = World(world_terrain, WorldConfig(oracle=True, sensor_noise=noise))
    rec = _Recorder(ctrl, world)
    result = run_trial(world, rec, RunConfig(duration_s=seconds, record=False))
    world.close()
    bias = np.array(rec.bias)
    name = f"{terrain} {speed_mps:g} m/s s{seed}"
    fell = result.outcome.kind.value == "fall"
    return Recording(name, rec.readings, bias[:, :3], bias[:, 3:], fell, np.array(rec.torques))


def _stones(terrain: str, speed_mps: float, seed: int, seconds: float, state: str) -> tuple:
    from stepstone.stack.stones import StoneTrotConfig, StoneTrotController, with_course
    from stepstone.terrain import TerrainConfig, make_terrain

    n_stones = math.ceil(speed_mps * seconds / _STONE_PITCH_M)  # a course for ``seconds``
    tc = TerrainConfig(kind=terrain, seed=seed, gap_min_m=0.05, gap_max_m=0.08, n_stones=n_stones)
    world_terrain = make_terrain(tc)
    cfg = StoneTrotConfig(state_source=state, map_source="oracle")
    command = VelocityCommand(vx_mps=speed_mps)
    cfg = with_course(replace(cfg, trot=replace(cfg.trot, command=command)), tc)
    return world_terrain, StoneTrotController(cfg, terrain=world_terrain)


class _LoopRecorder(_Recorder):
    """Keeps the estimate that drove the stack (its filter's, before the height offset)."""

    estimates: list[object]

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        tau = self.inner.step(t_s, readings)  # type: ignore[attr-defined]
        if not self.readings or readings.t_s > self.readings[-1].t_s:
            self._keep(readings)
            self.estimates.append(self.inner.state_source.estimate)  # type: ignore[attr-defined]
        return tau


def record_in_loop(terrain: str, speed_mps: float, seed: int, seconds: float = 20.0) -> Trace:
    """The stone stack on its own estimator (map oracle) under the A1 sensor model."""
    world_terrain, ctrl = _stones(terrain, speed_mps, seed, seconds, "estimator")
    world = World(world_terrain, WorldConfig(oracle=True, sensor_noise=SensorNoiseConfig.a1(seed)))
    rec = _LoopRecorder(ctrl, world)
    rec.estimates = []
    run_trial(world, rec, RunConfig(duration_s=seconds, record=False))
    world.close()
    bias = np.array(rec.bias)
    return _trace(rec.readings, rec.estimates, bias)


@dataclass
class Trace:
    """Per-step estimate errors of one replay."""

    t_s: FloatArray
    p_true: FloatArray  # (n, 3)
    p_est: FloatArray  # (n, 3)
    R_err: FloatArray  # (n, 3, 3) R_est R_true^T
    xi: FloatArray  # (n, 9) right-invariant error of (R, v, p)
    cov: FloatArray  # (n, 9, 9)
    bias_err: FloatArray  # (n, 6) estimated minus true (gyro, accel)


def replay(
    rec: Recording, config: BaseEstimatorConfig | None = None, tilt_std_rad: float | None = None
) -> Trace:
    """The estimator over ``rec``, started at the true pose (as a run starts on a known
    platform), readings stripped of their ground truth; ``tilt_std_rad``: a roll/pitch
    prior σ in place of the config's (a start attitude from the feet on level ground,
    :func:`level_attitude_from_feet`)."""
    est = BaseStateEstimator(config)
    first = rec.readings[0]
    assert first.oracle is not None
    cov = est.config.inekf.initial_covariance()
    if tilt_std_rad is not None:
        cov[0, 0] = cov[1, 1] = tilt_std_rad**2
    est.reset(first.oracle.base, first.t_s, cov)
    torques = getattr(rec, "torques_nm", None)  # (recordings made before it: None)
    estimates = [
        est.update(replace(r, oracle=None), None if torques is None else torques[k])
        for k, r in enumerate(rec.readings[1:], start=1)
    ]
    bias = np.concatenate([rec.gyro_bias_rps, rec.accel_bias_mps2], axis=1)
    return _trace(rec.readings[1:], estimates, bias[1:])


def _trace(readings: list[SensorReadings], estimates: list, bias: FloatArray) -> Trace:
    n = len(readings)
    t = np.empty(n)
    p_true, p_est, xi = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 9))
    r_err, cov = np.empty((n, 3, 3)), np.empty((n, 9, 9))
    b_err = np.empty((n, 6))
    for i, (r, e) in enumerate(zip(readings, estimates, strict=True)):
        truth = r.oracle
        assert truth is not None
        b = truth.base
        re = e.R_world_body @ b.R_world_body.T
        t[i], p_true[i], p_est[i], r_err[i], cov[i] = r.t_s, b.p_world, e.p_world, re, e.covariance
        xi[i, :3] = so3.log(re)
        xi[i, 3:6] = e.v_world - re @ b.v_world
        xi[i, 6:] = e.p_world - re @ b.p_world
        b_err[i] = np.concatenate([e.bias_gyro, e.bias_accel]) - bias[i]
    return Trace(t, p_true, p_est, r_err, xi, cov, b_err)


def _nees_inside(err: FloatArray, cov: FloatArray) -> tuple[float, float]:
    """Time-averaged NEES and the fraction of steps inside the two-sided 95 % bounds."""
    nees = np.einsum("ni,ni->n", err, np.linalg.solve(cov, err[..., None])[..., 0])
    dof = err.shape[1]
    lo, hi = chi2.ppf(0.025, dof), chi2.ppf(0.975, dof)
    return float(nees.mean()), float(((nees >= lo) & (nees <= hi)).mean())


def relative_drift_m(
    tr: Trace, window_m: float = RELATIVE_WINDOW_M, horizontal: bool = False
) -> tuple[float, float]:
    """(RMS, max) error, m, of where a point seen ``window_m`` of travel earlier is put
    relative to the robot now: the map is built and used in the estimator's frame, so a
    stone seen at t1 (true position p2, under the robot at t2) is placed at
    p̂1 + R_err1 (p2 − p1); the robot thinks it is at p̂2. ``horizontal``: the error's
    x–y part only (where a foot lands; the map's heights are relative to the stones')."""
    travel = np.concatenate(
        [[0.0], np.cumsum(np.linalg.norm(np.diff(tr.p_true[:, :2], axis=0), axis=1))]
    )
    j = np.searchsorted(travel, travel + window_m)
    ok = j < len(travel)
    i, j = np.nonzero(ok)[0], j[ok]
    if i.size == 0:
        return float("nan"), float("nan")
    seen = tr.p_est[i] + np.einsum("nab,nb->na", tr.R_err[i], tr.p_true[j] - tr.p_true[i])
    diff = seen - tr.p_est[j]
    err = np.linalg.norm(diff[:, :2] if horizontal else diff, axis=1)
    return float(np.sqrt(np.mean(err**2))), float(err.max())


def metrics(tr: Trace, skip_s: float = 1.0) -> dict[str, float]:
    """Drift, consistency and σ-vs-error figures of one replay (NEES after ``skip_s``)."""
    distance = float(np.linalg.norm(np.diff(tr.p_true[:, :2], axis=0), axis=1).sum())
    err = tr.p_est - tr.p_true
    yaw = np.array([yaw_of(r) for r in tr.R_err])
    late = tr.t_s >= tr.t_s[0] + skip_s
    nees9, in9 = _nees_inside(tr.xi[late], tr.cov[late])
    obs = [0, 1, 3, 4, 5]  # roll, pitch (world), velocity: the observable part
    nees5, in5 = _nees_inside(tr.xi[late][:, obs], tr.cov[late][:, obs][:, :, obs])
    rel_rms, rel_max = relative_drift_m(tr)
    rel_xy_rms, rel_xy_max = relative_drift_m(tr, horizontal=True)
    sigma_tilt = np.sqrt(0.5 * (tr.cov[late, 0, 0] + tr.cov[late, 1, 1]))
    err_tilt = np.sqrt(0.5 * (tr.xi[late, 0] ** 2 + tr.xi[late, 1] ** 2))
    return {
        "distance_m": distance,
        "drift_pct": 100.0 * float(np.linalg.norm(err[-1, :2])) / max(distance, 1e-9),
        "yaw_per_m": abs(float(yaw[-1])) / max(distance, 1e-9),
        "z_err_final_m": float(err[-1, 2]),
        "z_err_max_m": float(np.abs(err[:, 2]).max()),
        "rel_rms_m": rel_rms,
        "rel_max_m": rel_max,
        "rel_xy_rms_m": rel_xy_rms,
        "rel_xy_max_m": rel_xy_max,
        "nees9": nees9,
        "in95_9": in9,
        "nees5": nees5,
        "in95_5": in5,
        "tilt_sigma_rad": float(sigma_tilt.mean()),
        "tilt_err_rad": float(np.sqrt(np.mean(err_tilt**2))),
        "bg_err_z_rps": float(abs(tr.bias_err[-1, 2])),
    }
