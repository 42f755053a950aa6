"""The run loop: a controller drives the world at its own rate until the trial ends."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from stepstone.errors import ConfigError, check_range
from stepstone.sim.log import TrialLog
from stepstone.sim.scoring import ScoringConfig, TrialMonitor
from stepstone.sim.types import FloatArray, Outcome, OutcomeKind, SensorReadings
from stepstone.sim.world import World


class Controller(Protocol):
    """What the run loop drives.  Torques are joint torques in N m, in JOINT_NAMES order."""

    def reset(self, readings: SensorReadings) -> None: ...

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray: ...


@dataclass(frozen=True)
class RunConfig:
    """How long and how fast to run.

    duration_s: time limit; reaching it without success or failure is a timeout.
    control_dt_s: controller period (a multiple of the physics step; default 2 ms = 500 Hz).
    record: keep a :class:`TrialLog` (costs a little speed).
    """

    duration_s: float = 5.0
    control_dt_s: float = 0.002
    record: bool = True
    scoring: ScoringConfig = field(default_factory=ScoringConfig)

    def __post_init__(self) -> None:
        check_range("duration_s", self.duration_s, 1e-3, 3600.0)
        check_range("control_dt_s", self.control_dt_s, 1e-4, 0.05)


@dataclass(frozen=True)
class TrialResult:
    outcome: Outcome
    log: TrialLog | None


StepHook = Callable[[World], None]


def run_trial(
    world: World,
    controller: Controller,
    config: RunConfig | None = None,
    on_step: StepHook | None = None,
) -> TrialResult:
    """Reset ``world`` and ``controller`` and run until the trial ends.

    ``on_step`` (e.g. a video recorder, a disturbance) is called after each control step.
    """
    config = config or RunConfig()
    n_sub = round(config.control_dt_s / world.config.physics_dt_s)
    if n_sub < 1 or abs(n_sub * world.config.physics_dt_s - config.control_dt_s) > 1e-9:
        raise ConfigError(
            f"control_dt_s={config.control_dt_s} must be a whole multiple of "
            f"physics_dt_s={world.config.physics_dt_s}"
        )
    readings = world.reset()
    controller.reset(readings)
    monitor = TrialMonitor(world, config.scoring)
    log = TrialLog() if config.record else None
    t0 = world.t_s
    n_steps = int(np.ceil(config.duration_s / config.control_dt_s - 1e-9))
    ended: tuple[OutcomeKind, str] | None = None
    for _ in range(n_steps):
        torques = controller.step(readings.t_s, readings)
        readings = world.step(torques, n_substeps=n_sub)
        truth = readings.oracle or world.ground_truth()
        if log is not None:
            log.append(readings, truth, torques)
        if on_step is not None:
            on_step(world)
        ended = monitor.check(truth)
        if ended is not None:
            break
    kind, reason = ended or (OutcomeKind.TIMEOUT, "time limit reached")
    return TrialResult(monitor.outcome(kind, reason, world.t_s - t0), log)
