"""The A1 as one rigid body: total mass, CoM offset and composite inertia at the nominal stance.

The MPCs treat the robot as a single rigid body.  Its numbers come from the same MJCF
the simulator uses: every body's mass and inertia, posed at the nominal joint angles,
summed about the whole-robot CoM and expressed in the trunk frame.  The legs move the
CoM and the inertia a little as they swing; that is the model error the MPC absorbs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np
from numpy.typing import NDArray

from stepstone.control.rigid_body import RigidBodyParams
from stepstone.robot import a1, mjcf

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SingleBodyModel:
    """``params`` for the MPC and ``com_offset_body_m``: trunk origin -> CoM, trunk frame."""

    params: RigidBodyParams
    com_offset_body_m: FloatArray


@lru_cache(maxsize=1)
def a1_single_body() -> SingleBodyModel:
    """Composite mass properties of the A1 at its nominal stance (trunk level at the origin)."""
    model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())
    data = mujoco.MjData(model)
    data.qpos[:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    data.qpos[7:] = a1.NOMINAL_JOINT_ANGLES_RAD
    mujoco.mj_kinematics(model, data)
    masses = model.body_mass[1:]
    com_pos = data.xipos[1:]
    mass = float(masses.sum())
    com = (masses[:, None] * com_pos).sum(axis=0) / mass
    inertia = np.zeros((3, 3))
    for b in range(1, model.nbody):
        R = data.ximat[b].reshape(3, 3)
        r = data.xipos[b] - com
        inertia += R @ np.diag(model.body_inertia[b]) @ R.T
        inertia += model.body_mass[b] * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return SingleBodyModel(RigidBodyParams(mass, 0.5 * (inertia + inertia.T)), com)
