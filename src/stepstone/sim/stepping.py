"""Stepping a controller and the world together: the core every run loop shares.

:func:`drive` is the loop: it polls the depth camera and resets the controller with the
first readings, then per control step the controller turns the readings into joint
torques, the world holds them for ``n_substeps`` physics steps, the depth camera is polled
again (:func:`with_depth`) and the caller's ``after_step`` sees the new readings (and may
end the run).  Two callers: :func:`stepstone.sim.loop.run_trial` (trials: scored, logged,
timed) and :func:`stepstone.trajopt.replay.replay_gait` (an optimised gait replayed open
loop from its own initial state, measured instead of scored).

Timing.  Control step k starts at ``t0 + k control_dt_s`` in simulated time (``t0`` the
time of the first readings) and sees the readings taken at its start; ``control_dt_s``
is a whole multiple of the physics step (:func:`control_substeps`).

Depth camera.  When the world has one (``WorldConfig.camera``), it captures on its own
schedule in simulated time — at ``t0`` and then every ``1 / rate_hz`` — at the first
control step at or after each due time, and its images are delivered ``latency_s``
after capture, again at the first control step at or after that: each image reaches the
controller in the readings of one control step, as ``SensorReadings.depth`` (None at all
other steps; the first readings, at ``t0``, go to both ``reset`` and the first ``step``),
stamped with its capture time.  The camera may not run faster than the controller
(:func:`check_camera_rate`).  Its noise generator restarts from its seed at
``World.reset``: the same seed gives the same images.  Without the oracle an image carries
no ground truth (``DepthImage.without_ground_truth``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Protocol

from stepstone.errors import ConfigError
from stepstone.sim.types import FloatArray, SensorReadings
from stepstone.sim.world import World

_EPS = 1e-9


class Controller(Protocol):
    """What the run loop drives.  Torques are joint torques in N m, in JOINT_NAMES order."""

    def reset(self, readings: SensorReadings) -> None: ...

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray: ...


#: Called after each control step with the new readings and the torques just applied;
#: returns True to end the run.
AfterStep = Callable[[SensorReadings, FloatArray], bool]


def control_substeps(control_dt_s: float, physics_dt_s: float) -> int:
    """Physics steps per control step (ConfigError unless a whole multiple)."""
    n_sub = round(control_dt_s / physics_dt_s)
    if n_sub < 1 or abs(n_sub * physics_dt_s - control_dt_s) > _EPS:
        raise ConfigError(
            f"control_dt_s={control_dt_s} must be a whole multiple of physics_dt_s={physics_dt_s}"
        )
    return n_sub


def check_camera_rate(world: World, control_dt_s: float) -> None:
    """ConfigError if ``world``'s camera would capture more often than once per control
    step (the loop polls it once per step, so frames would be skipped)."""
    cam = world.config.camera
    if cam is not None and cam.rate_hz * control_dt_s > 1.0 + _EPS:
        raise ConfigError(
            f"camera rate_hz={cam.rate_hz} exceeds the control rate {1.0 / control_dt_s:g} Hz "
            "(the run loop polls the camera once per control step): allowed "
            "rate_hz <= 1 / control_dt_s"
        )


def with_depth(world: World, readings: SensorReadings) -> SensorReadings:
    """``readings`` with the depth image the camera delivers now (``depth``), if any.

    Polls ``world.camera`` (a capture when one is due); call once per control step, right
    after the step that produced ``readings``.  No camera or no image: ``readings`` itself.
    """
    camera = world.camera
    if camera is None:
        return readings
    image = camera.poll()
    if image is None:
        return readings
    if not world.config.oracle:
        image = image.without_ground_truth()
    return dataclasses.replace(readings, depth=image)


def drive(
    world: World,
    controller: Controller,
    readings: SensorReadings,
    n_steps: int,
    n_substeps: int,
    after_step: AfterStep,
) -> SensorReadings:
    """Reset ``controller`` with ``readings`` (the world's state now) and run up to
    ``n_steps`` control steps of ``n_substeps`` physics steps each, or until
    ``after_step`` returns True (module docstring).  Returns the last readings."""
    readings = with_depth(world, readings)
    controller.reset(readings)
    for _ in range(n_steps):
        torques = controller.step(readings.t_s, readings)
        readings = with_depth(world, world.step(torques, n_substeps=n_substeps))
        if after_step(readings, torques):
            break
    return readings
