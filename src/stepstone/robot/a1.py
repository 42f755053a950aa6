"""The Unitree A1's numbers, in one place.

Inertial and joint numbers are copied from Unitree's public A1 URDF (the
``a1_description`` xacro output, as shipped in the ``pybullet`` wheel at
``pybullet_data/a1/a1.urdf``).  The MJCF of :mod:`stepstone.robot.mjcf` and every
model-based controller read them from here, so there is one source of truth.

Leg order everywhere: FR, FL, RR, RL (index 0..3).  Joint order per leg: hip
abduction (about body x), hip pitch ("thigh", about y), knee ("calf", about y).
Units: SI (m, kg, kg m^2, rad, N m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEG_NAMES: tuple[str, str, str, str] = ("FR", "FL", "RR", "RL")
JOINT_SUFFIXES: tuple[str, str, str] = ("hip", "thigh", "calf")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEG_NAMES for j in JOINT_SUFFIXES)
N_LEGS = 4
N_JOINTS = 12

# Leg signs: +1 for left legs (y > 0), -1 for right legs; +1 for front, -1 for rear.
LEG_SIDE_SIGN = np.array([-1.0, 1.0, -1.0, 1.0])
LEG_FRONT_SIGN = np.array([1.0, 1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Inertial:
    """Mass, centre-of-mass offset (in the link frame) and inertia about the CoM."""

    mass_kg: float
    com_m: tuple[float, float, float]
    # (ixx, iyy, izz, ixy, ixz, iyz), the order of MJCF's ``fullinertia``.
    inertia: tuple[float, float, float, float, float, float]


# --- trunk -----------------------------------------------------------------
TRUNK = Inertial(
    4.713,
    (0.012731, 0.002186, 0.000515),
    (0.01683993, 0.056579028, 0.064713601, 8.3902e-05, 0.000597679, 2.5134e-05),
)
TRUNK_BOX_SIZE_M = (0.267, 0.194, 0.114)  # URDF collision box, full lengths
IMU_LINK = Inertial(0.001, (0.0, 0.0, 0.0), (1e-4, 1e-4, 1e-4, 0.0, 0.0, 0.0))
SHOULDER_LINK = Inertial(0.001, (0.0, 0.0, 0.0), (1e-4, 1e-4, 1e-4, 0.0, 0.0, 0.0))

# --- joint origins -----------------------------------------------------------
HIP_OFFSET_X_M = 0.183  # trunk origin -> hip joint, along x
HIP_OFFSET_Y_M = 0.047  # trunk origin -> hip joint, along y
THIGH_OFFSET_Y_M = 0.08505  # hip joint -> thigh joint, along y (the abduction link)
SHOULDER_OFFSET_Y_M = 0.081  # hip joint -> collision-only shoulder link
THIGH_LENGTH_M = 0.2  # thigh joint -> knee joint, along -z
CALF_LENGTH_M = 0.2  # knee joint -> foot centre, along -z
FOOT_RADIUS_M = 0.02  # URDF collision sphere

# Hip link of the FR leg; the other legs mirror it (see leg_inertials()).
_HIP_FR = Inertial(
    0.696,
    (-0.003311, -0.000635, 3.1e-05),
    (0.000469246, 0.00080749, 0.000552929, 9.409e-06, -3.42e-07, 4.66e-07),
)
# Thigh of the right legs (FR and RR share it; the URDF does not mirror it in x).
_THIGH_R = Inertial(
    1.013,
    (-0.003237, 0.022327, -0.027326),
    (0.005529065, 0.005139339, 0.001367788, -4.825e-06, 0.000343869, -2.2448e-05),
)
CALF = Inertial(
    0.166,
    (0.006435, 0.0, -0.107388),
    (0.002997972, 0.003014022, 3.2426e-05, 0.0, -0.000141163, 0.0),
)
FOOT = Inertial(0.06, (0.0, 0.0, 0.0), (9.6e-06, 9.6e-06, 9.6e-06, 0.0, 0.0, 0.0))


def _mirror(inertial: Inertial, flip_x: bool, flip_y: bool) -> Inertial:
    """Reflect an inertial through the x=0 and/or y=0 plane of its link frame."""
    sx = -1.0 if flip_x else 1.0
    sy = -1.0 if flip_y else 1.0
    cx, cy, cz = inertial.com_m
    ixx, iyy, izz, ixy, ixz, iyz = inertial.inertia
    return Inertial(
        inertial.mass_kg,
        (sx * cx, sy * cy, cz),
        (ixx, iyy, izz, sx * sy * ixy, sx * ixz, sy * iyz),
    )


def hip_inertial(leg: int) -> Inertial:
    """URDF hip link inertial of leg ``leg`` (mirrored in y for left, x for rear)."""
    return _mirror(_HIP_FR, flip_x=LEG_FRONT_SIGN[leg] < 0, flip_y=LEG_SIDE_SIGN[leg] > 0)


def thigh_inertial(leg: int) -> Inertial:
    """URDF thigh inertial of leg ``leg`` (mirrored in y for left legs only)."""
    return _mirror(_THIGH_R, flip_x=False, flip_y=LEG_SIDE_SIGN[leg] > 0)


# --- joint limits and motors ---------------------------------------------------
HIP_RANGE_RAD = (-0.802851455917, 0.802851455917)
THIGH_RANGE_RAD = (-1.0471975512, 4.18879020479)
CALF_RANGE_RAD = (-2.69653369433, -0.916297857297)
JOINT_RANGES_RAD = np.array([HIP_RANGE_RAD, THIGH_RANGE_RAD, CALF_RANGE_RAD] * N_LEGS)
MOTOR_TORQUE_LIMIT_NM = 33.5  # A1 motor peak torque (Unitree spec), all 12 joints
# Joint friction is left out (frictionloss = 0) so controllers see clean dynamics;
# damping and reflected rotor inertia are typical of the A1's geared motors.
JOINT_DAMPING_NMS = 0.1
JOINT_ARMATURE_KGM2 = 0.01

# --- nominal stance -------------------------------------------------------------
NOMINAL_JOINT_ANGLES_RAD = np.array([0.0, 0.9, -1.8] * N_LEGS)


def hip_position_body(leg: int) -> np.ndarray:
    """Hip (abduction) joint position of leg ``leg`` in the trunk frame, m."""
    return np.array(
        [LEG_FRONT_SIGN[leg] * HIP_OFFSET_X_M, LEG_SIDE_SIGN[leg] * HIP_OFFSET_Y_M, 0.0]
    )


def nominal_standing_height_m() -> float:
    """Trunk height above flat ground at the nominal joint angles (feet vertical under hips)."""
    thigh, calf = NOMINAL_JOINT_ANGLES_RAD[1], NOMINAL_JOINT_ANGLES_RAD[2]
    depth = THIGH_LENGTH_M * np.cos(thigh) + CALF_LENGTH_M * np.cos(thigh + calf)
    return float(depth + FOOT_RADIUS_M)


NOMINAL_STANDING_HEIGHT_M = nominal_standing_height_m()


def total_mass_kg() -> float:
    """Total mass of the URDF's links."""
    legs = sum(
        hip_inertial(i).mass_kg + SHOULDER_LINK.mass_kg + thigh_inertial(i).mass_kg
        for i in range(N_LEGS)
    )
    return TRUNK.mass_kg + IMU_LINK.mass_kg + legs + N_LEGS * (CALF.mass_kg + FOOT.mass_kg)
