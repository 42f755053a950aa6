"""Time the footstep planner along walks over seeded courses.

For each terrain kind and planner setting, walks as in ``tests/planning/test_footsteps.py``:
the feet from the nominal stance, the planner fed its own footholds step after step on the
oracle foothold map of the course (1.25 cm cells, the elevation map's), until every foot
is on the goal platform or the plan is infeasible. Prints per setting the median, 99th
percentile and largest time of one ``FootstepPlanner.plan`` call (validation, map lookups,
search, plan assembly; the map's construction is not timed), in ms of wall-clock and of
this process's CPU time (less disturbed by other load on a shared machine), and how the
walks ended. The first line gives the machine's load and the cost of one small numpy
operation, to compare figures across machines: the planner's time is mostly such calls.

    python benchmarks/footstep_planner.py [--seeds 3]
"""

from __future__ import annotations

import argparse
import os
import time
import timeit
from dataclasses import replace

import numpy as np

from stepstone.perception.footholds import FootholdMap
from stepstone.perception.grid import GridGeometry
from stepstone.perception.oracle import oracle_foothold_map
from stepstone.planning.footsteps import FootstepPlanner, FootstepPlannerConfig
from stepstone.provenance import source_fingerprint
from stepstone.terrain import NOMINAL_FOOT_Y_M, TerrainConfig, make_terrain

Y = NOMINAL_FOOT_Y_M
LINES = np.array([-Y, Y, -Y, Y])
RES_M = 0.0125


def course_map(kind: str, seed: int) -> tuple[float, FootholdMap]:
    """(goal x, oracle foothold map) of a seeded default course."""
    terrain = make_terrain(TerrainConfig(kind=kind, seed=seed))
    x0, x1, _, _ = terrain.bounds_xy()
    g = GridGeometry.around((0.5 * (x0 + x1), 0.0), (x1 - x0 + 0.4, 1.2), RES_M)
    return terrain.goal_x, oracle_foothold_map(terrain, g)


def walk(
    goal_x: float, fmap: FootholdMap, planner: FootstepPlanner, nominal: float
) -> tuple[list[float], list[float], str]:
    """Wall-clock and CPU times (s) of the plans of one walk, and how it ended."""
    feet = np.array([[0.183, -Y], [0.183, Y], [-0.183, -Y], [-0.183, Y]])
    swing = "FL+RR"
    wall: list[float] = []
    cpu: list[float] = []
    for _ in range(200):
        if np.all(feet[:, 0] >= goal_x + 0.05):
            return wall, cpu, "goal"
        t0, c0 = time.perf_counter(), time.process_time()
        plan = planner.plan(feet, swing, nominal, fmap, fmap, foot_line_y_m=LINES)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
        if not plan.feasible:
            return wall, cpu, f"stopped ({plan.blocked})"
        for side, leg in enumerate(plan.next_legs):
            feet[leg] = plan.next_targets_world[side]
        swing = "FR+RL" if swing == "FL+RR" else "FL+RR"
    return wall, cpu, "step limit"


def main() -> None:
    """Walk, time, print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--nominal", type=float, default=0.15, help="nominal step, m")
    args = parser.parse_args()
    a, b = np.ones((4, 50)), np.ones((4, 1))
    op_us = 1e6 * min(timeit.repeat(lambda: a + b, number=2000, repeat=5)) / 2000
    print(
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}, one small numpy "
        f"operation {op_us:.2f} µs; source {source_fingerprint()}"
    )
    base = FootstepPlannerConfig(step_range_m=(-0.2, 0.3))
    settings = {
        "default: look-ahead 3, 1 cm, ±6 cm by 1 cm": base,
        "look-ahead 2": replace(base, lookahead_steps_per_foot=2),
        "look-ahead 4": replace(base, lookahead_steps_per_foot=4),
        "resolution 5 mm": replace(base, resolution_m=0.005),
        "resolution 2.5 mm": replace(base, resolution_m=0.0025),
        "paper range ±0.2 m": replace(base, step_range_m=(-0.2, 0.2)),
    }
    print(
        f"nominal step {args.nominal} m, default courses (seeds 0..{args.seeds - 1}), "
        f"step range {base.step_range_m} m unless said"
    )
    kinds = ("aligned", "staggered", "random")
    maps = {kind: [course_map(kind, seed) for seed in range(args.seeds)] for kind in kinds}
    for name, cfg in settings.items():
        planner = FootstepPlanner(cfg)
        for kind in kinds:
            wall: list[float] = []
            cpu: list[float] = []
            ends: list[str] = []
            for goal_x, fmap in maps[kind]:
                w, c, end = walk(goal_x, fmap, planner, args.nominal)
                wall += w
                cpu += c
                ends.append(end)
            pw, pc = (1e3 * np.percentile(t, [50, 99, 100]) for t in (wall, cpu))
            print(
                f"{name:>42} {kind:>9}: wall median {pw[0]:.2f} p99 {pw[1]:.2f} max "
                f"{pw[2]:.2f} ms, CPU median {pc[0]:.2f} p99 {pc[1]:.2f} ms over {len(wall)} "
                f"plans; walks: {', '.join(ends)}"
            )


if __name__ == "__main__":
    main()
