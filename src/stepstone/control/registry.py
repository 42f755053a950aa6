"""Controllers by name, so the CLI and experiments can swap them."""

from __future__ import annotations

from collections.abc import Callable

from stepstone.control.standing import StandingController
from stepstone.errors import ConfigError
from stepstone.sim.loop import Controller

CONTROLLERS: dict[str, Callable[[], Controller]] = {
    "stand": StandingController,
}


def make_controller(name: str) -> Controller:
    """A fresh controller registered under ``name`` (see ``CONTROLLERS``)."""
    try:
        factory = CONTROLLERS[name]
    except KeyError:
        raise ConfigError(
            f"controller={name!r} is not known: choose one of {', '.join(sorted(CONTROLLERS))}"
        ) from None
    return factory()
