"""A hash of the robot model the gait library was optimised for.

Built from the numbers the symbolic dynamics read (:func:`stepstone.robot.model_tree.
tree_from_mujoco`: masses, inertias, joint axes and frames) plus the foot radius and the
motor torque limit, so a library file is refused when the model it was built on has
changed — but not when, say, the camera moves.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache

import mujoco
import numpy as np

from stepstone.robot import a1, mjcf
from stepstone.robot.model_tree import tree_from_mujoco


@lru_cache(maxsize=1)
def model_hash() -> str:
    """16 hex digits of SHA-256 over the dynamics-relevant model numbers (rounded to 1e-12)."""
    tree = tree_from_mujoco(mujoco.MjModel.from_xml_string(mjcf.robot_xml()))
    digest = hashlib.sha256()
    for body in tree.bodies:
        digest.update(body.name.encode())
        digest.update(np.int64(body.parent).tobytes())
        for arr in (
            body.R_parent_body,
            body.p_parent_body_m,
            body.axis_body,
            [body.qpos0_rad, body.mass_kg],
            body.first_moment_kgm,
            body.inertia_origin_kgm2,
        ):
            digest.update(np.round(np.asarray(arr, dtype=np.float64), 12).tobytes())
    for name in sorted(tree.sites):
        body_index, pos = tree.sites[name]
        digest.update(name.encode() + np.int64(body_index).tobytes())
        digest.update(np.round(np.asarray(pos, dtype=np.float64), 12).tobytes())
    for arr in (tree.armature, tree.damping, tree.gravity_world):
        digest.update(np.round(np.asarray(arr, dtype=np.float64), 12).tobytes())
    extra = [a1.FOOT_RADIUS_M, a1.MOTOR_TORQUE_LIMIT_NM]
    digest.update(np.asarray(extra, dtype=np.float64).tobytes())
    return digest.hexdigest()[:16]
