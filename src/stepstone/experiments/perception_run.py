"""See a course: the A1 stands on the start platform and maps the stones ahead.

The depth camera runs at its rate (30 Hz), each image is fused into the elevation map
with the *estimated* base pose (the InEKF on the A1's own sensors) or, with
``pose_oracle``, the true one; the map is segmented into footholds.  Written: the last
depth image (``depth.png``) and the map with its steppable mask and the robot's feet
(``map.png``, like panel B of the paper's staggered-terrain figure), plus ``perception.json``
with the mask's agreement with the terrain's ground truth.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from stepstone.control.standing import StandingController
from stepstone.errors import check_range
from stepstone.estimation.base_estimator import BaseStateEstimator
from stepstone.perception.pipeline import PerceptionPipeline
from stepstone.perception.plot import plot_foothold_map
from stepstone.perception.points import BasePose
from stepstone.sim.depth_camera import DepthCamera, DepthCameraConfig, DepthImage
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import TerrainConfig, make_terrain


@dataclass(frozen=True)
class PerceptionRunSpec:
    terrain: TerrainConfig = field(default_factory=lambda: TerrainConfig(kind="staggered"))
    camera: DepthCameraConfig = field(default_factory=DepthCameraConfig)
    duration_s: float = 1.0
    pose_oracle: bool = False

    def __post_init__(self) -> None:
        check_range("duration_s", self.duration_s, 0.05, 60.0)


def _save_depth_png(image: DepthImage, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    shown = ax.imshow(image.depth_m, cmap="viridis")
    fig.colorbar(shown, ax=ax, label="depth (m), white = invalid")
    ax.set_title(
        f"depth camera, t = {image.t_s:.2f} s ({image.intrinsics.width}x{image.intrinsics.height})"
    )
    ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run_perception(spec: PerceptionRunSpec, out_dir: str | Path) -> dict[str, float]:
    """Stand for ``duration_s``, map the course, write the pictures; return the figures."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    terrain = make_terrain(spec.terrain)
    world = World(terrain, WorldConfig(oracle=True))
    readings = world.reset()
    controller = StandingController()
    controller.reset(readings)
    estimator = BaseStateEstimator()
    assert readings.oracle is not None
    estimator.reset(readings.oracle.base, readings.t_s)
    with DepthCamera(world, spec.camera) as camera:
        pipeline = PerceptionPipeline(world.model, camera.noise_model)
        last: DepthImage | None = None
        n_frames = 0
        for _ in range(round(spec.duration_s / 0.002)):
            readings = world.step(controller.step(readings.t_s, readings), n_substeps=2)
            estimate = estimator.update(readings)
            image = camera.poll()
            if image is None:
                continue
            assert readings.oracle is not None
            pose = (
                BasePose.from_ground_truth(readings.oracle.base)
                if spec.pose_oracle
                else BasePose.from_estimate(estimate)
            )
            pipeline.integrate(image, pose)
            last, n_frames = image, n_frames + 1
    footholds = pipeline.footholds(ground_height_m=0.0)
    snap = pipeline.map.snapshot()
    assert readings.oracle is not None
    feet = readings.oracle.p_feet_world[:, :2]
    plot_foothold_map(
        snap,
        footholds,
        out / "map.png",
        foothold_xy=feet,
        robot_xy=readings.oracle.base.p_world[:2],
        title=f"{spec.terrain.kind} seed {spec.terrain.seed}: elevation map, steppable mask, feet",
    )
    if last is not None:
        _save_depth_png(last, out / "depth.png")
    xy = snap.geometry.centers_xy()[snap.known]
    truth = terrain.is_steppable(xy, margin_m=0.05)
    mask = footholds.is_steppable(xy)
    union = float(np.count_nonzero(truth | mask))
    figures = {
        "frames": float(n_frames),
        "known_cells": float(xy.shape[0]),
        "mask_iou_vs_truth": float(np.count_nonzero(truth & mask)) / union if union else 0.0,
        "camera_backend_render": float(camera.backend == "render"),
    }
    (out / "perception.json").write_text(json.dumps(figures, indent=2))
    return figures
