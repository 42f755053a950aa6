"""Real-time factor of the run loop (simulated seconds per wall second).

Runs the standing controller for a few simulated seconds on each terrain kind, and the
closed-loop flat trot (0.5 m/s, ground-truth state, 1 kHz physics) with each stance MPC
at 500 Hz (the default ``RunConfig.control_dt_s``) and 1 kHz leg control, several times,
one run at a time, and prints the median real-time factor (log on; the standing loop also
with the log off, and with the log off and the default depth camera in the loop: 424 x 240
at 30 Hz, D435 noise, rendered if OpenGL is available), MuJoCo's own step rate and the
machine's load average (other jobs share the cores: compare figures from the same run).
BLAS is pinned to one thread.

    python benchmarks/sim_speed.py [--seconds 5] [--repeats 5] [--no-stand] [--no-trot]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from stepstone.control.standing import StandingController  # noqa: E402
from stepstone.planning.nominal_reference import VelocityCommand  # noqa: E402
from stepstone.sim.depth_config import DepthCameraConfig  # noqa: E402
from stepstone.sim.loop import RunConfig, run_trial  # noqa: E402
from stepstone.sim.world import World, WorldConfig  # noqa: E402
from stepstone.stack.trot import TrotController, TrotControllerConfig  # noqa: E402
from stepstone.terrain import TERRAIN_KINDS, TerrainConfig, make_terrain  # noqa: E402

TARGET_TROT_RTF = 5.0


def real_time_factor(kind: str, seconds: float, record: bool, camera: bool = False) -> float:
    world_config = WorldConfig(camera=DepthCameraConfig() if camera else None)
    world = World(make_terrain(TerrainConfig(kind=kind, seed=0)), world_config)
    controller = StandingController()
    t0 = time.perf_counter()
    result = run_trial(world, controller, RunConfig(duration_s=seconds, record=record))
    rtf = result.outcome.duration_s / (time.perf_counter() - t0)
    world.close()
    return rtf


def trot_real_time_factor(mpc: str, seconds: float, control_dt_s: float) -> tuple[float, str]:
    """RTF of one closed-loop flat trot (log on) and how it ended."""
    world = World(
        make_terrain(TerrainConfig(kind="flat", seed=0, flat_length_m=40.0)),
        WorldConfig(oracle=True),
    )
    controller = TrotController(TrotControllerConfig(mpc=mpc, command=VelocityCommand(vx_mps=0.5)))
    config = RunConfig(duration_s=seconds, control_dt_s=control_dt_s, record=True)
    t0 = time.perf_counter()
    result = run_trial(world, controller, config)
    return result.outcome.duration_s / (time.perf_counter() - t0), result.outcome.kind.value


def physics_only_factor(seconds: float) -> float:
    import mujoco  # after stepstone, which picks the OpenGL backend (MUJOCO_GL) the camera uses

    world = World(make_terrain(TerrainConfig(kind="random", seed=0)))
    n = round(seconds / world.config.physics_dt_s)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(world.model, world.data)
    return seconds / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-stand", action="store_true", help="skip the standing loop")
    parser.add_argument("--no-trot", action="store_true", help="skip the trot")
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at the start")
    if not args.no_stand:
        print(f"standing loop, 1 kHz physics, 500 Hz control, {args.seconds:g} s x {args.repeats}")
        print(f"{'terrain':<10} {'RTF (log on)':>13} {'RTF (log off)':>14} {'+ camera':>9}")
        for kind in TERRAIN_KINDS:
            on = [real_time_factor(kind, args.seconds, True) for _ in range(args.repeats)]
            off = [real_time_factor(kind, args.seconds, False) for _ in range(args.repeats)]
            cam = [real_time_factor(kind, args.seconds, False, True) for _ in range(args.repeats)]
            print(
                f"{kind:<10} {statistics.median(on):>13.1f} {statistics.median(off):>14.1f} "
                f"{statistics.median(cam):>9.1f}"
            )
    if not args.no_trot:
        print(
            f"closed-loop flat trot, 0.5 m/s, ground-truth state, 1 kHz physics, log on, "
            f"{args.seconds:g} s x {args.repeats}, one at a time (target RTF >= "
            f"{TARGET_TROT_RTF:g})"
        )
        print(f"{'MPC':<8} {'leg control':>12} {'RTF median':>11} {'min':>6} {'max':>6}  outcome")
        for mpc in ("gvmpc", "convex"):
            for dt in (0.002, 0.001):
                runs = [trot_real_time_factor(mpc, args.seconds, dt) for _ in range(args.repeats)]
                rtf = [r for r, _ in runs]
                kinds = ",".join(sorted({k for _, k in runs}))
                print(
                    f"{mpc:<8} {1.0 / dt:>9.0f} Hz {statistics.median(rtf):>11.2f} "
                    f"{min(rtf):>6.2f} {max(rtf):>6.2f}  {kinds}"
                )
    raw = [physics_only_factor(args.seconds) for _ in range(args.repeats)]
    print(f"MuJoCo mj_step alone (no controller, no sensing): RTF {statistics.median(raw):.1f}")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
