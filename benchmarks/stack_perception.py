"""The closed loop's own map as its planner sees it: band scores during full-stack trials.

Each trial is the stone stack as ``stepstone eval`` runs it (default ``gvmpc``: the A1
sensor model in the world, the InEKF on it, the depth camera at 212 × 120 and 15 Hz with
its noise model, the self-filtered elevation map), on the course seeded ``--seeds``. At
every footstep plan the map that plan used (``StoneTrotController.last_map``, in the
estimator's frame) is scored against the ground truth in the bands ahead of the trunk
(:func:`stepstone.perception.bands.band_scores`: cells in a corridor |lateral| ≤ 0.25 m,
ahead only; 100 ``nearest_steppable`` queries per band), each cell first mapped to where
it really lies by the estimate's error at that moment (its yaw and xy against the truth):
what the planner will step on. Printed per terrain: the mean over plans of precision,
recall and IoU per band (plans whose band holds stones), the ``nearest_steppable``
answers inside the 5 cm margin, more than 1 cm inside it, and in a gap (pooled), the
stones in the band seen with a usable mask (pooled: ≥ half of their steppable cells in
the mask), the estimate's horizontal error at the plans, and the trials' outcomes.

    python benchmarks/stack_perception.py [--kinds aligned staggered random]
        [--seeds 7700 7701] [--controller gvmpc] [--duration 40]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.geometry.rotations import yaw_of  # noqa: E402
from stepstone.perception.bands import BANDS_M, band_scores  # noqa: E402
from stepstone.sim.loop import RunConfig, run_trial  # noqa: E402
from stepstone.sim.world import World  # noqa: E402
from stepstone.stack.stones import StoneTrotController  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stack_profile import stone_trial  # noqa: E402

CORRIDOR_M = 0.25  # lateral half-width of the scored region, m (where the feet step)


def _trial(controller: str, kind: str, seed: int, duration_s: float) -> dict[str, object]:
    """One full-stack trial; the band scores of every plan's map and the estimate's error."""
    terrain, world, ctrl = stone_trial(controller, kind, seed)
    if not isinstance(ctrl, StoneTrotController):
        raise SystemExit(f"{controller} is not a stone trot with a footstep planner")
    rng = np.random.default_rng(seed)
    scores: list[dict[str, float]] = []
    errors: list[float] = []
    seen = [0]

    def score(w: World) -> None:
        if len(ctrl.plans) == seen[0] or ctrl.last_map is None or ctrl.base is None:
            return
        seen[0] = len(ctrl.plans)
        est, true = ctrl.base, w.ground_truth().base
        d_yaw = yaw_of(true.R_world_body) - yaw_of(est.R_world_body)
        c, s = math.cos(d_yaw), math.sin(d_yaw)
        rot = np.array([[c, -s], [s, c]])
        p_est, p_true = est.p_world[:2], true.p_world[:2]

        def to_world(xy: np.ndarray) -> np.ndarray:
            return (xy - p_est) @ rot.T + p_true

        fmap = ctrl.last_map
        heading = yaw_of(est.R_world_body)
        rel = fmap.geometry.centers_xy() - p_est
        lateral = -rel[..., 0] * math.sin(heading) + rel[..., 1] * math.cos(heading)
        region = np.abs(lateral) <= CORRIDOR_M
        base_xy = (float(p_est[0]), float(p_est[1]))
        scores.append(band_scores(fmap, terrain, base_xy, heading, region, rng, to_world=to_world))
        errors.append(float(np.linalg.norm(p_est - p_true)))

    try:
        result = run_trial(
            world, ctrl, RunConfig(duration_s=duration_s, record=False), on_step=score
        )
    finally:
        world.close()
    return {"outcome": result.outcome.kind.value, "scores": scores, "errors": errors}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", nargs="+", default=["aligned", "staggered", "random"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[7700, 7701])
    parser.add_argument("--controller", default="gvmpc")
    parser.add_argument("--duration", type=float, default=40.0)
    args = parser.parse_args()
    print(f"# {args.controller}, full stack, seeds {args.seeds}; load {os.getloadavg()[0]:.2f}")
    for kind in args.kinds:
        runs = [_trial(args.controller, kind, seed, args.duration) for seed in args.seeds]
        scores = [s for r in runs for s in r["scores"]]  # type: ignore[attr-defined]
        errors = [e for r in runs for e in r["errors"]]  # type: ignore[attr-defined]
        outcomes = ", ".join(str(r["outcome"]) for r in runs)
        print(
            f"{kind}: {len(scores)} plans; outcomes {outcomes}; estimate's xy error at the "
            f"plans mean {1e3 * np.mean(errors):.1f} mm, max {1e3 * np.max(errors):.1f} mm"
        )
        for lo, hi in BANDS_M:
            key = f"{lo:.1f}-{hi:.1f}"
            cols: dict[str, list[float]] = defaultdict(list)
            answers = inside = deep = gap = stones = usable = 0.0
            for s in scores:
                if s[f"{key}_stones"] > 0:  # a band with stones ahead in it
                    for name in ("precision", "recall", "iou"):
                        cols[name].append(s[f"{key}_{name}"])
                n = s[f"{key}_answers"]
                answers += n
                inside += n * s[f"{key}_inside_margin"]
                deep += n * s[f"{key}_inside_margin_1cm"]
                gap += n * s[f"{key}_in_gap"]
                stones += s[f"{key}_stones"]
                usable += s[f"{key}_usable_stones"]
            print(
                f"  {key} m: precision {np.mean(cols['precision']):.3f}, recall "
                f"{np.mean(cols['recall']):.3f}, IoU {np.mean(cols['iou']):.3f}; "
                f"answers inside the margin {100 * inside / max(answers, 1):.2f} % (by > 1 cm "
                f"{100 * deep / max(answers, 1):.2f} %), in a gap "
                f"{100 * gap / max(answers, 1):.2f} % (of {answers:.0f}); stones usable "
                f"{usable:.0f}/{stones:.0f}"
            )


if __name__ == "__main__":
    main()
