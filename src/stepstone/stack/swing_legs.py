"""The trot's swing legs: one Bézier foot trajectory per swinging leg and its task-space PD.

A leg starts its trajectory at its position at lift-off and is re-targeted to the moving
foothold until ``freeze_target_phase``; the trajectories' control points are kept stacked,
so all swing legs (which share the swing phase) evaluate in one product.
"""

from __future__ import annotations

import numpy as np

from stepstone.control.swing import SwingConfig, SwingTrajectory, bezier_weights
from stepstone.sim.types import BaseState, BoolArray, FloatArray


class SwingLegs:
    """Swing-leg bookkeeping of :class:`stepstone.stack.trot.TrotController`.

    ``active``: the legs that were swinging at the last step (the controller sets it each
    step; a leg in contact has ended its swing); ``p_start``, ``p_end``: (4, 3) world start
    and end of each leg's current (or last) swing trajectory.
    """

    def __init__(
        self, config: SwingConfig, freeze_target_phase: float, swing_duration_s: float
    ) -> None:
        self.config = config
        self.freeze_target_phase = freeze_target_phase
        self.swing_duration_s = swing_duration_s
        self.active: BoolArray = np.zeros(4, dtype=bool)
        self.p_start = np.zeros((4, 3))
        self.p_end = np.zeros((4, 3))
        # Per leg: the 6 position and 5 velocity control points (bezier_weights' order).
        self._points = np.zeros((4, 11, 3))
        self._kp = np.array(config.kp, dtype=np.float64)
        self._kd = np.array(config.kd, dtype=np.float64)

    def reset(self) -> None:
        self.active[:] = False

    def forces(
        self,
        swing: BoolArray,
        phase: float,
        footholds: FloatArray,
        J: FloatArray,
        p_feet_body: FloatArray,
        p_feet_world: FloatArray,
        dq: FloatArray,
        base: BaseState,
    ) -> FloatArray:
        """(4, 3) task-space PD foot forces (trunk frame) toward each swing leg's Bézier
        target at swing ``phase`` (rows of legs in stance are meaningless):
        swing.swing_torques' force."""
        redo = swing & ~self.active  # lift-off
        if phase < self.freeze_target_phase:
            d = self.p_end - footholds
            redo |= swing & ((d * d).sum(axis=1) > 1e-6)  # foothold moved by > 1 mm
        if redo.any():
            for leg in np.flatnonzero(redo):
                start = self.p_start[leg] if self.active[leg] else p_feet_world[leg]
                traj = SwingTrajectory(
                    start, footholds[leg], self.config.apex_height_m, self.swing_duration_s
                )
                self.p_start[leg], self.p_end[leg] = traj.p_start, traj.p_end
                self._points[leg, :6] = traj.control_points
                self._points[leg, 6:] = traj.velocity_control_points
        # World targets (position, velocity) of every leg, relative to the trunk origin,
        # then in the trunk frame: p_b = Rᵀ p_rel, v_b = Rᵀ v_rel − ω × p_b.
        pv = bezier_weights(phase, self.swing_duration_s) @ self._points
        pv -= np.array([base.p_world, base.v_world])
        pv_b = pv @ base.R_world_body  # (4, 2, 3)
        w0, w1, w2 = base.omega_body.tolist()
        w_hat_t = np.array([[0.0, w2, -w1], [-w2, 0.0, w0], [w1, -w0, 0.0]])  # p ↦ ω × p
        p_des_b = pv_b[:, 0]
        v_des_b = pv_b[:, 1] - p_des_b @ w_hat_t
        v_foot_body = np.matmul(J, dq.reshape(4, 3, 1)).reshape(4, 3)
        return -self._kp * (p_feet_body - p_des_b) - self._kd * (v_foot_body - v_des_b)
