"""One trial, written to a folder: config, log, summary, plots, terrain picture, video.

``config.json`` is :meth:`RunSpec.to_dict`: the terrain, the controller's registry name
and its full configuration (every field, nested: ``controller_config``), the world and
run settings; :meth:`RunSpec.from_dict` reads it back to the same spec.
:func:`configure_controller` resolves a controller's configuration from its registry
defaults, a JSON/TOML file of fields (or a run's ``config.json``) and field overrides.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from stepstone.errors import ConfigError, check_fields
from stepstone.experiments.outputs import StopOnSignal, prepare_folder
from stepstone.overrides import apply_overrides, from_dict, load_overrides_file, to_dict
from stepstone.sim.files import write_atomic, write_text_atomic
from stepstone.sim.loop import RunConfig, StopRequest, run_trial
from stepstone.sim.plots import plot_run
from stepstone.sim.types import Outcome, OutcomeKind
from stepstone.sim.video import VideoRecorder
from stepstone.sim.world import World, WorldConfig
from stepstone.stack.registry import controller_entry
from stepstone.terrain import TerrainConfig, make_terrain, plot_terrain

_SPEC_KEYS = ("terrain", "controller", "controller_config", "world", "run", "video")


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines a single run; saved as ``config.json`` beside its results.

    controller: a registry name (:mod:`stepstone.stack.registry`); controller_config: its
    configuration (an instance of the entry's config type), None for the entry's default
    (the spec then holds the default itself).
    """

    terrain: TerrainConfig = field(default_factory=lambda: TerrainConfig(kind="random", seed=0))
    controller: str = "stand"
    controller_config: Any = None
    world: WorldConfig = field(default_factory=WorldConfig)
    run: RunConfig = field(default_factory=RunConfig)
    video: bool = True

    def __post_init__(self) -> None:
        check_fields(self)
        entry = controller_entry(self.controller)
        if self.controller_config is None:
            object.__setattr__(self, "controller_config", entry.default_config)
        else:
            entry.check_config(self.controller_config)

    def to_dict(self) -> dict[str, object]:
        return {
            "terrain": to_dict(self.terrain),
            "controller": self.controller,
            "controller_config_type": type(self.controller_config).__name__,
            "controller_config": to_dict(self.controller_config),
            "world": to_dict(self.world),
            "run": to_dict(self.run),
            "video": self.video,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The spec of :meth:`to_dict` (a missing field takes its default; a
        ``controller_config`` with only some fields sets those over the entry's defaults)."""
        extra = set(data) - {*_SPEC_KEYS, "controller_config_type"}
        if extra:
            raise ConfigError(
                f"unknown run-spec field(s) {', '.join(sorted(extra))}: "
                f"valid fields are {', '.join(_SPEC_KEYS)}"
            )
        entry = controller_entry(str(data.get("controller", "stand")))
        fields = data.get("controller_config") or {}
        if not isinstance(fields, Mapping):
            raise ConfigError("controller_config must be a table of the controller's fields")
        video = data.get("video", True)
        if not isinstance(video, bool):
            raise ConfigError(f"video={video!r} is not a valid value: expected bool")
        return cls(
            terrain=from_dict(TerrainConfig, data.get("terrain", {}), "terrain"),
            controller=entry.name,
            controller_config=apply_overrides(entry.default_config, fields),
            world=from_dict(WorldConfig, data.get("world", {}), "world"),
            run=from_dict(RunConfig, data.get("run", {}), "run"),
            video=video,
        )


def read_controller_file(path: str | Path) -> tuple[str | None, dict[str, Any]]:
    """(controller name or None, fields) of a ``--config`` file: a JSON or TOML table of
    the controller configuration's fields (nested tables or dotted keys), optionally with
    a top-level ``controller = "NAME"``; or a run's ``config.json`` (its
    ``controller_config``, and its ``controller``)."""
    data = load_overrides_file(path)
    if "controller_config" in data:
        name, fields = data.get("controller"), data["controller_config"]
    else:
        name, fields = data.pop("controller", None), data
    if name is not None and not isinstance(name, str):
        raise ConfigError(f"config file {str(path)!r}: controller={name!r} must be a name")
    if not isinstance(fields, dict):
        raise ConfigError(f"config file {str(path)!r}: controller_config must be a table")
    return name, fields


def configure_controller(
    name: str | None = None,
    config_file: str | Path | None = None,
    overrides: Mapping[str, object] | None = None,
) -> tuple[str, Any]:
    """(registry name, configuration) of a run's controller: the entry's defaults, then the
    fields of ``config_file`` (:func:`read_controller_file`), then ``overrides`` (dotted
    path -> value, e.g. from ``--set``).  The name is ``name``, else the file's, else
    ``"stand"``; a file written for another controller than ``name`` is a ConfigError."""
    file_name, fields = (None, {}) if config_file is None else read_controller_file(config_file)
    if name is not None and file_name is not None and name != file_name:
        raise ConfigError(
            f"config file {str(config_file)!r} is for controller {file_name!r}, not {name!r}: "
            "leave out --controller, or the file's controller"
        )
    entry = controller_entry(name or file_name or "stand")
    config = apply_overrides(apply_overrides(entry.default_config, fields), overrides or {})
    return entry.name, config


@dataclass(frozen=True)
class RunReport:
    outcome: Outcome
    out_dir: Path
    files: tuple[Path, ...]
    video_note: str  # why there is no video, or ""
    wall_s: float

    @property
    def interrupted(self) -> bool:
        """The run was stopped by a signal (its files hold what was complete)."""
        return self.outcome.kind is OutcomeKind.INTERRUPTED


def run_to_folder(
    spec: RunSpec,
    out_dir: str | Path,
    overwrite: bool = False,
    stop: StopRequest | None = None,
) -> RunReport:
    """Run ``spec`` and write its files into ``out_dir``.

    The folder is created; one that holds files is refused unless ``overwrite``, which
    first deletes an earlier run's files (:func:`~stepstone.experiments.outputs.
    prepare_folder`).  Every file is written atomically.  The first SIGINT or SIGTERM
    (or ``stop`` returning a reason) ends the trial as ``interrupted``: the log, plots
    and video of the part that ran are written and ``summary.json`` says
    ``"interrupted": true``; a second signal stops at once (KeyboardInterrupt), leaving
    only complete files.  File-system failures are OutputErrors naming the path.
    """
    out = prepare_folder(out_dir, overwrite)
    entry = controller_entry(spec.controller)
    if entry.takes_course:  # the stone trots: the start prior from this course
        from stepstone.stack.stones_config import with_course

        spec = replace(spec, controller_config=with_course(spec.controller_config, spec.terrain))
    oracle, camera = entry.world_needs(spec.controller_config)
    if (oracle and not spec.world.oracle) or (camera is not None and spec.world.camera is None):
        # The world provides what the controller's configuration reads (ground truth for
        # the oracles and the nominal trots, the camera the robot carries); the saved
        # config says so.
        needs = replace(spec.world, oracle=spec.world.oracle or oracle)
        spec = replace(spec, world=replace(needs, camera=needs.camera or camera))
    noise = entry.sensor_noise(spec.controller_config)
    if noise is not None and spec.world.sensor_noise is None:  # the robot's own sensors
        spec = replace(spec, world=replace(spec.world, sensor_noise=noise))
    with StopOnSignal() as signals:

        def should_stop() -> str | None:
            return signals() or (stop() if stop is not None else None)

        files = [write_text_atomic(out / "config.json", json.dumps(spec.to_dict(), indent=2))]
        world = World(make_terrain(spec.terrain), spec.world)
        terrain = world.terrain  # the course as built (a stone-height fault moves stones)
        files.append(write_atomic(out / "terrain.png", lambda tmp: plot_terrain(terrain, tmp)))
        controller = entry.make(spec.controller_config, terrain)
        recorder, note = (None, "video not requested")
        if spec.video:
            recorder, note = VideoRecorder.create(world, out / "video.mp4")
        try:
            t0 = time.perf_counter()
            result = run_trial(
                world, controller, spec.run, on_step=recorder, should_stop=should_stop
            )
            wall_s = time.perf_counter() - t0
            if result.log is not None:
                log = result.log
                files.append(log.save(out / "log.npz"))
                title = f"{spec.controller} on {spec.terrain.kind} (seed {spec.terrain.seed})"
                files.append(
                    write_atomic(out / "plots.png", lambda tmp: plot_run(log.arrays(), tmp, title))
                )
            if result.log is not None and hasattr(controller, "plans"):
                files += _stone_pictures(out, terrain, controller, result, spec)
            if recorder is not None:
                video = recorder.close()
                recorder = None
                if video is not None:
                    files.append(video)
        finally:
            if recorder is not None:  # an exception (or a second Ctrl-C) on the way
                recorder.abort()
        interrupted = result.outcome.kind is OutcomeKind.INTERRUPTED
        summary = {
            "outcome": result.outcome.to_dict(),
            "interrupted": interrupted,
            "wall_time_s": wall_s,
            "real_time_factor": result.outcome.duration_s / wall_s if wall_s > 0 else None,
            "mpc_fallbacks": _mpc_fallbacks(controller),
            "video": note or "video.mp4",
        }
        files.append(write_text_atomic(out / "summary.json", json.dumps(summary, indent=2)))
    return RunReport(result.outcome, out, tuple(files), note, wall_s)


def _mpc_fallbacks(controller: Any) -> int | None:
    """Failed QP solves the controller's MPC replaced by its fallback (None: no MPC)."""
    count = getattr(getattr(controller, "mpc", None), "fallback_count", None)
    return None if count is None else int(count)


def _stone_pictures(
    out: Path, terrain: Any, controller: Any, result: Any, spec: RunSpec
) -> list[Path]:
    """The paper's panels (B) map.png and (C) velocity.png of a stone trial."""
    from stepstone.experiments.stone_plots import plot_forward_velocity, plot_stone_map

    a = result.log.arrays()
    name = f"{spec.controller} on {spec.terrain.kind} (seed {spec.terrain.seed})"
    p_map = write_atomic(
        out / "map.png",
        lambda tmp: plot_stone_map(
            tmp, terrain, controller, result.outcome, a["base_p_world"][:, :2],
            f"{name}: the last map (a window around the robot), mask (green),\n"
            "planned (o) and actual (x) footholds, trunk",
        ),
    )  # fmt: skip
    p_vel = write_atomic(
        out / "velocity.png",
        lambda tmp: plot_forward_velocity(
            tmp, terrain, controller, a["t_s"], a["base_p_world"][:, 0],
            a["base_v_world"][:, 0], f"{name}: forward velocity (grey: trunk over a gap)",
        ),
    )  # fmt: skip
    return [p_map, p_vel]
