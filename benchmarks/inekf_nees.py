"""InEKF consistency on a MuJoCo trot: observable NEES for three noise models.

The Monte Carlo of ``tests/estimation/test_inekf_mujoco_nees.py`` (one 4 s, 0.5 m/s flat
trot simulated once; seeded IMU, bias and encoder noise added to MuJoCo's readings; the
initial error drawn from the prior), run with

* ``defaults``: ``BaseEstimatorConfig()`` (slip 0.05 m/s/sqrt(Hz), 2 mm kinematic floor);
* ``calibrated, no settling``: slip and floor matched to the simulated stance feet;
* ``calibrated``: the same plus the touchdown settling model (the test's ``CALIBRATED``).

Printed: the measured stance-foot slip density per axis and touchdown sink (from ground
truth), and per model the fraction of steps after 0.5 s at which the N-run mean NEES of
(roll, pitch, velocity) lies inside / below / above the two-sided 95 % chi-square bounds,
its time average (5 for a consistent filter) and its maximum.

    python benchmarks/inekf_nees.py [--runs 10]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.stats import chi2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.estimation

from tests.estimation.test_inekf_mujoco_nees import (
    CALIBRATED,
    DURATION_S,
    OBSERVABLE,
    _Recorder,
    _run,
    _stances,
)

from stepstone.estimation.base_estimator import BaseEstimatorConfig
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TerrainConfig, make_terrain


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    args = parser.parse_args()
    world = World(
        make_terrain(TerrainConfig(kind="flat", seed=0, flat_length_m=10.0)),
        WorldConfig(oracle=True),
    )
    rec = _Recorder()
    run_trial(world, rec, RunConfig(duration_s=DURATION_S, record=False))
    readings = rec.readings
    stances = _stances(readings)
    dt = readings[-1].t_s - readings[-2].t_s
    k0 = round(CALIBRATED.settle_s / dt)
    disp = np.array([p[-1] - p[k0] for p in stances])
    span = np.array([(len(p) - 1 - k0) * dt for p in stances])
    density = np.sqrt((disp**2 / span[:, None]).mean(axis=0))
    sink = np.median([np.abs(p[:k0, 2] - p[0, 2]).max() for p in stances])
    print(f"MuJoCo trot 0.5 m/s, {DURATION_S:g} s, {len(stances)} stances")
    print(
        f"  settled stance-foot slip density (x, y, z): {np.round(density, 4)} m/s/sqrt(Hz); "
        f"median touchdown sink {1e3 * sink:.1f} mm in the first {CALIBRATED.settle_s:g} s"
    )
    n = args.runs
    low, high = chi2.ppf([0.025, 0.975], len(OBSERVABLE) * n) / n
    t = np.array([r.t_s for r in readings[1:]])
    print(f"\nobservable NEES (5 dof), mean of {n} runs vs [{low:.2f}, {high:.2f}]")
    print(f"  {'model':<26}{'inside':>8}{'below':>8}{'above':>8}{'mean':>8}{'max':>8}")
    models = [
        ("defaults", BaseEstimatorConfig()),
        (
            "calibrated, no settling",
            BaseEstimatorConfig(inekf=CALIBRATED.inekf, min_foot_std_m=CALIBRATED.min_foot_std_m),
        ),
        ("calibrated", CALIBRATED),
    ]
    for name, cfg in models:
        mean = np.mean([_run(seed, cfg, readings)[:, 1] for seed in range(n)], axis=0)[t > 0.5]
        print(
            f"  {name:<26}{np.mean((mean > low) & (mean < high)):8.3f}"
            f"{np.mean(mean <= low):8.3f}{np.mean(mean >= high):8.3f}"
            f"{mean.mean():8.2f}{mean.max():8.1f}"
        )


if __name__ == "__main__":
    main()
