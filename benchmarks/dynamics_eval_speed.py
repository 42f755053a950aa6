"""Time the symbolic full-order dynamics: build time, SX graph size, numeric evaluation.

For each CasADi Function of :func:`stepstone.library.a1_dynamics` (MuJoCo coordinates)
and :func:`stepstone.library.a1_euler_dynamics` (ZYX Euler coordinates) this prints the
number of SX nodes and the median / p90 wall time of one numeric call from Python with
numpy arguments (µs; that includes CasADi's Python call overhead of a few µs).  MuJoCo's
own ``mj_forward`` + ``mj_fullM`` at the same state is timed for scale.  BLAS is pinned to
one thread before numpy loads.

    python benchmarks/dynamics_eval_speed.py [--repeats 2000]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from functools import partial  # noqa: E402
from typing import Any  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from stepstone.robot import a1, mjcf  # noqa: E402
from stepstone.trajopt import build_dynamics, build_euler_dynamics  # noqa: E402


def _time_us(call: Callable[[], Any], repeats: int) -> tuple[float, float]:
    """Median and 90th percentile of ``repeats`` timed calls, µs."""
    for _ in range(min(100, repeats)):
        call()
    samples = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        call()
        samples[i] = time.perf_counter() - t0
    return float(np.median(samples) * 1e6), float(np.percentile(samples, 90) * 1e6)


def main() -> None:
    """Build, size and time the dynamics Functions; print a table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2000)
    args = parser.parse_args()
    model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())

    t0 = time.perf_counter()
    dyn = build_dynamics(model)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    edyn = build_euler_dynamics(dyn)
    t_build_euler = time.perf_counter() - t0

    rng = np.random.default_rng(0)
    quat = rng.normal(size=4)
    qpos = np.concatenate([[0, 0, 0.3], quat / np.linalg.norm(quat), a1.NOMINAL_JOINT_ANGLES_RAD])
    qvel = rng.normal(size=18)
    q_e = np.concatenate([[0, 0, 0.3], rng.uniform(-0.3, 0.3, 3), a1.NOMINAL_JOINT_ANGLES_RAD])
    cases: list[tuple[str, Any, tuple[np.ndarray, ...]]] = [
        ("mass_matrix D(q)", dyn.mass_matrix, (qpos,)),
        ("bias_forces C v + G", dyn.bias_forces, (qpos, qvel)),
        ("inverse_dynamics", dyn.inverse_dynamics, (qpos, qvel, qvel)),
        ("foot_positions", dyn.foot_positions, (qpos,)),
        ("foot_jacobians (4)", dyn.foot_jacobians, (qpos,)),
        ("foot_jacobian_dot_times_v", dyn.foot_jacobian_dot_times_v, (qpos, qvel)),
        ("euler mass_matrix D_e", edyn.mass_matrix, (q_e,)),
        ("euler bias_forces", edyn.bias_forces, (q_e, qvel)),
        ("euler foot_jacobians", edyn.foot_jacobians, (q_e,)),
    ]
    print(f"stepstone dynamics_eval_speed on {platform.processor() or platform.machine()}")
    print(f"build (MuJoCo coords): {t_build * 1e3:.1f} ms")
    print(f"build (Euler wrapper): {t_build_euler * 1e3:.1f} ms")
    print(f"{'function':<28} {'SX nodes':>9} {'median µs':>10} {'p90 µs':>8}")
    for name, fn, fargs in cases:
        med, p90 = _time_us(partial(fn, *fargs), args.repeats)
        print(f"{name:<28} {fn.n_nodes():>9d} {med:>10.1f} {p90:>8.1f}")

    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos, qvel
    full = np.zeros((model.nv, model.nv))

    def mujoco_reference() -> None:
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)

    med, p90 = _time_us(mujoco_reference, args.repeats)
    print(f"{'[ref] mj_forward + mj_fullM':<28} {'-':>9} {med:>10.1f} {p90:>8.1f}")


if __name__ == "__main__":
    main()
