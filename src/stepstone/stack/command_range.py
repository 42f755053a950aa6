"""The velocity commands each controller is measured to handle (``stepstone run`` refuses
the rest, naming the range)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from stepstone.errors import ConfigError, check_fields, check_real, check_vector
from stepstone.planning.nominal_reference import VelocityCommand


@dataclass(frozen=True)
class CommandRange:
    """The velocity commands a controller is measured to handle.

    vx_mps, vy_mps, yaw_rate_radps: (low, high) of each component alone, in the units of
    :class:`VelocityCommand` (m/s in the heading frame; rad/s).  Combined: while turning
    (|yaw rate| > ``TURNING_RADPS``) also |vx| <= ``turning_vx_mps`` and |vx · yaw rate|
    <= ``max_turn_mps2`` (the turn's centripetal acceleration, m/s²); while stepping
    sideways (|vy| > ``LATERAL_MPS``) also |vx| <= ``lateral_vx_mps`` and |yaw rate| <=
    ``lateral_yaw_radps``.  ``measured`` says how the range was found.
    """

    TURNING_RADPS: ClassVar[float] = 0.2
    LATERAL_MPS: ClassVar[float] = 0.05

    vx_mps: tuple[float, float]
    vy_mps: tuple[float, float]
    yaw_rate_radps: tuple[float, float]
    turning_vx_mps: float
    max_turn_mps2: float
    lateral_vx_mps: float
    lateral_yaw_radps: float
    measured: str = ""

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("vx_mps", "vy_mps", "yaw_rate_radps"):
            lo, hi = check_vector(name, getattr(self, name), 2)
            if lo > hi:
                raise ConfigError(f"{name}={getattr(self, name)!r}: allowed low <= high")
        for name in ("turning_vx_mps", "max_turn_mps2", "lateral_vx_mps", "lateral_yaw_radps"):
            check_real(name, getattr(self, name), 0.0, 100.0)

    def check(self, command: VelocityCommand, controller: str) -> VelocityCommand:
        """``command`` if it is within range, else a ConfigError naming the field
        (``command.vx_mps``), the value and what is allowed."""
        how = f"; {self.measured}" if self.measured else ""
        for name, unit in (("vx_mps", "m/s"), ("vy_mps", "m/s"), ("yaw_rate_radps", "rad/s")):
            lo, hi = getattr(self, name)
            value = getattr(command, name)
            if not lo <= value <= hi:
                raise ConfigError(
                    f"command.{name}={value!r} is outside what {controller!r} supports: "
                    f"allowed [{lo:g}, {hi:g}] {unit}{how}"
                )
        vx, vy, yaw = command.vx_mps, command.vy_mps, command.yaw_rate_radps
        both = f"command.vx_mps={vx!r} with command.yaw_rate_radps={yaw!r}"
        if abs(yaw) > self.TURNING_RADPS and (
            abs(vx) > self.turning_vx_mps or abs(vx * yaw) > self.max_turn_mps2
        ):
            raise ConfigError(
                f"{both} turns too fast for {controller!r}: while turning (|yaw rate| > "
                f"{self.TURNING_RADPS:g} rad/s) allowed |vx| <= {self.turning_vx_mps:g} m/s "
                f"and |vx · yaw rate| <= {self.max_turn_mps2:g} m/s²{how}"
            )
        if abs(vy) > self.LATERAL_MPS and (
            abs(vx) > self.lateral_vx_mps or abs(yaw) > self.lateral_yaw_radps
        ):
            raise ConfigError(
                f"command.vy_mps={vy!r} with {both} is more than {controller!r} supports: "
                f"while stepping sideways (|vy| > {self.LATERAL_MPS:g} m/s) allowed |vx| <= "
                f"{self.lateral_vx_mps:g} m/s and |yaw rate| <= {self.lateral_yaw_radps:g} "
                f"rad/s{how}"
            )
        return command


_MEASURED = "measured: 6 s flat trots from standing, ground-truth state (issue 14)"
#: What the nominal-reference trots (GVMPC and the convex MPC alike) handle, measured on
#: flat ground from standing with the true state, 6 s per command (issue 14).  Held, for
#: both MPCs: vx -1.0 and +1.0 m/s (+1.2 held straight, but fell with a 0.1 rad/s turn
#: or 0.6 m/s sideways; ±1.3 fell within 0.7 s, 2.0 within 0.5 s); vy ±0.6 m/s (0.8 fell);
#: yaw rate ±2 rad/s in place; 1.0 m/s with ±0.2 rad/s; 0.7 m/s with ±1.4 rad/s; 0.5 m/s
#: with 2 rad/s; 0.4 m/s forward or back with 0.6 m/s sideways the other way, and with
#: 0.5 rad/s.  Fell: 1.0 m/s with 1 rad/s (convex), -1.0 with 0.5 rad/s (GVMPC), -0.8 m/s
#: with 0.6 m/s sideways, sideways with 1-2 rad/s while moving.
NOMINAL_TROT_RANGE = CommandRange(
    vx_mps=(-1.0, 1.0),
    vy_mps=(-0.6, 0.6),
    yaw_rate_radps=(-2.0, 2.0),
    turning_vx_mps=0.7,
    max_turn_mps2=1.0,
    lateral_vx_mps=0.4,
    lateral_yaw_radps=0.5,
    measured=_MEASURED,
)
#: The stone trots: forward only (the planner's nominal steps come from the commanded
#: speed); measured on stones at 0.25 m/s (the paper's), not beyond.
STONE_TROT_RANGE = CommandRange(
    vx_mps=(0.05, 0.5),
    vy_mps=(0.0, 0.0),
    yaw_rate_radps=(0.0, 0.0),
    turning_vx_mps=0.0,
    max_turn_mps2=0.0,
    lateral_vx_mps=0.0,
    lateral_yaw_radps=0.0,
    measured="stepping stones at 0.25 m/s; straight ahead only",
)
#: The library-reference trots: straight gaits only (vy 0), the shipped library's speeds
#: (-0.529 to 0.515 m/s; -0.52 and 0.51 held), turning as measured for them (0.51 m/s
#: with 1 rad/s, 0.5 with -2 rad/s, -0.52 with 1.9 rad/s held).
LIBRARY_TROT_RANGE = CommandRange(
    vx_mps=(-0.52, 0.51),
    vy_mps=(0.0, 0.0),
    yaw_rate_radps=(-2.0, 2.0),
    turning_vx_mps=0.52,
    max_turn_mps2=1.0,
    lateral_vx_mps=0.0,
    lateral_yaw_radps=0.0,
    measured=_MEASURED + "; the library's straight trots end at -0.529 and 0.515 m/s",
)
