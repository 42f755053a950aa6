"""stepstone.stack: whole robot controllers assembled from their parts, and their registry.

A stack controller joins a state source (the robot's estimator or, when a run asks for
it, ground truth), perception, the footstep planner and gait selection, the stance MPC
and the swing legs into one :class:`stepstone.sim.loop.Controller`.  ``registry`` names
each controller with its default configuration and factory (``stepstone run
--controller NAME``).
"""

from stepstone.stack.registry import ControllerEntry, controller_entry, make_controller
from stepstone.stack.trot import TrotController, TrotControllerConfig

__all__ = [
    "ControllerEntry",
    "TrotController",
    "TrotControllerConfig",
    "controller_entry",
    "make_controller",
]
