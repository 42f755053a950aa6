"""A simple kinematic initial guess for the trotting NLP (frames and blocks: trot_layout).

The base moves straight ahead at constant speed Δ / period at a fixed height with level
orientation; stance feet sit on their footholds, swing feet follow a smoothstep in x and a
half-sine in z; joint angles come from the A1's closed-form leg inverse kinematics;
velocities and accelerations are finite differences; torques and contact forces are the
least-squares solution of the manipulator equation at each node.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stepstone.library.phases import PHASES
from stepstone.library.step_lengths import cycle_displacement, foothold_offsets
from stepstone.robot import a1
from stepstone.trajopt.hybrid import HybridTrotModel
from stepstone.trajopt.layout import TrotLayout

FloatArray = NDArray[np.float64]


def leg_ik(p_hip_foot: FloatArray, leg: int) -> FloatArray:
    """(hip, thigh, calf) angles [rad] putting leg ``leg``'s foot centre at ``p_hip_foot``
    (m, trunk frame, relative to the hip joint); knee bent backwards (calf < 0)."""
    px, py, pz = (float(v) for v in p_hip_foot)
    l1 = a1.LEG_SIDE_SIGN[leg] * a1.THIGH_OFFSET_Y_M
    lt, lc = a1.THIGH_LENGTH_M, a1.CALF_LENGTH_M
    zp = -np.sqrt(max(py * py + pz * pz - l1 * l1, 1e-8))
    hip = np.arctan2(pz, py) - np.arctan2(zp, l1)
    d2 = px * px + zp * zp
    cos_c = np.clip((d2 - lt * lt - lc * lc) / (2 * lt * lc), -1.0, 1.0)
    calf = -np.arccos(cos_c)
    thigh = np.arctan2(-px, -zp) - np.arctan2(lc * np.sin(calf), lt + lc * np.cos(calf))
    return np.array([hip, thigh, calf])


def initial_guess(
    layout: TrotLayout, model: HybridTrotModel, steps: FloatArray, height_m: float = 0.26
) -> FloatArray:
    """A guess x0 (layout.n,) for step lengths ``steps`` (4, 2)."""
    cfg = layout.config
    x = np.zeros(layout.n)
    t_qs = float(np.clip(0.06, *cfg.qs_duration_s))
    t_ds = float(np.clip(0.25, *cfg.ds_duration_s))
    period = 4 * (t_qs + t_ds)
    speed = cycle_displacement(steps) / period
    z0 = float(np.clip(height_m, *cfg.base_height_m))
    cum = foothold_offsets(steps)
    grids, t0 = [], 0.0
    for ph, pl in zip(PHASES, layout.phases, strict=True):
        T = t_qs if ph.kind == "QS" else t_ds
        grids.append(t0 + np.linspace(0.0, T, pl.n_nodes))
        x[pl.T] = T
        t0 += T
    # f0x: centre each foot's footholds on its hip over the cycle.
    hip_x = np.array([a1.hip_position_body(f)[0] for f in range(4)])
    f0x = np.array(
        [
            hip_x[f] + np.mean([speed * t - cum[f, i // 2] for i, g in enumerate(grids) for t in g])
            for f in range(4)
        ]
    )
    x[layout.f0x] = f0x
    y_feet = a1.LEG_SIDE_SIGN * cfg.foot_y_m
    B = np.asarray(model.dynamics.base.actuation)
    for i, (ph, pl, grid) in enumerate(zip(PHASES, layout.phases, grids, strict=True)):
        k_done = i // 2
        s = np.linspace(0.0, 1.0, pl.n_nodes)
        q = np.zeros((18, pl.n_nodes))
        q[0] = speed * grid
        q[2] = z0
        for f in range(4):
            fx = f0x[f] + cum[f, k_done] + 0.0 * s
            fz = a1.FOOT_RADIUS_M + 0.0 * s
            if f in ph.swing:
                fx = fx + (cum[f, k_done + 1] - cum[f, k_done]) * (3 * s**2 - 2 * s**3)
                fz = fz + 1.25 * cfg.clearance_m * np.sin(np.pi * s)
            hip = a1.hip_position_body(f)
            for k in range(pl.n_nodes):
                rel = np.array([fx[k] - q[0, k], y_feet[f], fz[k] - z0]) - hip
                q[6 + 3 * f : 9 + 3 * f, k] = leg_ik(rel, f)
        dq = np.asarray(np.gradient(q, grid, axis=1))
        ddq = np.asarray(np.gradient(dq, grid, axis=1))
        x[pl.q], x[pl.dq], x[pl.ddq] = q, dq, ddq
        rows = [3 * leg + j for leg in pl.contacts for j in range(3)]
        for k in range(pl.n_nodes):
            r0 = np.asarray(model.node(q[:, k], dq[:, k], ddq[:, k], 0, 0)[0]).ravel()
            J = np.asarray(model.jacobians(q[:, k]))[rows]
            sol = np.linalg.lstsq(np.hstack([B, J.T]), r0, rcond=None)[0]
            x[pl.tau[:, k]] = np.clip(sol[:12], -cfg.torque_limit_nm, cfg.torque_limit_nm)
            x[pl.lam[:, k]] = sol[12:]
    return x
