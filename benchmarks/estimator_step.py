"""Time the stack's whole estimator step per sensor reading (µs): what a stone trial pays.

Records the readings of a full-stack trial (``gvmpc`` on an aligned course, the robot's
own sensors with their default noise), then replays them through a fresh
:class:`~stepstone.stack.sensing.EstimatedState` — leg kinematics, encoder covariance,
rolling feet, the settling model, the InEKF's propagate and correct, the estimate and the
legs' height — several times and prints the best and median pass. The stack runs it at
the 500 Hz control rate, so 100 µs per reading is 0.05 wall s per simulated s.

    python benchmarks/estimator_step.py [--seconds 6] [--repeats 7]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from stepstone.sim.loop import RunConfig, run_trial  # noqa: E402
from stepstone.sim.types import BaseState, FloatArray, SensorReadings  # noqa: E402
from stepstone.sim.world import World  # noqa: E402
from stepstone.stack import sensing  # noqa: E402
from stepstone.stack.registry import controller_entry  # noqa: E402
from stepstone.stack.stones_config import stone_world_config, with_course  # noqa: E402
from stepstone.terrain import TerrainConfig, make_terrain  # noqa: E402


def recorded_readings(seconds: float, seed: int) -> list[SensorReadings]:
    """The readings the estimator saw in a ``seconds`` long trial (images dropped)."""
    seen: list[SensorReadings] = []
    original = sensing.EstimatedState.update

    def recording(
        self: sensing.EstimatedState,
        readings: SensorReadings,
        joint_torques_nm: FloatArray | None = None,
    ) -> BaseState:
        seen.append(dataclasses.replace(readings, depth=None, oracle=None))
        return original(self, readings, joint_torques_nm)

    entry = controller_entry("gvmpc")
    tc = TerrainConfig(kind="aligned", seed=seed)
    config = with_course(entry.default_config, tc)
    terrain = make_terrain(tc)
    world = World(terrain, stone_world_config(config))
    sensing.EstimatedState.update = recording  # type: ignore[method-assign]
    try:
        run_trial(world, entry.make(config, terrain), RunConfig(duration_s=seconds, record=False))
    finally:
        sensing.EstimatedState.update = original  # type: ignore[method-assign]
        world.close()
    return seen


def replay_us(readings: list[SensorReadings]) -> float:
    """Mean µs per reading of one pass over ``readings`` with a fresh estimator."""
    state = sensing.EstimatedState()
    state.reset(readings[0])
    t0 = time.perf_counter()
    for r in readings[1:]:
        state.update(r)
    return 1e6 * (time.perf_counter() - t0) / (len(readings) - 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--seed", type=int, default=300)
    args = parser.parse_args()
    readings = recorded_readings(args.seconds, args.seed)
    passes = [replay_us(readings) for _ in range(args.repeats)]
    print(
        f"# {len(readings)} readings of gvmpc on aligned {args.seed}; load {os.getloadavg()[0]:.2f}"
    )
    print(
        f"estimator step: best {min(passes):.1f} µs, median {statistics.median(passes):.1f} µs "
        f"per reading ({args.repeats} passes); at 500 Hz "
        f"{500e-6 * min(passes):.3f} wall s per simulated s"
    )


if __name__ == "__main__":
    main()
