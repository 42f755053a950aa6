"""Where a full-stack stone trial's time goes: wall seconds per simulated second, by stage.

Runs one trial of a stone controller (default ``gvmpc``, the robot's own sensors) under
cProfile and reports the cumulative time of each stage's entry point: the state
estimator, the camera's capture (render + noise), the map update (fusion), the
segmentation and foothold map, the footstep planner, gait selection, the stance MPC, and
the physics (MuJoCo's step); "rest" is the trial's total less those. cProfile inflates
Python-heavy stages, so the total is slower than an unprofiled run (printed beside it).

    python benchmarks/stack_profile.py [--controller gvmpc] [--terrain aligned] [--seed 300]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import cProfile  # noqa: E402
import pstats  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

from stepstone.control.gvmpc import Gvmpc  # noqa: E402
from stepstone.planning.footsteps import FootstepPlanner  # noqa: E402
from stepstone.planning.gait_selection import SteppedGaitReference  # noqa: E402
from stepstone.sim.depth_camera import DepthCamera  # noqa: E402
from stepstone.sim.loop import RunConfig, TrialResult, run_trial  # noqa: E402
from stepstone.sim.world import World  # noqa: E402
from stepstone.stack.registry import controller_entry  # noqa: E402
from stepstone.stack.sensing import CameraFootholds, EstimatedState  # noqa: E402
from stepstone.stack.stones_config import stone_world_config, with_course  # noqa: E402
from stepstone.terrain import Terrain, TerrainConfig, make_terrain  # noqa: E402

#: stage → its entry point (cumulative time counted): a function (matched by its code
#: object's file, first line and name, so edits elsewhere in a file do not break it) or
#: the name of a built-in.
STAGES: dict[str, Callable[..., object] | str] = {
    "state estimator": EstimatedState.update,
    "camera capture": DepthCamera.capture,
    "map update": CameraFootholds.update,
    "segmentation + foothold map": CameraFootholds.footholds,
    "footstep planner": FootstepPlanner.plan,
    "gait selection": SteppedGaitReference.trajectory,
    "stance MPC": Gvmpc.solve,
    "physics (mj_step)": "<built-in method mujoco._functions.mj_step>",
}


def _key(entry: Callable[..., object] | str) -> tuple[str, int, str]:
    if isinstance(entry, str):
        return ("~", 0, entry)
    code = entry.__code__
    return (code.co_filename, code.co_firstlineno, code.co_name)


def stone_trial(controller: str, terrain_kind: str, seed: int) -> tuple[Terrain, World, Any]:
    """The course, world and controller of one full-stack stone trial, as campaigns make
    them (the controller's defaults, seeded by the course)."""
    entry = controller_entry(controller)
    tc = TerrainConfig(kind=terrain_kind, seed=seed)
    config = with_course(entry.default_config, tc)
    terrain = make_terrain(tc)
    return terrain, World(terrain, stone_world_config(config)), entry.make(config, terrain)


def trial(controller: str, terrain_kind: str, seed: int, duration_s: float) -> TrialResult:
    _, world, ctrl = stone_trial(controller, terrain_kind, seed)
    try:
        return run_trial(world, ctrl, RunConfig(duration_s=duration_s, record=False))
    finally:
        world.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="gvmpc")
    parser.add_argument("--terrain", default="aligned")
    parser.add_argument("--seed", type=int, default=300)
    parser.add_argument("--duration", type=float, default=25.0)
    args = parser.parse_args()
    t0 = time.perf_counter()
    plain = trial(args.controller, args.terrain, args.seed, args.duration)
    wall_plain = time.perf_counter() - t0
    sim_s = plain.outcome.duration_s
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    trial(args.controller, args.terrain, args.seed, args.duration)
    prof.disable()
    wall_prof = time.perf_counter() - t0
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    print(
        f"# {args.controller} on {args.terrain} {args.seed}: {plain.outcome.kind.value}, "
        f"{sim_s:.1f} s simulated; load {os.getloadavg()[0]:.2f}"
    )
    print(f"unprofiled: {wall_plain:.1f} s wall, real-time factor {sim_s / wall_plain:.2f}")
    print(f"profiled:   {wall_prof:.1f} s wall ({wall_prof / sim_s:.2f} wall s per simulated s)")
    counted = 0.0
    for stage, entry in STAGES.items():
        value = stats.get(_key(entry))
        cum = float(value[3]) if value is not None else 0.0
        counted += cum
        print(f"  {stage:28s} {cum / sim_s:6.3f} wall s per simulated s")
    print(f"  {'rest (legs, loop, scoring)':28s} {(wall_prof - counted) / sim_s:6.3f}")


if __name__ == "__main__":
    main()
