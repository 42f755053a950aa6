"""The run loop: a controller drives the world at its own rate until the trial ends.

:func:`run_trial` resets the world, then steps it with the controller's torques
(:func:`stepstone.sim.stepping.drive`: the timing, and the depth camera's schedule)
while :class:`~stepstone.sim.scoring.TrialMonitor` scores it on ground truth and a
:class:`~stepstone.sim.log.TrialLog` records it.  The controller sees only
:class:`~stepstone.sim.types.SensorReadings`: IMU, encoders, contact switches, and — when
the world has a camera (``WorldConfig(camera=DepthCameraConfig(...))``) — each new depth
image in ``readings.depth`` at the step it arrives (None at the others).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from stepstone.errors import SimulationDivergedError, check_fields, check_range
from stepstone.sim.log import TrialLog
from stepstone.sim.scoring import ScoringConfig, TrialMonitor
from stepstone.sim.stepping import Controller, check_camera_rate, control_substeps, drive
from stepstone.sim.types import FloatArray, GroundTruth, Outcome, OutcomeKind, SensorReadings
from stepstone.sim.world import World

__all__ = ["Controller", "RunConfig", "StepHook", "StopRequest", "TrialResult", "run_trial"]


@dataclass(frozen=True)
class RunConfig:
    """How long and how fast to run.

    duration_s: time limit; reaching it without success or failure is a timeout.
    control_dt_s: controller period (a multiple of the physics step; default 2 ms = 500 Hz;
        at most the period of the world's camera, which is polled once per step).
    record: keep a :class:`TrialLog` (costs a little speed).
    """

    duration_s: float = 5.0
    control_dt_s: float = 0.002
    record: bool = True
    scoring: ScoringConfig = field(default_factory=ScoringConfig)

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("duration_s", self.duration_s, 1e-3, 3600.0)
        check_range("control_dt_s", self.control_dt_s, 1e-4, 0.05)


@dataclass(frozen=True)
class TrialResult:
    outcome: Outcome
    log: TrialLog | None


StepHook = Callable[[World], None]
#: Asked after each control step: a reason to stop the trial now (e.g. "SIGTERM"), or None.
StopRequest = Callable[[], str | None]


def run_trial(
    world: World,
    controller: Controller,
    config: RunConfig | None = None,
    on_step: StepHook | None = None,
    should_stop: StopRequest | None = None,
) -> TrialResult:
    """Reset ``world`` and ``controller`` and run until the trial ends.

    ``on_step`` (e.g. a video recorder, a disturbance) is called after each control step.
    The world's camera, if any, delivers its images in the readings (module docstring).
    ``should_stop`` is asked after each step (once it is logged and scored): a reason ends
    the trial as ``interrupted``.  A controller whose ``stop_reason`` attribute becomes a
    non-empty string (it stopped on purpose and stands) ends it as ``stopped``.  A
    diverged simulation (MuJoCo's state blew up and was reset,
    :class:`~stepstone.errors.SimulationDivergedError`) ends it as ``sim_diverged`` at the
    time it was detected, with the distance of the last good step.
    """
    config = config or RunConfig()
    n_sub = control_substeps(config.control_dt_s, world.config.physics_dt_s)
    check_camera_rate(world, config.control_dt_s)
    readings = world.reset()
    monitor = TrialMonitor(world, config.scoring)
    log = TrialLog() if config.record else None
    t0 = world.t_s
    n_steps = int(np.ceil(config.duration_s / config.control_dt_s - 1e-9))
    ended: tuple[OutcomeKind, str] | None = None
    last: GroundTruth | None = None

    def after_step(readings: SensorReadings, torques: FloatArray) -> bool:
        nonlocal ended, last
        truth = last = readings.oracle or world.ground_truth()
        if log is not None:
            log.append(readings, truth, torques)
        if on_step is not None:
            on_step(world)
        ended = monitor.check(truth)
        if ended is None:  # a controller that made a controlled stop says why
            stopped = getattr(controller, "stop_reason", None)
            if stopped:
                ended = (OutcomeKind.STOPPED, str(stopped))
        if ended is None and should_stop is not None:
            reason = should_stop()
            if reason is not None:
                ended = (OutcomeKind.INTERRUPTED, reason)
        return ended is not None

    try:
        drive(world, controller, readings, n_steps, n_sub, after_step)
    except SimulationDivergedError as exc:
        distance = 0.0 if last is None else monitor.distance_m(last)
        outcome = monitor.outcome(OutcomeKind.SIM_DIVERGED, str(exc), exc.t_s - t0, distance)
        return TrialResult(outcome, log)
    kind, reason = ended or (OutcomeKind.TIMEOUT, "time limit reached")
    return TrialResult(monitor.outcome(kind, reason, world.t_s - t0), log)
