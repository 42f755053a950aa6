"""stepstone.stack: whole robot controllers assembled from their parts, and their registry.

A stack controller joins a state source (the robot's estimator or, when a run asks for
it, ground truth), perception, the footstep planner and gait selection, the stance MPC
and the swing legs into one :class:`stepstone.sim.loop.Controller`.  ``registry`` names
each controller with its default configuration (a frozen dataclass), a description and a
factory (``stepstone run --controller NAME [--set FIELD=VALUE]``).

Modules: ``trot`` (the trot controller), ``trot_config`` (its configuration, the stance-MPC
factory, contact patterns), ``swing_legs`` (the trot's swing-leg bookkeeping),
``registry``.
"""

from stepstone.stack.registry import (
    CONTROLLERS,
    ControllerEntry,
    controller_entry,
    controller_names,
    make_controller,
)
from stepstone.stack.trot import TrotController
from stepstone.stack.trot_config import TrotControllerConfig

__all__ = [
    "CONTROLLERS",
    "ControllerEntry",
    "TrotController",
    "TrotControllerConfig",
    "controller_entry",
    "controller_names",
    "make_controller",
]
