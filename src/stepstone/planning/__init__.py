"""stepstone.planning: the gait phase schedule and (for now) a velocity-command reference
with Raibert footholds; footstep and gait selection from the library come later."""

from stepstone.planning.gait_schedule import GaitPhase, TrotConfig, TrotSchedule
from stepstone.planning.nominal_reference import (
    NominalReference,
    ReferenceConfig,
    VelocityCommand,
    horizon_foot_positions,
)

__all__ = [
    "GaitPhase",
    "NominalReference",
    "ReferenceConfig",
    "TrotConfig",
    "TrotSchedule",
    "VelocityCommand",
    "horizon_foot_positions",
]
