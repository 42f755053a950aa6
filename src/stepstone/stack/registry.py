"""Controllers by name, each with its default configuration, so the CLI and experiments
can swap them and override their settings.

An entry is a name, a default configuration (a frozen dataclass), a one-line description
and a factory ``config -> Controller``; ``needs_oracle`` says whether the controller reads
the ground-truth trunk state (the trot controllers do, until the state estimator is wired
into the loop).  ``entry.configure(overrides)`` applies field overrides by dotted path
(:func:`stepstone.overrides.apply_overrides`), ``entry.make(config)`` builds the
controller.  The trot entries' defaults command 0.25 m/s forward (``command.vx_mps``), the
speed ``stepstone run`` has always trotted at.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Generic, TypeVar

from stepstone.control.standing import StandingConfig, StandingController
from stepstone.errors import ConfigError, check_fields, check_real, check_vector
from stepstone.overrides import apply_overrides, to_toml
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import Controller
from stepstone.stack.trot_config import TrotControllerConfig

C = TypeVar("C")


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


#: The velocity command of the trot entries' default configurations.
DEFAULT_TROT_COMMAND = VelocityCommand(vx_mps=0.25)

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
#: The library-reference trots: straight gaits only (vy 0), the shipped library's speeds
#: (-0.529 to 0.515 m/s; -0.52 and 0.51 held), turning as measured for them (0.51 m/s
#: with 1 rad/s, 0.5 with -2 rad/s, -0.52 with 1.9 rad/s held).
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


@dataclass(frozen=True)
class ControllerEntry(Generic[C]):
    """A registered controller: ``factory(default_config)`` is the default controller."""

    name: str
    default_config: C
    description: str
    factory: Callable[[C], Controller]
    needs_oracle: bool = False
    command_range: CommandRange | None = None  # None: the controller takes no command
    #: The factory also takes the course (``factory(config, terrain)``): the stone trots,
    #: for the map oracle; their configuration says what the world must provide
    #: (``needs_oracle``, ``camera``).
    takes_course: bool = False

    @property
    def config_type(self) -> type[C]:
        return type(self.default_config)

    def configure(self, overrides: Mapping[str, object] | None = None) -> C:
        """The default configuration with ``overrides`` (dotted path -> value) applied."""
        return apply_overrides(self.default_config, overrides or {})

    def check_config(self, config: object) -> C:
        """``config`` if it is this entry's configuration type, else a ConfigError."""
        if not isinstance(config, self.config_type):
            raise ConfigError(
                f"controller {self.name!r} takes a {self.config_type.__name__}, "
                f"not a {type(config).__name__}"
            )
        return config

    def command_path(self, config: object) -> str:
        """The dotted path of ``config``'s velocity command ("" if it has none)."""
        if isinstance(getattr(config, "command", None), VelocityCommand):
            return "command"
        if isinstance(getattr(getattr(config, "trot", None), "command", None), VelocityCommand):
            return "trot.command"
        return ""

    def world_needs(self, config: object) -> tuple[bool, Any]:
        """(ground truth in the readings, the depth camera to mount or None) for a run of
        this controller with ``config``."""
        oracle = bool(getattr(config, "needs_oracle", self.needs_oracle))
        camera = None
        if getattr(config, "map_source", None) == "camera":
            camera = getattr(config, "camera", None)
        return oracle, camera

    def check_command(self, config: object) -> None:
        """ConfigError if ``config``'s velocity command is outside :attr:`command_range`."""
        path = self.command_path(config)
        command: Any = config
        for part in path.split(".") if path else ["command"]:
            command = getattr(command, part, None)
        if self.command_range is not None and isinstance(command, VelocityCommand):
            self.command_range.check(command, self.name)

    def make(self, config: C | None = None, terrain: Any = None) -> Controller:
        """A fresh controller with ``config`` (None: the default configuration); the
        ``terrain`` goes to the factories that take the course."""
        cfg = self.default_config if config is None else self.check_config(config)
        if self.takes_course:
            return self.factory(cfg, terrain)  # type: ignore[call-arg]
        return self.factory(cfg)


def _make_trot(config: TrotControllerConfig) -> Controller:
    from stepstone.stack.trot import TrotController  # the MPCs load only when needed

    return TrotController(config)


def _trot(name: str, mpc: str, reference: str, description: str) -> ControllerEntry[Any]:
    config = TrotControllerConfig(mpc=mpc, reference=reference, command=DEFAULT_TROT_COMMAND)
    limits = LIBRARY_TROT_RANGE if reference == "library" else NOMINAL_TROT_RANGE
    return ControllerEntry(
        name, config, description, _make_trot, needs_oracle=True, command_range=limits
    )


def _make_stones(config: Any, terrain: Any = None) -> Controller:
    from stepstone.stack.stones import StoneTrotController

    return StoneTrotController(config, terrain)


def _stones(name: str, mpc: str, description: str) -> ControllerEntry[Any]:
    from stepstone.stack.stones_config import StoneTrotConfig

    base = StoneTrotConfig()
    config = replace(base, trot=replace(base.trot, mpc=mpc))
    return ControllerEntry(
        name,
        config,
        description,
        _make_stones,
        command_range=STONE_TROT_RANGE,
        takes_course=True,
    )


CONTROLLERS: dict[str, ControllerEntry[Any]] = {
    e.name: e
    for e in (
        ControllerEntry(
            "stand", StandingConfig(), "joint PD to the nominal stance", StandingController
        ),
        _trot("gvmpc", "gvmpc", "nominal", "trot: geometric variational MPC + Bézier swing legs"),
        _trot(
            "convex",
            "convex",
            "nominal",
            "trot: Jacobian-linearized convex MPC + Bézier swing legs",
        ),
        _trot("gvmpc-library", "gvmpc", "library", "trot: GVMPC tracking the gait library's trot"),
        _trot(
            "convex-library",
            "convex",
            "library",
            "trot: convex MPC tracking the gait library's trot",
        ),
        _stones(
            "gvmpc-stones",
            "gvmpc",
            "stones: estimator + camera map + footstep planner + library gaits + GVMPC",
        ),
        _stones(
            "jacobian-library",
            "convex",
            "stones: the same stack with the Jacobian-linearised convex MPC",
        ),
    )
}


def controller_names() -> tuple[str, ...]:
    """The registered names, in registration order."""
    return tuple(CONTROLLERS)


def controller_entry(name: str) -> ControllerEntry[Any]:
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ConfigError(
            f"controller={name!r} is not known: choose one of {', '.join(CONTROLLERS)}"
        ) from None


def controllers_table() -> str:
    """One line per controller: name, description, configuration type, oracle need; and
    the command range of those that take a velocity command."""
    width = max(len(name) for name in CONTROLLERS)
    lines = []
    for e in CONTROLLERS.values():
        lines.append(
            f"{e.name:<{width}}  {e.description}  ({e.config_type.__name__}"
            + ("; ground-truth state)" if e.needs_oracle else ")")
        )
        r = e.command_range
        if r is not None:
            lines.append(
                f"{'':<{width}}  commands: vx {list(r.vx_mps)} m/s, vy {list(r.vy_mps)} m/s, "
                f"yaw rate {list(r.yaw_rate_radps)} rad/s (turning: |vx| <= "
                f"{r.turning_vx_mps:g}, |vx · yaw rate| <= {r.max_turn_mps2:g} m/s²)"
            )
    lines.append("(stepstone run --controller NAME --show-config prints a controller's fields)")
    return "\n".join(lines)


def config_text(name: str, config: object) -> str:
    """Controller ``name``'s ``config`` as TOML that ``stepstone run --config`` reads back:
    a header, ``controller = "NAME"``, then every field by dotted path with its type."""
    entry = controller_entry(name)
    entry.check_config(config)
    return (
        f"# {name}: {entry.description}\n"
        f"# {type(config).__name__}: change a field with --set KEY=VALUE, or save this as a\n"
        "# .toml file, edit it and pass it to --config\n"
        f'controller = "{name}"\n' + to_toml(config)
    )


def make_controller(
    name: str,
    command: VelocityCommand | None = None,
    overrides: Mapping[str, object] | None = None,
) -> Controller:
    """A fresh controller registered under ``name``: its default configuration with
    ``command`` (for the controllers that take one; ignored by ``stand``) and then the
    field ``overrides`` applied."""
    entry = controller_entry(name)
    config = entry.default_config
    if command is not None and hasattr(config, "command"):
        config = replace(config, command=command)
    return entry.make(apply_overrides(config, overrides or {}))
