"""Where a foot lands against where the planner sent it: the seam map → planner → swing
target → foot on the stone, measured on full-stack trials.

Each trial is the stone stack as ``stepstone eval`` runs it (default ``gvmpc``: the A1
sensor model, the InEKF, the camera and its map; ``stack_profile.stone_trial``). For every
touchdown on a stone (or in a gap) — the first of each swing, from the world's own contact
truth — it takes the leg's swing target at mid-swing (``TrotController.swing_targets_world``,
in the estimator's frame; a late touchdown may already see the next step's) and splits
the distance from the target to where the foot really landed into three parts, each
measured in the world (the estimator's frame mapped to the world by the estimate's yaw
and xy error at that moment, as ``stack_perception.py``):

- **plan**: the target itself, mapped to the world when it was set: its distance to its
  stone's nearest edge (the margin the planner meant to keep is 5 cm);
- **drift**: how far the target moved in the world between then and touchdown (the
  estimator's drift: the map and the target live in its frame);
- **tracking**: the swing's own error, touchdown against target in the estimator's frame
  (the controller's view).

Printed per terrain: touchdowns; the distance of the target (when set) and of the landing
to the nearest edge of the stone (percentiles, the fraction below 4, 3 and 2 cm and off
the stone; the planner takes the nearest foothold that keeps 5 cm, so about half of them
sit at 5 cm by design); the mean and 95th percentile of |drift|, of the tracking error
along and across the direction of travel, and of the whole target-to-landing distance.

    python benchmarks/landing_accuracy.py [--kinds aligned staggered random]
        [--seeds 8100 8101] [--controller gvmpc] [--duration 40]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.geometry.rotations import yaw_of  # noqa: E402
from stepstone.robot.kinematics import LegKinematics  # noqa: E402
from stepstone.sim.loop import RunConfig, run_trial  # noqa: E402
from stepstone.sim.world import World  # noqa: E402
from stepstone.stack.stones import StoneTrotController  # noqa: E402
from stepstone.terrain import Terrain  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stack_profile import stone_trial  # noqa: E402

PLATFORMS = ("start", "goal")
NEW_SWING_S = 0.1  # a touchdown this soon after the leg's last one is a bounce, not a step


def edge_distance_m(terrain: Terrain, xy_world: np.ndarray) -> float:
    """Distance (m) from a point to the nearest edge of the top face it lies on; negative
    (minus the distance to the nearest face) off every face."""
    best = -math.inf
    for box in terrain.boxes:
        if box.kind == "floor":
            continue
        local = box.to_local(xy_world[None, :])[0]
        hx, hy = 0.5 * box.size_xy[0], 0.5 * box.size_xy[1]
        inside = min(hx - abs(local[0]), hy - abs(local[1]))
        if inside < 0.0:  # outside: minus the Euclidean distance to the face
            inside = -math.hypot(max(abs(local[0]) - hx, 0.0), max(abs(local[1]) - hy, 0.0))
        best = max(best, inside)
    return best


class _Frame:
    """The estimator's frame → the world at one instant (yaw and xy of the estimate's error)."""

    def __init__(self, p_est: np.ndarray, yaw_est: float, p_true: np.ndarray, yaw_true: float):
        d = yaw_true - yaw_est
        self.rot = np.array([[math.cos(d), -math.sin(d)], [math.sin(d), math.cos(d)]])
        self.p_est, self.p_true = p_est[:2].copy(), p_true[:2].copy()

    def to_world(self, xy: np.ndarray) -> np.ndarray:
        out: np.ndarray = (xy[:2] - self.p_est) @ self.rot.T + self.p_true
        return out


def _trial(
    controller: str, kind: str, seed: int, duration_s: float
) -> tuple[str, list[dict[str, float]]]:
    terrain, world, ctrl = stone_trial(controller, kind, seed)
    if not isinstance(ctrl, StoneTrotController):
        raise SystemExit(f"{controller} is not a stone trot with a footstep planner")
    kin = LegKinematics()
    steps: list[tuple[float, np.ndarray, _Frame, np.ndarray, float, np.ndarray]] = []

    def record(w: World) -> None:
        est = ctrl.base
        if est is None:
            return
        truth = w.ground_truth()
        true = truth.base
        frame = _Frame(
            est.p_world, yaw_of(est.R_world_body), true.p_world, yaw_of(true.R_world_body)
        )
        feet_est = est.p_world + kin.foot_positions_body(w.readings().q_joints) @ est.R_world_body.T
        steps.append(
            (w.t_s, ctrl.swing_targets_world, frame, feet_est, yaw_of(est.R_world_body),
             truth.foot_contact.copy())
        )  # fmt: skip

    try:
        result = run_trial(
            world, ctrl, RunConfig(duration_s=duration_s, record=False), on_step=record
        )
    finally:
        world.close()
    index = {round(t * 1e6): i for i, (t, *_) in enumerate(steps)}
    last_t = [-math.inf] * 4
    rows = []
    for fs in result.outcome.footsteps:
        new_swing = fs.t_s - last_t[fs.leg] > NEW_SWING_S
        last_t[fs.leg] = fs.t_s
        i = index.get(round(fs.t_s * 1e6))
        if not new_swing or fs.surface in PLATFORMS or i is None or i < 3:
            continue
        leg = fs.leg
        lift = i - 1  # back to the lift-off: the target it swung to is the mid-swing one
        while lift > 0 and not steps[lift - 1][5][leg]:
            lift -= 1
        mid = (lift + i) // 2
        target = steps[mid][1][leg]
        j = mid  # back to when that target was set
        while j > 0 and np.array_equal(steps[j - 1][1][leg], target):
            j -= 1
        _, _, frame_td, feet_est, yaw, _ = steps[i]
        planned = steps[j][2].to_world(target)
        at_touchdown = frame_td.to_world(target)
        landed = np.asarray(fs.p_world[:2])
        track = feet_est[leg, :2] - target[:2]  # the controller's own view
        c, s = math.cos(yaw), math.sin(yaw)
        rows.append(
            {
                "landing_margin_m": edge_distance_m(terrain, landed),
                "plan_margin_m": edge_distance_m(terrain, planned),
                "drift_m": float(np.linalg.norm(at_touchdown - planned)),
                "track_along_m": float(c * track[0] + s * track[1]),
                "track_across_m": float(-s * track[0] + c * track[1]),
                "total_m": float(np.linalg.norm(landed - planned)),
            }
        )
    return result.outcome.kind.value, rows


def _margins(a: np.ndarray) -> str:
    q1, q5, q50 = (1e3 * np.percentile(a, q) for q in (1, 5, 50))
    below = ", ".join(f"< {cm} cm {100 * float(np.mean(a < cm / 100)):.1f} %" for cm in (4, 3, 2))
    return (
        f"1st / 5th / 50th pct {q1:.1f} / {q5:.1f} / {q50:.1f} mm; {below}; "
        f"off the stone {100 * float(np.mean(a < 0.0)):.1f} %"
    )


def _spread(a: np.ndarray) -> str:
    return f"{1e3 * a.mean():.1f} / {1e3 * np.percentile(a, 95):.1f} mm"


def _report(kind: str, outcomes: list[str], rows: list[dict[str, float]]) -> None:
    col = {name: np.array([r[name] for r in rows]) for name in rows[0]}
    print(f"{kind}: {len(rows)} touchdowns on stones; outcomes {', '.join(outcomes)}")
    print(f"  target from its stone's edge when set: {_margins(col['plan_margin_m'])}")
    print(f"  landing from its stone's edge:         {_margins(col['landing_margin_m'])}")
    print(
        f"  mean / 95th pct: drift {_spread(col['drift_m'])}; tracking along "
        f"{_spread(np.abs(col['track_along_m']))}, across {_spread(np.abs(col['track_across_m']))}"
        f"; target to landing {_spread(col['total_m'])}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", nargs="+", default=["aligned", "staggered", "random"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[8100, 8101])
    parser.add_argument("--controller", default="gvmpc")
    parser.add_argument("--duration", type=float, default=40.0)
    args = parser.parse_args()
    print(f"# {args.controller}, full stack, seeds {args.seeds}; load {os.getloadavg()[0]:.2f}")
    for kind in args.kinds:
        trials = [_trial(args.controller, kind, seed, args.duration) for seed in args.seeds]
        rows = [r for _, trial_rows in trials for r in trial_rows]
        if rows:
            _report(kind, [outcome for outcome, _ in trials], rows)
        else:
            print(f"{kind}: no touchdowns on stones")


if __name__ == "__main__":
    main()
