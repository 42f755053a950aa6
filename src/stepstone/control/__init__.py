"""stepstone.control: controllers and their parts.

The single-rigid-body model (``rigid_body``, ``linearization``; its SO(3) maps are in
:mod:`stepstone.geometry`), the stance MPCs behind one interface (``mpc_types``: GVMPC in
``gvmpc`` with its per-pattern QPs in ``gvmpc_qp`` and per-cycle values in ``gvmpc_values``,
the convex baseline in ``convex_mpc`` with its linear model in ``convex_model``), the
stance and swing leg maps (``stance``, ``swing``) and the standing controller
(``standing``).  The controllers that assemble these parts with planning,
estimation and perception (the trot) live one layer up, in :mod:`stepstone.stack`.
"""

from stepstone.control.mpc_types import MpcConfig, MpcProblem, MpcSolution, StanceMpc
from stepstone.control.standing import StandingConfig, StandingController
from stepstone.robot.single_body import RigidBodyParams, RigidBodyState

__all__ = [
    "MpcConfig",
    "MpcProblem",
    "MpcSolution",
    "RigidBodyParams",
    "RigidBodyState",
    "StanceMpc",
    "StandingConfig",
    "StandingController",
]
