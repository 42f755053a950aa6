"""Leg forward kinematics and foot Jacobians of the A1, computed by MuJoCo.

A private robot-only MuJoCo model (no terrain) is posed with the trunk at the
origin, level, so world and trunk frames coincide: positions and Jacobians come
out in the trunk ("body") frame.  The controllers use these with their own base
estimate; nothing here touches the simulated world.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from stepstone.errors import ConfigError
from stepstone.robot import a1, mjcf

FloatArray = NDArray[np.float64]


class LegKinematics:
    """Foot positions (trunk frame) and their Jacobians w.r.t. the 12 joint angles."""

    def __init__(self) -> None:
        self.model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())
        self.data = mujoco.MjData(self.model)
        self._site = [self.model.site(f"{n}_foot").id for n in a1.LEG_NAMES]
        self._jacp = np.zeros((3, self.model.nv))
        self._q_bytes = b""  # the last posed (checked) angles
        self._jac: FloatArray | None = None  # the foot Jacobians at that pose, once asked for
        self._gravity_world = self.model.opt.gravity.copy()  # the simulator's own g
        self._bias = np.zeros(self.model.nv)

    def _pose(self, q_joints: FloatArray) -> None:
        q = np.asarray(q_joints, dtype=np.float64)
        # The controllers ask several times per reading for the same angles: comparing
        # the bytes with the last posed (checked) angles is the cheap test, so it comes first.
        if q.shape == (a1.N_JOINTS,) and q.tobytes() == self._q_bytes:
            return
        if q.shape != (a1.N_JOINTS,) or not np.isfinite(q).all():
            raise ConfigError(f"q_joints must be 12 finite joint angles, got {q!r}")
        d = self.data
        d.qpos[:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        d.qpos[7:] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        self._q_bytes = q.tobytes()
        self._jac = None

    def foot_positions_body(self, q_joints: FloatArray) -> FloatArray:
        """(4, 3) foot-sphere centres in the trunk frame, m."""
        self._pose(q_joints)
        return self.data.site_xpos[self._site].copy()

    def foot_jacobians_body(self, q_joints: FloatArray) -> FloatArray:
        """(4, 3, 3): d p_foot_body[leg] / d q_joints[leg's three joints] (a new array).

        Kept per pose: the estimator and the controller of one stack share one instance
        and ask for the same angles at each reading."""
        self._pose(q_joints)
        if self._jac is None:
            jac = np.empty((a1.N_LEGS, 3, 3))
            for leg, site in enumerate(self._site):
                mujoco.mj_jacSite(self.model, self.data, self._jacp, None, site)
                jac[leg] = self._jacp[:, 6 + 3 * leg : 9 + 3 * leg]
            self._jac = jac
        return self._jac.copy()

    def foot_positions_world(
        self, q_joints: FloatArray, p_world: FloatArray, R_world_body: FloatArray
    ) -> FloatArray:
        """(4, 3) foot positions in the world for a given trunk pose."""
        return np.asarray(p_world) + self.foot_positions_body(q_joints) @ np.asarray(R_world_body).T

    def gravity_torques(self, q_joints: FloatArray, R_world_body: FloatArray) -> FloatArray:
        """(12,) joint torques that hold the legs against gravity with the trunk held, N m.

        MuJoCo's recursive Newton–Euler on the private model at rest, with gravity turned
        into the trunk frame (Rᵀ g): each joint carries the gravity wrench of the links
        below it.  Adding these to −Jᵀλ makes a stance foot push λ on the ground also when
        the leg has mass (without them the legs' own weight shows up as extra push).
        """
        self._pose(q_joints)
        R = np.asarray(R_world_body, dtype=np.float64)
        self.model.opt.gravity[:] = R.T @ self._gravity_world
        mujoco.mj_rne(self.model, self.data, 0, self._bias)
        return self._bias[6:].copy()

    def foot_forces_body(
        self, q_joints: FloatArray, tau_nm: FloatArray, R_world_body: FloatArray
    ) -> FloatArray:
        """(4, 3) ground force on each foot, trunk frame, N, that the joint torques imply
        for a leg at rest with its foot on the ground: τ − g(q) = −Jᵀ f (the legs' own
        inertia neglected: a stance leg barely accelerates). Meaningless for a swinging
        leg; a near-singular leg (straight knee) amplifies torque errors."""
        tau = np.asarray(tau_nm, dtype=np.float64)
        if tau.shape != (a1.N_JOINTS,) or not np.isfinite(tau).all():
            raise ConfigError(f"tau_nm must be 12 finite joint torques, got {tau!r}")
        rhs = (tau - self.gravity_torques(q_joints, R_world_body)).reshape(a1.N_LEGS, 3, 1)
        jac_t = np.transpose(self.foot_jacobians_body(q_joints), (0, 2, 1))
        forces = np.asarray(-np.linalg.solve(jac_t, rhs)[..., 0], dtype=np.float64)
        return forces
