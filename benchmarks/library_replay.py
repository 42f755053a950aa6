"""Replay gaits in MuJoCo (optimised torques + joint PD) and check them against the tolerances.

For every gait: one cycle plus the next QS0 on the flat world (:mod:`stepstone.library.
replay`), then one row: the largest contact-point slide, sphere-centre drift (horizontal,
vertical) and touchdown foothold error over the stance feet, the base position error at T
against the initial state shifted by Δ (and its limit), the attitude and joint errors at T,
the base velocity errors after the next QS0, the largest joint tracking error, and
pass/fail against :class:`stepstone.trajopt.replay.ReplayTolerance`; then a summary (pass
count, worst value of each measure, and the failures).

Gaits come from a library file or are solved here with the default :class:`TrotNlp`.
``--mirror`` also replays every library gait's mirror image (first swing FR + RL, on the
real robot, whose trunk is not quite symmetric: :mod:`stepstone.library.mirror`);
``--queries N`` replays N random off-grid queries instead (uniform inside the grid, both
mirror senses each: ``GaitLibrary.query_nodes``, the nodes blended as the query blends
its gait)::

    python benchmarks/library_replay.py --library PATH [--mirror]
    python benchmarks/library_replay.py --library PATH --queries 200 [--seed 0]
    python benchmarks/library_replay.py --solve 0.1 0.1 0.1 0.1 --solve 0.2 -0.2 -0.2 0.2
    python benchmarks/library_replay.py --solve 0 0 0 0 --noslip 0   # the world as it is
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterable, Iterator, Sequence  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.provenance import source_fingerprint  # noqa: E402
from stepstone.trajopt import TrotNlp  # noqa: E402
from stepstone.trajopt.replay import (  # noqa: E402
    ReplayConfig,
    ReplayPhase,
    ReplayResult,
    ReplayTolerance,
    replay_gait,
)

Gait = tuple[str, Sequence[ReplayPhase]]

HEADER = (
    f"{'gait':<34} {'slip':>5} {'drift':>5} {'z':>5} {'foot':>5} {'pos':>5} {'limit':>5} "
    f"{'att':>6} {'joint':>6} {'v':>6} {'ω':>6} {'track':>6}  result"
)
UNITS = (
    f"{'':<34} {'mm':>5} {'mm':>5} {'mm':>5} {'mm':>5} {'mm':>5} {'mm':>5} "
    f"{'rad':>6} {'rad':>6} {'m/s':>6} {'rad/s':>6} {'rad':>6}"
)


def load_library_trajectories(path: str, mirror: bool = False) -> Iterator[Gait]:
    """(key, phases) of every gait of the library file ``path``; with ``mirror`` each
    gait's mirror image (first swing FR + RL) follows it, named ``mirror <key>``."""
    from stepstone.library import GaitLibrary

    library = GaitLibrary.load(path)
    for key in library.keys:
        if not library.converged(key):
            continue
        name = library.grid.name(key)
        yield name, library.nodes(key)
        if mirror:
            l0, l1 = library.grid.step_lengths(key)
            yield f"mirror {name}", library.query_nodes(l0, l1, first_swing="FR+RL")


def random_queries(path: str, n: int, seed: int) -> Iterator[Gait]:
    """``n`` random (l0, l1) inside the library's grid, each in both mirror senses."""
    from stepstone.library import GaitLibrary

    library = GaitLibrary.load(path)
    v = library.grid.values
    rng = np.random.default_rng(seed)
    for s in rng.uniform(v[0], v[-1], (n, 4)):
        l0, l1 = s[:2], s[2:]
        name = f"({s[0]:+.3f},{s[1]:+.3f};{s[2]:+.3f},{s[3]:+.3f})"
        for first in ("FL+RR", "FR+RL"):
            yield f"{first} {name}", library.query_nodes(l0, l1, first_swing=first)


def solve_gaits(step_lengths: Iterable[Sequence[float]]) -> Iterator[Gait]:
    """Solve each (l0x, l0y, l1x, l1y) with the default TrotNlp (cold start)."""
    nlp = TrotNlp()
    for s in step_lengths:
        l0, l1 = (s[0], s[1]), (s[2], s[3])
        sol = nlp.solve(l0, l1)
        key = f"l0={l0} l1={l1}"
        print(
            f"# solved {key}: {sol.status}, {sol.iterations} it, {sol.wall_time_s:.1f} s, "
            f"max violation {sol.max_violation:.1e}",
            flush=True,
        )
        yield key, nlp.trajectory(sol.x)[0]


def row(key: str, r: ReplayResult, tol: ReplayTolerance) -> str:
    """One table line for a replay."""
    limit = tol.position_m + tol.position_per_displacement * abs(r.displacement_m)
    fails = r.failures(tol)
    return (
        f"{key:<34} {1e3 * r.slip_m.max():>5.1f} {1e3 * r.foot_drift_xy_m.max():>5.1f} "
        f"{1e3 * r.foot_drift_z_m.max():>5.1f} {1e3 * r.foothold_error_m.max():>5.1f} "
        f"{1e3 * r.position_error_m:>5.1f} {1e3 * limit:>5.1f} "
        f"{r.orientation_error_rad:>6.3f} {r.joint_error_rad:>6.3f} "
        f"{r.linear_velocity_error_mps:>6.3f} {r.angular_velocity_error_radps:>6.3f} "
        f"{r.max_joint_tracking_rad:>6.3f}  "
        + ("pass" if not fails else "FAIL: " + "; ".join(fails))
    )


def replay_all(
    gaits: Iterable[Gait], config: ReplayConfig, tol: ReplayTolerance
) -> tuple[list[tuple[str, ReplayResult]], float]:
    """Replay every gait, printing one row each; returns the results and the replay time
    (s, solving or loading excluded)."""
    print(HEADER)
    print(UNITS)
    out, wall = [], 0.0
    for key, phases in gaits:
        t0 = time.perf_counter()
        r = replay_gait(phases, config)
        wall += time.perf_counter() - t0
        print(row(key, r, tol), flush=True)
        out.append((key, r))
    return out, wall


def summary(results: list[tuple[str, ReplayResult]], tol: ReplayTolerance, wall_s: float) -> None:
    """Pass count, worst value per measure and the failing gaits."""
    n = len(results)
    if n == 0:
        print("no gaits replayed")
        return
    rs = [r for _, r in results]
    passed = sum(r.passed(tol) for r in rs)
    worst = {
        "slip mm": max(1e3 * r.slip_m.max() for r in rs),
        "drift mm": max(1e3 * r.foot_drift_xy_m.max() for r in rs),
        "sink mm": max(1e3 * r.foot_drift_z_m.max() for r in rs),
        "pos/limit": max(
            r.position_error_m
            / (tol.position_m + tol.position_per_displacement * abs(r.displacement_m))
            for r in rs
        ),
        "att rad": max(r.orientation_error_rad for r in rs),
        "joint rad": max(r.joint_error_rad for r in rs),
        "v m/s": max(r.linear_velocity_error_mps for r in rs),
        "ω rad/s": max(r.angular_velocity_error_radps for r in rs),
        "track rad": max(r.max_joint_tracking_rad for r in rs),
    }
    print(
        f"\n{passed}/{n} gaits within tolerance; replays {wall_s:.1f} s ({wall_s / n:.2f} s/gait)"
    )
    print("worst: " + ", ".join(f"{k} {v:.3g}" for k, v in worst.items()))
    contacts = sorted({g for r in rs for g in r.non_foot_contacts})
    print(f"non-foot ground contacts: {', '.join(contacts) if contacts else 'none'}")
    for key, r in results:
        if not r.passed(tol):
            print(f"FAILED {key}: {'; '.join(r.failures(tol))}")
    print(f"mean slip {1e3 * np.mean([r.slip_m.max() for r in rs]):.1f} mm")


def main() -> None:
    """Parse arguments, replay, print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--library", metavar="PATH", help="replay every gait of a library file")
    src.add_argument(
        "--solve",
        nargs=4,
        type=float,
        action="append",
        metavar=("L0X", "L0Y", "L1X", "L1Y"),
        help="solve γ(l0, l1) with the default TrotNlp and replay it (repeatable)",
    )
    defaults = ReplayConfig()
    parser.add_argument("--kp", type=float, default=defaults.kp_nm_per_rad, help="N m/rad")
    parser.add_argument("--kd", type=float, default=defaults.kd_nms_per_rad, help="N m s/rad")
    parser.add_argument(
        "--noslip",
        type=int,
        default=defaults.noslip_iterations,
        help="MuJoCo noslip iterations (0: the project's world as it is)",
    )
    parser.add_argument("--torque-scale", type=float, default=defaults.torque_scale)
    parser.add_argument("--mirror", action="store_true", help="also each gait's mirror image")
    parser.add_argument(
        "--queries", type=int, default=0, help="N random off-grid queries (both senses) instead"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the random queries")
    args = parser.parse_args()
    if (args.mirror or args.queries) and not args.library:
        parser.error("--mirror and --queries need --library")

    config = ReplayConfig(
        kp_nm_per_rad=args.kp,
        kd_nms_per_rad=args.kd,
        noslip_iterations=args.noslip,
        torque_scale=args.torque_scale,
    )
    tol = ReplayTolerance()
    fingerprint = source_fingerprint()
    print(
        f"# {platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
        f"stepstone {fingerprint}; {config}"
    )
    if args.queries:
        gaits = random_queries(args.library, args.queries, args.seed)
    elif args.library:
        gaits = load_library_trajectories(args.library, args.mirror)
    else:
        gaits = solve_gaits(args.solve)
    results, wall = replay_all(gaits, config, tol)
    summary(results, tol, wall)
    if source_fingerprint() != fingerprint:
        print(f"WARNING: the stepstone sources changed during the run (now {source_fingerprint()})")


if __name__ == "__main__":
    main()
