"""A standing controller: joint-space PD to the nominal stance.

With ``gravity_compensation`` it adds the static stance torques that hold the
robot's weight, split evenly over the feet in contact: tau = -J^T f, where f is
the force each foot pushes on the ground (-m g / n_contacts, along gravity) in the
trunk frame.  The trunk is assumed level (the controller has no attitude estimate);
the PD absorbs the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stepstone.errors import check_fields, check_range
from stepstone.robot import a1
from stepstone.robot.kinematics import LegKinematics
from stepstone.sim.types import FloatArray, SensorReadings


@dataclass(frozen=True)
class StandingConfig:
    """kp (N m/rad) and kd (N m s/rad) of the joint PD; gravity feed-forward on or off."""

    kp: float = 80.0
    kd: float = 2.0
    gravity_compensation: bool = True
    ramp_s: float = 0.3  # blend from the measured to the nominal joint angles

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("kp", self.kp, 0.0, 1000.0)
        check_range("kd", self.kd, 0.0, 100.0)
        check_range("ramp_s", self.ramp_s, 0.0, 10.0)


class StandingController:
    """Holds the nominal stance.  Satisfies :class:`stepstone.sim.loop.Controller`."""

    name = "stand"

    def __init__(self, config: StandingConfig | None = None) -> None:
        self.config = config or StandingConfig()
        self._kin = LegKinematics() if self.config.gravity_compensation else None
        self._q_start = a1.NOMINAL_JOINT_ANGLES_RAD.copy()
        self._t0 = 0.0
        self._weight_n = a1.total_mass_kg() * 9.81

    def reset(self, readings: SensorReadings) -> None:
        self._q_start = readings.q_joints.copy()
        self._t0 = readings.t_s

    def _target(self, t_s: float) -> FloatArray:
        ramp = self.config.ramp_s
        s = 1.0 if ramp <= 0.0 else min(1.0, (t_s - self._t0) / ramp)
        return (1.0 - s) * self._q_start + s * a1.NOMINAL_JOINT_ANGLES_RAD

    def step(self, t_s: float, readings: SensorReadings) -> FloatArray:
        cfg = self.config
        q, dq = readings.q_joints, readings.dq_joints
        tau = cfg.kp * (self._target(t_s) - q) - cfg.kd * dq
        if self._kin is not None:
            contact = readings.foot_contact
            n = int(np.count_nonzero(contact))
            if n > 0:
                f_on_ground_body = np.array([0.0, 0.0, -self._weight_n / n])
                J = self._kin.foot_jacobians_body(q)
                for leg in np.flatnonzero(contact):
                    # The ground pushes back with -f; the joints supply tau = J^T f.
                    tau[3 * leg : 3 * leg + 3] += J[leg].T @ f_on_ground_body
        return np.clip(tau, -a1.MOTOR_TORQUE_LIMIT_NM, a1.MOTOR_TORQUE_LIMIT_NM)
