"""Real-time factor of the standing loop (simulated seconds per wall second).

Runs the standing controller for a few simulated seconds on each terrain kind,
several times, and prints the median real-time factor, with and without the log.

    python benchmarks/sim_speed.py [--seconds 5] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco

from stepstone.control.standing import StandingController
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.world import World
from stepstone.terrain import TERRAIN_KINDS, TerrainConfig, make_terrain


def real_time_factor(kind: str, seconds: float, record: bool) -> float:
    world = World(make_terrain(TerrainConfig(kind=kind, seed=0)))
    controller = StandingController()
    t0 = time.perf_counter()
    result = run_trial(world, controller, RunConfig(duration_s=seconds, record=record))
    return result.outcome.duration_s / (time.perf_counter() - t0)


def physics_only_factor(seconds: float) -> float:
    world = World(make_terrain(TerrainConfig(kind="random", seed=0)))
    n = round(seconds / world.config.physics_dt_s)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(world.model, world.data)
    return seconds / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"standing loop, 1 kHz physics, 500 Hz control, {args.seconds:g} s x {args.repeats}")
    print(f"{'terrain':<10} {'RTF (log on)':>13} {'RTF (log off)':>14}")
    for kind in TERRAIN_KINDS:
        on = [real_time_factor(kind, args.seconds, True) for _ in range(args.repeats)]
        off = [real_time_factor(kind, args.seconds, False) for _ in range(args.repeats)]
        print(f"{kind:<10} {statistics.median(on):>13.1f} {statistics.median(off):>14.1f}")
    raw = [physics_only_factor(args.seconds) for _ in range(args.repeats)]
    print(f"MuJoCo mj_step alone (no controller, no sensing): RTF {statistics.median(raw):.1f}")


if __name__ == "__main__":
    main()
