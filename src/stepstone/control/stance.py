"""Stance-leg torques from MPC contact forces: the quasi-static map τ_st = −J_cᵀ λ*.

Sign convention (shared with :mod:`stepstone.control.mpc_types`): ``forces_world[i]`` = λ_i
is the ground-reaction force the ground exerts ON foot i, in the world frame (z > 0
pushes the robot up).  The foot Jacobian J_i (3×3, from
:class:`stepstone.robot.kinematics.LegKinematics`) maps leg i's joint rates to the foot
velocity in the *trunk* frame, so in the trunk frame the force is Rᵀλ_i
(R = R_world_body) and the leg must push on the ground with −Rᵀλ_i:

    τ_i = −J_iᵀ Rᵀ λ_i                  (leg i's hip, thigh, calf torques, N m)

Legs not in contact get zero.  The map is static and massless: it leaves out the legs'
own weight (~1.9 kg each) and inertia, which the MPC's single rigid body lumps into the
trunk; the trot adds the leg-gravity feed-forward on top
(:meth:`stepstone.robot.kinematics.LegKinematics.gravity_torques`; without it each foot
pushes λ plus its leg's weight and the trunk rides high).  Torques are clipped to the
A1's ±``MOTOR_TORQUE_LIMIT_NM`` (:func:`clip_torques` also reports which saturated).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.robot import a1

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def clip_torques(
    tau: npt.ArrayLike, limit_nm: float = a1.MOTOR_TORQUE_LIMIT_NM
) -> tuple[FloatArray, BoolArray]:
    """Clip joint torques to ±limit_nm; returns (clipped torques, mask of saturated joints)."""
    t = np.asarray(tau, dtype=np.float64)
    if not math.isfinite(t.sum()):  # finite iff every entry is (for torques)
        raise ConfigError(f"torques must be finite, got {t!r}")
    clipped = np.clip(t, -limit_nm, limit_nm)
    return clipped, np.abs(t) > limit_nm


def stance_torques(
    J_body: npt.ArrayLike,
    R_world_body: npt.ArrayLike,
    forces_world: npt.ArrayLike,
    contact: npt.ArrayLike,
    clip: bool = True,
) -> FloatArray:
    """(12,) joint torques (JOINT_NAMES order) realising the ground forces on the feet.

    J_body: (4, 3, 3) trunk-frame foot Jacobians; R_world_body: (3, 3); forces_world:
    (4, 3) ground-reaction forces on the feet in the world, N; contact: (4,) bool (legs
    not in contact get zero torque whatever their force).  ``clip`` limits the result to
    ±MOTOR_TORQUE_LIMIT_NM (use :func:`clip_torques` to learn whether it saturated).
    """
    J = np.asarray(J_body, dtype=np.float64)
    R = np.asarray(R_world_body, dtype=np.float64)
    f = np.asarray(forces_world, dtype=np.float64)
    c = np.asarray(contact, dtype=bool)
    for name, arr, shape in (
        ("J_body", J, (4, 3, 3)),
        ("R_world_body", R, (3, 3)),
        ("forces_world", f, (4, 3)),
    ):
        if arr.shape != shape or not math.isfinite(arr.sum()):
            raise ConfigError(f"{name} must be finite with shape {shape}, got {arr.shape}")
    if c.shape != (4,):
        raise ConfigError(f"contact must have shape (4,), got {c.shape}")
    tau = stance_torques_unchecked(J, R, f)
    tau[~c] = 0.0
    out = tau.reshape(a1.N_JOINTS)
    if clip:
        out = clip_torques(out)[0]
    return np.asarray(out, dtype=np.float64)


def stance_torques_unchecked(
    J_body: FloatArray, R_world_body: FloatArray, forces_world: FloatArray
) -> FloatArray:
    """(4, 3) torques −J_iᵀ Rᵀ λ_i for every leg, whatever its contact, unchecked: the core
    of :func:`stance_torques` for callers whose (4, 3, 3), (3, 3), (4, 3) inputs are valid."""
    f_body = forces_world @ R_world_body  # row i = Rᵀ λ_i
    return np.asarray(-(np.swapaxes(J_body, 1, 2) @ f_body[:, :, None])[:, :, 0])
