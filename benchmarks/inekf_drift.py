"""InEKF drift on a simulated trot: position drift as % of distance, yaw drift per metre.

The trot controller runs on ground truth (so the walk is the same whatever the filter
does); alongside it a :class:`BaseStateEstimator` sees only the A1's sensors (IMU,
encoders, foot contact switches) and estimates the trunk pose.  Printed per run: distance
travelled, final position error (and as % of distance), yaw error per metre, and the
time-averaged NEES of the (R, v, p) error against its 9-dof chi-square mean.

    python benchmarks/inekf_drift.py [--seconds 20]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time

import numpy as np

from stepstone.estimation.base_estimator import BaseEstimatorConfig, BaseStateEstimator
from stepstone.geometry import so3, yaw_of
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.types import FloatArray, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.trot import TrotController, TrotControllerConfig
from stepstone.terrain import TerrainConfig, make_terrain


class EstimatingController:
    """Runs the trot on ground truth and the estimator beside it, recording both."""

    def __init__(self, trot: TrotController, config: BaseEstimatorConfig | None = None) -> None:
        self.trot = trot
        self.estimator = BaseStateEstimator(config)
        self.rows: list[tuple[float, FloatArray, FloatArray, float]] = []
        self.nees: list[float] = []

    def reset(self, readings: SensorReadings) -> None:
        assert readings.oracle is not None
        self.estimator.reset(readings.oracle.base, readings.t_s)
        self.trot.reset(readings)

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        est = self.estimator.update(readings)
        truth = readings.oracle
        assert truth is not None
        # Right-invariant error of (R, v, p), the filter's own coordinates for NEES.
        R_err = est.R_world_body @ truth.base.R_world_body.T
        xi = np.concatenate(
            [
                so3.log(R_err),
                est.v_world - R_err @ truth.base.v_world,
                est.p_world - R_err @ truth.base.p_world,
            ]
        )
        nees = float(xi @ np.linalg.solve(est.covariance, xi))
        yaw_err = yaw_of(R_err)
        self.rows.append((t_s, est.p_world - truth.base.p_world, truth.base.p_world, yaw_err))
        self.nees.append(nees)
        return self.trot.step(t_s, readings)


def run(
    command: VelocityCommand, seconds: float, config: BaseEstimatorConfig | None = None
) -> dict[str, float]:
    world = World(
        make_terrain(TerrainConfig(kind="flat", seed=0, flat_length_m=40.0)),
        WorldConfig(oracle=True),
    )
    ctrl = EstimatingController(TrotController(TrotControllerConfig(command=command)), config)
    t0 = time.perf_counter()
    result = run_trial(world, ctrl, RunConfig(duration_s=seconds, record=False))
    wall = time.perf_counter() - t0
    _, err, _, yaw_err = ctrl.rows[-1]
    path = np.array([r[2] for r in ctrl.rows])
    distance = float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum())
    nees = np.array(ctrl.nees)
    return {
        "fell": float(result.outcome.kind.value == "fall"),
        "distance_m": distance,
        "pos_err_m": float(np.linalg.norm(err[:2])),
        "z_err_m": float(err[2]),
        "pos_drift_pct": 100.0 * float(np.linalg.norm(err[:2])) / max(distance, 1e-9),
        "yaw_err_rad": yaw_err,
        "yaw_per_m": yaw_err / max(distance, 1e-9),
        "nees_mean": float(nees[len(nees) // 10 :].mean()),
        "wall_s": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    cases = [
        ("0.25 m/s", VelocityCommand(vx_mps=0.25)),
        ("0.5 m/s", VelocityCommand(vx_mps=0.5)),
        ("1.0 m/s", VelocityCommand(vx_mps=1.0)),
        ("0.25 m/s + 0.5 rad/s", VelocityCommand(vx_mps=0.25, yaw_rate_radps=0.5)),
    ]
    print(
        f"InEKF on a {args.seconds:g} s flat trot (controller on ground truth; filter on "
        "IMU + encoders + contact switches, default noise model, noise-free sensors)"
    )
    print(
        f"{'command':<22} {'dist m':>7} {'xy err m':>9} {'drift %':>8} {'z err m':>8} "
        f"{'yaw err rad':>11} {'yaw/m':>8} {'NEES':>6}"
    )
    for name, cmd in cases:
        r = run(cmd, args.seconds)
        print(
            f"{name:<22} {r['distance_m']:7.2f} {r['pos_err_m']:9.3f} {r['pos_drift_pct']:8.2f} "
            f"{r['z_err_m']:+8.3f} {r['yaw_err_rad']:+11.4f} {r['yaw_per_m']:+8.4f} "
            f"{r['nees_mean']:6.1f}"
        )
    print(
        "NEES: time-averaged normalised estimation error squared of (R, v, p), 9 dof: a "
        "consistent filter averages ~9 (the simulated sensors are noise-free, so a much "
        "smaller value means the default noise model is pessimistic)"
    )


if __name__ == "__main__":
    main()
