"""MuJoCo's own contact forces on the feet: the reference the force tests compare with."""

from __future__ import annotations

import mujoco
import numpy as np

from stepstone.sim.world import World


def foot_contact_forces(world: World) -> np.ndarray:
    """(4, 3) world-frame force the ground exerts on each foot, summed over its contacts."""
    m, d = world.model, world.data
    out = np.zeros((4, 3))
    f6 = np.zeros(6)
    for c in range(d.ncon):
        con = d.contact[c]
        mujoco.mj_contactForce(m, d, c, f6)
        # Contact frame rows: normal (from geom1 to geom2), two tangents; the force acts
        # on geom2 along +frame and on geom1 along -frame.
        f_world = con.frame.reshape(3, 3).T @ f6[:3]
        for leg, g in enumerate(world.foot_geom_ids):
            if con.geom2 == g:
                out[leg] += f_world
            elif con.geom1 == g:
                out[leg] -= f_world
    return out
