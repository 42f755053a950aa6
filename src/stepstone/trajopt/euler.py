"""The paper's coordinates q = (p, Θ, q_joints) with ZYX Euler angles, mapped onto MuJoCo's.

``q_euler`` (18,) = (p_world [m]; Θ = (roll φ, pitch θ, yaw ψ) [rad] with
R_world_body = Rz(ψ) Ry(θ) Rx(φ); 12 joint angles [rad]), ``dq_euler`` its time
derivative.  The body angular velocity is ω_body = E(Θ) Θ̇ with

    E(Θ) = [[1, 0, −sin θ], [0, cos φ, sin φ cos θ], [0, −sin φ, cos φ cos θ]],

singular at θ = ±π/2.  Hence ν = T(Θ) q̇_e with T = blockdiag(1₃, E(Θ), 1₁₂), and the
manipulator equation of :mod:`stepstone.trajopt.dynamics` becomes, after substituting
ν̇ = T q̈_e + Ṫ q̇_e and projecting with Tᵀ (virtual work: τ_e = Tᵀ τ_ν),

    D_e = Tᵀ D T,   (C q̇ + G)_e = Tᵀ (C ν + G + D Ṫ q̇_e),   J_e = J T,
    J̇_e q̇_e = J̇ ν + J Ṫ q̇_e,   B_e = Tᵀ B = B,   damping force −Tᵀ (d ⊙ T q̇_e).

:func:`euler_zyx_to_quat` and :func:`euler_rate_matrix` are symbolic (SX) forms for the
NLP; their numeric counterparts (``quat_wxyz_from_euler_zyx``,
``omega_body_from_euler_zyx_rates``, ``matrix_from_euler_zyx``) are in :mod:`stepstone.geometry`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca

from stepstone.geometry import quat_wxyz_from_half_angles
from stepstone.trajopt.dynamics import FullOrderDynamics, a1_dynamics

SX = Any


def euler_zyx_to_quat(theta: SX) -> SX:
    """Unit quaternion (w, x, y, z) of R = Rz(ψ) Ry(θ) Rx(φ), theta = (φ, θ, ψ) in rad."""
    trig = [(ca.cos(theta[i] / 2), ca.sin(theta[i] / 2)) for i in range(3)]
    return ca.vertcat(*quat_wxyz_from_half_angles([c for c, _ in trig], [s for _, s in trig]))


def euler_rate_matrix(theta: SX) -> SX:
    """E(Θ) (3×3) with ω_body = E(Θ) Θ̇, theta = (φ, θ, ψ) in rad."""
    c_r, s_r = ca.cos(theta[0]), ca.sin(theta[0])
    c_p, s_p = ca.cos(theta[1]), ca.sin(theta[1])
    return ca.vertcat(
        ca.horzcat(1, 0, -s_p),
        ca.horzcat(0, c_r, s_r * c_p),
        ca.horzcat(0, -s_r, c_r * c_p),
    )


@dataclass(frozen=True)
class EulerDynamics:
    """CasADi Functions in the paper's coordinates (frames and units: module docstring).

    * ``qpos(q_euler) -> qpos`` (19×1, MuJoCo's) and ``qvel(q_euler, dq_euler) -> ν`` (18×1)
    * ``velocity_map(q_euler) -> T`` (18×18), ν = T q̇_e
    * ``mass_matrix(q_euler) -> D_e`` (18×18)
    * ``bias_forces(q_euler, dq_euler) -> (C q̇ + G)_e`` (18×1)
    * ``foot_positions(q_euler) -> p_foot_world`` (3×4, m)
    * ``foot_jacobians(q_euler) -> (J_FR, …, J_RL)`` (3×18 each; ṗ_foot = J_e q̇_e)
    * ``foot_jacobian_dot_times_v(q_euler, dq_euler) -> J̇_e q̇_e`` (3×4, m/s^2)
    """

    base: FullOrderDynamics
    qpos: Any
    qvel: Any
    velocity_map: Any
    mass_matrix: Any
    bias_forces: Any
    foot_positions: Any
    foot_jacobians: Any
    foot_jacobian_dot_times_v: Any


def build_euler_dynamics(dyn: FullOrderDynamics) -> EulerDynamics:
    """Wrap MuJoCo-coordinate dynamics ``dyn`` into Euler-angle coordinates."""
    n_j = dyn.tree.nv - 6
    qe = ca.SX.sym("q_euler", 6 + n_j)
    dqe = ca.SX.sym("dq_euler", 6 + n_j)
    theta, dtheta = qe[3:6], dqe[3:6]
    qpos = ca.vertcat(qe[0:3], euler_zyx_to_quat(theta), qe[6:])
    E = euler_rate_matrix(theta)
    T = ca.diagcat(ca.SX.eye(3), E, ca.SX.eye(n_j))
    nu = ca.vertcat(dqe[0:3], ca.mtimes(E, dtheta), dqe[6:])
    # Ṫ q̇_e: only the rotational block, d/dt(E(Θ)) Θ̇ with Θ̇ held fixed.
    tdot_dq = ca.vertcat(ca.SX.zeros(3), ca.jtimes(ca.mtimes(E, dtheta), theta, dtheta))
    tdot_dq = ca.vertcat(tdot_dq, ca.SX.zeros(n_j))
    D = dyn.mass_matrix(qpos)
    bias = ca.mtimes(T.T, dyn.bias_forces(qpos, nu) + ca.mtimes(D, tdot_dq))
    jacs = dyn.foot_jacobians(qpos)
    jdot = dyn.foot_jacobian_dot_times_v(qpos, nu)
    jdot_e = ca.horzcat(*[jdot[:, i] + ca.mtimes(J, tdot_dq) for i, J in enumerate(jacs)])
    names = dyn.foot_jacobians.name_out()
    args, a2 = ["q_euler"], ["q_euler", "dq_euler"]
    return EulerDynamics(
        base=dyn,
        qpos=ca.Function("qpos_from_euler", [qe], [qpos], args, ["qpos"]),
        qvel=ca.Function("qvel_from_euler", [qe, dqe], [nu], a2, ["qvel"]),
        velocity_map=ca.Function("velocity_map", [qe], [T], args, ["T"]),
        mass_matrix=ca.Function("mass_matrix_euler", [qe], [ca.mtimes([T.T, D, T])], args, ["D"]),
        bias_forces=ca.Function("bias_forces_euler", [qe, dqe], [bias], a2, ["bias"]),
        foot_positions=ca.Function(
            "foot_positions_euler", [qe], [dyn.foot_positions(qpos)], args, ["p_foot_world"]
        ),
        foot_jacobians=ca.Function(
            "foot_jacobians_euler", [qe], [ca.mtimes(J, T) for J in jacs], args, names
        ),
        foot_jacobian_dot_times_v=ca.Function(
            "foot_jacobian_dot_times_v_euler", [qe, dqe], [jdot_e], a2, ["Jdot_v"]
        ),
    )


@lru_cache(maxsize=1)
def a1_euler_dynamics() -> EulerDynamics:
    """The A1's dynamics in Euler-angle coordinates, built once per process and cached."""
    return build_euler_dynamics(a1_dynamics())
