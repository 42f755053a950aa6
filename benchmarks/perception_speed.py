"""Perception speed and accuracy: elevation-map update and segmentation per depth frame,
height RMSE and steppable-mask IoU on each terrain kind during a scripted walk.

The A1 in its nominal standing pose glides along the course at 0.3 m/s (the trunk is
placed kinematically, no physics), a 424×240 depth frame is ray-cast every 1/30 s from
the ``depth_camera`` (``tests/perception/raycast.py``; independent of the camera module),
transformed with the *true* pose and fused into the default map (1.25 cm cells, 2.4 m ×
2.4 m). Two sensing variants share the rays: ``clean`` (exact depth) and ``noisy``
(σ(d) = 0.001 + 0.0025 d² m along each ray, 1 % dropouts).

Timings (one thread; BLAS pinned before numpy loads): ``transform`` (camera points →
world points with variances), ``fuse`` (move the window + Kalman fusion), ``segment``
(snapshot + segmentation + FootholdMap). Each noisy frame is processed ``--repeat`` times
on copies of the map and the fastest time kept (robust to a busy machine); median and
95th percentile over the walk, with the load average printed beside them.

Scores every 10th frame over the *seen region* (the cells whose centre, at the stone
tops' level, was inside some frame's image, less those within the 5 cm margin of that
footprint's edge, as ``tests/perception/test_walk.py``), up to 0.8 m ahead of the base
(``near``) and all of it (``all``): height RMSE on known cells ≥ 1 cell inside a top face;
IoU of the steppable mask against the ground truth, the top faces shrunk by a 5 cm disc
(``truth``: ``tests.perception.metrics.terrain_steppable``), against the per-box
``Terrain.is_steppable(xy, 0.05)`` (``box``: also a phantom 10 cm strip where two faces
touch), and the truth IoU ignoring cells within one cell of the true boundary (``tol``).
Means over the walk.

    python benchmarks/perception_speed.py [--kinds aligned staggered random flat]
        [--seed 0] [--max-frames 0]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.perception

from scipy import ndimage  # noqa: E402
from tests.perception.metrics import camera_footprint, iou, terrain_steppable  # noqa: E402
from tests.perception.raycast import HEIGHT, WIDTH, cast_depth, set_trunk_pose  # noqa: E402
from tests.perception.scenes import add_noise  # noqa: E402

from stepstone.perception import (  # noqa: E402
    BasePose,
    CameraExtrinsics,
    ElevationMap,
    FootholdMap,
    camera_points_to_world,
    segment_steppable,
)
from stepstone.robot import a1  # noqa: E402
from stepstone.sim.world import World  # noqa: E402
from stepstone.terrain import Terrain, TerrainConfig, make_terrain  # noqa: E402

SPEED_M_S, RATE_HZ, AHEAD_M, SCORE_EVERY = 0.3, 30.0, 0.8, 10
VARIANTS = ("clean", "noisy")


def scores(
    emap: ElevationMap, terrain: Terrain, x_base: float, cams: list, fovy: float
) -> dict[str, float]:
    """RMSE (mm) and IoUs of one map state (see the module docstring)."""
    snap = emap.snapshot()
    g = snap.geometry
    h = g.resolution_m
    seg = segment_steppable(snap)
    centers = g.centers_xy()
    truth = terrain_steppable(terrain, g, 0.05)
    inner = terrain_steppable(terrain, g, h)
    band = terrain_steppable(terrain, g, 0.05 - h) & ~terrain_steppable(terrain, g, 0.05 + h)
    box = terrain.is_steppable(centers, margin_m=0.05)
    r = 0.05 / h + 0.5
    i = np.arange(-int(np.ceil(r)), int(np.ceil(r)) + 1)
    disc = i[:, None] ** 2 + i[None, :] ** 2 <= r * r
    seen = ndimage.binary_erosion(
        camera_footprint(g, cams, fovy, WIDTH, HEIGHT), structure=disc, border_value=0
    )
    out: dict[str, float] = {}
    for name, region in (
        ("near", seen & (centers[..., 0] <= x_base + AHEAD_M)),
        ("all", seen),
    ):
        tops = inner & region & snap.known
        err = snap.height[tops] - terrain.top_height(centers[tops])
        out[f"rmse_{name}"] = 1e3 * float(np.sqrt(np.mean(err**2))) if err.size else np.nan
        out[f"truth_{name}"] = iou(seg.steppable, truth, region)
        out[f"box_{name}"] = iou(seg.steppable, box, region)
        out[f"tol_{name}"] = iou(seg.steppable, truth, region & ~band)
    return out


def run(kind: str, seed: int, max_frames: int, repeat: int) -> tuple[dict[str, list[float]], dict]:
    terrain = make_terrain(TerrainConfig(kind=kind, seed=seed))
    world = World(terrain)
    ext = CameraExtrinsics.from_mujoco(world.model)
    rng = np.random.default_rng(seed)
    maps = {v: ElevationMap() for v in VARIANTS}
    times: dict[str, list[float]] = {
        "transform": [],
        "fuse": [],
        "segment": [],
        "update": [],
        "points": [],
    }
    acc: dict[str, dict[str, list[float]]] = {v: {} for v in VARIANTS}
    cams: list = []
    fovy = float(world.model.cam_fovy[world.model.camera("depth_camera").id])
    n_frames = int(terrain.goal_x / (SPEED_M_S / RATE_HZ)) + 1
    if max_frames > 0:
        n_frames = min(n_frames, max_frames)
    for k in range(n_frames):
        x = k * SPEED_M_S / RATE_HZ
        set_trunk_pose(world, (x, 0.0, a1.NOMINAL_STANDING_HEIGHT_M))
        pose = BasePose.from_ground_truth(world.ground_truth().base)
        depth = cast_depth(world)
        cams.append((depth.cam_pos_world, depth.cam_R_world))
        noisy = add_noise(depth.points_cam, rng, 0.01)
        for v in VARIANTS:
            pts, var = (depth.points_cam, depth.var_range_m2) if v == "clean" else noisy
            if v != "noisy":
                maps[v].update(camera_points_to_world(pts, var, ext, pose), pose)
            else:  # timed: the same frame `repeat` times on copies of the map, the fastest
                best = [np.inf, np.inf, np.inf, np.inf]
                before = maps[v]
                for _ in range(repeat):
                    m = copy.deepcopy(before)
                    t0 = time.perf_counter()
                    cloud = camera_points_to_world(pts, var, ext, pose)
                    t1 = time.perf_counter()
                    m.update(cloud, pose)
                    t2 = time.perf_counter()
                    FootholdMap.from_segmentation(segment_steppable(m.snapshot()))
                    t3 = time.perf_counter()
                    laps = (t1 - t0, t2 - t1, t3 - t2, t2 - t0)
                    best = [min(b, t) for b, t in zip(best, laps, strict=True)]
                maps[v] = m
                times["transform"].append(best[0])
                times["fuse"].append(best[1])
                times["segment"].append(best[2])
                times["update"].append(best[3])
                times["points"].append(float(len(cloud)))
            if k % SCORE_EVERY == SCORE_EVERY - 1:
                for name, value in scores(maps[v], terrain, x, cams, fovy).items():
                    acc[v].setdefault(name, []).append(value)
    return times, acc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", nargs="+", default=["aligned", "staggered", "random", "flat"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-frames", type=int, default=0, help="0: the whole course")
    parser.add_argument(
        "--repeat", type=int, default=3, help="time each frame this many times, keep the fastest"
    )
    args = parser.parse_args()
    print(f"perception: {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(
        "default map 1.25 cm cells, 2.4 m x 2.4 m (192 x 192); 424 x 240 depth, 30 Hz, "
        "0.3 m/s, true pose"
    )
    all_times: dict[str, list[float]] = {"transform": [], "fuse": [], "segment": [], "update": []}
    rows = []
    for kind in args.kinds:
        times, acc = run(kind, args.seed, args.max_frames, max(1, args.repeat))
        for key in all_times:
            all_times[key] += times[key]
        rows.append((kind, len(times["fuse"]), np.median(times["points"]), acc))
    print(f"\nload average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"time per frame (ms, fastest of {max(1, args.repeat)} per frame)  median    p95    min")
    for key, values in all_times.items():
        ms = 1e3 * np.asarray(values)
        name = "update (transform+fuse)" if key == "update" else key
        print(f"  {name:<24}{np.median(ms):8.2f}{np.percentile(ms, 95):7.2f}{ms.min():7.2f}")
    print("\naccuracy (mean over the walk; RMSE mm; IoU truth / tolerant / per-box)")
    for kind, n, pts, acc in rows:
        print(f"  {kind} ({n} frames, ~{pts:.0f} points/frame)")
        for v in VARIANTS:
            m = {k: float(np.nanmean(vals)) for k, vals in acc[v].items()}
            for region in ("near", "all"):
                print(
                    f"    {v:<6} {region:<5} RMSE {m[f'rmse_{region}']:6.2f}   IoU "
                    f"{m[f'truth_{region}']:.3f} / {m[f'tol_{region}']:.3f} / "
                    f"{m[f'box_{region}']:.3f}"
                )


if __name__ == "__main__":
    main()
