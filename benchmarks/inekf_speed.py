"""Time the contact-aided InEKF: propagate + correct per 1 kHz step (median, p99, in µs).

Runs a trot-like contact schedule (diagonal pairs alternating every 0.25 s with a 20 ms
four-foot overlap, so feet are added and marginalised) on noisy standing readings, with
the bias-augmented filter (default) and without biases; also the cost of building (and
validating) the ``ImuSample`` and ``LegMeasurement`` of a step, which callers pay too.
BLAS is pinned to one thread before numpy loads (tiny matrices only lose from threading;
set the same in a controller).

    python benchmarks/inekf_speed.py [--steps 20000]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.estimation import (  # noqa: E402
    BaseEstimate,
    ImuSample,
    InEKFConfig,
    InvariantEKF,
    LegMeasurement,
)

FEET_BODY = np.array(
    [[0.18, -0.13, -0.28], [0.18, 0.13, -0.28], [-0.18, -0.13, -0.28], [-0.18, 0.13, -0.28]]
)


def _contacts(t: float) -> np.ndarray:
    phase = t % 0.5
    if min(phase % 0.25, 0.25 - phase % 0.25) < 0.01:
        return np.ones(4, dtype=bool)
    first = phase < 0.25
    return np.array([first, not first, not first, first])


def run(estimate_bias: bool, steps: int, seed: int) -> dict[str, np.ndarray]:
    cfg = InEKFConfig(estimate_bias=estimate_bias)
    dt = 1e-3
    rng = np.random.default_rng(seed)
    gyro = rng.normal(0.0, 0.3, (steps, 3))
    accel = np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 3.0, (steps, 3))
    feet = FEET_BODY + rng.normal(0.0, 0.01, (steps, 4, 3))
    contacts = [_contacts(k * dt) for k in range(steps)]
    build = np.empty(steps)  # validating construction of the two readings
    imus, legs = [], []
    for k in range(steps):
        t0 = time.perf_counter_ns()
        imus.append(ImuSample(gyro[k], accel[k], dt))
        legs.append(LegMeasurement(contacts[k], feet[k]))
        build[k] = time.perf_counter_ns() - t0
    ekf = InvariantEKF(
        cfg, BaseEstimate(np.eye(3), np.zeros(3), np.array([0, 0, 0.28]), cfg.initial_covariance())
    )
    both, prop, corr = (np.empty(steps) for _ in range(3))
    clock = time.perf_counter_ns
    for k in range(steps):
        t0 = clock()
        ekf.propagate(imus[k])
        t1 = clock()
        ekf.correct(legs[k])
        t2 = clock()
        prop[k], corr[k], both[k] = t1 - t0, t2 - t1, t2 - t0
    warm = steps // 10  # skip the warm-up
    change = np.array(
        [k > 0 and bool((contacts[k] != contacts[k - 1]).any()) for k in range(steps)]
    )
    change[:warm] = False
    return {
        "propagate+correct": both[warm:],
        "  at contact change": both[change],
        "propagate": prop[warm:],
        "correct": corr[warm:],
        "build readings": build[warm:],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.processor()}")
    print(f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, steps={args.steps}")
    for estimate_bias in (True, False):
        label = "with biases (27x27 P at 4 feet)" if estimate_bias else "no biases (21x21 P)"
        print(f"\n{label}")
        for name, ns in run(estimate_bias, args.steps, args.seed).items():
            us = ns / 1e3
            print(
                f"  {name:20s} median {np.median(us):7.1f} µs   p99 {np.percentile(us, 99):7.1f} µs"
                f"   mean {us.mean():7.1f} µs"
            )


if __name__ == "__main__":
    main()
