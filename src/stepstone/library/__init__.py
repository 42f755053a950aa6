"""stepstone.library: symbolic full-order dynamics of the A1 and trotting-gait optimisation.

:func:`a1_dynamics` gives cached CasADi Functions of the floating-base manipulator equation
in MuJoCo's coordinates (qpos with a unit quaternion, qvel = (v_world, omega_body, joint
rates)), built from the simulator's own compiled model; :func:`a1_euler_dynamics` maps
them to the paper's (p, ZYX Euler angles, joints) coordinates.

The motion library's trajectory optimisation: the hybrid DS/QS trotting model
(:mod:`.hybrid`), the two-step-periodic gait NLP solved by IPOPT (:class:`TrotNlp`, step
lengths as in :mod:`.step_lengths`), and the gait parameters γ(l0, l1) the MPC tracks
(:class:`GaitParameters`, :func:`gait_from_trajectory`, :func:`mirror_gait`).

The library itself: :func:`build_library` (continuation over a :class:`LibraryGrid`,
resumable, local processes or Ray), the versioned file (:func:`write_library`,
:func:`read_library`) and :class:`GaitLibrary` (``load()``, ``query(l0, l1)``).
"""

from stepstone.library.build import BuildReport, GaitRecord, build_library
from stepstone.library.dynamics import FOOT_SITES, FullOrderDynamics, a1_dynamics, build_dynamics
from stepstone.library.euler import (
    EulerDynamics,
    a1_euler_dynamics,
    build_euler_dynamics,
    euler_rate_matrix,
    euler_zyx_to_quat,
)
from stepstone.library.gait import (
    GaitParameters,
    GaitReference,
    gait_from_trajectory,
    mirror_gait,
)
from stepstone.library.gait_library import (
    GaitLibrary,
    GaitQuery,
    PhaseNodes,
    default_library_path,
)
from stepstone.library.grid import LibraryGrid
from stepstone.library.hybrid import PHASES, HybridTrotModel, a1_hybrid_model, impact_map
from stepstone.library.model_tree import KinematicTree, TreeBody, tree_from_mujoco
from stepstone.library.replay import ReplayConfig, ReplayResult, ReplayTolerance, replay_gait
from stepstone.library.step_lengths import (
    complete_steps,
    cycle_displacement,
    mirror_step_lengths,
)
from stepstone.library.store import LibraryFileError, read_library, write_library
from stepstone.library.symmetry import symmetric_a1_euler_dynamics
from stepstone.library.trot_layout import PhaseTrajectory, TrotNlpConfig
from stepstone.library.trot_mirror import mirror_solution, shift_solution
from stepstone.library.trot_nlp import TrotNlp
from stepstone.library.trot_solver import GaitSolution

__all__ = [
    "FOOT_SITES",
    "PHASES",
    "BuildReport",
    "EulerDynamics",
    "FullOrderDynamics",
    "GaitLibrary",
    "GaitParameters",
    "GaitQuery",
    "GaitRecord",
    "GaitReference",
    "GaitSolution",
    "HybridTrotModel",
    "KinematicTree",
    "LibraryFileError",
    "LibraryGrid",
    "PhaseNodes",
    "PhaseTrajectory",
    "ReplayConfig",
    "ReplayResult",
    "ReplayTolerance",
    "TreeBody",
    "TrotNlp",
    "TrotNlpConfig",
    "a1_dynamics",
    "a1_euler_dynamics",
    "a1_hybrid_model",
    "build_dynamics",
    "build_euler_dynamics",
    "build_library",
    "complete_steps",
    "cycle_displacement",
    "default_library_path",
    "euler_rate_matrix",
    "euler_zyx_to_quat",
    "gait_from_trajectory",
    "impact_map",
    "mirror_gait",
    "mirror_solution",
    "mirror_step_lengths",
    "read_library",
    "replay_gait",
    "shift_solution",
    "symmetric_a1_euler_dynamics",
    "tree_from_mujoco",
    "write_library",
]
