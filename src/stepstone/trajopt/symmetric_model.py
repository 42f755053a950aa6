"""A left–right symmetric A1 for the gait NLP: the trunk's inertia replaced by its mirror average.

See :mod:`stepstone.library.mirror` for the mirror map itself and why the simulator's A1
is not exactly symmetric.
"""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np

from stepstone.library.mirror import S_MIRROR
from stepstone.robot import mjcf
from stepstone.trajopt.dynamics import build_dynamics
from stepstone.trajopt.euler import EulerDynamics, build_euler_dynamics


def symmetrized_a1_model() -> mujoco.MjModel:
    """The simulator's A1 MuJoCo model with the trunk inertia replaced by its mirror average."""
    model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())
    b = model.body("trunk").id
    model.body_ipos[b, 1] = 0.0
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[b])
    R = rot.reshape(3, 3)
    inertia = R @ np.diag(model.body_inertia[b]) @ R.T
    s = np.diag(S_MIRROR)
    inertia = 0.5 * (inertia + s @ inertia @ s)
    values, vectors = np.linalg.eigh(inertia)
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, vectors.ravel())
    model.body_inertia[b] = values
    model.body_iquat[b] = quat
    return model


@lru_cache(maxsize=1)
def symmetric_a1_euler_dynamics() -> EulerDynamics:
    """Euler-coordinate dynamics of :func:`symmetrized_a1_model`, built once per process."""
    return build_euler_dynamics(build_dynamics(symmetrized_a1_model()))
