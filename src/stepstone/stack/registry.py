"""Controllers by name, so the CLI and experiments can swap them.

Each entry makes a fresh controller from a :class:`VelocityCommand` (ignored by the
standing controller) and says whether it needs the ground-truth trunk state (the trot
controllers do, until the state estimator is wired into the loop).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from stepstone.control.standing import StandingController
from stepstone.errors import ConfigError
from stepstone.planning.nominal_reference import VelocityCommand
from stepstone.sim.loop import Controller


@dataclass(frozen=True)
class ControllerEntry:
    make: Callable[[VelocityCommand], Controller]
    needs_oracle: bool
    description: str


def _trot(mpc: str, reference: str = "nominal") -> Callable[[VelocityCommand], Controller]:
    def make(command: VelocityCommand) -> Controller:
        from stepstone.stack.trot import TrotController, TrotControllerConfig

        return TrotController(TrotControllerConfig(mpc=mpc, command=command, reference=reference))

    return make


CONTROLLERS: dict[str, ControllerEntry] = {
    "stand": ControllerEntry(
        lambda _command: StandingController(), False, "joint PD to the nominal stance"
    ),
    "gvmpc": ControllerEntry(
        _trot("gvmpc"), True, "trot: geometric variational MPC + Bézier swing legs"
    ),
    "convex": ControllerEntry(
        _trot("convex"), True, "trot: Jacobian-linearized convex MPC + Bézier swing legs"
    ),
    "gvmpc-library": ControllerEntry(
        _trot("gvmpc", "library"), True, "trot: GVMPC tracking the gait library's trot"
    ),
    "convex-library": ControllerEntry(
        _trot("convex", "library"), True, "trot: convex MPC tracking the gait library's trot"
    ),
}


def controller_entry(name: str) -> ControllerEntry:
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ConfigError(
            f"controller={name!r} is not known: choose one of {', '.join(sorted(CONTROLLERS))}"
        ) from None


def make_controller(name: str, command: VelocityCommand | None = None) -> Controller:
    """A fresh controller registered under ``name`` (see ``CONTROLLERS``)."""
    return controller_entry(name).make(command or VelocityCommand())
