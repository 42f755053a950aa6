"""MuJoCo reference quantities and seeded random states for the library tests."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from stepstone.robot import a1, mjcf

FloatArray = NDArray[np.float64]
FOOT_SITE_NAMES = tuple(f"{leg}_foot" for leg in a1.LEG_NAMES)


def robot_model(no_constraints: bool = False) -> mujoco.MjModel:
    """The simulator's A1 model; optionally with every constraint (contacts, limits) off."""
    model = mujoco.MjModel.from_xml_string(mjcf.robot_xml())
    if no_constraints:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return model


def random_qpos(rng: np.random.Generator) -> FloatArray:
    """Random base position, uniformly random unit quaternion, joints inside their ranges."""
    quat = rng.normal(size=4)
    lo, hi = a1.JOINT_RANGES_RAD[:, 0], a1.JOINT_RANGES_RAD[:, 1]
    joints = rng.uniform(lo, hi)
    return np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat), joints])


def random_qvel(rng: np.random.Generator) -> FloatArray:
    """Brisk random velocities: ~1 m/s, ~3 rad/s base, ~10 rad/s joints."""
    return np.concatenate([rng.normal(size=3), 3.0 * rng.normal(size=3), 10 * rng.normal(size=12)])


def forward(
    model: mujoco.MjModel, qpos: FloatArray, qvel: FloatArray | None = None
) -> mujoco.MjData:
    """An MjData after ``mj_forward`` at (qpos, qvel)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    data.qvel[:] = 0.0 if qvel is None else qvel
    mujoco.mj_forward(model, data)
    return data


def full_mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> FloatArray:
    """``mj_fullM`` as a dense (nv, nv) array."""
    out = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, out)
    return out


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site: str) -> FloatArray:
    """Translational ``mj_jacSite`` (3, nv)."""
    out = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, out, None, model.site(site).id)
    return out
