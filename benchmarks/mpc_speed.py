"""Stance-MPC speed: GVMPC (four variants) and the convex baseline on the same recorded problems.

Records the MPC inputs (every ``MpcProblem``) of a closed-loop flat trot with ground-truth
state (default: 5 s at 0.5 m/s with GVMPC, 100 Hz MPC, a mix of two-foot DS and four-foot
QS problems), then replays the recorded sequence in order through a fresh instance of each
MPC, several times (so warm starts behave as in closed loop), and prints the median and
99th percentile of the QP solve time and of the full update (linearise + update + solve),
in µs, OSQP's iteration count, the fallbacks, the GVMPC/convex ratio, and the QS/DS
medians separately, beside the targets and an outside reference; then the solution
quality: the step-0 forces against the same QPs solved to eps 1e-9. GVMPC's per-pattern
OSQP problems are set up before timing (``Gvmpc.prepare`` with the trot's nominal
patterns, as ``TrotController`` does at construction); its one-time scaling is computed
in the first timed call. BLAS is pinned to one thread before numpy loads.

    python benchmarks/mpc_speed.py [--seconds 5] [--repeats 10] [--quick]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import gc  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass, field, replace  # noqa: E402
from functools import partial  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.control.convex_mpc import ConvexMpc  # noqa: E402
from stepstone.control.gvmpc import Gvmpc  # noqa: E402
from stepstone.control.mpc_types import MpcConfig, MpcProblem, StanceMpc  # noqa: E402
from stepstone.planning.nominal_reference import VelocityCommand  # noqa: E402
from stepstone.provenance import source_fingerprint  # noqa: E402
from stepstone.robot.single_body import a1_single_body  # noqa: E402
from stepstone.sim.loop import RunConfig, run_trial  # noqa: E402
from stepstone.sim.world import World, WorldConfig  # noqa: E402
from stepstone.stack.trot import (  # noqa: E402
    TrotController,
    TrotControllerConfig,
    nominal_contact_patterns,
)
from stepstone.terrain import TerrainConfig, make_terrain  # noqa: E402

TARGET_SOLVE_US = 100.0  # the paper's 1e-4 s QP solve
TARGET_UPDATE_US = 500.0  # full GVMPC update
GVMPC_VARIANTS = (("all", "exact"), ("all", "paper"), ("first", "exact"), ("first", "paper"))
CONVEX_SAME_EPS = "convex eps=solver_eps"


@dataclass
class Samples:
    """Per-call figures of one MPC over all replays (seconds, iterations, QS flag)."""

    solve_s: list[float] = field(default_factory=list)
    update_s: list[float] = field(default_factory=list)
    iters: list[int] = field(default_factory=list)
    osqp_s: list[float] = field(default_factory=list)  # OSQP's own solve_time
    qs: list[bool] = field(default_factory=list)
    fallbacks: list[int] = field(default_factory=list)  # per replay
    statuses: dict[str, int] = field(default_factory=dict)
    forces: list[np.ndarray] = field(default_factory=list)  # first replay, step 0 (4, 3)


def record_problems(
    mpc: str, seconds: float, vx_mps: float
) -> tuple[list[MpcProblem], str, int, float]:
    """Run a closed-loop flat trot and capture each MpcProblem the controller solves.

    Returns the problems, the trial outcome (kind: reason), the closed-loop fallbacks and
    the closed-loop median solve time (s).
    """
    world = World(
        make_terrain(TerrainConfig(kind="flat", seed=0, flat_length_m=40.0)),
        WorldConfig(oracle=True),
    )
    controller = TrotController(
        TrotControllerConfig(mpc=mpc, command=VelocityCommand(vx_mps=vx_mps))
    )
    problems: list[MpcProblem] = []
    inner = controller.mpc.solve

    def recording_solve(problem: MpcProblem) -> Any:
        problems.append(copy.deepcopy(problem))
        return inner(problem)

    setattr(controller.mpc, "solve", recording_solve)  # noqa: B010  (instance-level wrap)
    result = run_trial(world, controller, RunConfig(duration_s=seconds, record=False))
    outcome = f"{result.outcome.kind.value}: {result.outcome.reason}"
    return (
        problems,
        outcome,
        controller.mpc.fallback_count,
        float(np.median(controller.solve_times_s)),
    )


def mpc_factories(config: MpcConfig) -> dict[str, Callable[[], StanceMpc]]:
    """Name -> a constructor of a fresh MPC instance."""
    params = a1_single_body().params
    out: dict[str, Callable[[], StanceMpc]] = {}
    for form, lin in GVMPC_VARIANTS:
        cfg = replace(config, force_form=form, linearization=lin)
        out[f"gvmpc {form}/{lin}"] = partial(Gvmpc, cfg, params)
    out["convex"] = partial(ConvexMpc, config, params)
    same = {"eps_abs": config.solver_eps, "eps_rel": config.solver_eps}
    out[CONVEX_SAME_EPS] = partial(ConvexMpc, config, params, osqp_settings=same)
    return out


def instrument(mpc: StanceMpc, iters: list[int], osqp_s: list[float]) -> None:
    """Wrap the convex MPC's OSQP solver so each OSQP solve appends its iterations and own
    time (a convex call that retries cold solves twice; the two are summed by the caller).

    GVMPC keeps one OSQP problem per contact pattern and calls the compiled solver
    directly; its figures are read after each call instead (:func:`gvmpc_osqp_info`).
    """
    if isinstance(mpc, Gvmpc):
        return
    solver = getattr(mpc, "_solver", None)
    if solver is None:
        return
    inner = solver.solve

    def counting_solve(*args: Any, **kwargs: Any) -> Any:
        res = inner(*args, **kwargs)
        iters.append(int(res.info.iter))
        osqp_s.append(float(res.info.solve_time))
        return res

    setattr(solver, "solve", counting_solve)  # noqa: B010


def gvmpc_osqp_info(mpc: Gvmpc) -> tuple[int, float] | None:
    """(iterations, OSQP's own solve_time) of GVMPC's last solve (private peek)."""
    qp = getattr(mpc, "_current", None)
    raw = getattr(qp, "_raw", None)
    if raw is None:
        return None
    return int(raw.info.iter), float(raw.info.solve_time)


def prepare(mpc: StanceMpc, problems: list[MpcProblem]) -> None:
    """Set up GVMPC's per-pattern OSQP problems before timing, as the trot controller does
    at construction (``TrotController`` prepares the gait's nominal patterns)."""
    if isinstance(mpc, Gvmpc):
        mpc.prepare(nominal_contact_patterns(TrotControllerConfig()))
        mpc.prepare(p.contact for p in problems[:1])


def replay(make: Callable[[], StanceMpc], problems: list[MpcProblem], out: Samples) -> None:
    """One in-order pass of ``problems`` through a fresh MPC; append the figures to ``out``."""
    mpc = make()
    iters: list[int] = []
    osqp_s: list[float] = []
    instrument(mpc, iters, osqp_s)
    prepare(mpc, problems)
    gc.collect()
    for problem in problems:
        n_before = len(iters)
        sol = mpc.solve(problem)
        if isinstance(mpc, Gvmpc):
            info = gvmpc_osqp_info(mpc) if sol.fallback is None else None
            iters.append(sol.iterations or 0)
            osqp_s.append(info[1] if info is not None else float("nan"))
        out.solve_s.append(sol.solve_time_s)
        out.update_s.append(sol.update_time_s)
        out.iters.append(sum(iters[n_before:]))
        out.osqp_s.append(sum(osqp_s[n_before:]))
        out.qs.append(bool(np.all(problem.contact[0])))
        out.statuses[sol.status] = out.statuses.get(sol.status, 0) + 1
        if len(out.forces) < len(problems):
            out.forces.append(sol.forces_world)
    out.fallbacks.append(mpc.fallback_count)


def tight_forces(make: Callable[[], StanceMpc], problems: list[MpcProblem]) -> np.ndarray:
    """Step-0 forces (n, 4, 3) of each problem solved to eps 1e-9 by ``make()`` (the
    reference of the solution-quality table)."""
    mpc = make()
    out = []
    for p in problems:
        sol = mpc.solve(p)
        out.append(sol.forces_world if sol.fallback is None else np.full((4, 3), np.nan))
    return np.array(out)


def tight_factories(config: MpcConfig) -> dict[str, Callable[[], StanceMpc]]:
    """The MPCs of :func:`mpc_factories` at OSQP eps 1e-9 (same QPs, solved tightly)."""
    tight = replace(config, solver_eps=1e-9, solver_max_iter=1_000_000)
    out = mpc_factories(tight)
    params = a1_single_body().params
    settings = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 1_000_000}
    out["convex"] = partial(ConvexMpc, config, params, osqp_settings=settings)
    out[CONVEX_SAME_EPS] = out["convex"]
    return out


def print_quality(results: dict[str, Samples], tight: dict[str, np.ndarray]) -> None:
    """Solution quality: step-0 force error against the same QP solved to eps 1e-9."""
    print()
    print("Solution quality: max over feet and axes of |λ_0 − λ_0(eps 1e-9)|, N, first replay")
    head = f"{'MPC':<24}{'median':>9}{'p99':>9}{'max':>9}"
    print(head)
    print("-" * len(head))
    for name, s in results.items():
        err = np.abs(np.array(s.forces) - tight[name]).max(axis=(1, 2))
        print(
            f"{name:<24}{np.nanmedian(err):>9.4f}{np.nanpercentile(err, 99):>9.3f}"
            f"{np.nanmax(err):>9.3f}"
        )


def _us(values: list[float] | np.ndarray, q: float) -> float:
    a = np.asarray(values, dtype=np.float64)
    return float(np.percentile(a, q) * 1e6) if a.size else float("nan")


def print_report(
    results: dict[str, Samples], n_problems: int, n_qs: int, repeats: int, eps: float
) -> None:
    """The tables: all problems, QS vs DS, ratios, targets and the outside reference."""
    print()
    print(f"All problems ({n_problems} per replay x {repeats} replays), times in µs")
    head = (
        f"{'MPC':<24}{'solve med':>10}{'p99':>8}{'update med':>12}{'p99':>8}"
        f"{'OSQP-own med':>13}{'iters med':>10}{'p99':>6}{'fallbacks':>11}"
    )
    print(head)
    print("-" * len(head))
    for name, s in results.items():
        fb = "/".join(str(f) for f in sorted(set(s.fallbacks)))
        print(
            f"{name:<24}{_us(s.solve_s, 50):>10.0f}{_us(s.solve_s, 99):>8.0f}"
            f"{_us(s.update_s, 50):>12.0f}{_us(s.update_s, 99):>8.0f}"
            f"{_us(s.osqp_s, 50):>13.0f}{np.median(s.iters):>10.0f}"
            f"{np.percentile(s.iters, 99):>6.0f}{fb:>11}"
        )
    print("(fallbacks: per replay, distinct values; OSQP-own: OSQP's info.solve_time)")
    odd = {n: s.statuses for n, s in results.items() if set(s.statuses) != {"solved"}}
    for name, statuses in odd.items():
        print(f"  {name}: statuses {statuses}")

    print()
    print(f"By contact at step 0: QS = 4 feet ({n_qs}), DS = 2 feet ({n_problems - n_qs}); µs")
    head = (
        f"{'MPC':<24}{'QS solve':>9}{'DS solve':>9}{'QS update':>10}{'DS update':>10}"
        f"{'QS p99 upd':>11}{'DS p99 upd':>11}{'QS iters':>9}{'DS iters':>9}"
    )
    print(head)
    print("-" * len(head))
    for name, s in results.items():
        qs = np.asarray(s.qs)
        sv, uv, it = np.asarray(s.solve_s), np.asarray(s.update_s), np.asarray(s.iters)
        print(
            f"{name:<24}{_us(sv[qs], 50):>9.0f}{_us(sv[~qs], 50):>9.0f}"
            f"{_us(uv[qs], 50):>10.0f}{_us(uv[~qs], 50):>10.0f}"
            f"{_us(uv[qs], 99):>11.0f}{_us(uv[~qs], 99):>11.0f}"
            f"{np.median(it[qs]) if qs.any() else float('nan'):>9.0f}"
            f"{np.median(it[~qs]) if (~qs).any() else float('nan'):>9.0f}"
        )

    print()
    print("GVMPC / convex, ratio of medians (< 1: GVMPC faster)")
    head = f"{'GVMPC variant':<24}{'solve':>8}{'update':>8}{'solve*':>8}{'update*':>8}"
    print(head)
    print("-" * len(head))
    cvx, same = results["convex"], results[CONVEX_SAME_EPS]
    for name, s in results.items():
        if not name.startswith("gvmpc"):
            continue
        print(
            f"{name:<24}"
            f"{_us(s.solve_s, 50) / _us(cvx.solve_s, 50):>8.2f}"
            f"{_us(s.update_s, 50) / _us(cvx.update_s, 50):>8.2f}"
            f"{_us(s.solve_s, 50) / _us(same.solve_s, 50):>8.2f}"
            f"{_us(s.update_s, 50) / _us(same.update_s, 50):>8.2f}"
        )
    print(f"(* against '{CONVEX_SAME_EPS}': the convex MPC at GVMPC's OSQP tolerance {eps:g};")
    print("   plain 'convex' uses its own default eps_abs = eps_rel = 1e-5)")

    print()
    print("Targets (GVMPC)")
    for name, s in results.items():
        if not name.startswith("gvmpc"):
            continue
        ms, mu = _us(s.solve_s, 50), _us(s.update_s, 50)
        ok_s = "ok" if ms <= TARGET_SOLVE_US else "MISS"
        ok_u = "ok" if mu <= TARGET_UPDATE_US else "MISS"
        print(
            f"  {name:<20} QP solve median {ms:5.0f} µs (<= {TARGET_SOLVE_US:.0f}: {ok_s:>4})"
            f"   full update median {mu:5.0f} µs (<= {TARGET_UPDATE_US:.0f}: {ok_u:>4})"
        )
    print("  (QP solve target: the paper's 1e-4 s)")
    print()
    print("Outside reference (motion_imitation, C++ convex MPC, horizon 10 x 0.025 s;")
    print("ours: horizon 10 x 0.05 s, Python + OSQP):")
    print("  qpOASES: 0.41 ms median per MPC call (~0.4 ms with two feet down, 1.8-2.5 ms four)")
    print("  OSQP:    1.65 ms median per MPC call")
    print(
        f"  ours, full update median: GVMPC {_us(results['gvmpc all/exact'].update_s, 50):.0f} µs"
        f" (default variant), convex {_us(cvx.update_s, 50):.0f} µs"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="closed-loop trot to record")
    parser.add_argument("--vx", type=float, default=0.5, help="commanded forward speed, m/s")
    parser.add_argument("--repeats", type=int, default=10, help="replays per MPC")
    parser.add_argument(
        "--record-with", choices=("gvmpc", "convex"), default="gvmpc", help="closed-loop MPC"
    )
    parser.add_argument("--quick", action="store_true", help="smoke run: 1 s recorded, 2 replays")
    args = parser.parse_args()
    seconds, repeats = (1.0, 2) if args.quick else (args.seconds, args.repeats)

    config = MpcConfig()
    fingerprint = source_fingerprint()
    print("Stance-MPC speed benchmark")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f}; python {platform.python_version()}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"stepstone sources {fingerprint}"
    )
    t0 = time.perf_counter()
    problems, outcome, cl_fallbacks, cl_solve = record_problems(args.record_with, seconds, args.vx)
    n_qs = sum(bool(np.all(p.contact[0])) for p in problems)
    print(
        f"recorded: {len(problems)} MPC problems from {seconds:g} s of a closed-loop "
        f"{args.vx:g} m/s flat trot ({args.record_with}, ground-truth state, MPC every "
        f"{TrotControllerConfig().mpc_period_s * 1e3:g} ms);\n"
        f"  outcome {outcome}; closed-loop fallbacks {cl_fallbacks}, "
        f"solve median {cl_solve * 1e6:.0f} µs "
        f"[{time.perf_counter() - t0:.1f} s]"
    )
    print(
        f"mix at step 0: {n_qs} QS (4 feet), {len(problems) - n_qs} DS (2 feet); "
        f"horizon {config.horizon} x {config.dt_s:g} s; GVMPC OSQP eps {config.solver_eps:g}"
    )
    print(
        f"replay: each MPC fresh per replay, problems in recorded order, {repeats} replays, "
        "MPCs interleaved per replay"
    )
    factories = mpc_factories(config)
    results = {name: Samples() for name in factories}
    t1 = time.perf_counter()
    for _ in range(repeats):
        for name, make in factories.items():
            replay(make, problems, results[name])
    print(f"[replays took {time.perf_counter() - t1:.1f} s]")
    print_report(results, len(problems), n_qs, repeats, config.solver_eps)
    t2 = time.perf_counter()
    tight = {name: tight_forces(make, problems) for name, make in tight_factories(config).items()}
    print_quality(results, tight)
    print(f"[tight solves took {time.perf_counter() - t2:.1f} s]")
    if source_fingerprint() != fingerprint:
        print(f"WARNING: the stepstone sources changed during the run (now {source_fingerprint()})")


if __name__ == "__main__":
    main()
