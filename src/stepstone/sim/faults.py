"""Faults by name, for the command line: :func:`parse_fault` and :data:`FAULT_MATRIX`.

``parse_fault("imu_noise=3")`` or ``parse_fault(["push=10", "friction=0.6"])`` (or one
string ``"push=10,friction=0.6"``) gives a :class:`FaultConfig` with those faults on;
:data:`FAULTS` lists every name with its field, unit and allowed range, and
:data:`FAULT_MATRIX` is the standard matrix: each fault alone at a moderate and a severe
level.  The configuration itself, what each fault does and how the world applies it:
:mod:`stepstone.sim.fault_config`, :mod:`stepstone.sim.fault_model`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass

from stepstone.errors import ConfigError
from stepstone.sim.fault_config import FIELD_RANGES, FaultConfig

__all__ = [
    "FAULTS",
    "FAULT_MATRIX",
    "FaultCase",
    "FaultConfig",
    "NamedFault",
    "fault_help",
    "matrix_case",
    "parse_fault",
]


@dataclass(frozen=True)
class NamedFault:
    """One fault the command line can name: ``name=value`` sets ``field`` to the value,
    in ``unit`` (for a bias: one number for all three axes), allowed [low, high]."""

    name: str
    field: str
    unit: str
    description: str

    @property
    def low(self) -> float:
        return FIELD_RANGES[self.field][0]

    @property
    def high(self) -> float:
        return FIELD_RANGES[self.field][1]


_TABLE = (  # name, FaultConfig field, unit, description
    ("imu_noise", "imu_noise_scale", "x", "IMU noise and bias drift times k"),
    ("encoder_noise", "encoder_noise_scale", "x", "joint encoder noise times k"),
    ("gyro_bias", "gyro_bias_rps", "rad/s", "constant gyro bias on every axis"),
    ("accel_bias", "accel_bias_mps2", "m/s^2", "constant accelerometer bias on every axis"),
    ("contact_flip", "contact_flip_fraction", "fraction", "foot switch samples flipped"),
    ("contact_delay", "contact_delay_ms", "ms", "foot switches late by n ms"),
    ("contact_dead", "contact_dead_after_s", "s", "every foot switch dead from this time"),
    ("depth_noise", "depth_noise_scale", "x", "depth noise std times k"),
    ("depth_dropout", "depth_frame_loss_fraction", "fraction", "depth frames lost"),
    ("depth_invalid", "depth_invalid_fraction", "fraction", "extra depth pixels invalid"),
    ("depth_latency", "depth_latency_ms", "ms", "depth frames delivered n ms later"),
    ("push", "push_impulse_ns", "N s", "lateral push (+y or -y) at a random time"),
    ("push_duration", "push_duration_s", "s", "how long the push lasts (default 0.1)"),
    ("mass", "trunk_mass_error", "fraction", "trunk mass and inertia error"),
    ("friction", "stone_friction", "coefficient", "friction of the stones"),
    ("stone_height", "stone_height_offset_m", "m", "each stone raised or lowered by up to"),
    ("stone_sink", "stone_sink_m", "m", "stones sink this far under the robot's weight"),
)
#: Every fault the command line can name, by name.
FAULTS: dict[str, NamedFault] = {row[0]: NamedFault(*row) for row in _TABLE}


def fault_help() -> str:
    """One line per fault name: ``name=VALUE  unit [low, high]  description``."""
    return "\n".join(
        f"{f.name}=VALUE  {f.unit} [{f.low:g}, {f.high:g}]  {f.description}"
        for f in FAULTS.values()
    )


def _valid_names() -> str:
    return ", ".join(f"{f.name} ({f.unit})" for f in FAULTS.values())


def _one(spec: str) -> tuple[NamedFault, float]:
    name, sep, text = spec.partition("=")
    name, text = name.strip(), text.strip()
    if not sep or not name or not text:
        raise ConfigError(f"fault {spec!r}: expected NAME=VALUE; valid names: {_valid_names()}")
    fault = FAULTS.get(name)
    if fault is None:
        raise ConfigError(f"fault {spec!r}: unknown name {name!r}; valid names: {_valid_names()}")
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (fault.low <= value <= fault.high):  # also false for NaN
        raise ConfigError(
            f"fault {spec!r}: {name} ({fault.description}) must be a number in "
            f"[{fault.low:g}, {fault.high:g}] {fault.unit}"
        )
    return fault, value


def parse_fault(
    specs: str | Iterable[str], base: FaultConfig | None = None, seed: int | None = None
) -> FaultConfig:
    """The faults named in ``specs`` (``"NAME=VALUE"`` each; a string may hold several,
    comma-separated), merged into ``base`` (default: none).  ``seed``, if given, seeds
    them.  A ConfigError names the bad entry and lists the valid names and units; a name
    set twice is one too."""
    items = [specs] if isinstance(specs, str) else list(specs)
    if not all(isinstance(s, str) for s in items):
        raise ConfigError(f"faults must be strings NAME=VALUE, got {specs!r}")
    parts = [p for s in items for p in s.split(",") if p.strip()]
    changes: dict[str, float] = {}
    for spec in parts:
        fault, value = _one(spec)
        if fault.field in changes:
            raise ConfigError(f"fault {fault.name} is given twice: set each fault once")
        changes[fault.field] = value
    try:
        config = FaultConfig(**changes)  # type: ignore[arg-type]
    except ConfigError as exc:  # e.g. a combination out of range
        raise ConfigError(f"faults {', '.join(parts)}: {exc}") from None
    if seed is not None:
        config = dataclasses.replace(config, seed=seed)
    return config if base is None else base.merged(config)


@dataclass(frozen=True)
class FaultCase:
    """One cell of the fault matrix: ``spec`` (``"NAME=VALUE"``) at ``severity``
    ("moderate" or "severe"), with a one-line description."""

    spec: str
    severity: str
    description: str

    @property
    def name(self) -> str:
        """The fault's name (``spec`` before the ``=``)."""
        return self.spec.partition("=")[0]

    def config(self, seed: int = 0) -> FaultConfig:
        """This cell's faults, seeded with ``seed``."""
        return parse_fault(self.spec, seed=seed)


_M, _S = "moderate", "severe"
#: The standard fault matrix: each fault alone, moderate then severe.
FAULT_MATRIX: tuple[FaultCase, ...] = (
    FaultCase("imu_noise=3", _M, "IMU white noise, bias walk and turn-on bias x3"),
    FaultCase("imu_noise=10", _S, "IMU white noise, bias walk and turn-on bias x10"),
    FaultCase("gyro_bias=0.01", _M, "constant gyro bias 0.01 rad/s on every axis"),
    FaultCase("gyro_bias=0.03", _S, "constant gyro bias 0.03 rad/s on every axis"),
    FaultCase("accel_bias=0.2", _M, "constant accelerometer bias 0.2 m/s^2 on every axis"),
    FaultCase("accel_bias=0.5", _S, "constant accelerometer bias 0.5 m/s^2 on every axis"),
    FaultCase("encoder_noise=3", _M, "joint angle and velocity noise x3"),
    FaultCase("encoder_noise=10", _S, "joint angle and velocity noise x10"),
    FaultCase("contact_flip=0.02", _M, "2 % of foot switch samples read the opposite"),
    FaultCase("contact_flip=0.05", _S, "5 % of foot switch samples read the opposite"),
    FaultCase("contact_delay=10", _M, "foot switches 10 ms late"),
    FaultCase("contact_delay=30", _S, "foot switches 30 ms late"),
    FaultCase("depth_noise=2", _M, "depth noise std x2 at every range"),
    FaultCase("depth_noise=4", _S, "depth noise std x4 at every range"),
    FaultCase("depth_dropout=0.2", _M, "20 % of depth frames lost"),
    FaultCase("depth_dropout=0.5", _S, "half the depth frames lost"),
    FaultCase("depth_invalid=0.05", _M, "5 % more depth pixels invalid"),
    FaultCase("depth_invalid=0.2", _S, "20 % more depth pixels invalid"),
    FaultCase("depth_latency=50", _M, "depth frames 50 ms later"),
    FaultCase("depth_latency=100", _S, "depth frames 100 ms later"),
    FaultCase("push=5", _M, "5 N s lateral push over 0.1 s, at 1-3 s"),
    FaultCase("push=10", _S, "10 N s lateral push over 0.1 s, at 1-3 s"),
    FaultCase("mass=0.1", _M, "trunk 10 % heavier (payload) than the controller's model"),
    FaultCase("mass=0.2", _S, "trunk 20 % heavier than the controller's model"),
    FaultCase("mass=-0.2", _S, "trunk 20 % lighter than the controller's model"),
    FaultCase("friction=0.6", _M, "stone friction 0.6 (nominal 0.8)"),
    FaultCase("friction=0.4", _S, "stone friction 0.4"),
    FaultCase("stone_height=0.01", _M, "each stone up to 1 cm higher or lower"),
    FaultCase("stone_height=0.02", _S, "each stone up to 2 cm higher or lower"),
    FaultCase("stone_sink=0.005", _M, "stones on springs: 5 mm down under the robot's weight"),
    FaultCase("stone_sink=0.01", _S, "stones on springs: 1 cm down under the robot's weight"),
)


def matrix_case(spec: str) -> FaultCase:
    """The matrix cell of ``spec`` (e.g. ``"push=5"``); ConfigError if none."""
    for case in FAULT_MATRIX:
        if case.spec == spec:
            return case
    known = ", ".join(c.spec for c in FAULT_MATRIX)
    raise ConfigError(f"{spec!r} is not a fault matrix cell: choose one of {known}")
