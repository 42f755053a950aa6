"""The base-state estimator under the A1 sensor model: drift, relative drift, consistency.

Each case is a ≈ 20 s trot (flat: the library trot; stones: the stone stack on an
aligned course sized for 20 s) driven on ground truth, so the walk is the same whatever
the filter does; a :class:`BaseStateEstimator` (default configuration, started at the
true pose) runs on the robot's own readings, once with perfect sensors and once with
``SensorNoiseConfig.a1(seed)``. The filter was tuned on seed 1; the default seeds are
others. Printed, noise-free | noisy side by side:

* drift: final horizontal position error, % of the distance walked; yaw: final yaw
  error per metre walked, rad/m; z: final height error, m;
* rel 1 m: RMS and max error, mm, of where a point seen 1 m of travel earlier lies
  relative to the robot now (the map is built and used in the filter's frame; the hind
  legs step where the camera saw ≈ 1 m before), in 3-D and horizontally (xy: where a
  foot lands);
* NEES of the 9-dof right-invariant (R, v, p) error, time-averaged, and the fraction of
  steps inside its two-sided 95 % chi-square bounds [2.70, 19.02] (after the first 1 s);
* tilt σ / err: mean roll/pitch σ of the filter and RMS roll/pitch error, mrad.

``--in-loop`` also runs the stone stack on its estimator (``state_source="estimator"``,
map oracle) and scores the estimate that drove it. Rows go to ``--out`` as they finish;
the recordings are kept in ``--recordings`` and reused; ``--table FILE..`` prints the
table of earlier ``--out`` files (e.g. cases run as separate processes).

``--previous`` replays the same readings with the estimator's defaults before issue 11;
``--tilt-prior S`` with a roll/pitch start σ of S rad (the attitude from the feet on the
level start platform, ``level_attitude_from_feet``, instead of the config's 0.05 rad).
``--creep C --release S`` also replays with the estimator's foot-creep model
(``BaseEstimatorConfig.creep_mps_per_n`` C, m/s/N, ``landing_release_s`` S; with the
``--tilt-prior`` start if given); recordings made before the torques were kept are made
again.

    python benchmarks/estimator_drift.py [--seeds 2] [--seconds 20] [--in-loop] [--previous]
        [--tilt-prior 0.003] [--creep 0.002 --release 0.05]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from estimator_runs import PREVIOUS_DEFAULTS, metrics, record, record_in_loop, replay
from stepstone.estimation.base_estimator import BaseEstimatorConfig

CASES = (("flat", 0.25), ("flat", 0.5), ("aligned", 0.25), ("aligned", 0.5))


def _cell(m: dict[str, float] | None, key: str, scale: float, fmt: str) -> str:
    if m is None or key not in m:  # (rows written before a column existed)
        return "—"
    return format(m[key] * scale, fmt)


def _table(rows: list[dict[str, object]]) -> None:
    cols = (
        ("drift %", "drift_pct", 1.0, ".2f"),
        ("yaw rad/m", "yaw_per_m", 1.0, ".4f"),
        ("z m", "z_err_final_m", 1.0, "+.3f"),
        ("rel1m rms mm", "rel_rms_m", 1e3, ".1f"),
        ("rel1m max mm", "rel_max_m", 1e3, ".1f"),
        ("xy rel1m rms mm", "rel_xy_rms_m", 1e3, ".1f"),
        ("xy rel1m max mm", "rel_xy_max_m", 1e3, ".1f"),
        ("NEES9", "nees9", 1.0, ".1f"),
        ("in95 %", "in95_9", 100.0, ".0f"),
        ("tilt σ mrad", "tilt_sigma_rad", 1e3, ".1f"),
        ("tilt err mrad", "tilt_err_rad", 1e3, ".2f"),
    )
    head = f"{'case':<26} {'dist m':>6} " + " ".join(f"{c[0]:>17}" for c in cols)
    print(head)
    print(f"{'':<26} {'':>6} " + " ".join(f"{'clean | noisy':>17}" for _ in cols))
    for r in rows:
        clean, noisy = r["clean"], r["noisy"]
        assert isinstance(noisy, dict | None) and isinstance(clean, dict | None)
        dist = (noisy or clean or {"distance_m": float("nan")})["distance_m"]
        cells = [f"{_cell(clean, k, s, f):>8}|{_cell(noisy, k, s, f):<8}" for _, k, s, f in cols]
        print(f"{r['case']!s:<26} {dist:6.2f} " + " ".join(cells))


def _recording(terrain: str, speed: float, seed: int, noisy: bool, args: argparse.Namespace):
    """A recording, from ``--recordings`` if it holds one (pickled there otherwise)."""
    path = Path(args.recordings) / f"{terrain}_{speed:g}_{seed}_{int(noisy)}_{args.seconds:g}.pkl"
    if path.exists():
        with path.open("rb") as f:
            rec = pickle.load(f)
        if getattr(rec, "torques_nm", None) is not None:
            return rec
    rec = record(terrain, speed, seed, noisy, args.seconds)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:
        pickle.dump(rec, f)
    return rec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[2])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--cases", nargs="+", default=[f"{t}:{v:g}" for t, v in CASES])
    parser.add_argument("--in-loop", action="store_true")
    parser.add_argument("--previous", action="store_true", help="also the old defaults")
    parser.add_argument("--tilt-prior", type=float, default=None, help="also this start σ")
    parser.add_argument("--creep", type=float, default=None, help="creep model, m/s/N")
    parser.add_argument("--release", type=float, default=0.05, help="landing release, s")
    parser.add_argument("--out", default="runs/estimator_drift.jsonl")
    parser.add_argument("--recordings", default="runs/estimator_recordings")
    parser.add_argument("--table", nargs="+", help="only print the table of these --out files")
    args = parser.parse_args()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, object]] = []
    if args.table:
        rows = [
            json.loads(line) for name in args.table for line in Path(name).read_text().splitlines()
        ]
        args.seeds, args.previous = [], any("clean_prev" in r for r in rows)
        if any("clean_tilt" in r for r in rows):
            args.tilt_prior = args.tilt_prior or 0.003
    for seed in args.seeds:
        for case in args.cases:
            terrain, speed = case.split(":")[0], float(case.split(":")[1])
            row: dict[str, object] = {"case": f"{terrain} {speed:g} m/s s{seed}"}
            for label, noisy in (("clean", False), ("noisy", True)):
                t0 = time.perf_counter()
                try:
                    rec = _recording(terrain, speed, seed, noisy, args)
                    row[label] = metrics(replay(rec))
                    if args.tilt_prior is not None and noisy:
                        row[f"{label}_tilt"] = metrics(replay(rec, tilt_std_rad=args.tilt_prior))
                    if args.previous:
                        row[f"{label}_prev"] = metrics(replay(rec, PREVIOUS_DEFAULTS))
                    if args.creep is not None:
                        creep = BaseEstimatorConfig(
                            creep_mps_per_n=args.creep, landing_release_s=args.release
                        )
                        row[f"{label}_creep"] = metrics(replay(rec, creep, args.tilt_prior))
                except Exception as exc:  # a walk the stack cannot do: say so, go on
                    row[label] = None
                    row[f"{label}_error"] = f"{type(exc).__name__}: {exc}"
                row[f"{label}_wall_s"] = time.perf_counter() - t0
            if args.in_loop and terrain != "flat":
                try:
                    row["in_loop"] = metrics(record_in_loop(terrain, speed, seed, args.seconds))
                except Exception as exc:
                    row["in_loop_error"] = f"{type(exc).__name__}: {exc}"
            rows.append(row)
            with out.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)
    print()
    print(
        f"Estimator drift on {args.seconds:g} s trots (controller on ground truth; filter "
        "defaults on the robot's readings), noise-free | A1 sensor model"
    )
    _table(rows)
    if args.previous:
        print("\nThe same readings, the estimator's previous defaults (before issue 11):")
        _table(
            [
                {"case": r["case"], "clean": r.get("clean_prev"), "noisy": r.get("noisy_prev")}
                for r in rows
            ]
        )
    if args.tilt_prior is not None:
        print(f"\nThe same readings, a roll/pitch prior σ of {args.tilt_prior:g} rad at the start:")
        _table(
            [
                {"case": r["case"], "clean": r.get("clean_tilt"), "noisy": r.get("noisy_tilt")}
                for r in rows
            ]
        )
    if args.creep is not None or any("clean_creep" in r for r in rows):
        print(
            f"\nThe same readings, the foot-creep model (creep {args.creep} m/s/N, landing "
            f"release {args.release} s; roll/pitch start σ {args.tilt_prior}):"
        )
        _table(
            [
                {"case": r["case"], "clean": r.get("clean_creep"), "noisy": r.get("noisy_creep")}
                for r in rows
            ]
        )
    loops = [r for r in rows if "in_loop" in r]
    if loops:
        print("\nIn the loop (the stone stack driven by its own estimate, A1 sensor model):")
        _table([{"case": r["case"], "clean": None, "noisy": r["in_loop"]} for r in loops])


if __name__ == "__main__":
    main()
