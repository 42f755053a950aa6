"""One trial, written to a folder: config, log, summary, plots, terrain picture, video."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from stepstone.errors import ConfigError
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import RunConfig, run_trial
from stepstone.sim.plots import plot_run
from stepstone.sim.types import Outcome
from stepstone.sim.video import VideoRecorder
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.registry import controller_entry
from stepstone.terrain import TerrainConfig, make_terrain, plot_terrain


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines a single run; saved as ``config.json`` beside its results."""

    terrain: TerrainConfig = field(default_factory=lambda: TerrainConfig(kind="random", seed=0))
    controller: str = "stand"
    command: VelocityCommand = field(default_factory=VelocityCommand)
    world: WorldConfig = field(default_factory=WorldConfig)
    run: RunConfig = field(default_factory=RunConfig)
    video: bool = True

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class RunReport:
    outcome: Outcome
    out_dir: Path
    files: tuple[Path, ...]
    video_note: str  # why there is no video, or ""
    wall_s: float


def run_to_folder(spec: RunSpec, out_dir: str | Path) -> RunReport:
    """Run ``spec`` and write its files into ``out_dir`` (created; existing files replaced)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out_dir={str(out)!r} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    entry = controller_entry(spec.controller)
    if entry.needs_oracle and not spec.world.oracle:
        # The trot controllers read the trunk state from ground truth until the
        # estimator is in the loop; say so in the saved config rather than fail.
        spec = replace(spec, world=replace(spec.world, oracle=True))
    (out / "config.json").write_text(json.dumps(spec.to_dict(), indent=2, default=str))
    terrain = make_terrain(spec.terrain)
    plot_terrain(terrain, out / "terrain.png")
    world = World(terrain, spec.world)
    controller = entry.make(spec.command)
    recorder, note = (None, "video not requested")
    if spec.video:
        recorder, note = VideoRecorder.create(world, out / "video.mp4")
    t0 = time.perf_counter()
    result = run_trial(world, controller, spec.run, on_step=recorder)
    wall_s = time.perf_counter() - t0
    files = [out / "config.json", out / "terrain.png"]
    if result.log is not None:
        files.append(result.log.save(out / "log.npz"))
        title = f"{spec.controller} on {spec.terrain.kind} (seed {spec.terrain.seed})"
        files.append(plot_run(result.log.arrays(), out / "plots.png", title))
    if recorder is not None:
        video = recorder.close()
        if video is not None:
            files.append(video)
    summary = {
        "outcome": result.outcome.to_dict(),
        "wall_time_s": wall_s,
        "real_time_factor": result.outcome.duration_s / wall_s if wall_s > 0 else None,
        "video": note or "video.mp4",
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    files.append(out / "summary.json")
    return RunReport(result.outcome, out, tuple(files), note, wall_s)
