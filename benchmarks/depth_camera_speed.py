"""Time per depth frame of the render and ray-cast backends (median wall time).

The A1 stands on an aligned stepping-stone course; each backend captures the same view
``--repeats`` times at the default D435-like resolution (424 x 240) with the default
noise model, and separately without noise and with the ground-truth robot mask.

    python benchmarks/depth_camera_speed.py [--repeats 20] [--width 424] [--height 240]
"""

from __future__ import annotations

import argparse
import statistics
import time

import stepstone  # noqa: F401  (picks MUJOCO_GL before mujoco is imported)
from stepstone.errors import ConfigError
from stepstone.sim.depth_camera import DepthCamera, DepthCameraConfig
from stepstone.sim.depth_noise import DepthNoiseConfig
from stepstone.sim.world import World
from stepstone.terrain import TerrainConfig, make_terrain


def frame_ms(camera: DepthCamera, repeats: int) -> tuple[float, float]:
    """(median, best) wall time of ``camera.capture()``, ms."""
    camera.capture()  # warm-up (first render compiles shaders, allocates buffers)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        camera.capture()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times), 1e3 * min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--width", type=int, default=424)
    parser.add_argument("--height", type=int, default=240)
    args = parser.parse_args()
    world = World(make_terrain(TerrainConfig(kind="aligned", seed=0)))
    size = {"width": args.width, "height": args.height}
    variants = {
        "noisy": {},
        "noise-free": {"noise": DepthNoiseConfig.noise_free()},
        "noisy + robot mask": {"robot_mask": True},
    }
    print(f"depth camera, {args.width} x {args.height}, median of {args.repeats} frames")
    for backend in ("render", "raycast"):
        for label, extra in variants.items():
            try:
                cfg = DepthCameraConfig(backend=backend, **size, **extra)  # type: ignore[arg-type]
                camera = DepthCamera(world, cfg)
            except ConfigError as exc:
                print(f"  {backend:8s} {label:20s} unavailable: {exc}")
                break
            with camera:
                ms, best = frame_ms(camera, args.repeats)
            rate = f"{1e3 / ms:6.1f} frames/s"
            print(f"  {backend:8s} {label:20s} {ms:8.2f} ms/frame ({rate}; best {best:.2f} ms)")


if __name__ == "__main__":
    main()
