"""The faults a trial may run under (:class:`FaultConfig`): frozen, validated, composable.

Every fault is off by default (``FaultConfig()`` is the nominal world, bit for bit).
``WorldConfig(faults=...)`` applies them (:mod:`stepstone.sim.fault_model`); the command
line names them through :func:`stepstone.sim.faults.parse_fault`.  How each acts:

* sensors, on top of the world's sensor model (``WorldConfig.sensor_noise``; a world
  without one gets the A1-class model, ``SensorNoiseConfig.a1()``, as soon as a noise
  scale or a contact delay is set): IMU and encoder noise magnitudes scaled (the
  model's ``SCALED_FIELDS``, split into the IMU's six and the encoders' two), a constant
  IMU bias added to every sample (body frame), each foot switch sample flipped with a
  probability, the switches' delay lengthened;
* depth camera (needs ``WorldConfig.camera``): the noise's sigma0 and subpixel error
  scaled, whole frames lost at capture, extra pixels invalid (on top of the camera's own
  dropouts), delivery later;
* physics: a lateral push on the trunk (``data.xfrc_applied``, at its centre of mass),
  the trunk's mass and inertia scaled in the MuJoCo model (the controller keeps its
  nominal model), the stones' friction coefficient replaced, each stone's top raised or
  lowered (the terrain is transformed before the world builds it, so the MJCF, scoring
  and every reader of ``World.terrain`` agree: :mod:`stepstone.sim.fault_terrain`), the
  stones made to sink under load (:mod:`stepstone.sim.soft_stones`).

Randomness (push time and direction, contact flips, lost frames, stone heights) comes
from ``seed`` only, through one generator per fault spawned from it: the same seed gives
the same faults, and turning one fault on does not change another's draws.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from stepstone.errors import ConfigError, check_fields, check_int, check_range, check_vector

Vector3 = tuple[float, float, float]

#: (lower, upper) bound of each scalar field.
_RANGES: dict[str, tuple[float, float]] = {
    "imu_noise_scale": (0.0, 100.0),
    "encoder_noise_scale": (0.0, 100.0),
    "contact_flip_fraction": (0.0, 1.0),
    "contact_delay_ms": (0.0, 100.0),
    "depth_noise_scale": (0.0, 12.0),
    "depth_frame_loss_fraction": (0.0, 1.0),
    "depth_invalid_fraction": (0.0, 1.0),
    "depth_latency_ms": (0.0, 1000.0),
    "push_impulse_ns": (0.0, 100.0),
    "push_duration_s": (0.001, 1.0),
    "trunk_mass_error": (-0.5, 1.0),
    "stone_height_offset_m": (0.0, 0.1),
    "stone_sink_m": (0.0, 0.05),
}
_BIAS_LIMIT = {"gyro_bias_rps": 1.0, "accel_bias_mps2": 10.0}
STONE_FRICTION_RANGE = (0.05, 2.0)
FAULT_TIME_LIMIT_S = 3600.0  # latest simulated time a fault may start at, s
#: Allowed (lower, upper) of every number a fault field holds (each axis of a bias).
FIELD_RANGES: dict[str, tuple[float, float]] = {
    **_RANGES,
    **{name: (-limit, limit) for name, limit in _BIAS_LIMIT.items()},
    "stone_friction": STONE_FRICTION_RANGE,
    "contact_dead_after_s": (0.0, FAULT_TIME_LIMIT_S),
}


@dataclass(frozen=True)
class FaultConfig:
    """Faults injected into one world (module docstring); every default is "off".

    imu_noise_scale: factor on the sensor model's IMU white noise, bias random walks and
        turn-on biases (1: as modelled). Allowed [0, 100].
    encoder_noise_scale: factor on the joint angle and velocity noise. Allowed [0, 100].
    gyro_bias_rps: constant gyroscope bias added to every sample, rad/s, body frame: one
        number (every axis) or three. Allowed [-1, 1] each.
    accel_bias_mps2: constant accelerometer bias, m/s^2, body frame, likewise.
        Allowed [-10, 10] each.
    contact_flip_fraction: probability that a foot switch sample (each foot, each
        ``World.step``) reads the opposite. Allowed [0, 1].
    contact_delay_ms: extra delay of the switch readings, ms, added to the sensor
        model's own (rounded to whole physics steps; the sum at most 100 ms).
    contact_dead_after_s: from this time on (s of simulated time after ``World.reset``)
        every foot switch reads no contact — a failed switch bus; None: never. Not a
        fault to cross under but one to stop safely under (the stone trots' controlled
        stop, ``StoneTrotConfig.max_no_contact_s``). Allowed [0, 3600].
    depth_noise_scale: factor on the depth noise's sigma0 and subpixel disparity error
        (so on its standard deviation at every depth). Allowed [0, 12].
    depth_frame_loss_fraction: probability that a due depth frame is lost (never
        captured nor delivered). Allowed [0, 1].
    depth_invalid_fraction: probability that a valid pixel is invalid (NaN), on top of
        the camera's own dropouts. Allowed [0, 1].
    depth_latency_ms: extra delay from capture to delivery, ms (the sum at most 1 s).
    push_impulse_ns: lateral push on the trunk, N s: a constant world-frame force
        ``+-push_impulse_ns / push_duration_s`` along y (the sign drawn, +y or -y) for
        ``push_duration_s``. 0: no push. Allowed [0, 100].
    push_duration_s: how long the push lasts, s (rounded to whole physics steps; the
        force is scaled so the impulse is exact). Allowed [0.001, 1].
    push_time_range_s: (earliest, latest) start of the push, s of simulated time after
        ``World.reset``, drawn uniformly. Allowed 0 <= earliest <= latest <= 3600.
    trunk_mass_error: the trunk body's mass and inertia are ``(1 + error)`` times
        nominal (a payload, or a wrong model). Allowed [-0.5, 1].
    stone_friction: sliding friction coefficient of every stone geom (the start and goal
        platforms and the pit floor keep the terrain's); None: the terrain's.
        Allowed [0.05, 2].
    stone_height_offset_m: each stone's top is moved by a uniform draw in
        [-offset, +offset], m; the start and goal platforms stay. Allowed [0, 0.1].
    stone_sink_m: each stone rests on a damped spring and sinks this far under the A1's
        whole weight (at most 3 times as far; :mod:`stepstone.sim.soft_stones`), m.
        0: rigid stones. Allowed [0, 0.05].
    seed: seeds every random fault. Allowed integers in [0, 2^63 - 1].
    """

    imu_noise_scale: float = 1.0
    encoder_noise_scale: float = 1.0
    gyro_bias_rps: float | Vector3 = (0.0, 0.0, 0.0)
    accel_bias_mps2: float | Vector3 = (0.0, 0.0, 0.0)
    contact_flip_fraction: float = 0.0
    contact_delay_ms: float = 0.0
    contact_dead_after_s: float | None = None
    depth_noise_scale: float = 1.0
    depth_frame_loss_fraction: float = 0.0
    depth_invalid_fraction: float = 0.0
    depth_latency_ms: float = 0.0
    push_impulse_ns: float = 0.0
    push_duration_s: float = 0.1
    push_time_range_s: tuple[float, float] = (1.0, 3.0)
    trunk_mass_error: float = 0.0
    stone_friction: float | None = None
    stone_height_offset_m: float = 0.0
    stone_sink_m: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_fields(self)
        for name, (low, high) in _RANGES.items():
            check_range(name, getattr(self, name), low, high)
        for name, limit in _BIAS_LIMIT.items():
            value = getattr(self, name)
            vec = (value,) * 3 if isinstance(value, float | int) else value
            object.__setattr__(self, name, check_vector(name, vec, 3, -limit, limit))
        lo, hi = check_vector(
            "push_time_range_s", self.push_time_range_s, 2, 0.0, FAULT_TIME_LIMIT_S
        )
        if lo > hi:
            raise ConfigError(
                f"push_time_range_s={self.push_time_range_s!r}: allowed (earliest, latest) "
                f"with 0 <= earliest <= latest <= {FAULT_TIME_LIMIT_S:g} s"
            )
        if self.stone_friction is not None:
            check_range("stone_friction", self.stone_friction, *STONE_FRICTION_RANGE)
        if self.contact_dead_after_s is not None:
            check_range("contact_dead_after_s", self.contact_dead_after_s, 0.0, FAULT_TIME_LIMIT_S)
        check_int("seed", self.seed, 0, 2**63 - 1)

    # --- which faults are on ---------------------------------------------------------
    def active(self) -> tuple[str, ...]:
        """Names of the fields that differ from the nominal (``FaultConfig()``), in field
        order.  The push's duration and time range count only with a push (they shape
        it); the seed is never a fault by itself."""
        nominal = _NOMINAL
        out = []
        for f in dataclasses.fields(self):
            if (f.name in _SHAPING and self.push_impulse_ns == 0.0) or f.name == "seed":
                continue
            if getattr(self, f.name) != getattr(nominal, f.name):
                out.append(f.name)
        return tuple(out)

    @property
    def is_nominal(self) -> bool:
        """No fault is on (the world is as without faults)."""
        return not self.active()

    @property
    def needs_camera(self) -> bool:
        """Some depth camera fault is on."""
        return any(name.startswith("depth_") for name in self.active())

    # --- composition -----------------------------------------------------------------
    def merged(self, other: FaultConfig) -> FaultConfig:
        """These faults and ``other``'s together: each field that ``other`` sets (differs
        from the nominal) replaces this one's; a field both set to different values is
        a ConfigError.  ``other``'s seed wins if it is not 0."""
        if not isinstance(other, FaultConfig):
            raise ConfigError(f"merged needs a FaultConfig, got {other!r}")
        changes: dict[str, object] = {}
        for f in dataclasses.fields(self):
            mine, theirs, nominal = (getattr(c, f.name) for c in (self, other, _NOMINAL))
            if theirs == nominal or theirs == mine:
                continue
            if mine != nominal:
                raise ConfigError(
                    f"faults conflict: {f.name}={mine!r} and {f.name}={theirs!r}; "
                    "set each fault once"
                )
            changes[f.name] = theirs
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


_NOMINAL = FaultConfig()
_SHAPING = frozenset({"push_duration_s", "push_time_range_s"})
