"""See a course: the A1 stands on the start platform and maps the stones ahead.

A trial of the ordinary run loop (:func:`~stepstone.sim.loop.run_trial`) on a world with
the depth camera (``WorldConfig.camera``): the camera runs at its own rate (30 Hz) and
each image reaches the controller in ``readings.depth``.  The controller
(:class:`PerceivingStand`) holds the nominal stance and fuses each image into the
elevation map (:class:`~stepstone.perception.pipeline.PerceptionPipeline`) with the
*estimated* base pose (the InEKF on the A1's own sensors, updated every control step) or,
with ``pose_oracle``, the true one; the map is segmented into footholds.  Written: the
last depth image (``depth.png``) and the map with its steppable mask and the robot's feet
(``map.png``, like panel B of the paper's staggered-terrain figure), plus ``perception.json``
with the mask's agreement with the terrain's ground truth: over every known cell
(``mask_iou_vs_truth``) and, as the planner sees it, in bands ahead of the robot
(:func:`~stepstone.perception.bands.band_scores`: ``near_0.2-0.5_precision`` …, over the
known cells; the fraction of ``nearest_steppable`` answers inside the 5 cm margin and in
a gap; the stones seen with a usable mask).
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
from stepstone.errors import SensorError, check_fields, check_range
from stepstone.estimation.base_estimator import BaseStateEstimator
from stepstone.experiments.outputs import StopOnSignal, prepare_folder
from stepstone.perception.bands import band_scores
from stepstone.perception.pipeline import PerceptionPipeline
from stepstone.perception.plot import plot_foothold_map
from stepstone.perception.points import BasePose
from stepstone.sim.depth_config import DepthCameraConfig
from stepstone.sim.depth_image import DepthImage
from stepstone.sim.files import write_atomic, write_text_atomic
from stepstone.sim.loop import RunConfig, StopRequest, run_trial
from stepstone.sim.types import FloatArray, GroundTruth, OutcomeKind, SensorReadings
from stepstone.sim.world import World, WorldConfig
from stepstone.terrain import Terrain, TerrainConfig, make_terrain


@dataclass(frozen=True)
class PerceptionRunSpec:
    """One perception run.

    camera: the depth camera (rate, resolution, noise, latency, backend, seed).
    duration_s: simulated seconds of standing and looking. Allowed [0.05, 60].
    pose_oracle: map with the true base pose instead of the InEKF's.
    control_dt_s: the controller's period (the run loop's default, 2 ms; a whole multiple
        of the 1 ms physics step, at most the camera's period).
    """

    terrain: TerrainConfig = field(default_factory=lambda: TerrainConfig(kind="staggered"))
    camera: DepthCameraConfig = field(default_factory=DepthCameraConfig)
    duration_s: float = 1.0
    pose_oracle: bool = False
    control_dt_s: float = RunConfig.control_dt_s

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("duration_s", self.duration_s, 0.05, 60.0)
        RunConfig(duration_s=self.duration_s, control_dt_s=self.control_dt_s)  # validates

    def run_config(self) -> RunConfig:
        return RunConfig(duration_s=self.duration_s, control_dt_s=self.control_dt_s, record=False)


class PerceivingStand:
    """Stands (:class:`StandingController`) and maps what the camera sees.

    Every control step updates the InEKF with the readings; each ``readings.depth`` is
    fused into ``pipeline``'s map with the estimated pose, or the true one
    (``pose_oracle``).  Needs an oracle world: the InEKF starts at the true spawn pose.
    """

    def __init__(self, pipeline: PerceptionPipeline, pose_oracle: bool = False) -> None:
        self.pipeline = pipeline
        self.pose_oracle = pose_oracle
        self.stand = StandingController()
        self.estimator = BaseStateEstimator()
        self.last_image: DepthImage | None = None
        self.n_frames = 0

    def reset(self, readings: SensorReadings) -> None:
        if readings.oracle is None:
            raise SensorError("PerceivingStand needs WorldConfig(oracle=True) (initial pose)")
        self.stand.reset(readings)
        self.estimator.reset(readings.oracle.base, readings.t_s)
        self.last_image, self.n_frames = None, 0

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        estimate = self.estimator.update(readings)
        image = readings.depth
        if image is not None:
            if self.pose_oracle:
                assert readings.oracle is not None  # checked in reset
                pose = BasePose.from_ground_truth(readings.oracle.base)
            else:
                pose = BasePose.from_estimate(estimate)
            self.pipeline.integrate(image, pose, readings.q_joints)
            self.last_image, self.n_frames = image, self.n_frames + 1
        return self.stand.step(t_s, readings)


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


def run_perception(
    spec: PerceptionRunSpec,
    out_dir: str | Path,
    overwrite: bool = False,
    stop: StopRequest | None = None,
) -> dict[str, float]:
    """Stand for ``duration_s``, map the course, write the pictures; return the figures.

    ``out_dir`` as for :func:`~stepstone.experiments.single_run.run_to_folder` (created;
    refused if it holds files unless ``overwrite``; files written atomically).  A SIGINT
    or SIGTERM (or ``stop``) ends the standing early: the map of what was seen is written
    and the figures carry ``interrupted`` = 1.0 (else 0.0).
    """
    out = prepare_folder(out_dir, overwrite)
    terrain = make_terrain(spec.terrain)
    with StopOnSignal() as signals:
        with World(terrain, WorldConfig(oracle=True, camera=spec.camera)) as world:
            assert world.camera is not None
            backend = world.camera.backend
            pipeline = PerceptionPipeline(world.model, world.camera.noise_model)
            controller = PerceivingStand(pipeline, spec.pose_oracle)

            def should_stop() -> str | None:
                return signals() or (stop() if stop is not None else None)

            result = run_trial(world, controller, spec.run_config(), should_stop=should_stop)
            end = world.ground_truth()  # the state at the end of the trial
        interrupted = result.outcome.kind is OutcomeKind.INTERRUPTED
        return _write_results(out, spec, terrain, pipeline, controller, end, backend, interrupted)


def _write_results(
    out: Path,
    spec: PerceptionRunSpec,
    terrain: Terrain,
    pipeline: PerceptionPipeline,
    controller: PerceivingStand,
    end: GroundTruth,
    backend: str,
    interrupted: bool,
) -> dict[str, float]:
    """map.png, depth.png (if an image came) and perception.json; returns the figures."""
    last, n_frames = controller.last_image, controller.n_frames
    footholds = pipeline.footholds(ground_height_m=0.0)
    snap = pipeline.map.snapshot()
    feet = end.p_feet_world[:, :2]
    title = f"{spec.terrain.kind} seed {spec.terrain.seed}: elevation map, steppable mask, feet"
    write_atomic(
        out / "map.png",
        lambda tmp: plot_foothold_map(
            snap, footholds, tmp, foothold_xy=feet, robot_xy=end.base.p_world[:2], title=title
        ),
    )
    if last is not None:
        image = last
        write_atomic(out / "depth.png", lambda tmp: _save_depth_png(image, tmp))
    xy = snap.geometry.centers_xy()[snap.known]
    truth = terrain.is_steppable(xy, margin_m=0.05)
    mask = footholds.is_steppable(xy)
    union = float(np.count_nonzero(truth | mask))
    figures = {
        "frames": float(n_frames),
        "known_cells": float(xy.shape[0]),
        "mask_iou_vs_truth": float(np.count_nonzero(truth & mask)) / union if union else 0.0,
        "camera_backend_render": float(backend == "render"),
        "interrupted": float(interrupted),
    }
    base = end.base
    near = band_scores(
        footholds,
        terrain,
        (float(base.p_world[0]), float(base.p_world[1])),
        BasePose.from_ground_truth(base).yaw_rad,
        snap.known,
        np.random.default_rng(spec.terrain.seed),
    )
    figures |= {f"near_{k}": v for k, v in near.items()}
    write_text_atomic(out / "perception.json", json.dumps(figures, indent=2))
    return figures
