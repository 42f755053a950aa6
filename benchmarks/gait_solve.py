"""Time the two-step-periodic gait NLP: set-up, cold and warm IPOPT solves, library estimate.

Builds :class:`stepstone.library.TrotNlp` (default 5 nodes per QS, 9 per DS phase), solves
two gaits from the kinematic guess (cold), then a few neighbours one library grid step
(0.1 m in one entry of l0 or l1) away, each cold and warm-started from the solved
(0.1, 0.1), (0.1, 0.1) gait with its multipliers.  Prints per solve: IPOPT status,
iterations, ms per iteration (and the share spent in CasADi function evaluations — the
rest is MUMPS), seconds per gait, objective Σ∫‖τ‖² dt and the largest constraint
violation; then the γ fit residuals and an estimate of the 625-gait library build
(5⁴ gaits, each warm-started from a solved neighbour, a few cold seeds, N worker
processes each paying the set-up once).  BLAS is pinned to one thread.

    python benchmarks/gait_solve.py [--qs-nodes 5] [--ds-nodes 9] [--workers 2]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.trajopt import GaitSolution, TrotNlp, TrotNlpConfig  # noqa: E402
from stepstone.trajopt.gait_fit import node_channels  # noqa: E402

Step = tuple[float, float]
BASE: tuple[Step, Step] = ((0.1, 0.1), (0.1, 0.1))
COLD: list[tuple[Step, Step]] = [((0.0, 0.0), (0.0, 0.0)), BASE]
NEIGHBOURS: list[tuple[Step, Step]] = [
    ((0.1, 0.0), (0.1, 0.1)),
    ((0.0, 0.1), (0.1, 0.1)),
    ((0.1, 0.1), (0.2, 0.1)),
    ((0.1, 0.1), (0.1, 0.0)),
    ((0.2, 0.1), (0.1, 0.1)),
]


def _row(name: str, mode: str, sol: GaitSolution) -> str:
    share = sol.function_time_s / max(sol.wall_time_s, 1e-9)
    return (
        f"{name:<28} {mode:<5} {sol.status:<22} {sol.iterations:>5} "
        f"{1e3 * sol.time_per_iteration_s:>8.0f} {100 * share:>5.0f}% {sol.wall_time_s:>7.2f} "
        f"{sol.objective:>9.3f} {sol.max_violation:>9.1e}"
    )


def _fit_residuals(nlp: TrotNlp, sol: GaitSolution) -> np.ndarray:
    """Largest |γ − node value| per channel group (p, v, Θ, ω), touchdown nodes excluded."""
    gait = nlp.gait(sol)
    phases, _ = nlp.trajectory(sol.x)
    err = np.zeros(12)
    for i, ph in enumerate(phases):
        vals = node_channels(ph)
        s = np.linspace(0.0, 1.0, len(vals))
        refs = [gait.evaluate_in_phase(i, si) for si in s]
        fit = np.array(
            [np.concatenate([r.p_world, r.v_world, r.theta, r.omega_body]) for r in refs]
        )
        e = np.abs(fit - vals)[: -1 if ph.kind == "DS" else None]
        err = np.maximum(err, e.max(axis=0))
    return err.reshape(4, 3).max(axis=1)


def main() -> None:
    """Build, solve, print the table and the library estimate."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--qs-nodes", type=int, default=5)
    parser.add_argument("--ds-nodes", type=int, default=9)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load average {os.getloadavg()[0]:.2f}"
    )

    t0 = time.perf_counter()
    nlp = TrotNlp(TrotNlpConfig(n_nodes_qs=args.qs_nodes, n_nodes_ds=args.ds_nodes))
    t_graph = time.perf_counter() - t0
    nlp.solver(warm=False)
    t_cold = time.perf_counter() - t0 - t_graph
    nlp.solver(warm=True)
    t_setup = time.perf_counter() - t0
    print(
        f"NLP: {nlp.n_variables} variables, {nlp.n_constraints} constraints; graph "
        f"{t_graph:.1f} s, derivatives + cold solver {t_cold:.1f} s, total set-up {t_setup:.1f} s"
    )

    print(
        f"{'gait (l0, l1)':<28} {'start':<5} {'status':<22} {'iter':>5} "
        f"{'ms/iter':>8} {'f-eval':>6} {'s/gait':>7} {'objective':>9} {'max viol':>9}"
    )
    sols: dict[tuple[Step, Step], GaitSolution] = {}
    for gait in COLD:
        sols[gait] = nlp.solve(*gait)
        print(_row(str(gait), "cold", sols[gait]))
    cold, warm = [], []
    for gait in NEIGHBOURS:
        c = nlp.solve(*gait)
        w = nlp.solve(*gait, warm_start=sols[BASE])
        cold.append(c)
        warm.append(w)
        print(_row(str(gait), "cold", c))
        print(_row(str(gait), "warm", w))

    res = _fit_residuals(nlp, sols[BASE])
    print(
        f"γ fit (degree 5) max node residual: p {1e3 * res[0]:.2f} mm, v {1e3 * res[1]:.1f} mm/s, "
        f"Θ {1e3 * res[2]:.2f} mrad, ω {1e3 * res[3]:.1f} mrad/s"
    )

    t_warm = float(np.mean([w.wall_time_s for w in warm]))
    t_warm_max = float(np.max([w.wall_time_s for w in warm]))
    t_cold_mean = float(np.mean([c.wall_time_s for c in cold + list(sols.values())]))
    n, seeds = 625, args.workers
    est = (args.workers * t_setup + seeds * t_cold_mean + (n - seeds) * t_warm) / args.workers
    est_hi = (
        args.workers * t_setup + seeds * t_cold_mean + (n - seeds) * t_warm_max
    ) / args.workers
    print(
        f"warm: {np.mean([w.iterations for w in warm]):.1f} iterations, {t_warm:.2f} s per gait "
        f"(cold: {np.mean([c.iterations for c in cold]):.1f} iterations, "
        f"{np.mean([c.wall_time_s for c in cold]):.2f} s)"
    )
    print(
        f"625-gait library on {args.workers} workers (one per core, {seeds} cold seeds): "
        f"≈ {est / 60:.1f} min with the mean warm solve, ≤ {est_hi / 60:.1f} min with the "
        f"slowest (target ≤ 30 min)"
    )


if __name__ == "__main__":
    main()
