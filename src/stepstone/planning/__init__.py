"""stepstone.planning: the gait phase schedule, a velocity-command reference with Raibert
footholds, and the footstep planner (footholds on the steppable map, looking ahead);
gait selection from the library comes later."""

from stepstone.planning.footsteps import FootstepPlan, FootstepPlanner, FootstepPlannerConfig
from stepstone.planning.gait_schedule import GaitPhase, TrotConfig, TrotSchedule
from stepstone.planning.nominal_reference import (
    NominalReference,
    ReferenceConfig,
    VelocityCommand,
    horizon_foot_positions,
)

__all__ = [
    "FootstepPlan",
    "FootstepPlanner",
    "FootstepPlannerConfig",
    "GaitPhase",
    "NominalReference",
    "ReferenceConfig",
    "TrotConfig",
    "TrotSchedule",
    "VelocityCommand",
    "horizon_foot_positions",
]
