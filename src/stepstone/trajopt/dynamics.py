"""Full-order floating-base dynamics of the A1 as CasADi (SX) functions.

    D(q) ν̇ + C(q, ν) ν + G(q) = B τ + Σ_c J_c(q)^T λ_c  (− damping ⊙ ν, MuJoCo's passive force)

Coordinates are MuJoCo's, so every quantity matches ``mj_fullM``, ``qfrc_bias``,
``mj_jacSite`` directly:

* ``qpos`` (19,) = (p_world [m], quat_world_body (w, x, y, z), 12 joint angles [rad]),
  joints in :data:`stepstone.robot.a1.JOINT_NAMES` order.  **The quaternion is assumed
  unit**: rotations use the quadratic formula without normalising.
* ``qvel`` ν (18,) = (v_world [m/s], the world-frame velocity of the trunk-frame origin;
  omega_body [rad/s], the trunk's angular velocity in trunk axes; 12 joint rates [rad/s]).
  Generalised forces dual to ν are (force in world axes [N], moment about the trunk
  origin in trunk axes [N m], joint torques [N m]).

``D`` includes MuJoCo's joint armature (``dof_armature``, 0.01 kg m^2 on each joint's
diagonal), as ``mj_fullM`` does.  Joint damping is *not* in the bias vector (MuJoCo puts
it in ``qfrc_passive``); it is exposed as :attr:`FullOrderDynamics.damping` (``qfrc_passive
= −damping ⊙ ν``).  Gravity is the model's ``opt.gravity``.  ``B`` = :attr:`actuation`
(18×12) maps motor torques to generalised forces.

Algorithms (Featherstone): the composite-rigid-body algorithm for D and the recursive
Newton–Euler algorithm for C ν + G (and inverse dynamics), both on the tree parsed from
the compiled MuJoCo model by :func:`stepstone.robot.model_tree.tree_from_mujoco`.
Feet are the sites ``{leg}_foot`` (foot-sphere centres), legs in FR, FL, RR, RL order.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import mujoco
import numpy as np

from stepstone.errors import ConfigError
from stepstone.robot import a1, mjcf
from stepstone.robot.model_tree import FloatArray, KinematicTree, tree_from_mujoco
from stepstone.trajopt import spatial as sp

SX = Any
FOOT_SITES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in a1.LEG_NAMES)


@dataclass(frozen=True)
class FullOrderDynamics:
    """CasADi Functions of the full-order dynamics (see the module docstring for frames).

    * ``mass_matrix(qpos) -> D`` (18×18, kg / kg m / kg m^2, armature included)
    * ``bias_forces(qpos, qvel) -> C ν + G`` (18×1)
    * ``inverse_dynamics(qpos, qvel, qacc) -> D ν̇ + C ν + G`` (18×1)
    * ``foot_positions(qpos) -> p_foot_world`` (3×4, m; column = leg)
    * ``foot_jacobians(qpos) -> (J_FR, J_FL, J_RR, J_RL)`` (each 3×18; ṗ_foot = J ν)
    * ``foot_jacobian_dot_times_v(qpos, qvel) -> J̇ ν`` (3×4, m/s^2; column = leg)
    * ``qpos_dot(qpos, qvel) -> d qpos/dt`` (19×1; quaternion rate ½ quat ⊗ (0, ω_body))
    """

    tree: KinematicTree
    mass_matrix: Any
    bias_forces: Any
    inverse_dynamics: Any
    foot_positions: Any
    foot_jacobians: Any
    foot_jacobian_dot_times_v: Any
    qpos_dot: Any

    @property
    def actuation(self) -> FloatArray:
        """B (18×12): generalised force of unit motor torques (N m)."""
        return self.tree.actuation

    @property
    def damping(self) -> FloatArray:
        """MuJoCo ``dof_damping`` (18,): qfrc_passive = −damping ⊙ ν."""
        return self.tree.damping

    @property
    def armature(self) -> FloatArray:
        """MuJoCo ``dof_armature`` (18,), already on the diagonal of D."""
        return self.tree.armature


class _Kinematics:
    """Symbolic poses of every tree body: in its parent's frame and in the base frame."""

    def __init__(self, tree: KinematicTree, qpos: SX) -> None:
        self.tree = tree
        self.R_world_base = sp.quat_to_rotation(qpos[3:7])
        self.R_parent: list[SX] = [ca.SX.eye(3)]
        self.p_parent: list[SX] = [ca.SX.zeros(3)]
        self.R_base: list[SX] = [ca.SX.eye(3)]
        self.p_base: list[SX] = [ca.SX.zeros(3)]
        for k, body in enumerate(tree.bodies[1:], start=1):
            rot = sp.axis_rotation(body.axis_body, qpos[6 + k] - body.qpos0_rad)
            if not np.array_equal(body.R_parent_body, np.eye(3)):
                rot = ca.mtimes(ca.DM(body.R_parent_body), rot)
            self.R_parent.append(rot)
            self.p_parent.append(ca.DM(body.p_parent_body_m))
            R_p, p_p = self.R_base[body.parent], self.p_base[body.parent]
            self.R_base.append(ca.mtimes(R_p, rot))
            self.p_base.append(p_p + ca.mtimes(R_p, ca.DM(body.p_parent_body_m)))

    def ancestors(self, k: int) -> list[int]:
        """Tree indices from ``k`` up to (excluding) the base."""
        out = []
        while k > 0:
            out.append(k)
            k = self.tree.bodies[k].parent
        return out


def _motion_axis(tree: KinematicTree, k: int) -> SX:
    return ca.DM(np.concatenate([tree.bodies[k].axis_body, np.zeros(3)]))


def _inertias(tree: KinematicTree) -> list[sp.Inertia]:
    return [
        sp.Inertia(b.mass_kg, ca.DM(b.first_moment_kgm), ca.DM(b.inertia_origin_kgm2))
        for b in tree.bodies
    ]


def _rnea(kin: _Kinematics, qvel: SX, qacc: SX, with_gravity: bool) -> SX:
    """D qacc + C qvel (+ G): recursive Newton–Euler in body coordinates."""
    tree, R_wb = kin.tree, kin.R_world_base
    omega_b, v_b = qvel[3:6], ca.mtimes(R_wb.T, qvel[0:3])
    V = [ca.vertcat(omega_b, v_b)]
    lin_acc = ca.mtimes(R_wb.T, qacc[0:3]) - ca.cross(omega_b, v_b)
    if with_gravity:
        lin_acc = lin_acc - ca.mtimes(R_wb.T, ca.DM(tree.gravity_world))
    A = [ca.vertcat(qacc[3:6], lin_acc)]
    inertias = _inertias(tree)
    f = [
        sp.inertia_times(inertias[0], A[0])
        + sp.cross_force(V[0], sp.inertia_times(inertias[0], V[0]))
    ]
    for k, body in enumerate(tree.bodies[1:], start=1):
        s = _motion_axis(tree, k)
        R, r = kin.R_parent[k], kin.p_parent[k]
        vj = s * qvel[5 + k]
        V.append(sp.twist_to_child(R, r, V[body.parent]) + vj)
        A.append(
            sp.twist_to_child(R, r, A[body.parent]) + s * qacc[5 + k] + sp.cross_motion(V[k], vj)
        )
        momentum = sp.inertia_times(inertias[k], V[k])
        f.append(sp.inertia_times(inertias[k], A[k]) + sp.cross_force(V[k], momentum))
    tau = [ca.SX(0)] * tree.nv
    for k in range(len(tree.bodies) - 1, 0, -1):
        tau[5 + k] = ca.dot(ca.DM(tree.bodies[k].axis_body), f[k][0:3])
        parent = tree.bodies[k].parent
        f[parent] = f[parent] + sp.wrench_to_parent(kin.R_parent[k], kin.p_parent[k], f[k])
    base = ca.vertcat(ca.mtimes(R_wb, f[0][3:6]), f[0][0:3])
    return ca.vertcat(base, *tau[6:]) + ca.DM(tree.armature) * qacc


def _crba(kin: _Kinematics) -> SX:
    """Mass matrix by the composite-rigid-body algorithm, in MuJoCo's velocity coordinates."""
    tree, R_wb = kin.tree, kin.R_world_base
    comp = _inertias(tree)
    n = len(tree.bodies)
    for k in range(n - 1, 0, -1):
        parent = tree.bodies[k].parent
        moved = sp.inertia_to_parent(kin.R_parent[k], kin.p_parent[k], comp[k])
        comp[parent] = sp.add_inertia(comp[parent], moved)
    D = ca.SX.zeros(tree.nv, tree.nv)
    for k in range(1, n):
        F = sp.inertia_times(comp[k], _motion_axis(tree, k))
        D[5 + k, 5 + k] = ca.dot(ca.DM(tree.bodies[k].axis_body), F[0:3])
        j = k
        while tree.bodies[j].parent > 0:
            F = sp.wrench_to_parent(kin.R_parent[j], kin.p_parent[j], F)
            j = tree.bodies[j].parent
            D[5 + j, 5 + k] = ca.dot(ca.DM(tree.bodies[j].axis_body), F[0:3])
            D[5 + k, 5 + j] = D[5 + j, 5 + k]
        F = sp.wrench_to_parent(kin.R_parent[j], kin.p_parent[j], F)
        col = ca.vertcat(ca.mtimes(R_wb, F[3:6]), F[0:3])
        for i in range(6):
            D[i, 5 + k] = col[i]
            D[5 + k, i] = col[i]
    base = comp[0]
    # ½ν^T D ν of the base: ½(m|v|² + ω^T I_o ω) + ω^T S(h) R^T v  (V = (ω, R^T v)).
    d_omega_v = ca.mtimes(sp.skew(base.h), R_wb.T)
    D[0:3, 0:3] = base.mass * ca.DM.eye(3)  # R m R^T = m 1 for a unit quaternion
    D[3:6, 3:6] = base.inertia
    D[3:6, 0:3] = d_omega_v
    D[0:3, 3:6] = d_omega_v.T
    for i in range(tree.nv):
        D[i, i] = D[i, i] + float(tree.armature[i])
    return D


def _site_expressions(kin: _Kinematics, qpos: SX, site: str) -> tuple[SX, SX]:
    """World position (3×1) and Jacobian w.r.t. ν (3×nv) of a site."""
    tree = kin.tree
    if site not in tree.sites:
        raise ConfigError(f"model has no site {site!r} in the robot; have {sorted(tree.sites)}")
    k, r_k = tree.sites[site]
    r_b = kin.p_base[k] + ca.mtimes(kin.R_base[k], ca.DM(r_k))  # base frame
    R_wb = kin.R_world_base
    J_b = ca.SX.zeros(3, tree.nv)
    J_b[:, 3:6] = -sp.skew(r_b)
    for j in kin.ancestors(k):
        axis = ca.mtimes(kin.R_base[j], ca.DM(tree.bodies[j].axis_body))
        J_b[:, 5 + j] = ca.cross(axis, r_b - kin.p_base[j])
    J = ca.horzcat(ca.SX.eye(3), ca.mtimes(R_wb, J_b[:, 3:]))
    return qpos[0:3] + ca.mtimes(R_wb, r_b), J


def build_dynamics(
    model: mujoco.MjModel, feet: tuple[str, ...] = FOOT_SITES, base_body: str = "trunk"
) -> FullOrderDynamics:
    """Build the CasADi Functions for a compiled MuJoCo model (see :class:`FullOrderDynamics`)."""
    tree = tree_from_mujoco(model, base_body)
    qpos = ca.SX.sym("qpos", tree.nq)
    qvel = ca.SX.sym("qvel", tree.nv)
    qacc = ca.SX.sym("qacc", tree.nv)
    kin = _Kinematics(tree, qpos)
    zero = ca.SX.zeros(tree.nv)
    qdot = ca.vertcat(qvel[0:3], sp.quat_rate(qpos[3:7], qvel[3:6]), qvel[6:])
    sites = [_site_expressions(kin, qpos, s) for s in feet]
    jac_names = [f"J_{s.removesuffix('_foot')}" for s in feet]
    p_feet = ca.horzcat(*[p for p, _ in sites])
    jdot_v = ca.horzcat(*[ca.jtimes(ca.mtimes(J, qvel), qpos, qdot) for _, J in sites])
    return FullOrderDynamics(
        tree=tree,
        mass_matrix=ca.Function("mass_matrix", [qpos], [_crba(kin)], ["qpos"], ["D"]),
        bias_forces=ca.Function(
            "bias_forces", [qpos, qvel], [_rnea(kin, qvel, zero, True)], ["qpos", "qvel"], ["bias"]
        ),
        inverse_dynamics=ca.Function(
            "inverse_dynamics",
            [qpos, qvel, qacc],
            [_rnea(kin, qvel, qacc, True)],
            ["qpos", "qvel", "qacc"],
            ["qfrc"],
        ),
        foot_positions=ca.Function("foot_positions", [qpos], [p_feet], ["qpos"], ["p_foot_world"]),
        foot_jacobians=ca.Function(
            "foot_jacobians", [qpos], [J for _, J in sites], ["qpos"], jac_names
        ),
        foot_jacobian_dot_times_v=ca.Function(
            "foot_jacobian_dot_times_v", [qpos, qvel], [jdot_v], ["qpos", "qvel"], ["Jdot_v"]
        ),
        qpos_dot=ca.Function("qpos_dot", [qpos, qvel], [qdot], ["qpos", "qvel"], ["qpos_dot"]),
    )


@lru_cache(maxsize=1)
def a1_dynamics() -> FullOrderDynamics:
    """The A1's dynamics from the simulator's own MJCF (:func:`stepstone.robot.mjcf.robot_xml`),
    built once per process and cached."""
    return build_dynamics(mujoco.MjModel.from_xml_string(mjcf.robot_xml()))
