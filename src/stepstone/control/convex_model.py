"""The linear model of the convex MPC baseline (Di Carlo et al., IROS 2018; motion_imitation).

State (12-d, gravity as an affine term): ``x = [Θ, p, ω, v]`` with Θ = (roll, pitch, yaw)
ZYX Euler angles of R_world_body [rad], p the CoM position [m, world], ω the angular
velocity [rad/s, *world* frame] and v the CoM velocity [m/s, world]. Input: the four
ground-reaction forces f_i [N, world] (force on foot i). With the small roll/pitch
approximation, the yaw-rotated world inertia ``I_w = R_z(ψ) I_body R_z(ψ)ᵀ`` and the
gyroscopic term ω × I ω dropped, the continuous model is linear::

    Θ̇ = R_z(ψ)ᵀ ω,   ṗ = v,   ω̇ = I_w⁻¹ Σ r_i × f_i,   v̇ = Σ f_i / m + g

with moment arms ``r_i = p_foot_i − p`` (world). It is discretised by an exact zero-order
hold: A_c² = 0, so ``exp(A_c Δt) = 1 + Δt A_c`` and ``B_d = (Δt 1 + ½ Δt² A_c) B_c`` — the
matrix exponential of the augmented system in closed form (motion_imitation uses the
same exponential; forward Euler would drop the ½ Δt² terms). The QP that uses it is
:mod:`stepstone.control.convex_mpc`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from stepstone.geometry import euler_zyx_from_matrix, rot_z, so3_batch
from stepstone.robot.single_body import RigidBodyParams, RigidBodyState

FloatArray = npt.NDArray[np.float64]

NX = 12  # [Θ, p, ω_world, v]
NU = 12  # four feet × (fx, fy, fz)
N_FEET = 4


def a1_rigid_body_params() -> RigidBodyParams:
    """The A1 as one rigid body (total mass, composite inertia about the whole-body CoM in
    the trunk frame at the nominal stance): :func:`stepstone.robot.single_body.a1_single_body`.

    About (0.143, 0.389, 0.421) kg·m² on the diagonal — the legs roughly double the trunk's
    own inertia in pitch/yaw (motion_imitation uses a hand-tuned (0.14, 0.35, 0.35)).
    """
    from stepstone.robot.single_body import a1_single_body

    return a1_single_body().params


def state_vector(state: RigidBodyState, yaw_near_rad: float | None = None) -> FloatArray:
    """x = [Θ, p_world, ω_world, v_world] (12,); yaw unwrapped to within π of yaw_near_rad."""
    theta = np.array(euler_zyx_from_matrix(state.R_world_body))
    if yaw_near_rad is not None:
        theta[2] += 2.0 * math.pi * round((yaw_near_rad - theta[2]) / (2.0 * math.pi))
    omega_world = state.R_world_body @ state.omega_body
    return np.concatenate([theta, state.p_world, omega_world, state.v_world])


def zoh_blocks(
    yaw: FloatArray, r_world: FloatArray, params: RigidBodyParams, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-step ZOH blocks for yaws (N,) and moment arms (N, 4, 3): A_Θω = Δt R_zᵀ (N,3,3),
    B_Θ = ½Δt² R_zᵀ I_w⁻¹ r̂ and B_ω = Δt I_w⁻¹ r̂ (N, 4, 3, 3)."""
    Rz = rot_z(yaw)
    RzT = np.swapaxes(Rz, -1, -2)
    Iw_inv = Rz @ params.inertia_inv_body @ RzT
    M = Iw_inv[:, None] @ so3_batch.hat(r_world)
    return dt * RzT, 0.5 * dt * dt * RzT[:, None] @ M, dt * M


def discrete_model(
    yaw_rad: float, r_feet_world: npt.ArrayLike, params: RigidBodyParams, dt_s: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A_d (12,12), B_d (12,12), d (12,)) with x⁺ = A_d x + B_d u + d for one step at yaw ψ
    and moment arms r_i = p_foot_i − p (4, 3) [m, world]; u stacks the 4 world forces."""
    r = np.asarray(r_feet_world, dtype=np.float64).reshape(1, N_FEET, 3)
    a_tw, b_t, b_w = zoh_blocks(np.array([float(yaw_rad)]), r, params, float(dt_s))
    dt, m = float(dt_s), params.mass_kg
    A = np.eye(NX)
    A[0:3, 6:9] = a_tw[0]
    A[3:6, 9:12] = dt * np.eye(3)
    B = np.zeros((NX, NU))
    for i in range(N_FEET):
        c = slice(3 * i, 3 * i + 3)
        B[0:3, c], B[6:9, c] = b_t[0, i], b_w[0, i]
        B[3:6, c], B[9:12, c] = 0.5 * dt * dt / m * np.eye(3), dt / m * np.eye(3)
    return A, B, gravity_term(params, dt)


def gravity_term(params: RigidBodyParams, dt: float) -> FloatArray:
    """d = (Δt 1 + ½Δt² A_c) [0, 0, 0, g]: the ZOH effect of gravity over one step (12,)."""
    g = params.gravity_world
    return np.concatenate([np.zeros(3), 0.5 * dt * dt * g, np.zeros(3), dt * g])


def state_weights(w: Sequence[float]) -> FloatArray:
    """GVMPC order (p, v, orientation, ω) → convex state order (Θ, p, ω, v)."""
    a = np.asarray(w, dtype=np.float64)
    return np.concatenate([a[6:9], a[0:3], a[9:12], a[3:6]])


def to_gvmpc_order(e: FloatArray) -> FloatArray:
    """Convex order (Θ, p, ω, v) → GVMPC error order (p, v, Θ, ω) on the last axis."""
    return np.concatenate([e[..., 3:6], e[..., 9:12], e[..., 0:3], e[..., 6:9]], axis=-1)
