"""stepstone.control: controllers and their parts.

The single-rigid-body model (``rigid_body``, ``so3``, ``linearization``), the stance MPCs
behind one interface (``mpc_types``: GVMPC in ``gvmpc``, the convex baseline in
``convex_mpc``), the stance and swing leg maps (``stance``, ``swing``), and whole
controllers (``standing``, ``trot``) registered by name in ``registry``.
"""

from stepstone.control.mpc_types import MpcConfig, MpcProblem, MpcSolution, StanceMpc
from stepstone.control.rigid_body import RigidBodyParams, RigidBodyState
from stepstone.control.standing import StandingConfig, StandingController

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
