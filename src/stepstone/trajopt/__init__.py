"""stepstone.trajopt: offline trajectory optimisation that builds the gait library.

:func:`a1_dynamics` gives cached CasADi Functions of the floating-base manipulator equation
in MuJoCo's coordinates (qpos with a unit quaternion, qvel = (v_world, omega_body, joint
rates)), built from the simulator's own compiled model; :func:`a1_euler_dynamics` maps
them to the paper's (p, ZYX Euler angles, joints) coordinates.

The hybrid DS/QS trotting model (:mod:`.hybrid`), the two-step-periodic gait NLP solved by
IPOPT (:class:`TrotNlp`, its variables' layout in :mod:`.layout`, bounds, initial guess
and solver beside it), the fit of the gait parameters γ(l0, l1) to a solution
(:func:`gait_from_trajectory`), and the NLP's exact symmetries (:func:`mirror_solution`,
:func:`shift_solution`).

The library build: :func:`build_library` (continuation over a
:class:`stepstone.library.LibraryGrid`, resumable, local processes or Ray), the file
writer (:func:`write_library`; the reader is :func:`stepstone.library.read_library`) and
the MuJoCo replay of a gait (:func:`replay_gait`).

Everything here imports CasADi; the controller at run time needs only
:mod:`stepstone.library`.
"""

from stepstone.trajopt.build import BuildReport, GaitRecord, build_library
from stepstone.trajopt.dynamics import FOOT_SITES, FullOrderDynamics, a1_dynamics, build_dynamics
from stepstone.trajopt.euler import (
    EulerDynamics,
    a1_euler_dynamics,
    build_euler_dynamics,
    euler_rate_matrix,
    euler_zyx_to_quat,
)
from stepstone.trajopt.gait_fit import gait_from_trajectory
from stepstone.trajopt.hybrid import HybridTrotModel, a1_hybrid_model, impact_map
from stepstone.trajopt.layout import PhaseTrajectory, TrotNlpConfig
from stepstone.trajopt.nlp import TrotNlp
from stepstone.trajopt.replay import ReplayConfig, ReplayResult, ReplayTolerance, replay_gait
from stepstone.trajopt.solution_symmetry import mirror_solution, shift_solution
from stepstone.trajopt.solver import GaitSolution
from stepstone.trajopt.symmetric_model import symmetric_a1_euler_dynamics
from stepstone.trajopt.writer import write_library

__all__ = [
    "FOOT_SITES",
    "BuildReport",
    "EulerDynamics",
    "FullOrderDynamics",
    "GaitRecord",
    "GaitSolution",
    "HybridTrotModel",
    "PhaseTrajectory",
    "ReplayConfig",
    "ReplayResult",
    "ReplayTolerance",
    "TrotNlp",
    "TrotNlpConfig",
    "a1_dynamics",
    "a1_euler_dynamics",
    "a1_hybrid_model",
    "build_dynamics",
    "build_euler_dynamics",
    "build_library",
    "euler_rate_matrix",
    "euler_zyx_to_quat",
    "gait_from_trajectory",
    "impact_map",
    "mirror_solution",
    "replay_gait",
    "shift_solution",
    "symmetric_a1_euler_dynamics",
    "write_library",
]
