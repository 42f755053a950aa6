"""How far an interpolated gait is from the gait the NLP would solve there: the plain
multilinear blend against the step-length-corrected query, both against fresh solves.

Part 1 (cheap): over ``--cheap`` random queries, the error of Δ (the cycle's distance)
and of the completing steps, plain blend vs corrected (``GaitLibrary.query(keep_steps=)``).
Part 2: at ``--points`` random off-grid queries, a fresh IPOPT solve (cold, the library's
own NLP settings) and, against it, the largest error over the cycle (each phase sampled
at 11 fractions) of the base position (mm) and velocity (m/s), of the footholds (mm) and
of Δ (mm), for the plain blend and for the corrected one. ``--kind uniform`` draws all
four step lengths uniformly over the grid (twisting gaits included); ``--kind stack``
draws near-equal left and right steps in [0, 0.3] m (σ 2 cm apart), what the stone
trot's planner asks for. Each solved point is appended to ``--out`` (JSON lines) and
reused when the command is run again (a cold solve takes 0.5–2 min on this machine).

    python benchmarks/library_interpolation.py [--points 8] [--kind stack] [--seed 0]
        [--out runs/interpolation_stack.jsonl]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.library import GaitLibrary, GaitParameters  # noqa: E402
from stepstone.library.step_lengths import complete_steps, cycle_displacement  # noqa: E402
from stepstone.trajopt import TrotNlp, TrotNlpConfig  # noqa: E402


def draw(kind: str, n: int, seed: int, lo: float, hi: float) -> np.ndarray:
    """(n, 4) queries (l0 left, l0 right, l1 left, l1 right), m."""
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return rng.uniform(lo, hi, (n, 4))
    base = rng.uniform(max(lo, 0.0), hi, (n, 2))
    other = base + rng.normal(0.0, 0.02, (n, 2))
    return np.clip(np.column_stack([base[:, 0], other[:, 0], base[:, 1], other[:, 1]]), lo, hi)


def errors(a: GaitParameters, b: GaitParameters) -> dict[str, float]:
    """Largest differences of a from b (units in the keys)."""
    ep = ev = 0.0
    for i in range(8):
        for s in np.linspace(0.0, 1.0, 11):
            x, y = a.evaluate_in_phase(i, s), b.evaluate_in_phase(i, s)
            ep = max(ep, float(np.abs(x.p_world - y.p_world).max()))
            ev = max(ev, float(np.abs(x.v_world - y.v_world).max()))
    return {
        "p_mm": 1e3 * ep,
        "v_mps": ev,
        "feet_mm": 1e3 * float(np.abs(a.footholds_m - b.footholds_m).max()),
        "delta_mm": 1e3 * abs(a.delta_m - b.delta_m),
    }


def cheap_part(lib: GaitLibrary, kind: str, n: int, seed: int) -> None:
    v = lib.grid.values
    plain, fixed = [], []
    for s in draw(kind, n, seed + 1, float(v[0]), float(v[-1])):
        want = cycle_displacement(complete_steps(s[:2], s[2:]))
        plain.append(abs(lib.query(s[:2], s[2:], keep_steps=False).gait.delta_m - want))
        fixed.append(abs(lib.query(s[:2], s[2:]).gait.delta_m - want))
    for name, e in (("plain blend", np.array(plain)), ("corrected", np.array(fixed))):
        print(
            f"Δ error over {n} {kind} queries, {name}: median {1e3 * np.median(e):.1f} mm, "
            f"max {1e3 * e.max():.1f} mm, > 1 cm in {100 * (e > 0.01).mean():.0f} %"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=8)
    parser.add_argument("--cheap", type=int, default=2000)
    parser.add_argument("--kind", choices=("uniform", "stack"), default="stack")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="JSON lines of solved points (resumed)")
    args = parser.parse_args()
    lib = GaitLibrary.load()
    print(f"# library {lib.path}; load {os.getloadavg()[0]:.2f}")
    cheap_part(lib, args.kind, args.cheap, args.seed)
    out = Path(args.out or f"runs/interpolation_{args.kind}_{args.seed}.jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    done = {}
    if out.exists():
        for line in out.read_text().splitlines():
            row = json.loads(line)
            done[tuple(row["query"])] = row
    v = lib.grid.values
    nlp: TrotNlp | None = None
    rows = []
    for s in draw(args.kind, args.points, args.seed, float(v[0]), float(v[-1])):
        key = tuple(round(float(x), 6) for x in s)
        row = done.get(key)
        if row is None:
            nlp = nlp or TrotNlp(TrotNlpConfig.from_stored(lib.nlp_config))
            t0 = time.perf_counter()
            sol = nlp.solve(s[:2], s[2:])
            row = {"query": list(key), "status": sol.status, "solve_s": time.perf_counter() - t0}
            if sol.success:
                fresh = nlp.gait(sol)
                row["plain"] = errors(lib.query(s[:2], s[2:], keep_steps=False).gait, fresh)
                row["corrected"] = errors(lib.query(s[:2], s[2:]).gait, fresh)
            with out.open("a") as f:
                f.write(json.dumps(row) + "\n")
        rows.append(row)
        line = f"{key!s:<44} {row['status']:<18}"
        for name in ("plain", "corrected"):
            if name in row:
                e = row[name]
                line += (
                    f" | {name} p {e['p_mm']:5.1f} mm v {e['v_mps']:.3f} "
                    f"feet {e['feet_mm']:5.1f} Δ {e['delta_mm']:5.1f}"
                )
        print(line, flush=True)
    ok = [r for r in rows if "plain" in r]
    print(f"\n{len(ok)}/{len(rows)} fresh solves converged; worst over them:")
    for name in ("plain", "corrected"):
        if ok:
            worst = {k: max(r[name][k] for r in ok) for k in ok[0][name]}
            print(f"  {name:<10} " + ", ".join(f"{k} {val:.3g}" for k, val in worst.items()))
    print("targets (issue 10): base within 5 mm and 0.02 m/s, footholds within 5 mm")


if __name__ == "__main__":
    main()
