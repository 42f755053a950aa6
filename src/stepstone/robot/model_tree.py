"""The A1's kinematic tree, read from the compiled MuJoCo model the simulator uses.

One source of truth: :func:`tree_from_mujoco` parses an ``mujoco.MjModel`` (by default
the one compiled from :func:`stepstone.robot.mjcf.robot_xml`) — ``body_pos``,
``body_quat``, ``body_ipos``, ``body_iquat``, ``body_inertia``, ``body_mass``,
``jnt_axis``, ``body_parentid``, ``dof_armature``, ``dof_damping``, the actuators'
gears and ``opt.gravity`` — so the symbolic dynamics of :mod:`stepstone.trajopt.dynamics`
cannot drift from the simulation.

Bodies without a joint (the A1's ``imu_link``, ``{leg}_shoulder`` and ``{leg}_foot``) are
welded: each is lumped rigidly into its nearest jointed ancestor by adding its spatial
inertia expressed about that ancestor's origin (the parallel-axis theorem), and its sites
are re-expressed in the ancestor's frame.

Spatial quantities use Featherstone's order (angular; linear).  A spatial inertia about a
frame's origin, in that frame's axes, is kept as the triple (mass m [kg], first moment
h = m c [kg m], rotational inertia about the origin I_o [kg m^2]); as a 6×6 matrix it is
``[[I_o, S(h)], [S(h)^T, m 1]]`` with S the cross-product matrix
(:func:`stepstone.geometry.so3.hat`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.geometry import matrix_from_quat_wxyz, so3

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TreeBody:
    """One rigid body of the tree (a jointed MuJoCo body plus the bodies welded to it).

    ``R_parent_body``, ``p_parent_body_m``: pose of this body's frame in its parent tree
    body's frame at joint angle ``qpos0`` (rotation, origin position in m).  The body then
    turns by ``q - qpos0`` about ``axis_body`` (unit vector in its own frame, through its
    origin).  The floating base has ``parent = -1`` and identity pose (its pose is qpos).
    """

    name: str
    parent: int
    R_parent_body: FloatArray
    p_parent_body_m: FloatArray
    axis_body: FloatArray
    qpos0_rad: float
    mass_kg: float
    first_moment_kgm: FloatArray
    inertia_origin_kgm2: FloatArray


@dataclass(frozen=True)
class KinematicTree:
    """A floating-base tree of hinge joints: ``bodies[0]`` is the base, ``bodies[k]``
    (k >= 1) carries MuJoCo dof ``5 + k`` (qpos index ``6 + k``).

    ``sites`` maps a site name to (tree body index, position in that body's frame, m).
    ``armature`` and ``damping`` are MuJoCo's ``dof_armature`` (kg m^2) and ``dof_damping``
    (N m s/rad; N s/m for base translation), length ``nv``.  ``actuation`` (nv × nu) maps
    actuator forces (N m) to generalised forces.  ``gravity_world`` in m/s^2.
    """

    bodies: tuple[TreeBody, ...]
    sites: dict[str, tuple[int, FloatArray]]
    armature: FloatArray
    damping: FloatArray
    actuation: FloatArray
    gravity_world: FloatArray

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (6 + number of hinges)."""
        return 5 + len(self.bodies)

    @property
    def nq(self) -> int:
        """Number of position coordinates (7 + number of hinges)."""
        return 6 + len(self.bodies)

    @property
    def total_mass_kg(self) -> float:
        """Sum of all lumped masses."""
        return float(sum(b.mass_kg for b in self.bodies))


def _body_inertia_in(
    model: mujoco.MjModel, b: int, R: FloatArray, p: FloatArray
) -> tuple[float, FloatArray, FloatArray]:
    """(m, h, I_o) of MuJoCo body ``b`` about the origin of a frame in which body ``b``'s
    frame sits at rotation ``R``, position ``p``."""
    m = float(model.body_mass[b])
    R_i = R @ matrix_from_quat_wxyz(model.body_iquat[b])
    inertia_com = R_i @ np.diag(model.body_inertia[b]) @ R_i.T
    c = R @ model.body_ipos[b] + p
    return m, m * c, inertia_com - m * so3.hat(c) @ so3.hat(c)


def tree_from_mujoco(model: mujoco.MjModel, base_body: str = "trunk") -> KinematicTree:
    """Parse the floating-base subtree rooted at ``base_body`` of a compiled MuJoCo model.

    Requirements (ConfigError otherwise): ``base_body`` has a single free joint and is a
    child of the world; every other body below it has no joint (welded) or one hinge
    through its origin; the model has no other degrees of freedom; actuators act on
    joints (any gear).
    """
    try:
        root = model.body(base_body).id
    except KeyError as exc:
        raise ConfigError(f"model has no body {base_body!r}") from exc
    free = int(mujoco.mjtJoint.mjJNT_FREE)
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    j0 = model.body_jntadr[root]
    if model.body_jntnum[root] != 1 or model.jnt_type[j0] != free:
        raise ConfigError(f"body {base_body!r} must have exactly one free joint")
    if model.body_parentid[root] != 0 or model.jnt_dofadr[j0] != 0:
        raise ConfigError(f"body {base_body!r} must be a child of the world with dofs 0..5")
    eye = np.eye(3)
    # MuJoCo body id -> (tree index, R, p): pose of the body's frame in the tree body's frame.
    anchor: dict[int, tuple[int, FloatArray, FloatArray]] = {root: (0, eye, np.zeros(3))}
    zero3 = np.zeros(3)
    raw = [TreeBody(base_body, -1, eye, zero3, zero3, 0.0, 0.0, zero3, np.zeros((3, 3)))]
    for b in range(root + 1, model.nbody):
        parent = int(model.body_parentid[b])
        if parent not in anchor:
            continue  # not in the robot's subtree
        k_par, R_par, p_par = anchor[parent]
        R = R_par @ matrix_from_quat_wxyz(model.body_quat[b])
        p = R_par @ model.body_pos[b] + p_par
        name = model.body(b).name
        if model.body_jntnum[b] == 0:
            anchor[b] = (k_par, R, p)
            continue
        j = model.body_jntadr[b]
        if model.body_jntnum[b] != 1 or model.jnt_type[j] != hinge:
            raise ConfigError(f"body {name!r}: only welded bodies or one hinge are supported")
        if np.any(model.jnt_pos[j] != 0.0):
            raise ConfigError(f"joint of body {name!r}: hinge must pass through the body origin")
        if model.jnt_dofadr[j] != 5 + len(raw):
            raise ConfigError(f"joint of body {name!r}: dofs must follow the body order")
        axis = np.asarray(model.jnt_axis[j], dtype=np.float64)
        q0 = float(model.qpos0[model.jnt_qposadr[j]])
        axis = axis / np.linalg.norm(axis)
        raw.append(TreeBody(name, k_par, R, p, axis, q0, 0.0, zero3, np.zeros((3, 3))))
        anchor[b] = (len(raw) - 1, eye, np.zeros(3))
    n = len(raw)
    if model.nv != 5 + n or model.nq != 6 + n:
        raise ConfigError(f"model has nv={model.nv}, nq={model.nq}; the tree has {n - 1} hinges")
    mass = np.zeros(n)
    h = np.zeros((n, 3))
    inertia = np.zeros((n, 3, 3))
    for b, (k, R, p) in anchor.items():
        m_b, h_b, i_b = _body_inertia_in(model, b, R, p)
        mass[k] += m_b
        h[k] += h_b
        inertia[k] += i_b
    bodies = tuple(
        replace(
            r,
            mass_kg=float(mass[k]),
            first_moment_kgm=h[k],
            inertia_origin_kgm2=0.5 * (inertia[k] + inertia[k].T),
        )
        for k, r in enumerate(raw)
    )
    sites: dict[str, tuple[int, FloatArray]] = {}
    for s in range(model.nsite):
        b = int(model.site_bodyid[s])
        if b in anchor:
            k, R, p = anchor[b]
            sites[model.site(s).name] = (k, R @ model.site_pos[s] + p)
    return KinematicTree(
        bodies=bodies,
        sites=sites,
        armature=np.array(model.dof_armature, dtype=np.float64),
        damping=np.array(model.dof_damping, dtype=np.float64),
        actuation=_actuation_matrix(model),
        gravity_world=np.array(model.opt.gravity, dtype=np.float64),
    )


def _actuation_matrix(model: mujoco.MjModel) -> FloatArray:
    """(nv, nu): generalised force of a unit force of each joint actuator."""
    joint = int(mujoco.mjtTrn.mjTRN_JOINT)
    out = np.zeros((model.nv, model.nu))
    for a in range(model.nu):
        if model.actuator_trntype[a] != joint:
            raise ConfigError(f"actuator {model.actuator(a).name!r}: only joint transmissions")
        j = model.actuator_trnid[a, 0]
        out[model.jnt_dofadr[j], a] = model.actuator_gear[a, 0]
    return out
