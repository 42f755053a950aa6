"""stepstone.library: symbolic full-order dynamics of the A1 (first part of the motion library).

:func:`a1_dynamics` gives cached CasADi Functions of the floating-base manipulator equation
in MuJoCo's coordinates (qpos with a unit quaternion, qvel = (v_world, omega_body, joint
rates)), built from the simulator's own compiled model; :func:`a1_euler_dynamics` maps
them to the paper's (p, ZYX Euler angles, joints) coordinates.
"""

from stepstone.library.dynamics import FOOT_SITES, FullOrderDynamics, a1_dynamics, build_dynamics
from stepstone.library.euler import (
    EulerDynamics,
    a1_euler_dynamics,
    build_euler_dynamics,
    euler_rate_matrix,
    euler_zyx_to_quat,
)
from stepstone.library.model_tree import KinematicTree, TreeBody, tree_from_mujoco

__all__ = [
    "FOOT_SITES",
    "EulerDynamics",
    "FullOrderDynamics",
    "KinematicTree",
    "TreeBody",
    "a1_dynamics",
    "a1_euler_dynamics",
    "build_dynamics",
    "build_euler_dynamics",
    "euler_rate_matrix",
    "euler_zyx_to_quat",
    "tree_from_mujoco",
]
