"""Full-stack trials' wall time, real-time factor and an outcome fingerprint, for speed work.

Runs a few fixed full-stack stone trials (the robot's own sensors, as campaigns make them:
``stack_profile.stone_trial``) for ``--seconds`` simulated seconds and prints, per trial,
the loop's wall time and real-time factor and a hash of its outcome and final state. Run
it on two commits (e.g. ``PYTHONPATH=<worktree>/src``) interleaved on the same machine:
equal hashes mean a change kept every trial bit for bit, and the walls compare its speed.
``--stages`` adds the wall time of each stage (timers around the stages' entry points,
unprofiled: cProfile's ``stack_profile.py`` inflates Python-heavy stages).

    python benchmarks/stack_speed.py [--seconds 8] [--stages]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import functools  # noqa: E402
import hashlib  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

from stack_profile import stone_trial  # noqa: E402
from stepstone.control.gvmpc import Gvmpc  # noqa: E402
from stepstone.perception.pipeline import PerceptionPipeline  # noqa: E402
from stepstone.planning.footsteps import FootstepPlanner  # noqa: E402
from stepstone.planning.gait_selection import SteppedGaitReference  # noqa: E402
from stepstone.sim.depth_camera import DepthCamera  # noqa: E402
from stepstone.sim.loop import RunConfig, run_trial  # noqa: E402
from stepstone.sim.world import World  # noqa: E402
from stepstone.stack.sensing import CameraFootholds, EstimatedState  # noqa: E402

TRIALS = (
    ("gvmpc", "aligned", 300),
    ("gvmpc", "random", 301),
    ("jacobian-library", "staggered", 302),
)

#: stage → (class, method) whose calls are timed.
STAGES: dict[str, tuple[type, str]] = {
    "state estimator": (EstimatedState, "update"),
    "camera capture": (DepthCamera, "capture"),
    "map update": (PerceptionPipeline, "integrate"),
    "segmentation + foothold map": (CameraFootholds, "footholds"),
    "footstep planner": (FootstepPlanner, "plan"),
    "gait reference": (SteppedGaitReference, "trajectory"),
    "GVMPC solve": (Gvmpc, "solve"),
    "physics and sensors (World.step)": (World, "step"),
}


def _timed(totals: dict[str, float], label: str, f: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            totals[label] = totals.get(label, 0.0) + time.perf_counter() - t0

    return wrapper


def run(controller: str, kind: str, seed: int, seconds: float) -> tuple[float, float, str]:
    """(loop wall s, simulated s, fingerprint) of one trial."""
    _, world, ctrl = stone_trial(controller, kind, seed)
    try:
        t0 = time.perf_counter()
        result = run_trial(world, ctrl, RunConfig(duration_s=seconds, record=False))
        wall = time.perf_counter() - t0
        state = world.base_state()
    finally:
        world.close()
    text = repr(result.outcome) + repr(state.p_world.tolist()) + repr(state.v_world.tolist())
    return wall, result.outcome.duration_s, hashlib.sha1(text.encode()).hexdigest()[:12]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--stages", action="store_true", help="time each stage too")
    args = parser.parse_args()
    totals: dict[str, float] = {}
    if args.stages:
        for label, (cls, name) in STAGES.items():
            setattr(cls, name, _timed(totals, label, getattr(cls, name)))
    print(f"# load {os.getloadavg()[0]:.2f}; {args.seconds:g} s simulated per trial")
    wall_total = 0.0
    for controller, kind, seed in TRIALS:
        wall, sim_s, fingerprint = run(controller, kind, seed, args.seconds)
        wall_total += wall
        print(f"{kind} {seed} {controller}: wall {wall:.2f} s, real-time factor "
              f"{sim_s / wall:.2f}, fingerprint {fingerprint}")  # fmt: skip
    for label, seconds in totals.items():
        print(f"  {label:34s} {seconds:6.2f} s  {100 * seconds / wall_total:5.1f} % of the loops")
    print(f"# load {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
