"""What a campaign is: its settings, each controller's resolved configuration, its trials.

:class:`CampaignSettings` holds what the user chose (the ``stepstone eval`` options: the
terrains, the controllers, trials per cell, the first course seed S, oracle, commanded
speed, gap range, stones per course, edge margin, ``--set`` fields, time limit, the
``--fault`` specs every trial runs under); it is saved in the campaign's ``config.json``
and read back by ``--resume``.
:func:`build_spec` resolves it, through the same ``configure`` as ``stepstone run``
(registry defaults, ``--vx``, ``--oracle``, ``--set``), into a :class:`CampaignSpec`: one
:class:`ControllerSetup` (configuration and world) per controller.  Trial i of every
cell runs course seed S + i, so every controller meets the same courses (paired cells).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from typing import Any

from stepstone.errors import ConfigError, check_choice, check_fields, check_range
from stepstone.overrides import to_dict
from stepstone.sim.faults import FaultConfig, parse_fault
from stepstone.sim.loop import RunConfig
from stepstone.sim.world import WorldConfig
from stepstone.stack.registry import ControllerEntry, controller_entry
from stepstone.terrain import TerrainConfig
from stepstone.terrain.config import ALL_TERRAIN_KINDS
from stepstone.terrain.feasibility import DEFAULT_MARGIN_M, DEFAULT_MAX_SWING_M

ORACLES = ("none", "state", "map", "both")
DEFAULT_TERRAINS = ("aligned", "staggered", "random")
DEFAULT_CONTROLLERS = ("heuristic", "jacobian-library", "gvmpc")
_MAX_SEED = 2**63 - 1

#: ``configure(name, assignments, vx_mps, oracle) -> (name, config)``: a controller's
#: configuration as ``stepstone run`` makes it (``cli_common._configure``).
Configure = Callable[[str, list[str], float | None, str], tuple[str, Any]]


@dataclass(frozen=True)
class CampaignSettings:
    """The user's choices (module docstring); ``margin_m`` None keeps each controller's
    own edge margin, ``vx_mps`` None its default command, ``overrides`` are ``--set``
    assignments ``KEY=VALUE`` applied to every controller."""

    terrains: tuple[str, ...] = DEFAULT_TERRAINS
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    trials: int = 100
    seed: int = 0
    oracle: str = "none"
    vx_mps: float | None = None
    gap_min_m: float = 0.07
    gap_max_m: float = 0.18
    n_stones: int = 8
    margin_m: float | None = None
    duration_s: float = 40.0
    """Time limit per trial, simulated s: the courses run 3–4.5 m to the goal, and the
    stone trot crosses at ≈ 0.17 m/s (it shortens its steps before gaps): 40 s leaves
    the longest random course half as much again (25 s, the earlier default, timed out
    crossings still under way)."""
    overrides: tuple[str, ...] = ()
    faults: tuple[str, ...] = ()
    """``NAME=VALUE`` faults (:mod:`stepstone.sim.faults`) on every trial, seeded by its
    course seed so every controller meets the same faulted world."""

    def __post_init__(self) -> None:
        check_fields(self)
        for what, names in (("terrains", self.terrains), ("controllers", self.controllers)):
            if not names:
                raise ConfigError(f"{what}=(): name at least one")
            if len(set(names)) != len(names):
                raise ConfigError(f"{what}={list(names)!r}: each may appear once")
        for kind in self.terrains:
            check_choice("terrain", kind, ALL_TERRAIN_KINDS)
        check_choice("oracle", self.oracle, ORACLES)
        if not 1 <= self.trials <= 100_000:
            raise ConfigError(f"trials={self.trials}: allowed 1 to 100000 per cell")
        if not 0 <= self.seed <= _MAX_SEED - self.trials:
            raise ConfigError(f"seed={self.seed}: allowed 0 to {_MAX_SEED - self.trials}")
        if self.margin_m is not None:
            check_range("margin_m", self.margin_m, 0.0, 0.5)
        check_range("duration_s", self.duration_s, 1e-3, 3600.0)
        self.terrain_config(self.terrains[0], self.seed)  # the gap range and stones checked
        self.fault_config(self.seed)  # the fault names and values checked

    def fault_config(self, seed: int) -> FaultConfig | None:
        """The faults of a trial on course ``seed`` (None: no ``faults``)."""
        return parse_fault(list(self.faults), seed=seed) if self.faults else None

    def terrain_config(self, kind: str, seed: int) -> TerrainConfig:
        """The course of ``kind`` with course seed ``seed``."""
        return TerrainConfig(
            kind=kind,
            seed=seed,
            gap_min_m=self.gap_min_m,
            gap_max_m=self.gap_max_m,
            n_stones=self.n_stones,
        )

    def assignments(self, entry: ControllerEntry[Any]) -> list[str]:
        """The ``--set`` assignments for ``entry``: the margin (a stone trot's oracle map and
        camera segmentation), then ``overrides``."""
        margin = []
        if self.margin_m is not None and entry.takes_course:
            margin = [f"margin_m={self.margin_m!r}", f"segmentation.margin_m={self.margin_m!r}"]
        return [*margin, *self.overrides]

    def to_dict(self) -> dict[str, object]:
        return to_dict(self)


@dataclass(frozen=True)
class ControllerSetup:
    """One controller of a campaign: registry name, configuration, the world it runs in."""

    name: str
    config: Any
    world: WorldConfig

    @property
    def margin_m(self) -> float:
        """Edge margin for the course-feasibility oracle, m (the controller's own)."""
        return float(getattr(self.config, "margin_m", DEFAULT_MARGIN_M))

    @property
    def max_swing_m(self) -> float:
        """Largest swing the controller's planner allows, m (the oracle's ``max_swing_m``)."""
        planner = getattr(self.config, "planner", None)
        step_range = getattr(planner, "step_range_m", None)
        return DEFAULT_MAX_SWING_M if step_range is None else float(step_range[1])

    def library_path(self) -> Path | None:
        """The gait-library file the controller reads (None: it reads none)."""
        trot = getattr(self.config, "trot", self.config)
        if getattr(trot, "reference", None) != "library":
            return None
        path = getattr(trot, "library_path", None)
        if path is not None:
            return Path(path)
        from stepstone.library.gait_library import default_library_path

        return default_library_path()

    def to_dict(self) -> dict[str, object]:
        library = self.library_path()
        return {
            "config_type": type(self.config).__name__,
            "config": to_dict(self.config),
            "world": to_dict(self.world),
            "library": None if library is None else {"sha256": file_sha256(library)},
        }


def campaign_world(entry: ControllerEntry[Any], config: Any, oracle: str) -> WorldConfig:
    """The world ``stepstone run`` builds for ``entry`` with ``config`` (as
    :func:`~stepstone.experiments.single_run.run_to_folder` does): ground truth for
    ``--oracle`` and for what the configuration reads, the camera it carries, and the
    sensor noise of its robot where the registry names one."""
    needs_oracle, camera = entry.world_needs(config)
    noise_of = getattr(entry, "sensor_noise", None)
    noise = noise_of(config) if callable(noise_of) else None
    return WorldConfig(oracle=oracle != "none" or needs_oracle, camera=camera, sensor_noise=noise)


@cache
def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclass(frozen=True)
class CampaignTrial:
    """One trial: course ``seed`` of ``terrain`` with ``controller`` (trial ``index``)."""

    terrain: str
    controller: str
    seed: int
    index: int

    @property
    def key(self) -> str:
        """Its file name under ``trials/``."""
        return f"{self.terrain}.{self.controller}.{self.seed}"


@dataclass(frozen=True)
class CampaignSpec:
    """Settings and the resolved controllers (one per ``settings.controllers``, in order)."""

    settings: CampaignSettings
    setups: tuple[ControllerSetup, ...]

    def __post_init__(self) -> None:
        if tuple(s.name for s in self.setups) != self.settings.controllers:
            raise ConfigError("setups must follow settings.controllers, one each")

    @property
    def run(self) -> RunConfig:
        return RunConfig(duration_s=self.settings.duration_s, record=False)

    def setup(self, name: str) -> ControllerSetup:
        return next(s for s in self.setups if s.name == name)

    def trials(self) -> list[CampaignTrial]:
        """Every trial, course-major (trial i of every cell before trial i + 1), so a
        campaign stopped early leaves balanced, paired cells."""
        s = self.settings
        return [
            CampaignTrial(kind, name, s.seed + i, i)
            for i in range(s.trials)
            for kind in s.terrains
            for name in s.controllers
        ]

    def manifest(self) -> dict[str, object]:
        """Everything a trial's result depends on (the result store refuses others): not
        the number of trials, so a campaign can be extended (``--trials`` larger; trial i
        of a cell is course S + i whatever the count)."""
        settings = {k: v for k, v in self.settings.to_dict().items() if k != "trials"}
        return {
            "settings": settings,
            "controllers": {s.name: s.to_dict() for s in self.setups},
            "run": to_dict(self.run),
        }


def build_spec(settings: CampaignSettings, configure: Configure) -> CampaignSpec:
    """Each controller of ``settings`` configured as ``stepstone run`` would (``configure``)."""
    setups = []
    for name in settings.controllers:
        entry = controller_entry(name)
        name, config = configure(
            name, settings.assignments(entry), settings.vx_mps, settings.oracle
        )
        world = campaign_world(entry, config, settings.oracle)
        faults = settings.fault_config(settings.seed)
        if faults is not None:  # checked here, once: e.g. a depth fault needs the camera
            try:
                replace(world, faults=faults)
            except ConfigError as exc:
                raise ConfigError(f"controller {name}: {exc}") from None
        setups.append(ControllerSetup(name, config, world))
    return CampaignSpec(settings, tuple(setups))
