"""Flat-ground trot with ground-truth state: speed tracking, drift and speed of both MPCs.

Each trial trots for 20 s on flat ground (``WorldConfig(oracle=True)``: the controller
reads the true trunk state) under one velocity command, with GVMPC and with the convex
baseline: straight at 0.25, 0.5 and 1.0 m/s, and turning at 0.5 rad/s (in place, and
at 0.25 m/s). Per trial it prints whether the robot fell, the forward-speed error (heading
frame, mean over a 10 s window after 2 s of settling: signed mean, |mean| and RMS), the
heading drift (unwrapped yaw change minus the commanded yaw rate x time) and lateral drift
over the window, the real-time factor with the log on, the controller's time per step, the
MPC solve/update medians and the fallbacks, beside the targets and an outside reference.
``--variants`` adds GVMPC's (force_form, linearization) variants at 1.0 m/s and turning at
1.0 rad/s; ``--library`` both MPCs tracking the gait library's equal-step trot
(:mod:`stepstone.planning.library_reference`, ≤ 0.51 m/s) instead of the nominal
reference. Trials run two at a time in a process pool (``--serial``: one at a time, for a
real-time factor without a neighbour). BLAS is pinned to one thread before numpy loads.

    python benchmarks/flat_trot.py [--variants] [--library] [--serial] [--quick] [--seconds 20]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from stepstone.control.mpc_types import MpcConfig  # noqa: E402
from stepstone.geometry import matrix_from_quat_wxyz, yaw_of  # noqa: E402
from stepstone.planning.nominal_reference import VelocityCommand  # noqa: E402
from stepstone.provenance import source_fingerprint  # noqa: E402
from stepstone.sim.loop import RunConfig, run_trial  # noqa: E402
from stepstone.sim.types import OutcomeKind  # noqa: E402
from stepstone.sim.world import World, WorldConfig  # noqa: E402
from stepstone.stack.trot import TrotController, TrotControllerConfig  # noqa: E402
from stepstone.terrain import TerrainConfig, make_terrain  # noqa: E402

TARGET_SPEED_ERR_MPS = 0.03
TARGET_HEADING_DRIFT_RAD = 0.05  # per 10 s, going straight
TARGET_RTF = 5.0
WINDOW_NOMINAL_S = 10.0  # drifts are reported per 10 s
DEFAULT_FORM, DEFAULT_LIN = MpcConfig().force_form, MpcConfig().linearization
VARIANTS = (("all", "exact"), ("all", "paper"), ("first", "exact"), ("first", "paper"))


@dataclass(frozen=True)
class Trial:
    """One run: which MPC (and GVMPC variant), the command, and the timing windows (s)."""

    group: str
    mpc: str
    vx_mps: float
    yaw_rate_radps: float
    duration_s: float
    settle_s: float
    window_s: float
    force_form: str = DEFAULT_FORM
    linearization: str = DEFAULT_LIN
    reference: str = "nominal"

    @property
    def label(self) -> str:
        lib = " +library" if self.reference == "library" else ""
        if self.mpc == "convex":
            return "convex" + lib
        return f"gvmpc {self.force_form}/{self.linearization}" + lib

    @property
    def straight(self) -> bool:
        return self.yaw_rate_radps == 0.0


def run_one(trial: Trial) -> dict[str, Any]:
    """Run one trial and reduce its log to the reported figures (picklable)."""
    world = World(
        make_terrain(TerrainConfig(kind="flat", seed=0, flat_length_m=40.0)),
        WorldConfig(oracle=True),
    )
    mpc_config = MpcConfig(force_form=trial.force_form, linearization=trial.linearization)
    command = VelocityCommand(vx_mps=trial.vx_mps, yaw_rate_radps=trial.yaw_rate_radps)
    controller = TrotController(
        TrotControllerConfig(
            mpc=trial.mpc, mpc_config=mpc_config, command=command, reference=trial.reference
        )
    )
    step_s = [0.0]
    inner = controller.step

    def timed_step(t_s: float, readings: Any) -> Any:
        t0 = time.perf_counter()
        out = inner(t_s, readings)
        step_s[0] += time.perf_counter() - t0
        return out

    setattr(controller, "step", timed_step)  # noqa: B010  (instance-level wrap)
    run_config = RunConfig(duration_s=trial.duration_s, record=True)
    t0 = time.perf_counter()
    result = run_trial(world, controller, run_config)
    wall = time.perf_counter() - t0
    assert result.log is not None
    log = result.log.arrays()
    n_steps = len(log["t_s"])
    out: dict[str, Any] = {
        "trial": trial,
        "kind": result.outcome.kind.value,
        "fell": result.outcome.kind in (OutcomeKind.FALL, OutcomeKind.FOOT_IN_GAP),
        "reason": result.outcome.reason,
        "sim_s": result.outcome.duration_s,
        "wall_s": wall,
        "rtf": result.outcome.duration_s / wall,
        "wall_per_step_ms": 1e3 * wall / max(n_steps, 1),
        "ctrl_step_ms": 1e3 * step_s[0] / max(n_steps, 1),
        "solve_med_us": 1e6 * float(np.median(controller.solve_times_s)),
        "update_med_us": 1e6 * float(np.median(controller.update_times_s)),
        "fallbacks": controller.mpc.fallback_count,
        "n_mpc": len(controller.solve_times_s),
    }
    out.update(window_metrics(log, trial))
    return out


def window_metrics(log: dict[str, np.ndarray], trial: Trial) -> dict[str, float]:
    """Speed error and drifts over [settle, settle + window] (what exists of it)."""
    nan = float("nan")
    t = log["t_s"]
    mask = (t >= trial.settle_s - 1e-9) & (t <= trial.settle_s + trial.window_s + 1e-9)
    if np.count_nonzero(mask) < 2:
        keys = ("err_mean", "err_rms", "heading_drift", "lat_drift")
        return {**dict.fromkeys(keys, nan), "span_s": 0.0}
    tw = t[mask]
    yaw = np.unwrap([yaw_of(R) for R in matrix_from_quat_wxyz(log["base_quat_wxyz"][mask])])
    v = log["base_v_world"][mask]
    v_fwd = np.cos(yaw) * v[:, 0] + np.sin(yaw) * v[:, 1]
    v_lat = -np.sin(yaw) * v[:, 0] + np.cos(yaw) * v[:, 1]
    err = v_fwd - trial.vx_mps
    span = float(tw[-1] - tw[0])
    scale = WINDOW_NOMINAL_S / span
    heading = float(yaw[-1] - yaw[0]) - trial.yaw_rate_radps * span
    lat = float(np.sum(0.5 * (v_lat[1:] + v_lat[:-1]) * np.diff(tw)))
    return {
        "err_mean": float(np.mean(err)),
        "err_rms": float(np.sqrt(np.mean(err**2))),
        "heading_drift": heading * scale,
        "lat_drift": lat * scale,
        "span_s": span,
    }


def build_trials(args: argparse.Namespace) -> list[Trial]:
    """The default set (both MPCs, straight and turning) plus ``--variants``."""
    dur, settle = args.seconds, args.settle
    window = min(WINDOW_NOMINAL_S, dur - settle)
    if args.quick:
        straight: tuple[float, ...] = (0.5,)
        turns: tuple[tuple[float, float], ...] = ()
    else:
        straight = (0.25, 0.5, 1.0)
        turns = ((0.0, 0.5), (0.25, 0.5))
    trials: list[Trial] = []
    for mpc in ("gvmpc", "convex"):
        for vx in straight:
            trials.append(Trial("main", mpc, vx, 0.0, dur, settle, window))
        for vx, w in turns:
            trials.append(Trial("main", mpc, vx, w, dur, settle, window))
    if args.library:  # the gait library's equal-step trots cover about ±0.51 m/s
        lib_cmds = ((0.25, 0.0), (0.5, 0.0), (0.0, 0.5), (0.25, 0.5))
        for mpc in ("gvmpc", "convex"):
            for vx, w in lib_cmds[:1] if args.quick else lib_cmds:
                trials.append(
                    Trial("library", mpc, vx, w, dur, settle, window, reference="library")
                )
    if args.variants:
        commands = ((1.0, 0.0),) if args.quick else ((1.0, 0.0), (0.0, 1.0), (0.25, 1.0))
        for vx, w in commands:
            for form, lin in VARIANTS:
                trials.append(Trial("variants", "gvmpc", vx, w, dur, settle, window, form, lin))
    return trials


def run_all(trials: list[Trial], serial: bool) -> Iterator[dict[str, Any]]:
    """Yield results as trials finish (in a 2-process pool, or one at a time here)."""
    if serial:
        for trial in trials:
            yield run_one(trial)
        return
    with ProcessPoolExecutor(max_workers=2) as pool:
        futures = [pool.submit(run_one, trial) for trial in trials]
        for future in as_completed(futures):
            yield future.result()


def _mark(ok: bool) -> str:
    return "ok" if ok else "MISS"


def _f(x: float, fmt: str) -> str:
    return "-" if not math.isfinite(x) else format(x, fmt)


def print_table(title: str, rows: list[dict[str, Any]]) -> None:
    print()
    print(title)
    head = (
        f"{'MPC':<18}{'vx':>5}{'yaw':>5} {'outcome':<9}{'err':>7}{'|err|':>6}{'RMS':>6}"
        f"{'hdg':>7}{'lat':>7}{'RTF':>5}{'ctrl':>6}{'step':>6}{'solve':>6}{'upd':>6}"
        f"{'fb':>4}  targets"
    )
    units = (
        f"{'':<18}{'m/s':>5}{'r/s':>5} {'':<9}{'m/s':>7}{'m/s':>6}{'m/s':>6}"
        f"{'rad':>7}{'m':>7}{'':>5}{'ms':>6}{'ms':>6}{'µs':>6}{'µs':>6}{'':>4}"
    )
    print(head)
    print(units)
    print("-" * (len(head) + 16))
    for r in rows:
        tr: Trial = r["trial"]
        outcome = "FELL" if r["fell"] else ("ok" if r["kind"] == "timeout" else r["kind"])
        marks = [f"rtf {_mark(r['rtf'] >= TARGET_RTF)}"]
        if tr.straight and not r["fell"]:
            marks.insert(0, f"spd {_mark(abs(r['err_mean']) <= TARGET_SPEED_ERR_MPS)}")
            marks.insert(1, f"hdg {_mark(abs(r['heading_drift']) <= TARGET_HEADING_DRIFT_RAD)}")
        print(
            f"{tr.label:<18}{tr.vx_mps:>5.2f}{tr.yaw_rate_radps:>5.2f} {outcome:<9}"
            f"{_f(r['err_mean'], '+.3f'):>7}{_f(abs(r['err_mean']), '.3f'):>6}"
            f"{_f(r['err_rms'], '.3f'):>6}{_f(r['heading_drift'], '+.3f'):>7}"
            f"{_f(r['lat_drift'], '+.3f'):>7}{r['rtf']:>5.2f}{r['ctrl_step_ms']:>6.2f}"
            f"{r['wall_per_step_ms']:>6.2f}{r['solve_med_us']:>6.0f}{r['update_med_us']:>6.0f}"
            f"{r['fallbacks']:>4d}  {', '.join(marks)}"
        )
    for r in rows:
        if r["kind"] != "timeout" or r["span_s"] < r["trial"].window_s - 1e-6:
            tr = r["trial"]
            print(
                f"  note: {tr.label} vx {tr.vx_mps:g} yaw {tr.yaw_rate_radps:g}: {r['kind']} "
                f"({r['reason']}) at t = {r['sim_s']:.2f} s; window covered {r['span_s']:.1f} s"
            )


def print_legend(trials: list[Trial], serial: bool) -> None:
    tr = trials[0]
    print()
    lo, hi = tr.settle_s, tr.settle_s + tr.window_s
    per = f"per {WINDOW_NOMINAL_S:g} s"
    how = "one trial at a time (--serial)" if serial else "2 trials in parallel on 2 cores"
    pool = "" if serial else " (ProcessPoolExecutor(max_workers=2))"
    lines = (
        "err: forward speed (trunk velocity in the heading frame of the measured yaw) minus",
        f"     the command over t = {lo:g}..{hi:g} s (after {lo:g} s settling): signed mean",
        "     (< 0: slow), |mean| and RMS (the RMS includes the stride's ripple)",
        f"hdg: heading drift, unwrapped yaw change minus commanded yaw rate x time, {per}",
        f"lat: lateral drift, integral of the heading-frame lateral velocity, {per}",
        f"RTF: simulated s per wall s of run_trial, log on, measured with {how}{pool};",
        "     other processes on the machine share the cores too (see the load average)",
        "ctrl: controller.step per control step (the MPC runs on some steps only);",
        "step: whole loop per control step (controller + physics + sensing + log + scoring)",
        "solve/upd: closed-loop median MPC QP solve / full update (linearise + update + solve)",
        "fb: MPC fallbacks (failed QPs replaced by the last good or a static force split)",
    )
    print("\n".join(lines))
    print(
        f"targets: straight |mean err| <= {TARGET_SPEED_ERR_MPS:g} m/s, |heading drift| <= "
        f"{TARGET_HEADING_DRIFT_RAD:g} rad in 10 s; RTF >= {TARGET_RTF:g}"
    )
    print("outside reference (motion_imitation, C++ convex MPC in PyBullet, this kind of machine):")
    print("  forward-speed error ~0.09 m/s (it runs ~0.07 m/s slow at 0.25 m/s), heading drift")
    print("  0.07-0.8 rad in 10 s, real-time factor 1.8-2.9, whole control step 1.4-2.8 ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="trial length, s")
    parser.add_argument("--settle", type=float, default=2.0, help="settling before the window")
    parser.add_argument("--variants", action="store_true", help="also GVMPC's four variants")
    parser.add_argument(
        "--library", action="store_true", help="also both MPCs tracking the gait library's trot"
    )
    parser.add_argument("--serial", action="store_true", help="one trial at a time (RTF)")
    parser.add_argument("--quick", action="store_true", help="smoke run: 5 s trials, 0.5 m/s")
    args = parser.parse_args()
    if args.quick:
        args.seconds = 5.0
    if args.seconds - args.settle < 1.0:
        parser.error("--seconds must exceed --settle by at least 1 s")
    trials = build_trials(args)
    fingerprint = source_fingerprint()
    print("Flat-ground trot benchmark (ground-truth state, flat terrain, 1 kHz physics)")
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, load average "
        f"{os.getloadavg()[0]:.2f}; python {platform.python_version()}; "
        f"{len(trials)} trials of {args.seconds:g} s, "
        f"{'serial' if args.serial else '2 in parallel'}"
    )
    print(
        f"stepstone sources {fingerprint}; GVMPC default: force_form={DEFAULT_FORM}, "
        f"linearization={DEFAULT_LIN}; control every {RunConfig().control_dt_s * 1e3:g} ms, "
        f"MPC every {TrotControllerConfig().mpc_period_s * 1e3:g} ms"
    )
    t0 = time.perf_counter()
    results: dict[Trial, dict[str, Any]] = {}
    for i, r in enumerate(run_all(trials, args.serial), start=1):
        tr = r["trial"]
        results[tr] = r
        print(
            f"  [{i:>2}/{len(trials)}] {tr.label} vx {tr.vx_mps:g} yaw {tr.yaw_rate_radps:g}: "
            f"{r['kind']}, {r['wall_s']:.1f} s wall ({time.perf_counter() - t0:.0f} s elapsed)",
            flush=True,
        )
    main_rows = [results[t] for t in trials if t.group == "main"]
    print_table("Both MPCs (default GVMPC variant)", main_rows)
    variant_rows = [results[t] for t in trials if t.group == "variants"]
    if variant_rows:
        print_table("GVMPC variants (force_form/linearization)", variant_rows)
    library_rows = [results[t] for t in trials if t.group == "library"]
    if library_rows:
        print_table("Gait-library reference (equal-step library gait at the command)", library_rows)
    print_legend(trials, args.serial)
    print(f"total wall time {time.perf_counter() - t0:.0f} s")
    if source_fingerprint() != fingerprint:
        print(f"WARNING: the stepstone sources changed during the run (now {source_fingerprint()})")


if __name__ == "__main__":
    main()
